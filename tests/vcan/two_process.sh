#!/bin/sh
# Two processes over vcan0 in lockstep: "echo" answers each frame, "ping" sends COUNT frames, each one
# after the answer to the previous; both check ids, payloads and order.
# The template for lockstep tests (firmware + emulator): start each end with vcan_start, wait for the
# ends that must be listening first, then vcan_wait_all. Usage: two_process.sh SMOKE_BINARY [COUNT]
set -u
. "$(dirname "$0")/vcan_lib.sh"
smoke=$1
count=${2:-1000}
iface=${WMR_VCAN_IFACE:-vcan0}

ready=$VCAN_TMP/echo.ready
vcan_start echo "$smoke" echo "$iface" "$count" "$ready"
if ! vcan_wait_file "$ready" 10; then
  vcan_kill_all
  vcan_wait_all
  exit 1
fi
vcan_start ping "$smoke" ping "$iface" "$count"
vcan_wait_all
