#!/usr/bin/python3
"""python-can user's mistake for hil_check.py extended-estop: EStop (0x001) built with python-can's defaults.

can.Message(arbitration_id=0x001, data=...) has is_extended_id=True by default: on the wire it is the
29-bit id 0x00000001, not the protocol's 11-bit EStop. Sent every PERIOD_MS through python-can's
udp_multicast interface from "ext_id_sender: ready" (on stdout, after the first one: hil_check.py starts
the run only then) until SIGTERM (hil_check.py sends it after the run) or, at the latest, SECONDS; the count
sent goes to OUT as JSON. Run only inside the private network namespace hil_check.py sets up.

usage: ext_id_sender.py GROUP SECONDS OUT
"""
import json
import signal
import sys
import time

import can

PERIOD_MS = 20


def main():
    group, seconds, out = sys.argv[1], float(sys.argv[2]), sys.argv[3]
    stop = []
    signal.signal(signal.SIGTERM, lambda signum, frame: stop.append(signum))
    bus = can.Bus(interface="udp_multicast", channel=group)
    sent = 0
    msg = can.Message(arbitration_id=0x001, data=[0x01, 0, 0, 0, 0, 0, 0, 0])  # the defaults: extended id
    assert msg.is_extended_id, "python-can's default changed"
    end = time.monotonic() + seconds
    while not stop and time.monotonic() < end:
        bus.send(msg)
        sent += 1
        if sent == 1:
            print("ext_id_sender: ready", flush=True)
        time.sleep(PERIOD_MS / 1000.0)
    bus.shutdown()
    with open(out, "w") as f:
        json.dump({"sent": sent}, f)
    print(f"ext_id_sender: {sent} extended-id 'EStop' frames sent")


if __name__ == "__main__":
    main()
