# shellcheck shell=dash
# shellcheck disable=SC2154 # R, GUEST_NAME, GUEST_FS and job.sh's variables come from the sourcing /init
# What the /init of both guests shares (tools/vcan-vm/guest-init.sh: user-mode Linux, hostfs;
# tools/board/guest-init.sh: qemu-system-aarch64, 9p). Copied into each initramfs as /guest-init-lib.sh
# and sourced by its /init, which sets before sourcing:
#   GUEST_NAME  the prefix of its messages (vcan-guest, board-guest)
#   GUEST_FS    the file system type of the host directories (hostfs, 9p): unmounted before poweroff
# The run directory R (job.sh, started, output.log, results, setup, done) is described in each /init.

# Flush and unmount the host directories (deepest first) so every write has reached the host, then stop.
halt_guest() {
  sync
  for m in $(awk -v fs="$GUEST_FS" '$3 == fs { print $2 }' /proc/mounts | sort -r); do umount "$m" 2>/dev/null; done
  poweroff -f
  sleep 5
}

uptime_s() { cut -d' ' -f1 /proc/uptime; }

# setup_fail STEP: the setup status for the host, the last kernel messages, then stop.
setup_fail() {
  echo "$1" > "$R/setup"
  echo "$GUEST_NAME: setup failed: $1" >> "$R/output.log"
  dmesg | tail -n 30 >> "$R/output.log"
  echo "setup-failed" > "$R/done"
  halt_guest
}

# run_job: the commands of job.sh (wmr_cmd_1 .. wmr_cmd_$WMR_NCMDS) one after another in $WMR_CWD, each
# with a header and a footer in output.log and a line "<index> <exit status> <seconds>" in results; then
# "done" and poweroff.
run_job() {
  n=1
  while [ "$n" -le "$WMR_NCMDS" ]; do
    desc=""
    eval "desc=\$WMR_DESC_$n"
    echo "=== [$n/$WMR_NCMDS] $desc" >> "$R/output.log"
    t0=$(uptime_s)
    ( cd "$WMR_CWD" || exit 126; "wmr_cmd_$n" ) >> "$R/output.log" 2>&1 < /dev/null
    rc=$?
    t1=$(uptime_s)
    secs=$(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.2f", b - a }')
    echo "--- [$n/$WMR_NCMDS] exit $rc, $secs s in the guest" >> "$R/output.log"
    echo "$n $rc $secs" >> "$R/results"
    n=$((n + 1))
  done
  echo "finished $(uptime_s)" > "$R/done"
  halt_guest
}
