#!/usr/bin/env bash
# Runs commands on an emulated onboard computer: qemu-system-aarch64 -M virt with Debian's arm64 kernel and
# two (or more) SJA1000 CAN controllers (kvaser_pci) on one qemu CAN bus, so can0 and can1 see each other's
# frames through a real driver path (bitrate, restart-ms, a transmit queue that fills, frames lost under a
# burst). The guest userland is an initramfs of Debian arm64 packages (busybox-static, iproute2 and its
# libraries, can-utils). Our binaries (the aarch64-static build) are reached over virtio-9p at the same
# absolute paths as on the host; their output and exit status come back the same way.
#
# Usage: run-in-board.sh [options] [--] CMD [ARGS...]
#        run-in-board.sh [options] -c 'SHELL LINE' [-c 'SHELL LINE' ...]
#   --build-dir DIR   the image and the run files go under DIR/board (default: $WMR_BOARD_BUILD_DIR or .)
#   --kernel K        arm64 (default; or $WMR_BOARD_KERNEL): Debian's ordinary arm64 kernel | rt: its
#                     PREEMPT_RT build (linux-image-rt-arm64)
#   --mount DIR       extra host directory visible read-write in the guest (repeatable); the build dir, the
#                     source tree and the working directory are always mounted
#   --timeout SEC     kill the guest after SEC seconds (default 300)
#   --can N           number of CAN controllers on the bus (can0..canN-1, default 2)
#   --no-can-up       leave the CAN interfaces down (default: deploy/can-up.sh brings each one up)
#   --smp N           guest CPUs (default 2)
#   --mem MB          guest RAM (default 512)
#   --env NAME=VALUE  exported to the commands (repeatable)
#   --prepare         only fetch the packages and build (and cache) the guest image, then exit
# The Debian packages (arm64) come from `apt-get download` (the apt lists need the arm64 architecture:
# scripts/install-deps.sh adds it) into $WMR_BOARD_CACHE (default ~/.cache/wmr-board) and are fetched once.
# Commands run one after another in the current directory with busybox sh in the guest. The environment
# there has WMR_BOARD_GUEST=1, WMR_SOURCE_DIR, WMR_BUILD_DIR, WMR_BOARD_KERNEL.
#
# Exit status: 0 if every command exited 0; else the first failing command's status (1 if that was 0 mod
# 256); 2 if qemu, the kernel or the packages cannot be had; 3 if the guest setup (modules, CAN) failed;
# 4 if the guest did not finish (timeout, crash). Never 0 without the guest's own word that all passed.
set -uo pipefail

script_dir=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
source_dir=$(cd "$script_dir/../.." && pwd)
guest_lib_dir=$source_dir/tools/guest  # what this runner shares with tools/vcan-vm/run-in-vcan-guest.sh

build_dir=${WMR_BOARD_BUILD_DIR:-$PWD}
cache_dir=${WMR_BOARD_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/wmr-board}
kernel=${WMR_BOARD_KERNEL:-arm64}
timeout_s=300
can_count=2
can_up=1
smp=2
mem_mb=512
prepare_only=0
extra_mounts=()
envs=()
cmds=()
descs=()

guest_runner="run-in-board"
guest_tag=board
# die, quote, now, elapsed, guest_wait, guest_report: what this runner shares with tools/vcan-vm/run-in-vcan-guest.sh.
# shellcheck source=../guest/guest-host-lib.sh
. "$guest_lib_dir/guest-host-lib.sh"

while (($#)); do
  case $1 in
    --kernel) kernel=$2; shift 2 ;;
    --can) can_count=$2; shift 2 ;;
    --no-can-up) can_up=0; shift ;;
    --smp) smp=$2; shift 2 ;;
    *) guest_option "$@" || { shift "$guest_shift"; break; }; shift "$guest_shift" ;;
  esac
done
guest_command_args "$@"
((${#cmds[@]} || prepare_only)) || die "no command given (see --help)"
for v in timeout_s can_count smp mem_mb; do
  [[ ${!v} =~ ^[0-9]+$ ]] || die "--${v%_*} takes an integer, not '${!v}'"
done
((can_count >= 1 && can_count <= 8)) || die "--can must be in [1, 8]"
((smp >= 1 && smp <= 8)) || die "--smp must be in [1, 8]"
case $kernel in
  arm64) meta=linux-image-arm64 ;;
  rt) meta=linux-image-rt-arm64 ;;
  *) die "--kernel must be arm64 or rt, not '$kernel'" ;;
