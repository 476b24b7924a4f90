#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Runs every quality benchmark and rewrites docs/benchmarks.md and docs/images/:
#   bash bench/run_all.sh [SUITE_DIR]
#   bash bench/run_all.sh --speed-only   # the Speed section alone (a few minutes): the kernels
#                                        # changed, the filter's output did not
#   bash bench/run_all.sh --speed-only --curves [SUITE_DIR]   # and the progressive curves:
#                                        # --progressive changed, one input's filter did not
#   bash bench/run_all.sh --speed-only [--curves] --sixteen [SUITE_DIR]   # and the 16 spp
#                                        # table: the filter changed from 8 spp, not at 1 spp
# Installs what it needs (Debian: the build deps, blender, python3-matplotlib; PyPI: pyoidn in
# a virtual environment), builds fhdenoise, renders 64 one-sample frames of room and
# cornell-box and a 16-sample frame of each directly lit scene into a cache outside the
# repository (bench/render_frames.sh; about 6 minutes the first time),
# then runs bench/report.py. Takes about 30 minutes on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/.."
speed_only=0 curves=0 sixteen=0
[ "${1:-}" = --speed-only ] && { speed_only=1; shift; }
[ $speed_only = 1 ] && [ "${1:-}" = --curves ] && { curves=1; shift; }
[ $speed_only = 1 ] && [ "${1:-}" = --sixteen ] && { sixteen=1; shift; }
partial=$((curves + sixteen))  # a speed-only run that measures some quality figures again
suite=${1:-${FHD_SUITE:-data/suite}}
[ $speed_only = 1 ] && [ $partial = 0 ] || [ -d "$suite/room" ] ||
  { echo "run_all: no scene suite at $suite (pass its folder)" >&2; exit 66; }
bash scripts/install-deps.sh
SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO=sudo
pkgs="blender python3-matplotlib python3-venv"
[ $speed_only = 1 ] && [ $partial = 0 ] && pkgs="python3-matplotlib python3-venv"
for p in $pkgs; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" ||
    { $SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "$p"; }
done
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j"$(nproc)" >/dev/null
cache=${XDG_CACHE_HOME:-$HOME/.cache}/fhdenoise
venv=$cache/venv-bench
oidn_py="" oidn_status=""
if [ -x "$venv/bin/python" ] || /usr/bin/python3 -m venv --system-site-packages "$venv"; then
  if "$venv/bin/python" -c "import pyoidn" 2>/dev/null || "$venv/bin/pip" install -q pyoidn; then
    oidn_py=$venv/bin/python
    oidn_status="pyoidn $("$oidn_py" -c 'from importlib.metadata import version; print(version("pyoidn"))') (PyPI), CPU device, beauty + Denoising Albedo + Denoising Normal, hdr, quality high"
  else
    oidn_status="pyoidn could not be installed from PyPI on this machine, so OIDN is missing from every table"
  fi
fi
[ $speed_only = 1 ] && [ $partial = 0 ] &&
  exec /usr/bin/python3 bench/report.py --speed-only --bin build/fhdenoise \
    --oidn-python "$oidn_py" --oidn-status "$oidn_status" --docs docs
if [ $speed_only = 0 ] || [ $curves = 1 ]; then
  for scene in room cornell-box; do
    bash bench/render_frames.sh "$scene" 0 63 "$cache/frames" >/dev/null
  done
fi
if [ $speed_only = 0 ] || [ $sixteen = 1 ]; then
  for scene in room room-dof room-motion cornell-box veach-mis; do  # the interiors ship theirs
    bash bench/render_frames.sh "$scene" 16spp "$cache/frames16" >/dev/null
  done
fi
if [ $speed_only = 1 ]; then
  extra=()
  [ $curves = 1 ] && extra+=(--curves --frames "$cache/frames")
  [ $sixteen = 1 ] && extra+=(--sixteen --frames16 "$cache/frames16")
  exec /usr/bin/python3 bench/report.py --speed-only "${extra[@]}" --suite "$suite" \
    --bin build/fhdenoise --oidn-python "$oidn_py" --oidn-status "$oidn_status" --docs docs
fi
/usr/bin/python3 bench/report.py --suite "$suite" --frames "$cache/frames" \
  --frames16 "$cache/frames16" --bin build/fhdenoise \
  --oidn-python "$oidn_py" --oidn-status "$oidn_status" --docs docs
# Blender reads the output's view layers as the denoised images (needs blender, as above).
bash bench/blender_check.sh build/fhdenoise
