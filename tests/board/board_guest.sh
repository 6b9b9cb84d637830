#!/bin/sh
# The guest half of the board tests (busybox sh on the emulated board, tools/board/run-in-board.sh): runs
# the aarch64-static wmr-firmware on can0 and wmr-emulator on can1 and leaves every output, log, --stats
# file and the interfaces' counters in WORK for the host's checks (board_check.py). Exit status: that of
# the first program that failed (board_check.py reads them all from WORK/*/rc.* anyway).
#   board_guest.sh bringup WORK
#   board_guest.sh loop    WORK BIN_DIR CASE...      CASE = PROFILE:MODE:RATE_HZ:SECONDS
#   board_guest.sh burst   WORK BIN_DIR CASE FRAMES  (cangen on can2 while CASE runs)
#   board_guest.sh deploy  WORK BIN_DIR SECONDS      (deploy/install.sh into /, the unit's own ExecStart)
set -u
group=$1
work=$2
mkdir -p "$work" || exit 1
status=0
note_rc() {  # note_rc FILE RC: keep the first failure
  echo "$2" > "$1"
  [ "$2" -eq 0 ] || [ "$status" -ne 0 ] || status=$2
}
ip_stats() {  # ip_stats DIR TAG: counters and state of every CAN interface
  for n in /sys/class/net/can*; do
    ifc=${n##*/}
    /bin/ip -details -statistics -statistics link show "$ifc" > "$1/ip_${ifc}_$2.txt" 2>&1
  done
}
emulator() { echo "$bin_dir/sim/node/wmr-emulator"; }
firmware() { echo "$bin_dir/firmware/runtime/wmr-firmware"; }

# run_case DIR PROFILE MODE RATE SECONDS [BURST_FRAMES]: the emulator (can1) first, then the firmware (can0).
run_case() {
  d=$1 profile=$2 mode=$3 rate=$4 tf=$5 burst=${6:-0}
  mkdir -p "$d"
  ip_stats "$d" before
  # fig3 gains near the reference (|e(0)| = 0.87 m): converges within seconds (tests/runtime/hil_check.py).
  "$(emulator)" --bus socketcan:can1 --mode "$mode" --scenario fig3 --set "rate_hz=$rate" --tf "$tf" \
    --initial-pose 3.5,7.5,0.46 --driver-profile "$profile" --log "$d/plant.csv" --stats "$d/emu_stats.json" \
    --idle-timeout 30 --quiet > "$d/emu.out" 2>&1 &
  emu_pid=$!
  burst_pid=
  if [ "$burst" -gt 0 ]; then
    # Foreign frames (id 0x555: no profile uses it) as fast as can2 takes them, from 2 s into the run;
    # -i: go on after ENOBUFS (a frame that can2's own queue refuses is skipped and counted by cangen);
    # the foreign node's queue is long so that most of the burst goes out.
    /bin/ip link set can2 txqueuelen 1000
    ( sleep 2; cangen can2 -g 0 -I 555 -L 8 -D r -n "$burst" -i > "$d/cangen.out" 2>&1; echo $? > "$d/rc.cangen" ) &
    burst_pid=$!
  fi
  "$(firmware)" --bus socketcan:can0 --mode "$mode" --scenario fig3 --set "rate_hz=$rate" --tf "$tf" \
    --driver-profile "$profile" --log "$d/fw.csv" --stats "$d/fw_stats.json" > "$d/fw.out" 2>&1
  note_rc "$d/rc.firmware" $?
  wait "$emu_pid"
  note_rc "$d/rc.emulator" $?
  [ -z "$burst_pid" ] || wait "$burst_pid"
  ip_stats "$d" after
  echo "$profile $mode $rate $tf $burst" > "$d/case"
  echo "case $d: firmware $(cat "$d/rc.firmware"), emulator $(cat "$d/rc.emulator"); $(tail -n 5 "$d/fw.out" | head -n 2 | tr '\n' ' ')"
}

case $group in
  bringup)
    uname -r > "$work/uname.txt"
    ip_stats "$work" up
    # A frame sent on can0 arrives on can1 (one qemu can-bus between the two controllers).
    candump -n 1 -T 10000 -L can1 > "$work/candump.txt" 2>&1 &
    dump_pid=$!
    sleep 1
    cansend can0 123#DEADBEEF
    note_rc "$work/rc.cansend" $?
    wait "$dump_pid"
    note_rc "$work/rc.candump" $?
    cat "$work/candump.txt"
    ;;
  loop)
    bin_dir=$3
    shift 3
    for c in "$@"; do
      IFS=: read -r p m r t <<EOC
