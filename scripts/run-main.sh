#!/usr/bin/env bash
# The main job: the firmware (wmr-firmware) and the plant emulator (wmr-emulator) as two processes that
# only talk CAN, Scenario 1 by default, then the report (metrics.json) and plots like wmr-sim's.
#
#   scripts/run-main.sh [--scenario fig3|s1|s2 | --config FILE] [--controller sofbc|ofbc] [--mode lockstep|realtime]
#                       [--bus udp:GROUP[:PORT] | socketcan:IFACE] [--out DIR] [--tf SECONDS] [--nu X]
#                       [--seed N] [--command-limit V] [--no-plots] [--no-compare] [--no-build] [--build-dir DIR]
#                       [--firmware-args "..."] [--emulator-args "..."] [--driver-profile native|vesc|cia402]
#                       [--pose-source external|odometry] [--set KEY=VALUE]...
#
# --set KEY=VALUE: a configuration key (configs/README.md) for the firmware, the emulator and wmr-sim alike.
# --pose-source odometry: the firmware's pose is wheel odometry from the drivers' position counters
# ([localisation] source = odometry; the start pose is the configuration's [localisation] initial_*), and
# the emulator runs WITHOUT its localisation node (native, vesc; a cia402 emulator keeps sending poses,
# which the firmware ignores: its lockstep start-up waits for them). The comparison with wmr-sim holds.
# Exit status (hal/util/exit_status.hpp): the firmware's when it failed (3 plant lost, 4 never drove or
# ended in a latched fault), 5 when the run diverged (metrics.json "diverged"), 1 other failures.
#
# --config FILE: a robot configuration (configs/README.md, e.g. configs/examples/small_indoor.ini) for the
# firmware, the emulator and wmr-sim alike; the run length defaults to its [loop] duration_s, the plots'
# voltage limit to its [plant] u_max_V, the log period to its [loop] rate_hz.
# --driver-profile: the motor drivers' protocol, given to both programs (native: wmr.dbc, the
# default; vesc: the firmware speaks VESC CAN, the emulator impersonates two VESCs; cia402: CANopen CiA 402 drives).
# Given only when set (to wmr-sim too), so a --config file's [drivers] profile applies otherwise. Every
# profile is compared with wmr-sim byte for byte (native: its closed loop with the wire's quantisation;
# vesc, cia402: the same firmware cycle and emulated drivers in one process, sim/node/inprocess_pair.hpp).
# Defaults: s1, sofbc, lockstep, udp:239.74.163.2 (python-can's udp_multicast default group), out/main.
# The UDP bus only ever runs inside a private network namespace this script creates (unshare -n, lo up,
# 224.0.0.0/4 routed to lo): no multicast reaches the host network. A socketcan: bus runs in the current
# namespace and needs the interface to exist (e.g. vcan0 in the vcan guest).
# In lockstep the run is also compared with the in-process `wmr-sim --wire-quantisation` for the same
# options (--no-compare skips it): the two log.csv and metrics.json files must be identical byte for byte.
# Output in DIR: log.csv, metrics.json, *.png (tools/plot/plot_run.py), plant.csv (emulator truth),
# firmware.csv (the firmware's own view), firmware_stats.json (loop timing and counters), emulator.txt,
# firmware.txt, and sim/ (the in-process reference run) when compared.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
SCENARIO=s1
CONFIG=""
CONTROLLER=""   # empty: the configuration's (sofbc for the paper scenarios)
MODE=lockstep
BUS="udp:239.74.163.2"
OUT="$ROOT/out/main"
TF=""
NU=""           # empty: the configuration's (1)
SEED=1
CLIMIT=""       # empty: the configuration's (0 = the paper's law)
PLOTS=1
COMPARE=1
BUILD=1
BUILD_DIR="$ROOT/build/release"
FW_ARGS=""
EMU_ARGS=""
PROFILE=""
POSE_SOURCE=""
SET_ARGS=()

