#!/bin/sh
# Brings CAN interfaces up with the robot's settings, read from the systemd-networkd files beside this
# script (or installed in /etc/systemd/network): 80-can0.network ([CAN] BitRate=, RestartSec=) and
# 80-can0.link ([Link] TransmitQueueLength=). The same values whether systemd-networkd or this script
# brings the bus up. Needs root (CAP_NET_ADMIN) and iproute2's ip (busybox ip cannot set "type can").
#   can-up.sh [IFACE...]        (default can0)
set -eu
here=$(cd "$(dirname "$0")" && pwd)
pick() {  # pick FILE: beside this script, else the installed one
  if [ -r "$here/$1" ]; then echo "$here/$1"; else echo "/etc/systemd/network/$1"; fi
}
network=$(pick 80-can0.network)
link=$(pick 80-can0.link)
# key FILE NAME: the value of "NAME=" (the last one wins, as in systemd; comments and spaces dropped)
key() { sed -n "s/^[[:space:]]*$2[[:space:]]*=[[:space:]]*\([^[:space:]#]*\).*/\1/p" "$1" | tail -n 1; }
bitrate=$(key "$network" BitRate)
restart=$(key "$network" RestartSec)
qlen=$(key "$link" TransmitQueueLength)
# systemd's units: BitRate 500K = 500000 (K = 1000, M = 1000000); RestartSec 100ms | 1s | 1.5s.
case $bitrate in
  *[Kk]) bitrate=$(( ${bitrate%?} * 1000 )) ;;
  *M) bitrate=$(( ${bitrate%?} * 1000000 )) ;;
esac
case $restart in
  *ms) restart_ms=${restart%ms} ;;
  *s) restart_ms=$(awk -v s="${restart%s}" 'BEGIN { printf "%d", s * 1000 }') ;;
  *) restart_ms=$restart ;;
esac
for v in "$bitrate" "$restart_ms" "$qlen"; do
  case $v in
    ''|*[!0-9]*) echo "can-up.sh: cannot read BitRate/RestartSec ($network) or TransmitQueueLength ($link): '$v'" >&2; exit 2 ;;
  esac
done
# iproute2's ip by its path: a busybox shell may prefer its own ip applet, which cannot set "type can".
ip=ip
for c in /usr/sbin/ip /sbin/ip /usr/bin/ip /bin/ip; do
  if [ -x "$c" ] && [ ! -L "$c" ]; then ip=$c; break; fi
done
[ $# -gt 0 ] || set -- can0
for ifc in "$@"; do
  "$ip" link set "$ifc" down
  "$ip" link set "$ifc" type can bitrate "$bitrate" restart-ms "$restart_ms"
  "$ip" link set "$ifc" txqueuelen "$qlen"
  "$ip" link set "$ifc" up
  echo "can-up.sh: $ifc up: bitrate $bitrate, restart-ms $restart_ms, txqueuelen $qlen"
done
