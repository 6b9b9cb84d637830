#!/usr/bin/python3
"""wmr-pose-sender: an external localisation node for the firmware (docs/localisation.md).

Takes poses of the robot's reference point P_0 as text lines "t x y phi" (seconds, metres, metres, radians;
t is informational) from stdin or from UDP datagrams (one or more lines each), and sends each as the
protocol's PoseXY (0x300) + PoseHeading (0x301) pair with the E2E alive counter and CRC-8 SAE J1850, plus
the localisation heartbeat (0x703, NMT state operational) every 100 ms, on any python-can bus.

  wmr_pose_sender.py --bus udp:239.74.163.2[:PORT] | socketcan:IFACE [--input - | --input udp:PORT]
                     [--quality PCT] [--count N] [--quiet]

Run with Debian's /usr/bin/python3 (python-can). Exit 0 at the end of the input (or after --count poses,
or SIGINT/SIGTERM), 2 on a usage error (one line naming the option), 1 when the bus cannot be opened.
A malformed line is reported on stderr (with its number), counted and skipped: never sent.
"""
import argparse
import math
import signal
import socket
import struct
import sys
import time

import can

ID_POSE_XY = 0x300
ID_POSE_HEADING = 0x301
ID_HEARTBEAT_LOCALISATION = 0x703
NMT_OPERATIONAL = 5
HEARTBEAT_PERIOD_S = 0.1
XY_LSB_M = 1e-4          # PoseXY.PoseX / PoseY: signed 24 bits, 0.1 mm (hal/protocol/wmr.dbc)
XY_MAX_RAW = (1 << 23) - 1
PHI_LSB_RAD = 1e-6       # PoseHeading.PosePhi: signed 32 bits, 1e-6 rad
PHI_MAX_RAW = (1 << 31) - 1


def crc8_sae_j1850(data):
    """CRC-8 SAE J1850: polynomial 0x1D, init 0xFF, final XOR 0xFF, not reflected (hal/protocol/e2e.hpp)."""
    crc = 0xFF
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1D) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc ^ 0xFF


def seal(can_id, payload_without_crc):
    """The payload with its E2E CRC byte: over the 11-bit id (low byte, high byte) and the payload."""
    crc = crc8_sae_j1850(bytes([can_id & 0xFF, (can_id >> 8) & 0xFF]) + bytes(payload_without_crc))
    return bytes(payload_without_crc) + bytes([crc])


def raw(value, lsb, max_raw):
    r = int(round(value / lsb))
    if not -max_raw - 1 <= r <= max_raw:
        raise ValueError(f"{value} out of range (+-{max_raw * lsb:g})")
    return r


def pose_frames(x_m, y_m, phi_rad, counter, quality_pct):
    """PoseXY and PoseHeading for one sample (little-endian signals, hal/protocol/wmr.dbc)."""
    rx = raw(x_m, XY_LSB_M, XY_MAX_RAW) & 0xFFFFFF
    ry = raw(y_m, XY_LSB_M, XY_MAX_RAW) & 0xFFFFFF
    xy = seal(ID_POSE_XY, bytes([rx & 0xFF, (rx >> 8) & 0xFF, (rx >> 16) & 0xFF,
                                 ry & 0xFF, (ry >> 8) & 0xFF, (ry >> 16) & 0xFF, counter]))
    rp = raw(phi_rad, PHI_LSB_RAD, PHI_MAX_RAW)
    heading = seal(ID_POSE_HEADING, struct.pack("<iBB", rp, counter, quality_pct))
    return (can.Message(arbitration_id=ID_POSE_XY, is_extended_id=False, data=xy),
            can.Message(arbitration_id=ID_POSE_HEADING, is_extended_id=False, data=heading))


def open_bus(spec):
    if spec.startswith("socketcan:"):
        return can.Bus(interface="socketcan", channel=spec[len("socketcan:"):])
    if spec.startswith("udp:"):
        rest = spec[len("udp:"):]
        group, _, port = rest.partition(":")
        kw = {"channel": group or "239.74.163.2"}
        if port:
            kw["port"] = int(port)
        return can.Bus(interface="udp_multicast", **kw)
    raise ValueError("--bus: udp:GROUP[:PORT] or socketcan:IFACE")


