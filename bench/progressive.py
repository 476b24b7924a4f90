#!/usr/bin/python3
# SPDX-License-Identifier: Apache-2.0
# The progressive curve: relMSE and SSIM against the reference for n = 1, 2, 4, ... frames,
# for the plain running mean and fhdenoise --progressive (each mode), from frames rendered by
# bench/render_frames.sh. Prints a Markdown table; --json writes the figures.
#   bench/progressive.py --frames ~/.cache/fhdenoise/frames/room --ref SUITE/room/ref1024.exr
import argparse, json, os, shlex, subprocess, sys, tempfile
from quality import metrics, read_rgb

def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", required=True, help="folder of 1spp_s<k>.exr")
    ap.add_argument("--ref", required=True)
    ap.add_argument("--bin", default="build/fhdenoise")
    ap.add_argument("--max", type=int, default=64)
    ap.add_argument("--mode", action="append", default=[], help="NAME=ARGS")
    ap.add_argument("--json")
    a = ap.parse_args()
    modes = [m.split("=", 1) for m in a.mode] or [["frames", "--progressive-mode frames"]]
    ref = read_rgb(a.ref, "ViewLayer.Combined")
    tmp = tempfile.mkdtemp(prefix="fhd-progressive-")
    count = 0
    while count < a.max and os.path.exists(os.path.join(a.frames, f"1spp_s{count}.exr")):
        count += 1
    files = [os.path.join(a.frames, f"1spp_s{k}.exr") for k in range(count)]
    rows = {}
    for i, (name, args) in enumerate(modes):
        d = os.path.join(tmp, name)
        os.makedirs(d)
        subprocess.run([a.bin, *files, "-o", os.path.join(d, "final.exr"), "--no-passthrough",
                        "--progressive", "--write-doublings", d] + shlex.split(args),
                       check=True, stdout=subprocess.DEVNULL)
        n = 1
        while n <= count:
            row = rows.setdefault(n, {"n": n})
            if i == 0:
                row["accumulated"] = metrics(read_rgb(os.path.join(d, f"accumulated_{n}.exr"), ""), ref)
            row[name] = metrics(read_rgb(os.path.join(d, f"progressive_{n}.exr"), ""), ref)
            print(f"{name} n={n:3d} relmse {row[name]['relmse']:.4f} ssim {row[name]['ssim']:.3f}"
                  f" (accumulated {row['accumulated']['relmse']:.4f})", file=sys.stderr, flush=True)
            n *= 2
    rows = [rows[k] for k in sorted(rows)]
    names = ["accumulated"] + [m for m, _ in modes]
    print("| spp | " + " | ".join(f"{x} relMSE (SSIM)" for x in names) + " |")
    print("|---" * (len(names) + 1) + "|")
    for r in rows:
        print(f"| {r['n']} | " + " | ".join(f"{r[x]['relmse']:.4f} ({r[x]['ssim']:.3f})" for x in names) + " |")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(rows, f, indent=1)

if __name__ == "__main__":
    main()
