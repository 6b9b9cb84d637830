#!/usr/bin/python3
"""hal/protocol/vesc.dbc pinned to the VESC firmware's own constants: every message id, byte order, signal
position, signedness and scale of vesc.dbc against the values the VESC firmware uses, transcribed below with
where they stand in vedderb/bldc (commit b9d287b3 read for this table):
  datatypes.h, enum CAN_PACKET_ID: CAN_PACKET_SET_DUTY = 0, CAN_PACKET_SET_CURRENT = 1, CAN_PACKET_STATUS = 9,
    CAN_PACKET_STATUS_4 = 16, CAN_PACKET_STATUS_5 = 27;
  comm/comm_can.c, comm_can_set_duty(): buffer_append_int32(duty * 100000.0); comm_can_set_current():
    buffer_append_int32(current * 1000.0); the extended id is controller_id | (packet << 8);
  comm/comm_can.c, the status senders: STATUS int32 rpm, int16 current * 1e1, int16 duty * 1e3;
    STATUS_4 int16 temp_fet * 1e1, temp_motor * 1e1, current_in * 1e1, pid_pos * 50.0;
    STATUS_5 int32 tachometer, int16 v_in * 1e1, int16 reserved;
  util/buffer.c: buffer_append_int16/int32 write big-endian (most significant byte first).
canmatrix (an independent DBC reader) loads the DBC; a mismatch in any of them fails with the signal named.
usage: vesc_scales_check.py DBC [--vesc-ids R,L]
"""
import sys

import canmatrix.formats

# packet id, frame name stem, [(signal, start byte, bytes, signed, firmware scale)]
VESC = [
    (0, "SetDuty", [("Duty", 0, 4, True, 100000.0)]),
    (1, "SetCurrent", [("Current", 0, 4, True, 1000.0)]),
    (9, "Status", [("ERPM", 0, 4, True, 1.0), ("Current", 4, 2, True, 1e1), ("DutyNow", 6, 2, True, 1e3)]),
    (16, "Status4", [("TempFet", 0, 2, True, 1e1), ("TempMotor", 2, 2, True, 1e1), ("CurrentIn", 4, 2, True, 1e1),
                     ("PidPos", 6, 2, True, 50.0)]),
    (27, "Status5", [("Tachometer", 0, 4, True, 1.0), ("InputVoltage", 4, 2, True, 1e1),
                     ("Reserved", 6, 2, True, 1.0)]),
]


def main():
    dbc = sys.argv[1]
    ids = (1, 2)
    if "--vesc-ids" in sys.argv:
        ids = tuple(int(x) for x in sys.argv[sys.argv.index("--vesc-ids") + 1].split(","))
    db = list(canmatrix.formats.loadp(dbc).values())[0]
    errs, checked = [], 0
    for packet, stem, signals in VESC:
        for wheel, vid in zip("RL", ids):
            want_id = (packet << 8) | vid
            fr = db.frame_by_id(canmatrix.ArbitrationId(id=want_id, extended=True))
            if fr is None:
                errs.append(f"{stem}{wheel}: no extended frame 0x{want_id:X} = packet {packet} << 8 | id {vid}")
                continue
            if fr.name != f"{stem}{wheel}":
                errs.append(f"0x{want_id:X} is {fr.name}, expected {stem}{wheel}")
            for name, byte, size, signed, scale in signals:
                s = fr.signal_by_name(name)
                if s is None:
                    errs.append(f"{fr.name}.{name} missing")
                    continue
                # Big-endian (Motorola): the DBC start bit is the most significant bit of the first byte.
                want_start = byte * 8 + 7
                problems = []
                if s.is_little_endian:
                    problems.append("little-endian (VESC buffer_append_* are big-endian)")
                if int(s.size) != 8 * size:
                    problems.append(f"{s.size} bits, VESC {8 * size}")
                if bool(s.is_signed) != signed:
                    problems.append(f"signed={s.is_signed}, VESC int{8 * size}")
                if abs(float(s.factor) * scale - 1.0) > 1e-12:
                    problems.append(f"factor {s.factor}, VESC scale 1/{scale:g}")
                if float(s.offset) != 0.0:
                    problems.append(f"offset {s.offset}")
                # The layout: the VESC's big-endian bytes of a raw value at its byte position decode, through
                # the DBC, to raw / scale (a negative value checks the sign extension too).
                for raw in ((0x00012345 if size == 4 else 0x0123), -(0x00012345 if size == 4 else 0x0123)):
                    data = bytearray(8 if fr.size == 8 else fr.size)
                    data[byte:byte + size] = raw.to_bytes(size, "big", signed=True)
                    got = float(fr.decode(data)[name].phys_value)
                    if abs(got - raw / scale) > 1e-9 * max(1.0, abs(raw / scale)):
                        problems.append(f"bytes {data.hex()} decode to {got}, VESC {raw / scale} (start bit {want_start})")
                        break
                if problems:
                    errs.append(f"{fr.name}.{name}: " + "; ".join(problems))
                checked += 1
    for e in errs:
        print("FAIL:", e)
    if checked < 20:
        print(f"FAIL: only {checked} signals checked")
        return 1
    if not errs:
        print(f"ok: {checked} signals of vesc.dbc equal the VESC firmware's ids, byte order, sizes, signedness and scales")
    return 1 if errs else 0


if __name__ == "__main__":
    sys.exit(main())
