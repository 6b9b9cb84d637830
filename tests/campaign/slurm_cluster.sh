#!/bin/bash
# slurm_cluster.sh [--keep DIR] CMD [ARGS...]: start a private one-node Slurm cluster, run CMD against it
# (SLURM_CONF exported), stop the cluster. Exit status is CMD's; 77 (CTest: skipped) when not root or
# Slurm/MUNGE are not installed (Debian: slurm-wlm munge, see scripts/install-deps.sh); 1 when the cluster
# does not come up (the daemons' logs are printed).
#
# Nothing outside a fresh temp dir is touched: no /etc/slurm, no /etc/munge, no system munged.
#   - MUNGE: a new key (dd from /dev/urandom) and munged -F with --socket/--key-file/--pid-file/--log-file/
#     --seed-file in the temp dir; slurm.conf points Slurm at that socket with AuthInfo=socket=PATH
#     (slurm.conf(5) of Slurm 22.05: "socket: Path name to a MUNGE daemon socket to use", used by auth/munge
#     and cred/munge).
#   - slurm.conf: SlurmctldHost = NodeName = `hostname -s` at 127.0.0.1, the node line from `slurmd -C`
#     (the real CPU count, sockets/cores/threads and RealMemory), free SlurmctldPort/SlurmdPort,
#     StateSaveLocation/SlurmdSpoolDir/pid and log files in the temp dir, proctrack/linuxproc, task/none,
#     select/cons_tres with CR_Core (memory not consumable: jobs without --mem would otherwise each take the
#     whole node), no accounting, an empty plugstack.conf.
#   - When `unshare` works (root), everything runs in private network + PID + mount namespaces: the daemons
#     listen on a loopback nobody else sees, and when this script (PID 1 there) exits, the kernel kills every
#     process left (slurmstepd, job steps). Otherwise the host's loopback is used with free ports.
#   - slurmctld -D and slurmd -D run in the background; a trap on every exit sends TERM, waits, then KILL,
#     and removes the temp dir (kept with --keep DIR: copied there first, for debugging).
# Waits poll sinfo/squeue with generous limits (a busy 2-core machine): WMR_SLURM_UP_TIMEOUT_S (default 120).
set -uo pipefail

