#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# `cmake --install` puts the binary, its man page and its bash completion in a prefix; the
# man page is the binary's help, the completion completes options, choices and subcommands.
# Usage: install.sh BUILD_DIR
set -euo pipefail
build=$1
d=$(mktemp -d)
trap 'rm -rf "$d"' EXIT
cmake --install "$build" --prefix "$d" > /dev/null
exe=$d/bin/fhdenoise
man=$d/share/man/man1/fhdenoise.1
comp=$d/share/bash-completion/completions/fhdenoise
for f in "$exe" "$man" "$comp"; do [ -s "$f" ] || { echo "FAIL: $f not installed"; exit 1; }; done
grep -q '^\.TH FHDENOISE 1' "$man" || { echo "FAIL: $man is not a man page"; exit 1; }
grep -qF -- '--view-layer NAME' "$man" || { echo "FAIL: the man page lacks the help's options"; exit 1; }
grep -q '^\.SH "FHDENOISE BENCH"' "$man" || { echo "FAIL: the man page lacks the subcommands"; exit 1; }
grep -q '^fhdenoise ' <<<"$("$exe" --version)" || { echo "FAIL: the installed binary does not run"; exit 1; }
# Completion, as bash calls it.
complete_line() {  # words...: prints the completions of the last word
  bash -c 'source "$1"; shift; COMP_WORDS=("$@"); COMP_CWORD=$(($# - 1)); _fhdenoise; printf "%s\n" "${COMPREPLY[@]}"' _ "$comp" "$@"
}
got=$(complete_line "$exe" --simil)
[ "$got" = "--similarity" ] || { echo "FAIL: --simil completes to '$got'"; exit 1; }
got=$(complete_line "$exe" --similarity "" | sort | tr '\n' ' ')
[ "$got" = "full geometry " ] || { echo "FAIL: --similarity completes to '$got'"; exit 1; }
got=$(complete_line "$exe" bench --compare-k)
[ "$got" = "--compare-kernels" ] || { echo "FAIL: bench --compare-k completes to '$got'"; exit 1; }
got=$(cd "$(mktemp -d)" && complete_line "$exe" i)
[ "$got" = "info" ] || { echo "FAIL: a subcommand 'i' completes to '$got'"; exit 1; }
echo "ok: binary, man page and bash completion installed and working"
