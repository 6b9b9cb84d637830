#!/usr/bin/python3
"""HIL checks (CTest label hil): wmr-firmware and wmr-emulator as two processes over the UDP bus.

Run inside a private network namespace (CTest runs `unshare -n hil_check.py ...`); the script brings lo up
and routes 224.0.0.0/4 to it itself, and refuses to run in the host's namespace (it checks that the only
interface is lo), so no multicast ever reaches the host network.

usage: hil_check.py CASE --bin-dir BUILD_DIR --work DIR [--bus SPEC --no-netns]
                   [--firmware-bin F] [--emulator-bin F] [--hil-log-bin F] [--sim-bin F]
  --*-bin: the programs' paths (default: their places under BUILD_DIR).
  --bus socketcan:vcan0 --no-netns: the same checks over SocketCAN (e.g. in the vcan guest, where the
  interface exists); the default is the UDP bus inside the private namespace.
CASE:
  lockstep-s1     Scenario 1 (140 s, --tf) in lockstep: log.csv equals `wmr-sim --wire-quantisation` byte for byte
                  (and metrics.json); the firmware's commands equal the emulator's received commands.
  realtime-10s    10 s in real time (both on their own clocks): the loop ran ~500 cycles (ran + missed),
                  overruns are counted and reported, the tracking error converges.
  pose-loss       lockstep, pose frames stop at 60 s and resume at 62 s: both commands 0 V (mode off) within
                  3 cycles of the first missing sample, driving again once poses are back, tracking resumes.
  estop           lockstep, EStop at 50 s, EStopReset at 60 s: stopped (0 V, mode off) from the EStop cycle
                  until the reset, driving after it; tracking recovers by the end.
  realtime-pose-loss  8 s in real time, pose frames stop at 3 s and resume at 4 s (emulator clock): every cycle
                  from the 3rd after the last fresh pose until poses are back commands 0 V; driving again after.
  driver-fault    lockstep, left driver reports an overcurrent bit over [50 s, 51 s): both commands 0 V in
                  every cycle whose status carries the bit, driving again after.
  junk-flood      (fault) 10 s in real time beside a hostile node (bus_flood.py): 10k junk datagrams/s and, for
                  every MotorCommand, a +-24 V command with the next counter and a wrong CRC, and a replay of
                  the command of 10 cycles before (valid CRC, old counter). The drivers never apply a command
                  the firmware did not send, nor one older than the 100 ms watchdog (checked against the
                  firmware's own log); rejections are counted.
  applied-mismatch (fault) lockstep, the right driver applies command + 0.5 V from 30 s on: the firmware stops
                  within 3 cycles with FaultReason 13 (applied_voltage_mismatch) and stays stopped.
  lockstep-s1-vesc (drivers) Scenario 1 in lockstep with the vesc driver profile (the emulator impersonates two
                  VESCs) and a sagging battery (24 V - 0.03 V/s: 19.8 V at 140 s): converges (e_f < 0.1 m on
                  both outputs), the plant saw the commanded u_a within the quantisation (V_in 0.1 V, duty
                  1e-5) in every driving cycle; prints its Table III indices next to native (wmr-sim).
--driver-profile P: run the other cases with that profile (both programs); the cases that compare with
  wmr-sim byte for byte (lockstep-s1) are native only.
"""
import argparse
import csv
import json
import math
import os
import re
import shutil
import subprocess
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "support"))
import json_strict  # noqa: E402
from netns_check import lo_only_netns as setup_netns  # noqa: E402

BUS = "udp:239.74.163.2"  # replaced by --bus
PROFILE = "native"  # replaced by --driver-profile (and by the vesc cases)
LAST_OUTPUT = ["", ""]  # run_pair(): the firmware's and the emulator's stdout
DT = 0.02
TF_S1 = 140  # lockstep-s1's length (s): replaced by --tf (the vcan guest runs a shortened variant)
# Lockstep runs: the firmware's wait for a live emulator. Every lockstep case needs all 50 answers a second
# (a timeout is a cycle without data: lockstep-s1 fails on it, the others would diverge), so this is no
# pass/fail criterion, only how long a starved emulator may take: 1 s (the firmware's default, a robot's
# plant-lost bound) timed out inside the user-mode Linux guest on a loaded host.
LOCKSTEP_TIMEOUT_MS = 10000


def fail(msg):
    print("FAIL: " + msg)
    sys.exit(1)


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        fail(path + " is empty")
    return rows


class Bins:
    def __init__(self, bin_dir, fw=None, emu=None, hil=None, sim=None):
        self.fw = fw or os.path.join(bin_dir, "firmware/runtime/wmr-firmware")
        self.emu = emu or os.path.join(bin_dir, "sim/node/wmr-emulator")
        self.hil = hil or os.path.join(bin_dir, "sim/node/wmr-hil-log")
        self.sim = sim or os.path.join(bin_dir, "sim/wmr-sim")
        for b in (self.fw, self.emu, self.hil, self.sim):
            if not os.access(b, os.X_OK):
                fail("missing program " + b)


