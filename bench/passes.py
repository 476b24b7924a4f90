#!/usr/bin/python3
# SPDX-License-Identifier: Apache-2.0
# What each Blender pass buys: every suite scene's 1 spp frame is denoised with a subset of
# its passes (the others removed from a copy of the file) and compared with the reference.
# Prints a Markdown table (mean SSIM and relMSE over the scenes, and per scene).
# Usage: bench/passes.py [--suite data/suite] [--bin build/fhdenoise]
import argparse
import glob
import json
import os
import subprocess
import tempfile

import OpenImageIO as oiio

VARIANTS = [
    ("every pass (light, colour, Normal, Position, Depth, denoising data)", None),
    ("no light passes: Combined, Normal, Position, Depth, denoising data",
     ["Combined", "Normal", "Position", "Depth", "Denoising Albedo", "Denoising Normal",
      "Denoising Depth"]),
    ("light passes and denoising data, no Normal/Position/Depth",
     ["Combined", "DiffDir", "DiffInd", "DiffCol", "GlossDir", "GlossInd", "GlossCol",
      "TransDir", "TransInd", "TransCol", "Emit", "Env", "Denoising Albedo",
      "Denoising Normal", "Denoising Depth"]),
    ("Combined and denoising data only (Blender's Denoising Data checkbox)",
     ["Combined", "Denoising Albedo", "Denoising Normal", "Denoising Depth"]),
    ("Combined alone", ["Combined"]),
]


def keep(src, dst, passes):
    i = oiio.ImageInput.open(src)
    spec = i.spec()
    px = i.read_image(oiio.FLOAT)
    i.close()
    idx = [c for c, n in enumerate(spec.channelnames)
           if n.split(".")[1] in passes]
    out = oiio.ImageSpec(spec.width, spec.height, len(idx), oiio.HALF)
    out.channelnames = [spec.channelnames[c] for c in idx]
    out.channelformats = [spec.channelformat(c) for c in idx]
    for a in spec.extra_attribs:
        out.attribute(a.name, a.type, a.value)
    o = oiio.ImageOutput.create(dst)
    if not (o.open(dst, out) and o.write_image(px[:, :, idx].copy()) and o.close()):
        raise SystemExit(f"{dst}: {o.geterror()}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--suite", default="data/suite")
    ap.add_argument("--bin", default="build/fhdenoise")
    a = ap.parse_args()
    tmp = tempfile.mkdtemp()
    scenes = sorted(os.path.basename(d) for d in glob.glob(os.path.join(a.suite, "*"))
                    if os.path.exists(os.path.join(d, "1spp_s0.exr")))
    table = {}
    for scene in scenes:
        src = os.path.join(a.suite, scene, "1spp_s0.exr")
        ref = sorted(glob.glob(os.path.join(a.suite, scene, "ref*.exr")))[0]
        for k, (_, passes) in enumerate(VARIANTS):
            inp = src
            if passes:
                inp = os.path.join(tmp, f"{scene}_{k}.exr")
                keep(src, inp, passes)
            out = os.path.join(tmp, f"{scene}_{k}_out.exr")
            subprocess.run([a.bin, inp, "-o", out, "-q"], check=True)
            m = json.loads(subprocess.run([a.bin, "compare", out, ref, "--layer",
                                           "ViewLayer.Combined", "--json"], check=True,
                                          capture_output=True, text=True).stdout)["metrics"]
            table[(scene, k)] = (m["ssim"], m["relmse"])
    print("| passes written by Blender | mean SSIM | mean relMSE | " +
          " | ".join(scenes) + " |")
    print("|---|---|---|" + "---|" * len(scenes))
    for k, (name, _) in enumerate(VARIANTS):
        ss = [table[(s, k)][0] for s in scenes]
        rm = [table[(s, k)][1] for s in scenes]
        print(f"| {name} | {sum(ss) / len(ss):.3f} | {sum(rm) / len(rm):.3f} | " +
              " | ".join(f"{x:.3f}" for x in ss) + " |")


if __name__ == "__main__":
    main()
