#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Fuzzes the EXR reader and the role binding with libFuzzer for MINUTES in all (half each):
# builds tests/fuzz with clang (-DFHD_FUZZ=ON: ASan, UBSan), starts from the committed
# corpus, and fails on any crash, leak, input over 1 GB of memory or input slower than 10 s.
# New inputs go to build-fuzz/corpus-*; findings to build-fuzz/findings/.
# Usage: scripts/fuzz.sh MINUTES
set -euo pipefail
cd "$(dirname "$0")/.."
minutes=${1:?usage: scripts/fuzz.sh MINUTES}
command -v clang++ > /dev/null || { echo "fuzz: needs clang (apt-get install clang)" >&2; exit 69; }
build=${FHD_FUZZ_BUILD_DIR:-build-fuzz}
cmake -S . -B "$build" -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo \
      -DFHD_FUZZ=ON -DFHD_BUILD_CLI=OFF -DFHD_BUILD_TESTS=OFF -DFHD_INSTALL=OFF > /dev/null
cmake --build "$build" -j"$(nproc)" --target fuzz_exr fuzz_layouts
mkdir -p "$build/findings"
seconds=$((minutes * 30))
status=0
for h in exr layouts; do
  corpus="$build/corpus-$h"
  mkdir -p "$corpus"
  cp -n tests/fuzz/corpus/$h/* "$corpus/" 2>/dev/null || true
  echo "fuzz: $h for $seconds s"
  "$build/fuzz_$h" "$corpus" -max_total_time="$seconds" -rss_limit_mb=1024 -timeout=10 \
      -artifact_prefix="$build/findings/$h-" -print_final_stats=1 > "$build/fuzz_$h.log" 2>&1 || status=1
  grep -E "^stat::number_of_executed_units|^stat::peak_rss_mb|^#[0-9]+ *DONE" "$build/fuzz_$h.log" || true
  grep -E "ERROR: (AddressSanitizer|libFuzzer|LeakSanitizer)|runtime error|SUMMARY" "$build/fuzz_$h.log" | head -5 || true
done
[ "$status" -eq 0 ] && echo "fuzz: no crash, leak, out-of-memory or timeout in $minutes minutes" \
  || echo "fuzz: findings in $build/findings (see $build/fuzz_*.log)" >&2
exit $status
