#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# The Open Job Description template run by a real scheduler: installs openjd-cli (PyPI) into
# a virtual environment, checks farm/fhdenoise.openjd.yaml, runs it over a 6-frame sequence
# in chunks of 2, and requires every output to equal a direct single-process run bit for bit.
set -euo pipefail
src=$1 build=$2 bin=$3
venv="$build/openjd-venv"
if [ ! -x "$venv/bin/openjd" ]; then
  /usr/bin/python3 -m venv "$venv"
  "$venv/bin/pip" install -q --disable-pip-version-check openjd-cli
fi
"$venv/bin/openjd" --version
"$venv/bin/openjd" check "$src/farm/fhdenoise.openjd.yaml"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
for k in 1 2 3 4 5 6; do
  cp "$src/data/frames/room_frame_s$((k - 1)).exr" "$work/in.$(printf %04d $k).exr"
done
log=$("$venv/bin/openjd" run "$src/farm/fhdenoise.openjd.yaml" \
  -p InputPattern="$work/in.####.exr" -p OutputPattern="$work/farm.####.exr" \
  -p FirstFrame=1 -p LastFrame=6 -p ChunkSize=2 -p Fhdenoise="$bin" 2>&1) ||
  { echo "$log"; echo "FAIL: openjd run"; exit 1; }
grep -q "Chunks run: 3" <<<"$log" || { echo "$log"; echo "FAIL: expected 3 chunks"; exit 1; }
"$bin" "$work/in.####.exr" -o "$work/direct.####.exr" --frames 1-6 >/dev/null
for k in 0001 0002 0003 0004 0005 0006; do
  [ -s "$work/farm.$k.exr" ] || { echo "FAIL: no farm.$k.exr"; exit 1; }
  cmp "$work/farm.$k.exr" "$work/direct.$k.exr" || { echo "FAIL: frame $k differs"; exit 1; }
done
echo "ok: 6 frames in 3 chunks, identical to a direct run"
