#!/usr/bin/python3
# SPDX-License-Identifier: Apache-2.0
# Quality of fhdenoise on the scene suite: runs the CLI per scene and variant, scores the
# beauty against the reference with the metrics of docs/benchmarks.md, prints a Markdown
# table and writes a JSON file. Debian's python3-skimage and python3-openimageio only.
#
#   bench/quality.py --suite data/suite --bin build/fhdenoise \
#       --variant default= --variant geometry="--similarity geometry" --json out.json
import argparse, json, os, shlex, subprocess, sys, tempfile, time
import numpy as np
import OpenImageIO as oiio
from skimage.metrics import structural_similarity

SCENES = ["room", "room-dof", "room-motion", "cornell-box", "veach-mis", "dining-room", "bathroom",
          "living-room-2"]

def read_rgb(path, layer):
    inp = oiio.ImageInput.open(path)
    if inp is None:
        sys.exit(f"{path}: {oiio.geterror()}")
    spec = inp.spec()
    names = [f"{layer}.{c}" if layer else c for c in "RGB"]
    idx = [spec.channelnames.index(n) for n in names]
    px = inp.read_image(oiio.FLOAT)
    inp.close()
    return px[:, :, idx].astype(np.float64)

def srgb(x):
    x = np.clip(x, 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)

def metrics(x, r):
    nonfinite = int((~np.isfinite(x)).any(axis=2).sum())
    x = np.nan_to_num(x, nan=0.0, posinf=0.0, neginf=0.0)
    xs, rs = srgb(x), srgb(r)
    ssim = structural_similarity(xs, rs, channel_axis=-1, data_range=1.0, gaussian_weights=True,
                                 sigma=1.5, use_sample_covariance=False)
    mse = float(np.mean((xs - rs) ** 2))
    return {"ssim": float(ssim), "psnr": float(10 * np.log10(1.0 / mse)),
            "relmse": float(np.mean((x - r) ** 2 / (r ** 2 + 0.01))), "nonfinite": nonfinite}

def find_ref(scene_dir):
    refs = sorted(f for f in os.listdir(scene_dir) if f.startswith("ref"))
    return os.path.join(scene_dir, refs[-1]), refs[-1][3:-4]

def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--suite", required=True)
    ap.add_argument("--bin", default="build/fhdenoise")
    ap.add_argument("--variant", action="append", default=[], help="NAME=ARGS")
    ap.add_argument("--scenes", default=",".join(SCENES))
    ap.add_argument("--frame", default="1spp_s0")
    ap.add_argument("--json")
    a = ap.parse_args()
    variants = [v.split("=", 1) for v in a.variant] or [["default", ""]]
    results = {}
    tmp = tempfile.mkdtemp(prefix="fhd-quality-")
    for scene in a.scenes.split(","):
        d = os.path.join(a.suite, scene)
        ref_path, spp = find_ref(d)
        ref = read_rgb(ref_path, "ViewLayer.Combined")
        noisy_path = os.path.join(d, a.frame + ".exr")
        if not os.path.exists(noisy_path):
            print(f"{scene:12s} no {a.frame}.exr, skipped", file=sys.stderr)
            continue
        res = {"noisy": metrics(read_rgb(noisy_path, "ViewLayer.Combined"), ref), "ref_spp": spp}
        for name, args in variants:
            out = os.path.join(tmp, f"{scene}-{name}.exr")
            t0 = time.time()
            subprocess.run([a.bin, noisy_path, "-o", out, "--no-passthrough"] + shlex.split(args),
                           check=True, stdout=subprocess.DEVNULL)
            m = metrics(read_rgb(out, ""), ref)
            m["seconds"] = time.time() - t0
            res[name] = m
            print(f"{scene:12s} {name:24s} ssim {m['ssim']:.4f} psnr {m['psnr']:6.2f} "
                  f"relmse {m['relmse']:.4f}", file=sys.stderr, flush=True)
        results[scene] = res
    names = ["noisy"] + [n for n, _ in variants]
    print("| scene | " + " | ".join(names) + " |")
    print("|---" * (len(names) + 1) + "|")
    for scene, res in results.items():
        print(f"| {scene} | " + " | ".join(f"{res[n]['ssim']:.3f} ({res[n]['relmse']:.3g})" for n in names) + " |")
    mean = {n: (np.mean([r[n]["ssim"] for r in results.values()]),
                np.mean([r[n]["relmse"] for r in results.values()])) for n in names}
    print("| **mean** | " + " | ".join(f"**{mean[n][0]:.3f}** ({mean[n][1]:.3g})" for n in names) + " |")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(results, f, indent=1)

if __name__ == "__main__":
    main()