usage() { sed -n '2,30p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; }

ORIG_ARGS=("$@")
while [ $# -gt 0 ]; do
  case "$1" in
    --scenario) SCENARIO="$2"; shift 2 ;;
    --config) CONFIG="$(cd "$(dirname "$2")" && pwd)/$(basename "$2")"; shift 2 ;;
    --controller) CONTROLLER="$2"; shift 2 ;;
    --mode) MODE="$2"; shift 2 ;;
    --bus) BUS="$2"; shift 2 ;;
    --out) OUT="$2"; shift 2 ;;
    --tf) TF="$2"; shift 2 ;;
    --nu) NU="$2"; shift 2 ;;
    --seed) SEED="$2"; shift 2 ;;
    --command-limit) CLIMIT="$2"; shift 2 ;;
    --no-plots) PLOTS=0; shift ;;
    --no-compare) COMPARE=0; shift ;;
    --no-build) BUILD=0; shift ;;
    --build-dir) BUILD_DIR="$2"; shift 2 ;;
    --firmware-args) FW_ARGS="$2"; shift 2 ;;
    --emulator-args) EMU_ARGS="$2"; shift 2 ;;
    --driver-profile) PROFILE="$2"; shift 2 ;;
    --pose-source) POSE_SOURCE="$2"; shift 2 ;;
    --set) SET_ARGS+=(--set "$2"); shift 2 ;;
    -h|--help) usage; exit 0 ;;
    *) echo "run-main: unknown argument $1" >&2; usage >&2; exit 2 ;;
  esac
done
case "$PROFILE" in ""|native|vesc|cia402) ;; *) echo "run-main: --driver-profile native|vesc|cia402" >&2; exit 2 ;; esac
PROFILE_ARGS=()
[ -n "$PROFILE" ] && PROFILE_ARGS=(--driver-profile "$PROFILE")
case "$MODE" in lockstep|realtime) ;; *) echo "run-main: --mode lockstep|realtime" >&2; exit 2 ;; esac
case "$POSE_SOURCE" in ""|external|odometry) ;; *) echo "run-main: --pose-source external|odometry" >&2; exit 2 ;; esac
POSE_ARGS=("${SET_ARGS[@]}")  # to all three programs (the same configuration, the same fingerprint)
EMU_POSE_ARGS=()
if [ -n "$POSE_SOURCE" ]; then
  POSE_ARGS+=(--set "localisation.source=$POSE_SOURCE")
fi
case "$BUS" in udp:*|socketcan:*) ;; *) echo "run-main: --bus udp:GROUP[:PORT] or socketcan:IFACE" >&2; exit 2 ;; esac
# ini_value SECTION KEY: the value of KEY in [SECTION] of $CONFIG (comments stripped), empty if unset.
ini_value() {
  awk -v sec="[$1]" -v key="$2" '{ sub(/[#;].*/, ""); gsub(/^[ \t]+|[ \t]+$/, "") }
    /^\[/ { in_sec = ($0 == sec); next }
    in_sec { n = index($0, "="); if (n > 0) { k = substr($0, 1, n - 1); gsub(/[ \t]+$/, "", k)
             if (k == key) { v = substr($0, n + 1); gsub(/^[ \t]+/, "", v); print v; exit } } }' "$CONFIG"
}
SCEN_ARGS=(--scenario "$SCENARIO")
CTRL_ARGS=()   # only the flags given: they override the configuration
[ -n "$CONTROLLER" ] && CTRL_ARGS+=(--controller "$CONTROLLER")
[ -n "$NU" ] && CTRL_ARGS+=(--nu "$NU")
[ -n "$CLIMIT" ] && CTRL_ARGS+=(--command-limit "$CLIMIT")
HIL_EXTRA=()
if [ -n "$CONFIG" ]; then
  [ -r "$CONFIG" ] || { echo "run-main: --config: cannot read $CONFIG" >&2; exit 2; }
  SCEN_ARGS=(--config "$CONFIG")
  [ -z "$TF" ] && TF="$(ini_value loop duration_s)"
  [ "$TF" = 0 ] && TF=""
  UMAX="$(ini_value plant u_max_V)"; [ -n "$UMAX" ] && HIL_EXTRA+=(--u-max "$UMAX")
  RATE="$(ini_value loop rate_hz)"; [ -n "$RATE" ] && HIL_EXTRA+=(--dt "$(awk -v r="$RATE" 'BEGIN { printf "%.17g", 1 / r }')")
  SCENARIO="$(basename "$CONFIG" .ini)"  # for the messages
  if [ -z "$CLIMIT" ] && [ "$(ini_value controller kind)" != ofbc ]; then
    CL="$(ini_value controller command_limit_V)"; [ -n "$CL" ] && HIL_EXTRA+=(--command-limit "$CL")
  fi
  [ -z "$POSE_SOURCE" ] && [ "$(ini_value localisation source)" = odometry ] && POSE_SOURCE=odometry
fi
# The profile in effect: --driver-profile, else the --config file's [drivers] profile, else native.
EFFECTIVE_PROFILE="$PROFILE"
if [ -z "$EFFECTIVE_PROFILE" ] && [ -n "$CONFIG" ]; then EFFECTIVE_PROFILE="$(ini_value drivers profile)"; fi
EFFECTIVE_PROFILE="${EFFECTIVE_PROFILE:-native}"
# On odometry the emulator runs without its localisation node, but for cia402 (the CiA 402 master's lockstep
# start-up is paced by the pose answer until both drives send TPDO1; the firmware ignores the poses).
[ "$POSE_SOURCE" = odometry ] && [ "$EFFECTIVE_PROFILE" != cia402 ] && EMU_POSE_ARGS=(--no-localisation)
[ -n "$CLIMIT" ] && [ "${CONTROLLER:-sofbc}" != ofbc ] && HIL_EXTRA+=(--command-limit "$CLIMIT")
# The drift needs the firmware's view (merged in lockstep only).
[ "$POSE_SOURCE" = odometry ] && [ "$MODE" = lockstep ] && HIL_EXTRA+=(--odometry)
if [ -z "$TF" ]; then
  case "$SCENARIO" in s2) TF=400 ;; *) TF=140 ;; esac
