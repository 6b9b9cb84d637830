#!/usr/bin/python3
"""Two outputs of one program on one file are refused (CTest labels replay;fault).

  outputs_check.py --record WMR_RECORD --canlog WMR_CANLOG --firmware WMR_FIRMWARE --emulator WMR_EMULATOR
                   --work DIR

For each program that writes several files: the second output naming the first one's path, a symbolic link
to it, a hard link to it, or the same not-yet-existing file by another spelling (./dir/../name) is exit 2
with one line naming both options, before anything is written: an existing file keeps its bytes and a new
one is not created. Distinct outputs are still accepted (wmr-canlog converts; the others get past the check
to the bus, which is not opened here: a bus spec on an interface that does not exist). No network traffic:
every refusal happens before a bus is opened.
"""
import argparse
import os
import subprocess
import sys

CONTENT = b"(1.000000) vcan0 123#01\n"


def fail(msg):
    print("FAIL: " + msg)
    sys.exit(1)


def run(cmd):
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    return r.returncode, r.stdout, r.stderr


def fresh(work):
    for f in os.listdir(work):
        os.unlink(os.path.join(work, f))
    first = os.path.join(work, "first.log")
    with open(first, "wb") as f:
        f.write(CONTENT)
    os.symlink("first.log", os.path.join(work, "sym.log"))
    os.link(first, os.path.join(work, "hard.log"))
    return first


def check_refused(cmd, work, first, opt_a, opt_b, label):
    rc, out, err = run(cmd)
    lines = err.strip().splitlines()
    if rc != 2 or len(lines) != 1 or "is the same file as" not in lines[0] or opt_a not in lines[0] \
            or opt_b not in lines[0]:
        fail("%s: exit %d, stderr %r (expected exit 2, one line naming %s and %s)" % (label, rc, err, opt_a, opt_b))
    with open(first, "rb") as f:
        if f.read() != CONTENT:
            fail("%s: the first output was changed" % label)
    print("ok: %-40s -> %s" % (label, lines[0]))


def main():
    ap = argparse.ArgumentParser()
    for a in ("--record", "--canlog", "--firmware", "--emulator", "--work"):
        ap.add_argument(a, required=True)
    a = ap.parse_args()
    work = a.work
    os.makedirs(work, exist_ok=True)
    bus = "socketcan:wmrnosuch0"  # never opened: every refusal comes first
    first = fresh(work)
    spellings = [("the same path", first), ("a symbolic link", os.path.join(work, "sym.log")),
                 ("a hard link", os.path.join(work, "hard.log"))]
    n = 0
    for what, other in spellings:
        for opt in ("--pcap", "--stats"):
            cmd = [a.record, "--bus", bus, "--candump", first, opt, other, "--duration", "1"]
            check_refused(cmd, work, first, opt, "--candump", "wmr-record %s %s" % (opt, what))
            n += 1
        cmd = [a.record, "--bus", bus, "--pcap", first, "--stats", other, "--duration", "1"]
        check_refused(cmd, work, first, "--stats", "--pcap", "wmr-record --pcap/--stats %s" % what)
        cmd = [a.firmware, "--bus", bus, "--mode", "lockstep", "--cycles", "1", "--log", first, "--stats", other]
        check_refused(cmd, work, first, "--stats", "--log", "wmr-firmware --log/--stats %s" % what)
        cmd = [a.emulator, "--bus", bus, "--mode", "lockstep", "--tf", "1", "--log", first, "--stats", other]
        check_refused(cmd, work, first, "--stats", "--log", "wmr-emulator --log/--stats %s" % what)
        rc, out, err = run([a.canlog, "convert", first, other])
        if rc != 2 or "same file" not in err:
            fail("wmr-canlog IN OUT %s: exit %d %r" % (what, rc, err))
        with open(first, "rb") as f:
            if f.read() != CONTENT:
                fail("wmr-canlog: the input was changed")
        print("ok: %-40s -> %s" % ("wmr-canlog IN OUT " + what, err.strip()))
        n += 5
    # A file that does not exist yet, spelled two ways: one file once created.
    os.mkdir(os.path.join(work, "sub"))
    new_a = os.path.join(work, "new.log")
    new_b = os.path.join(work, "sub", "..", "new.log")
    cmd = [a.record, "--bus", bus, "--candump", new_a, "--pcap", new_b, "--duration", "1"]
    check_refused(cmd, work, first, "--pcap", "--candump", "wmr-record, a new file spelled twice")
    if os.path.exists(new_a):
        fail("the refused recording created %s" % new_a)
    os.rmdir(os.path.join(work, "sub"))
    n += 1
    # Distinct outputs pass the check: wmr-record goes on to the bus (which does not exist: exit 1).
    rc, out, err = run([a.record, "--bus", bus, "--candump", os.path.join(work, "a.log"), "--pcap",
                        os.path.join(work, "a.pcap"), "--duration", "1"])
    if rc == 2 or "same file" in err:
        fail("distinct outputs refused: exit %d %r" % (rc, err))
    rc, out, err = run([a.canlog, "convert", first, os.path.join(work, "out.pcap")])
    if rc != 0:
        fail("wmr-canlog with distinct IN and OUT: exit %d %r" % (rc, err))
    print("ok: distinct outputs pass (wmr-record reaches the bus: %s)" % err.strip().splitlines()[-1])
    print("OK: %d refusals" % n)


if __name__ == "__main__":
    main()
