#!/usr/bin/env bash
# The static checks of the code that runs on the robot (firmware/, hal/), one stage of scripts/test.sh:
#  1. clang build: the preset clang-robot (clang++, the firmware flags with -Werror: the same warnings as
#     g++) builds the robot libraries and wmr-firmware, nothing else (no tests, sim or tools), and writes
#     the compile_commands.json that 2. and 3. read;
#  2. clang-tidy (.clang-tidy) on those translation units and the robot headers (scripts/tidy_cached.py:
#     a unit already found clean with the same preprocessed source is not run again);
#  3. cppcheck (warning, style, performance, portability; suppressions with reasons in
#     .cppcheck-suppressions);
#  4. scripts/format.sh --check (clang-format over the files it lists; skipped while .clang-format-pending
#     says the tree has not been formatted yet);
#  5. commit subjects <= 72 characters for the commits since the merge base with main (skipped without
#     git history or without a main branch).
# Every finding is an error. Each step prints its duration. Usage: scripts/lint.sh [-j N] (default 2).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
jobs=2
if [[ $# -gt 0 ]]; then
  if [[ $1 == -j && $# -eq 2 && $2 =~ ^[1-9][0-9]*$ ]]; then
    jobs=$2
  else
    echo "lint.sh: usage: scripts/lint.sh [-j N]" >&2
    exit 2
  fi
fi
build=build/clang-robot
t_all=$SECONDS
failed=()

step() {
  local name=$1
  shift
  local t0=$SECONDS rc=0
  echo "lint.sh: $name: $*"
  "$@" || rc=$?
  echo "lint.sh: $name $([ "$rc" = 0 ] && echo clean || echo "FAILED ($rc)"), $((SECONDS - t0)) s"
  [[ $rc == 0 ]] || failed+=("$name")
}

clang_build() {
  cmake --preset clang-robot >/dev/null
  cmake --build --preset clang-robot -j "$jobs"
}

cppcheck_run() {
  mkdir -p "$build/cppcheck"
  cppcheck --project="$build/compile_commands.json" --std=c++20 --library=posix \
    --enable=warning,style,performance,portability --inline-suppr --suppressions-list=.cppcheck-suppressions \
    --cppcheck-build-dir="$build/cppcheck" -j "$jobs" --quiet --error-exitcode=1 \
    --template='{file}:{line}: {severity} [{id}] {message}'
}

subjects() {
  if ! git rev-parse --git-dir >/dev/null 2>&1; then
    echo "lint.sh: no git history: commit subjects not checked"
    return 0
  fi
  local base
  if ! base=$(git merge-base HEAD main 2>/dev/null); then
    echo "lint.sh: no branch main: commit subjects not checked"
    return 0
  fi
  local long
  long=$(git log --format='%h %s' "$base..HEAD" | awk '{ s = substr($0, index($0, " ") + 1) } length(s) > 72')
  if [[ -n $long ]]; then
    echo "lint.sh: commit subjects over 72 characters (put the detail in the body):"
    echo "$long"
    return 1
  fi
  echo "lint.sh: $(git rev-list --count "$base..HEAD") commit(s) since $(git rev-parse --short "$base"): subjects <= 72"
}

step clang-build clang_build
if [[ -f $build/compile_commands.json ]]; then
  step clang-tidy /usr/bin/python3 scripts/tidy_cached.py "$build" "$root" -j "$jobs"
  step cppcheck cppcheck_run
fi
step format scripts/format.sh --check
step subjects subjects
echo "lint.sh: total $((SECONDS - t_all)) s"
if ((${#failed[@]})); then
  echo "lint.sh: FAILED: ${failed[*]}"
  exit 1
fi
echo "lint.sh: all clean"