fi

# 1. Build (outside the namespace; only the four programs).
if [ "$BUILD" = 1 ] && [ -z "${WMR_RUN_MAIN_IN_NETNS:-}" ]; then
  "$ROOT/scripts/install-deps.sh"   # a fresh machine: the Debian packages the build needs
  if [ ! -f "$BUILD_DIR/build.ninja" ]; then
    cmake -S "$ROOT" -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
  fi
  cmake --build "$BUILD_DIR" --target wmr-firmware wmr-emulator wmr-hil-log wmr-sim -j2 >/dev/null
fi
FW="$BUILD_DIR/firmware/runtime/wmr-firmware"
EMU="$BUILD_DIR/sim/node/wmr-emulator"
HIL="$BUILD_DIR/sim/node/wmr-hil-log"
SIM="$BUILD_DIR/sim/wmr-sim"
for b in "$FW" "$EMU" "$HIL" "$SIM"; do
  [ -x "$b" ] || { echo "run-main: $b is missing (build it, or give --build-dir)" >&2; exit 1; }
done

# 2. A private network namespace for the UDP bus: re-run this script inside it.
if [ "${BUS%%:*}" = udp ] && [ -z "${WMR_RUN_MAIN_IN_NETNS:-}" ]; then
  NS=(unshare -n)
  [ "$(id -u)" = 0 ] || NS=(unshare -rn)   # unprivileged: a user namespace gives the rights for lo
  exec "${NS[@]}" env WMR_RUN_MAIN_IN_NETNS=1 bash -c '
    set -e
    ip link set lo up
    ip route add 224.0.0.0/4 dev lo src 127.0.0.1
    exec "$0" "$@"' "${BASH_SOURCE[0]}" "${ORIG_ARGS[@]}" --no-build --build-dir "$BUILD_DIR"
fi
if [ "${BUS%%:*}" = socketcan ] && [ ! -e "/sys/class/net/${BUS#socketcan:}" ]; then
  echo "run-main: interface ${BUS#socketcan:} does not exist here" >&2
  exit 1
fi

# 3. Run the two processes.
mkdir -p "$OUT"
rm -f "$OUT/plant.csv" "$OUT/firmware.csv" "$OUT/log.csv" "$OUT/metrics.json"
# Real time: the emulator's clock starts at the firmware's first Sync, so the same duration ends both together.
EMU_TF="$TF"
# shellcheck disable=SC2086
"$EMU" --bus "$BUS" --mode "$MODE" "${SCEN_ARGS[@]}" --tf "$EMU_TF" --seed "$SEED" \
  --log "$OUT/plant.csv" "${PROFILE_ARGS[@]}" "${POSE_ARGS[@]}" "${EMU_POSE_ARGS[@]}" $EMU_ARGS >"$OUT/emulator.txt" 2>&1 &
EMU_PID=$!
START_NS=$(date +%s%N)
# shellcheck disable=SC2086
FW_RC=0
"$FW" --bus "$BUS" --mode "$MODE" "${SCEN_ARGS[@]}" "${CTRL_ARGS[@]}" --tf "$TF" \
    --log "$OUT/firmware.csv" --stats "$OUT/firmware_stats.json" \
    "${PROFILE_ARGS[@]}" "${POSE_ARGS[@]}" $FW_ARGS >"$OUT/firmware.txt" 2>&1 || FW_RC=$?
