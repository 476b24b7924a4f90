#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Installs the dependencies, builds fhdenoise and denoises the bundled sample stack.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
build=${FHD_BUILD_DIR:-build}
out=${FHD_DEMO_OUT:-out/room_denoised.exr}
# The command line alone: the tests are scripts/test.sh's.
echo "demo: configuring and building fhdenoise in $build/ (a minute or two on 2 cores)"
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release -DFHD_BUILD_TESTS=OFF >/dev/null
cmake --build "$build" -j"$(nproc)"
echo "demo: denoising data/suite/room/1spp_s0.exr (640x360, 1 sample per pixel)"
mkdir -p "$(dirname "$out")"
"$build/fhdenoise" data/suite/room/1spp_s0.exr -o "$out"
echo "Result: $out (the noisy input is data/suite/room/1spp_s0.exr)"
echo "The binary is $build/fhdenoise; 'cmake --install $build' installs it (with its man page and"
echo "bash completion) under /usr/local, or under --prefix DIR."
