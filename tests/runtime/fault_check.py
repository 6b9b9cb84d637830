#!/usr/bin/python3
"""Fault checks (CTest labels hil;fault): wmr-firmware and wmr-emulator as processes over the UDP bus in a
private network namespace (as hil_check.py: `unshare -n`, refuses the host namespace), under kill -9,
SIGSTOP, SIGINT and a flood. Each case asserts an outcome: what the drivers applied (the emulator's
plant.csv: u_cmd = the driver's last command, u_as = what it applied), the frames on the bus (a listener
socket joined to the group before the processes start),
the exit codes, and that nothing hangs. Timing is only bounded generously (a loaded machine must pass).

usage: fault_check.py CASE --bin-dir BUILD_DIR --work DIR
CASE:
  lockstep-emulator-kill  lockstep, the emulator is killed (-9) at ~2 s: the firmware commands mode off
                          (reason 12 plant_lost) from the first timed-out cycle and exits 3 after
                          --max-lockstep-timeouts 3 timeouts (not ~13 h later); its last frames on the bus
                          are mode-off 0 V to both drivers.
  lockstep-emulator-stop  the same with SIGSTOP (the emulator frozen, not gone); afterwards SIGCONT: the
                          emulator finds no Sync and gives up on its own (no hang).
  lockstep-firmware-stop  lockstep (100,000 cycles), the firmware stopped (SIGSTOP) 3 times for 0.6 s, 3x its 0.2 s lockstep
                          timeout (and under the emulator's 1 s command timeout): after SIGCONT it finds the
                          answer queued, so no lockstep timeout, and the merged log equals an undisturbed run.
  lockstep-sigint         lockstep, SIGINT to the firmware: exit 0, a mode-off 0 V pair on the bus after its
                          last Sync, the summary says so.
  realtime-sigint         real time, SIGINT at ~2 s: exit 0; the emulator's drivers got the mode-off command
                          (their last command is 0 V: not a watchdog stop) and applied 0 V from then on.
  realtime-firmware-kill  real time, kill -9 of the firmware at ~2 s (no final frame possible): the
                          emulator's drivers apply 0 V within 100 ms (watchdog) + one status period of the
                          last command, and stay at 0 V.
  realtime-firmware-stop  real time, SIGSTOP of the firmware for 1 s, then SIGCONT: 0 V within 100 ms + one
                          period of the last command while it is stopped; the firmware finishes (exit 0) and
                          never drove on a pose whose data was 3 cycles old (its log's pose_age).
  realtime-emulator-kill  real time, the emulator killed (-9) at ~2 s: from the 3rd cycle after its last data the
                          firmware commands mode off with a fault reason, runs to its end, exits 0 (a lost
                          plant in real time is a fault, not an exit), final mode-off sent.
  realtime-emulator-stop  the same with SIGSTOP for 1 s, then SIGCONT: driving again once data is back.
  lockstep-firmware-kill  lockstep, the firmware killed (-9): the emulator gives up on its own (no hang).
  realtime-flood          real time, 5 s beside a flood of 10k frames/s of an accepted id (driver heartbeat
                          0x701): the bus is drained completely (never the drain bound), the flood's drops are
                          counted, whenever the firmware drove its own pose_age was < 3, and the poses it
                          used were published a median and 90 % < 3 cycles + 100 ms before their cycle
                          (emulator's truth; before the fix: median 310 ms, max 710 ms).
  lockstep-signals        lockstep, one run per signal SIGHUP, SIGQUIT, SIGUSR1, SIGUSR2, SIGALRM, SIGXCPU,
                          SIGPIPE (kill) and SIGTERM after >= 100 logged cycles: each run ends with mode-off 0 V
                          to both drivers on the bus (after the last Sync), a stats file that a strict JSON
                          reader loads (signal N, final_off_sent 2), and exit 128+N (SIGTERM: 0).
  closed-stdout           lockstep, stdout a pipe whose reader is gone: the first write raises SIGPIPE, which
                          ends the run like the signals above (mode-off on the bus, stats, exit 141), not a
                          silent death by SIGPIPE.
  fingerprint             lockstep, ConfigFingerprint (0x382, no E2E): a third node floods spoofed fingerprints
                          (200/s): the emulator warns of nothing, keeps the firmware's as the last seen one and
                          counts the spoofs; --driver-profile vesc on both sides: no warning; the cia402
                          emulator warns once when the firmware runs another configuration.
  realtime-missed-replay  real time, recorded by wmr-record from before the start; the firmware stopped (SIGSTOP)
                          for 0.15 s and 0.07 s: its stats count the missed cycles, and wmr-replay --through-firmware
                          --mode realtime reproduces the recording frame for frame; the same log cut to begin at
                          a later cycle is reported NOT REPRODUCIBLE (the state before it is not in the log), not
                          as a divergence.
"""
import argparse
import csv
import json
import math
import os
import shutil
import signal
import socket
import struct
import subprocess
import sys
import threading
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import hil_check  # noqa: E402  (setup_netns, Bins, read_csv)
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "support"))
import json_strict  # noqa: E402

GROUP, PORT = "239.74.163.2", 43113
CYCLES = [100000]  # lockstep-firmware-stop's run length (--cycles)
BUS = "udp:%s" % GROUP
DT = 0.02
WATCHDOG_S = 0.1
L_M = 0.15


def fail(msg):
    print("FAIL: " + msg)
    sys.exit(1)


class Procs:
    """Starts processes; kills whatever is left at the end (only the ones it started)."""

    def __init__(self):
        self.started = []

    def start(self, cmd, **kw):
        print("+ " + " ".join(cmd))
        p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)
        self.started.append(p)
        return p

    def cleanup(self):
        for p in self.started:
            if p.poll() is None:
                try:
                    p.send_signal(signal.SIGCONT)
                except ProcessLookupError:
                    pass
                p.kill()
                p.wait()


