#!/usr/bin/python3
"""wmr-replay --through-firmware on a recorded cia402 lockstep run (CTest wmr_replay_cia402, labels replay;drivers).

Inside a private network namespace only (run it through tests/replay/in_netns.sh): wmr-record records a lockstep
Scenario 1 run (140 s, 7000 cycles) of wmr-firmware and wmr-emulator with the cia402 driver profile over the UDP
bus; then, on that candump -L log:

  identical    the unchanged firmware reproduces every cycle: the start-up (NMT reset communication, the 30
               expedited SDOs per drive, NMT start, the controlword walk), every RPDO1 (controlword + target
               torque) bit for bit, the telemetry, and the shut-down (RPDO1 disable operation x2, SYNC, NMT stop
               x2); the replay's own count of RPDO1s equals the number in the log
  gain         --set controller.sofbc_K1=50.5,50.5: the first divergence is an RPDO1 in the first driving cycle
  rpdo         one target torque LSB changed in the log at cycle 5000: the divergence is exactly there
  sdo          the recorded SDO response of the right drive's rated torque (0x6076) altered: the replayed master
               scales its torque differently, so the first driving RPDO1 of the right drive diverges (the
               drives' feedback is fed in the cycle it arrived)
  nodes        --right-node-id 7 --left-node-id 8 (another configuration than the recorded run's): diverges in cycle 0
  shutdown     the last NMT stop altered (stop -> enter pre-operational): a divergence in the shut-down
  fault paths  short recorded runs with the emulator's injections (EMCY mid-run, a drive in Fault at power-on,
               an SDO abort, a drive that never boots, heartbeat loss, quick stop): each identical, shut-down
               included (the master's state machine walks the same way from the recorded feedback alone)

--realtime (CTest wmr_replay_cia402_realtime): a 5 s real-time run recorded and replayed with --mode realtime:
               identical (the replay finds which frames after each SYNC the loop drained), a changed gain diverges;
               a run with the firmware stopped for 0.6 s (SIGSTOP: skipped cycles, a burst larger than the
               128-frame receive ring, heartbeat-loss EMCYs) is identical too

usage: cia402_replay_check.py --bin-dir BUILD --work DIR [--realtime]
"""
import argparse
import os
import re
import signal
import subprocess
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "support"))
from netns_check import expect, private_netns  # noqa: E402

BUS = "udp:239.74.163.12:5412"
TF_S = 140
CYCLES = 7000


def read_stats(path):
    with open(path, encoding="ascii") as f:
        return dict(l.strip().split("=", 1) for l in f if "=" in l)


