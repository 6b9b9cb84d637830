#!/usr/bin/env bash
# Behaviour of two builds side by side: the outputs a refactoring must leave byte-identical.
#
#   scripts/compare-builds.sh BEFORE_BUILD_DIR AFTER_BUILD_DIR [OUT_DIR]
#
# Runs, with each build's binaries (e.g. build/release of the old commit and of the new one):
# - the main job in lockstep (scripts/run-main.sh: wmr-firmware + wmr-emulator over the UDP bus in a private
#   network namespace) for every driver profile (native, vesc, cia402), Scenario 1;
# - wmr-sim for the paper scenarios (fig3, s1, s2) with both controllers, plus s1 wire-quantised with an
#   external and an odometry pose source.
# Then compares every file the runs wrote with cmp. firmware.csv is compared without its exec_us column
# (the cycle's measured execution time: the only wall-clock figure in the deterministic outputs).
# run-main.sh comes from this tree for both builds; when the old binaries need the old script (flags that
# changed), BEFORE_TREE=DIR (a checkout of the old commit) runs DIR/scripts/run-main.sh for the old build.
# Prints one IDENTICAL / DIFFERS line per file; exit status 0 when everything is identical, 1 otherwise,
# 2 on a usage error.
set -u
if [ $# -lt 2 ] || [ $# -gt 3 ]; then
  echo "usage: scripts/compare-builds.sh BEFORE_BUILD_DIR AFTER_BUILD_DIR [OUT_DIR]" >&2
  exit 2
fi
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BEFORE=$(cd "$1" && pwd) || { echo "compare-builds: no build directory $1" >&2; exit 2; }
AFTER=$(cd "$2" && pwd) || { echo "compare-builds: no build directory $2" >&2; exit 2; }
OUT=${3:-$(mktemp -d /tmp/compare-builds.XXXXXX)}
mkdir -p "$OUT/before" "$OUT/after"
fail=0

same() { # LABEL FILE_BEFORE FILE_AFTER
  if cmp -s "$2" "$3"; then echo "IDENTICAL $1 ($(wc -c < "$3") bytes)"; else echo "DIFFERS $1"; fail=1; fi
}
without_exec_us() { # CSV -> the CSV without its exec_us column
  /usr/bin/python3 -c '
import csv, sys
rows = csv.reader(open(sys.argv[1], newline=""))
head = next(rows)
drop = head.index("exec_us") if "exec_us" in head else -1
w = csv.writer(sys.stdout, lineterminator="\n")
for r in [head] + list(rows):
    w.writerow([c for i, c in enumerate(r) if i != drop])' "$1"
}

for prof in native vesc cia402; do
  for side in before after; do
    bd=$BEFORE; tree=${BEFORE_TREE:-$ROOT}; [ $side = after ] && { bd=$AFTER; tree=$ROOT; }
    rm -rf "$OUT/$side/main-$prof"
    nice bash "$tree/scripts/run-main.sh" --no-build --no-plots --build-dir "$bd" --out "$OUT/$side/main-$prof" \
      --driver-profile $prof > "$OUT/$side/main-$prof.txt" 2>&1
    echo "run-main $side $prof: exit $?"
  done
  for f in log.csv metrics.json plant.csv; do
    same "main $prof $f" "$OUT/before/main-$prof/$f" "$OUT/after/main-$prof/$f"
  done
  without_exec_us "$OUT/before/main-$prof/firmware.csv" > "$OUT/before/main-$prof/firmware.noexec.csv"
  without_exec_us "$OUT/after/main-$prof/firmware.csv" > "$OUT/after/main-$prof/firmware.noexec.csv"
  same "main $prof firmware.csv (without exec_us)" "$OUT/before/main-$prof/firmware.noexec.csv" \
    "$OUT/after/main-$prof/firmware.noexec.csv"
done

for v in "fig3 sofbc" "fig3 ofbc" "s1 sofbc" "s1 ofbc" "s2 sofbc" "s2 ofbc" "s1 sofbc --wire-quantisation" \
         "s1 sofbc --wire-quantisation --set localisation.source=odometry"; do
  set -- $v; sc=$1; ctl=$2; shift 2
  tag=$(echo "$sc-$ctl$*" | tr -c 'a-zA-Z0-9.=-' '_')
  for side in before after; do
    bd=$BEFORE; [ $side = after ] && bd=$AFTER
    rm -rf "$OUT/$side/sim-$tag"
    nice "$bd/sim/wmr-sim" --scenario $sc --controller $ctl "$@" --out "$OUT/$side/sim-$tag" --quiet \
      > "$OUT/$side/sim-$tag.txt" 2>&1
    echo "wmr-sim $side $tag: exit $?"
  done
  for f in $(cd "$OUT/after/sim-$tag" && ls); do
    same "sim $tag $f" "$OUT/before/sim-$tag/$f" "$OUT/after/sim-$tag/$f"
  done
done
echo "compare-builds: outputs in $OUT; $([ $fail = 0 ] && echo 'all identical' || echo 'some DIFFER')"
exit $fail
