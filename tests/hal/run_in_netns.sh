#!/bin/sh
# run_in_netns.sh CMD [ARGS...]: run CMD inside a fresh private network namespace (unshare -n) with only
# loopback up and a multicast route on lo, so UDP multicast tests never touch the host network.
# Needs root (or user namespaces). Exit status is CMD's.
set -eu
if [ "${WMR_IN_NETNS:-}" = "1" ]; then
  exec "$@"
fi
exec unshare -n -- /bin/sh -c '
  set -eu
  ip link set lo up
  ip route add 224.0.0.0/4 dev lo src 127.0.0.1
  export WMR_IN_NETNS=1
  exec "$@"
' wmr-netns "$@"
