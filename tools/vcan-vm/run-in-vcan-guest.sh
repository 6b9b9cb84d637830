#!/usr/bin/env bash
# Runs commands on real SocketCAN (vcan0, vcan1) inside a small Linux guest: user-mode Linux (Debian's
# user-mode-linux, no root or KVM needed) with a busybox-static initramfs. Our binaries are reached through
# hostfs at the same absolute paths as on the host; their output and exit status come back through hostfs.
# If the host itself has vcan0 (a developer laptop after `modprobe vcan`), the commands run natively.
#
# Usage: run-in-vcan-guest.sh [options] [--] CMD [ARGS...]
#        run-in-vcan-guest.sh [options] -c 'SHELL LINE' [-c 'SHELL LINE' ...]
#   --build-dir DIR   cache (initramfs) and run files go under DIR/vcan-vm (default: $WMR_VCAN_BUILD_DIR or .)
#   --mount DIR       extra host directory visible read-write in the guest (repeatable); the build dir, the
#                     source tree and the working directory are always mounted
#   --timeout SEC     kill the guest after SEC seconds (default 120)
#   --vcan N          number of vcan interfaces (vcan0..vcanN-1, default 2)
#   --mem MB          guest RAM (default 256)
#   --env NAME=VALUE  exported to the commands (repeatable)
#   --mode auto|vm|native   auto (default; or $WMR_VCAN_MODE): native if the host has vcan0, else the guest
#   --prepare         only prepare (and cache) the guest image, then exit
# Commands run one after another in the current directory; in the guest with busybox sh (PATH: busybox,
# then the host's /usr read-only, so dynamically linked binaries and can-utils work too; static binaries
# need nothing). The environment in the guest has WMR_VCAN_GUEST=1, WMR_VCAN_IFACES, WMR_SOURCE_DIR,
# WMR_BUILD_DIR. A multi-process test is a shell script that starts its processes with & and waits.
#
# Exit status: 0 if every command exited 0; else the first failing command's status (1 if that was 0 mod
# 256); 2 if the guest kernel or its CAN modules cannot be had; 3 if the guest setup (modules, vcan) failed;
# 4 if the guest did not finish (timeout, crash). Never 0 without the guest's own word that all passed.
set -uo pipefail

script_dir=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
source_dir=$(cd "$script_dir/../.." && pwd)
guest_lib_dir=$source_dir/tools/guest  # what this runner shares with tools/board/run-in-board.sh

build_dir=${WMR_VCAN_BUILD_DIR:-$PWD}
timeout_s=120
vcan_count=2
mem_mb=256
mode=${WMR_VCAN_MODE:-auto}
prepare_only=0
extra_mounts=()
envs=()
cmds=()     # shell lines, already quoted
descs=()

guest_runner="run-in-vcan-guest"
guest_tag=vcan-guest
# die, quote, now, elapsed, guest_wait, guest_report: what this runner shares with tools/board/run-in-board.sh.
# shellcheck source=../guest/guest-host-lib.sh
. "$guest_lib_dir/guest-host-lib.sh"

while (($#)); do
  case $1 in
    --vcan) vcan_count=$2; shift 2 ;;
    --mode) mode=$2; shift 2 ;;
    *) guest_option "$@" || { shift "$guest_shift"; break; }; shift "$guest_shift" ;;
  esac
done
guest_command_args "$@"
((${#cmds[@]} || prepare_only)) || die "no command given (see --help)"
[[ $timeout_s =~ ^[0-9]+$ && $vcan_count =~ ^[0-9]+$ && $mem_mb =~ ^[0-9]+$ ]] || die "--timeout, --vcan, --mem take integers"
((vcan_count >= 1)) || die "--vcan must be at least 1"
mkdir -p "$build_dir" || die "cannot create $build_dir"
build_dir=$(cd "$build_dir" && pwd)

# ---------------------------------------------------------------- native: the host has vcan0 itself
host_has_vcan() { [[ -d /sys/class/net/vcan0 ]] && ip -details link show vcan0 2>/dev/null | grep -qw vcan; }

run_native() {
  echo "vcan: native run on the host's vcan0 (kernel $(uname -r)); no guest"
  local rc=0 first_fail=0 i t0 t1 r
  export WMR_VCAN_IFACES WMR_SOURCE_DIR=$source_dir WMR_BUILD_DIR=$build_dir
  WMR_VCAN_IFACES=$(cd /sys/class/net && ls -d vcan* 2>/dev/null | tr '\n' ' ')
  for e in "${envs[@]}"; do export "${e?}"; done
  for i in "${!cmds[@]}"; do
    echo "=== [$((i + 1))/${#cmds[@]}] ${descs[i]}"
    t0=$(now)
    bash -c "${cmds[i]}" </dev/null 2>&1
    r=$?
    t1=$(now)
    echo "--- [$((i + 1))/${#cmds[@]}] exit $r, $(elapsed "$t0" "$t1") s on the host"
    if ((r != 0 && first_fail == 0)); then first_fail=$r; rc=1; fi
  done
  ((rc == 0)) && return 0
  (( first_fail % 256 )) && return "$first_fail"
  return 1
}

case $mode in
  native)
    host_has_vcan || die "--mode native but the host has no vcan0"
    ((prepare_only)) && exit 0
    run_native; exit $? ;;
  auto)
    if host_has_vcan && ((!prepare_only)); then run_native; exit $?; fi ;;
  vm) ;;
  *) die "--mode must be auto, vm or native" ;;
