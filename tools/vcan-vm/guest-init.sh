#!/bin/sh
# /init of the vcan guest (user-mode Linux + busybox-static initramfs), built by run-in-vcan-guest.sh.
#
# The host passes the run directory on the kernel command line (wmr_run=DIR; the kernel hands unknown
# key=value arguments to init as environment variables). Inside it:
#   job.sh      (host -> guest) settings and the commands, one shell function wmr_cmd_N per command
#   started     (guest -> host) written as soon as /init has the run directory: marks the end of boot
#   output.log  (guest -> host) everything the commands print, with a header and a footer per command
#   results     (guest -> host) one line per command: "<index> <exit status> <seconds>"
#   setup       (guest -> host) "ok" or the step that failed (modules, vcan interfaces, mounts)
#   done        (guest -> host) written last: the guest reached the end of the job
# UML itself always exits 0, so the host reads these files, never UML's exit status.
PATH=/bin:/sbin:/usr/bin:/usr/sbin
export PATH

mount -t proc proc /proc
mount -t sysfs sysfs /sys
mount -t devtmpfs devtmpfs /dev 2>/dev/null
mount -t tmpfs -o mode=1777 tmpfs /tmp

# halt_guest, uptime_s, setup_fail, run_job: tools/guest/guest-init-lib.sh.
GUEST_NAME=vcan-guest
GUEST_FS=hostfs
# shellcheck source=../guest/guest-init-lib.sh
. /guest-init-lib.sh

if [ -z "$wmr_run" ]; then
  echo "vcan-guest: no wmr_run=DIR on the kernel command line" >&2
  halt_guest
fi

mkdir -p "$wmr_run"
if ! mount -t hostfs -o "$wmr_run" none "$wmr_run"; then
  echo "vcan-guest: cannot mount hostfs $wmr_run" >&2
  halt_guest
fi
R=$wmr_run
uptime_s > "$R/started"

[ -r "$R/job.sh" ] || setup_fail "no job.sh in $R"
# shellcheck disable=SC1091
. "$R/job.sh"

# Host directories at the same paths as on the host, so absolute paths from CMake work unchanged.
for d in $WMR_MOUNTS_RW; do
  mkdir -p "$d" && mount -t hostfs -o "$d" none "$d" || setup_fail "mount hostfs $d"
done
for d in $WMR_MOUNTS_RO; do
  mkdir -p "$d" && mount -t hostfs -o "ro,$d" none "$d" || setup_fail "mount hostfs (ro) $d"
done

# SocketCAN: vcan needs can-dev; can-raw needs can. Order matters (no modprobe/modules.dep here).
for m in can-dev vcan can can-raw; do
  insmod "/wmr-modules/$m.ko" 2>> "$R/output.log" || setup_fail "insmod $m"
done
ip link set lo up
i=0
while [ "$i" -lt "${WMR_VCAN_COUNT:-1}" ]; do
  ip link add dev "vcan$i" type vcan || setup_fail "ip link add vcan$i"
  ip link set up "vcan$i" || setup_fail "ip link set up vcan$i"
  i=$((i + 1))
done
echo ok > "$R/setup"

export WMR_VCAN_GUEST=1
echo "vcan-guest: kernel $(uname -r), /init at $(cat "$R/started") s of guest uptime, vcan ready at $(uptime_s) s, interfaces: $(ls /sys/class/net | tr '\n' ' ')" >> "$R/output.log"

run_job
