#!/usr/bin/env bash
# Prints, per vcan test of the last ctest run in BUILD_DIR, the guest's kernel and boot time and the
# result lines, so CI's output shows what ran inside the user-mode-linux guest (ctest hides the output
# of passing tests).   usage: scripts/vcan-summary.sh BUILD_DIR
set -euo pipefail
log="$1/Testing/Temporary/LastTest.log"
[[ -f $log ]] || { echo "vcan-summary: no $log"; exit 0; }
awk '
  /^[0-9]+\/[0-9]+ Test: / { name = $3 }
  name ~ /^vcan\./ && (/^vcan-guest: user-mode Linux/ || /^OK: / || /^FAIL/ || /passed in the guest/ || /FAILED/) {
    print name ": " $0
  }
' "$log"
