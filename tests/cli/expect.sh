#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# expect.sh CODE PATTERN OUT BINARY ARGS...: runs BINARY with ARGS (OUT replaced by the output
# path, ENV:K=V set in the environment, EXPECT_OUTPUT meaning the output must be written);
# checks the exit code, that stderr matches PATTERN (grep -E), and that a failed run leaves
# no output file and no temporary file behind.
set -u
code=$1 pattern=$2 out=$3 bin=$4
shift 4
rm -f "$out"
args=() envs=() want_out=0
for a in "$@"; do
  case "$a" in
    OUT) args+=("$out") ;;
    ENV:*) envs+=("${a#ENV:}") ;;
    EXPECT_OUTPUT) want_out=1 ;;
    *) args+=("$a") ;;
  esac
done
err=$(mktemp)
env "${envs[@]}" "$bin" "${args[@]}" >/dev/null 2>"$err"
rc=$?
fail() { echo "FAIL: $*"; echo "--- stderr:"; cat "$err"; exit 1; }
[ "$rc" -eq "$code" ] || fail "exit code $rc, expected $code"
if [ -n "$pattern" ]; then grep -Eq -- "$pattern" "$err" || fail "stderr does not match '$pattern'"; fi
if [ "$want_out" -eq 1 ]; then
  [ -s "$out" ] || fail "no output file $out"
else
  [ ! -e "$out" ] || fail "a failed run left $out"
fi
# This run's temporaries only (".<name>.tmp-*", io/src/exr.cpp): the tests run in parallel in
# one folder, and another run's file may be in flight there.
dir=$(dirname "$out")
if compgen -G "$dir/.$(basename "$out").tmp-*" >/dev/null; then fail "a temporary file was left in $dir"; fi
[ "$rc" -ne 0 ] && [ "$(wc -l <"$err")" -gt 3 ] && fail "the error message is more than one line"
echo "ok: exit $rc"
rm -f "$err"
