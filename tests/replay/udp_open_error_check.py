#!/usr/bin/python3
"""The UDP bus's open error names the call that failed (CTest label replay), in a private network namespace
(in_netns.sh: unshare -n; refuses the host namespace):

  no multicast route      lo up, no route for 224.0.0.0/4: wmr-record --bus udp:... fails in
                          setsockopt(IP_ADD_MEMBERSHIP), and says so (with the route to add);
  joined, cannot send     the route is there, but a policy rule prohibits UDP (`ip rule add ipproto udp
                          prohibit`: the join's route lookup has no protocol, connect()'s has): the message
                          names connect(), not the join.

  udp_open_error_check.py --record WMR_RECORD --work DIR
"""
import argparse
import os
import subprocess
import sys


def fail(msg):
    print("FAIL: " + msg)
    sys.exit(1)


def sh(*cmd):
    subprocess.run(list(cmd), check=True)


def record(a):
    r = subprocess.run([a.record, "--bus", "udp:239.74.163.9", "--candump", os.path.join(a.work, "x.log"),
                        "--duration", "0.1"], capture_output=True, text=True, timeout=60)
    print("wmr-record: exit %d: %s" % (r.returncode, r.stderr.strip()))
    return r


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--record", required=True)
    ap.add_argument("--work", required=True)
    a = ap.parse_args()
    outer = os.environ.get("WMR_OUTER_NETNS")
    if outer is None or outer == os.readlink("/proc/self/ns/net"):
        fail("not in a private network namespace (run through in_netns.sh)")
    os.makedirs(a.work, exist_ok=True)
    sh("ip", "link", "set", "lo", "up")
    r = record(a)
    if r.returncode != 1 or "setsockopt(IP_ADD_MEMBERSHIP)" not in r.stderr:
        fail("no multicast route: the message does not name the join")
    sh("ip", "route", "add", "224.0.0.0/4", "dev", "lo")
    rule = subprocess.run(["ip", "rule", "add", "ipproto", "udp", "prohibit"], capture_output=True, text=True)
    if rule.returncode != 0:
        print("SKIP: this kernel / iproute2 has no ipproto rules: %s" % rule.stderr.strip())
        sys.exit(77)
    r = record(a)
    if r.returncode != 1 or "connect()" not in r.stderr or "IP_ADD_MEMBERSHIP" in r.stderr:
        fail("joined but cannot send: the message does not name connect()")
    sh("ip", "rule", "del", "ipproto", "udp", "prohibit")
    r = record(a)
    if r.returncode != 0:
        fail("with the route and no rule the recording should work")
    print("OK")


if __name__ == "__main__":
    main()
