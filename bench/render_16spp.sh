#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Renders a 16-sample frame of a directly lit suite scene with Blender (Debian's `blender`)
# into a cache folder outside the repository, as the interiors ship theirs (seed 116, sample
# index 0 included, so Depth and Position are written):
#   bench/render_16spp.sh SCENE [CACHE]   ->  CACHE/SCENE/16spp_s0.exr
# SCENE: room, room-dof, room-motion, cornell-box, veach-mis. An existing frame is kept.
set -euo pipefail
scene=$1
cache=${2:-${XDG_CACHE_HOME:-$HOME/.cache}/fhdenoise/frames16}
tools=${FHD_RENDER_TOOLS:-$(cd "$(dirname "$0")/.." && pwd)/../shared/tools/render}
command -v blender >/dev/null || { echo "render_16spp: needs blender (apt-get install blender)" >&2; exit 69; }
[ -d "$tools" ] || { echo "render_16spp: no render scripts at $tools (set FHD_RENDER_TOOLS)" >&2; exit 66; }
case $scene in
  room) script=(render_scene.py --res 640x360) ;;
  room-dof) script=(render_scene.py --res 640x360 --dof) ;;
  room-motion) script=(render_scene.py --res 640x360 --motion-blur) ;;
  cornell-box) script=(mitsuba_to_blender.py --xml "$tools/scenes/$scene/scene.xml" --width 512) ;;
  veach-mis) script=(mitsuba_to_blender.py --xml "$tools/scenes/$scene/scene.xml" --width 640) ;;
  *) echo "render_16spp: unknown scene $scene" >&2; exit 64 ;;
esac
out="$cache/$scene"
mkdir -p "$out"
f="$out/16spp_s0.exr"
[ -s "$f" ] && { echo "$f"; exit 0; }
blender -b --factory-startup -P "$tools/${script[0]}" -- "${script[@]:1}" --half --lean \
  --threads "$(nproc)" --spp 16 --seed 116 --sample-offset 0 --out "$f.tmp.exr" \
  >"$out/render.log" 2>&1 || { echo "render_16spp: blender failed, see $out/render.log" >&2; exit 70; }
mv "$f.tmp.exr" "$f"
echo "$f"
