# SPDX-License-Identifier: Apache-2.0
# Bash completion for fhdenoise: options, choices and subcommands are read from
# `fhdenoise [SUBCOMMAND] --help`, so they follow the installed binary.
_fhdenoise() {
  local cur=${COMP_WORDS[COMP_CWORD]} prev=""
  [ "$COMP_CWORD" -gt 0 ] && prev=${COMP_WORDS[COMP_CWORD-1]}
  local exe=${COMP_WORDS[0]} sub="" w
  for w in "${COMP_WORDS[@]:1:COMP_CWORD-1}"; do
    case $w in denoise|info|compare|bench|devices) sub=$w ;; esac
  done
  local help
  help=$("$exe" ${sub:+$sub} --help 2>/dev/null) || return 0
  case $prev in
    -o|--output|--ref|--json|--write-accumulated)
      COMPREPLY=($(compgen -f -X '!*.@(exr|EXR|json)' -- "$cur") $(compgen -d -- "$cur")); return 0 ;;
    --write-doublings) COMPREPLY=($(compgen -d -- "$cur")); return 0 ;;
  esac
  if [[ $prev == -* ]]; then
    # A choice: the help shows "--similarity full|geometry".
    local choices
    choices=$(grep -oE -- "(^|[ ,])$prev [a-z0-9]+(\|[a-z0-9]+)+" <<< "$help" | head -n 1 | awk '{print $NF}' | tr '|' ' ')
    if [ -n "$choices" ]; then COMPREPLY=($(compgen -W "$choices" -- "$cur")); return 0; fi
  fi
  if [[ $cur == -* ]]; then
    local opts
    opts=$(grep -oE -- '(^|[ ,])--?[A-Za-z][-A-Za-z0-9]*' <<< "$help" | tr -d ' ,' | sort -u)
    COMPREPLY=($(compgen -W "$opts" -- "$cur"))
    return 0
  fi
  local subs=""
  [ -z "$sub" ] && subs=$(awk '/^Subcommands:/ {s=1; next} s && /^  [a-z]/ {print $1}' <<< "$help")
  shopt -s extglob
  COMPREPLY=($(compgen -W "$subs" -- "$cur") $(compgen -f -X '!*.@(exr|EXR)' -- "$cur") $(compgen -d -- "$cur"))
}
complete -o filenames -F _fhdenoise fhdenoise