def wait_progress(p, paths, what):
    """Waits for p to exit, bounded by progress (any of `paths` growing: hil_check.wait_progress)."""
    return hil_check.wait_progress(p, paths, what)


def wait(p, timeout, what):
    try:
        out, err = p.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        p.kill()
        out, err = p.communicate()
        fail("%s did not finish within %.0f s (hang)\nstdout: %s\nstderr: %s" % (what, timeout, out, err))
    return p.returncode, out, err


def wait_rows(path, n, timeout=30.0):
    """Waits until the firmware's CSV log (flushed every second) has n data rows."""
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        if os.path.exists(path):
            with open(path) as f:
                if sum(1 for _ in f) > n:
                    return
        time.sleep(0.05)
    fail("the firmware log never reached %d rows" % n)


def unpack(buf):
    """The msgpack subset of our UDP wire format (hal/can/udp_wire.hpp): one map -> dict."""
    pos = 0

    def val():
        nonlocal pos
        c = buf[pos]
        pos += 1
        if c <= 0x7F:
            return c
        if 0x80 <= c <= 0x8F:
            return {val(): val() for _ in range(c & 0x0F)}
        if 0xA0 <= c <= 0xBF:
            n = c & 0x1F
            pos += n
            return buf[pos - n:pos].decode()
        simple = {0xC0: None, 0xC2: False, 0xC3: True}
        if c in simple:
            return simple[c]
        if c == 0xC4:
            n = buf[pos]
            pos += 1 + n
            return bytes(buf[pos - n:pos])
        sizes = {0xCB: (8, ">d"), 0xCC: (1, ">B"), 0xCD: (2, ">H"), 0xCE: (4, ">I"), 0xCF: (8, ">Q")}
        if c in sizes:
            n, fmt = sizes[c]
            pos += n
            return struct.unpack(fmt, buf[pos - n:pos])[0]
        raise ValueError("unsupported msgpack byte 0x%02x" % c)
    return val()


class BusListener:
    """Records every frame on the UDP bus from a socket joined to the group BEFORE anything is started
    (python-can's udp_multicast way: bind the port with SO_REUSEADDR, join the group on lo)."""

    def __init__(self):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 8 << 20)
        self.sock.bind(("", PORT))
        mreq = socket.inet_aton(GROUP) + socket.inet_aton("127.0.0.1")
        self.sock.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP, mreq)
        self.sock.settimeout(0.05)
        self.frames = []
        self.stop_ev = threading.Event()
        self.th = threading.Thread(target=self.run, daemon=True)  # a failed check must not hang on it
        self.th.start()

    def run(self):
        while not self.stop_ev.is_set():
            try:
                data = self.sock.recv(4096)
            except socket.timeout:
                continue
            m = unpack(data)
            self.frames.append((time.time(), m["arbitration_id"], m["data"]))

    def stop(self):
        time.sleep(0.2)  # the last datagrams
        self.stop_ev.set()
        self.th.join()
        self.sock.close()
        return self.frames


def start_record(procs, bins, work):
    return BusListener(), None


def stop_record(rec, _path):
    return rec.stop()


def motor_command(data):
    """MotorCommand (0x201/0x202): voltage int16 1 mV at bit 0, counter byte 2, mode byte 3 (wmr.dbc)."""
    volt = struct.unpack_from("<h", data, 0)[0] * 1e-3
    return volt, data[2], data[3]


def check_final_off(frames, what):
    """The firmware's last MotorCommand frames are mode off, 0 V, for both drivers, after its last Sync."""
    cmds = [(i, f) for i, f in enumerate(frames) if f[1] in (0x201, 0x202)]
    syncs = [i for i, f in enumerate(frames) if f[1] == 0x080]
    if len(cmds) < 2:
        fail("%s: fewer than 2 MotorCommands recorded" % what)
    last = {}
    for i, f in cmds:
        last[f[1]] = (i, f)
    for ident in (0x201, 0x202):
        if ident not in last:
            fail("%s: no MotorCommand 0x%x recorded" % (what, ident))
        i, f = last[ident]
        volt, _, mode = motor_command(f[2])
        if mode != 0 or volt != 0.0:
            fail("%s: last MotorCommand 0x%x is mode %d, %.3f V (expected mode off, 0 V)" % (what, ident, mode, volt))
        if syncs and i < syncs[-1]:
            fail("%s: the last MotorCommand 0x%x came before the last Sync" % (what, ident))
    print("%s: the firmware's last MotorCommands (R, L) on the bus are mode off, 0 V" % what)


def read_json(path):
    with open(path) as f:
        return json.load(f)


def emu_cmd(bins, work, mode, tf, extra=()):
    return [bins.emu, "--bus", BUS, "--mode", mode, "--scenario", "fig3", "--tf", str(tf), "--initial-pose",
            "3.5,7.5,0.46", "--log", os.path.join(work, "plant.csv"), "--idle-timeout", "3"] + list(extra)


def fw_cmd(bins, work, mode, tf, extra=()):
    return [bins.fw, "--bus", BUS, "--mode", mode, "--scenario", "fig3", "--tf", str(tf), "--log",
            os.path.join(work, "firmware.csv"), "--stats", os.path.join(work, "stats.json")] + list(extra)


# ---- lockstep: the emulator lost -------------------------------------------------------------------------

