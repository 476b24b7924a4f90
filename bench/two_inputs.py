#!/usr/bin/python3
# SPDX-License-Identifier: Apache-2.0
# Two inputs of one frame (two independent halves A and B of its samples), measured against
# the one input that is their mean (docs/quality.md, "Two inputs"): fhdenoise on A, B and
# the mean M for a few filter strengths F_k, and OIDN on M (bench/oidn.py, in the venv of
# bench/run_all.sh). Scored: F_k(M); (F_k(A) + F_k(B)) / 2; and F_k(M) with k chosen per
# pixel by the halves' cross error, smoothed by a Gaussian of sigma 1 to 8 pixels:
#   E_k = S[((F_k(A) - B)^2 + (F_k(B) - A)^2) / 2 - (A - B)^2 / 2 - (F_k(A) - F_k(B))^2 / 4]
# on the luminance over (|F(M)|^2 + 0.01): the squared bias plus half the variance of F_k(M),
# up to a term common to every k (Rousselle et al. 2013; Bitterli et al. 2016).
# Prints one JSON object {scene: {variant: metrics}}.
#   bench/two_inputs.py SCENE A.exr B.exr REF.exr SPP_PER_HALF WORKDIR [--bin build/fhdenoise]
import argparse, json, os, shlex, subprocess, sys
import numpy as np
import OpenImageIO as oiio
from scipy.ndimage import gaussian_filter
from quality import metrics, read_rgb

HERE = os.path.dirname(os.path.abspath(__file__))
OIDN = [os.path.join(os.environ.get("XDG_CACHE_HOME", os.path.expanduser("~/.cache")),
                     "fhdenoise/venv-bench/bin/python"), os.path.join(HERE, "oidn.py")]
CANDIDATES = {"d": "", "g": "--similarity geometry", "r5": "--radius 5", "t1": "--tau-d 1"}
# Cycles writes a light pass as the sum of colour x light over the sum of colour: the mean
# of two renders is formed the same way, so that mean colour x mean light is the mean
# contribution (a plain mean is not, where the colour changes between the two).
PAIRS = {"DiffDir": "DiffCol", "DiffInd": "DiffCol", "GlossDir": "GlossCol",
         "GlossInd": "GlossCol", "TransDir": "TransCol", "TransInd": "TransCol"}

def read_all(p):
    inp = oiio.ImageInput.open(p)
    if inp is None:
        sys.exit(f"{p}: {oiio.geterror()}")
    spec = inp.spec()
    px = np.asarray(inp.read_image(oiio.FLOAT))
    inp.close()
    return spec, px

def write_mean(a, b, out, spp):
    sa, pa = read_all(a)
    sb, pb = read_all(b)
    names = list(sa.channelnames)
    if names != list(sb.channelnames):
        sys.exit(f"{a} and {b} have different channels")
    m = (pa + pb) / 2
    for i, c in enumerate(names):
        layer = c.split(".")[-2]
        if layer in ("Depth", "Position"):  # sample 0's, as a renderer writes them
            m[..., i] = pa[..., i]
        if layer in PAIRS:
            j = names.index(c.replace(layer, PAIRS[layer]))
            s = pa[..., j] + pb[..., j]
            w = np.where(s > 0, s, 1.0)
            m[..., i] = np.where(s > 0, (pa[..., j] * pa[..., i] + pb[..., j] * pb[..., i]) / w, m[..., i])
    sa.attribute("cycles.ViewLayer.samples", str(spp))
    o = oiio.ImageOutput.create(out + ".tmp.exr")
    o.open(out + ".tmp.exr", sa)
    o.write_image(m.astype(np.float32))
    o.close()
    os.rename(out + ".tmp.exr", out)

def lum(x):
    return 0.2126 * x[..., 0] + 0.7152 * x[..., 1] + 0.0722 * x[..., 2]

def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("scene")
    ap.add_argument("a")
    ap.add_argument("b")
    ap.add_argument("ref")
    ap.add_argument("spp", type=int, help="samples per pixel of each half")
    ap.add_argument("work")
    ap.add_argument("--bin", default="build/fhdenoise")
    o = ap.parse_args()
    os.makedirs(o.work, exist_ok=True)
    ref = read_rgb(o.ref, "ViewLayer.Combined")
    m_path = os.path.join(o.work, f"{o.scene}-M.exr")
    if not os.path.exists(m_path):
        write_mean(o.a, o.b, m_path, 2 * o.spp)
    A, B, M = (read_rgb(p, "ViewLayer.Combined") for p in (o.a, o.b, m_path))

    def run(inp, out, args, spp):
        if not os.path.exists(out):
            subprocess.run([o.bin, inp, "-o", out, "--no-passthrough", "--spp", str(spp)] +
                           shlex.split(args), check=True, stdout=subprocess.DEVNULL)
        return read_rgb(out, "")

    F = {k: {h: run(p, os.path.join(o.work, f"{o.scene}-{k}-{h}.exr"), args, s)
             for h, p, s in (("A", o.a, o.spp), ("B", o.b, o.spp), ("M", m_path, 2 * o.spp))}
         for k, args in CANDIDATES.items()}
    oidn_out = os.path.join(o.work, f"{o.scene}-oidn.exr")
    if not os.path.exists(oidn_out):
        subprocess.run(OIDN + [m_path, oidn_out], check=True, stdout=subprocess.DEVNULL)
    res = {"noisy": metrics(M, ref), "oidn": metrics(read_rgb(oidn_out, ""), ref)}
    for k in CANDIDATES:
        res[k] = metrics(F[k]["M"], ref)
        res[k + "-halves"] = metrics((F[k]["A"] + F[k]["B"]) / 2, ref)
    norm = lum(F["d"]["M"]) ** 2 + 0.01
    outs = {"noisy": M, **{k: F[k]["M"] for k in CANDIDATES}}
    err = {"noisy": lum(A - B) ** 2 / 4 / norm}  # Var(M) - Var(B), the common term's offset
    for k in CANDIDATES:
        cross = (lum(F[k]["A"] - B) ** 2 + lum(F[k]["B"] - A) ** 2) / 2
        err[k] = (cross - lum(A - B) ** 2 / 2 - lum(F[k]["A"] - F[k]["B"]) ** 2 / 4) / norm
    pools = {"all": list(outs), "dg": ["d", "g"], "dweak": ["d", "r5", "t1"], "nd": ["noisy", "d"]}
    for sig in (1, 2, 4, 8):
        for name, pool in pools.items():
            pick = np.argmin(np.stack([gaussian_filter(err[k], sig) for k in pool]), axis=0)
            out = np.zeros_like(M)
            for i, k in enumerate(pool):
                out[pick == i] = outs[k][pick == i]
            r = metrics(out, ref)
            r["share"] = [float((pick == i).mean()) for i in range(len(pool))]
            res[f"sel-{name}-s{sig}"] = r
    print(json.dumps({o.scene: res}))

if __name__ == "__main__":
    main()
