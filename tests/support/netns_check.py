"""Shared pieces of the UDP-bus checks that run in a private network namespace (through in_netns.sh).

private_netns(): refuse to run in the host's namespace (WMR_OUTER_NETNS is the namespace in_netns.sh
started from), then bring lo up and route the IPv4 multicast range to it, so no test traffic ever leaves
the namespace.
expect(cond, what): one "ok:" / "FAIL:" line; a failed expectation ends the check with exit status 1.
"""
import os
import subprocess


def private_netns():
    outer = os.environ.get("WMR_OUTER_NETNS")
    if not outer or os.readlink("/proc/self/ns/net") == outer:
        raise SystemExit("refusing to run outside a private network namespace (run it through in_netns.sh)")
    subprocess.run(["ip", "link", "set", "lo", "up"], check=True)
    subprocess.run(["ip", "route", "add", "224.0.0.0/4", "dev", "lo", "src", "127.0.0.1"], check=True)


def expect(cond, what):
    print(("ok:   " if cond else "FAIL: ") + what)
    if not cond:
        raise SystemExit(1)
