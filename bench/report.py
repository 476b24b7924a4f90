#!/usr/bin/python3
# SPDX-License-Identifier: Apache-2.0
# Writes docs/benchmarks.md and docs/images/: every system on every suite scene at 1 spp
# (table of SSIM, PSNR, relMSE and time), image crops side by side, and the progressive curve
# (relMSE against accumulated spp, log-log). Run through bench/run_all.sh, which installs,
# builds and renders what this needs.
import argparse, datetime, json, os, platform, re, shlex, statistics, subprocess, sys, tempfile
import numpy as np
import OpenImageIO as oiio
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from quality import SCENES, find_ref, metrics, read_rgb, srgb

# The defaults before the coarse level (and before the tolerances and the outlier bound of
# docs/quality.md, "Tolerances and the outlier bound, chosen again").
PREVIOUS = ("--indirect summed --coarse-scale 1 --color-filter none --escaped ignore --refine-radius 0"
            " --kappa 1 --tau-n 0.3 --tau-x 2 --outlier-bound interval --tau-p 0 --kind-stats 0"
            " --restore-margin -1 --restore-glossy -1 --emission-unlit 1 --orient-sigma 0 --seen-guide 0")
TOLERANCES_BEFORE = "--kappa 1 --tau-n 0.3 --tau-x 2"
VARIANTS = [  # (column, fhdenoise options, what it changes)
    ("fhdenoise", "", "defaults"),
    ("geometry-only", "--similarity geometry", "the classical edge-avoiding baseline"),
    ("previous", PREVIOUS, "the earlier defaults: no coarse level, the indirect light summed with "
     "the direct, colour planes unfiltered, no escaped kind of pixel, no second pass"),
    ("no coarse level", "--coarse-scale 1", "the indirect light apart at full resolution, no "
     "fallback for starved windows"),
    ("indirect fine", "--indirect fine", "the indirect light at full resolution, starved "
     "windows still fall back to the coarse level"),
    ("indirect summed", "--indirect summed", "the indirect light summed with the direct, "
     "the coarse level as the starved windows' fallback alone"),
    ("starved 0", "--starved 0", "the coarse level for the indirect light alone"),
    ("coarse direct", "--coarse-direct 1", "the coarse level filters the direct light too: its "
     "starved windows fall back to a filtered coarse value, not to their blocks' means"),
    ("no second pass", "--refine-radius 0", "no second pass over the diffuse light"),
    ("orient off", "--orient-sigma 0", "no oriented estimate of the direct light: the window's "
     "box mean alone, also across stripes of sun and along a shadow's edge"),
    ("escaped ignore", "--escaped ignore", "pixels that see the sky or a lamp through a mirror, "
     "or a light directly, treated like any surface (the kinds of pixel of their own off)"),
    ("escaped bound off", "--k-out-escaped -1", "on a pixel whose path escaped after a mirror, "
     "the outlier bound of every other pixel instead of the top of its own interval"),
    ("settled giving", "--escaped split-giving", "a pixel settled into the other kind at a "
     "mirrored edge gives its sample to its new kind, as before"),
    ("emission window", "--emission-sigma 0", "the emission through the window filter like the "
     "light planes, not through its own pixel filter"),
    ("emission edge off", "--emission-edge 0", "at a light's straight edge the emission's 3x3 "
     "Gaussian, not the mean of the pixel's run along the edge"),
    ("emission lit 1", "--emission-sigma-light 1", "the emission's Gaussian of sigma 1 where the "
     "pixel's own sample is lit (the light's edge from more neighbours)"),
    ("emission unlit kept", "--emission-unlit 1", "an unlit pixel beside a light's jagged "
     "edge (at most one lit 4-neighbour) keeps all the emission its filter gave it, not half "
     "of it"),
    ("lone lights kept", "--lone-light-sigma 0", "a light's lone sample through the emission's "
     "filter like any light pixel, not spread over its 5x5"),
    ("no edge blend", "--edge-sigma 0", "no 3x3 Gaussian across edges at the end: each pixel at a "
     "geometric edge keeps the side its sample landed on"),
    ("plane test off", "--tau-p 0", "no plane test: a sample off the pixel's tangent plane "
     "by a few footprints (a ledge, a frame before a wall) passes the vertex test"),
    ("kind stats off", "--kind-stats 0", "below 8 spp the glossy and transmission light's 5x5 "
     "statistics over every neighbour, not over the pixel's own kind"),
    ("seen guide off", "--seen-guide 0", "below 8 spp no guide from the albedo seen in mirrors "
     "and through glass: to the window a mirror is one flat surface, whatever it shows"),
    ("restore margin off", "--restore-margin -1", "below 8 spp no energy restore of the "
     "direct light (the default restores over a wider support what the clamp took)"),
    ("restore margin 0.2", "--restore-margin 0.2", "below 8 spp the direct light gets back only "
     "what the clamp took beyond 20% of the output's light (the earlier default)"),
    ("glossy restore off", "--restore-glossy -1", "below 8 spp no energy restore of the glossy "
     "and transmission light (the default restores what the clamp took beyond 20%)"),
    ("tolerances before", TOLERANCES_BEFORE, "the earlier interval floor and geometric "
     "tolerances (kappa 1, tau_n 0.3, tau_x 2)"),
    ("bound loo", "--outlier-bound loo", "the outlier bound leaving the window's largest sample "
     "out at 1 spp too, for every sample (the default does from 2 spp)"),
    ("bound interval", "--outlier-bound interval", "the whole 5x5's outlier bound for every "
     "sample at 1 spp (the default clamps the samples within the pixel's 5x5 by the window "
     "less its largest)"),
    ("colour unfiltered", "--color-filter none", "no pixel filter on the colour planes"),
    ("guides denoising", "--guides denoising", "Blender's first-non-specular-hit guides"),
    ("colour descriptor", "--color-filter descriptor", "colour planes filtered with their own tests"),
    ("reject k3", "--outliers reject --k-out 3", "outliers rejected at k_out 3"),
    ("no outliers", "--outliers none", "no outlier rule"),
    ("literal", "--descriptor literal --kappa 0", "the talk's literal interval and descriptor"),
    ("smooth", "--weights smooth", "smooth weights exp(-(d/tau_d)^2)"),
    ("shared", "--descriptor-source shared", "one descriptor on the beauty's luminance"),
    ("naive kernels", "--kernels naive", "the first correct kernels, one pixel per work-item: "
     "the same filter and the same sums"),
]
CROPS = {"room": (300, 150, 200, 150), "room-dof": (300, 150, 200, 150),
         "room-motion": (300, 150, 200, 150), "cornell-box": (156, 200, 200, 150),
         "veach-mis": (220, 60, 200, 150), "dining-room": (40, 60, 200, 150),
         "bathroom": (380, 20, 200, 150), "living-room-2": (220, 120, 200, 150)}