def lockstep_emulator_lost(bins, work, procs, sig):
    rec, bus_log = start_record(procs, bins, work)
    emu = procs.start(emu_cmd(bins, work, "lockstep", 600))
    fw = procs.start(fw_cmd(bins, work, "lockstep", 600, ["--lockstep-timeout-ms", "200",
                                                          "--max-lockstep-timeouts", "3"]))
    wait_rows(os.path.join(work, "firmware.csv"), 100)
    t_sig = time.monotonic()
    emu.send_signal(sig)
    rc, out, err = wait(fw, 30, "wmr-firmware")
    dt = time.monotonic() - t_sig
    print(out.strip())
    print(err.strip())
    if rc != 3:
        fail("wmr-firmware exited %d, expected 3 (plant lost)" % rc)
    if "plant lost" not in err:
        fail("no clear 'plant lost' message on stderr")
    st = read_json(os.path.join(work, "stats.json"))
    if st["result"] != "plant_lost" or st["lockstep_timeouts_max_run"] != 3 or st["final_off_sent"] != 2:
        fail("stats: result %s, timeouts in a row %s, final_off_sent %s" % (
            st["result"], st["lockstep_timeouts_max_run"], st["final_off_sent"]))
    rows = hil_check.read_csv(os.path.join(work, "firmware.csv"))
    tail = rows[-3:]
    if not all(int(r["mode"]) == 0 and int(r["reason"]) == 12 for r in tail):
        fail("the timed-out cycles did not command mode off with reason 12: %s" %
             [(r["k"], r["mode"], r["reason"]) for r in tail])
    if not all(int(r["mode"]) == 1 for r in rows[-10:-3]):
        fail("not driving before the emulator was lost")
    check_final_off(stop_record(rec, bus_log), "lockstep emulator %s" % signal.Signals(sig).name)
    print("firmware exited 3 %.2f s after the signal (3 timeouts of 0.2 s)" % dt)
    if sig == signal.SIGKILL:
        # The emulator's log is buffered (flushed every second of plant time): the killed one left whole rows,
        # up to at least its flush at t >= 1 s (the firmware had run >= 100 cycles, 2 s).
        with open(os.path.join(work, "plant.csv")) as f:
            text = f.read()
        if not text.endswith("\n"):
            fail("the killed emulator's log ends in a cut row")
        last = text.splitlines()[-1].split(",")
        if len(last) != 21 or float(last[1]) < 1.0:
            fail("the killed emulator's log ends at %s (expected a flush at >= 1 s of plant time)" % last[:2])
        print("killed emulator's log: %d whole rows, the last at t = %s s" % (text.count("\n") - 1, last[1]))
    if sig == signal.SIGSTOP:
        emu.send_signal(signal.SIGCONT)
        rc, _, err = wait(emu, 30, "wmr-emulator after SIGCONT")
        print("emulator after SIGCONT: exit %d (%s)" % (rc, err.strip().splitlines()[-1] if err.strip() else ""))
    print("OK")


def case_lockstep_emulator_kill(bins, work, procs):
    lockstep_emulator_lost(bins, work, procs, signal.SIGKILL)


def case_lockstep_emulator_stop(bins, work, procs):
    lockstep_emulator_lost(bins, work, procs, signal.SIGSTOP)


# ---- SIGINT --------------------------------------------------------------------------------------------

def case_lockstep_sigint(bins, work, procs):
    rec, bus_log = start_record(procs, bins, work)
    emu = procs.start(emu_cmd(bins, work, "lockstep", 600))
    fw = procs.start(fw_cmd(bins, work, "lockstep", 600))
    wait_rows(os.path.join(work, "firmware.csv"), 100)
    fw.send_signal(signal.SIGINT)
    rc, out, err = wait(fw, 20, "wmr-firmware")
    print(out.strip())
    if rc != 0:
        fail("wmr-firmware exited %d after SIGINT, expected 0\n%s" % (rc, err))
    if "final mode-off 0 V to both drivers: sent" not in out:
        fail("the summary does not report the final mode-off")
    check_final_off(stop_record(rec, bus_log), "lockstep SIGINT")
    rc, _, _ = wait(emu, 30, "wmr-emulator")  # gives up on its own (no Sync): no hang
    print("emulator exit %d after the firmware left" % rc)
    print("OK")


def plant_rows(work):
    return hil_check.read_csv(os.path.join(work, "plant.csv"))


def applied_zero(r):
    return float(r["u_as1_V"]) == 0.0 and float(r["u_as2_V"]) == 0.0


def case_realtime_sigint(bins, work, procs):
    rec, bus_log = start_record(procs, bins, work)
    emu = procs.start(emu_cmd(bins, work, "realtime", 5))
    fw = procs.start(fw_cmd(bins, work, "realtime", 600))
    time.sleep(2.0)
    fw.send_signal(signal.SIGINT)
    rc, out, err = wait(fw, 20, "wmr-firmware")
    print(out.strip())
    if rc != 0:
        fail("wmr-firmware exited %d after SIGINT, expected 0\n%s" % (rc, err))
    if "final mode-off 0 V to both drivers: sent" not in out:
        fail("the summary does not report the final mode-off")
    rc, _, err = wait(emu, 30, "wmr-emulator")
    if rc != 0:
        fail("wmr-emulator exited %d\n%s" % (rc, err))
    check_final_off(stop_record(rec, bus_log), "real-time SIGINT")
    rows = plant_rows(work)
    driving = [i for i, r in enumerate(rows) if not applied_zero(r)]
    if not driving:
        fail("the drivers never applied a voltage")
    last = driving[-1]
    after = rows[last + 1:]
    if not after:
        fail("no plant rows after the firmware stopped")
    # The drivers' last command is the firmware's 0 V (a watchdog stop would keep the old command).
    end = rows[-1]
    if float(end["u_cmd1_V"]) != 0.0 or float(end["u_cmd2_V"]) != 0.0:
        fail("the drivers' last command is %s / %s V, not the final 0 V" % (end["u_cmd1_V"], end["u_cmd2_V"]))
    if not all(applied_zero(r) for r in after):
        fail("voltage applied again after the final mode-off")
    print("drivers at 0 V from t = %s s on by the final mode-off command (last command 0 V, not the watchdog)" %
          after[0]["t_s"])
    print("OK")


# ---- the firmware lost in real time --------------------------------------------------------------------

