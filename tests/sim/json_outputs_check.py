#!/usr/bin/env python3
"""Every JSON file the programs write loads with a strict JSON parser (tests/support/json_strict.py: no
NaN/Infinity, no duplicate keys), on a normal and on edge inputs:

  wmr-sim        fig3 10 s; one control period (1 row)
  wmr-hil-log    a 500-row plant.csv; a 5-row plant.csv; a header-only plant.csv (if it succeeds)
  wmr-firmware   --stats after 5 and after 1 real-time cycles (UDP bus in a private netns); a --stats path that
                 cannot be written must fail the program (exit != 0), never "ok"

  json_outputs_check.py --bin-dir BUILD_DIR --work DIR
"""
import argparse
import csv
import os
import shutil
import subprocess
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "support"))
import json_strict  # noqa: E402

failures = []


def fail(msg):
    print("FAIL:", msg)
    failures.append(msg)


def check_json(path, what, expect=None):
    try:
        doc = json_strict.load(path)
    except (OSError, json_strict.StrictJsonError) as e:
        fail(f"{what}: {e}")
        return None
    if expect is not None:
        expect(doc, what)
    print(f"ok: {what}: {os.path.basename(path)} is strict JSON")
    return doc


def run(cmd, what, expect_rc=0):
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    ok = p.returncode == expect_rc
    if not ok:
        fail(f"{what}: exit {p.returncode} ({' '.join(cmd)})\n{p.stdout}{p.stderr}")
    return p


def all_finite_metrics(doc, what):
    # Normal and edge runs have no NaN anywhere, so no metric may be null either.
    for k, v in doc.items():
        vals = v if isinstance(v, list) else [v]
        if any(x is None for x in vals):
            fail(f"{what}: {k} is null")


def empty_run_metrics(doc, what):
    # An empty run's metrics are all 0 (sim/closed_loop.hpp Metrics).
    for k, v in doc.items():
        vals = v if isinstance(v, list) else [v]
        if any(x != 0 for x in vals):
            fail(f"{what}: {k} = {v}, an empty run's metrics are 0")


# wmr-firmware runs on the UDP bus inside a private network namespace (never the host network): lo up,
# multicast routed to lo; nothing answers, the motors stay off.
BUS = "udp:239.74.163.2"
NETNS = ["unshare", "-n", "sh", "-c", "ip link set lo up && ip route add 224.0.0.0/4 dev lo && exec \"$0\" \"$@\""]

PLANT_HEADER = ["k", "t_s", "x0_m", "y0_m", "phi_rad", "v1_mps", "v2_radps", "y1_true_m", "y2_true_m", "yd1_m",
                "yd2_m", "e1_m", "e2_m", "u_cmd1_V", "u_cmd2_V", "u_as1_V", "u_as2_V", "pose_sent", "status_r",
                "status_l", "estop"]


def write_plant_csv(sim_log, path, n_rows):
    """A plant.csv (wmr-emulator's format) made from the first n_rows of a wmr-sim log."""
    with open(sim_log, newline="") as f:
        rows = list(csv.DictReader(f))[:n_rows]
    with open(path, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(PLANT_HEADER)
        for k, r in enumerate(rows):
            w.writerow([k, r["t_s"], r["x0_m"], r["y0_m"], r["phi_rad"], r["v1_mps"], r["v2_radps"], r["y1_m"],
                        r["y2_m"], r["yd1_m"], r["yd2_m"], r["e1_m"], r["e2_m"], r["u_a1_V"], r["u_a2_V"],
                        r["u_as1_V"], r["u_as2_V"], 1, 0, 0, 0])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin-dir", required=True)
    ap.add_argument("--work", required=True)
    a = ap.parse_args()
    sim = os.path.join(a.bin_dir, "sim", "wmr-sim")
    hil = os.path.join(a.bin_dir, "sim", "node", "wmr-hil-log")
    fw = os.path.join(a.bin_dir, "firmware", "runtime", "wmr-firmware")
    shutil.rmtree(a.work, ignore_errors=True)
    os.makedirs(a.work)

    # wmr-sim
    normal = os.path.join(a.work, "sim-normal")
    run([sim, "--scenario", "fig3", "--controller", "sofbc", "--tf", "10", "--quiet", "--out", normal], "wmr-sim 10 s")
    check_json(os.path.join(normal, "metrics.json"), "wmr-sim fig3 10 s", all_finite_metrics)
    one = os.path.join(a.work, "sim-one-row")
    run([sim, "--scenario", "s1", "--controller", "ofbc", "--tf", "0.02", "--quiet", "--out", one], "wmr-sim 1 row")
    check_json(os.path.join(one, "metrics.json"), "wmr-sim one row", all_finite_metrics)
    # (An empty run cannot be asked for on the command line: --tf >= 0.02; wmr-hil-log's header-only plant.csv
    # below and ClosedLoop.EmptyRunMetricsAreZero cover it.)

    # wmr-hil-log
    for n, label in ((500, "500-row"), (5, "5-row")):
        plant = os.path.join(a.work, f"plant-{n}.csv")
        write_plant_csv(os.path.join(normal, "log.csv"), plant, n)
        out = os.path.join(a.work, f"hil-{n}")
        run([hil, "--plant", plant, "--out", out], f"wmr-hil-log {label}")
        check_json(os.path.join(out, "metrics.json"), f"wmr-hil-log {label} plant.csv", all_finite_metrics)
    plant0 = os.path.join(a.work, "plant-0.csv")
    write_plant_csv(os.path.join(normal, "log.csv"), plant0, 0)
    out0 = os.path.join(a.work, "hil-0")
    p = subprocess.run([hil, "--plant", plant0, "--out", out0], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if p.returncode == 0:
        check_json(os.path.join(out0, "metrics.json"), "wmr-hil-log header-only plant.csv", empty_run_metrics)
    else:
        print(f"ok: wmr-hil-log header-only plant.csv refused (exit {p.returncode}): {p.stderr.strip()}")

    # wmr-firmware --stats (real time on the in-process loopback bus: nothing answers, the motors stay off)
    for cycles in (5, 1):
        stats = os.path.join(a.work, f"firmware-{cycles}.json")

        def stats_ok(doc, what, cycles=cycles):
            # Real time on a loaded machine may miss (skip) cycles: no timing in pass/fail, only bounds.
            run_n = doc.get("cycles_run")
            if not isinstance(run_n, int) or not 1 <= run_n <= cycles:
                fail(f"{what}: cycles_run {run_n} not in [1, {cycles}]")
            if doc.get("commands_enabled") != 0:
                fail(f"{what}: commands_enabled {doc.get('commands_enabled')} without any plant")
            for h in ("exec_time", "period_jitter", "wake_latency"):
                if not isinstance(doc.get(h), dict) or doc[h].get("count") is None:
                    fail(f"{what}: {h} missing")
        # Nothing answers: the run never drove, exit 4 (hal/util/exit_status.hpp kExitNeverDrove).
        run(NETNS + [fw, "--bus", BUS, "--cycles", str(cycles), "--stats", stats, "--quiet"], f"wmr-firmware {cycles} cycles",
            expect_rc=4)
        check_json(stats, f"wmr-firmware --stats, {cycles} cycles", stats_ok)
    bad_path = os.path.join(a.work, "no-such-dir", "stats.json")
    run(NETNS + [fw, "--bus", BUS, "--cycles", "1", "--stats", bad_path, "--quiet"], "wmr-firmware unwritable --stats",
        expect_rc=1)
    if not failures:
        print("ok: wmr-firmware fails when --stats cannot be written")

    print(f"{len(failures)} failed" if failures else "all JSON outputs are strict JSON")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
