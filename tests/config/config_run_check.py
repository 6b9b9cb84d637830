#!/usr/bin/python3
"""Runs through the robot configuration (CTest label config; the lockstep cases also hil).

  config_run_check.py CASE --bin-dir BUILD_DIR --src SOURCE_DIR --work DIR

CASE:
  files-sim       every paper scenario (fig3, s1 and s2 at full length, SOFBC; s1 also OFBC) through its
                  configs/paper file gives byte-identical log.csv and metrics.json to the built-in --scenario path
                  (wmr-sim, plain and --wire-quantisation).
  files-lockstep  (hil; private netns) Scenario 1 for 20 s in lockstep, firmware and emulator both started with
                  --config configs/paper/s1.ini: the merged log and metrics equal `wmr-sim --scenario s1
                  --wire-quantisation` (the built-in path) byte for byte; the firmware's fingerprint (stats JSON,
                  the CSV's config_crc32 column, the startup summary) equals `--check-config`'s; the emulator saw
                  the ConfigFingerprint frame and no mismatch.
  rates-sim       the loop rate: fig3 gains near the reference at 20, 50, 100 and 200 Hz in wmr-sim (dt = 1/rate),
                  60 s: rows = tf * rate, t_k = k / rate, the tracking error over the last 10 s stays below 0.1 m,
                  and the four runs agree with each other (the same continuous-time behaviour: |e| within 1 cm
                  at the common sample times).
  rates-lockstep  (hil; private netns) 20 Hz and 200 Hz, 60 s in lockstep through the two processes (the emulator
                  integrates one period per Sync): byte-identical to wmr-sim --wire-quantisation at that rate, and
                  below 0.1 m over the last 10 s.
  mismatch        (hil; private netns) the firmware runs another configuration than the emulator (--set
                  sofbc_nu=0.5 on the firmware only): the emulator warns once on stderr and counts the
                  ConfigFingerprint frames that differ in its --stats; wmr-replay --through-firmware warns too.
"""
import argparse
import csv
import json
import math
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "runtime"))
import hil_check  # noqa: E402  (setup_netns, Bins, run_pair, read_csv)

NEAR_POSE = "3.5,7.5,0.46"  # |e(0)| ~ 0.87 m from Eq. 53's start (hil_check realtime-10s)


def fail(msg):
    print("FAIL: " + msg)
    sys.exit(1)


def run(cmd, **kw):
    print("+ " + " ".join(cmd))
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=600, **kw)
    if r.returncode != 0:
        fail("%s exited %d\n%s%s" % (cmd[0], r.returncode, r.stdout, r.stderr))
    return r


def same_files(a, b, what):
    x, y = open(a).read(), open(b).read()
    if x != y:
        xa, ya = x.splitlines(), y.splitlines()
        for i, (p, q) in enumerate(zip(xa, ya)):
            if p != q:
                fail("%s: first difference at line %d:\n  %s\n  %s" % (what, i, p, q))
        fail("%s: %d vs %d lines" % (what, len(xa), len(ya)))


def paper(src, name):
    return os.path.join(src, "configs", "paper", name + ".ini")


def case_files_sim(bins, src, work):
    runs = [("fig3", "sofbc"), ("s1", "sofbc"), ("s1", "ofbc"), ("s2", "sofbc")]
    for name, ctrl in runs:
        for extra in ([], ["--wire-quantisation"]):
            a = os.path.join(work, "%s-%s%s-builtin" % (name, ctrl, "-wq" if extra else ""))
            b = os.path.join(work, "%s-%s%s-file" % (name, ctrl, "-wq" if extra else ""))
            run([bins.sim, "--scenario", name, "--controller", ctrl, "--out", a, "--quiet"] + extra)
            run([bins.sim, "--config", paper(src, name), "--controller", ctrl, "--out", b, "--quiet"] + extra)
            for f in ("log.csv", "metrics.json"):
                same_files(os.path.join(a, f), os.path.join(b, f), "%s %s %s %s" % (name, ctrl, extra, f))
            rows = sum(1 for _ in open(os.path.join(a, "log.csv"))) - 1
            print("ok: %s %s%s: %d rows, log.csv and metrics.json identical (file == built-in)" %
                  (name, ctrl, " wire-quantised" if extra else "", rows))
    print("OK")


def merge(bins, work, dt):
    out = os.path.join(work, "hil")
    run([bins.hil, "--plant", os.path.join(work, "plant.csv"), "--firmware", os.path.join(work, "firmware.csv"),
         "--out", out, "--dt", repr(dt)])
    return out


def fingerprint_of(bins, args):
    r = run([bins.fw] + args + ["--check-config"])
    return r.stdout.strip().split()[-1]


