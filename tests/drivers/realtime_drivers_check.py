#!/usr/bin/python3
"""Real-time runs of the vesc and cia402 driver profiles (CTests drivers_realtime_*, labels hil;drivers [+fault]).

wmr-emulator --mode realtime and wmr-firmware --mode realtime, each on its own clock, over the UDP bus inside a
private network namespace only (run it through tests/replay/in_netns.sh), recorded by wmr-record (candump -L).
Short runs (a few seconds). Only what holds on a loaded 2-core machine is asserted: no tracking quality, no
"no fault" (under load the firmware may fault pose_stale, which is correct; the motors-off assertions must hold
then too). Timing is printed, never a criterion.

usage: realtime_drivers_check.py PROFILE CASE --bin-dir BUILD --work DIR
PROFILE: vesc | cia402
CASE:
  run      the firmware runs 4 s and ends by itself (the emulator runs on):
           vesc:   STATUS / STATUS_4 / STATUS_5 of both VESCs received and taken; the emulator's battery is
                   18 V while the firmware's nominal V_in is 24 V, and every unclamped SET_DUTY the firmware sent
                   while driving is u_a / V_in with V_in = 18.05 V (STATUS_5's 18.0 V + the 0.05 V truncation
                   offset), not 24 V (24 V only before that wheel's first STATUS_5 was used); one command frame
                   per wheel in every cycle the loop ran;
           cia402: every drive reached Operation enabled (TPDO1 statusword), the start-up SDOs were answered,
                   RPDO1s flow to both drives every cycle after NMT start;
           both:   the way out: the last frames to each drive are the profile's disable frames (vesc
                   SET_CURRENT 0; cia402 RPDO1 disable operation 0x07 + torque 0, then NMT stop), the firmware
                   says "final mode-off ... sent", and after the firmware ended (the emulator runs on): vesc: each
                   VESC's last STATUS says current 0 A, duty 0 (released: the wheel coasts, the plant's u_as is
                   its back-EMF; the emulated VESCs' own timeout is 10 s, so only SET_CURRENT 0 released them),
                   no command held; cia402: each drive's last TPDO1 is not Operation enabled (Switched on, or
                   Fault when a stall of the loaded machine tripped the drives' own heartbeat consumer) with
                   torque actual 0, the plant's last rows torque 0, the last heartbeat NMT stopped (0x04).
  sigterm  (fault) the same start-up checks, then SIGTERM to the firmware mid-run (once the drives are up):
           exit 0 and the same motors-off assertions.
"""
import argparse
import csv
import json
import os
import signal
import subprocess
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "support"))
from netns_check import expect, private_netns  # noqa: E402

BUS = "udp:239.74.163.14:5414"
PERIOD_S = 0.02
VESC_IDS = (1, 2)
VESC_TIMEOUT_MS = 10000
ATTEMPTS = 2
STARTUP_STALL_CYCLES = 25  # the cia402 master's SDO / PDO timeouts (0.5 s) in cycles
EMU_AFTER_S = 1.5  # the emulator (and the recorder) run on this long after the firmware ended
CIA402_NODES = (5, 6)  # the cia402 defaults
VESC_BATTERY_V = 18.0
VESC_MAX_DUTY = 0.95
VESC_NOMINAL_V = 24.0  # the firmware's --vesc-nominal-V default


def read_log(path):
    """[(id int, extended bool, data bytes)] of a candump -L log (an independent minimal reader)."""
    out = []
    with open(path, encoding="ascii") as fh:
        for line in fh:
            if not line.startswith("("):
                continue
            ident, data = line.split()[2].split("#", 1)
            out.append((int(ident, 16), len(ident) == 8, bytes.fromhex(data) if data and data[0] != "R" else b""))
    return out


def be32(b):
    return int.from_bytes(b[0:4], "big", signed=True)


def vesc_cmd(ident):
    return ident >> 8, ident & 0xFF


