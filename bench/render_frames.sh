#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Renders independent one-sample frames of a suite scene with Blender (Debian's `blender`)
# into a cache folder outside the repository, for the progressive curve:
#   bench/render_frames.sh SCENE FIRST LAST [CACHE]   e.g. bench/render_frames.sh room 0 63
# SCENE: room, room-dof, room-motion (the generated scene) or cornell-box, veach-mis
# (Bitterli's, converted). Frame k is seed k; Depth and Position come from one sample-0
# render merged into every frame (Cycles writes them for sample 0 only). Existing frames
# are kept, so the script resumes.
#   bench/render_frames.sh SCENE 16spp [CACHE]   ->  CACHE/SCENE/16spp_s0.exr
# renders one 16-sample frame instead, as the interiors ship theirs (seed 116, sample index
# 0 included, so Depth and Position are its own).
#   bench/render_frames.sh SCENE halves8 [CACHE]  ->  CACHE/SCENE/8spp_A.exr, 8spp_B.exr
# renders the two halves of one 16-sample frame for bench/two_inputs.py: samples 0..7 of seed
# 300 and samples 8..15 of seed 301, B with A's Depth and Position. dining-room too.
set -euo pipefail
scene=$1 first=$2
if [ "$first" = 16spp ] || [ "$first" = halves8 ]; then
  last=-1 cache=${3:-${XDG_CACHE_HOME:-$HOME/.cache}/fhdenoise/frames16}
else
  last=$3 cache=${4:-${XDG_CACHE_HOME:-$HOME/.cache}/fhdenoise/frames}
fi
tools=${FHD_RENDER_TOOLS:-$(cd "$(dirname "$0")/.." && pwd)/../shared/tools/render}
command -v blender >/dev/null || { echo "render_frames: needs blender (apt-get install blender)" >&2; exit 69; }
[ -d "$tools" ] || { echo "render_frames: no render scripts at $tools (set FHD_RENDER_TOOLS)" >&2; exit 66; }
out="$cache/$scene"
mkdir -p "$out"
case $scene in
  room) script=(render_scene.py --res 640x360) ;;
  room-dof) script=(render_scene.py --res 640x360 --dof) ;;
  room-motion) script=(render_scene.py --res 640x360 --motion-blur) ;;
  cornell-box) script=(mitsuba_to_blender.py --xml "$tools/scenes/$scene/scene.xml" --width 512) ;;
  veach-mis|dining-room) script=(mitsuba_to_blender.py --xml "$tools/scenes/$scene/scene.xml" --width 640) ;;
  *) echo "render_frames: unknown scene $scene" >&2; exit 64 ;;
esac
render() {  # render OUT extra-options...
  local o=$1; shift
  blender -b --factory-startup -P "$tools/${script[0]}" -- "${script[@]:1}" --half --lean \
    --threads "$(nproc)" --out "$o.tmp.exr" "$@" >"$out/render.log" 2>&1 \
    || { echo "render_frames: blender failed, see $out/render.log" >&2; exit 70; }
  mv "$o.tmp.exr" "$o"
}
if [ "$first" = halves8 ]; then
  a="$out/8spp_A.exr" b="$out/8spp_B.exr"
  [ -s "$a" ] || render "$a" --spp 8 --seed 300 --sample-offset 0
  if [ ! -s "$b" ]; then
    render "$b.new.exr" --spp 8 --seed 301 --sample-offset 8
    /usr/bin/python3 "$tools/merge_data_passes.py" "$a" "$b.new.exr" >/dev/null
    mv "$b.new.exr" "$b"
  fi
  echo "$a $b"
  exit 0
fi
if [ "$first" = 16spp ]; then
  f="$out/16spp_s0.exr"
  [ -s "$f" ] || render "$f" --spp 16 --seed 116 --sample-offset 0
  echo "$f"
  exit 0
fi
[ -s "$out/data.exr" ] || render "$out/data.exr" --spp 1 --seed 0 --sample-offset 0
for k in $(seq "$first" "$last"); do
  f="$out/1spp_s$k.exr"
  [ -s "$f" ] && continue
  render "$f.new.exr" --spp 1 --seed "$k"
  /usr/bin/python3 "$tools/merge_data_passes.py" "$out/data.exr" "$f.new.exr" >/dev/null
  mv "$f.new.exr" "$f"
  echo "$f"
done