def case_files_lockstep(bins, src, work):
    hil_check.setup_netns()
    cfg = paper(src, "s1")
    tf = 20
    wall, st = hil_check.run_pair(bins, work, "lockstep", "fig3", tf, emu_extra=["--config", cfg],
                                  fw_extra=["--config", cfg])  # --scenario fig3 first: the file must override it all
    fw_out, emu_out = hil_check.LAST_OUTPUT
    if st["cycles_run"] != tf * 50 or st["lockstep_timeouts"] != 0:
        fail("cycles %d, lockstep timeouts %d" % (st["cycles_run"], st["lockstep_timeouts"]))
    want = fingerprint_of(bins, ["--scenario", "s1"])
    if st["config_fingerprint"] != want or fingerprint_of(bins, ["--config", cfg]) != want:
        fail("stats config_fingerprint %s, expected %s" % (st["config_fingerprint"], want))
    if ("fingerprint " + want) not in fw_out:
        fail("the startup summary lacks the fingerprint:\n" + fw_out)
    fw_rows = hil_check.read_csv(os.path.join(work, "firmware.csv"))
    if {r["config_crc32"] for r in fw_rows} != {str(int(want, 16))}:
        fail("firmware.csv config_crc32 column is not %d" % int(want, 16))
    if "not the same robot configuration" in emu_out:
        fail("the emulator warned about a fingerprint mismatch:\n" + emu_out)
    out = merge(bins, work, 0.02)
    sim = os.path.join(work, "sim")
    run([bins.sim, "--scenario", "s1", "--tf", str(tf), "--wire-quantisation", "--out", sim, "--quiet"])
    for f in ("log.csv", "metrics.json"):
        same_files(os.path.join(out, f), os.path.join(sim, f), "lockstep via files vs built-in wmr-sim " + f)
    print("OK: %d rows of a lockstep run through configs/paper/s1.ini identical to the built-in wmr-sim path "
          "(fingerprint %s everywhere; wall %.2f s)" % (len(fw_rows), want, wall))


def final_error(log_csv, window_s):
    rows = list(csv.DictReader(open(log_csv)))
    tf = float(rows[-1]["t_s"])
    tail = [math.hypot(float(r["e1_m"]), float(r["e2_m"])) for r in rows if float(r["t_s"]) >= tf - window_s]
    return rows, max(tail)


def case_rates_sim(bins, src, work):
    tf = 60
    at = {}  # rate -> {t rounded to 1 ms: |e|}
    for rate in (20, 50, 100, 200):
        out = os.path.join(work, "rate%d" % rate)
        run([bins.sim, "--config", paper(src, "fig3"), "--set", "rate_hz=%d" % rate, "--set",
             "x0_m=3.5", "--set", "y0_m=7.5", "--set", "phi0_rad=0.46", "--tf", str(tf), "--out", out, "--quiet"])
        rows, e_tail = final_error(os.path.join(out, "log.csv"), 10.0)
        at[rate] = {round(float(r["t_s"]), 3): math.hypot(float(r["e1_m"]), float(r["e2_m"])) for r in rows}
        if len(rows) != tf * rate:
            fail("%d Hz: %d rows, expected %d" % (rate, len(rows), tf * rate))
        if abs(float(rows[1]["t_s"]) - 1.0 / rate) > 1e-12 or abs(float(rows[-1]["t_s"]) - (tf * rate - 1) / rate) > 1e-9:
            fail("%d Hz: t_k is not k / rate (t_1 = %s, last %s)" % (rate, rows[1]["t_s"], rows[-1]["t_s"]))
        e0 = math.hypot(float(rows[0]["e1_m"]), float(rows[0]["e2_m"]))
        if not e_tail < 0.1:
            fail("%d Hz: tracking error over the last 10 s up to %.4f m (from %.3f m)" % (rate, e_tail, e0))
        m = json.load(open(os.path.join(out, "metrics.json")))
        print("ok: %3d Hz: %5d rows, |e| %.3f m -> max %.4f m over the last 10 s; e_final %.4f %.4f m" %
              (rate, len(rows), e0, e_tail, m["e_final"][0], m["e_final"][1]))
    common = [t for t in sorted(at[20]) if all(t in at[r] for r in at)]  # every 0.1 s
    if len(common) < 500:
        fail("only %d common sample times" % len(common))
    worst = max(abs(at[r][t] - at[20][t]) for r in (50, 100, 200) for t in common)
    if not worst < 0.01:
        fail("the rates disagree: |e| differs by up to %.4f m from the 20 Hz run" % worst)
    print("ok: 20/50/100/200 Hz agree within %.4f m at the %d common sample times" % (worst, len(common)))
    print("OK")