keep=""
if [[ "${1:-}" == "--keep" ]]; then keep="$2"; shift 2; fi
if (($# == 0)); then
  echo "usage: slurm_cluster.sh [--keep DIR] CMD [ARGS...]" >&2
  exit 2
fi

skip() { echo "SKIP: slurm_cluster.sh: $*" >&2; exit 77; }
[[ $(id -u) -eq 0 ]] || skip "needs root (a private slurmctld/slurmd/munged); run as root or in CI"
for tool in munged slurmctld slurmd sbatch sinfo squeue scontrol; do
  command -v "$tool" >/dev/null 2>&1 || [[ -x /usr/sbin/$tool ]] ||
    skip "'$tool' is not installed (Debian: apt-get install slurm-wlm munge; scripts/install-deps.sh)"
done
PATH=$PATH:/usr/sbin

# Re-run inside private net/pid/mount namespaces when possible (see above).
if [[ "${WMR_SLURM_NS:-}" != "1" && "${WMR_SLURM_NO_NS:-}" != "1" ]] && unshare --net --pid --fork --mount-proc true 2>/dev/null; then
  export WMR_SLURM_NS=1
  exec unshare --net --pid --fork --mount-proc -- "$0" ${keep:+--keep "$keep"} "$@"
fi
if [[ "${WMR_SLURM_NS:-}" == "1" ]]; then
  ip link set lo up
  # Slurm resolves with AI_ADDRCONFIG, which glibc answers only when some IPv4 address other than 127.0.0.1
  # is configured: give lo a second one (this namespace only).
  ip addr add 127.0.1.1/32 dev lo
fi

up_timeout_s=${WMR_SLURM_UP_TIMEOUT_S:-120}
host=$(hostname -s)
tmp=$(mktemp -d /tmp/wmr-slurm.XXXXXX)
# munged wants every directory on the socket's path searchable by all (it is root-owned, nobody else writes).
chmod 755 "$tmp"
mkdir -m 700 "$tmp/munge" "$tmp/state" "$tmp/spool"
mkdir -m 755 "$tmp/run" "$tmp/log"

pids=()
cleanup() {
  local rc=$?
  trap - EXIT INT TERM HUP
  if [[ -n "${SLURM_CONF:-}" && -f "$SLURM_CONF" ]]; then
    timeout 10 scancel --full --quiet --user=root 2>/dev/null || true
  fi
  local p i
  for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
  for ((i = 0; i < 50; ++i)); do
    local alive=0
    for p in "${pids[@]}"; do kill -0 "$p" 2>/dev/null && alive=1; done
    ((alive)) || break
    sleep 0.2
  done
  for p in "${pids[@]}"; do kill -KILL "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do wait "$p" 2>/dev/null || true; done
  if [[ -n "$keep" ]]; then mkdir -p "$keep" && cp -a "$tmp/." "$keep/" 2>/dev/null; fi
  rm -rf "$tmp"
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM
trap 'exit 129' HUP

show_logs() {
  local f
  for f in "$tmp"/log/*; do
    [[ -f "$f" ]] || continue
    echo "---- $(basename "$f") (last 40 lines)" >&2
    tail -n 40 "$f" >&2
  done
}

free_port() {
  /usr/bin/python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'
}

# MUNGE.
dd if=/dev/urandom of="$tmp/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$tmp/munge/munge.key"
sock="$tmp/run/munge.socket"
munged -F --socket="$sock" --key-file="$tmp/munge/munge.key" --pid-file="$tmp/run/munged.pid" \
  --log-file="$tmp/log/munged.log" --seed-file="$tmp/munge/munged.seed" >"$tmp/log/munged.out" 2>&1 &
pids+=($!)
for ((i = 0; i < up_timeout_s * 5; ++i)); do
  [[ -S "$sock" ]] && munge -S "$sock" -n 2>/dev/null | unmunge -S "$sock" >/dev/null 2>&1 && break
  sleep 0.2
done
if ! munge -S "$sock" -n 2>/dev/null | unmunge -S "$sock" >/dev/null 2>&1; then
  echo "slurm_cluster.sh: munged did not come up" >&2; show_logs; exit 1
fi

# slurm.conf.
ctld_port=$(free_port)
slurmd_port=$(free_port)
while [[ "$slurmd_port" == "$ctld_port" ]]; do slurmd_port=$(free_port); done
# `slurmd -C`: "NodeName=vm CPUs=2 Boards=1 SocketsPerBoard=1 CoresPerSocket=2 ThreadsPerCore=1 RealMemory=24104"
node_hw=$(slurmd -C | head -n 1 | sed -e 's/^NodeName=[^ ]* //')
[[ "$node_hw" == *CPUs=* && "$node_hw" == *RealMemory=* ]] || {
  echo "slurm_cluster.sh: unexpected 'slurmd -C' output: $node_hw" >&2; exit 1; }
: >"$tmp/plugstack.conf"
cat >"$tmp/slurm.conf" <<EOF
# Generated by tests/campaign/slurm_cluster.sh: a private one-node cluster in $tmp.
ClusterName=wmrtest
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$sock
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/run/slurmctld.pid
SlurmdPidFile=$tmp/run/slurmd.pid
SlurmctldLogFile=$tmp/log/slurmctld.log
SlurmdLogFile=$tmp/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
PlugStackConfig=$tmp/plugstack.conf
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SwitchType=switch/none
SchedulerType=sched/backfill
SchedulerParameters=sched_interval=2,bf_interval=2
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
MessageTimeout=60
SlurmdTimeout=300
SlurmctldTimeout=300
KillWait=5
MinJobAge=300
NodeName=$host NodeAddr=127.0.0.1 $node_hw State=UNKNOWN
PartitionName=wmr Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF="$tmp/slurm.conf"

slurmctld -D -i -f "$SLURM_CONF" >"$tmp/log/slurmctld.out" 2>&1 &
pids+=($!)
slurmd -D -N "$host" -f "$SLURM_CONF" >"$tmp/log/slurmd.out" 2>&1 &
pids+=($!)

# Wait until the node is idle (the controller answers and the node registered).
state=""
for ((i = 0; i < up_timeout_s * 2; ++i)); do
  state=$(timeout 20 sinfo -h -n "$host" -o %t 2>/dev/null | head -n 1)
  [[ "$state" == idle ]] && break
  for p in "${pids[@]}"; do
    kill -0 "$p" 2>/dev/null || { echo "slurm_cluster.sh: a daemon exited (pid $p)" >&2; show_logs; exit 1; }
  done
  sleep 0.5
done
if [[ "$state" != idle ]]; then
  echo "slurm_cluster.sh: node '$host' not idle after ${up_timeout_s} s (state '${state}')" >&2
  show_logs
  exit 1
fi
echo "slurm_cluster.sh: node $host idle (${node_hw%% Boards*}, ports $ctld_port/$slurmd_port, $tmp)" >&2

"$@"
rc=$?
if ((rc != 0)); then show_logs; fi
exit "$rc"