esac

# ---------------------------------------------------------------- the guest kernel and its modules
uml=${WMR_UML_KERNEL:-/usr/bin/linux}
[[ -x $uml ]] || die "no guest kernel: $uml is missing (install Debian's user-mode-linux: scripts/install-deps.sh), and the host has no vcan0. Cannot run vcan tests."
busybox=${WMR_BUSYBOX:-/bin/busybox}
if [[ ! -x $busybox ]] || readelf -l "$busybox" 2>/dev/null | grep -q INTERP; then
  die "no static busybox at $busybox (install busybox-static: scripts/install-deps.sh). Cannot build the guest."
fi
kver=$(timeout 10 "$uml" --version </dev/null 2>/dev/null | head -n1)
moddir=/usr/lib/uml/modules/$kver
if [[ -z $kver || ! -d $moddir ]]; then
  die "guest kernel $uml (version '${kver:-?}') has no module directory $moddir. Cannot load vcan."
fi
declare -A modpath
for m in can-dev vcan can can-raw; do
  modpath[$m]=$(find "$moddir" -name "$m.ko" -print -quit)
  [[ -n ${modpath[$m]} ]] || die "guest kernel $kver lacks the module $m.ko under $moddir. Cannot create vcan0."
done

vm_dir=$build_dir/vcan-vm
mkdir -p "$vm_dir/runs" "$vm_dir/uml" "$vm_dir/tmp" || die "cannot create $vm_dir"

prep_t0=$(now)
# Two tests may prepare at once (ctest -j): one prepares, the other waits and finds the cache.
exec 9>"$vm_dir/prepare.lock"
flock 9 || die "cannot lock $vm_dir/prepare.lock"
# UML backs guest RAM with a file in $TMPDIR that it maps executable: never on a noexec mount. Prefer
# tmpfs (/dev/shm: guest RAM never written back to disk), then $TMPDIR or /tmp, then the build dir.
exec_ok() {
  [[ -d $1 && -w $1 ]] || return 1
  ! findmnt -no OPTIONS --target "$1" 2>/dev/null | tr ',' '\n' | grep -qx noexec
}
ram_dir=""
for d in /dev/shm "${TMPDIR:-/tmp}" "$vm_dir/tmp"; do
  if exec_ok "$d"; then ram_dir=$d; break; fi
done
[[ -n $ram_dir ]] || die "no directory for UML's RAM file allows exec mappings (/dev/shm, ${TMPDIR:-/tmp}, $vm_dir/tmp are noexec or read-only)"

# UML 6.1 cannot restore FPU state on hosts with a large XSAVE area (AMX): see uml-xstate-shim.c.
shim_src=$script_dir/uml-xstate-shim.c
shim_key=$(sha256sum "$shim_src" | cut -c1-16)
shim=$vm_dir/uml-xstate-shim-$shim_key.so
preload=()
prep_state=cached
if [[ ! -s $shim ]]; then
  prep_state=built
  if "${CC:-cc}" -O2 -Wall -Wextra -shared -fPIC -o "$shim.part" "$shim_src" -ldl 2>"$vm_dir/shim-build.log"; then
    mv "$shim.part" "$shim"
  else
    echo "run-in-vcan-guest: warning: could not build $shim_src (see $vm_dir/shim-build.log); booting without it" >&2
  fi
fi
[[ -s $shim ]] && preload=(env "LD_PRELOAD=$shim")

# ---------------------------------------------------------------- the initramfs (cached)
key=$( { echo "$kver"; sha256sum "$busybox" "$script_dir/guest-init.sh" "$guest_lib_dir/guest-init-lib.sh" "${modpath[@]}"; } | sha256sum | cut -c1-16)
initrd=$vm_dir/initramfs-$key.cpio.gz
if [[ ! -s $initrd ]]; then
  prep_state=built
  stage=$(mktemp -d "$vm_dir/stage.XXXXXX") || die "mktemp failed"
  (
    set -e
    cd "$stage"
    mkdir -p bin sbin usr proc sys dev tmp etc wmr-modules
    cp "$busybox" bin/busybox
    for a in $(bin/busybox --list); do [[ $a == busybox ]] || ln -s busybox "bin/$a"; done
    # Debian is merged-/usr: with the host's /usr mounted read-only, dynamic binaries find their loader.
    ln -s usr/lib lib
    ln -s usr/lib64 lib64
    for m in can-dev vcan can can-raw; do cp "${modpath[$m]}" "wmr-modules/$m.ko"; done
    cp "$script_dir/guest-init.sh" init
    chmod 755 init
    cp "$guest_lib_dir/guest-init-lib.sh" guest-init-lib.sh
    echo "root:x:0:0:root:/:/bin/sh" > etc/passwd
    echo "root:x:0:" > etc/group
    find . -mindepth 1 | sed 's|^\./||' | bin/busybox cpio -o -H newc 2>/dev/null | gzip -1 > "$initrd.part"
  ) || { rm -rf "$stage"; die "building the initramfs failed"; }
  mv "$initrd.part" "$initrd"
  rm -rf "$stage"
  # Older images of other keys are stale.
  find "$vm_dir" -maxdepth 1 -name 'initramfs-*.cpio.gz' ! -name "initramfs-$key.cpio.gz" -delete