SYSTEMS_16 = [("fhdenoise", ""), ("previous", PREVIOUS), ("indirect second pass off", "--refine-indirect-radius 0"),
              ("orient off", "--orient-sigma 0"), ("coarse direct", "--coarse-direct 1"),
              ("leave out 1", "--leave-out-direct 1"), ("glossy share off", "--glossy-share -1"),
              ("escaped ignore", "--escaped ignore"), ("hit fraction off", "--tau-h 0"), ("covered share off", "--cover-ratio 0"),
              ("dark lines off", "--dark-run 0"), ("escaped bound off", "--k-out-escaped -1"),
              ("energy restore off", "--restore-sigma 0"),
              ("emission window", "--emission-sigma 0"), ("emission edge off", "--emission-edge 0"),
              ("emission unlit kept", "--emission-unlit 1"),
              ("tolerances before", TOLERANCES_BEFORE), ("bound interval", "--outlier-bound interval"),
              ("seen albedo off", "--seen-albedo 0"), ("seen loose off", "--seen-loose 0"),
              ("starved 16 pixels", "--starved 256"),
              ("indirect edge as the rest", "--edge-sigma-indirect 0"), ("plane test off", "--tau-p 0"),
              ("geometry-only", "--similarity geometry")]

def luminance_ratio(x, r):
    """Mean Rec.709 luminance of x over that of the reference r."""
    w = np.array([0.2126, 0.7152, 0.0722])
    x = np.nan_to_num(x, nan=0.0, posinf=0.0, neginf=0.0)
    return float((x @ w).mean() / (r @ w).mean())

def run(cmd, **kw):
    return subprocess.run(cmd, check=True, capture_output=True, text=True, **kw).stdout

def fhd(bin_, inputs, out, args):
    text = run([bin_, *inputs, "-o", out, "--no-passthrough"] + shlex.split(args))
    m = re.search(r"([0-9.]+) ms on", text)
    return float(m.group(1)) if m else float("nan")