def wait_for(pred, timeout_s, what, proc=None):
    """Waits for pred; False (and a line) when it did not come: the checks after the run then decide."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if pred():
            return True
        if proc is not None and proc.poll() is not None:
            break
        time.sleep(0.05)
    print(f"(waited {timeout_s} s: {what})")
    return False


def log_has(path, needle):
    try:
        with open(path, encoding="ascii") as fh:
            return needle in fh.read()
    except FileNotFoundError:
        return False


def cia402_all_enabled(path):
    """Both drives' TPDO1 showed Operation enabled (statusword & 0x6F == 0x27)."""
    seen = set()
    try:
        frames = read_log(path)
    except (FileNotFoundError, ValueError):
        return False
    for ident, ext, d in frames:
        if not ext and ident - 0x180 in CIA402_NODES and len(d) == 8 and (int.from_bytes(d[0:2], "little") & 0x6F) == 0x27:
            seen.add(ident - 0x180)
    return seen == set(CIA402_NODES)


def run(profile, case, b, work, attempt):
    os.makedirs(work, exist_ok=True)
    log = os.path.join(work, "bus.log")
    plant = os.path.join(work, "plant.csv")
    fwlog = os.path.join(work, "firmware.csv")
    stats = os.path.join(work, "firmware_stats.json")
    rec = subprocess.Popen([b["record"], "--bus", BUS, "--candump", log, "--no-rt"], stderr=subprocess.PIPE, text=True)
    line = rec.stderr.readline()
    if "recording from" not in line:
        raise SystemExit("wmr-record did not start: " + line + rec.stderr.read())
    fw_tf = 4 if case == "run" else 600
    emu_tf = 600  # the emulator runs on after the firmware's end; stopped by SIGINT EMU_AFTER_S later
    emu_cmd = [b["emu"], "--bus", BUS, "--mode", "realtime", "--scenario", "s1", "--tf", str(emu_tf),
               "--driver-profile", profile, "--log", plant, "--quiet"]
    fw_cmd = [b["fw"], "--bus", BUS, "--mode", "realtime", "--scenario", "s1", "--tf", str(fw_tf),
              "--driver-profile", profile, "--log", fwlog, "--stats", stats]
    if profile == "vesc":
        # The VESCs' own command timeout far beyond the run's end: within EMU_AFTER_S only the firmware's
        # SET_CURRENT 0 releases them.
        emu_cmd += ["--battery-V", str(VESC_BATTERY_V), "--vesc-timeout-ms", str(VESC_TIMEOUT_MS)]
    print("+ " + " ".join(emu_cmd))
    print("+ " + " ".join(fw_cmd))
    emu = subprocess.Popen(emu_cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(0.3)
    t0 = time.monotonic()
    fw = subprocess.Popen(fw_cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if case == "sigterm":
        # Mid-run: once the drivers are up (cia402: both in Operation enabled; vesc: the firmware drives, a
        # SET_DUTY), plus 1 s; the wait is bounded, never a pass criterion on its own.
        if profile == "cia402":
            wait_for(lambda: cia402_all_enabled(log), 20, "the drives never reached Operation enabled", fw)
        else:
            wait_for(lambda: log_has(log, " 00000001#"), 20, "the firmware never sent SET_DUTY", fw)
        time.sleep(1.0)
        print(f"SIGTERM to wmr-firmware at {time.monotonic() - t0:.2f} s")
        fw.send_signal(signal.SIGTERM)
    try:
        fout, ferr = fw.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        fw.kill()
        fout, ferr = fw.communicate()
        raise SystemExit("FAIL: wmr-firmware did not end:\n" + fout + ferr)
    t_fw_end = time.monotonic()
    time.sleep(EMU_AFTER_S)
    emu.send_signal(signal.SIGINT)
    eout, eerr = emu.communicate(timeout=60)
    time.sleep(0.3)
    rec.send_signal(signal.SIGINT)
    rerr = rec.stderr.read()
    sys.stdout.write(fout + ferr + eout + eerr + rerr)
    expect(rec.wait(timeout=30) == 0, "wmr-record exit 0")
    # The drives' heartbeat consumer (0x1016 = 3 loop periods) trips when the loaded machine stalls the
    # firmware's heartbeats or the emulator that long: EMCY 0x8130, the firmware ends in a latched driver
    # fault (exit 4), the motors off. The machine, not the code: taken again; on the last attempt accepted
    # (the motors-off assertions below still hold).
    consumer_trip = profile == "cia402" and fw.returncode == 4 and "error code 0x8130" in ferr
    if consumer_trip and attempt + 1 < ATTEMPTS:
        print("the drives' heartbeat consumer tripped on a stall of the loaded machine (EMCY 0x8130): again")
        return False
    expect(fw.returncode == 0 or consumer_trip, f"wmr-firmware exit 0, or 4 after a heartbeat-consumer trip ({fw.returncode})")
    expect(emu.returncode == 0, f"wmr-emulator exit 0 ({emu.returncode})")
    print(f"firmware ran {t_fw_end - t0:.2f} s")
    with open(stats) as fh:
        st = json.load(fh)
    rec_stats = dict(l.strip().split("=", 1) for l in open(log + ".stats", encoding="ascii") if "=" in l)
    complete = int(rec_stats["dropped"]) == 0 and int(rec_stats.get("kernel_socket_drops", "0")) == 0
    frames = read_log(log)
    with open(fwlog) as fh:
        fw_rows = list(csv.DictReader(fh))
    with open(plant) as fh:
        plant_rows = list(csv.DictReader(fh))
    ran, missed = st["cycles_run"], st["missed_cycles"]
    print(f"cycles ran {ran}, missed {missed}; faults entered {st['fault_entries']}; final state "
          f"{fw_rows[-1]['sup_state']} reason {fw_rows[-1]['reason']}; recorded {len(frames)} frames "
          f"(recording complete: {complete}); driver counters {st['drivers']}")
    expect(st.get("driver_profile") == profile, f"the firmware ran the {profile} profile")
    expect(ran >= 20, f"the loop ran ({ran} cycles)")
    if profile == "cia402" and not cia402_all_enabled(log) and missed >= STARTUP_STALL_CYCLES and attempt + 1 < ATTEMPTS:
        # A stall of the loaded machine longer than the master's SDO / PDO timeouts (0.5 s) during the
        # start-up fails it, correctly (the firmware then never drives); that is the machine, not the code:
        # the run is taken again. Without such a stall a failed start-up fails the test.
        print(f"start-up not completed with {missed} missed cycles (a stall >= {STARTUP_STALL_CYCLES} cycles): again")
        return False
    # The summary speaks of the profile's own disable frames.
    off = ("final SET_CURRENT 0 (bridge released) to both VESCs: sent" if profile == "vesc" else
           "final RPDO1 disable operation + torque 0, SYNC, NMT stop to both drives: sent")
    expect(off in fout, f"the firmware's summary: '{off}'")
    if profile == "vesc":
        check_vesc(frames, st, fw_rows, ran, complete)
    else:
        check_cia402(frames, st, ran)
    # After the firmware's end (the emulator ran on, on its own clock): the motors are off.
    if profile == "vesc":
        check_vesc_after(frames, plant_rows)
    else:
        tail = plant_rows[-10:]
        expect(all(float(r["u_as1_V"]) == 0.0 and float(r["u_as2_V"]) == 0.0 for r in tail),
               f"the drives apply torque 0 on both wheels after the firmware ended (last {len(tail)} emulator rows, "
               f"t = {float(tail[0]['t_s']):.2f}..{float(tail[-1]['t_s']):.2f} s)")
        for n in CIA402_NODES:
            # The drive's own word: its last TPDO1 (sent on the shut-down's SYNC, before the NMT stop) is not
            # Operation enabled and torque actual is 0: normally Switched on (0x0233: the disable operation);
            # after a stall of the loaded machine longer than the drives' heartbeat consumer time (3 periods), Fault
            # (their own reaction, EMCY 0x8130; the firmware faults driver_fault): off either way.
            tp = [data for ident, ext, data in frames if not ext and ident == 0x180 + n and len(data) == 8]
            sw, tq = int.from_bytes(tp[-1][0:2], "little"), int.from_bytes(tp[-1][2:4], "little", signed=True)
            state = "Switched on" if (sw & 0x6F) == 0x23 else "Fault" if (sw & 0x4F) == 0x08 else "other"
            expect((sw & 0x6F) != 0x27 and tq == 0,
                   f"node {n}: its last TPDO1 is not Operation enabled ({state}, statusword 0x{sw:04X}), torque actual {tq}")
            hb = [data[0] for ident, ext, data in frames if not ext and ident == 0x700 + n and len(data) == 1]
            expect(hb and hb[-1] == 0x04, f"node {n}: its last heartbeat says NMT stopped (0x{hb[-1] if hb else -1:02X})")
    driven = sum(1 for r in fw_rows if r["mode"] == "1")
    print(f"{profile} {case}: ok ({driven} of {len(fw_rows)} logged cycles drove)")
    return True


def check_vesc(frames, st, fw_rows, ran, complete):
    d = st["drivers"]
    status = {(c, i) for ident, ext, _ in frames if ext for c, i in [vesc_cmd(ident)] if c in (9, 16, 27)}
    for i in VESC_IDS:
        expect({(9, i), (16, i), (27, i)} <= status, f"VESC {i}: STATUS, STATUS_4 and STATUS_5 on the bus")
    expect(d["frames_taken"] > 0 and d["frames_rejected"] == 0 and d["frames_foreign_id"] == 0,
           f"the firmware took the VESC statuses ({d['frames_taken']}), none rejected or foreign")
    # Command frames to each VESC: SET_DUTY (driving) or SET_CURRENT 0 (not driving), one per cycle run, and the
    # final SET_CURRENT 0.
    cmds = {i: [(c, be32(data)) for ident, ext, data in frames if ext
                for c, j in [vesc_cmd(ident)] if j == i and c in (0, 1)] for i in VESC_IDS}
    expect(d["frames_emitted"] == 2 * ran, f"the profile emitted 2 frames per cycle run ({d['frames_emitted']}, {ran})")
    for i in VESC_IDS:
        if complete:
            expect(len(cmds[i]) == ran + 1, f"VESC {i}: {len(cmds[i])} command frames = {ran} cycles + the final one")
        expect(cmds[i] and cmds[i][-1] == (1, 0), f"VESC {i}: the last command is SET_CURRENT 0 ({cmds[i][-1:]})")
    # V_in from STATUS_5: pair the recorded commands with the firmware's log rows (one pair per cycle, in order).
    if not complete:
        print("(recording incomplete: the V_in pairing is skipped)")
        return
    # Until a VESC's first STATUS_5 the profile uses the nominal 24 V (a cycle may drain STATUS before the
    # STATUS_5 of the same burst): allowed only before the STATUS_5 value was first used for that wheel.
    checked, v_used, bad = 0, [], []
    got_status5 = [False, False]
    nominal_first = 0
    for n, row in enumerate(fw_rows):
        if row["mode"] != "1":
            continue
        for w, i in enumerate(VESC_IDS):
            c, raw = cmds[i][n]
            u = float(row["u_cmd%d_V" % (w + 1)])
            duty = raw / 1e5
            if c != 0:
                bad.append(f"cycle {row['k']}: driving, but VESC {i} got command {c}, not SET_DUTY")
                continue
            if abs(u) < 1.0 or abs(duty) >= VESC_MAX_DUTY - 1e-9:
                continue  # small commands: rounding dominates; clamped duties carry no V_in
            v = u / duty
            # duty is rounded to 1e-5 and u_a to 1 mV: |v - V_in| <= v (0.5e-5 / |duty| + 0.5e-3 / |u|)
            tol = v * (0.5e-5 / abs(duty) + 0.5e-3 / abs(u)) + 1e-9
            if abs(v - (VESC_BATTERY_V + 0.05)) <= tol:
                got_status5[w] = True
                v_used.append(v)
                checked += 1
            elif abs(v - VESC_NOMINAL_V) <= tol and not got_status5[w]:
                nominal_first += 1
            else:
                bad.append(f"cycle {row['k']} VESC {i}: duty {duty:.5f} for u_a {u:.3f} V is u_a / {v:.4f} V")
    for line in bad[:10]:
        print("  " + line)
    expect(checked > 0 and not bad,
           f"{checked} unclamped driving SET_DUTYs all used V_in = {VESC_BATTERY_V} + 0.05 V from STATUS_5, not the "
           f"nominal 24 V (u_a / duty in {min(v_used, default=0):.4f}..{max(v_used, default=0):.4f} V; {len(bad)} bad; "
           f"{nominal_first} with the nominal V_in before a wheel's first STATUS_5)")


def check_vesc_after(frames, plant_rows):
    """After the firmware's end: the VESCs released the motors (their own STATUS: current 0, duty 0); the
    plant's u_as is then the coasting wheel's back-EMF (zero current), its u_cmd 0."""
    for i in VESC_IDS:
        st1 = [data for ident, ext, data in frames if ext and vesc_cmd(ident) == (9, i) and len(data) == 8]
        last = st1[-1]
        current = int.from_bytes(last[4:6], "big", signed=True) / 10.0
        duty = int.from_bytes(last[6:8], "big", signed=True) / 1000.0
        expect(current == 0.0 and duty == 0.0, f"VESC {i}: its last STATUS says current {current} A, duty {duty} "
               f"(released, zero current)")
    tail = plant_rows[-10:]
    expect(all(float(r["u_cmd1_V"]) == 0.0 and float(r["u_cmd2_V"]) == 0.0 for r in tail),
           f"the emulator's VESCs hold no command after the firmware ended (last {len(tail)} rows)")


def check_cia402(frames, st, ran):
    d = st["drivers"]
    std = [(ident, data) for ident, ext, data in frames if not ext]
    for n in CIA402_NODES:
        sw = [int.from_bytes(data[0:2], "little") for ident, data in std if ident == 0x180 + n and len(data) == 8]
        expect(any((s & 0x6F) == 0x27 for s in sw), f"node {n}: TPDO1 statusword reached Operation enabled")
        sdo_rsp = [data for ident, data in std if ident == 0x580 + n]
        expect(len(sdo_rsp) >= 30 and not any(x[0] == 0x80 for x in sdo_rsp),
               f"node {n}: {len(sdo_rsp)} SDO responses to the start-up (30 SDOs), no abort")
        # Everything the master sent to the drive: NMT (data[1] = n), SDO requests, RPDO1.
        to = [(ident, data) for ident, data in std
              if (ident == 0 and len(data) == 2 and data[1] == n) or ident in (0x600 + n, 0x200 + n)]
        rpdo = [data for ident, data in to if ident == 0x200 + n]
        print(f"node {n}: {len(rpdo)} RPDO1, {len(sw)} TPDO1; last frames to it: "
              + ", ".join(f"{ident:03X}#{data.hex().upper()}" for ident, data in to[-3:]))
        expect(len(rpdo) >= ran - 100 and len(rpdo) >= 20, f"node {n}: RPDO1s flow ({len(rpdo)} in {ran} cycles)")
        expect(len(to) >= 2 and to[-2] == (0x200 + n, bytes([0x07, 0, 0, 0])) and to[-1] == (0, bytes([0x02, n])),
               f"node {n}: the last frames to it are RPDO1 disable operation (0x07, torque 0), then NMT stop")
    print(f"profile faults: {d['faults']} (not a criterion in real time)")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("profile", choices=["vesc", "cia402"])
    ap.add_argument("case", choices=["run", "sigterm"])
    ap.add_argument("--bin-dir", required=True)
    ap.add_argument("--work", required=True)
    a = ap.parse_args()
    private_netns()
    d = a.bin_dir
    b = {"fw": os.path.join(d, "firmware/runtime/wmr-firmware"), "emu": os.path.join(d, "sim/node/wmr-emulator"),
         "record": os.path.join(d, "tools/record/wmr-record")}
    for attempt in range(ATTEMPTS):
        if run(a.profile, a.case, b, os.path.join(a.work, str(attempt)), attempt):
            return


if __name__ == "__main__":
    main()
