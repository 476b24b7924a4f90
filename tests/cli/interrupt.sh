#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# SIGTERM and SIGINT during a sequence: exit 143 / 130, no temporary file, and every output
# that exists is a complete EXR.
set -u
src=$1 bin=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
for k in 1 2 3 4 5 6 7 8; do ln -s "$src/data/suite/room/1spp_s0.exr" "$work/in.$k.exr"; done
for sig in TERM INT; do
  rm -f "$work"/out.*
  "$bin" "$work/in.@.exr" -o "$work/out.@.exr" --frames 1-8 >/dev/null 2>&1 &
  pid=$!
  sleep 3
  kill -s $sig $pid
  wait $pid
  rc=$?
  want=$([ $sig = TERM ] && echo 143 || echo 130)
  [ "$rc" -eq "$want" ] || { echo "FAIL: SIG$sig gave exit $rc, expected $want"; exit 1; }
  if ls -a "$work" | grep -q '\.tmp-'; then echo "FAIL: SIG$sig left a temporary file"; exit 1; fi
  for f in "$work"/out.*; do
    [ -e "$f" ] || continue
    "$bin" info "$f" >/dev/null || { echo "FAIL: $f is not a complete EXR"; exit 1; }
  done
  [ -e "$work/out.8.exr" ] && { echo "FAIL: SIG$sig did not stop the run"; exit 1; }
  echo "ok: SIG$sig -> exit $rc"
done
