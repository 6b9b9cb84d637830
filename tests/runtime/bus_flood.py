#!/usr/bin/python3
"""A hostile node for the fault HIL checks (hil_check.py junk-flood): run only inside the private network
namespace hil_check.py sets up.

  - junk: RATE datagrams/s of random bytes to the UDP bus group (not python-can frames: every receiver
    must reject and count them, and keep draining);
  - spoofs, through python-can's udp_multicast (well-formed CAN frames from another sender), answering every
    new MotorCommandR/L of the firmware (valid CRC, counter c) at once with
    (a) a +-24 V command with the next counter c+1 and a wrong E2E CRC (in sequence, were the CRC ignored),
    (b) a byte-exact replay of the firmware's command of the same driver 10 cycles earlier (valid CRC,
        counter c-10: 200 ms old, older than the drivers' 100 ms watchdog).
    This node does not forge valid CRCs for new counters: E2E cannot stop a node that does (see the threat
    model in hal/protocol/README.md; the firmware's applied-voltage check, FaultReason 13, catches that).
Prints "bus_flood: ready" on stdout once the junk child is sending and the spoofer listens (hil_check.py
starts the run only then: on a loaded machine importing python-can alone took seconds, and a fixed head
start let the flood miss the run), then runs until SIGTERM (hil_check.py sends it when the run is over)
or, at the latest, until SECONDS have passed; writes the counts it sent as JSON to OUT.

The junk runs in a child process of its own (bus_flood.py ... --junk-only), so a busy junk loop never
starves the spoofer.

usage: bus_flood.py GROUP PORT RATE SECONDS OUT [--junk-only]
"""
import json
import os
import signal
import socket
import subprocess
import sys
import time

import can

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "support"))
from e2e_crc import crc8_sae_j1850, e2e_crc  # noqa: E402


STOP = []  # set by SIGTERM: end the loop, write the counts


def on_term(signum, frame):
    STOP.append(signum)


def command(can_id, volts, counter, good_crc):
    raw = int(round(volts * 1000)) & 0xFFFF
    payload = bytes([raw & 0xFF, raw >> 8, counter, 1])
    crc = crc8_sae_j1850(bytes([can_id & 0xFF, can_id >> 8]) + payload)
    return payload + bytes([crc if good_crc else crc ^ 0xA5])


def junk(group, port, rate, seconds, out):
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 1)
    n = 0
    start = time.monotonic()
    sock.sendto(os.urandom(1), (group, port))
    n += 1
    print("junk: sending", flush=True)
    while not STOP:
        now = time.monotonic()
        if now - start >= seconds:
            break
        due = int((now - start) * rate) - n
        if due <= 0:
            time.sleep(0.0005)
            continue
        for _ in range(min(due, 100)):
            sock.sendto(os.urandom(1 + n % 48), (group, port))
            n += 1
    with open(out, "w") as f:
        json.dump({"junk": n}, f)
    return 0


def main():
    group, port, rate, seconds, out = sys.argv[1], int(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4]), sys.argv[5]
    signal.signal(signal.SIGTERM, on_term)
    if len(sys.argv) > 6 and sys.argv[6] == "--junk-only":
        return junk(group, port, rate, seconds, out)
    junk_out = out + ".junk"
    junk_proc = subprocess.Popen([sys.executable, os.path.abspath(__file__), group, str(port), str(rate), str(seconds),
                                  junk_out, "--junk-only"], stdout=subprocess.PIPE, text=True)
    bus = can.Bus(interface="udp_multicast", channel=group, port=port)
    if junk_proc.stdout.readline().strip() != "junk: sending":
        return 1
    print("bus_flood: ready", flush=True)
    sent = {"junk": 0, "spoof_bad_crc": 0, "spoof_replay": 0}
    seen = {}  # (id, counter) -> data of the firmware's commands
    start = time.monotonic()
    end = start + seconds
    sign = 1.0
    while not STOP:
        now = time.monotonic()
        if now >= end:
            break
        try:
            msg = bus.recv(timeout=0.01)
        except can.CanOperationError:
            continue  # our own junk, looped back to python-can's socket
        if msg is None or msg.is_extended_id or msg.arbitration_id not in (0x201, 0x202) or len(msg.data) != 5:
            continue
        data = bytes(msg.data)
        cid, counter = msg.arbitration_id, data[2]
        if crc8_sae_j1850(bytes([cid & 0xFF, cid >> 8]) + data[:4]) != data[4] or (cid, counter) in seen:
            continue  # our own spoofs (python-can loops them back), or a command already answered
        seen[(cid, counter)] = data
        seen.pop((cid, (counter - 20) & 0xFF), None)
        sign = -sign
        bus.send(can.Message(arbitration_id=cid, is_extended_id=False,
                             data=command(cid, 24.0 * sign, (counter + 1) & 0xFF, False)))
        sent["spoof_bad_crc"] += 1
        old = seen.get((cid, (counter - 10) & 0xFF))
        if old is not None:
            bus.send(can.Message(arbitration_id=cid, is_extended_id=False, data=old))
            sent["spoof_replay"] += 1
    bus.shutdown()
    junk_proc.terminate()
    if junk_proc.wait(timeout=30) != 0:
        return 1
    with open(junk_out) as f:
        sent["junk"] = json.load(f)["junk"]
    with open(out, "w") as f:
        json.dump(sent, f)
    print("bus_flood: sent %d junk datagrams (%.0f/s), %d spoofs with a bad CRC, %d replays with a valid CRC" % (
        sent["junk"], sent["junk"] / (time.monotonic() - start), sent["spoof_bad_crc"], sent["spoof_replay"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
