#!/usr/bin/env bash
# Builds everything and runs every test suite: the command the README gives and CI runs.
#  1. host, release preset: labels unit, hil (processes over the UDP bus in a private network namespace),
#     replay (recording/replay, third-party readers, short fuzz runs), vcan (SocketCAN on vcan0 inside a
#     user-mode-linux guest), fault; the Table III scenario regressions at full length on the RK4 plant;
#  2. aarch64 cross build, the unit and cross tests run under qemu-aarch64;
#  3. asan preset (AddressSanitizer + UndefinedBehaviorSanitizer, Eigen matrices initialised with NaN),
#     the unit tests; the scenario regressions run there on a cheap plant integration and the metrics
#     check on 20 s runs (tests/sim/CMakeLists.txt), so the stage fits a loaded 2-core machine;
#  0. (first) scripts/lint.sh: the robot code (firmware/, hal/) built with clang++ -Werror, clang-tidy,
#     cppcheck, scripts/format.sh --check, commit subjects <= 72 characters;
#  4. (after 2.) the aarch64-static wmr-firmware and wmr-emulator on the emulated board (tools/board:
#     qemu-system-aarch64, Debian's arm64 kernel, SJA1000 CAN), label board, one guest boot per test.
# Each stage prints its duration; a summary of all of them comes at the end (also after a failure).
set -euo pipefail
cd "$(dirname "$0")/.."

start_s=$SECONDS
STAGES=()
summary() {
  local rc=$?
  echo "test.sh: stage durations:"
  for s in "${STAGES[@]}"; do echo "  $s"; done
  echo "test.sh: total $((SECONDS - start_s)) s$([ "$rc" = 0 ] || echo ", FAILED (exit $rc)")"
}
trap summary EXIT

# stage NAME COMMAND...: runs the command, records and prints how long it took.
stage() {
  local name=$1
  shift
  local t0=$SECONDS
  echo "test.sh: stage $name: $*"
  local rc=0
  "$@" || rc=$?
  STAGES+=("$(printf '%-22s %5d s%s' "$name" $((SECONDS - t0)) "$([ "$rc" = 0 ] || echo "  FAILED ($rc)")")")
  echo "test.sh: stage $name took $((SECONDS - t0)) s"
  return "$rc"
}

stage install-deps scripts/install-deps.sh
# clang build, clang-tidy and cppcheck of the robot code, clang-format --check, commit subjects (scripts/lint.sh).
stage lint scripts/lint.sh

stage release-configure cmake --preset release
stage release-build cmake --build --preset release
stage release-test ctest --preset release
stage vcan-summary scripts/vcan-summary.sh build/release   # what ran inside the vcan guest (kernel, boot time, results)

stage aarch64-configure cmake --preset aarch64
stage aarch64-build cmake --build --preset aarch64
stage aarch64-test ctest --preset aarch64
# The emulated board (tools/board, label board): only the two programs it runs, statically linked.
stage board-configure cmake --preset aarch64-static
stage board-build cmake --build --preset aarch64-static --target wmr-firmware wmr-emulator
stage board-test ctest --preset board

stage asan-configure cmake --preset asan
stage asan-build cmake --build --preset asan
stage asan-test ctest --preset asan -L unit
echo "test.sh: all suites passed"