def case_rates_lockstep(bins, src, work):
    hil_check.setup_netns()
    tf = 60
    for rate in (20, 200):
        w = os.path.join(work, "rate%d" % rate)
        os.makedirs(w, exist_ok=True)
        cfg = os.path.join(w, "robot.ini")
        with open(paper(src, "fig3")) as f:
            text = f.read().replace("rate_hz = 50 ", "rate_hz = %d " % rate)
        with open(cfg, "w") as f:
            f.write(text)
        args = ["--config", cfg]
        wall, st = hil_check.run_pair(bins, w, "lockstep", "fig3", tf,
                                      emu_extra=args + ["--initial-pose", NEAR_POSE], fw_extra=args)
        if st["cycles_run"] != tf * rate or st["lockstep_timeouts"] != 0 or st["rate_hz"] != rate:
            fail("%d Hz: cycles %d (expected %d), lockstep timeouts %d, rate %d" % (
                rate, st["cycles_run"], tf * rate, st["lockstep_timeouts"], st["rate_hz"]))
        out = merge(bins, w, 1.0 / rate)
        sim = os.path.join(w, "sim")
        run([bins.sim, "--config", cfg, "--set", "x0_m=3.5", "--set", "y0_m=7.5", "--set", "phi0_rad=0.46",
             "--tf", str(tf), "--wire-quantisation", "--out", sim, "--quiet"])
        for f in ("log.csv", "metrics.json"):
            same_files(os.path.join(out, f), os.path.join(sim, f), "%d Hz lockstep vs wmr-sim %s" % (rate, f))
        rows, e_tail = final_error(os.path.join(out, "log.csv"), 10.0)
        if not e_tail < 0.1:
            fail("%d Hz lockstep: tracking error over the last 10 s up to %.4f m" % (rate, e_tail))
        print("ok: %d Hz lockstep: %d cycles, identical to wmr-sim --wire-quantisation, max |e| %.4f m over the "
              "last 10 s, fault entries %d (wall %.2f s)" % (rate, st["cycles_run"], e_tail, st["fault_entries"], wall))
    print("OK")


def case_mismatch(bins, src, work):
    hil_check.setup_netns()
    emu_stats = os.path.join(work, "emulator_stats.json")
    wall, st = hil_check.run_pair(bins, work, "lockstep", "s1", 6, emu_extra=["--stats", emu_stats],
                                  fw_extra=["--set", "sofbc_nu=0.5"])
    fw_out, emu_out = hil_check.LAST_OUTPUT
    warnings = [l for l in emu_out.splitlines() if "not the same robot configuration" in l]
    if len(warnings) != 1:
        fail("expected one warning line from the emulator, got %d:\n%s" % (len(warnings), emu_out))
    es = json.load(open(emu_stats))
    # cycle 0 and every 250 cycles: 6 s at 50 Hz = 300 cycles -> cycles 0 and 250
    if es["config_fingerprints"] != 2 or es["config_fingerprint_mismatches"] != 2:
        fail("emulator stats: %d fingerprint frames, %d mismatches (expected 2, 2)" % (
            es["config_fingerprints"], es["config_fingerprint_mismatches"]))
    if es["last_config_fingerprint"] != st["config_fingerprint"]:
        fail("the emulator saw %s, the firmware says %s" % (es["last_config_fingerprint"], st["config_fingerprint"]))
    print("ok: " + warnings[0])
    # The same run with the same configuration on both sides: no warning, no mismatch.
    same = os.path.join(work, "same")
    os.makedirs(same, exist_ok=True)
    hil_check.run_pair(bins, same, "lockstep", "s1", 6, emu_extra=["--stats", emu_stats])
    es = json.load(open(emu_stats))
    if es["config_fingerprint_mismatches"] != 0 or es["config_fingerprints"] != 2:
        fail("same configuration: %d mismatches of %d" % (es["config_fingerprint_mismatches"], es["config_fingerprints"]))
    # wmr-replay --through-firmware: a recorded ConfigFingerprint of another configuration is warned about.
    log = os.path.join(work, "fp.log")
    crc = int(st["config_fingerprint"], 16)
    data = crc.to_bytes(4, "little") + (50).to_bytes(2, "little")
    with open(log, "w") as f:
        f.write("(1700000000.000000) vcan0 382#%s\n" % data.hex().upper())
    replay = os.path.join(os.path.dirname(bins.sim), "..", "tools", "replay", "wmr-replay")
    r = subprocess.run([replay, "--through-firmware", log], capture_output=True, text=True, timeout=60)
    lines = [l for l in r.stderr.splitlines() if "not the same robot configuration" in l]
    if len(lines) != 1 or st["config_fingerprint"] not in lines[0]:
        fail("wmr-replay --through-firmware did not warn once: %r" % r.stderr)
    r = subprocess.run([replay, "--through-firmware", log, "--set", "sofbc_nu=0.5"], capture_output=True, text=True,
                       timeout=60)
    if "not the same robot configuration" in r.stderr:
        fail("wmr-replay warned although its configuration is the recorded one: %r" % r.stderr)
    print("ok: wmr-replay: " + lines[0])
    print("OK")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("case", choices=["files-sim", "files-lockstep", "rates-sim", "rates-lockstep", "mismatch"])
    ap.add_argument("--bin-dir", required=True)
    ap.add_argument("--src", required=True)
    ap.add_argument("--work", required=True)
    a = ap.parse_args()
    os.makedirs(a.work, exist_ok=True)
    bins = hil_check.Bins(a.bin_dir)
    {"files-sim": case_files_sim, "files-lockstep": case_files_lockstep, "rates-sim": case_rates_sim,
     "rates-lockstep": case_rates_lockstep, "mismatch": case_mismatch}[a.case](bins, a.src, a.work)


if __name__ == "__main__":
    main()