fi
exec 9>&-
prep_t1=$(now)
echo "vcan-guest: image $prep_state in $(elapsed "$prep_t0" "$prep_t1") s ($(du -k "$initrd" | cut -f1) KiB, user-mode Linux $kver)"
((prepare_only)) && exit 0

# ---------------------------------------------------------------- the job
umid=wmr-$$-$RANDOM
run=$vm_dir/runs/$umid
mkdir -p "$run" || die "cannot create $run"
cwd=$PWD
mounts=("$source_dir" "$build_dir" "$cwd" "${extra_mounts[@]}")
# Keep the outermost of nested directories (hostfs of a parent already shows its children) and never "/".
uniq_mounts=()
for m in "${mounts[@]}"; do
  m=$(cd "$m" 2>/dev/null && pwd) || die "cannot mount $m: no such directory"
  [[ $m == / ]] && die "refusing to mount the host's / into the guest"
  [[ $m == /usr || $m == /usr/* ]] && continue
  keep=1
  for o in "${mounts[@]}"; do
    o=$(cd "$o" && pwd)
    [[ $o != "$m" && $m == "$o"/* ]] && keep=0
  done
  ((keep)) && [[ " ${uniq_mounts[*]} " != *" $m "* ]] && uniq_mounts+=("$m")
done
for m in "${uniq_mounts[@]}"; do [[ $m =~ [[:space:]] ]] && die "paths with spaces cannot be mounted: '$m'"; done
[[ $run =~ [[:space:]] ]] && die "the build dir path must not contain spaces: $run"

ifaces=""
for ((i = 0; i < vcan_count; i++)); do ifaces+="vcan$i "; done
{
  echo "# generated by run-in-vcan-guest.sh"
  echo "WMR_MOUNTS_RW=$(quote "${uniq_mounts[*]}")"
  echo "WMR_MOUNTS_RO='/usr'"
  echo "WMR_VCAN_COUNT=$vcan_count"
  echo "WMR_CWD=$(quote "$cwd")"
  echo "WMR_NCMDS=${#cmds[@]}"
  echo "export WMR_VCAN_IFACES=$(quote "${ifaces% }")"
  echo "export WMR_SOURCE_DIR=$(quote "$source_dir") WMR_BUILD_DIR=$(quote "$build_dir")"
  echo "export HOME=/tmp TMPDIR=/tmp"
  for e in "${envs[@]}"; do echo "export $(quote "$e")"; done
  for i in "${!cmds[@]}"; do
    echo "WMR_DESC_$((i + 1))=$(quote "${descs[i]}")"
    echo "wmr_cmd_$((i + 1))() {"
    echo "${cmds[i]}"
    echo "}"
  done
} > "$run/job.sh"

# ---------------------------------------------------------------- boot, with a hard timeout
console=$run/console.log
# The RAID6 and XOR speed benchmarks (for btrfs and md, which the guest never uses) take ~0.8 s of a
# ~1.4 s boot; skip them and btrfs. Set WMR_VCAN_FULL_BOOT=1 to boot with every initcall.
# shellcheck disable=SC2054 # one kernel argument, commas included
skip_initcalls=(initcall_blacklist=raid6_select_algo,calibrate_xor_blocks,init_btrfs_fs)
[[ ${WMR_VCAN_FULL_BOOT:-0} == 1 ]] && skip_initcalls=()
t_start=$(now)
TMPDIR=$ram_dir TMP=$ram_dir TEMP=$ram_dir setsid "${preload[@]}" "$uml" \
  mem="${mem_mb}M" initrd="$initrd" con0=null,fd:1 con=null ssl=null \
  umid="$umid" uml_dir="$vm_dir/uml" quiet pty.legacy_count=0 panic=-1 "${skip_initcalls[@]}" \
  wmr_run="$run" </dev/null >"$console" 2>&1 &
pgid=$!
# hostfs writes through to the host file at each write(), so once "done" exists every result is on
# the host: the guest is stopped then rather than waited for (0.3-1.7 s of poweroff under load). The group
# kill also takes UML's helper processes, which survive UML itself.
guest_on_stop() { rm -rf "$vm_dir/uml/$umid"; }
guest_wait "umid=$umid" 0.02

# ---------------------------------------------------------------- report
[[ -r $run/output.log ]] && cat "$run/output.log"
boot_s=${t_init:+$(elapsed "$t_start" "$t_init")}
guest_up=$(cat "$run/started" 2>/dev/null)
echo "vcan-guest: user-mode Linux $kver, boot to /init ${boot_s:-n/a} s (guest uptime ${guest_up:-n/a} s), total wall $(elapsed "$t_start" "$t_end") s"

guest_report "UML could not boot?"
