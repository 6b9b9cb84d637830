#!/bin/busybox sh
# shellcheck shell=dash
# /init of the board guest (qemu-system-aarch64 -M virt, Debian's arm64 kernel, an initramfs of Debian arm64
# packages), built by run-in-board.sh.
#
# Host directories arrive over virtio-9p (mount tags wmr0, wmr1, ...; tag wmrrun is the run directory,
# its path given on the kernel command line as wmr_run=DIR: the kernel hands unknown key=value arguments to
# init as environment variables). In the run directory:
#   job.sh      (host -> guest) settings and the commands, one shell function wmr_cmd_N per command
#   started     (guest -> host) written as soon as /init has the run directory: marks the end of boot
#   output.log  (guest -> host) everything the commands print, with a header and a footer per command
#   results     (guest -> host) one line per command: "<index> <exit status> <seconds>"
#   setup       (guest -> host) "ok" or the step that failed (modules, CAN interfaces, mounts)
#   done        (guest -> host) written last: the guest reached the end of the job
# qemu's own exit status says nothing about the commands: the host reads these files.
PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin
export PATH

/bin/busybox mkdir -p /proc /sys /dev /tmp /run /var/lib
/bin/busybox mount -t proc proc /proc
/bin/busybox mount -t sysfs sysfs /sys
/bin/busybox mount -t devtmpfs devtmpfs /dev 2>/dev/null
/bin/busybox mount -t tmpfs -o mode=1777 tmpfs /tmp
# The busybox applet links are made on the host (run-in-board.sh). Debian's busybox sh runs its own applets
# before PATH: call iproute2 as /bin/ip (deploy/can-up.sh does).

# halt_guest, uptime_s, setup_fail, run_job: tools/guest/guest-init-lib.sh.
GUEST_NAME=board-guest
GUEST_FS=9p
# shellcheck source=../guest/guest-init-lib.sh
. /guest-init-lib.sh

# virtio-pci and 9p first (the run directory), then SocketCAN and the SJA1000 driver: the order of
# /wmr-modules/order (dependencies first, resolved on the host from each module's depends=).
while read -r m; do
  insmod "/wmr-modules/$m.ko" 2>/tmp/insmod.err || { echo "board-guest: insmod $m: $(cat /tmp/insmod.err)"; }
done < /wmr-modules/order

if [ -z "$wmr_run" ]; then
  echo "board-guest: no wmr_run=DIR on the kernel command line" >&2
  halt_guest
fi
mkdir -p "$wmr_run"
if ! mount -t 9p -o trans=virtio,version=9p2000.L,msize=262144 wmrrun "$wmr_run"; then
  echo "board-guest: cannot mount the run directory $wmr_run (9p tag wmrrun); virtio devices: $(ls /sys/bus/virtio/devices 2>&1)" >&2
  cat /sys/bus/virtio/devices/*/mount_tag 2>&1
  dmesg | tail -n 30
  halt_guest
fi
R=$wmr_run
uptime_s > "$R/started"

[ -r "$R/job.sh" ] || setup_fail "no job.sh in $R"
# shellcheck disable=SC1091
. "$R/job.sh"

# Host directories at the same paths as on the host, so absolute paths from CMake work unchanged.
i=0
for d in $WMR_MOUNTS_RW; do
  mkdir -p "$d" && mount -t 9p -o trans=virtio,version=9p2000.L,msize=262144 "wmr$i" "$d" || setup_fail "mount 9p wmr$i at $d"
  i=$((i + 1))
done

ip link set lo up || setup_fail "ip link set lo up"
# The CAN controllers (kvaser_pci: SJA1000 on PCI) come up as can0, can1, ... with the robot's settings.
i=0
while [ "$i" -lt "${WMR_CAN_COUNT:-2}" ]; do
  [ -d "/sys/class/net/can$i" ] || setup_fail "no can$i (kvaser_pci/sja1000 not probed?)"
  i=$((i + 1))
done
if [ -n "$WMR_CAN_UP" ]; then
  i=0
  while [ "$i" -lt "${WMR_CAN_COUNT:-2}" ]; do
    $WMR_CAN_UP "can$i" >> "$R/output.log" 2>&1 || setup_fail "$WMR_CAN_UP can$i"
    i=$((i + 1))
  done
fi
echo ok > "$R/setup"

export WMR_BOARD_GUEST=1
echo "board-guest: kernel $(uname -r) ($(uname -m), $(grep -c ^processor /proc/cpuinfo) cpus), /init at $(cat "$R/started") s of guest uptime, ready at $(uptime_s) s, interfaces: $(ls /sys/class/net | tr '\n' ' ')" >> "$R/output.log"

run_job