$c
EOC
      run_case "$work/$p-$m-$r" "$p" "$m" "$r" "$t"
    done
    ;;
  burst)
    bin_dir=$3
    IFS=: read -r p m r t <<EOC
$4
EOC
    run_case "$work/burst-$p-$m-$r" "$p" "$m" "$r" "$t" "$5"
    ;;
  deploy)
    bin_dir=$3
    tf=$4
    src=${WMR_SOURCE_DIR:?}
    # The robot's default configuration (deploy/robot.ini: real time, socketcan:can0), as install.sh
    # installs it without --config; the environment file gets the one extra flag the check needs.
    sh "$src/deploy/install.sh" --root / "$(firmware)" > "$work/install.out" 2>&1
    note_rc "$work/rc.install" $?
    cat "$work/install.out"
    [ "$status" -eq 0 ] || exit "$status"
    sed -i 's|^WMR_FIRMWARE_ARGS=.*|WMR_FIRMWARE_ARGS=--log /var/lib/wmr-firmware/cycles.csv|' /etc/wmr/wmr-firmware.env
    unit=/etc/systemd/system/wmr-firmware.service
    # The unit's ExecStart line (continuation lines joined), expanded as systemd does for our settings:
    # the EnvironmentFile's variables, ${VAR} one word, $VAR split at whitespace.
    line=$(sed -e ':a' -e '/\\$/N; s/\\\n//; ta' "$unit" | sed -n 's/^ExecStart=//p')
    echo "$line" > "$work/execstart.txt"
    # EnvironmentFile= semantics: KEY=value per line, the value verbatim (no shell quoting), # comments.
    while IFS= read -r l; do
      case $l in
        '#'*|'') ;;
        *=*) export "${l%%=*}=${l#*=}" ;;
      esac
    done < /etc/wmr/wmr-firmware.env
    mkdir -p /var/lib/wmr-firmware   # the unit's StateDirectory=
    # The plant near the start of the paper's reference (the configuration's trajectory), for $tf seconds.
    "$(emulator)" --bus socketcan:can1 --mode realtime --scenario s1 --tf "$tf" --initial-pose 3.5,7.5,0.46 \
      --log "$work/plant.csv" --stats "$work/emu_stats.json" --idle-timeout 30 --quiet > "$work/emu.out" 2>&1 &
    emu_pid=$!
    ip_stats "$work" before
    eval "set -- $line"
    echo "+ $*"
    # The firmware runs until stopped; the emulator for the configuration's duration_s. Then what
    # `systemctl stop` does: the unit's KillSignal (SIGTERM), and the firmware must end with exit 0.
    "$@" > "$work/fw.out" 2>&1 &
    fw_pid=$!
    wait "$emu_pid"
    note_rc "$work/rc.emulator" $?
    kill -TERM "$fw_pid"
    wait "$fw_pid"
    note_rc "$work/rc.firmware" $?
    ip_stats "$work" after
    cp /var/lib/wmr-firmware/stats.json "$work/fw_stats.json"
    cp /var/lib/wmr-firmware/cycles.csv "$work/fw.csv"
    cat "$work/fw.out"
    ;;
  *) echo "board_guest.sh: unknown group $group" >&2; exit 2 ;;
esac
exit "$status"
