#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Builds fhdenoise and its tests with AddressSanitizer and UndefinedBehaviorSanitizer
# (-DFHD_SANITIZE=ON) and runs the unit, kernel and command-line tests under them (the slow
# ones, which build the project again, are left out). Any report fails the run.
#
# One exception is retried: LeakSanitizer's own stop-the-world tracer sometimes crashes at
# process exit ("Tracer caught signal 11 ... LeakSanitizer has encountered a fatal error") while
# PoCL's worker threads are still alive. That is the sanitizer failing, not a leak report and not
# the test failing, and it is known upstream (google/sanitizers#1353). A failed test whose output
# carries that signature, and only such a test, is run again, at most twice; a leak, an ASan or
# UBSan report, or any other failure fails the run at once.
#
# intercept_tls_get_addr=0: LeakSanitizer then does not record the dynamic TLS blocks of
# libraries loaded with dlopen (PoCL loads each compiled kernel so), whose recorded ranges it
# read as bogus addresses at exit ("DTLS 36 at 0x2de5-0x800003ee7", then the tracer's signal 11)
# on every run of one round-trip test; glibc allocates those blocks with malloc, which
# LeakSanitizer still tracks, and a leak is still reported (a test program leaking one block).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
build=${FHD_SANITIZE_BUILD_DIR:-build-asan}
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DFHD_SANITIZE=ON -DFHD_BUILD_TESTS=ON >/dev/null
cmake --build "$build" -j"$(nproc)"
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=0:exitcode=99:intercept_tls_get_addr=0
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
export LSAN_OPTIONS=suppressions=$PWD/tests/sanitizer/lsan.supp

log=$(mktemp)
trap 'rm -f "$log"' EXIT
tracer_only() { # true when each failed test's output shows LeakSanitizer's tracer crash
    ! grep -q 'ERROR: LeakSanitizer: detected\|ERROR: AddressSanitizer\|runtime error:' "$1" &&
        awk '/\*\*\*(Failed|Exception|Timeout)/ { if (open && !sig) bad = 1; open = 1; sig = 0; n++; next }
             /^ *Start +[0-9]+:|tests passed,/ { if (open && !sig) bad = 1; open = 0; next }
             /Tracer caught signal/ { sig = 1 }
             END { if (open && !sig) bad = 1; exit !(n > 0 && !bad) }' "$1"
}
if ctest --test-dir "$build" --output-on-failure -j"$(nproc)" -L 'unit|kernels|cli' -LE slow 2>&1 | tee "$log"; then
    exit 0
fi
for attempt in 1 2; do
    tracer_only "$log" || exit 1
    echo "sanitize.sh: LeakSanitizer's tracer crashed at exit (not a leak report); running the failed tests again ($attempt of 2)"
    if ctest --test-dir "$build" --output-on-failure --rerun-failed 2>&1 | tee "$log"; then
        exit 0
    fi
done
exit 1