# Fault and HIL checks are bounded by progress, not by a wall time sized for an idle machine: a process is
# hung when none of its output files grew for STALL_S seconds (the firmware's and the emulator's logs are
# flushed every second of cycle / plant time, i.e. far more often than that even on a loaded machine);
# WALL_LIMIT_S is only a back-stop for a process that keeps writing forever.
STALL_S = 60.0
WALL_LIMIT_S = 1800.0


def wait_progress(proc, paths, what, stall_s=STALL_S, wall_s=WALL_LIMIT_S):
    """Waits for proc to exit while any of `paths` keeps growing; returns (returncode, stdout, stderr).
    Output pipes are drained by threads (a full pipe must not pass for a hang)."""
    import threading
    chunks = {"out": [], "err": []}

    def drain(stream, key):
        if stream is not None:
            for line in stream:
                chunks[key].append(line)

    threads = [threading.Thread(target=drain, args=(proc.stdout, "out"), daemon=True),
               threading.Thread(target=drain, args=(proc.stderr, "err"), daemon=True)]
    for t in threads:
        t.start()
    t0 = time.monotonic()
    last_sizes, last_change = None, t0
    while proc.poll() is None:
        now = time.monotonic()
        sizes = [os.path.getsize(p) if os.path.exists(p) else -1 for p in paths]
        if sizes != last_sizes:
            last_sizes, last_change = sizes, now
        if now - last_change > stall_s or now - t0 > wall_s:
            proc.kill()
            proc.wait()
            for t in threads:
                t.join(timeout=5)
            fail("%s made no progress for %.0f s (%s; %.0f s in all): a hang\nstdout: %s\nstderr: %s" % (
                what, now - last_change, ", ".join(paths), now - t0, "".join(chunks["out"]), "".join(chunks["err"])))
        time.sleep(0.1)
    for t in threads:
        t.join(timeout=30)
    return proc.returncode, "".join(chunks["out"]), "".join(chunks["err"])


