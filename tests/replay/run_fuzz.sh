#!/bin/sh
# CTests wmr_canlog_fuzz, wmr_cycle_fuzz: runs a libFuzzer harness (built by the build: target
# wmr_fuzz_clang, tests/replay/CMakeLists.txt) for a fixed time on a scratch copy of its seed corpus.
#   run_fuzz.sh HARNESS CORPUS_DIR SECONDS [SKIP_REASON]
# A non-empty SKIP_REASON (the build has no clang++/libFuzzer) skips (77); a missing harness otherwise fails.
set -eu
harness=$1; corpus=$2; secs=$3; skip=${4:-}
if [ -n "$skip" ]; then echo "SKIP: $skip"; exit 77; fi
[ -x "$harness" ] || { echo "FAIL: $harness not built (cmake --build --preset release builds it)"; exit 1; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
mkdir -p "$work/corpus" "$work/artifacts"
cp "$corpus"/* "$work/corpus/"
# Any crash, sanitizer report or property violation makes libFuzzer exit non-zero.
status=0
"$harness" -max_total_time="$secs" -timeout=5 -rss_limit_mb=1024 -print_final_stats=1 \
  -artifact_prefix="$work/artifacts/" "$work/corpus" >"$work/out.txt" 2>&1 || status=$?
tail -n 40 "$work/out.txt"
if ls "$work"/artifacts/* >/dev/null 2>&1; then
  echo "FAIL: crash inputs:"; for f in "$work"/artifacts/*; do echo "$f"; base64 "$f"; done
  exit 1
fi
exit $status
