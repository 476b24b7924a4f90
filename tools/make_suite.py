#!/usr/bin/python3
# SPDX-License-Identifier: Apache-2.0
# Copies the scene suite into data/suite, lean: the one-sample frame (and a 16-sample frame
# where there is one) keeps its channels and pixel types; the reference keeps only its beauty
# (ViewLayer.Combined.R,G,B,A), half float.
#   tools/make_suite.py SUITE_DIR data/suite [SCENE ...]
import os, shutil, sys
import numpy as np
import OpenImageIO as oiio

def lean_ref(src, dst):
    inp = oiio.ImageInput.open(src)
    spec = inp.spec()
    names = [f"ViewLayer.Combined.{c}" for c in "RGBA"]
    idx = [list(spec.channelnames).index(n) for n in names]
    px = inp.read_image(oiio.FLOAT)[:, :, idx]
    inp.close()
    out_spec = oiio.ImageSpec(spec.width, spec.height, 4, oiio.HALF)
    out_spec.channelnames = tuple(names)
    for a in spec.extra_attribs:
        if a.name in ("compression", "PixelAspectRatio", "screenWindowCenter", "screenWindowWidth"):
            out_spec.attribute(a.name, a.type, a.value)
    out = oiio.ImageOutput.create(dst)
    out.open(dst, out_spec)
    out.write_image(np.ascontiguousarray(px))
    out.close()

suite, dest = sys.argv[1], sys.argv[2]
for scene in sys.argv[3:] or sorted(os.listdir(suite)):
    os.makedirs(os.path.join(dest, scene), exist_ok=True)
    for f in sorted(os.listdir(os.path.join(suite, scene))):
        s, d = os.path.join(suite, scene, f), os.path.join(dest, scene, f)
        if f in ("1spp_s0.exr", "16spp_s0.exr"):
            shutil.copyfile(s, d)
        elif f.startswith("ref"):
            lean_ref(s, d)
        else:
            continue
        print(f"{d}: {os.path.getsize(d)} bytes")