def last_command_change(rows, t_from, t_to):
    """The emulator time of the last row in [t_from, t_to] whose driver command differs from the previous
    row's: while the firmware drives (fig3 tracking) the command changes every cycle; once nobody sends,
    it stays constant (the drivers keep the last command; their watchdog zeroes what they apply)."""
    t_last, prev = None, None
    for r in rows:
        t = float(r["t_s"])
        cmd = (r["u_cmd1_V"], r["u_cmd2_V"])
        if t_from <= t <= t_to and cmd != prev:
            t_last = t
        prev = cmd
    return t_last


def watchdog_check(rows, t_last, t_end, what):
    """After the last command at t_last, the drivers apply 0 V within the 100 ms watchdog + two status
    periods (the row grid) and keep 0 V until t_end."""
    late = [r for r in rows if t_last + WATCHDOG_S + 2 * DT < float(r["t_s"]) <= t_end and not applied_zero(r)]
    if late:
        fail("%s: voltage still applied at t = %s s, last command at %.2f s" % (what, late[0]["t_s"], t_last))
    zero = next((float(r["t_s"]) for r in rows if float(r["t_s"]) > t_last and applied_zero(r)), None)
    if zero is None or zero > t_end:
        fail("%s: the drivers never stopped" % what)
    print("%s: last command at t = %.2f s, 0 V applied from t = %.2f s (%.0f ms later)" % (
        what, t_last, zero, (zero - t_last) * 1e3))


def case_realtime_firmware_kill(bins, work, procs):
    emu = procs.start(emu_cmd(bins, work, "realtime", 5))
    fw = procs.start(fw_cmd(bins, work, "realtime", 600))
    time.sleep(2.0)
    fw.kill()
    fw.wait()
    rc, _, err = wait(emu, 30, "wmr-emulator")
    if rc != 0:
        fail("wmr-emulator exited %d\n%s" % (rc, err))
    rows = plant_rows(work)
    t_end = float(rows[-1]["t_s"])
    t_last = last_command_change(rows, 0.5, t_end)
    if t_last is None or t_last > t_end - 1.0:
        fail("firmware kill -9: no command stop seen (last change at %s s of %.2f s)" % (t_last, t_end))
    watchdog_check(rows, t_last, t_end, "firmware kill -9")
    # The CSV log was flushed at least once per second: the killed firmware left complete lines.
    fwlog = os.path.join(work, "firmware.csv")
    with open(fwlog) as f:
        text = f.read()
    if not text.endswith("\n"):
        fail("the killed firmware's log ends in a cut line")
    last = text.splitlines()[-1].split(",")
    # Killed ~2 s in: at least the flush at >= 1 s of cycle time is on disk (rows may skip k: overruns).
    if len(last) < 30 or float(last[1]) < 1.0:
        fail("the killed firmware's log ends at %s (expected a flush at >= 1 s of cycle time)" % last[:2])
    print("killed firmware's log: %d complete lines, the last at t = %s s" % (text.count("\n") - 1, last[1]))
    print("OK")


def case_realtime_firmware_stop(bins, work, procs):
    emu = procs.start(emu_cmd(bins, work, "realtime", 6))
    fw = procs.start(fw_cmd(bins, work, "realtime", 5))
    time.sleep(2.0)
    fw.send_signal(signal.SIGSTOP)
    time.sleep(1.0)
    fw.send_signal(signal.SIGCONT)
    rc, out, err = wait(fw, 30, "wmr-firmware")
    print(out.strip())
    if rc != 0:
        fail("wmr-firmware exited %d after SIGSTOP/SIGCONT\n%s" % (rc, err))
    rc, _, err = wait(emu, 30, "wmr-emulator")
    if rc != 0:
        fail("wmr-emulator exited %d\n%s" % (rc, err))
    rows = plant_rows(work)
    # The stop window in emulator time: the longest run of rows with a constant command before the
    # firmware's own end (tf 5 s; the emulator runs on to 6 s).
    best, cur, start = (0, 0.0), 0, 0.0
    prev = None
    for r in rows:
        if float(r["t_s"]) > 4.5:
            break
        cmd = (r["u_cmd1_V"], r["u_cmd2_V"])
        if cmd == prev:
            cur += 1
        else:
            cur, start = 0, float(r["t_s"])
        best = max(best, (cur, start))
        prev = cmd
    n_const, t_start = best
    if n_const < 30:
        fail("no stop window seen in the plant log (longest constant command: %d rows)" % n_const)
    watchdog_check(rows, t_start, t_start + n_const * DT, "firmware SIGSTOP")
    fwrows = hil_check.read_csv(os.path.join(work, "firmware.csv"))
    bad = [r["k"] for r in fwrows if int(r["mode"]) == 1 and int(r["pose_age"]) >= 3]
    if bad:
        fail("drove on poses 3+ cycles old at k %s" % bad[:5])
    st = read_json(os.path.join(work, "stats.json"))
    print("after SIGCONT: missed cycles %d, final mode-off sent %d" % (st["missed_cycles"], st["final_off_sent"]))
    if st["final_off_sent"] != 2:
        fail("final mode-off not sent")
    print("OK")


# ---- the emulator lost in real time, the firmware lost in lockstep ---------------------------------------

