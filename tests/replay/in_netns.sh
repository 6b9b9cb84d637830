#!/bin/sh
# Runs a command in a private network namespace (unshare -n), never on the host network.
# Exit 77 (CTest skip) when namespaces are not available (not root / no CAP_SYS_ADMIN).
unshare -n true 2>/dev/null || { echo "SKIP: unshare -n not permitted"; exit 77; }
command -v ip >/dev/null 2>&1 || { echo "SKIP: iproute2 (ip) not installed"; exit 77; }
# The child compares its namespace with this one and refuses to run if they are the same.
WMR_OUTER_NETNS=$(readlink /proc/self/ns/net)
export WMR_OUTER_NETNS
exec unshare -n "$@"
