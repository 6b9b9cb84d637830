#!/usr/bin/env bash
# Builds everything and runs every test suite: the command the README gives and CI runs.
#  1. host, release preset: labels unit, hil (processes over the UDP bus in a private network namespace),
#     replay (recording/replay, third-party readers, a short fuzz run), vcan (SocketCAN on vcan0 inside a
#     user-mode-linux guest);
#  2. aarch64 cross build, the unit and cross tests run under qemu-aarch64;
#  3. asan preset (AddressSanitizer + UndefinedBehaviorSanitizer), the unit tests.
set -euo pipefail
cd "$(dirname "$0")/.."

start_s=$SECONDS
scripts/install-deps.sh

cmake --preset release
cmake --build --preset release
ctest --preset release
scripts/vcan-summary.sh build/release   # what ran inside the vcan guest (kernel, boot time, results)
echo "test.sh: host suites done after $((SECONDS - start_s)) s"

cmake --preset aarch64
cmake --build --preset aarch64
ctest --preset aarch64
echo "test.sh: aarch64 suites done after $((SECONDS - start_s)) s"

cmake --preset asan
cmake --build --preset asan
ctest --preset asan -L unit
echo "test.sh: all suites passed in $((SECONDS - start_s)) s"