def realtime_emulator_lost(bins, work, procs, sig):
    emu = procs.start(emu_cmd(bins, work, "realtime", 600))
    fw = procs.start(fw_cmd(bins, work, "realtime", 5))
    time.sleep(2.0)
    emu.send_signal(sig)
    if sig == signal.SIGSTOP:
        time.sleep(1.0)
        emu.send_signal(signal.SIGCONT)
    rc, out, err = wait(fw, 30, "wmr-firmware")
    print(out.strip())
    if rc != 0:
        fail("wmr-firmware exited %d, expected 0 (a lost plant in real time is a fault, not an exit)\n%s" % (rc, err))
    rows = hil_check.read_csv(os.path.join(work, "firmware.csv"))
    # The gap: the longest run of cycles without a fresh pose after 1 s.
    best, cur, first = (0, 0), 0, 0
    for r in rows:
        if float(r["t_s"]) < 1.0:
            continue
        if int(r["pose_fresh"]) == 0:
            if cur == 0:
                first = int(r["k"])
            cur += 1
            best = max(best, (cur, first))
        else:
            cur = 0
    length, k_first = best
    if length < 20:
        fail("no loss of the plant seen in the firmware's log (longest gap %d cycles)" % length)
    by_k = {int(r["k"]): r for r in rows}
    k_last_fresh = k_first - 1
    late = [k for k in range(k_last_fresh + 3, k_first + length) if k in by_k and int(by_k[k]["mode"]) != 0]
    if late:
        fail("drove at k %s, 3+ cycles after the last data from the plant (k %d)" % (late[:5], k_last_fresh))
    reasons = {int(by_k[k]["reason"]) for k in range(k_last_fresh + 3, k_first + length) if k in by_k}
    print("plant lost after k %d: mode off from k %d on (reasons %s), %d cycles without data" % (
        k_last_fresh, k_last_fresh + 3, sorted(reasons), length))
    if 0 in reasons:
        fail("a cycle without plant data reported no fault reason")
    st = read_json(os.path.join(work, "stats.json"))
    if st["final_off_sent"] != 2:
        fail("final mode-off not sent")
    if sig == signal.SIGSTOP:
        after = [r for r in rows if int(r["k"]) >= k_first + length]
        if not any(int(r["mode"]) == 1 for r in after):
            fail("not driving again after SIGCONT")
        print("driving again after SIGCONT")
    print("OK")


def case_realtime_emulator_kill(bins, work, procs):
    realtime_emulator_lost(bins, work, procs, signal.SIGKILL)


def case_realtime_emulator_stop(bins, work, procs):
    realtime_emulator_lost(bins, work, procs, signal.SIGSTOP)


def case_lockstep_firmware_stop(bins, work, procs):
    # 100,000 cycles (--cycles): ~3 s of lockstep idle, long enough for the three stops after the first 100 rows.
    tf, opts = CYCLES[0] * DT, ["--lockstep-timeout-ms", "200", "--max-lockstep-timeouts", "3"]
    ref = os.path.join(work, "undisturbed")
    os.makedirs(ref, exist_ok=True)
    # Bounded by progress (the logs growing), not by a wall time: with 3 CPU hogs a fixed 60 s did 14,780
    # of the 100,000 cycles and reported a hang.
    ref_logs = [os.path.join(ref, "firmware.csv"), os.path.join(ref, "plant.csv")]
    emu = procs.start(emu_cmd(bins, ref, "lockstep", tf))
    rc, _, err = wait_progress(procs.start(fw_cmd(bins, ref, "lockstep", tf, opts)), ref_logs,
                               "wmr-firmware (undisturbed)")
    if rc != 0 or wait_progress(emu, ref_logs[1:], "wmr-emulator (undisturbed)")[0] != 0:
        fail("the undisturbed run failed: %s" % err)
    emu = procs.start(emu_cmd(bins, work, "lockstep", tf))
    fw = procs.start(fw_cmd(bins, work, "lockstep", tf, opts))
    wait_rows(os.path.join(work, "firmware.csv"), 100)
    for _ in range(3):  # 3 stops: the firmware is in its answer wait most of the time
        if fw.poll() is not None:
            fail("the run ended before all stops (too short for this machine?)")
        fw.send_signal(signal.SIGSTOP)
        time.sleep(0.6)
        fw.send_signal(signal.SIGCONT)
        time.sleep(0.2)
    logs = [os.path.join(work, "firmware.csv"), os.path.join(work, "plant.csv")]
    rc, out, err = wait_progress(fw, logs, "wmr-firmware")
    print(out.strip().splitlines()[-1] if out.strip() else "")
    if rc != 0:
        fail("wmr-firmware exited %d after the stops, expected 0\n%s" % (rc, err))
    if wait_progress(emu, logs[1:], "wmr-emulator")[0] != 0:
        fail("the emulator failed")
    st = read_json(os.path.join(work, "stats.json"))
    if st["lockstep_timeouts"] != 0 or st["cycles_run"] != CYCLES[0]:
        fail("stats: %d lockstep timeouts (the answers were queued), %d cycles" % (st["lockstep_timeouts"], st["cycles_run"]))
    a = [r for r in hil_check.merge(bins, work)]
    b = [r for r in hil_check.merge(bins, ref)]
    if a != b:
        first = next(i for i, (x, y) in enumerate(zip(a, b)) if x != y) if len(a) == len(b) else min(len(a), len(b))
        fail("the merged log differs from the undisturbed run's from row %d" % first)
    print("3 stops of 0.6 s: no lockstep timeout, merged log (%d rows) equal to the undisturbed run's" % len(a))
    print("OK")


def case_lockstep_firmware_kill(bins, work, procs):
    emu = procs.start(emu_cmd(bins, work, "lockstep", 600))
    fw = procs.start(fw_cmd(bins, work, "lockstep", 600))
    wait_rows(os.path.join(work, "firmware.csv"), 100)
    fw.kill()
    fw.wait()
    t0 = time.monotonic()
    rc, _, err = wait(emu, 30, "wmr-emulator")  # --idle-timeout 3: gives up, never hangs
    print("emulator: exit %d after %.1f s: %s" % (rc, time.monotonic() - t0, err.strip().splitlines()[-1]))
    if rc != 1 or "no Sync" not in err:
        fail("the emulator did not give up cleanly (exit %d)" % rc)
    print("OK")


# ---- flood ---------------------------------------------------------------------------------------------