def oidn(py, inputs, out):
    if not py:
        return float("nan")
    text = run([py, os.path.join(os.path.dirname(__file__), "oidn.py"), inputs[0], out, *inputs[1:]])
    return float(re.search(r"in ([0-9.]+) ms", text).group(1))

def write_png(path, rows):
    img = np.concatenate(rows, axis=1)
    spec = oiio.ImageSpec(img.shape[1], img.shape[0], 3, oiio.UINT8)
    o = oiio.ImageOutput.create(path)
    o.open(path, spec)
    o.write_image(np.ascontiguousarray((np.clip(img, 0, 1) * 255 + 0.5).astype(np.uint8)))
    o.close()

def machine(bin_):
    cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), "?")
    devices = run([bin_, "devices"]).strip()
    return cpu, os.cpu_count(), devices, run([bin_, "--version"]).strip()

def header_of(docs):
    """The provenance of the quality figures in an existing benchmarks.md written before the
    JSON held it: its date, machine and device lines, and the OIDN status."""
    lines = open(os.path.join(docs, "benchmarks.md")).read().split("\n")
    date = next(re.search(r" on (\d{4}-\d\d-\d\d)", l).group(1) for l in lines
                if l.startswith("Written by") and re.search(r" on \d{4}-", l))
    i = next(k for k, l in enumerate(lines) if l.startswith("- machine:"))
    j = next(k for k in range(i + 1, len(lines)) if lines[k] == "```" and
             sum(1 for l in lines[i:k + 1] if l == "```") == 2)
    status = next(l.split(": ", 1)[1] for l in lines if l.startswith("- Intel Open Image Denoise:"))
    return {"date": date, "lines": lines[i:j + 1], "oidn_status": status}

def measure_curves(a, tmp, img_dir):
    """The progressive curves: fhdenoise --progressive with its defaults at n = 1, 2, 4, ...
    frames, the running mean and OIDN on it, and their plots."""
    curves = {}
    for scene in [s for s in a.curve_scenes.split(",") if s] if a.frames else []:
        fdir = os.path.join(a.frames, scene)
        count = 0
        while count < a.max_spp and os.path.exists(os.path.join(fdir, f"1spp_s{count}.exr")):
            count += 1
        if count < 2:
            continue
        files = [os.path.join(fdir, f"1spp_s{k}.exr") for k in range(count)]
        ref = read_rgb(find_ref(os.path.join(a.suite, scene))[0], "ViewLayer.Combined")
        snap = os.path.join(tmp, f"curve-{scene}")
        os.makedirs(snap)
        subprocess.run([a.bin, *files, "-o", os.path.join(snap, "final.exr"), "--no-passthrough",
                        "--progressive", "--write-doublings", snap], check=True, stdout=subprocess.DEVNULL)
        rows, n = [], 1
        while n <= count:
            row = {"spp": n,
                   "accumulated": metrics(read_rgb(os.path.join(snap, f"accumulated_{n}.exr"), ""), ref),
                   "fhdenoise progressive": metrics(read_rgb(os.path.join(snap, f"progressive_{n}.exr"), ""), ref)}
            if a.oidn_python:
                out = os.path.join(snap, f"oidn_{n}.exr")
                oidn(a.oidn_python, files[:n], out)
                row["OIDN on the accumulated frames"] = metrics(read_rgb(out, ""), ref)
            rows.append(row)
            print(f"curve {scene} n={n}", file=sys.stderr, flush=True)
            n *= 2
        curves[scene] = rows
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(5.5, 4))
        for key in [k for k in rows[0] if k != "spp"]:
            ax.loglog([r["spp"] for r in rows], [r[key]["relmse"] for r in rows], "o-", label=key)
        ax.set_xlabel("accumulated samples per pixel")
        ax.set_ylabel("relMSE against the reference")
        ax.set_title(scene)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
        fig.tight_layout()
        fig.savefig(os.path.join(img_dir, f"progressive_{scene}.png"), dpi=100)
        plt.close(fig)
    return curves

