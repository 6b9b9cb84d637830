# shellcheck shell=bash
# shellcheck disable=SC2034,SC2154 # the variables belong to the runner that sources this file
# What the two guest runners share on the host side (tools/vcan-vm/run-in-vcan-guest.sh: user-mode
# Linux; tools/board/run-in-board.sh: qemu-system-aarch64): quoting, timing, the watchdog and the wait
# for the guest, and the hand-back of its results (tools/guest/guest-init-lib.sh writes them).
# The runner sets before sourcing:
#   guest_runner   its name in error messages (run-in-board)
#   guest_tag      the prefix of its report lines (board)
# and before guest_wait / guest_report: run (the run directory), console (the guest console's file),
# timeout_s, pgid (the guest's process group, started with setsid), cmds / descs (the commands).
# Hooks it may redefine: guest_on_stop (after the guest is stopped: remove its state), guest_fail_extra
# (more diagnostics on a failure).

die() { echo "$guest_runner: $*" >&2; exit "${2:-2}"; }
quote() { local s=$1; printf "'%s'" "${s//\'/\'\\\'\'}"; }
now() { date +%s.%N; }
elapsed() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.2f", b - a }'; }

# guest_option ARGS...: one option both runners take (--build-dir, --mount, --timeout, --mem, --env,
# --prepare, -c, -h); sets guest_shift to the words it used. Returns 1 at the end of the options (after
# `--` or before the first word that is not an option); an unknown option is a usage error (exit 2).
guest_option() {
  guest_shift=2
  case $1 in
    --build-dir) build_dir=$2 ;;
    --mount) extra_mounts+=("$2") ;;
    --timeout) timeout_s=$2 ;;
    --mem) mem_mb=$2 ;;
    --env) envs+=("$2") ;;
    --prepare) prepare_only=1; guest_shift=1 ;;
    -c) cmds+=("$2"); descs+=("$2") ;;
    -h|--help) sed -n '2,/^set -uo/p' "$0" | sed '$d; s/^# \{0,1\}//'; exit 0 ;;
    --) guest_shift=1; return 1 ;;
    -*) die "unknown option $1 (see --help)" ;;
    *) guest_shift=0; return 1 ;;
  esac
}

# guest_command_args [CMD ARGS...]: the words after the options are one more command, quoted.
guest_command_args() {
  (($#)) || return 0
  local line="" a
  for a in "$@"; do line+="$(quote "$a") "; done
  cmds+=("$line")
  descs+=("$*")
}

guest_on_stop() { :; }
guest_fail_extra() { :; }

stop_guest() {
  kill -KILL -- "-$pgid" 2>/dev/null
  wait "$pgid" 2>/dev/null
  local sleeper
  sleeper=$(ps -o pid= --ppid "$watchdog" 2>/dev/null)
  # shellcheck disable=SC2086 # none or one pid
  kill "$watchdog" $sleeper 2>/dev/null
}

# Running and not yet a zombie (a zombie still answers kill -0 until it is reaped).
guest_alive() {
  local st
  st=$(sed 's/.*) //' "/proc/$pgid/stat" 2>/dev/null | cut -d' ' -f1) || return 1
  [[ -n $st && $st != Z ]]
}

# guest_wait MATCH POLL_S: waits until the guest writes run/done, stops or passes timeout_s, then stops it
# (the host directories write through, so once "done" exists every result is on the host). A watchdog
# that outlives this script stops the guest if the script itself is killed (ctest's own timeout); it
# checks that the process group is still this guest (MATCH in its command line) before killing.
# Sets t_start, t_init (when run/started appeared; empty if never), t_end, timed_out.
guest_wait() {
  local match=$1 poll_s=$2 deadline
  ( sleep $((timeout_s + 15))
    grep -qs "$match" "/proc/$pgid/cmdline" && kill -KILL -- "-$pgid" ) </dev/null >/dev/null 2>&1 &
  watchdog=$!
  trap 'stop_guest; guest_on_stop; exit 4' INT TERM
  t_init=""
  timed_out=0
  deadline=$(awk -v a="$t_start" -v t="$timeout_s" 'BEGIN { printf "%.3f", a + t }')
  while guest_alive; do
    [[ -z $t_init && -e $run/started ]] && t_init=$(now)
    [[ -e $run/done ]] && break
    if awk -v n="$(now)" -v d="$deadline" 'BEGIN { exit !(n > d) }'; then timed_out=1; break; fi
    sleep "$poll_s"
  done
  [[ -z $t_init && -e $run/started ]] && t_init=$(now)
  stop_guest
  t_end=$(now)
  guest_on_stop
  trap - INT TERM
}

guest_fail() {
  echo "$guest_runner: $1" >&2
  echo "---- guest console (last 40 lines) ----" >&2
  tail -n 40 "$console" >&2
  guest_fail_extra
  echo "---- run files kept in $run ----" >&2
  exit "$2"
}

# guest_report NO_INIT_HINT: the guest's word on the job, as the runner's exit status: 4 if it timed out,
# never reached /init (NO_INIT_HINT says what may be missing), stopped early or reported too few results;
# 3 if its setup failed; else 0 if every command exited 0, or the first failing command's status (1 if that
# was 0 mod 256). On success the run directory is removed (the last ten failed ones are kept).
guest_report() {
  ((timed_out)) && guest_fail "TIMEOUT: the guest did not finish within $timeout_s s (killed)" 4
  [[ -e $run/started ]] || guest_fail "the guest never reached /init ($1)" 4
  local setup nres status=0 idx rc
  setup=$(cat "$run/setup" 2>/dev/null)
  [[ $setup == ok ]] || guest_fail "guest setup failed: ${setup:-no setup status}" 3
  [[ -e $run/done ]] || guest_fail "the guest stopped before the end of the job (crash or poweroff)" 4
  nres=$(wc -l < "$run/results" 2>/dev/null || echo 0)
  ((nres == ${#cmds[@]})) || guest_fail "the guest reported $nres of ${#cmds[@]} command results" 4
  while read -r idx rc _; do
    if [[ $rc != 0 ]]; then
      echo "$guest_tag: command $idx FAILED with exit $rc (${descs[idx - 1]})" >&2
      if ((status == 0)); then status=$rc; ((status % 256)) || status=1; fi
    fi
  done < "$run/results"
  if ((status == 0)); then
    echo "$guest_tag: all ${#cmds[@]} command(s) passed in the guest"
    rm -rf "$run"
    # Keep only the last few failed runs for post-mortems.
    ls -1dt "$vm_dir"/runs/*/ 2>/dev/null | tail -n +11 | xargs -r rm -rf
  fi
  exit "$status"
}
