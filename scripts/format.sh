#!/usr/bin/env bash
# clang-format (the tree's .clang-format) over the C and C++ sources git tracks: *.cpp, *.hpp, *.h, *.c
# under firmware/ hal/ sim/ tools/ tests/ bench/ fuzz/.
#   scripts/format.sh            formats those files in place;
#   scripts/format.sh --check    changes nothing; exit 1 (and clang-format's report) if a file is not
#                                formatted (clang-format --dry-run -Werror);
#   scripts/format.sh --list     prints the files it covers.
# While the file .clang-format-pending exists (the tree has not been formatted in one commit yet), --check
# only reports how many files would change and passes. Formatting the tree: scripts/format.sh, then
# `git rm .clang-format-pending`, in one commit of its own.
set -euo pipefail
cd "$(dirname "$0")/.."
mode=apply
case "${1-}" in
  "") ;;
  --check) mode=check ;;
  --list) mode=list ;;
  *)
    echo "format.sh: usage: scripts/format.sh [--check|--list]" >&2
    exit 2
    ;;
esac
[[ $# -le 1 ]] || { echo "format.sh: usage: scripts/format.sh [--check|--list]" >&2; exit 2; }

files() {
  if git rev-parse --git-dir >/dev/null 2>&1; then
    git ls-files -- 'firmware/*' 'hal/*' 'sim/*' 'tools/*' 'tests/*' 'bench/*' 'fuzz/*' |
      grep -E '\.(cpp|hpp|h|c)$'
  else
    find firmware hal sim tools tests bench fuzz -type f \( -name '*.cpp' -o -name '*.hpp' -o -name '*.h' -o -name '*.c' \) |
      sort
  fi
}

mapfile -t list < <(files)
case $mode in
  list) printf '%s\n' "${list[@]}" ;;
  apply)
    clang-format -i --style=file "${list[@]}"
    echo "format.sh: formatted ${#list[@]} files"
    ;;
  check)
    if [[ -f .clang-format-pending ]]; then
      n=$(clang-format --style=file --dry-run "${list[@]}" 2>&1 | sed -n 's/^\([^:]*\):[0-9]*:[0-9]*: warning: .*/\1/p' |
        sort -u | wc -l)
      echo "format.sh: not checked yet (.clang-format-pending): $n of ${#list[@]} files would change"
      exit 0
    fi
    clang-format --style=file --dry-run -Werror "${list[@]}"
    echo "format.sh: ${#list[@]} files formatted"
    ;;
esac
