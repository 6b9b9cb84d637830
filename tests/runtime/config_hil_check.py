#!/usr/bin/python3
"""HIL check of a robot configuration (CTest labels config;hil): wmr-firmware and wmr-emulator as two
processes over the UDP bus in lockstep, both started with the same `--config FILE` (issue 11 item 6).

usage: config_hil_check.py CONFIG --bin-dir BUILD_DIR --work DIR [--tf S] [--e-final M] [--settle S] [--u-max V]

Run inside a private network namespace (CTest: `unshare -n`); the network set-up and the program lookup are
hil_check.py's. Checks:
  - both programs accept the file, the firmware reports the waypoint route and 0 infeasible segments;
  - the loop ran every cycle of the run without a lockstep timeout;
  - the tracking error |e| (true output - reference, from the emulator's plant log) stays below --e-final
    (default 0.1 m) from --settle s on (default 20 s) and over the last 5 s (Table III's e_f);
  - the two-process log equals the in-process `wmr-sim --config FILE --wire-quantisation` byte for byte.
"""
import argparse
import json
import math
import os
import shutil
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import hil_check  # noqa: E402
from hil_check import Bins, fail, read_csv, setup_netns  # noqa: E402

BUS = "udp:239.74.163.2"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("config")
    ap.add_argument("--bin-dir", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--tf", type=float, default=60.0)
    ap.add_argument("--rate-hz", type=int, default=50)
    ap.add_argument("--e-final", type=float, default=0.1)
    ap.add_argument("--settle", type=float, default=20.0)
    ap.add_argument("--u-max", type=float, default=12.0)
    a = ap.parse_args()
    setup_netns()
    bins = Bins(a.bin_dir)
    shutil.rmtree(a.work, ignore_errors=True)
    os.makedirs(a.work)
    w = a.work
    plant, fwlog, stats = (os.path.join(w, n) for n in ("plant.csv", "firmware.csv", "firmware_stats.json"))
    cfg = ["--config", a.config]
    emu_cmd = [bins.emu, "--bus", BUS, "--mode", "lockstep", "--tf", str(a.tf), "--log", plant,
               "--idle-timeout", "20"] + cfg
    fw_cmd = [bins.fw, "--bus", BUS, "--mode", "lockstep", "--tf", str(a.tf), "--log", fwlog, "--stats", stats] + cfg
    print("+ " + " ".join(emu_cmd))
    print("+ " + " ".join(fw_cmd))
    emu = subprocess.Popen(emu_cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    fw = subprocess.run(fw_cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=300)
    try:
        emu_out, _ = emu.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        emu.kill()
        emu_out, _ = emu.communicate()
        fail("emulator did not finish:\n" + emu_out)
    print(fw.stdout.strip())
    print(emu_out.strip())
    if fw.returncode != 0 or emu.returncode != 0:
        fail("wmr-firmware exited with %d, wmr-emulator with %d" % (fw.returncode, emu.returncode))
    if "waypoints: " not in fw.stdout or " 0 infeasible segments" not in fw.stdout:
        fail("the firmware did not report a feasible waypoint route")
    with open(stats) as f:
        st = json.load(f)
    cycles = round(a.tf * a.rate_hz)
    if st["cycles_run"] != cycles or st["lockstep_timeouts"] != 0:
        fail("cycles %d (expected %d), lockstep timeouts %d" % (st["cycles_run"], cycles, st["lockstep_timeouts"]))
    hil = os.path.join(w, "hil")
    subprocess.run([bins.hil, "--plant", plant, "--firmware", fwlog, "--out", hil, "--dt", repr(1.0 / a.rate_hz),
                    "--u-max", repr(a.u_max)], check=True)
    rows = read_csv(os.path.join(hil, "log.csv"))
    if len(rows) != cycles:
        fail("%d rows, expected %d" % (len(rows), cycles))
    e = [(float(r["t_s"]), math.hypot(float(r["e1_m"]), float(r["e2_m"]))) for r in rows]
    e0 = e[0][1]
    settled = max(x for t, x in e if t >= a.settle)
    final = max(x for t, x in e if t >= a.tf - 5.0)
    with open(os.path.join(hil, "metrics.json")) as f:
        m = json.load(f)
    print("|e(0)| %.3f m, max |e| from %.0f s %.4f m, over the last 5 s %.4f m; e_final %s m, rms_e_table3 %s m" % (
        e0, a.settle, settled, final, m["e_final"], m["rms_e_table3"]))
    if not (settled < a.e_final and final < a.e_final and max(m["e_final"]) < a.e_final):
        fail("did not converge below %.3f m" % a.e_final)
    if e0 < 2 * a.e_final:
        fail("the run starts too close to the route to show convergence (|e(0)| = %.3f m)" % e0)
    simdir = os.path.join(w, "sim")
    subprocess.run([bins.sim, "--tf", str(a.tf), "--wire-quantisation", "--out", simdir, "--quiet"] + cfg, check=True)
    x = open(os.path.join(hil, "log.csv")).read()
    y = open(os.path.join(simdir, "log.csv")).read()
    if x != y:
        xa, ya = x.splitlines(), y.splitlines()
        i = next((i for i, (p, q) in enumerate(zip(xa, ya)) if p != q), min(len(xa), len(ya)))
        fail("log.csv differs from wmr-sim --wire-quantisation at line %d" % (i + 1))
    print("OK: converged below %.3f m; %d rows identical to wmr-sim --config --wire-quantisation" % (a.e_final, len(rows)))


if __name__ == "__main__":
    main()
