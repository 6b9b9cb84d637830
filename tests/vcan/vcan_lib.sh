# Shell helpers for multi-process vcan tests (POSIX sh: busybox sh in the guest, sh/bash on a host).
# Source it from a test script:  . "$(dirname "$0")/vcan_lib.sh"
#   vcan_start NAME CMD [ARGS...]  start CMD in the background; its output goes to $VCAN_TMP/NAME.log
#   vcan_wait_file FILE [SECONDS]  wait until FILE exists (a process says it is ready); 1 on timeout
#   vcan_wait_all                  wait for every started process, print each one's output (prefixed
#                                  "[NAME] ") and exit status; 0 only if all exited 0
#   vcan_kill_all                  stop every started process (after a failed vcan_wait_file, say)
# Timeouts here only bound a hang; the guest runner's --timeout is the hard limit.
VCAN_JOBS=""
VCAN_TMP=${TMPDIR:-/tmp}/vcan.$$
mkdir -p "$VCAN_TMP"

vcan_start() {
  _name=$1
  shift
  "$@" > "$VCAN_TMP/$_name.log" 2>&1 &
  VCAN_JOBS="$VCAN_JOBS $_name:$!"
}

vcan_wait_file() {
  _limit=$(( ${2:-10} * 20 ))
  _n=0
  while [ ! -e "$1" ]; do
    _n=$((_n + 1))
    if [ "$_n" -gt "$_limit" ]; then
      echo "vcan_wait_file: $1 did not appear within ${2:-10} s" >&2
      return 1
    fi
    sleep 0.05
  done
  return 0
}

vcan_wait_all() {
  _all=0
  for _job in $VCAN_JOBS; do
    _name=${_job%%:*}
    wait "${_job##*:}"
    _rc=$?
    sed "s/^/[$_name] /" "$VCAN_TMP/$_name.log"
    echo "process $_name: exit $_rc"
    [ "$_rc" -eq 0 ] || _all=1
  done
  VCAN_JOBS=""
  rm -rf "$VCAN_TMP"
  return $_all
}

vcan_kill_all() {
  for _job in $VCAN_JOBS; do kill "${_job##*:}" 2>/dev/null; done
}
