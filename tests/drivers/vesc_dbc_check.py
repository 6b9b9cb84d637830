#!/usr/bin/python3
"""hal/protocol/vesc.dbc against our VESC frames: canmatrix loads the DBC and decodes every frame that
tests/drivers/vesc_frames_dump (the firmware's VescProfile, the emulator's VescNode) produced; each signal
must decode to the value we sent. Usage: vesc_dbc_check.py DBC DUMP_PROGRAM"""
import json
import subprocess
import sys

import canmatrix.formats


def main():
    dbc, dump = sys.argv[1], sys.argv[2]
    matrices = canmatrix.formats.loadp(dbc)
    db = list(matrices.values())[0]
    lines = subprocess.run([dump], check=True, capture_output=True, text=True).stdout.splitlines()
    checked = 0
    for line in lines:
        rec = json.loads(line)
        frame = db.frame_by_id(canmatrix.ArbitrationId(id=rec["id"], extended=rec["extended"]))
        if frame is None:
            print("FAIL: id 0x%x is not in %s" % (rec["id"], dbc))
            return 1
        decoded = frame.decode(bytearray(rec["data"]))
        for name, want in rec["expect"].items():
            got = float(decoded[name].phys_value)
            if abs(got - want) > 1e-9 * max(1.0, abs(want)):
                print("FAIL: %s.%s decodes to %r, sent %r" % (frame.name, name, got, want))
                return 1
            checked += 1
    if len(lines) < 10 or checked < 20:
        print("FAIL: too few frames/signals checked (%d frames, %d signals)" % (len(lines), checked))
        return 1
    print("vesc.dbc: %d frames, %d signals decoded by canmatrix to the values sent" % (len(lines), checked))
    return 0


if __name__ == "__main__":
    sys.exit(main())
