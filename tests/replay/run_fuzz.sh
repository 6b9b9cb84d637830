#!/bin/sh
# CTest wmr_canlog_fuzz: builds the libFuzzer harness (fuzz/) with clang in its own small CMake build and
# runs it for a fixed time on a scratch copy of the seed corpus. Skips (77) without clang/libFuzzer.
#   run_fuzz.sh SOURCE_DIR BUILD_DIR SECONDS
set -eu
src=$1; build=$2; secs=$3
command -v clang++ >/dev/null 2>&1 || { echo "SKIP: clang++ not installed"; exit 77; }
cmake -S "$src/fuzz" -B "$build" -G Ninja -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null \
  || { echo "SKIP: cannot configure the clang fuzz build"; exit 77; }
cmake --build "$build" >/dev/null
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
mkdir -p "$work/corpus" "$work/artifacts"
cp "$src"/fuzz/corpus/* "$work/corpus/"
# Any crash, sanitizer report or property violation makes libFuzzer exit non-zero.
status=0
"$build/wmr_canlog_fuzz" -max_total_time="$secs" -timeout=5 -rss_limit_mb=1024 -print_final_stats=1 \
  -artifact_prefix="$work/artifacts/" "$work/corpus" >"$work/out.txt" 2>&1 || status=$?
tail -n 40 "$work/out.txt"
if ls "$work"/artifacts/* >/dev/null 2>&1; then
  echo "FAIL: crash inputs:"; for f in "$work"/artifacts/*; do echo "$f"; base64 "$f"; done
  exit 1
fi
exit $status
