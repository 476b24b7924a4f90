#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# The Blender add-on denoises each saved frame in place: a tiny scene rendered headless with
# Debian's blender, through the Python module and through the command line. Optional:
# exits 77 (skipped) without blender.  Usage: addon.sh FHDENOISE [MODULE_DIR]
set -euo pipefail
exe=$(realpath "$1") moddir=${2:-}
root=$(cd "$(dirname "$0")/../.." && pwd)
command -v blender > /dev/null || { echo "addon: blender is not installed: skipped"; exit 77; }
for how in module cli; do
  [ "$how" = module ] && [ -z "$moddir" ] && continue
  d=$(mktemp -d)
  PYTHONPATH="$root/integrations/blender${moddir:+:$moddir}" blender -b --factory-startup \
    -P "$root/tests/blender/render_with_addon.py" -- "$d" "$how" "$exe" > "$d/log" 2>&1 \
    || { cat "$d/log"; exit 1; }
  grep -q "fhdenoise: denoised .*frame_0001.exr ($([ $how = module ] && echo module || echo command line))" "$d/log" \
    || { cat "$d/log"; echo "FAIL ($how): the add-on did not denoise the frame"; exit 1; }
  "$exe" info --json "$d/frame_0001.exr" | /usr/bin/python3 -c \
    "import json,sys; d=json.load(sys.stdin); assert d['denoised']==['ViewLayer.Combined'], d['denoised']"
  grep -q 'fhdenoise:params.*radius=6' <<<"$(oiiotool --info -v "$d/frame_0001.exr")" \
    || { echo "FAIL ($how): the add-on's radius did not reach the filter"; exit 1; }
  echo "ok ($how): the saved frame was denoised in place"
done