esac
mkdir -p "$build_dir" || die "cannot create $build_dir"
build_dir=$(cd "$build_dir" && pwd)

qemu=${WMR_BOARD_QEMU:-qemu-system-aarch64}
command -v "$qemu" >/dev/null || die "no $qemu (Debian package qemu-system-arm: scripts/install-deps.sh)"
command -v aarch64-linux-gnu-objcopy >/dev/null || die "no aarch64-linux-gnu-objcopy (binutils-aarch64-linux-gnu, with g++-aarch64-linux-gnu)"
busybox_host=/bin/busybox   # the host's busybox writes the cpio archive
[[ -x $busybox_host ]] || die "no $busybox_host (busybox-static: scripts/install-deps.sh)"

vm_dir=$build_dir/board
mkdir -p "$vm_dir/runs" "$cache_dir/debs" || die "cannot create $vm_dir or $cache_dir"
prep_t0=$(now)
# Tests may prepare at once (ctest -j): one fetches and builds, the others wait and find the cache.
exec 9>"$cache_dir/fetch.lock"
flock 9 || die "cannot lock $cache_dir/fetch.lock"

# ---------------------------------------------------------------- the Debian packages (arm64, cached)
# The guest's userland: busybox, iproute2 (busybox ip cannot set "type can bitrate") with the libraries its
# ip needs, can-utils (cangen, candump). The closure is checked below (every NEEDED library present).
user_packages=(busybox-static libc6 iproute2 libbpf1 libelf1 libmnl0 libbsd0 libmd0 libcap2 zlib1g can-utils)
prep_state=cached
fetch() {  # fetch PACKAGE...: apt-get download of the arm64 packages not yet in the cache
  local need=() p
  for p in "$@"; do
    compgen -G "$cache_dir/debs/${p}_*_arm64.deb" >/dev/null || need+=("$p:arm64")
  done
  ((${#need[@]})) || return 0
  prep_state=fetched
  local tmp
  tmp=$(mktemp -d "$cache_dir/dl.XXXXXX") || return 1
  echo "run-in-board: apt-get download ${need[*]}" >&2
  # apt-get download writes into the current directory; as root it warns that _apt cannot write there.
  if ! (cd "$tmp" && apt-get download -q "${need[@]}" 2>&1 | { grep -v "^W: Download is performed unsandboxed" >&2 || true; }); then
    rm -rf "$tmp"; return 1
  fi
  compgen -G "$tmp/*.deb" >/dev/null || { rm -rf "$tmp"; return 1; }
  mv "$tmp"/*.deb "$cache_dir/debs/" && rmdir "$tmp"
}
# The kernel: the package the meta-package depends on today (linux-image-6.1.0-N-arm64), its -unsigned
# build (the same kernel without the Secure Boot signature, which qemu does not need). Offline, the last
# one resolved is used.
kpkg=$(apt-cache depends "$meta:arm64" 2>/dev/null | awk '$1 == "Depends:" && $2 ~ /^linux-image-/ { sub(/:arm64$/, "", $2); print $2; exit }')
if [[ -n $kpkg ]]; then
  kpkg=$kpkg-unsigned
  echo "$kpkg" > "$cache_dir/kernel-$kernel"
else
  kpkg=$(cat "$cache_dir/kernel-$kernel" 2>/dev/null)
  [[ -n $kpkg ]] || die "apt-cache knows no $meta:arm64 and nothing is cached: run scripts/install-deps.sh (it adds the arm64 architecture to apt and updates its lists)"
fi
fetch "$kpkg" "${user_packages[@]}" || die "apt-get download failed (apt lists without arm64? run scripts/install-deps.sh)"
kdeb=$(ls -1 "$cache_dir/debs/${kpkg}"_*_arm64.deb | tail -n 1)
udebs=()
for p in "${user_packages[@]}"; do udebs+=("$(ls -1 "$cache_dir/debs/${p}"_*_arm64.deb | tail -n 1)"); done

# ---------------------------------------------------------------- kernel, modules (cached per kernel)
kdir=$cache_dir/${kpkg}
if [[ ! -s $kdir/ok ]]; then
  prep_state=built
  rm -rf "$kdir"
  mkdir -p "$kdir/x" || die "cannot create $kdir"
  dpkg-deb -x "$kdeb" "$kdir/x" || die "dpkg-deb -x $kdeb failed"
  echo ok > "$kdir/ok"
fi
vmlinuz=$(ls -1 "$kdir"/x/boot/vmlinuz-* 2>/dev/null | head -n 1)
kver=${vmlinuz##*/vmlinuz-}
moddir=$kdir/x/lib/modules/$kver
[[ -s $vmlinuz && -d $moddir ]] || die "$kdeb has no boot/vmlinuz-* or lib/modules/<version>"
# Modules in load order, dependencies first (each module's .modinfo "depends=").
wanted_modules=(virtio_pci 9pnet_virtio 9p can-raw kvaser_pci)
declare -A mod_file=() mod_done=()
mod_order=()
modinfo_depends() {
  local f=$1 tmp
  tmp=$(mktemp) || return 1
  aarch64-linux-gnu-objcopy -O binary --only-section=.modinfo "$f" "$tmp" 2>/dev/null
  tr '\0' '\n' < "$tmp" | sed -n 's/^depends=//p' | tr ',' ' '
  rm -f "$tmp"
}
add_module() {
  local m=$1 f d
  [[ -n ${mod_done[$m]:-} ]] && return 0
  mod_done[$m]=1
  f=$(find "$moddir" \( -name "$m.ko" -o -name "${m//-/_}.ko" -o -name "${m//_/-}.ko" \) -print -quit)
  [[ -n $f ]] || die "kernel $kver has no module $m.ko (compressed modules are not supported here)"
  for d in $(modinfo_depends "$f"); do add_module "$d"; done
  mod_file[$m]=$f
  mod_order+=("$m")
}
for m in "${wanted_modules[@]}"; do add_module "$m"; done

# ---------------------------------------------------------------- the initramfs (cached)
key=$( { echo "$kpkg ${mod_order[*]}"; basename -a "${udebs[@]}"; sha256sum "$script_dir/guest-init.sh" "$guest_lib_dir/guest-init-lib.sh"; } | sha256sum | cut -c1-16)
initrd=$vm_dir/initramfs-$kernel-$key.cpio.gz
if [[ ! -s $initrd ]]; then
  prep_state=built
  stage=$(mktemp -d "$vm_dir/stage.XXXXXX") || die "mktemp failed"
  (
    set -e
    for d in "${udebs[@]}"; do dpkg-deb -x "$d" "$stage"; done
    cd "$stage"
    # Documentation, locales and iconv modules: not needed in the guest (a third of the image).
    rm -rf usr/share/doc usr/share/man usr/share/locale usr/share/info usr/share/lintian usr/lib/aarch64-linux-gnu/gconv
    mkdir -p proc sys dev tmp run etc wmr-modules var/lib
    [[ -x bin/busybox ]] || { echo "busybox-static has no bin/busybox" >&2; exit 1; }
    # Applet links for the names no package provides (the same busybox version as the host's: Debian 12's).
    for a in $("$busybox_host" --list); do
      [[ -e bin/$a || -e sbin/$a || -e usr/bin/$a || -e usr/sbin/$a ]] || ln -s busybox "bin/$a"
    done
    for m in "${mod_order[@]}"; do cp "${mod_file[$m]}" "wmr-modules/$m.ko"; echo "$m"; done > wmr-modules/order
    cp "$script_dir/guest-init.sh" init
    chmod 755 init
    cp "$guest_lib_dir/guest-init-lib.sh" guest-init-lib.sh
    echo "root:x:0:0:root:/:/bin/sh" > etc/passwd
    echo "root:x:0:" > etc/group
    # Every library that ip, cangen and candump need is in the image.
    for b in bin/ip usr/bin/cangen usr/bin/candump; do
      for lib in $(aarch64-linux-gnu-readelf -d "$b" | sed -n 's/.*Shared library: \[\(.*\)\]/\1/p'); do
        compgen -G "lib/$lib" >/dev/null || compgen -G "lib/aarch64-linux-gnu/$lib" >/dev/null ||
          compgen -G "usr/lib/aarch64-linux-gnu/$lib" >/dev/null || { echo "$b needs $lib: not in the image" >&2; exit 1; }
      done
    done
    find . -mindepth 1 | sed 's|^\./||' | "$busybox_host" cpio -o -H newc 2>/dev/null | gzip -1 > "$initrd.part"
  ) || { rm -rf "$stage"; die "building the initramfs failed"; }
  mv "$initrd.part" "$initrd"
  rm -rf "$stage"
  find "$vm_dir" -maxdepth 1 -name "initramfs-$kernel-*.cpio.gz" ! -name "initramfs-$kernel-$key.cpio.gz" -delete
fi
exec 9>&-
prep_t1=$(now)
echo "board: image $prep_state in $(elapsed "$prep_t0" "$prep_t1") s ($(du -k "$initrd" | cut -f1) KiB initramfs, kernel $kver from $kpkg)"
((prepare_only)) && exit 0

# ---------------------------------------------------------------- the job
id=wmr-$$-$RANDOM
run=$vm_dir/runs/$id
mkdir -p "$run" || die "cannot create $run"
cwd=$PWD
mounts=("$source_dir" "$build_dir" "$cwd" "${extra_mounts[@]}")
# Keep the outermost of nested directories (a parent's mount already shows its children) and never "/".
uniq_mounts=()
for m in "${mounts[@]}"; do
  m=$(cd "$m" 2>/dev/null && pwd) || die "cannot mount $m: no such directory"
  [[ $m == / ]] && die "refusing to mount the host's / into the guest"
  keep=1
  for o in "${mounts[@]}"; do
    o=$(cd "$o" && pwd)
    [[ $o != "$m" && $m == "$o"/* ]] && keep=0
  done
  ((keep)) && [[ " ${uniq_mounts[*]} " != *" $m "* ]] && uniq_mounts+=("$m")
done
for m in "${uniq_mounts[@]}" "$run"; do [[ $m =~ [[:space:],] ]] && die "paths with spaces or commas cannot be mounted: '$m'"; done

can_up_cmd=""
((can_up)) && can_up_cmd="sh $source_dir/deploy/can-up.sh"
{
  echo "# generated by run-in-board.sh"
  echo "WMR_MOUNTS_RW=$(quote "${uniq_mounts[*]}")"
  echo "WMR_CAN_COUNT=$can_count"
  echo "WMR_CAN_UP=$(quote "$can_up_cmd")"
  echo "WMR_CWD=$(quote "$cwd")"
  echo "WMR_NCMDS=${#cmds[@]}"
  echo "export WMR_SOURCE_DIR=$(quote "$source_dir") WMR_BUILD_DIR=$(quote "$build_dir")"
  echo "export WMR_BOARD_KERNEL=$(quote "$kernel") HOME=/tmp TMPDIR=/tmp"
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
# shellcheck disable=SC2054 # qemu's options are comma-separated lists: one argument each
qargs=(-M virt -cpu cortex-a72 -smp "$smp" -m "$mem_mb" -accel tcg,thread=multi
       -nographic -no-reboot -monitor none -serial "file:$console"
       -kernel "$vmlinuz" -initrd "$initrd"
       -append "console=ttyAMA0 quiet panic=-1 wmr_run=$run"
       -nic none -object can-bus,id=canbus0)
# shellcheck disable=SC2054
for ((i = 0; i < can_count; i++)); do qargs+=(-device kvaser_pci,canbus=canbus0); done
# shellcheck disable=SC2054
qargs+=(-fsdev "local,id=fsrun,path=$run,security_model=none" -device virtio-9p-pci,fsdev=fsrun,mount_tag=wmrrun)
i=0
for m in "${uniq_mounts[@]}"; do
  qargs+=(-fsdev "local,id=fs$i,path=$m,security_model=none" -device "virtio-9p-pci,fsdev=fs$i,mount_tag=wmr$i")
  i=$((i + 1))
done
echo "$qemu ${qargs[*]}" > "$run/qemu-cmdline"
t_start=$(now)
setsid "$qemu" "${qargs[@]}" </dev/null >"$run/qemu.log" 2>&1 &
pgid=$!
# 9p (cache=none) writes through at each write(): once "done" exists every result is on the host.
guest_wait "wmr_run=$run" 0.05

# ---------------------------------------------------------------- report
[[ -r $run/output.log ]] && cat "$run/output.log"
boot_s=${t_init:+$(elapsed "$t_start" "$t_init")}
guest_up=$(cat "$run/started" 2>/dev/null)
echo "board: qemu-system-aarch64 -M virt, kernel $kver ($kernel), boot to /init ${boot_s:-n/a} s (guest uptime ${guest_up:-n/a} s), total wall $(elapsed "$t_start" "$t_end") s"

guest_fail_extra() { [[ -s $run/qemu.log ]] && { echo "---- qemu ----" >&2; tail -n 20 "$run/qemu.log" >&2; }; }
guest_report "no 9p run directory?"