if [ "$FW_RC" != 0 ]; then
  # The firmware's own status (hal/util/exit_status.hpp): 3 plant lost, 4 never drove / latched fault, ...
  echo "run-main: wmr-firmware failed (exit status $FW_RC):" >&2
  cat "$OUT/firmware.txt" >&2
  kill "$EMU_PID" 2>/dev/null || true
  exit "$FW_RC"
fi
EMU_RC=0
wait "$EMU_PID" || EMU_RC=$?
END_NS=$(date +%s%N)
cat "$OUT/firmware.txt" "$OUT/emulator.txt"
if [ "$EMU_RC" != 0 ]; then
  echo "run-main: wmr-emulator failed ($EMU_RC)" >&2
  exit 1
fi
echo "run-main: $MODE $SCENARIO ${CONTROLLER:-(configured controller)} over $BUS: wall time $(awk -v a="$START_NS" -v b="$END_NS" 'BEGIN { printf "%.3f", (b - a) / 1e9 }') s for both processes"

# 4. The report: log.csv + metrics.json in wmr-sim's format (sim's code), plots.
HIL_ARGS=(--plant "$OUT/plant.csv" --out "$OUT" "${HIL_EXTRA[@]}")
# In lockstep the firmware's cycles are the emulator's periods: merge its view (u_a, estimates) by k.
[ "$MODE" = lockstep ] && HIL_ARGS+=(--firmware "$OUT/firmware.csv")
[ "$PLOTS" = 1 ] && HIL_ARGS+=(--plots)
"$HIL" "${HIL_ARGS[@]}"

# 5. Lockstep: the same run in process, with the wire's quantisation, must give the same log. The profile in
# effect (--driver-profile, else the --config file's [drivers] profile) is wmr-sim's too: native runs its
# closed loop with the native wire's quantisation, vesc and cia402 the firmware cycle and the emulated
# drivers in one process (sim/node/inprocess_pair.hpp).
if [ "$MODE" = lockstep ] && [ "$COMPARE" = 1 ] && [ -z "$EMU_ARGS" ]; then
  SIM_RC=0
  "$SIM" "${SCEN_ARGS[@]}" "${CTRL_ARGS[@]}" "${PROFILE_ARGS[@]}" "${POSE_ARGS[@]}" --tf "$TF" --seed "$SEED" \
    --wire-quantisation --out "$OUT/sim" --quiet || SIM_RC=$?
  case "$SIM_RC" in 0|5) ;; *) echo "run-main: wmr-sim failed ($SIM_RC)" >&2; exit 1 ;; esac
  if cmp -s "$OUT/log.csv" "$OUT/sim/log.csv"; then
    echo "run-main: log.csv identical to wmr-sim --wire-quantisation ($(($(wc -l <"$OUT/log.csv") - 1)) rows)"
  else
    echo "run-main: log.csv DIFFERS from wmr-sim --wire-quantisation (see $OUT/sim/log.csv)" >&2
    exit 1
  fi
  if cmp -s "$OUT/metrics.json" "$OUT/sim/metrics.json"; then
    echo "run-main: metrics.json identical to wmr-sim --wire-quantisation"
  else
    echo "run-main: metrics.json DIFFERS from wmr-sim --wire-quantisation:" >&2
    diff "$OUT/sim/metrics.json" "$OUT/metrics.json" >&2 || true
    exit 1
  fi
fi
# Every JSON file of the report loads with a strict JSON parser (no NaN/Infinity, no duplicate keys).
if ! /usr/bin/python3 "$ROOT/tests/support/json_strict.py" "$OUT/metrics.json" "$OUT/firmware_stats.json" >/dev/null; then
  /usr/bin/python3 "$ROOT/tests/support/json_strict.py" "$OUT/metrics.json" "$OUT/firmware_stats.json" >&2 || true
  echo "run-main: a JSON file of the report is not valid JSON" >&2
  exit 1
fi
if grep -q '"diverged": true' "$OUT/metrics.json"; then
  echo "run-main: the closed loop DIVERGED (metrics.json: diverged, error_max_after_settle_m); exit status 5" >&2
  exit 5
fi
if [ "$POSE_SOURCE" = odometry ]; then
  /usr/bin/python3 -c 'import json,sys; m=json.load(open(sys.argv[1])); d=(", odometry drift max %.4g m, final %.4g m" % (m["odometry_drift_max_m"], m["odometry_drift_final_m"])) if "odometry_drift_max_m" in m else " (drift: lockstep only)"; print("run-main: pose source odometry (no localisation node): final error against the TRUE pose e_f %.4g / %.4g m%s" % (*m["e_final"], d))' "$OUT/metrics.json"
fi
echo "run-main: report in $OUT (metrics.json, log.csv, plots)"
