#!/usr/bin/python3
"""Command-line behaviour of wmr-replay / wmr-record (CTests, label replay); no network traffic at all.

  cli_check.py --record R --replay P --work DIR
"""
import argparse
import os
import subprocess
import sys


def run(cmd):
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    print(f"$ {' '.join(os.path.basename(c) if i == 0 else c for i, c in enumerate(cmd))} -> exit {p.returncode}")
    sys.stdout.write(p.stdout + p.stderr)
    return p


def expect(cond, what):
    if not cond:
        raise SystemExit("FAIL: " + what)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--record", required=True)
    ap.add_argument("--replay", required=True)
    ap.add_argument("--work", required=True)
    a = ap.parse_args()
    os.makedirs(a.work, exist_ok=True)

    bad = os.path.join(a.work, "bad.log")
    with open(bad, "w") as f:
        f.write("(0000000001.000000) can0 123#01\n# a comment\n(0000000001.000100) can0 123#0\n"
                "(0000000001.000200) can0 123#02\n")
    # A malformed line: a clear error naming file and line, exit 1, nothing after it sent.
    p = run([a.replay, bad, "--bus", "loopback", "--ignore-timestamps"])
    expect(p.returncode == 1 and f"{bad}:3: bad data" in p.stderr, "malformed line must be reported with its number")
    expect("1 frames sent" in p.stderr, "frames before the bad line are sent, none after")
    # --lenient: skipped and counted.
    p = run([a.replay, bad, "--bus", "loopback", "--ignore-timestamps", "--lenient"])
    expect(p.returncode == 0 and "1 malformed lines skipped (first: line 3" in p.stderr, "--lenient skips and counts")
    expect("2 frames sent" in p.stderr, "--lenient sends the good frames")

    # Safety: actuation frames are withheld from a socketcan: bus and listed (dry run: no bus needed).
    act = os.path.join(a.work, "actuation.log")
    with open(act, "w") as f:
        f.write("(0000000001.000000) can0 201#E8030101\n(0000000001.001000) can0 300#00\n"
                "(0000000001.002000) can0 202#18FC0101\n(0000000001.003000) can0 002#A5\n")
    p = run([a.replay, act, "--bus", "socketcan:can0", "--dry-run", "--ignore-timestamps"])
    expect(p.returncode == 0 and "WITHHELD 3 actuation frames" in p.stderr, "actuation withheld from socketcan")
    expect("withheld (line 1, to socketcan:can0): (0000000001.000000) can0 201#E8030101" in p.stderr,
           "each withheld frame is printed")
    expect("1 frames would be sent" in p.stderr, "the other frame goes out")
    p = run([a.replay, act, "--bus", "socketcan:can0", "--dry-run", "--ignore-timestamps", "--allow-actuation"])
    expect(p.returncode == 0 and "WITHHELD" not in p.stderr and "4 frames would be sent" in p.stderr,
           "--allow-actuation sends them")
    p = run([a.replay, act, "--bus", "udp:239.74.163.2", "--dry-run", "--ignore-timestamps"])
    expect("WITHHELD" not in p.stderr, "a UDP simulation bus gets everything")
    # Interface mapping to a socketcan interface is also protected.
    p = run([a.replay, act, "can1=can0", "--dry-run", "--ignore-timestamps"])
    expect("WITHHELD 3" in p.stderr and "to socketcan:can1" in p.stderr, "mapping to a bare interface is socketcan")

    # The guard withholds what moves or reconfigures a drive of any profile (or of --driver-profile), listed.
    drives = os.path.join(a.work, "drives.log")
    with open(drives, "w") as f:
        f.write("(0000000001.000000) can0 0000000A#000186A0\n"   # VESC SET_DUTY 1.0, controller 10
                "(0000000001.000100) can0 0000010B#00002710\n"   # VESC SET_CURRENT 10 A, controller 11
                "(0000000001.000200) can0 0000090A#0000000000000000\n"  # VESC STATUS (from the VESC): passes
                "(0000000001.000300) can0 000#0100\n"            # NMT start all nodes
                "(0000000001.000400) can0 080#01\n"              # SYNC with counter
                "(0000000001.000500) can0 601#2B40600000000F00\n"  # SDO download controlword 0x0F
                "(0000000001.000600) can0 301#0F000000\n"        # RPDO2 of node 1
                "(0000000001.000700) can0 701#05\n"              # heartbeat node 1
                "(0000000001.000800) can0 181#2700\n"            # TPDO1 of node 1 (from the drive): passes
                "(0000000001.000900) can0 201#E8030101\n"        # MotorCommandR / RPDO1 of node 1
                "(0000000001.001000) can0 001#00\n")             # EStop: stopping is the safe side, passes
    p = run([a.replay, drives, "--bus", "socketcan:can0", "--dry-run", "-t"])
    expect(p.returncode == 0 and "WITHHELD 8 actuation frames" in p.stderr and "3 frames would be sent" in p.stderr
           and "VESC SET_DUTY 0x0000000A x1" in p.stderr and "VESC SET_CURRENT 0x0000010B x1" in p.stderr
           and "CANopen NMT 0x000 x1" in p.stderr and "CANopen SYNC 0x080 x1" in p.stderr
           and "CANopen SDO request 0x601 x1" in p.stderr and "CANopen RPDO2 0x301 x1" in p.stderr
           and "CANopen heartbeat 0x701 x1" in p.stderr and "MotorCommandR 0x201 x1" in p.stderr,
           "any profile: VESC commands, NMT, SYNC, SDO, RPDO, heartbeat and native commands withheld and listed")
    p = run([a.replay, drives, "--bus", "socketcan:can0", "--dry-run", "-t", "--driver-profile", "vesc"])
    expect(p.returncode == 0 and "WITHHELD 2 actuation frames" in p.stderr and "9 frames would be sent" in p.stderr,
           "--driver-profile vesc: the two VESC commands")
    p = run([a.replay, drives, "--bus", "socketcan:can0", "--dry-run", "-t", "--driver-profile", "cia402"])
    expect(p.returncode == 0 and "WITHHELD 6 actuation frames" in p.stderr and "CANopen RPDO1 0x201" in p.stderr,
           "--driver-profile cia402: NMT, SYNC, SDO, RPDO2, heartbeat, RPDO1")
    p = run([a.replay, drives, "--bus", "socketcan:can0", "--dry-run", "-t", "--driver-profile", "native"])
    expect(p.returncode == 0 and "WITHHELD 1 actuation frames" in p.stderr, "--driver-profile native: MotorCommandR")
    p = run([a.replay, drives, "--bus", "socketcan:can0", "--dry-run", "-t", "--driver-profile", "nativ"])
    expect(p.returncode == 2 and "--driver-profile" in p.stderr, "a bad --driver-profile: exit 2")

    # Interface mapping exactly as canplayer's OUT=IN (can-utils canplayer.c print_usage(): "vcan2=can0 (send
    # frames received from can0 on vcan2)"); an interface of the log without an assignment is skipped.
    p = run([a.replay, act, "vcan0=can0", "--dry-run", "-t"])
    expect(p.returncode == 0 and "1 frames would be sent" in p.stderr and "to socketcan:vcan0" in p.stderr
           and "unmapped" not in p.stderr, "canplayer order vcan0=can0 sends the can0 frames to vcan0")
    p = run([a.replay, act, "vcan2=can0", "--dry-run", "-t"])
    expect(p.returncode == 0 and "to socketcan:vcan2" in p.stderr, "the help's example vcan2=can0")
    p = run([a.replay, act, "can0=vcan0", "--dry-run", "-t"])
    expect(p.returncode == 0 and "0 frames would be sent" in p.stderr and "4 on unmapped" in p.stderr,
           "can0=vcan0 sends the log's vcan0 frames (none here) to can0; can0's frames have no assignment")
    p = run([a.replay, act, "udp:239.74.163.2=can0", "--dry-run", "-t"])
    expect(p.returncode == 0 and "4 frames would be sent" in p.stderr, "a SPEC output (SPEC=IN)")
    p = run([a.replay, act, "udp=can0", "--dry-run", "-t"])
    expect(p.returncode == 0 and "4 frames would be sent" in p.stderr and "socketcan:udp" not in p.stderr
           and "WITHHELD" not in p.stderr, "udp=can0 is the UDP bus, not socketcan:udp")
    p = run([a.replay, act, "can0=udp:239.74.163.2", "--dry-run", "-t"])
    expect(p.returncode == 2 and "OUT=IN" in p.stderr and len(p.stderr.strip().splitlines()) == 1,
           "IN=OUT with a SPEC on the right: refused with canplayer's order")
    two = os.path.join(a.work, "two.log")
    with open(two, "w") as f:
        f.write("(0000000001.000000) can0 300#01\n(0000000001.001000) can1 300#02\n")
    p = run([a.replay, two, "vcan5=can1", "--dry-run", "-t", "-v"])
    expect(p.returncode == 0 and "1 frames would be sent" in p.stderr and "1 on unmapped" in p.stderr,
           "two interfaces, one assigned: the other is skipped")
    p = run([a.replay, two, "vcan5=can1", "vcan6=can0", "--dry-run", "-t"])
    expect(p.returncode == 0 and "2 frames would be sent" in p.stderr and "unmapped" not in p.stderr,
           "two assignments")
    p = run([a.replay, bad, "vcan5=can0", "--dry-run", "-t"])
    expect(p.returncode == 1 and f"{bad}:3: bad data" in p.stderr and "1 frames would be sent" in p.stderr,
           "a mapped replay plays up to a bad line, as without mappings")
    # Timestamps with 10 fraction digits: python-can's reader (float()) takes them; so does wmr-replay, to
    # the same microsecond.
    ten = os.path.join(a.work, "ten.log")
    with open(ten, "w") as f:
        f.write("(1700000000.1234567891) can0 123#01\n(1700000000.5000000001) can0 124#02\n")
    p = run([a.replay, ten, "--bus", "loopback", "--dry-run", "-t", "-v"])
    import can
    ours = [float(l.split()[0].strip("()")) for l in p.stdout.splitlines() if l.startswith("(")]
    theirs = [m.timestamp for m in can.LogReader(ten)]
    expect(p.returncode == 0 and "2 frames would be sent" in p.stderr and len(ours) == len(theirs) == 2
           and all(abs(x - y) <= 1e-6 for x, y in zip(ours, theirs)),
           f"10-digit fractions: ours {ours}, python-can {theirs}")
    # canplayer's options: -I LOG, -l N|i, -t, -v.
    p = run([a.replay, "-I", two, "--bus", "loopback", "--dry-run", "-t", "-l", "3"])
    expect(p.returncode == 0 and "6 frames would be sent" in p.stderr, "-I LOG -l 3 plays three passes")
    for bad in (["-l", "0"], ["-l", "x"], ["-g", "-1"], ["-g", "1.5"], ["-s", "-1"]):
        p = run([a.replay, two, "--bus", "loopback", "--dry-run", *bad])
        expect(p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1 and bad[0] in p.stderr,
               f"{bad}: exit 2 with one line")

    # Usage errors: exit 2, bad bus spec: exit 1 with the reason.
    expect(run([a.replay, act]).returncode == 2, "no bus: usage error")
    expect(run([a.replay, act, "--bus", "udp:", "--speed", "0"]).returncode == 2, "--speed 0 rejected")
    expect(run([a.replay, act, "--bus", "udp:", "--filter", "xyz"]).returncode == 2, "bad filter rejected")
    p = run([a.record, "--bus", "nonsense", "--candump", os.path.join(a.work, "x.log")])
    expect(p.returncode == 1 and "bad bus spec" in p.stderr, "bad bus spec reported")
    p = run([a.replay, os.path.join(a.work, "missing.log"), "--bus", "loopback"])
    expect(p.returncode == 1 and "cannot open" in p.stderr, "missing log reported")
    print("cli: all checks passed")


if __name__ == "__main__":
    main()