def measure_16spp(a, tmp):
    # 16 samples per pixel: the interiors' 16-sample frames, and for the other scenes the ones
    # `bench/render_frames.sh SCENE 16spp` rendered (the same seed and settings).
    table16 = {}
    for scene in SCENES:
        d = os.path.join(a.suite, scene)
        f16 = os.path.join(d, "16spp_s0.exr")
        if not os.path.exists(f16) and a.frames16:
            f16 = os.path.join(a.frames16, scene, "16spp_s0.exr")
        if not os.path.exists(f16):
            continue
        ref = read_rgb(find_ref(d)[0], "ViewLayer.Combined")
        res = {"noisy": metrics(read_rgb(f16, "ViewLayer.Combined"), ref)}
        for name, args in SYSTEMS_16:
            out = os.path.join(tmp, f"{scene}-16-{name}.exr")
            fhd(a.bin, [f16], out, args)
            res[name] = metrics(read_rgb(out, ""), ref)
        if a.oidn_python:
            out = os.path.join(tmp, f"{scene}-16-oidn.exr")
            oidn(a.oidn_python, [f16], out)
            res["OIDN"] = metrics(read_rgb(out, ""), ref)
        table16[scene] = res
        print(f"{scene} 16 spp: {res['fhdenoise']['ssim']:.4f}", file=sys.stderr, flush=True)
    return table16

