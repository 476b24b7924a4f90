#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# A long sequence on a farm survives a killed worker: 1000 small frames through
# farm/fhdenoise.openjd.yaml with openjd-cli in chunks of 100; one chunk's fhdenoise is
# killed with SIGKILL mid-sequence; the job is run again. Every output must then be present
# and read back whole, and no frame may be computed twice: the second run's JSON reports
# skip exactly the frames the first run had finished. Prints the figures for docs/farm.md.
# Usage: killed_worker.sh SOURCE_DIR BUILD_DIR FHDENOISE
set -euo pipefail
src=$(realpath "$1") build=$(realpath "$2") bin=$(realpath "$3")
venv="$build/openjd-venv"
if [ ! -x "$venv/bin/openjd" ]; then
  /usr/bin/python3 -m venv "$venv"
  "$venv/bin/pip" install -q --disable-pip-version-check openjd-cli
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
oiiotool "$src/data/frames/room_frame_s0.exr" --cut 16x16+40+40 -o "$work/seed.exr"
for k in $(seq 1 1000); do cp "$work/seed.exr" "$work/in.$(printf %04d "$k").exr"; done
mkdir -p "$work/r1" "$work/r2"
job() {  # report folder
  "$venv/bin/openjd" run "$src/farm/fhdenoise.openjd.yaml" \
    -p InputPattern="$work/in.####.exr" -p OutputPattern="$work/out.####.exr" \
    -p FirstFrame=1 -p LastFrame=1000 -p ChunkSize=100 -p Fhdenoise="$bin" \
    -p Device=cpu -p ReportFolder="$1" -p ExtraArgs="--radius 3"
}
t0=$(date +%s.%N)
job "$work/r1" > "$work/run1.log" 2>&1 &
runner=$!
# Kill the fourth chunk's process (frames 301-400) once it is halfway through.
until [ -e "$work/out.0350.exr" ]; do
  kill -0 "$runner" 2> /dev/null || { cat "$work/run1.log"; echo "FAIL: the job ended early"; exit 1; }
  sleep 0.05
done
victim=$(pgrep -f -- "--frames 301-400" | head -n 1)
[ -n "$victim" ] || { echo "FAIL: no process for frames 301-400"; exit 1; }
kill -9 "$victim"
wait "$runner" && { echo "FAIL: the first run succeeded although a task was killed"; exit 1; }
t1=$(date +%s.%N)
done1=$(ls "$work" | grep -c '^out\.[0-9]*\.exr$')
temps=$(ls -A "$work" | grep -c '\.tmp-' || true)
job "$work/r2" > "$work/run2.log" 2>&1 || { cat "$work/run2.log"; echo "FAIL: the second run"; exit 1; }
t2=$(date +%s.%N)
/usr/bin/python3 - "$work" "$done1" "$temps" "$t0" "$t1" "$t2" <<'PY'
import glob, json, os, sys
import OpenImageIO as oiio
work, done1, temps = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
t0, t1, t2 = map(float, sys.argv[4:7])
outs = sorted(glob.glob(os.path.join(work, "out.*.exr")))
assert len(outs) == 1000, f"{len(outs)} outputs, not 1000"
for o in outs:  # every output reads back whole
    i = oiio.ImageInput.open(o)
    assert i is not None and i.read_image(oiio.FLOAT) is not None, o
    i.close()
status = {}
for r in glob.glob(os.path.join(work, "r2", "chunk_*.json")):
    for f in json.load(open(r))["frames"]:
        assert f["frame"] not in status, f"frame {f['frame']} reported twice"
        status[f["frame"]] = f["status"]
assert sorted(status) == list(range(1, 1001)), f"{len(status)} frames reported"
redone = [n for n, s in status.items() if s == "ok"]
skipped = [n for n, s in status.items() if s == "skipped"]
assert all(301 <= n <= 1000 for n in redone), "a frame finished in the first run was computed again"
assert len(skipped) == done1 and len(redone) == 1000 - done1, (len(skipped), done1)
print(f"killed worker: 1000 frames in chunks of 100; first run {t1 - t0:.1f} s until the kill, "
      f"{done1} frames done, {temps} temporary file(s) left by the kill; second run {t2 - t1:.1f} s: "
      f"{len(skipped)} skipped, {len(redone)} computed (frames {min(redone)}-{max(redone)}); "
      f"all 1000 outputs read back whole")
PY
