#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Runs the README's first set-up command as written, in a build folder of its own (never the
# tree under test, which it would configure and build again while other tests run), and
# checks that it denoised the bundled sample and said where the result went.
set -euo pipefail
# (grep reads here-strings, not pipes: under pipefail a grep -q that stops at its match can
# fail the writer with SIGPIPE, and the check with it.)
src=$1 build=$2
cmd=$(sed -n '/<!-- first-command -->/,/<!-- \/first-command -->/p' "$src/README.md" | grep -v '^<!--' | grep -v '^```' | head -n 1)
[ "$cmd" = "bash scripts/demo.sh" ] || { echo "FAIL: README's first command is '$cmd'"; exit 1; }
out="$build/readme-demo/room_denoised.exr"
rm -f "$out"
log=$(cd "$src" && FHD_BUILD_DIR="$build/readme-demo/build" FHD_DEMO_OUT="$out" $cmd)
echo "$log"
[ -s "$out" ] || { echo "FAIL: no $out"; exit 1; }
grep -q "Result: $out" <<<"$log" || { echo "FAIL: it did not say where the result went"; exit 1; }
# It shows the build as it goes, and says where the binary is and how to install it.
grep -q "Built target fhdenoise" <<<"$log" || { echo "FAIL: the build's progress was not shown"; exit 1; }
grep -q "cmake --install" <<<"$log" || { echo "FAIL: it did not say how to install"; exit 1; }