def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--suite")
    ap.add_argument("--frames", help="cache of bench/render_frames.sh (SCENE/1spp_s<k>.exr)")
    ap.add_argument("--frames16", help="cache of bench/render_frames.sh SCENE 16spp (SCENE/16spp_s0.exr) for "
                    "the scenes whose suite folder has no 16-sample frame")
    ap.add_argument("--bin", default="build/fhdenoise")
    ap.add_argument("--oidn-python", default="", help="python of a venv with pyoidn")
    ap.add_argument("--oidn-status", default="", help="why OIDN is missing, when it is")
    ap.add_argument("--curve-scenes", default="room,cornell-box")
    ap.add_argument("--max-spp", type=int, default=64)
    ap.add_argument("--docs", default="docs")
    ap.add_argument("--bench-runs", type=int, default=7)
    ap.add_argument("--speed-only", action="store_true",
                    help="measure the speed alone; the quality tables, curves and images stay "
                    "those of the last full run (DOCS/benchmarks-data.json)")
    ap.add_argument("--sixteen", action="store_true",
                    help="with --speed-only: measure the 16 samples per pixel table again as well "
                    "(needs --suite and --frames16)")
    ap.add_argument("--curves", action="store_true",
                    help="with --speed-only: measure the progressive curves again as well")
    a = ap.parse_args()
    if not a.suite and not a.speed_only:
        ap.error("--suite is required without --speed-only")
    if a.curves and not (a.speed_only and a.suite and a.frames):
        ap.error("--curves goes with --speed-only and needs --suite and --frames")
    if a.sixteen and not (a.speed_only and a.suite and a.frames16):
        ap.error("--sixteen goes with --speed-only and needs --suite and --frames16")
    tmp = tempfile.mkdtemp(prefix="fhd-report-")
    img_dir = os.path.join(a.docs, "images")
    os.makedirs(img_dir, exist_ok=True)
    data_path = os.path.join(a.docs, "benchmarks-data.json")
    curves_meta = None  # where the curves were measured, when not with the quality tables
    sixteen_meta = None  # where the 16 spp table was, likewise
    if a.speed_only:  # the quality figures, curves and images of the last full run
        with open(data_path) as f:
            old = json.load(f)
        table, table16, curves = old["quality"], old["quality_16spp"], old["curves"]
        quality_meta = old.get("meta", {}).get("quality") or header_of(a.docs)
        curves_meta = old.get("meta", {}).get("curves")
        sixteen_meta = old.get("meta", {}).get("sixteen")
        if a.curves:
            curves = measure_curves(a, tmp, img_dir)
            curves_meta = "this run"
        if a.sixteen:
            table16 = measure_16spp(a, tmp)
            sixteen_meta = "this run"
    else:
        systems = ["noisy"] + [v[0] for v in VARIANTS] + (["OIDN"] if a.oidn_python else [])
        table = {}
        for scene in SCENES:
            d = os.path.join(a.suite, scene)
            ref_path, spp = find_ref(d)
            ref = read_rgb(ref_path, "ViewLayer.Combined")
            noisy = os.path.join(d, "1spp_s0.exr")
            res = {"noisy": dict(metrics(read_rgb(noisy, "ViewLayer.Combined"), ref), ms=float("nan")),
                   "ref_spp": spp}
            outs = {}
            for name, args, _ in VARIANTS:
                out = os.path.join(tmp, f"{scene}-{len(outs)}.exr")
                ms = fhd(a.bin, [noisy], out, args)
                res[name] = dict(metrics(read_rgb(out, ""), ref), ms=ms)
                outs[name] = out
                print(f"{scene} {name}: {res[name]['ssim']:.4f}", file=sys.stderr, flush=True)
            if a.oidn_python:
                out = os.path.join(tmp, f"{scene}-oidn.exr")
                ms = oidn(a.oidn_python, [noisy], out)
                res["OIDN"] = dict(metrics(read_rgb(out, ""), ref), ms=ms)
                outs["OIDN"] = out
            for name in outs:
                res[name]["luminance_ratio"] = luminance_ratio(read_rgb(outs[name], ""), ref)
            res["noisy"]["luminance_ratio"] = luminance_ratio(read_rgb(noisy, "ViewLayer.Combined"), ref)
            table[scene] = res
            x, y, w, h = CROPS[scene]
            tiles = [read_rgb(noisy, "ViewLayer.Combined"), read_rgb(outs["fhdenoise"], "")]
            if "OIDN" in outs:
                tiles.append(read_rgb(outs["OIDN"], ""))
            tiles.append(ref)
            write_png(os.path.join(img_dir, f"crops_{scene}.png"), [srgb(t[y:y + h, x:x + w]) for t in tiles])

        table16 = measure_16spp(a, tmp)
        curves = measure_curves(a, tmp, img_dir)
        quality_meta = None  # this run's, below
    # Speed: the bundled 1280x720 stack, both kernel sets in one process; then the memory of
    # a 4K and an 8K pass (the stack resampled), one run each.
    speed = {}
    def bench(args):
        out = run([a.bin, "bench", *args, "--json", "-"])
        return json.loads(out.strip().splitlines()[-1])
    speed["720p"] = bench(["--runs", str(a.bench_runs), "--compare-kernels"])
    speed["720p_previous"] = bench(["--runs", str(a.bench_runs), "--baseline", "previous"])
    if a.oidn_python:  # OIDN on the same stack, in the same session
        stack = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "data", "bench",
                             "room_1280x720.exr")
        times = [oidn(a.oidn_python, [stack], os.path.join(tmp, "oidn-720p.exr"))
                 for _ in range(a.bench_runs)]
        speed["720p_oidn_ms"] = {"min": min(times), "median": statistics.median(times),
                                 "max": max(times)}
    speed["720p_shared"] = bench(["--runs", str(a.bench_runs), "--compare-kernels",
                                  "--descriptor-source", "shared"])
    print("bench 1280x720 done", file=sys.stderr, flush=True)
    for size in ["3840x2160", "7680x4320"]:
        speed[size] = bench(["--size", size, "--runs", "1"])
        print(f"bench {size} done", file=sys.stderr, flush=True)

    cpu, ncpu, devices, version = machine(a.bin)
    this_run = {"date": str(datetime.date.today()),
                "lines": [f"- machine: {cpu}, {ncpu} cores, {platform.system()} {platform.release()}",
                          f"- {version}; OpenCL devices:", "", "```", devices, "```"],
                "oidn_status": a.oidn_status or "not run"}
    quality_meta = quality_meta or this_run
    if curves_meta == "this run":
        curves_meta = this_run
    if a.speed_only and sixteen_meta == "this run":
        sixteen_meta = this_run
    meta = {"quality": quality_meta, "speed": this_run}
    if curves_meta:
        meta["curves"] = curves_meta
    if a.speed_only and sixteen_meta:
        meta["sixteen"] = sixteen_meta
    with open(data_path, "w") as f:
        json.dump({"quality": table, "quality_16spp": table16, "curves": curves, "speed": speed,
                   "meta": meta}, f, indent=1)
    # The systems as the tables hold them (noisy, the variants, OIDN when it ran).
    systems = [k for k in next(iter(table.values())) if k != "ref_spp"]
    have_oidn = "OIDN" in systems
    L = ["# Benchmarks", ""]
    if quality_meta is this_run:
        L += [f"Written by `bench/run_all.sh` on {this_run['date']}; do not edit by hand.", ""]
    else:  # a speed-only run: both machines named
        what = "the crops" if curves_meta else "the crops and the curves"
        tables = "the 1 spp tables" if sixteen_meta else "the quality tables"
        L += [f"Written by `bench/run_all.sh` on {quality_meta['date']} ({tables}, the "
              f"per-scene times, {what}), on this machine:", ""]
    L += quality_meta["lines"]
    if quality_meta is not this_run:
        if curves_meta and curves_meta is not this_run:
            L += ["", f"The progressive curves by `bench/run_all.sh --speed-only --curves` on "
                  f"{curves_meta['date']}, on this machine:", ""] + curves_meta["lines"]
        if sixteen_meta and sixteen_meta is not this_run:
            L += ["", f"The 16 samples per pixel table by `bench/run_all.sh --speed-only --sixteen` "
                  f"on {sixteen_meta['date']}, on this machine:", ""] + sixteen_meta["lines"]
        parts = ["the Speed section"] + (["the progressive curves"] if curves_meta is this_run else []) + (
            ["the 16 samples per pixel table"] if sixteen_meta is this_run else [])
        flags = (" --curves" if curves_meta is this_run else "") + (" --sixteen" if sixteen_meta is this_run else "")
        stands = ("the filter's output at 1 spp is the same to the bit as the full run's, so its 1 spp "
                  "figures stand" if sixteen_meta else "the filter's output for one input is the same "
                  "to the bit as the full run's, so its quality figures stand")
        what_now = ", ".join(parts[:-1]) + " and " + parts[-1] if len(parts) > 1 else parts[0]
        L += ["", f"{what_now[0].upper() + what_now[1:]} by "
              f"`bench/run_all.sh --speed-only{flags}` on {this_run['date']}, "
              f"on this machine ({stands}):", ""] + this_run["lines"] + [
              "", "Do not edit by hand."]
    L += ["",
          "- metrics as [quality.md](quality.md) defines them (SSIM and PSNR on clamped sRGB, "
          "relMSE on linear values), computed with scikit-image's SSIM",
          f"- Intel Open Image Denoise: {quality_meta['oidn_status']}", "",
          "## Every system on every scene, 1 sample per pixel", "",
          "SSIM, higher is better (relMSE below it, lower is better). Columns after `fhdenoise` "
          "change one choice from its defaults:", ""]
    for name, args, what in VARIANTS[1:]:
        if name in systems:
            L.append(f"- **{name}** (`{args}`): {what}")
    L += ["", "| scene | " + " | ".join(systems) + " |", "|---" * (len(systems) + 1) + "|"]
    for scene, res in table.items():
        L.append(f"| {scene} ({res['ref_spp']} spp ref) | " +
                 " | ".join(f"{res[s]['ssim']:.3f}<br>{res[s]['relmse']:.3g}" for s in systems) + " |")
    means = {s: (np.mean([r[s]["ssim"] for r in table.values()]),
                 np.mean([r[s]["relmse"] for r in table.values()]),
                 np.mean([r[s]["psnr"] for r in table.values()])) for s in systems}
    L.append("| **mean** | " + " | ".join(f"**{means[s][0]:.3f}**<br>{means[s][1]:.3g}" for s in systems) + " |")
    L += ["", "PSNR (dB):", "", "| scene | " + " | ".join(systems) + " |", "|---" * (len(systems) + 1) + "|"]
    for scene, res in table.items():
        L.append(f"| {scene} | " + " | ".join(f"{res[s]['psnr']:.2f}" for s in systems) + " |")
    L.append("| **mean** | " + " | ".join(f"**{means[s][2]:.2f}**" for s in systems) + " |")
    L += ["", "Energy: the output's mean luminance over the reference's (1 is exact; the outlier "
          "clamp of the previous defaults darkens the interiors):", "",
          "| scene | " + " | ".join(systems) + " |", "|---" * (len(systems) + 1) + "|"]
    for scene, res in table.items():
        L.append(f"| {scene} | " + " | ".join(f"{res[s]['luminance_ratio']:.3f}" for s in systems) + " |")
    if table16:
        sys16 = list(next(iter(table16.values())))
        L += ["", "## 16 samples per pixel", "",
              "One 16-sample frame per scene (seed 116: the interiors' shipped frames, the others "
              "rendered by `bench/render_frames.sh SCENE 16spp` with the suite's settings), SSIM (relMSE). "
              "Columns after `fhdenoise` change one choice from its defaults: " +
              "; ".join(f"**{n}** (`{o}`)" for n, o in SYSTEMS_16[1:]) + ".", "",
              "| scene | " + " | ".join(sys16) + " |", "|---" * (len(sys16) + 1) + "|"]
        for scene, res in table16.items():
            L.append(f"| {scene} | " + " | ".join(f"{res[s]['ssim']:.3f}<br>{res[s]['relmse']:.3g}" for s in sys16) + " |")
        m16 = {s: (np.mean([r[s]["ssim"] for r in table16.values()]),
                   np.mean([r[s]["relmse"] for r in table16.values()])) for s in sys16}
        L.append("| **mean** | " + " | ".join(f"**{m16[s][0]:.3f}**<br>{m16[s][1]:.3g}" for s in sys16) + " |")
    timed = [s for s in systems if s != "noisy"]
    L += ["", "Time per frame in ms, one run each (fhdenoise: the engine pass it reports, upload "
          "to download, kernel build excluded; OIDN: the `pyoidn.denoise` call, CPU). Speed "
          "is measured properly, with medians, by `fhdenoise bench`; these are for scale only:", "",
          "| scene | " + " | ".join(timed) + " |", "|---" * (len(timed) + 1) + "|"]
    for scene, res in table.items():
        L.append(f"| {scene} | " + " | ".join(f"{res[s]['ms']:.0f}" for s in timed) + " |")
    L += ["", "## Crops", "", "Noisy input, fhdenoise, " + ("OIDN, " if have_oidn else "") +
          "reference, left to right (sRGB, clamped).", ""]
    for scene in table:
        L += [f"**{scene}**", "", f"![{scene}](images/crops_{scene}.png)", ""]
    if curves:
        L += ["## Progressive accumulation", "",
              "relMSE (SSIM) against the reference as one-sample frames accumulate (frames "
              "rendered by `bench/render_frames.sh`, seeds 0..N-1): the plain running mean, "
              "fhdenoise `--progressive` with its defaults, and OIDN on the running mean.", ""]
        for scene, rows in curves.items():
            keys = [k for k in rows[0] if k != "spp"]
            L += [f"**{scene}**", "", f"![{scene}](images/progressive_{scene}.png)", "",
                  "| spp | " + " | ".join(keys) + " |", "|---" * (len(keys) + 1) + "|"]
            for r in rows:
                L.append(f"| {r['spp']} | " + " | ".join(f"{r[k]['relmse']:.4f} ({r[k]['ssim']:.3f})" for k in keys) + " |")
            L.append("")
    b = speed["720p"]
    stages = sorted(b["stages_ms"])
    # The coarse level's device time: its stages ("coarse: filter", ...) by their medians.
    coarse_ms = lambda r: sum(v["median"] for k, v in r["stages_ms"].items()
                              if k.startswith("coarse"))
    L += ["## Speed", "",
          f"`fhdenoise bench --runs {b['runs']} --compare-kernels`: the bundled 1280x720 stack "
          f"({b['planes']} planes, radius 10, every default), {b['device']}, "
          f"{b['compute_units']} compute units; the fast and the naive kernels in one process, "
          "runs interleaved. Median (min to max) in ms:", "",
          "| stage | fast | naive |", "|---|---|---|"]
    fmt = lambda x: f"{x['median']:.1f} ({x['min']:.1f} to {x['max']:.1f})"
    L.append(f"| **engine pass** | **{fmt(b['engine_ms'])}** | **{fmt(b['naive']['engine_ms'])}** |")
    for st in sorted(set(stages) | set(b["naive"]["stages_ms"])):
        f1 = fmt(b["stages_ms"][st]) if st in b["stages_ms"] else "-"
        f2 = fmt(b["naive"]["stages_ms"][st]) if st in b["naive"]["stages_ms"] else "-"
        L.append(f"| {st} | {f1} | {f2} |")
    # The host's steps of the same pass (wall clock; the rest of the pass is the device's).
    hf, hn = b.get("host_ms", {}), b["naive"].get("host_ms", {})
    for st in sorted(set(hf) | set(hn)):
        f1 = fmt(hf[st]) if st in hf else "-"
        f2 = fmt(hn[st]) if st in hn else "-"
        L.append(f"| host: {st} | {f1} | {f2} |")
    g = b["agreement"]
    L += ["", f"- fast against naive: **{b['speedup']:.2f}x** faster; results agree: largest "
          f"difference {g['max_abs']:.3g}, {100 * g['fraction_over']:.4f}% of the values more than "
          f"1e-4 apart (at most {100 * g['allowed_fraction']:.1f}% allowed).",
          "- The fast kernels approximate nothing: they compute the same tests in another order "
          "of operations (no square roots in the geometric tests, a polynomial e^{-i theta}); "
          "the `naive kernels` column above differs from `fhdenoise` by at most "
          f"{max(abs(t['fhdenoise']['ssim'] - t['naive kernels']['ssim']) for t in table.values()):.2g}"
          " SSIM on any scene."]
    bp = speed["720p_previous"]
    L += [f"- Against the previous defaults (`fhdenoise bench --runs {bp['runs']} --baseline "
          f"previous`, interleaved runs in one process): engine pass "
          f"{bp['engine_ms']['median']:.0f} ms against {bp['baseline']['engine_ms']['median']:.0f}"
          f" ms, **{bp['ratio_to_baseline']:.2f}x** the time" +
          (f"; run by run (each run over the baseline's beside it) "
           f"{bp['paired_ratio']['median']:.2f}x, {bp['paired_ratio']['min']:.2f}x to "
           f"{bp['paired_ratio']['max']:.2f}x" if "paired_ratio" in bp else "") +
          "; coarse level "
          f"{coarse_ms(bp):.0f} ms, pixel filter "
          f"{bp['stages_ms'].get('pixel filter', {}).get('median', 0):.0f} ms, merge "
          f"{bp['stages_ms'].get('merge', {}).get('median', 0):.0f} ms."]
    if "720p_oidn_ms" in speed:
        o = speed["720p_oidn_ms"]
        L += [f"- Intel Open Image Denoise on the same stack in the same session (`pyoidn.denoise`, "
              f"CPU, {a.bench_runs} runs): median {o['median']:.0f} ms ({o['min']:.0f} to "
              f"{o['max']:.0f}); fhdenoise's default pass takes "
              f"**{bp['engine_ms']['median'] / o['median']:.2f}x** OIDN's time."]
    sh = speed["720p_shared"]
    dss = [t["shared"]["ssim"] - t["fhdenoise"]["ssim"] for t in table.values()]
    L += [f"- The one approximation with an option, `--descriptor-source shared` (one descriptor "
          "on the beauty's luminance for every plane, column `shared` above; the fast kernels "
          "then test it with the geometry, once per tap): engine pass "
          f"{sh['engine_ms']['median']:.0f} ms against {b['engine_ms']['median']:.0f} ms, "
          f"{b['engine_ms']['median'] / sh['engine_ms']['median']:.2f}x (descriptor "
          f"{sh['stages_ms']['descriptor']['median']:.0f} ms, filter "
          f"{sh['stages_ms']['filter']['median']:.0f} ms), {sh['speedup']:.2f}x the naive kernels "
          f"with the same option; SSIM against the exact filter {min(dss):+.4f} to "
          f"{max(dss):+.4f} per scene, mean {np.mean(dss):+.4f} (the allowance is 0.005)."]
    for size in ["3840x2160", "7680x4320"]:
        r = speed[size]
        L.append(f"- {size}: engine pass {r['engine_ms']['median']:.0f} ms in {r['tiles']} "
                 f"band(s), {r['device_bytes'] / 2**20:.0f} MiB of device buffers, peak host "
                 f"memory {r['peak_host_bytes'] / 2**30:.2f} GiB (PoCL's buffers are host memory "
                 "and count in it).")
    L += ["- No GPU was at hand for these figures; docs/speed.md says what runs on one.", ""]
    if have_oidn:
        L += ["## Where fhdenoise loses", ""]
        for label, tab in [("1 spp", table), ("16 spp", table16)]:
            for scene, res in tab.items():
                d = res["OIDN"]["ssim"] - res["fhdenoise"]["ssim"]
                L.append(f"- {scene}, {label}: OIDN {res['OIDN']['ssim']:.3f} against fhdenoise "
                         f"{res['fhdenoise']['ssim']:.3f} SSIM ({'+' if d >= 0 else ''}{d:.3f} for "
                         f"OIDN); relMSE {res['OIDN']['relmse']:.3g} against "
                         f"{res['fhdenoise']['relmse']:.3g}.")
        L.append("")
    with open(os.path.join(a.docs, "benchmarks.md"), "w") as f:
        f.write("\n".join(L) + "\n")
    print(f"wrote {a.docs}/benchmarks.md", file=sys.stderr)

if __name__ == "__main__":
    main()
