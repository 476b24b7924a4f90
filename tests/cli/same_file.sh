#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# same_file.sh BINARY GOOD.exr: an output that names an input (also through ./, .. and a
# link) is refused with exit 64 and the input is left byte for byte; --in-place replaces it
# atomically; a FIFO at the output is refused (73) and stays a FIFO; outputs get the mode a
# plain create gives them; a long output name works.
set -u
bin=$1 good=$2
d=$(mktemp -d)
trap 'rm -rf "$d"' EXIT
fail() { echo "FAIL: $*"; exit 1; }
cp "$good" "$d/x.exr"
mkdir "$d/sub"
ln -s x.exr "$d/link.exr"
want=$(sha256sum <"$d/x.exr")
for out in "$d/x.exr" "$d/./x.exr" "$d/sub/../x.exr" "$d/link.exr"; do
  err=$("$bin" "$d/x.exr" -o "$out" --radius 2 2>&1 >/dev/null)
  rc=$?
  [ "$rc" -eq 64 ] || fail "-o $out: exit $rc, expected 64"
  echo "$err" | grep -q "is the input" || fail "-o $out: message '$err'"
  [ "$(sha256sum <"$d/x.exr")" = "$want" ] || fail "-o $out changed the input"
done
[ -L "$d/link.exr" ] || fail "the link was replaced"
"$bin" "$d/x.exr" -o "$d/x.exr" --radius 2 --in-place >/dev/null 2>&1 || fail "--in-place failed"
[ "$(sha256sum <"$d/x.exr")" != "$want" ] || fail "--in-place left the input as it was"
"$bin" info "$d/x.exr" >/dev/null 2>&1 || fail "--in-place wrote an unreadable file"
mkfifo "$d/fifo.exr"
"$bin" "$good" -o "$d/fifo.exr" --radius 2 >/dev/null 2>"$d/err"
rc=$?
[ "$rc" -eq 73 ] || fail "a FIFO output: exit $rc, expected 73"
grep -q "not a regular file" "$d/err" || fail "a FIFO output: message $(cat "$d/err")"
[ -p "$d/fifo.exr" ] || fail "the FIFO was replaced"
umask 022
long=$(printf 'n%.0s' $(seq 1 240)).exr
"$bin" "$good" -o "$d/$long" --radius 2 >/dev/null 2>&1 || fail "a 244-character output name failed"
[ "$(stat -c %a "$d/$long")" = 644 ] || fail "output mode $(stat -c %a "$d/$long"), expected 644"
if ls -a "$d" | grep -q '\.tmp-'; then fail "a temporary file was left"; fi
echo "ok"
