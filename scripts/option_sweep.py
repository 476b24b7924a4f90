#!/usr/bin/python3
# SPDX-License-Identifier: Apache-2.0
# Random combinations of the filter's options on the bundled crops and suite frames: every run must exit 0
# (or refuse with a clear usage or input error, exit 64 or 65) and write only finite values, and where the
# combination leaves the kernel set open, the fast kernels must agree with the naive ones as
# `fhdenoise bench --compare-kernels` requires (at most 0.2% of the values more than 1e-4
# apart, relative above 1). A signal (a crash), a non-finite output or a disagreement is
# reported and counted. Debian's python3-numpy and python3-openimageio only.
#
#   scripts/option_sweep.py [--bin build/fhdenoise] [--runs 60] [--seed 1]
import argparse, glob, os, random, subprocess, sys, tempfile
import numpy as np
import OpenImageIO as oiio

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# Each option with values that span its range, its edges included.
OPTIONS = {
    "--radius": ["0", "1", "2", "3", "5", "10", "16"],
    "--refine-radius": ["0", "1", "2", "3", "4", "6"],
    "--refine-indirect-radius": ["0", "1", "2", "3", "5"],
    "--orient-sigma": ["0", "0.5", "3", "10", "40"],
    "--orient-across": ["0.3", "1", "4"],
    "--coarse-scale": ["1", "2", "3", "4", "5", "8"],
    "--kernels": ["fast", "naive", "tiled"],
    "--spp": ["1", "2", "4", "8", "16", "64"],
    "--indirect": ["auto", "fine", "summed", "coarse"],
    "--descriptor-source": ["component", "shared"],
    "--outliers": ["clamp", "reject", "none"],
    "--outlier-bound": ["auto", "interval", "loo", "near"],
    "--escaped": ["split", "ignore", "split-giving"],
    "--color-filter": ["pixel", "none", "descriptor"],
    "--weights": ["binary", "smooth"],
    "--similarity": ["full", "geometry"],
    "--tile-rows": ["0", "7", "16", "33"],
    "--edge-sigma": ["0", "0.4", "1"],
    "--edge-sigma-indirect": ["0", "0.8", "2"],
    "--emission-sigma": ["0", "0.4", "1"],
    "--dark-run": ["0", "1", "2"],
    "--kind-stats": ["0", "1"],
    "--coarse-direct": ["0", "1"],
    "--leave-out-direct": ["1", "2"],
    "--glossy-share": ["-1", "0.3", "0.5"],
    "--tau-p": ["0", "0.5", "2"],
    "--seen-guide": ["0", "1", "3", "20"],
    "--restore-margin": ["-1", "0", "0.2"],
    "--restore-glossy": ["-1", "0", "0.2", "1"],
    "--seen-albedo": ["0", "0.7", "2"],
    "--seen-loose": ["0", "1.2", "3"],
    "--starved": ["0", "4", "16", "64"],
    "--guides": ["primary", "denoising"],
}


def pixels(path):
    inp = oiio.ImageInput.open(path)
    if inp is None:
        return None
    px = inp.read_image(oiio.FLOAT)
    inp.close()
    return px


def disagree(a, b):
    """The share of values more than 1e-4 apart (relative above 1)."""
    return float(np.mean(np.abs(a - b) > 1e-4 * np.maximum(1.0, np.abs(b))))


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--bin", default=os.path.join(ROOT, "build", "fhdenoise"))
    ap.add_argument("--runs", type=int, default=60)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args()
    rng = random.Random(a.seed)
    # The crops, and the suite's 1 spp frames (whole frames: a read past a padded array's
    # start crashes there, where in a crop it may land in mapped memory).
    inputs = sorted(glob.glob(os.path.join(ROOT, "data", "crops", "*_1spp_s0.exr")) +
                    glob.glob(os.path.join(ROOT, "data", "suite", "*", "1spp_s0.exr")))
    if not inputs:
        sys.exit("option_sweep: no inputs in data/crops or data/suite")
    out = os.path.join(tempfile.mkdtemp(prefix="fhd-sweep-"), "out.exr")
    bad = 0
    for run in range(a.runs):
        args = []
        for k in rng.sample(sorted(OPTIONS), rng.randint(1, 6)):
            args += [k, rng.choice(OPTIONS[k])]
        f = rng.choice(inputs)
        what = f"{os.path.relpath(f, ROOT)} {' '.join(args)}"
        r = subprocess.run([a.bin, f, "-o", out, "-q"] + args,
                           capture_output=True, text=True)
        if r.returncode not in (0, 64, 65):
            bad += 1
            print(f"run {run}: exit {r.returncode}: {what}\n{r.stderr[-400:]}", flush=True)
            continue
        if r.returncode != 0:
            print(f"run {run}: refused (exit {r.returncode}): {what}: {r.stderr.strip()[-200:]}")
            continue
        x = pixels(out)
        if x is None or not np.isfinite(x).all():
            bad += 1
            print(f"run {run}: non-finite output: {what}", flush=True)
            continue
        if "--kernels" in args:
            continue
        r = subprocess.run([a.bin, f, "-o", out, "-q", "--kernels", "naive"] +
                           args, capture_output=True, text=True)
        y = pixels(out) if r.returncode == 0 else None
        share = disagree(x, y) if y is not None and y.shape == x.shape else 1.0
        if share > 0.002:
            bad += 1
            print(f"run {run}: the fast and naive kernels disagree on {100 * share:.2f}% of the "
                  f"values: {what}", flush=True)
    print(f"option_sweep: {a.runs} runs, {bad} failed")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