def record_run(b, log, tf=TF_S, emu_extra=()):
    """One recorded lockstep run; the emulator starts once the recorder holds the firmware's first SYNC (the
    firmware repeats SYNC(0) until answered), so the recording has the whole start-up."""
    rec = subprocess.Popen([b["record"], "--bus", BUS, "--candump", log, "--no-rt"], stderr=subprocess.PIPE, text=True)
    line = rec.stderr.readline()
    if "recording from" not in line:
        raise SystemExit("wmr-record did not start: " + line + rec.stderr.read())
    fw = subprocess.Popen([b["fw"], "--bus", BUS, "--mode", "lockstep", "--scenario", "s1", "--tf", str(tf),
                           "--driver-profile", "cia402", "--quiet"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                          text=True)
    deadline = time.monotonic() + 60
    while True:
        with open(log) as fh:
            if any(" 080#" in l for l in fh):
                break
        if time.monotonic() > deadline or fw.poll() is not None:
            fw.kill()
            raise SystemExit("the recorder never saw the firmware's SYNC")
        time.sleep(0.05)
    emu = subprocess.Popen([b["emu"], "--bus", BUS, "--mode", "lockstep", "--scenario", "s1", "--tf", str(tf),
                            "--driver-profile", "cia402", "--quiet", *emu_extra], stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True)
    fout, ferr = fw.communicate(timeout=600)
    eout, eerr = emu.communicate(timeout=60)
    sys.stdout.write(fout + ferr + eout + eerr)
    expect(emu.returncode == 0, f"emulator exit {emu.returncode} (firmware exit {fw.returncode})")
    time.sleep(0.3)  # the last frames reach the recorder
    rec.send_signal(2)
    sys.stdout.write(rec.stderr.read())
    expect(rec.wait(timeout=30) == 0, "wmr-record exit 0")
    return read_stats(log + ".stats")


def record_complete(b, log, tf=TF_S, emu_extra=()):
    # The lockstep run is as fast as the machine: on a loaded machine the recorder's socket may overflow
    # (kernel_socket_drops): the recording is incomplete and is taken again.
    for attempt in range(3):
        st = record_run(b, log, tf, emu_extra)
        if int(st["dropped"]) == 0 and int(st.get("kernel_socket_drops", "0")) == 0:
            return
        print(f"recording {attempt} incomplete (dropped {st['dropped']}, kernel {st.get('kernel_socket_drops')}): again")
    raise SystemExit("no complete recording in 3 attempts")


# The drives' other start-up and fault paths (the emulator's injections), each recorded (lockstep) and replayed:
# the master's state machine must walk the same way from the recorded feedback alone.
# (name, tf, emulator options, a frame the recording must hold (or, with "!", must not))
FAULT_RUNS = [
    ("emcy", 3, ["--inject-drive-fault", "L@2:0x2310"], " 086#1023"),           # EMCY 0x2310 mid-run
    ("fault-start", 3, ["--drive-fault-at-start", "R"], " 205#8000"),           # the fault reset (cw 0x80)
    ("sdo-abort", 2, ["--drive-sdo-abort", "R@0x1A00:3:0x06040042"], " 585#80"),  # the abort response
    ("never-boot", 3, ["--drive-never-boot", "L"], "! 706#"),                   # node 6 silent
    ("heartbeat", 3, ["--drive-heartbeat-stop", "R@1.5"], " 705#05"),          # heartbeats, then none
    ("quick-stop", 3, ["--drive-quick-stop", "L@1.5"], " 186#1702"),           # statusword Quick stop active
]


def record_realtime(b, log, stall_s=0.0):
    """A real-time run (both on their own clocks, the firmware 5 s) recorded; stall_s > 0: the firmware is
    stopped (SIGSTOP) for stall_s at ~2 s, a machine stall. Returns the firmware's stdout."""
    for attempt in range(3):
        rec = subprocess.Popen([b["record"], "--bus", BUS, "--candump", log, "--no-rt"], stderr=subprocess.PIPE,
                               text=True)
        line = rec.stderr.readline()
        if "recording from" not in line:
            raise SystemExit("wmr-record did not start: " + line + rec.stderr.read())
        emu = subprocess.Popen([b["emu"], "--bus", BUS, "--mode", "realtime", "--scenario", "s1", "--tf", "600",
                                "--driver-profile", "cia402", "--quiet"], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
        time.sleep(0.3)
        fw = subprocess.Popen([b["fw"], "--bus", BUS, "--mode", "realtime", "--scenario", "s1", "--tf", "5",
                               "--driver-profile", "cia402"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        if stall_s > 0:
            time.sleep(2.0)
            fw.send_signal(signal.SIGSTOP)
            time.sleep(stall_s)
            fw.send_signal(signal.SIGCONT)
        fout, ferr = fw.communicate(timeout=120)
        time.sleep(0.5)
        emu.send_signal(signal.SIGINT)
        eout, eerr = emu.communicate(timeout=60)
        rec.send_signal(signal.SIGINT)
        sys.stdout.write(fout + ferr + eout + eerr + rec.stderr.read())
        # A stall longer than the drives' heartbeat consumer time (0x1016 = 3 loop periods) leaves them in
        # Fault: the run ends in a latched driver fault, exit 4 (hal/util/exit_status.hpp kExitNeverDrove).
        # Without the induced stall a loaded host can stall the firmware that long too (it then reports the
        # missed cycles): tried again, and on the last attempt accepted when the firmware missed >= 3 cycles.
        m = re.search(r"cycles in [0-9.]+ s, missed (\d+)", fout)
        host_stall = m is not None and int(m.group(1)) >= 3
        faulted = fw.returncode == 4 and "ended in a fault" in ferr
        if stall_s == 0 and faulted and attempt < 2:
            rec.wait(timeout=30)
            print("the firmware ended in a latched fault after a host stall: recorded again")
            continue
        fw_ok = fw.returncode == 0 or (faulted and (stall_s > 0 or host_stall))
        expect(rec.wait(timeout=30) == 0 and fw_ok, f"recorder exit 0, firmware exit 0 (4 after a stall) ({fw.returncode})")
        st = read_stats(log + ".stats")
        if int(st["dropped"]) == 0 and int(st.get("kernel_socket_drops", "0")) == 0:
            return fout
    raise SystemExit("no complete recording in 3 attempts")


def check_realtime(b, work):
    """Real-time runs recorded and replayed with --mode realtime: identical (the replay finds which frames
    after each SYNC the loop drained; skipped cycles advance k by the SYNC counter), a changed gain diverges;
    the same after a 0.6 s stall of the firmware (SIGSTOP): missed cycles, a burst of queued frames (more
    than the loop's 128-frame receive ring: it keeps the newest), the drives' heartbeat-loss EMCY 0x8130."""
    cmd = [b["replay"], "--through-firmware", None, "--scenario", "s1", "--driver-profile", "cia402", "--mode", "realtime"]

    def through(path, *extra):
        c = [path if x is None else x for x in cmd] + list(extra)
        p = subprocess.run(c, capture_output=True, text=True, timeout=300)
        print(f"$ {' '.join(c[1:])} -> exit {p.returncode}\n{p.stdout}{p.stderr}")
        return p

    log = os.path.join(work, "realtime_cia402.log")
    record_realtime(b, log)
    p = through(log)
    m = re.search(r"identical: (\d+) cycles", p.stdout)
    expect(p.returncode == 0 and m is not None and int(m.group(1)) >= 20, "the real-time cia402 recording is reproduced")
    p = through(log, "--set", "controller.sofbc_K1=50.5,50.5")
    expect(p.returncode == 1 and "DIVERGENCE at cycle" in p.stdout, "a changed gain diverges (real time)")

    stalled = os.path.join(work, "realtime_cia402_stall.log")
    out = record_realtime(b, stalled, 0.6)
    m = re.search(r"cycles in [0-9.]+ s, missed (\d+)", out)
    missed = int(m.group(1)) if m else 0
    expect(missed >= 20, f"the stall made the loop skip cycles ({missed} missed)")
    p = through(stalled)
    m = re.search(r"identical: (\d+) cycles", p.stdout)
    expect(p.returncode == 0 and m is not None, f"the real-time recording with a 0.6 s stall ({missed} cycles missed) "
           "is reproduced")
    print("cia402 real-time replay: ok")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin-dir", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--realtime", action="store_true", help="the real-time recording check instead")
    a = ap.parse_args()
    private_netns()
    os.makedirs(a.work, exist_ok=True)
    d = a.bin_dir
    b = {"fw": os.path.join(d, "firmware/runtime/wmr-firmware"), "emu": os.path.join(d, "sim/node/wmr-emulator"),
         "record": os.path.join(d, "tools/record/wmr-record"), "replay": os.path.join(d, "tools/replay/wmr-replay")}
    if a.realtime:
        check_realtime(b, a.work)
        return
    log = os.path.join(a.work, "s1_cia402.log")
    record_complete(b, log)
    with open(log, encoding="ascii") as fh:
        lines = fh.read().splitlines()
    frame = [l.split()[2] for l in lines]
    rpdo = [i for i, f in enumerate(frame) if f.startswith(("205#", "206#"))]
    sdo_rsp = [i for i, f in enumerate(frame) if f.startswith(("585#", "586#"))]
    print(f"recorded {len(lines)} frames: {len(rpdo)} RPDO1, {len(sdo_rsp)} SDO responses")

    def through(path, *extra):
        cmd = [b["replay"], "--through-firmware", path, "--scenario", "s1", "--driver-profile", "cia402", *extra]
        t0 = time.monotonic()
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
        print(f"$ wmr-replay --through-firmware {os.path.basename(path)} --scenario s1 --driver-profile cia402 "
              f"{' '.join(extra)} -> exit {p.returncode} ({time.monotonic() - t0:.2f} s)\n{p.stdout}{p.stderr}")
        return p

    def tampered(name, edits):
        out = list(lines)
        for i, fn in edits:
            head, data = out[i].split("#")
            out[i] = head + "#" + fn(bytearray.fromhex(data)).hex().upper()
        path = os.path.join(a.work, name)
        with open(path, "w", encoding="ascii") as fh:
            fh.write("\n".join(out) + "\n")
        return path

    # identical
    p = through(log)
    expect(p.returncode == 0 and f"identical: {CYCLES} cycles" in p.stdout, f"all {CYCLES} cycles identical")
    m = re.search(r"NMT (\d+), SDO requests (\d+), RPDO1 (\d+)", p.stdout)
    expect(m is not None, "the replay counts the cia402 frames it compared")
    nmt, sdo, n_rpdo = (int(x) for x in m.groups())
    # The shut-down's two RPDO1s are compared separately (the "shut-down" note).
    expect(n_rpdo == len(rpdo) - 2, f"every recorded RPDO1 compared bit for bit ({n_rpdo} + 2 in the shut-down = {len(rpdo)})")
    expect(nmt == 4 and sdo == 60, f"start-up compared: 4 NMT (reset, start per drive), 60 SDO requests ({nmt}, {sdo})")
    expect("shut-down: 5 frames identical" in p.stdout, "shut-down (disable operation x2, SYNC, NMT stop x2) identical")

    # gain: the first driving cycle's RPDO1 diverges
    p = through(log, "--set", "controller.sofbc_K1=50.5,50.5")
    m = re.search(r"DIVERGENCE at cycle k=(\d+) ", p.stdout)
    expect(p.returncode == 1 and m is not None and "RPDO1 controlword 0x000F" in p.stdout,
           "a changed gain diverges at an RPDO1 (enable operation + torque)")
    k_drive = int(m.group(1))
    expect(20 <= k_drive <= 40, f"... in the first driving cycle after the start-up (k={k_drive})")

    # rpdo: one torque LSB of the right drive's RPDO1 at cycle 5000
    target_k = 5000
    r_rpdo = [i for i in rpdo if frame[i].startswith("205#")]
    # Cycle 5000's SYNC: counter 1 + 5000 mod 240 = 201, its 21st occurrence (5000 // 240 = 20 before it);
    # then the right drive's RPDO1 after it.
    syncs = [i for i, f in enumerate(frame) if f.startswith("080#")]
    sync_k = None
    want = 1 + target_k % 240
    seen = 0
    for i in syncs:
        if int(frame[i].split("#")[1], 16) == want:
            if seen == target_k // 240:
                sync_k = i
                break
            seen += 1
    expect(sync_k is not None, "cycle 5000's SYNC found in the log")
    tgt = next(i for i in r_rpdo if i > sync_k)

    def flip_torque(bb):
        bb[2] ^= 0x01
        return bb

    p = through(tampered("rpdo.log", [(tgt, flip_torque)]))
    expect(p.returncode == 1 and f"DIVERGENCE at cycle k={target_k} " in p.stdout and "RPDO1" in p.stdout,
           f"one target-torque LSB changed at k={target_k} is the first divergence")

    # sdo: the right drive's 0x6076 upload response (rated torque) altered
    rated = next(i for i in sdo_rsp if frame[i].startswith("585#43766000"))

    def double_rated(bb):
        v = int.from_bytes(bb[4:8], "little") * 2
        bb[4:8] = v.to_bytes(4, "little")
        return bb

    p = through(tampered("sdo.log", [(rated, double_rated)]))
    expect(p.returncode == 1 and f"DIVERGENCE at cycle k={k_drive} " in p.stdout and "node 5]" in p.stdout,
           f"an altered SDO response (0x6076 rated torque x2) diverges at the first driving RPDO1 of the right drive "
           f"(k={k_drive})")

    # nodes: a configuration other than the recorded one
    p = through(log, "--right-node-id", "7", "--left-node-id", "8")
    expect(p.returncode == 1 and "DIVERGENCE at cycle k=0 " in p.stdout and "to node 7" in p.stdout,
           "--right-node-id 7 --left-node-id 8 diverges at cycle 0 (NMT reset to node 7)")

    # shutdown: the last NMT stop becomes 'enter pre-operational'
    last_nmt = max(i for i, f in enumerate(frame) if f.startswith("000#02"))

    def pre_op(bb):
        bb[0] = 0x80
        return bb

    p = through(tampered("shutdown.log", [(last_nmt, pre_op)]))
    expect(p.returncode == 1 and "DIVERGENCE in the shut-down" in p.stdout and "command 0x02 (stop) to node" in p.stdout,
           "an altered NMT stop at the end is a divergence in the shut-down")

    # The other start-up and fault paths: each recording identical through the replay.
    for name, tf, extra, needle in FAULT_RUNS:
        flog = os.path.join(a.work, f"{name}.log")
        record_complete(b, flog, tf, extra)
        with open(flog, encoding="ascii") as fh:
            text = fh.read()
        expect((needle[2:] not in text) if needle.startswith("! ") else (needle in text),
               f"{name}: the recording {'has no' if needle.startswith('! ') else 'holds'} '{needle.lstrip('! ').strip()}'")
        p = through(flog)
        m = re.search(r"identical: (\d+) cycles", p.stdout)
        expect(p.returncode == 0 and m is not None and int(m.group(1)) == int(round(tf / 0.02)) and
               "shut-down: 5 frames identical" in p.stdout,
               f"{name} ({' '.join(extra)}): all {int(round(tf / 0.02))} cycles and the shut-down identical")
    print("cia402 replay: ok")


if __name__ == "__main__":
    main()
