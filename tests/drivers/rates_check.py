#!/usr/bin/env python3
"""A driver profile at every loop rate, in lockstep over UDP, through scripts/run-main.sh --config FILE with the
profile and the rate set in the file (not on the command line).

usage: rates_check.py PROFILE --root DIR --bin-dir DIR --work DIR [--rates 20,50,100,200,500]
                      [--pose-source external|odometry]

For each rate: a configuration file ([loop] rate_hz, duration_s 3, [drivers] profile = PROFILE); run-main
(lockstep, Scenario 1 defaults) must exit 0; the firmware reaches supervisor RUN and never FAULT (cia402:
the 30-SDO start-up, the controlword walk, the drives' heartbeat times derived from the rate; vesc: the
statuses at the rate); the firmware ran rate * 3 cycles; and run-main's comparison with wmr-sim follows
the profile in the file: log.csv and metrics.json are identical byte for byte to wmr-sim's for the same
profile (native: wmr-sim's closed loop with the native wire's quantisation; vesc, cia402: wmr-sim's
in-process pair, sim/node/inprocess_pair.hpp), every row from cycle 0 on, the start-up cycles included. Run
in a private network namespace (tests/replay/in_netns.sh). --pose-source odometry: the same on wheel odometry
([localisation] source = odometry, its start pose the plant's, no localisation node but for cia402, as
run-main runs it). Exit 0 ok, 1 a failed expectation.
"""
import argparse
import csv
import os
import subprocess
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "support"))
from netns_check import expect, private_netns  # noqa: E402

DURATION_S = 3
# Scenario 1's start pose (configs/paper/s1.ini [plant]): the odometry's initial pose.
S1_START = "initial_x_m = 50\ninitial_y_m = 20\ninitial_phi_rad = -3.141592653589793\n"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("profile", choices=["native", "vesc", "cia402"])
    ap.add_argument("--root", required=True)
    ap.add_argument("--bin-dir", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--rates", default="20,50,100,200,500")
    ap.add_argument("--pose-source", choices=["external", "odometry"], default="external")
    a = ap.parse_args()
    private_netns()
    os.makedirs(a.work, exist_ok=True)
    for rate in [int(r) for r in a.rates.split(",")]:
        cfg = os.path.join(a.work, f"{a.profile}_{rate}hz.ini")
        with open(cfg, "w", encoding="ascii") as fh:
            fh.write(f"[loop]\nrate_hz = {rate}\nduration_s = {DURATION_S}\n[drivers]\nprofile = {a.profile}\n")
            if a.pose_source == "odometry":
                fh.write("[localisation]\nsource = odometry\n" + S1_START)
        out = os.path.join(a.work, f"{a.profile}_{rate}hz")
        p = subprocess.run([os.path.join(a.root, "scripts/run-main.sh"), "--no-build", "--build-dir", a.bin_dir,
                            "--config", cfg, "--out", out, "--no-plots"], capture_output=True, text=True,
                           timeout=300)
        text = p.stdout + p.stderr
        expect(p.returncode == 0, f"{a.profile} at {rate} Hz: run-main exit 0 (got {p.returncode})\n{text[-1500:]}")
        with open(os.path.join(out, "firmware.csv"), encoding="ascii") as fh:
            rows = list(csv.DictReader(fh))
        expect(len(rows) == rate * DURATION_S, f"{a.profile} at {rate} Hz: {len(rows)} cycles (= {rate * DURATION_S})")
        run = [int(r["k"]) for r in rows if r["sup_state"] == "1"]
        fault = [int(r["k"]) for r in rows if r["sup_state"] == "2"]
        expect(run and not fault, f"{a.profile} at {rate} Hz: supervisor RUN from cycle {run[0] if run else None}, "
                                  f"never FAULT ({fault[:3]})")
        expect("log.csv identical to wmr-sim" in text and "metrics.json identical to wmr-sim" in text
               and "DIFFERS" not in text, f"{a.profile} at {rate} Hz: log.csv and metrics.json identical to wmr-sim")
        with open(os.path.join(out, "log.csv"), "rb") as fa, open(os.path.join(out, "sim", "log.csv"), "rb") as fb:
            la, lb = fa.read(), fb.read()
        if a.pose_source == "odometry":
            expect("pose source odometry" in text, f"{a.profile} at {rate} Hz: the firmware ran on odometry")
            with open(os.path.join(out, "metrics.json"), encoding="ascii") as fh:
                expect('"odometry_drift_max_m"' in fh.read(), f"{a.profile} at {rate} Hz: metrics.json has the drift")
        rows_log = la.count(b"\n") - 1
        expect(la == lb and rows_log == rate * DURATION_S,
               f"{a.profile} at {rate} Hz: {rows_log} rows, byte-identical to wmr-sim's")
    return 0


if __name__ == "__main__":
    sys.exit(main())
