#!/usr/bin/python3
# SPDX-License-Identifier: Apache-2.0
# `fhdenoise compare` against scikit-image (Debian python3-skimage) on the suite crops:
# SSIM within 1e-3, PSNR within 0.01 dB, relMSE within 1e-6 relative.
import json, subprocess, sys, os
sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "bench"))
from quality import metrics, read_rgb

fhd, data = sys.argv[1], sys.argv[2]
pairs = [("room_1spp_s0", "room_ref1024"), ("cornell-box_1spp_s0", "cornell-box_ref1024"),
         ("veach-mis_1spp_s0", "veach-mis_ref8192"), ("room_ref1024", "cornell-box_ref1024")]
bad = 0
for t, r in pairs:
    tp, rp = f"{data}/crops/{t}.exr", f"{data}/crops/{r}.exr"
    ours = json.loads(subprocess.run([fhd, "compare", "--json", tp, rp], check=True,
                                     capture_output=True, text=True).stdout)["metrics"]
    ref = metrics(read_rgb(tp, "ViewLayer.Combined"), read_rgb(rp, "ViewLayer.Combined"))
    ok = (abs(ours["ssim"] - ref["ssim"]) <= 1e-3 and abs(ours["psnr"] - ref["psnr"]) <= 0.01
          and abs(ours["relmse"] - ref["relmse"]) <= 1e-6 * max(1.0, ref["relmse"]))
    bad += not ok
    print(f"{'ok  ' if ok else 'FAIL'} {t} vs {r}: SSIM {ours['ssim']:.6f} / skimage {ref['ssim']:.6f}, "
          f"PSNR {ours['psnr']:.4f} / {ref['psnr']:.4f}, relMSE {ours['relmse']:.6g} / {ref['relmse']:.6g}")
sys.exit(1 if bad else 0)