def msgpack_frame(ident, data):
    """One datagram in python-can's udp_multicast format (hal/can/udp_wire.hpp)."""
    def s(t):
        return bytes([0xA0 | len(t)]) + t.encode()

    def b(v):
        return b"\xc3" if v else b"\xc2"

    def u(v):
        return bytes([v]) if v < 128 else b"\xcd" + struct.pack(">H", v)
    return (b"\x8b" + s("timestamp") + b"\xcb" + struct.pack(">d", time.time()) + s("arbitration_id") + u(ident) +
            s("is_extended_id") + b(False) + s("is_remote_frame") + b(False) + s("is_error_frame") + b(False) +
            s("channel") + b"\xc0" + s("dlc") + u(len(data)) + s("data") + b"\xc4" + bytes([len(data)]) + data +
            s("is_fd") + b(False) + s("bitrate_switch") + b(False) + s("error_state_indicator") + b(False))


def flood(stop, rate_hz, counter):
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 1)
    dgram = msgpack_frame(0x701, bytes([5]))  # Heartbeat driver R, operational: an accepted id
    t0 = time.monotonic()
    n = 0
    while not stop.is_set():
        due = int((time.monotonic() - t0) * rate_hz)
        while n < due:
            sock.sendto(dgram, (GROUP, PORT))
            n += 1
        time.sleep(0.001)
    counter.append(n / (time.monotonic() - t0))


def case_realtime_flood(bins, work, procs):
    """Real time (the issue's case: a 128-frame drain cap carried a backlog over and the firmware drove on
    poses 400 ms old). The flood runs beside the normal traffic; the firmware drains the bus completely
    each cycle, keeps the newest 128 frames and judges the pose by its receive timestamp."""
    stop = threading.Event()
    rate = []
    th = threading.Thread(target=flood, args=(stop, 10000, rate))
    th.start()
    try:
        time.sleep(0.2)
        emu = procs.start(emu_cmd(bins, work, "realtime", 6))
        fw = procs.start(fw_cmd(bins, work, "realtime", 5))
        rc, out, err = wait(fw, 60, "wmr-firmware")
        print(out.strip())
        erc, _, eerr = wait(emu, 60, "wmr-emulator")
    finally:
        stop.set()
        th.join()
    print("flood: %.0f frames/s" % rate[0])
    if rc != 0 or erc != 0:
        fail("exit codes firmware %d, emulator %d\n%s\n%s" % (rc, erc, err, eerr))
    st = read_json(os.path.join(work, "stats.json"))
    print("stats: frames_in %d, rx_buffer_full %d cycles, rx_dropped_oldest %d, rx_drain_limit %d, missed %d" % (
        st["frames_in"], st.get("rx_buffer_full", -1), st.get("rx_dropped_oldest", 0), st.get("rx_drain_limit", 0), st["missed_cycles"]))
    if st["frames_in"] + st.get("rx_dropped_oldest", 0) < 10000:
        fail("the flood did not reach the firmware (frames_in %d)" % st["frames_in"])
    if st.get("rx_drain_limit", 0) != 0:
        fail("the drain hit its bound %d times at 10k frames/s" % st.get("rx_drain_limit", 0))
    # The truth: which emulator publication (emulator time t_j) the firmware's measurement came from.
    plant = [r for r in plant_rows(work) if int(r["pose_sent"]) == 1]
    pubs = []
    for p in plant:
        x0, y0, phi = float(p["x0_m"]), float(p["y0_m"]), float(p["phi_rad"])
        pubs.append((float(p["t_s"]), x0 + L_M * math.cos(phi), y0 + L_M * math.sin(phi)))
    fw_rows = hil_check.read_csv(os.path.join(work, "firmware.csv"))
    drove, ages = 0, []
    for r in fw_rows:
        if int(r["mode"]) != 1:
            continue
        drove += 1
        if int(r["pose_age"]) >= 3:
            fail("k %s: drove with pose_age %s" % (r["k"], r["pose_age"]))
        y1, y2 = float(r["y1_m"]), float(r["y2_m"])
        t_j, d = min(((t, math.hypot(y1 - a, y2 - b)) for t, a, b in pubs), key=lambda x: x[1])
        if d > 5e-3:  # publications are ~10-20 mm apart at fig3 speeds; the log row is sampled near the send
            fail("k %s: the firmware's pose matches no publication (%.4f m off)" % (r["k"], d))
        ages.append(float(r["t_s"]) - t_j)
    # The truth compares two processes' time bases (both start at the first Sync), which a stalled process
    # skews: an emulator that catches up after a stall publishes poses of past simulated times that really
    # are fresh on the wire (and the receive timestamp says so). So the bound is statistical: the median
    # and 90 % of the driven cycles under 3 cycles + 100 ms. Before the fix the firmware drove on poses a
    # median 310 ms (90 %: 390 ms, max 710 ms) old in this case.
    if not ages:
        fail("never drove")
    ages.sort()
    med, p90 = ages[len(ages) // 2], ages[int(0.9 * (len(ages) - 1))]
    print("drove in %d of %d cycles; pose published before its cycle: median %.0f ms, 90%% %.0f ms, max %.0f ms"
          % (drove, len(fw_rows), med * 1e3, p90 * 1e3, ages[-1] * 1e3))
    if med >= 3 * DT + 0.1 or p90 >= 3 * DT + 0.1:
        fail("drove on old poses: median %.0f ms, 90%% %.0f ms" % (med * 1e3, p90 * 1e3))
    if drove < 0.5 * len(fw_rows):
        fail("the flood stopped the run (drove in %d of %d cycles)" % (drove, len(fw_rows)))
    print("OK")


# ---- every signal, a closed stdout ----------------------------------------------------------------------

def signal_run(bins, work, procs, sig, expected_rc, stdout_fd=None):
    """One lockstep pair; `sig` to the firmware after >= 100 logged cycles (None: stdout_fd is a pipe whose
    reader is gone). Checks the bus, the stats file and the exit status."""
    os.makedirs(work, exist_ok=True)
    rec = BusListener()
    emu = procs.start(emu_cmd(bins, work, "lockstep", 600))
    cmd = fw_cmd(bins, work, "lockstep", 600)
    if stdout_fd is None:
        fw = procs.start(cmd)
        wait_rows(os.path.join(work, "firmware.csv"), 100)
        fw.send_signal(sig)
        rc, out, err = wait(fw, 30, "wmr-firmware")
    else:
        print("+ " + " ".join(cmd) + "  (stdout: a pipe without a reader)")
        fw = subprocess.Popen(cmd, stdout=stdout_fd, stderr=subprocess.PIPE, text=True)
        procs.started.append(fw)
        os.close(stdout_fd)
        rc, out, err = wait(fw, 30, "wmr-firmware")
    name = signal.Signals(sig).name
    print("%s: exit %d; stderr: %s" % (name, rc, err.strip().splitlines()[-1] if err.strip() else ""))
    if rc != expected_rc:
        fail("%s: wmr-firmware exited %d, expected %d\n%s" % (name, rc, expected_rc, err))
    st = json_strict.load(os.path.join(work, "stats.json"))
    if st["signal"] != sig or st["final_off_sent"] != 2 or st["final_off_failed"] != 0 or st["result"] != "stopped":
        fail("%s: stats signal %s, final_off_sent %s, final_off_failed %s, result %s" % (
            name, st["signal"], st["final_off_sent"], st["final_off_failed"], st["result"]))
    if sig != signal.SIGTERM and ("ended by signal %d" % sig) not in err:
        fail("%s: no 'ended by signal' line on stderr" % name)
    check_final_off(rec.stop(), name)
    emu.kill()  # its giving up without Sync is lockstep-firmware-kill's case
    emu.wait()
    return st


def case_lockstep_signals(bins, work, procs):
    sigs = [signal.SIGHUP, signal.SIGQUIT, signal.SIGUSR1, signal.SIGUSR2, signal.SIGALRM, signal.SIGXCPU,
            signal.SIGPIPE, signal.SIGTERM]
    for sig in sigs:
        st = signal_run(bins, os.path.join(work, signal.Signals(sig).name), procs, sig,
                        0 if sig == signal.SIGTERM else 128 + sig)
        print("%s: %d cycles, then mode-off on the bus, stats parsed" % (signal.Signals(sig).name, st["cycles_run"]))
    print("OK")


def case_closed_stdout(bins, work, procs):
    r, w = os.pipe()
    os.close(r)
    signal_run(bins, work, procs, signal.SIGPIPE, 128 + signal.SIGPIPE, stdout_fd=w)
    print("OK")



# ---- ConfigFingerprint: spoofs, driver profiles -----------------------------------------------------------

def spoof_fingerprints(stop, crc, counter):
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 1)
    dgram = msgpack_frame(0x382, struct.pack("<IH", crc, 50))
    n = 0
    while not stop.is_set():
        sock.sendto(dgram, (GROUP, PORT))
        n += 1
        time.sleep(0.005)
    counter.append(n)


