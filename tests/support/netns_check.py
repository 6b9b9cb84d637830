"""Shared pieces of the UDP-bus checks that run in a private network namespace (through in_netns.sh).

private_netns(): refuse to run in the host's namespace (WMR_OUTER_NETNS is the namespace in_netns.sh
started from), then bring lo up and route the IPv4 multicast range to it, so no test traffic ever leaves
the namespace.
lo_only_netns(): the same for the checks CTest runs under `unshare -n` directly: refuses unless lo is the
only interface (one "FAIL:" line, exit status 1).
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


def lo_only_netns():
    links = subprocess.run(["ip", "-o", "link", "show"], capture_output=True, text=True, check=True).stdout
    names = [line.split(":")[1].strip().split("@")[0] for line in links.splitlines() if line.strip()]
    if names != ["lo"]:
        print("FAIL: not in a private network namespace (interfaces: %s); run under `unshare -n`" % names)
        raise SystemExit(1)
    subprocess.run(["ip", "link", "set", "lo", "up"], check=True)
    subprocess.run(["ip", "route", "replace", "224.0.0.0/4", "dev", "lo", "src", "127.0.0.1"], check=True)


def expect(cond, what):
    print(("ok:   " if cond else "FAIL: ") + what)
    if not cond:
        raise SystemExit(1)
