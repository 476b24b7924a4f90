#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Blender reads what fhdenoise writes: the two-view-layer crop is denoised, then Blender's
# compositor (an Image node per view layer, bench/blender_reads_output.py) reads the output,
# and what it sees must equal the denoised channels and differ from the noisy input.
# Optional: needs Debian's blender; exits 77 (skipped) without it.
# Usage: bench/blender_check.sh [FHDENOISE]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
exe=${1:-$root/build/fhdenoise}
command -v blender > /dev/null || { echo "blender_check: blender is not installed: skipped"; exit 77; }
d=$(mktemp -d)
trap 'rm -rf "$d"' EXIT
in=$root/data/crops/two_view_layers_1spp_s0.exr
"$exe" "$in" -o "$d/out.exr" > /dev/null
for layer in ViewLayer BG; do
  blender -b --factory-startup -P "$root/bench/blender_reads_output.py" -- \
    "$d/out.exr" "$layer" "$d/seen_$layer.exr" 96x64 > "$d/blender_$layer.log" 2>&1 \
    || { cat "$d/blender_$layer.log" >&2; exit 1; }
  /usr/bin/python3 - "$d/seen_$layer.exr" "$d/out.exr" "$in" "$layer" <<'PY'
import sys
import numpy as np
import OpenImageIO as oiio
seen_path, out_path, in_path, layer = sys.argv[1:]
seen = oiio.ImageBuf(seen_path).get_pixels(oiio.FLOAT)[:, :, :3]
def combined(path):
    i = oiio.ImageInput.open(path)
    s = i.spec()
    px = i.read_image(oiio.FLOAT)
    return px[:, :, [s.channelindex(f"{layer}.Combined.{c}") for c in "RGB"]]
out, noisy = combined(out_path), combined(in_path)
to_out, to_noisy = np.abs(seen - out).max(), np.abs(seen - noisy).max()
print(f"{layer}.Combined as Blender reads it: max |difference| {to_out:g} from the denoised "
      f"output, {to_noisy:g} from the noisy input")
sys.exit(0 if to_out <= 1e-3 and to_noisy > 0.1 else 1)
PY
done
echo "blender_check: Blender reads both view layers' Combined as the denoised images"