def fingerprint_pair(bins, work, procs, cycles, emu_extra=(), fw_extra=()):
    os.makedirs(work, exist_ok=True)
    stats = os.path.join(work, "emulator_stats.json")
    tf = cycles * DT
    emu = procs.start(emu_cmd(bins, work, "lockstep", tf, ["--stats", stats] + list(emu_extra)))
    fw = procs.start(fw_cmd(bins, work, "lockstep", tf, fw_extra))
    logs = [os.path.join(work, "firmware.csv"), os.path.join(work, "plant.csv")]
    rc, out, err = wait_progress(fw, logs, "wmr-firmware")
    erc, eout, eerr = wait_progress(emu, logs[1:], "wmr-emulator")
    if rc != 0 or erc != 0:
        fail("exit codes firmware %d, emulator %d\n%s\n%s" % (rc, erc, err, eerr))
    return json_strict.load(os.path.join(work, "stats.json")), json_strict.load(stats), eout + eerr


def case_fingerprint(bins, work, procs):
    # 600 cycles: the firmware's slots are its cycles 0, 250 and 500.
    stop, sent = threading.Event(), []
    th = threading.Thread(target=spoof_fingerprints, args=(stop, 0xDEADBEEF, sent))
    th.start()
    try:
        st, es, emu_out = fingerprint_pair(bins, os.path.join(work, "spoof"), procs, 600)
    finally:
        stop.set()
        th.join()
    genuine = st["config_fingerprint"]
    print("spoofer sent %d frames; emulator: %d slots, %d mismatches, %d unexpected, last %s (firmware %s)" % (
        sent[0], es["config_fingerprints"], es["config_fingerprint_mismatches"], es["config_fingerprint_unexpected"],
        es["last_config_fingerprint"], genuine))
    if "not the same robot configuration" in emu_out:
        fail("a spoofed fingerprint raised the emulator's warning:\n" + emu_out)
    if es["config_fingerprint_mismatches"] != 0 or es["config_fingerprints"] != 3:
        fail("spoofs: %d mismatches of %d slots (expected 0 of 3)" % (es["config_fingerprint_mismatches"],
                                                                     es["config_fingerprints"]))
    if es["last_config_fingerprint"] != genuine:
        fail("the last seen fingerprint is %s, not the firmware's %s" % (es["last_config_fingerprint"], genuine))
    if es["config_fingerprint_unexpected"] < sent[0] // 4:
        fail("only %d of %d spoofs counted" % (es["config_fingerprint_unexpected"], sent[0]))
    # The driver profile given as a flag on both sides: one configuration, no false warning.
    st, es, emu_out = fingerprint_pair(bins, os.path.join(work, "vesc"), procs, 300, ["--driver-profile", "vesc"],
                                       ["--driver-profile", "vesc"])
    if "not the same robot configuration" in emu_out or es["config_fingerprint_mismatches"] != 0:
        fail("--driver-profile vesc on both sides: a fingerprint warning\n" + emu_out)
    if es["last_config_fingerprint"] != st["config_fingerprint"]:
        fail("vesc: the emulator saw %s, the firmware sent %s" % (es["last_config_fingerprint"], st["config_fingerprint"]))
    print("vesc: fingerprint %s on both sides, no warning" % st["config_fingerprint"])
    # The cia402 emulator checks too: the firmware with another gain is warned about, once.
    st, es, emu_out = fingerprint_pair(bins, os.path.join(work, "cia402"), procs, 300, ["--driver-profile", "cia402"],
                                       ["--driver-profile", "cia402", "--set", "sofbc_nu=0.5"])
    warnings = [l for l in emu_out.splitlines() if "not the same robot configuration" in l]
    if len(warnings) != 1 or es["config_fingerprint_mismatches"] != es["config_fingerprints"] or \
            es["config_fingerprints"] < 1 or es["last_config_fingerprint"] != st["config_fingerprint"]:
        fail("cia402 with another configuration: warnings %r, stats %s" % (warnings, es))
    print("cia402: " + warnings[0])
    print("OK")



