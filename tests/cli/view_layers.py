#!/usr/bin/python3
# SPDX-License-Identifier: Apache-2.0
# A Blender render with two view layers (ViewLayer, BG): both beauties are denoised under
# their own names, every other channel passes through bit for bit, --view-layer picks one,
# --no-passthrough needs one, components are named by view layer, an output can be read
# (and denoised) again, --map takes short names and says what is wrong, --json covers a
# single file.
# Usage: view_layers.py FHDENOISE DATA_DIR
import json
import os
import subprocess
import sys
import tempfile

import numpy as np
import OpenImageIO as oiio

exe, data = sys.argv[1], sys.argv[2]
src = os.path.join(data, "crops", "two_view_layers_1spp_s0.exr")
ref = os.path.join(data, "crops", "two_view_layers_ref512.exr")
tmp = tempfile.mkdtemp()
failures = []


def run(*args, code=0):
    p = subprocess.run([exe, *args], capture_output=True, text=True)
    if p.returncode != code:
        sys.exit(f"FAIL: fhdenoise {' '.join(args)}: exit {p.returncode}, wanted {code}\n"
                 f"{p.stdout}{p.stderr}")
    return p


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what)
    if not cond:
        failures.append(what)


def channels(path):
    i = oiio.ImageInput.open(path)
    s = i.spec()
    px = i.read_image(oiio.FLOAT)
    i.close()
    return {n: (px[:, :, c].copy(), str(s.channelformat(c))) for c, n in enumerate(s.channelnames)}


def ssim(path, layer):
    p = run("compare", path, ref, "--layer", layer, "--json")
    return json.loads(p.stdout)["metrics"]["ssim"]


def info(path, *args):
    return json.loads(run("info", "--json", path, *args).stdout)


inp = channels(src)
beauty = {f"{v}.Combined.{c}" for v in ("ViewLayer", "BG") for c in "RGB"}

# 1. Both view layers, under their own names.
out = os.path.join(tmp, "both.exr")
run(src, "-o", out)
got = channels(out)
check(sorted(got) == sorted(inp), "the output has exactly the input's channels")
check(all(got[n][1] == inp[n][1] for n in inp), "every channel keeps its type (half stays half)")
passed = [n for n in inp if n not in beauty]
check(all(np.array_equal(got[n][0], inp[n][0]) for n in passed),
      f"the {len(passed)} other channels (alpha too) pass through unchanged")
check(all(not np.array_equal(got[n][0], inp[n][0]) for n in beauty),
      "ViewLayer.Combined and BG.Combined are both filtered")
for v in ("ViewLayer", "BG"):
    a, b = ssim(src, v + ".Combined"), ssim(out, v + ".Combined")
    check(b > a + 0.3, f"{v}.Combined: SSIM against 512 spp {a:.3f} -> {b:.3f}")
d = info(out)
check([v["name"] for v in d["view_layers"]] == ["BG", "ViewLayer"] and d["layout"] == "blender",
      "info on the output finds the same layout and view layers")
check(d["denoised"] == ["BG.Combined", "ViewLayer.Combined"], "the output says what was denoised")
check(info(src)["view_layers"][1]["roles"] == d["view_layers"][1]["roles"],
      "the output binds the same roles as the input")

# 2. Denoised again: possible, with a warning.
again = run(out, "-o", os.path.join(tmp, "again.exr"))
check("ViewLayer.Combined was already denoised by fhdenoise" in again.stderr,
      "denoising an output again warns that it was already denoised")

# 3. --view-layer picks one; the other stays as it was.
one = os.path.join(tmp, "bg.exr")
run(src, "-o", one, "--view-layer", "BG")
g1 = channels(one)
check(all(np.array_equal(g1[f"ViewLayer.Combined.{c}"][0], inp[f"ViewLayer.Combined.{c}"][0])
          for c in "RGB"), "--view-layer BG leaves ViewLayer.Combined unfiltered")
check(all(np.array_equal(g1[f"BG.Combined.{c}"][0], got[f"BG.Combined.{c}"][0]) for c in "RGB"),
      "--view-layer BG gives BG the same result as the run over both")
check(info(one)["denoised"] == ["BG.Combined"], "only BG.Combined is recorded as denoised")
p = run(src, "-o", os.path.join(tmp, "x.exr"), "--view-layer", "Nope", code=65)
check("--view-layer Nope: no such view layer (view layers: BG, ViewLayer)" in p.stderr,
      "an unknown --view-layer is named with the ones there are")

# 4. --no-passthrough: one beauty, a plain RGBA file.
p = run(src, "-o", os.path.join(tmp, "x.exr"), "--no-passthrough", code=64)
check("pick one with --view-layer" in p.stderr, "--no-passthrough with two view layers asks for one")
plain = os.path.join(tmp, "plain.exr")
run(src, "-o", plain, "--no-passthrough", "--view-layer", "ViewLayer")
gp = channels(plain)
check(sorted(gp) == ["A", "B", "G", "R"], "--no-passthrough --view-layer writes R,G,B,A")
check(np.array_equal(gp["R"][0], got["ViewLayer.Combined.R"][0]) and gp["R"][1] == "half",
      "its R,G,B are the view layer's result, in half")

# 5. Components, named by their view layer; the output still reads back the same.
comp = os.path.join(tmp, "comp.exr")
run(src, "-o", comp, "--write-components")
gc = channels(comp)
check("ViewLayer.fhdenoise_diffuse_light.R" in gc and "BG.fhdenoise_residual.B" in gc,
      "--write-components names layers ViewLayer.fhdenoise_<role>, BG.fhdenoise_<role>")
check([v["name"] for v in info(comp)["view_layers"]] == ["BG", "ViewLayer"],
      "components add no view layer")
run(comp, "-o", os.path.join(tmp, "comp2.exr"), "--write-components")
check(sorted(channels(os.path.join(tmp, "comp2.exr"))) == sorted(gc),
      "denoising that output again with components replaces them, not doubles them")

# 6. --map with short names, and what is wrong with a bad one.
d = info(src, "--map", "albedo=DiffCol")
check([v["roles"]["albedo"] for v in d["view_layers"]] == ["BG.DiffCol", "ViewLayer.DiffCol"],
      "--map albedo=DiffCol binds each view layer's own DiffCol")
p = run(src, "-o", os.path.join(tmp, "x.exr"), "--map", "normal=Depth", code=65)
check("the layer BG.Depth has channels Z; a normal needs R,G,B or X,Y,Z channels" in p.stderr,
      "--map to a layer of the wrong shape names its channels")
p = run(src, "-o", os.path.join(tmp, "x.exr"), "--map", "albedo=DifCol", code=65)
check("no layer DifCol in view layer BG" in p.stderr, "--map to a missing layer says so")

# 7. --json for a single file.
rep = os.path.join(tmp, "r.json")
run(src, "-o", os.path.join(tmp, "j.exr"), "--json", rep)
r = json.load(open(rep))
f = r["frames"][0]
check(len(r["frames"]) == 1 and f["frame"] is None and f["status"] == "ok" and r["failed"] == []
      and sorted(f["view_layers"]) == ["BG", "ViewLayer"] and "filter" in f["stages_ms"],
      "--json reports a single file, with each view layer's roles")

for n in os.listdir(tmp):
    check(".tmp-" not in n, f"no temporary left: {n}")
if failures:
    sys.exit(f"{len(failures)} check(s) failed")
print("all view-layer checks passed")