def parse_line(line):
    parts = line.split()
    if len(parts) != 4:
        raise ValueError(f"expected 4 numbers 't x y phi', got {len(parts)} fields")
    vals = [float(p) for p in parts]
    if not all(math.isfinite(v) for v in vals):
        raise ValueError("not finite")
    return vals


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bus", required=True)
    ap.add_argument("--input", default="-", help="- (stdin, default) or udp:PORT (datagrams on 127.0.0.1)")
    ap.add_argument("--quality", default="100", help="PoseHeading.PoseQuality in [1, 100] %% (0: no fix)")
    ap.add_argument("--count", default="0", help="stop after N poses (0: at the end of the input)")
    ap.add_argument("--quiet", action="store_true")
    a = ap.parse_args()
    try:
        quality = int(a.quality)
        if not 0 <= quality <= 100:
            raise ValueError
    except ValueError:
        print(f"wmr_pose_sender: --quality: {a.quality!r} is not an integer in [0, 100]", file=sys.stderr)
        return 2
    try:
        count = int(a.count)
        if count < 0:
            raise ValueError
    except ValueError:
        print(f"wmr_pose_sender: --count: {a.count!r} is not an integer >= 0", file=sys.stderr)
        return 2
    sock = None
    if a.input.startswith("udp:"):
        try:
            port = int(a.input[len("udp:"):])
            if not 1 <= port <= 65535:
                raise ValueError
        except ValueError:
            print(f"wmr_pose_sender: --input: {a.input!r}: udp:PORT with PORT in [1, 65535]", file=sys.stderr)
            return 2
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.bind(("127.0.0.1", port))
        sock.settimeout(HEARTBEAT_PERIOD_S)
    elif a.input != "-":
        print(f"wmr_pose_sender: --input: {a.input!r}: - or udp:PORT", file=sys.stderr)
        return 2
    try:
        bus = open_bus(a.bus)
    except (ValueError, OSError, can.CanError) as e:
        print(f"wmr_pose_sender: cannot open bus {a.bus}: {e}", file=sys.stderr)
        return 1 if not isinstance(e, ValueError) else 2

    stop = [False]

    def on_signal(_sig, _frm):
        stop[0] = True
    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)

    counter = 0
    sent = bad = lineno = 0
    next_hb = 0.0

    def heartbeat():
        nonlocal next_hb
        now = time.monotonic()
        if now >= next_hb:
            bus.send(can.Message(arbitration_id=ID_HEARTBEAT_LOCALISATION, is_extended_id=False,
                                 data=bytes([NMT_OPERATIONAL])))
            next_hb = now + HEARTBEAT_PERIOD_S

    def take(line):
        nonlocal counter, sent, bad, lineno
        lineno += 1
        if not line.strip() or line.lstrip().startswith("#"):
            return
        try:
            _t, x, y, phi = parse_line(line)
            frames = pose_frames(x, y, phi, counter, quality)
        except ValueError as e:
            bad += 1
            print(f"wmr_pose_sender: line {lineno}: {e}: skipped", file=sys.stderr)
            return
        for m in frames:
            bus.send(m)
        counter = (counter + 1) & 0xFF  # the E2E alive counter: +1 per sample, pairs XY with heading
        sent += 1

    if not a.quiet:
        print(f"wmr_pose_sender: sending on {a.bus}, input {a.input}: ready", flush=True)
    try:
        if sock is None:
            for line in sys.stdin:
                heartbeat()
                take(line)
                if stop[0] or (count and sent >= count):
                    break
        else:
            while not stop[0] and not (count and sent >= count):
                heartbeat()
                try:
                    data = sock.recv(65536)
                except socket.timeout:
                    continue
                for line in data.decode("ascii", "replace").splitlines():
                    take(line)
    finally:
        bus.shutdown()
    if not a.quiet:
        print(f"wmr_pose_sender: {sent} poses sent, {bad} bad lines skipped")
    return 0


if __name__ == "__main__":
    sys.exit(main())