# ---- a real-time recording with missed cycles, replayed through the firmware ------------------------------

def case_realtime_missed_replay(bins, work, procs):
    record = os.path.join(bins.bin_dir, "tools", "record", "wmr-record")
    replay = os.path.join(bins.bin_dir, "tools", "replay", "wmr-replay")
    log = os.path.join(work, "rec.log")
    rec = procs.start([record, "--bus", BUS, "--candump", log, "--quiet"])
    time.sleep(0.5)  # the recorder is up before the firmware's first frame
    emu = procs.start(emu_cmd(bins, work, "realtime", 6))
    fw = procs.start(fw_cmd(bins, work, "realtime", 4))
    wait_rows(os.path.join(work, "firmware.csv"), 50)
    for pause_s in (0.15, 0.07):  # 7-8 and 3-4 periods at 50 Hz: missed cycles
        fw.send_signal(signal.SIGSTOP)
        time.sleep(pause_s)
        fw.send_signal(signal.SIGCONT)
        time.sleep(0.5)
    rc, out, err = wait(fw, 60, "wmr-firmware")
    if rc != 0:
        fail("wmr-firmware exited %d\n%s" % (rc, err))
    wait(emu, 60, "wmr-emulator")
    time.sleep(0.3)
    rec.send_signal(signal.SIGINT)
    wait(rec, 30, "wmr-record")
    st = json_strict.load(os.path.join(work, "stats.json"))
    if st["missed_cycles"] < 2:
        fail("only %d missed cycles: the stops did not make the loop miss any" % st["missed_cycles"])
    r = subprocess.run([replay, "--through-firmware", log, "--scenario", "fig3", "--mode", "realtime"],
                       capture_output=True, text=True, timeout=300)
    print(r.stdout.strip())
    if r.returncode != 0 or not r.stdout.startswith("identical:"):
        fail("the real-time recording with %d missed cycles did not replay: exit %d\n%s%s" % (
            st["missed_cycles"], r.returncode, r.stdout, r.stderr))
    print("missed cycles %d (firmware stats); the replay through the firmware is identical" % st["missed_cycles"])
    # The same log from a later cycle on: not reproducible, and said so.
    with open(log) as f:
        lines = f.readlines()
    starts = [i for i, l in enumerate(lines) if " 080#" in l]
    cut = os.path.join(work, "from_later.log")
    with open(cut, "w") as f:
        f.writelines(lines[starts[60]:])
    r = subprocess.run([replay, "--through-firmware", cut, "--scenario", "fig3", "--mode", "realtime"],
                       capture_output=True, text=True, timeout=300)
    print(r.stdout.strip())
    if r.returncode != 1 or not r.stdout.startswith("NOT REPRODUCIBLE") or "DIVERGENCE" in r.stdout:
        fail("a log starting after the firmware's start: exit %d\n%s" % (r.returncode, r.stdout))
    print("OK")


CASES = {
    "lockstep-emulator-kill": case_lockstep_emulator_kill,
    "lockstep-emulator-stop": case_lockstep_emulator_stop,
    "lockstep-sigint": case_lockstep_sigint,
    "realtime-sigint": case_realtime_sigint,
    "realtime-firmware-kill": case_realtime_firmware_kill,
    "realtime-firmware-stop": case_realtime_firmware_stop,
    "realtime-flood": case_realtime_flood,
    "realtime-emulator-kill": case_realtime_emulator_kill,
    "realtime-emulator-stop": case_realtime_emulator_stop,
    "lockstep-firmware-kill": case_lockstep_firmware_kill,
    "lockstep-firmware-stop": case_lockstep_firmware_stop,
    "lockstep-signals": case_lockstep_signals,
    "closed-stdout": case_closed_stdout,
    "fingerprint": case_fingerprint,
    "realtime-missed-replay": case_realtime_missed_replay,
}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("case", choices=sorted(CASES))
    ap.add_argument("--bin-dir", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--firmware-bin", help="another wmr-firmware (e.g. an older build, for a before/after)")
    ap.add_argument("--cycles", type=int, default=100000, help="lockstep-firmware-stop: cycles of each run")
    a = ap.parse_args()
    CYCLES[0] = a.cycles
    hil_check.setup_netns()
    bins = hil_check.Bins(a.bin_dir, fw=a.firmware_bin)
    bins.bin_dir = a.bin_dir
    shutil.rmtree(a.work, ignore_errors=True)
    os.makedirs(a.work)
    procs = Procs()
    try:
        CASES[a.case](bins, a.work, procs)
    finally:
        procs.cleanup()


if __name__ == "__main__":
    main()
