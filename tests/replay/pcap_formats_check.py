#!/usr/bin/python3
"""pcap input as others write it (CTest label replay): wmr-canlog reads

  pcapng     what tshark/dumpcap write by default, produced here by Wireshark's own editcap (-F pcapng) from our
             pcap: converted back to candump, every frame, flag and timestamp equals the original log (and
             tshark reads the same number of frames from the pcapng).
  byte order a LINKTYPE_CAN_SOCKETCAN pcap whose CAN ids are in little-endian (host) order, as some writers
             made them: read swapped with a warning (tshark's can.byte_swap), the ids right.
  garbage    a file that is neither pcap nor pcapng nor a candump log is refused clearly; wmr-replay given a
             pcap or pcapng names it and the conversion instead of reading it as text.

  pcap_formats_check.py --canlog WMR_CANLOG --replay WMR_REPLAY --work DIR
"""
import argparse
import os
import shutil
import struct
import subprocess
import sys

LOG = ("(1700000000.000001) can0 123#0102\n"
       "(1700000000.250000) can0 00000456#AABBCCDD\n"
       "(1700000000.500000) can0 7FF#R\n"
       "(1700000001.000000) can0 201#E8030101\n")


def fail(msg):
    print("FAIL: " + msg)
    sys.exit(1)


def run(cmd):
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    print("$ " + " ".join(cmd) + " -> exit %d" % r.returncode)
    return r


def lines(path):
    with open(path) as f:
        return [l.strip() for l in f if l.strip()]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--canlog", required=True)
    ap.add_argument("--replay", required=True)
    ap.add_argument("--work", required=True)
    a = ap.parse_args()
    if not shutil.which("editcap") or not shutil.which("tshark"):
        print("SKIP: editcap/tshark not installed")
        sys.exit(77)
    os.makedirs(a.work, exist_ok=True)
    log = os.path.join(a.work, "in.log")
    with open(log, "w") as f:
        f.write(LOG)
    pcap = os.path.join(a.work, "in.pcap")
    if run([a.canlog, "convert", log, pcap]).returncode != 0:
        fail("candump -> pcap")
    for name in ("editcap",):
        ng = os.path.join(a.work, "in.pcapng")
        r = run(["editcap", "-F", "pcapng", pcap, ng])
        if r.returncode != 0:
            fail("editcap: " + r.stderr)
        with open(ng, "rb") as f:
            if f.read(4) != b"\x0a\x0d\x0d\x0a":
                fail("editcap did not write a pcapng")
        back = os.path.join(a.work, "back-%s.log" % name)
        r = run([a.canlog, "convert", ng, back])
        if r.returncode != 0:
            fail("pcapng -> candump: %s" % r.stderr)
        if lines(back) != lines(log):
            fail("pcapng round trip differs:\n%s\nvs\n%s" % ("\n".join(lines(back)), "\n".join(lines(log))))
        t = run(["tshark", "-r", ng, "-T", "fields", "-e", "can.id"])
        if t.returncode != 0 or len(t.stdout.split()) != 4:
            fail("tshark reads %r from the pcapng" % t.stdout)
        print("ok: pcapng written by editcap: 4 frames, round trip equal to the log; tshark reads 4")
    # Host (little-endian) byte order ids: the classic pcap with each can_id byte-swapped.
    with open(pcap, "rb") as f:
        data = bytearray(f.read())
    off = 24
    while off < len(data):
        caplen = struct.unpack_from("<I", data, off + 8)[0]
        rec = off + 16
        data[rec:rec + 4] = data[rec:rec + 4][::-1]
        off = rec + caplen
    swapped = os.path.join(a.work, "host-order.pcap")
    with open(swapped, "wb") as f:
        f.write(data)
    back = os.path.join(a.work, "host-order.log")
    r = run([a.canlog, "convert", swapped, back])
    if r.returncode != 0 or "host (little-endian) byte order" not in r.stderr:
        fail("host-order pcap: exit %d, %r" % (r.returncode, r.stderr))
    if lines(back) != lines(log):
        fail("host-order pcap read as:\n" + "\n".join(lines(back)))
    print("ok: host-order ids detected and swapped: " + r.stderr.strip().splitlines()[0])
    # Neither pcap, pcapng nor a candump log.
    junk = os.path.join(a.work, "junk.bin")
    with open(junk, "wb") as f:
        f.write(b"\x00\x01\x02\x03garbage")
    r = run([a.canlog, "convert", junk, os.path.join(a.work, "junk.pcap")])
    if r.returncode == 0:
        fail("a binary file was converted")
    print("ok: garbage refused: " + r.stderr.strip().splitlines()[0])
    for cap in (pcap, os.path.join(a.work, "in.pcapng")):
        r = run([a.replay, cap, "--bus", "loopback", "--dry-run", "-t"])
        if r.returncode != 1 or "pcap/pcapng capture, not a candump -L log" not in r.stderr:
            fail("wmr-replay on %s: exit %d %r" % (cap, r.returncode, r.stderr))
    print("ok: wmr-replay names a pcap / pcapng and the conversion")
    print("OK")


if __name__ == "__main__":
    main()
