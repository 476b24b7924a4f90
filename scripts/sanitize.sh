#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Builds fhdenoise and its tests with AddressSanitizer and UndefinedBehaviorSanitizer
# (-DFHD_SANITIZE=ON) and runs the unit, kernel and command-line tests under them (the slow
# ones, which build the project again, are left out). Any report fails the run.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
build=${FHD_SANITIZE_BUILD_DIR:-build-asan}
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DFHD_SANITIZE=ON -DFHD_BUILD_TESTS=ON >/dev/null
cmake --build "$build" -j"$(nproc)"
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=0:exitcode=99
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
export LSAN_OPTIONS=suppressions=$PWD/tests/sanitizer/lsan.supp
ctest --test-dir "$build" --output-on-failure -j"$(nproc)" -L 'unit|kernels|cli' -LE slow
