#!/usr/bin/python3
# SPDX-License-Identifier: Apache-2.0
# The Python module gives the command line's result to the bit: denoise_file() on a committed
# Blender stack (both view layers of the two-view-layer crop too), and Denoiser.denoise() on
# numpy arrays (float32, float16, strided) against the command line on the same planes.
# Usage: test_module.py FHDENOISE_CLI DATA_DIR   (the module on PYTHONPATH)
import os
import subprocess
import sys
import tempfile

import numpy as np
import OpenImageIO as oiio

import fhdenoise

exe, data = sys.argv[1], sys.argv[2]
tmp = tempfile.mkdtemp()
failures = []


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what)
    if not cond:
        failures.append(what)


def channels(path):
    i = oiio.ImageInput.open(path)
    s = i.spec()
    px = i.read_image(oiio.FLOAT)
    i.close()
    return {n: px[:, :, c] for c, n in enumerate(s.channelnames)}


# 1. denoise_file() is the command line, to the bit, on every channel.
for name in ("room_1spp_s0.exr", "two_view_layers_1spp_s0.exr"):
    src = os.path.join(data, "crops", name)
    cli, py = os.path.join(tmp, "cli_" + name), os.path.join(tmp, "py_" + name)
    subprocess.run([exe, src, "-o", cli, "-q"], check=True)
    fhdenoise.denoise_file(src, py)
    a, b = channels(cli), channels(py)
    check(sorted(a) == sorted(b) and all(np.array_equal(a[n], b[n]) for n in a),
          f"denoise_file({name}) equals the command line's output, every channel to the bit")
p = os.path.join(tmp, "bg.exr")
fhdenoise.denoise_file(os.path.join(data, "crops", "two_view_layers_1spp_s0.exr"), p,
                       view_layer="BG", radius=6)
subprocess.run([exe, os.path.join(data, "crops", "two_view_layers_1spp_s0.exr"), "-o",
                os.path.join(tmp, "bg_cli.exr"), "--view-layer", "BG", "--radius", "6", "-q"],
               check=True)
a, b = channels(p), channels(os.path.join(tmp, "bg_cli.exr"))
check(all(np.array_equal(a[n], b[n]) for n in a), "view_layer= and parameters as the CLI's")

# 2. Denoiser.denoise() on arrays: the command line on a plain file of the same planes.
rng = np.random.default_rng(7)
h, w = 40, 56
x = np.linspace(0, 1, w, dtype=np.float32)[None, :, None]
albedo = np.concatenate([0.2 + 0.6 * x, 0.5 + 0 * x, 0.8 - 0.5 * x], axis=2).repeat(h, 0)
normal = np.zeros((h, w, 3), np.float32)
normal[:, :, 2] = 1
normal[:, w // 2:, 0], normal[:, w // 2:, 2] = 1, 0  # a crease halfway
depth = np.full((h, w), 5.0, np.float32)
beauty = (albedo * rng.exponential(1.0, (h, w, 1))).astype(np.float32)
plain = os.path.join(tmp, "plain.exr")
spec = oiio.ImageSpec(w, h, 10, oiio.FLOAT)
spec.channelnames = ["R", "G", "B", "albedo.R", "albedo.G", "albedo.B", "N.X", "N.Y", "N.Z", "Z"]
o = oiio.ImageOutput.create(plain)
o.open(plain, spec)
o.write_image(np.concatenate([beauty, albedo, normal, depth[:, :, None]], axis=2))
o.close()
cli_out = os.path.join(tmp, "plain_out.exr")
subprocess.run([exe, plain, "-o", cli_out, "--no-passthrough", "-q", "--device", "cpu"],
               check=True)
c = channels(cli_out)
want = np.stack([c["R"], c["G"], c["B"]], axis=2)
dn = fhdenoise.Denoiser(device="cpu")
got = dn.denoise(beauty, albedo=albedo, normal=normal, depth=depth)
check(got.dtype == np.float32 and got.shape == (h, w, 3), "denoise() returns (H, W, 3) float32")
check(np.array_equal(got, want), "denoise() on float32 arrays equals the command line")
# The same planes in float16 and with strides (an RGBA buffer, every other row).
b16 = beauty.astype(np.float16)
rgba = np.zeros((2 * h, w, 4), np.float32)
rgba[::2, :, :3] = albedo
got16 = dn.denoise(b16, albedo=rgba[::2], normal=normal, depth=depth[:, :, None])
ref16 = dn.denoise(b16.astype(np.float32), albedo=albedo, normal=normal, depth=depth)
check(np.array_equal(got16, ref16), "float16 input and strided RGBA views read in place")
check(float(np.std(got)) < 0.5 * float(np.std(beauty)), "the noise is reduced")
# Errors are Python exceptions with the library's message.
for call, exc, text in [
        (lambda: fhdenoise.Denoiser(radius=70), ValueError, "radius must be in 0..64"),
        (lambda: fhdenoise.Denoiser(raduis=3), TypeError, "unexpected keyword argument 'raduis'"),
        (lambda: dn.denoise(beauty, albedo=albedo[:10]), ValueError, "albedo: 10x56 pixels"),
        (lambda: dn.denoise(beauty, components={"nope": albedo}), ValueError, "unknown role"),
        (lambda: fhdenoise.denoise_file(os.path.join(tmp, "nosuch.exr"), plain), FileNotFoundError,
         "no such file"),
        (lambda: fhdenoise.denoise_file(plain, plain), ValueError, "refusing to overwrite"),
        (lambda: dn.denoise(beauty, progress=lambda f: False), fhdenoise.Error, "cancelled")]:
    try:
        call()
        check(False, f"{text}: raises {exc.__name__}")
    except exc as e:
        check(text in str(e), f"{exc.__name__}: {e}")
seen = []
dn.denoise(beauty, progress=lambda f: seen.append(f) or True)
check(seen and seen[-1] == 1.0, f"progress is reported: {seen}")
check("Denoiser(device=None, **params)" in fhdenoise.Denoiser.__doc__, "docstrings")
if failures:
    sys.exit(f"{len(failures)} check(s) failed")
print("all Python module checks passed")
