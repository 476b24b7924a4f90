#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
# Intel Open Image Denoise on a Blender AOV stack through the PyPI package pyoidn (run it in
# the virtual environment bench/run_all.sh makes): beauty + Denoising Albedo + Denoising
# Normal, HDR, quality "high". Writes the result as bare R,G,B.
#   bench/oidn.py IN.exr OUT.exr [IN2.exr ...]   (several inputs: their mean is denoised)
import sys, time
import numpy as np
import OpenImageIO as oiio
import pyoidn

def layer(px, names, name):
    return px[:, :, [names.index(f"ViewLayer.{name}.{c}") for c in ("RGB" if name != "Denoising Normal" else "XYZ")]]

def main():
    out, inputs = sys.argv[2], [sys.argv[1]] + sys.argv[3:]
    acc = None
    for path in inputs:
        inp = oiio.ImageInput.open(path)
        if inp is None:
            sys.exit(f"{path}: {oiio.geterror()}")
        names = list(inp.spec().channelnames)
        px = inp.read_image(oiio.FLOAT)
        inp.close()
        planes = [layer(px, names, n) for n in ("Combined", "Denoising Albedo", "Denoising Normal")]
        acc = planes if acc is None else [a + p for a, p in zip(acc, planes)]
    color, albedo, normal = [np.ascontiguousarray(a / len(inputs), dtype=np.float32) for a in acc]
    albedo = np.clip(albedo, 0.0, 1.0)
    color = np.maximum(np.nan_to_num(color, nan=0.0, posinf=0.0), 0.0)
    t0 = time.time()
    res = pyoidn.denoise(color, albedo, normal, hdr=True, quality="high")
    ms = (time.time() - t0) * 1e3
    spec = oiio.ImageSpec(color.shape[1], color.shape[0], 3, oiio.FLOAT)
    o = oiio.ImageOutput.create(out)
    o.open(out, spec)
    o.write_image(np.asarray(res, dtype=np.float32))
    o.close()
    from importlib.metadata import version
    print(f"pyoidn {version('pyoidn')}: {out} in {ms:.0f} ms")

main()
