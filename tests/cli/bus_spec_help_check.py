#!/usr/bin/python3
"""Every program that takes a bus string lists all of its spellings in --help (issue 14): ours
(socketcan:IFACE, udp:GROUP[:PORT], loopback), the bare interface name candump takes (can0), and
python-can's interface names (udp_multicast with its default IPv6 group, virtual).

  bus_spec_help_check.py PROGRAM...     exit 0 when every --help exits 0 and names every form
"""
import subprocess
import sys

FORMS = ["socketcan:IFACE", "can0", "udp[:GROUP[:PORT]]", "udp_multicast[:GROUP[:PORT]]",
         "ff15:7079:7468:6f6e:6465:6d6f:6d63:6173", "loopback", "virtual"]


def main(argv):
    if not argv:
        print("usage: bus_spec_help_check.py PROGRAM...", file=sys.stderr)
        return 2
    bad = 0
    for prog in argv:
        res = subprocess.run([prog, "--help"], capture_output=True, text=True, timeout=30)
        text = res.stdout + res.stderr
        missing = [f for f in FORMS if f not in text]
        if res.returncode != 0 or missing:
            print("FAIL: %s --help: exit %d, missing %s" % (prog, res.returncode, missing))
            bad += 1
        else:
            print("ok: %s --help lists %d bus-string forms" % (prog, len(FORMS)))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
