#!/usr/bin/env python3
"""metrics.json is what log.csv says: runs wmr-sim for a scenario and controller, loads metrics.json with
a strict JSON parser (no NaN/Infinity) and recomputes EVERY metric from log.csv (Eqs. 57-58, Table III's
convention, e_M, e_f over the last 5 s, u_peak, saturated share, T_f), in the order the C++ sums them.

  metrics_check.py --sim WMR_SIM --work DIR [--tf S] SCENARIO:CONTROLLER...

Exit 0 when every metric matches to 1e-12 relative, 1 otherwise (one line per mismatch).
"""
import argparse
import csv
import math
import os
import subprocess
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "support"))
import json_strict  # noqa: E402

DT_S = 0.02          # wmr-sim's control period
U_MAX_V = 24.0       # the drivers' saturation (PlantParams::u_max_V)
FINAL_WINDOW_S = 5.0  # e_f: max |e| over the last 5 s
REL_TOL = 1e-12

KEYS = ["rms_e", "rms_u", "rms_u_sat", "rms_e_table3", "rms_u_table3", "rms_u_sat_table3", "e_max", "e_final",
        "u_peak", "saturated_fraction", "t_final"]
# The bad-gain flags and the numbers behind them (sim/online_metrics.hpp BadGainRules): present, typed, and
# none of them raised for the paper's scenarios.
BAD_GAIN_FLAGS = ["diverged", "chatter_at_limit", "estimate_runaway"]
BAD_GAIN_NUMBERS = ["error_at_settle_m", "error_max_after_settle_m", "divergence_bound_m",
                    "chatter_sign_changes_per_s", "estimate_at_settle", "estimate_final"]


def recompute(rows):
    """The metrics of sim/closed_loop.cpp compute_metrics(), from the log's columns."""
    n = len(rows)
    if n == 0:
        zero = [0.0, 0.0]
        return {k: (0.0 if k in ("saturated_fraction", "t_final") else list(zero)) for k in KEYS}
    tf = n * DT_S
    se, su, sus = [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]
    e_max, e_final, u_peak = [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]
    saturated = 0
    for r in rows:
        e = (r["e1_m"], r["e2_m"])
        ua = (r["u_a1_V"], r["u_a2_V"])
        uas = (r["u_as1_V"], r["u_as2_V"])
        for j in range(2):
            se[j] += e[j] * e[j]
            su[j] += ua[j] * ua[j]
            sus[j] += uas[j] * uas[j]
            e_max[j] = max(e_max[j], abs(e[j]))
            u_peak[j] = max(u_peak[j], abs(ua[j]))
            if r["t_s"] >= tf - FINAL_WINDOW_S - 1e-9:
                e_final[j] = max(e_final[j], abs(e[j]))
        if max(abs(ua[0]), abs(ua[1])) > U_MAX_V:
            saturated += 1
    k = DT_S / tf
    return {
        "rms_e": [math.sqrt(x * k) for x in se],
        "rms_u": [math.sqrt(x * k) for x in su],
        "rms_u_sat": [math.sqrt(x * k) for x in sus],
        "rms_e_table3": [math.sqrt(x / tf) for x in se],
        "rms_u_table3": [math.sqrt(x / tf) for x in su],
        "rms_u_sat_table3": [math.sqrt(x / tf) for x in sus],
        "e_max": e_max,
        "e_final": e_final,
        "u_peak": u_peak,
        "saturated_fraction": saturated / n,
        "t_final": tf,
    }


def read_log(path):
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        rows = []
        for line in reader:
            row = {}
            for key, val in line.items():
                x = float(val)
                if not math.isfinite(x):
                    raise ValueError(f"{path}: {key} = {val} is not finite")
                row[key] = x
            rows.append(row)
    return rows


def close(a, b):
    return a == b or math.isclose(a, b, rel_tol=REL_TOL, abs_tol=0.0)


def compare(label, got, want):
    bad = []
    all_keys = KEYS + BAD_GAIN_FLAGS + BAD_GAIN_NUMBERS
    if sorted(got.keys()) != sorted(all_keys):
        bad.append(f"{label}: keys {sorted(got.keys())} != {sorted(all_keys)}")
        return bad
    # The SOFBC raises none of them in the paper's scenarios; the OFBC does not diverge either, but in
    # Scenario 2 it chatters at the 24 V limit and its estimates run away (the paper's point against it).
    for key in BAD_GAIN_FLAGS:
        if not isinstance(got[key], bool):
            bad.append(f"{label}: {key} = {got[key]!r} is not a boolean")
        elif got[key] and (label.endswith(":sofbc") or key == "diverged"):
            bad.append(f"{label}: {key} = {got[key]!r} (a paper scenario must not raise it)")
    for key in BAD_GAIN_NUMBERS:
        if not isinstance(got[key], (int, float)) or isinstance(got[key], bool):
            bad.append(f"{label}: {key} = {got[key]!r} is not a number")
    for key in KEYS:
        g, w = got[key], want[key]
        if isinstance(w, list):
            if not isinstance(g, list) or len(g) != 2:
                bad.append(f"{label}: {key} = {g!r} is not a pair")
                continue
            for j in range(2):
                if not isinstance(g[j], (int, float)) or not close(float(g[j]), w[j]):
                    bad.append(f"{label}: {key}[{j}] = {g[j]!r} but log.csv gives {w[j]!r}")
        elif not isinstance(g, (int, float)) or not close(float(g), w):
            bad.append(f"{label}: {key} = {g!r} but log.csv gives {w!r}")
    return bad


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sim", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--tf", help="run length (default: the scenario's own)")
    ap.add_argument("cases", nargs="+", help="SCENARIO:CONTROLLER")
    a = ap.parse_args()
    failures = []
    for case in a.cases:
        scenario, controller = case.split(":")
        out = os.path.join(a.work, f"{scenario}-{controller}")
        cmd = [a.sim, "--scenario", scenario, "--controller", controller, "--quiet", "--out", out]
        if a.tf:
            cmd += ["--tf", a.tf]
        subprocess.run(cmd, check=True)
        metrics = json_strict.load(os.path.join(out, "metrics.json"))
        rows = read_log(os.path.join(out, "log.csv"))
        bad = compare(case, metrics, recompute(rows))
        failures += bad
        print(f"{case}: {len(rows)} rows, {len(KEYS)} metrics {'ok' if not bad else 'MISMATCH'}"
              f" (rms_e_table3 {metrics['rms_e_table3']}, u_peak {metrics['u_peak']})")
    for f in failures:
        print("FAIL:", f)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