def run_pair(bins, work, mode, scenario, tf, emu_extra=(), fw_extra=(), emu_tf=None, hostile=None, fw_rc=0):
    """Starts the emulator, then the firmware; returns (wall seconds, firmware stats dict)."""
    plant = os.path.join(work, "plant.csv")
    fwlog = os.path.join(work, "firmware.csv")
    stats = os.path.join(work, "firmware_stats.json")
    emu_cmd = [bins.emu, "--bus", BUS, "--mode", mode, "--scenario", scenario, "--tf", str(emu_tf or tf),
               "--log", plant, "--idle-timeout", "20"] + list(emu_extra)
    fw_cmd = [bins.fw, "--bus", BUS, "--mode", mode, "--scenario", scenario, "--tf", str(tf), "--log", fwlog,
              "--stats", stats] + list(fw_extra)
    if mode == "lockstep" and "--lockstep-timeout-ms" not in fw_cmd:
        fw_cmd += ["--lockstep-timeout-ms", str(LOCKSTEP_TIMEOUT_MS)]
    if PROFILE != "native":
        emu_cmd += ["--driver-profile", PROFILE]
        fw_cmd += ["--driver-profile", PROFILE]
    print("+ " + " ".join(emu_cmd))
    print("+ " + " ".join(fw_cmd))
    t0 = time.monotonic()
    hostile_proc = None
    if hostile is not None:
        # The hostile node covers the whole run: the run starts once it says it is sending ("... ready" on
        # stdout; on a loaded machine its python-can import alone took seconds, and a fixed 1 s head start
        # let the flood miss the run), and it stops on SIGTERM once the run is over.
        print("+ " + " ".join(hostile))
        hostile_proc = subprocess.Popen(hostile, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        first = hostile_proc.stdout.readline()
        if not first.rstrip().endswith(": ready"):
            hostile_proc.kill()
            fail("the hostile node did not start: %s%s" % (first, hostile_proc.communicate()[0]))
        print(first.rstrip())
    emu = subprocess.Popen(emu_cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    fw_proc = subprocess.Popen(fw_cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    rc, fw_out, _ = wait_progress(fw_proc, [fwlog, plant], "wmr-firmware")
    fw = subprocess.CompletedProcess(fw_cmd, rc, fw_out, None)
    _, emu_out, _ = wait_progress(emu, [plant], "wmr-emulator")
    wall = time.monotonic() - t0
    print(fw.stdout.strip())
    print(emu_out.strip())
    LAST_OUTPUT[:] = [fw.stdout, emu_out]
    if hostile_proc is not None:
        hostile_proc.terminate()
        try:
            h_out, _ = hostile_proc.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            hostile_proc.kill()
            h_out, _ = hostile_proc.communicate()
        print(h_out.strip())
        if hostile_proc.returncode != 0:
            fail("the hostile node exited with %d" % hostile_proc.returncode)
    if fw.returncode != fw_rc:
        fail("wmr-firmware exited with %d (expected %d)" % (fw.returncode, fw_rc))
    if emu.returncode != 0:
        fail("wmr-emulator exited with %d" % emu.returncode)
    with open(stats) as f:
        st = json.load(f)
    return wall, st


def merge(bins, work, with_firmware=True):
    cmd = [bins.hil, "--plant", os.path.join(work, "plant.csv"), "--out", os.path.join(work, "hil")]
    if with_firmware:
        cmd += ["--firmware", os.path.join(work, "firmware.csv")]
    subprocess.run(cmd, check=True)
    return read_csv(os.path.join(work, "hil", "log.csv"))


def err_norm(row):
    return math.hypot(float(row["e1_m"]), float(row["e2_m"]))


def check_commands_match(fw_rows, plant_rows):
    """The emulator applied what the firmware sent, cycle by cycle (lockstep)."""
    by_k = {int(r["k"]): r for r in fw_rows}
    for p in plant_rows:
        f = by_k[int(p["k"])]
        for i in (1, 2):
            if float(f["u_cmd%d_V" % i]) != float(p["u_cmd%d_V" % i]):
                fail("k %s: firmware sent %s V, emulator got %s V" % (p["k"], f["u_cmd%d_V" % i], p["u_cmd%d_V" % i]))


def case_lockstep_s1(bins, work):
    n = int(round(TF_S1 / DT))
    wall, st = run_pair(bins, work, "lockstep", "s1", TF_S1)
    if st["cycles_run"] != n or st["lockstep_timeouts"] != 0:
        fail("cycles %d, lockstep timeouts %d" % (st["cycles_run"], st["lockstep_timeouts"]))
    # Every status is compared with the command it reports (cycles 1..n-1, both drivers), none differs, and
    # no protected frame fails its E2E check.
    if "applied_checks" in st and (st["applied_checks"] != 2 * (n - 1) or st["applied_mismatches"] != 0 or
                                   st["bad_crc"] != 0 or st["e2e_rejected"] != 0):
        fail("applied-voltage checks %d (mismatches %d), bad CRC %d, E2E rejects %d" % (
            st["applied_checks"], st["applied_mismatches"], st["bad_crc"], st["e2e_rejected"]))
    rows = merge(bins, work)
    if len(rows) != n:
        fail("%d rows, expected %d" % (len(rows), n))
    check_commands_match(read_csv(os.path.join(work, "firmware.csv")), read_csv(os.path.join(work, "plant.csv")))
    simdir = os.path.join(work, "sim")
    subprocess.run([bins.sim, "--scenario", "s1", "--controller", "sofbc", "--tf", str(TF_S1), "--wire-quantisation",
                    "--out", simdir, "--quiet"], check=True)
    a = open(os.path.join(work, "hil", "log.csv")).read().splitlines()
    b = open(os.path.join(simdir, "log.csv")).read().splitlines()
    if a[0] != b[0]:
        fail("headers differ")
    if len(a) != len(b):
        fail("row counts differ: %d vs %d" % (len(a), len(b)))
    for i, (x, y) in enumerate(zip(a, b)):
        if x != y:
            fail("first difference at row %d:\n  hil: %s\n  sim: %s" % (i, x, y))
    if open(os.path.join(work, "hil", "metrics.json")).read() != open(os.path.join(simdir, "metrics.json")).read():
        fail("metrics.json differs")
    print("OK: %d rows identical to wmr-sim --wire-quantisation; two-process lockstep wall time %.3f s" %
          (len(a) - 1, wall))


def case_realtime_10s(bins, work):
    # Near the reference (|e(0)| ~ 0.87 m), fig3 gains: converges within the 10 s.
    wall, st = run_pair(bins, work, "realtime", "fig3", 10, emu_extra=["--initial-pose", "3.5,7.5,0.46"])
    ran, missed = st["cycles_run"], st["missed_cycles"]
    print("cycles ran %d, missed (overruns, skipped) %d; exec us mean %.1f p99 %.1f max %.1f; period jitter us "
          "mean %.1f p99 %.1f max %.1f; faults entered %d" % (
              ran, missed, st["exec_time"]["mean_us"], st["exec_time"]["p99_us"], st["exec_time"]["max_us"],
              st["period_jitter"]["mean_us"], st["period_jitter"]["p99_us"], st["period_jitter"]["max_us"],
              st["fault_entries"]))
    # k counts skipped cycles too: the loop ends at k >= 500 (a last overrun may jump past it).
    if not 500 <= ran + missed <= 550:
        fail("the loop covered %d cycles (ran + missed), expected ~500" % (ran + missed))
    if ran < 250:
        fail("only %d cycles ran" % ran)
    rows = merge(bins, work, with_firmware=False)
    e0 = err_norm(rows[0])
    tail = [err_norm(r) for r in rows if float(r["t_s"]) >= 8.0]
    e_end = max(tail)
    print("|e(0)| = %.3f m, max |e| over the last 2 s = %.3f m" % (e0, e_end))
    if not e_end < 0.4 * e0:
        fail("no convergence: max |e| over the last 2 s %.3f m vs |e(0)| %.3f m" % (e_end, e0))
    print("OK")


def first_k(rows, pred, start=0):
    for r in rows:
        if int(r["k"]) >= start and pred(r):
            return int(r["k"])
    return None


def stopped(r):
    return int(r["mode"]) == 0 and float(r["u_cmd1_V"]) == 0.0 and float(r["u_cmd2_V"]) == 0.0


def driving(r):
    return int(r["mode"]) == 1


def final_error(rows, seconds=5.0):
    t_end = float(rows[-1]["t_s"])
    return max(err_norm(r) for r in rows if float(r["t_s"]) >= t_end - seconds)


def case_pose_loss(bins, work):
    run_pair(bins, work, "lockstep", "s1", 140, emu_extra=["--pose-stop", "60", "--pose-resume", "62"])
    fw = read_csv(os.path.join(work, "firmware.csv"))
    k_stop, k_resume = 3000, 3100
    if not all(driving(r) for r in fw if 2900 <= int(r["k"]) < k_stop):
        fail("not driving before the pose loss")
    k_off = first_k(fw, stopped, k_stop)
    if k_off is None or k_off - k_stop >= 3:
        fail("commands not 0 V within 3 cycles of the first missing pose (first 0 V at k %s)" % k_off)
    if not all(stopped(r) for r in fw if k_off <= int(r["k"]) < k_resume):
        fail("drove without pose")
    reason = {int(r["reason"]) for r in fw if k_off <= int(r["k"]) < k_resume}
    if reason != {1}:
        fail("fault reasons during the loss %s, expected {1 pose_stale}" % reason)
    k_on = first_k(fw, driving, k_resume)
    if k_on != k_resume:
        fail("driving again at k %s, expected %d (first fresh pose)" % (k_on, k_resume))
    rows = merge(bins, work)
    ef = final_error(rows)
    print("0 V after %d cycle(s) without pose, driving again at the first fresh pose; final |e| %.3f m" %
          (k_off - k_stop + 1, ef))
    if not ef < 0.15:
        fail("tracking did not resume: final |e| %.3f m" % ef)
    print("OK")


def case_estop(bins, work):
    run_pair(bins, work, "lockstep", "s1", 140, emu_extra=["--estop-at", "50", "--reset-at", "60"])
    fw = read_csv(os.path.join(work, "firmware.csv"))
    plant = read_csv(os.path.join(work, "plant.csv"))
    k_e, k_r = 2500, 3000
    if not all(driving(r) for r in fw if 2400 <= int(r["k"]) < k_e):
        fail("not driving before the EStop")
    bad = [int(r["k"]) for r in fw if k_e <= int(r["k"]) < k_r and not stopped(r)]
    if bad:
        fail("drove during the EStop at k %s" % bad[:5])
    states = {int(r["sup_state"]) for r in fw if k_e <= int(r["k"]) < k_r}
    if states != {3}:
        fail("supervisor states during EStop %s, expected {3}" % states)
    if not driving([r for r in fw if int(r["k"]) == k_r][0]):
        fail("not driving at the reset cycle")
    applied = [abs(float(p["u_as1_V"])) + abs(float(p["u_as2_V"])) for p in plant if k_e <= int(p["k"]) < k_r]
    if max(applied) != 0.0:
        fail("the drivers applied voltage during the EStop")
    ef = final_error(merge(bins, work))
    print("stopped for %d cycles until the reset; final |e| %.3f m" % (k_r - k_e, ef))
    if not ef < 0.15:
        fail("no recovery after the reset: final |e| %.3f m" % ef)
    print("OK")


def case_driver_fault(bins, work):
    run_pair(bins, work, "lockstep", "s1", 140,
             emu_extra=["--fault-at", "50", "--fault-clear", "51", "--fault-driver", "2", "--fault-bits", "1"])
    fw = read_csv(os.path.join(work, "firmware.csv"))
    faulty = [r for r in fw if int(r["fault_l"]) & 0x1F]
    if not faulty:
        fail("the firmware never saw the fault bit")
    ks = [int(r["k"]) for r in faulty]
    if min(ks) != 2500 or max(ks) != 2549:
        fail("fault seen over k %d..%d, expected 2500..2549" % (min(ks), max(ks)))
    if not all(stopped(r) and int(r["reason"]) == 4 for r in faulty):
        fail("a cycle with the fault bit did not command 0 V (reason driver_fault)")
    if not driving([r for r in fw if int(r["k"]) == 2550][0]):
        fail("not driving after the fault cleared")
    ef = final_error(merge(bins, work))
    print("0 V in all %d faulty cycles, driving again after; final |e| %.3f m" % (len(faulty), ef))
    if not ef < 0.15:
        fail("no recovery after the fault: final |e| %.3f m" % ef)
    print("OK")


def case_realtime_pose_loss(bins, work):
    run_pair(bins, work, "realtime", "fig3", 8,
             emu_extra=["--initial-pose", "3.5,7.5,0.46", "--pose-stop", "3", "--pose-resume", "4"])
    fw = read_csv(os.path.join(work, "firmware.csv"))
    # The gap as the firmware saw it: the longest run of cycles without a fresh pose between 2.5 s and 5 s.
    window = [r for r in fw if 2.5 <= float(r["t_s"]) <= 5.0]
    best, cur = (0, None), (0, None)
    for r in window:
        if int(r["pose_fresh"]) == 0:
            cur = (cur[0] + 1, cur[1] if cur[0] else int(r["k"]))
            best = max(best, cur)
        else:
            cur = (0, None)
    length, k_first_missing = best
    if length < 40:
        fail("no pose gap of ~50 cycles seen (longest %d)" % length)
    k_back = k_first_missing + length  # first cycle with a fresh pose again
    by_k = {int(r["k"]): r for r in fw}
    late = [k for k in range(k_first_missing + 2, k_back) if k in by_k and not stopped(by_k[k])]
    if late:
        fail("driving without pose at k %s (gap %d..%d)" % (late[:5], k_first_missing, k_back - 1))
    after = [r for r in fw if k_back <= int(r["k"]) < k_back + 25]
    if not any(driving(r) for r in after):
        fail("not driving again within 25 cycles of the poses coming back")
    print("pose gap k %d..%d (%d cycles): 0 V from k %d on, driving again at k %s" % (
        k_first_missing, k_back - 1, length, k_first_missing + 2,
        next(int(r["k"]) for r in after if driving(r))))
    print("OK")


def case_junk_flood(bins, work):
    group, port = BUS[len("udp:"):].split(":")[0], 43113
    if not BUS.startswith("udp:"):
        fail("junk-flood needs the UDP bus")
    tf = 10
    flood_json = os.path.join(work, "flood.json")
    emu_stats = os.path.join(work, "emulator_stats.json")
    hostile = ["/usr/bin/python3", os.path.join(os.path.dirname(os.path.abspath(__file__)), "bus_flood.py"), group,
               str(port), "10000", "240", flood_json]  # 240 s: a bound only, run_pair() stops it after the run
    run_pair(bins, work, "realtime", "fig3", tf, emu_extra=["--initial-pose", "3.5,7.5,0.46", "--stats", emu_stats],
             hostile=hostile)
    with open(flood_json) as f:
        sent = json.load(f)
    with open(emu_stats) as f:
        es = json.load(f)
    fw = read_csv(os.path.join(work, "firmware.csv"))
    plant = read_csv(os.path.join(work, "plant.csv"))
    # Per wheel (the two drivers are independent): every voltage the firmware sent, with the times it sent
    # them: t_k + the cycle's wake latency + its execution time (a starved firmware sends late; its t_k alone
    # made a prompt application look old).
    sent_at = ({}, {})
    for r in fw:
        if int(r["mode"]) == 1:
            t_send = float(r["t_s"]) + (float(r["latency_us"]) + float(r["exec_us"])) * 1e-6
            for i in (0, 1):
                sent_at[i].setdefault(float(r["u_cmd%d_V" % (i + 1)]), []).append(t_send)
    # The emulator's t = 0 is the arrival of Sync(0), and a starved emulator catches up by integrating
    # without sleeping: its time then runs behind the firmware's, so it applies commands at emulator times
    # before their sends (seen: 0.1 s idle, > 0.3 s at load 18): a command applied "before" it was sent is
    # not stale. Timing is no pass/fail criterion here: the 100 ms watchdog is checked exactly on a
    # ManualClock (emulator_node_test, EmulatorNodeFault.*);
    # this run fails only on gross staleness, a command applied more than 0.2 s after its send (the old
    # drivers, whose drain stopped at the first junk datagram, applied commands up to 2.4 s old: a backlog,
    # which makes the emulator's time run ahead of the sends, never behind), and prints the worst age.
    slack = 0.2
    applied, worst_age, foreign, old = 0, 0.0, [], []
    for p in plant:
        t = float(p["t_s"])
        for i in (0, 1):
            if float(p["u_as%d_V" % (i + 1)]) == 0.0:
                continue
            applied += 1
            u = float(p["u_cmd%d_V" % (i + 1)])
            if u not in sent_at[i]:
                foreign.append((t, i, u))
                continue
            # Against the last send of u: a value the firmware sent again later is never stale (voltages
            # repeat at the mV quantisation; seen: 1.299 V applied with the emulator's time 0.3 s behind,
            # matched to an equal command 1.3 s older).
            age = t - max(sent_at[i][u])
            worst_age = max(worst_age, age)
            if age > slack:
                old.append((t, i, u, age))
    print("flood: %d junk datagrams sent, emulator rejected %d bus datagrams; spoofs %d bad CRC / %d replays sent, "
          "drivers counted %d bad CRC, %d out of sequence, %d E2E rejects in all; %d driver-publications with voltage applied, "
          "oldest applied command %.3f s after its last send" % (
              sent["junk"], es["rx_rejected"], sent["spoof_bad_crc"], sent["spoof_replay"], es["bad_crc"],
              sum(es["e2e"][i]["wrong_sequence"] + es["e2e"][i]["repeated"] for i in (0, 1)), es["commands_rejected"],
              applied, worst_age))
    if foreign:
        fail("the drivers applied commands the firmware never sent: %s" % foreign[:3])
    if old:
        fail("the drivers applied stale commands (older than %.1f s): %s" % (slack, old[:3]))
    # Enough driving to show something: ~1000 publications idle; a quarter of them on a loaded machine
    # (seen: 236 at load 18, where the firmware misses cycles and the watchdog stops the wheels).
    if applied < 200:
        fail("only %d driver-publications drove" % applied)
    # The flood reached the drivers: at least 10,000 junk datagrams were read and rejected by the emulator
    # during its 10 s (1000/s, ten times the bus's valid traffic). Idle: ~96,000 of 140,000 sent; at load
    # 18 the python sender manages 1000-6000/s, so what it sent is no criterion, what the emulator saw is.
    if es["rx_rejected"] < 10000:
        fail("flood too small or not seen: sent %d, rejected %d" % (sent["junk"], es["rx_rejected"]))
    # The spoofer answers the commands it sees: ~1000 / ~950 idle, but at load 18 it saw few (seen: 182 bad-CRC
    # spoofs, 60 replays), so the floor is a sample size (20), the ratio is what is asserted.
    if sent["spoof_bad_crc"] < 20 or es["bad_crc"] < sent["spoof_bad_crc"] // 2:
        fail("spoofs with a bad CRC not rejected and counted")
    seq = sum(es["e2e"][i]["wrong_sequence"] + es["e2e"][i]["repeated"] + es["e2e"][i]["resync"] for i in (0, 1))
    if sent["spoof_replay"] < 20 or seq < sent["spoof_replay"] // 2:
        fail("replayed old commands not rejected by the sequence check (%d rejected of %d)" % (seq, sent["spoof_replay"]))
    print("OK")


def case_applied_mismatch(bins, work):
    _, st = run_pair(bins, work, "lockstep", "s1", 40,
                     emu_extra=["--applied-offset", "0.5", "--applied-offset-at", "30", "--applied-offset-driver", "1"],
                     fw_rc=4)  # ends in the latched fault: hal/util/exit_status.hpp kExitNeverDrove
    if st.get("applied_mismatches", 0) < 2:
        fail("the firmware counted %s applied-voltage mismatches" % st.get("applied_mismatches"))
    fw = read_csv(os.path.join(work, "firmware.csv"))
    k0 = 1500  # the first status showing the offset: Sync(1500) at t = 30 s
    if not all(driving(r) for r in fw if 1400 <= int(r["k"]) < k0):
        fail("not driving before the injection")
    k_off = first_k(fw, stopped, k0)
    if k_off is None or k_off - k0 >= 3:
        fail("not stopped within 3 cycles of the mismatch (first 0 V at k %s)" % k_off)
    after = [r for r in fw if int(r["k"]) >= k_off]
    if not all(stopped(r) and int(r["reason"]) == 13 for r in after):
        bad = [(r["k"], r["reason"], r["mode"]) for r in after if not (stopped(r) and int(r["reason"]) == 13)]
        fail("not stopped with reason 13 after the mismatch: %s" % bad[:5])
    print("stopped %d cycle(s) after the first mismatching status, reason 13 for the remaining %d cycles" % (
        k_off - k0 + 1, len(after)))
    print("OK")


def case_extended_estop(bins, work):
    """python-can's Message() defaults to is_extended_id=True: an "EStop" built that way is the 29-bit id
    0x00000001, which the protocol (11-bit) must ignore, but the summaries count it (bus.rx_wrong_id_format)."""
    if not BUS.startswith("udp:"):
        fail("extended-estop needs the UDP bus")
    group = BUS[len("udp:"):].split(":")[0]
    tf = 3
    sent_json = os.path.join(work, "sent.json")
    sender = ["/usr/bin/python3", os.path.join(os.path.dirname(os.path.abspath(__file__)), "ext_id_sender.py"),
              group, "240", sent_json]  # a bound only: run_pair() stops it after the run
    emu_stats = os.path.join(work, "emulator_stats.json")
    _, st = run_pair(bins, work, "realtime", "fig3", tf, emu_extra=["--initial-pose", "3.5,7.5,0.46", "--stats", emu_stats],
                     hostile=sender)
    with open(sent_json) as f:
        sent = json.load(f)["sent"]
    es = json_strict.load(emu_stats)  # the emulator's --stats, read by the strict JSON reader
    fw_out, emu_out = LAST_OUTPUT
    counted = st["bus"]["rx_wrong_id_format"]
    m_fw = re.search(r"rx: (\d+) frames with our ids in the extended id format ignored", fw_out)
    m_emu = re.search(r"our ids in the extended id format ignored (\d+)", emu_out)
    if m_fw is None or m_emu is None:
        fail("a summary does not show the extended-id count")
    print("sent %d extended-id EStops; firmware counted %d (summary %s), emulator %s; firmware estops %d"
          % (sent, counted, m_fw.group(1), m_emu.group(1), st["estops"]))
    if not (1 <= counted <= sent) or int(m_fw.group(1)) != counted:
        fail("firmware: %d extended-id EStops counted of %d sent" % (counted, sent))
    if not 1 <= int(m_emu.group(1)) <= sent:
        fail("emulator: %s extended-id EStops counted of %d sent" % (m_emu.group(1), sent))
    if es.get("rx_wrong_id_format") != int(m_emu.group(1)):
        fail("emulator --stats rx_wrong_id_format %s, its summary %s" % (es.get("rx_wrong_id_format"), m_emu.group(1)))
    print("emulator --stats: rx_wrong_id_format %d" % es["rx_wrong_id_format"])
    if st["estops"] != 0:
        fail("an extended-id frame was taken for an EStop")
    fw = read_csv(os.path.join(work, "firmware.csv"))
    if not any(driving(r) for r in fw):
        fail("the robot never drove: the extended frames must be ignored")
    print("OK")


CASES = {
    "extended-estop": case_extended_estop,
    "junk-flood": case_junk_flood,
    "applied-mismatch": case_applied_mismatch,
    "realtime-pose-loss": case_realtime_pose_loss,
    "lockstep-s1": case_lockstep_s1,
    "realtime-10s": case_realtime_10s,
    "pose-loss": case_pose_loss,
    "estop": case_estop,
    "driver-fault": case_driver_fault,
}


def case_lockstep_s1_vesc(bins, work):
    globals()["PROFILE"] = "vesc"
    drain = 0.03
    wall, st = run_pair(bins, work, "lockstep", "s1", 140, emu_extra=["--battery-drain-V-per-s", str(drain)])
    if st["cycles_run"] != 7000 or st["lockstep_timeouts"] != 0:
        fail("cycles %d, lockstep timeouts %d" % (st["cycles_run"], st["lockstep_timeouts"]))
    d = st["drivers"]
    if st.get("driver_profile") != "vesc" or d["frames_taken"] != 6 * 7000 or d["frames_foreign_id"] != 0 or \
            d["frames_rejected"] != 0 or d["frames_emitted"] != 2 * 7000:
        fail("driver counters %s (profile %s)" % (d, st.get("driver_profile")))
    if st["final_off_sent"] != 2:
        fail("final SET_CURRENT 0 pair not sent (%d)" % st["final_off_sent"])
    fw = read_csv(os.path.join(work, "firmware.csv"))
    plant = read_csv(os.path.join(work, "plant.csv"))
    by_k = {int(r["k"]): r for r in fw}
    worst, worst_nominal, checked = 0.0, 0.0, 0
    for p in plant:
        k = int(p["k"])
        f = by_k[k]
        if int(f["mode"]) != 1:
            continue
        vin = 24.0 - drain * k * DT  # the battery over [t_k, t_k+1) (no load term)
        vrep = math.floor(vin * 10.0 + 1e-9) / 10.0
        for i in (1, 2):
            u = float(f["u_cmd%d_V" % i])
            got = float(p["u_as%d_V" % i])
            bound = abs(u) * 0.05 / vrep + 0.5e-5 * vin + 1e-9  # V_in used as reported + 0.05 V
            if abs(got - u) > bound:
                fail("k %d wheel %d: commanded %.6f V, plant saw %.6f V (V_in %.3f V, bound %.2e)" % (k, i, u, got, vin, bound))
            worst = max(worst, abs(got - u))
            worst_nominal = max(worst_nominal, abs(u * vin / 24.0 - u))
            checked += 1
    rows = merge(bins, work)
    m = json.load(open(os.path.join(work, "hil", "metrics.json")))
    simdir = os.path.join(work, "sim")
    subprocess.run([bins.sim, "--scenario", "s1", "--controller", "sofbc", "--tf", "140", "--wire-quantisation",
                    "--out", simdir, "--quiet"], check=True)
    n = json.load(open(os.path.join(simdir, "metrics.json")))
    print("Table III (S1, SOFBC)      vesc (sag 24 -> %.1f V)        native" % (24.0 - drain * 140))
    for key in ("rms_e_table3", "rms_u_table3", "rms_u_sat_table3", "e_max", "e_final", "u_peak"):
        if key in m:
            print("  %-16s %9.5g / %-9.5g      %9.5g / %-9.5g" % (key, m[key][0], m[key][1], n[key][0], n[key][1]))
    print("plant saw the commanded u_a within %.4f V in %d driving wheel-cycles (a fixed 24 V duty would have lost "
          "up to %.3f V); duty clamps %d" % (worst, checked, worst_nominal, d["duty_clamped"]))
    if not (m["e_final"][0] < 0.1 and m["e_final"][1] < 0.1):
        fail("no convergence with vesc: e_final %s" % m["e_final"])
    if checked < 2 * 6900:
        fail("only %d driving wheel-cycles" % checked)
    print("OK: vesc lockstep S1 converges; wall time %.3f s" % wall)


def case_vesc_replay(bins, work):
    """A recorded lockstep vesc run (wmr-record, candump -L) reproduced by wmr-replay --through-firmware; one
    altered SET_DUTY late in the log is the first divergence."""
    globals()["PROFILE"] = "vesc"
    record = os.path.join(os.path.dirname(os.path.dirname(bins.fw)), "../tools/record/wmr-record")
    replay = os.path.join(os.path.dirname(os.path.dirname(bins.fw)), "../tools/replay/wmr-replay")
    record, replay = os.path.normpath(record), os.path.normpath(replay)
    log = os.path.join(work, "s1_vesc.log")
    # The lockstep run is as fast as the machine (~90k frames in 1-3 s): on a loaded machine the recorder's
    # socket may overflow (kernel_socket_drops): then the recording is incomplete and is taken again.
    for attempt in range(3):
        rec = subprocess.Popen([record, "--bus", BUS, "--candump", log], stderr=subprocess.PIPE, text=True)
        line = rec.stderr.readline()
        if "recording from" not in line:
            fail("wmr-record did not start: " + line + rec.stderr.read())
        run_pair(bins, work, "lockstep", "s1", 140, emu_extra=["--battery-drain-V-per-s", "0.03"])
        time.sleep(0.3)
        rec.send_signal(2)
        rec.stderr.read()
        if rec.wait(timeout=30) != 0:
            fail("wmr-record failed")
        stats = dict(l.split("=", 1) for l in open(log + ".stats").read().split() if "=" in l)
        if int(stats["dropped"]) == 0 and int(stats.get("kernel_socket_drops", "0")) == 0:
            break
        print("recording %d incomplete (kernel socket drops %s): again" % (attempt, stats.get("kernel_socket_drops")))
    else:
        fail("no complete recording in 3 attempts")
    lines = open(log, encoding="ascii").read().splitlines()
    duty_r = [i for i, l in enumerate(lines) if " 00000001#" in l]
    print("recorded %d frames, %d SET_DUTY right" % (len(lines), len(duty_r)))

    def through(path):
        p = subprocess.run([replay, "--through-firmware", path, "--scenario", "s1", "--driver-profile", "vesc"],
                           capture_output=True, text=True)
        print("$ wmr-replay --through-firmware %s --scenario s1 --driver-profile vesc -> exit %d\n%s%s" % (
            os.path.basename(path), p.returncode, p.stdout, p.stderr))
        return p

    p = through(log)
    if p.returncode != 0 or "identical: 7000 cycles" not in p.stdout:
        fail("the recorded vesc run is not reproduced")
    target = duty_r[5000]
    head, data = lines[target].split("#")
    b = bytearray.fromhex(data)
    b[3] ^= 0x01  # one duty LSB (1e-5)
    lines[target] = head + "#" + b.hex().upper()
    tampered = os.path.join(work, "s1_vesc_tampered.log")
    open(tampered, "w", encoding="ascii").write("\n".join(lines) + "\n")
    p = through(tampered)
    if p.returncode != 1 or "DIVERGENCE at cycle k=5000" not in p.stdout:
        fail("an altered SET_DUTY must be the first divergence (cycle 5000)")
    print("OK: vesc recording reproduced; altered duty found at cycle 5000")


CASES_EXTRA = {"lockstep-s1-vesc": case_lockstep_s1_vesc, "vesc-replay": case_vesc_replay}


def main():
    ap = argparse.ArgumentParser()
    CASES.update(CASES_EXTRA)
    ap.add_argument("case", choices=sorted(CASES))
    ap.add_argument("--bin-dir", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--bus", default=BUS)
    ap.add_argument("--no-netns", action="store_true", help="do not require/set up a private namespace")
    # Explicit program paths (CMake's $<TARGET_FILE:...>); each defaults to its place under --bin-dir.
    ap.add_argument("--firmware-bin")
    ap.add_argument("--emulator-bin")
    ap.add_argument("--hil-log-bin")
    ap.add_argument("--sim-bin")
    ap.add_argument("--driver-profile", default="native", choices=["native", "vesc", "cia402"])
    # The supervisor cases stay at 140 s: their recovery criterion (final |e| < 0.15 m) needs Scenario 1's
    # convergence, which the undisturbed run reaches only after ~130 s.
    ap.add_argument("--tf", type=int, default=TF_S1,
                    help="length (s) of lockstep-s1, in [20, 140]; the vcan guest (~25x slower than the host) "
                         "runs a shortened variant: the same byte-for-byte comparison over fewer cycles")
    a = ap.parse_args()
    if not 20 <= a.tf <= 140:
        fail("--tf %d: in [20, 140] s" % a.tf)
    globals()["TF_S1"] = a.tf
    globals()["PROFILE"] = a.driver_profile
    if a.bus.startswith("udp:") and a.no_netns:
        fail("the UDP bus only runs inside a private network namespace")
    globals()["BUS"] = a.bus
    if not a.no_netns:
        setup_netns()
    bins = Bins(a.bin_dir, a.firmware_bin, a.emulator_bin, a.hil_log_bin, a.sim_bin)
    shutil.rmtree(a.work, ignore_errors=True)
    os.makedirs(a.work)
    CASES[a.case](bins, a.work)


if __name__ == "__main__":
    main()
