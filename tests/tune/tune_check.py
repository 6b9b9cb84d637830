#!/usr/bin/python3
"""wmr-tune checks (label tune), each a few seconds: a 4-run, 30 s campaign spec and a 12-evaluation budget.

usage: tune_check.py --tune BIN --campaign BIN --sim BIN --work DIR CHECK
CHECK: determinism | common_random_numbers | constraints | small_budget | bad_input
"""
import argparse
import csv
import math
import os
import shutil
import subprocess
import sys

SPEC = """[campaign]
runs = 4
seed = 7
scenario = s1
tf_s = 30
controllers = sofbc
tol_m = 30
window_s = 10
{extra}
[perturb]
mc_kg_factor = uniform(0.7, 1.3)
noise_sigma_m = uniform(0, 0.01)
delay_cycles = uniform(0, 1)
"""
FAILED = []


def check(cond, what):
    print(("ok: " if cond else "FAIL: ") + what)
    if not cond:
        FAILED.append(what)


def run(cmd, expect=0):
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    if p.returncode != expect:
        print(p.stdout, p.stderr)
        check(False, f"{' '.join(cmd)}: exit {p.returncode}, expected {expect}")
    return p


def read(path):
    with open(path, "rb") as f:
        return f.read()


def spec(a, name="spec.ini", extra=""):
    path = os.path.join(a.work, name)
    with open(path, "w") as f:
        f.write(SPEC.format(extra=extra))
    return path


def fresh(a, name):
    d = os.path.join(a.work, name)
    shutil.rmtree(d, ignore_errors=True)
    return d


def rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def tune(a, s, out, *extra):
    return run([a.tune, s, "--out", out, "--budget", "12", "--no-progress", *extra])


def check_determinism(a):
    s = spec(a)
    outs = []
    for name, j in (("d1", "2"), ("d2", "2"), ("d3", "1")):
        d = fresh(a, name)
        tune(a, s, d, "-j", j)
        outs.append(d)
    for f in ("tuned.ini", "progress.csv", "runs_before.csv", "runs_after.csv"):
        check(read(os.path.join(outs[0], f)) == read(os.path.join(outs[1], f)), f"same seed twice: {f} identical")
        check(read(os.path.join(outs[0], f)) == read(os.path.join(outs[2], f)), f"-j 2 and -j 1: {f} identical")
    prog = rows(os.path.join(outs[0], "progress.csv"))
    check(len(prog) == 12, f"12 evaluations logged ({len(prog)})")
    check(min(float(r["objective"]) for r in prog) < float(prog[0]["objective"]), "the objective improved on the start")
    # Another seed: other draws, another path.
    d = fresh(a, "d4")
    s2 = spec(a, "spec2.ini").replace("spec2", "spec2")
    with open(s2) as f:
        t = f.read().replace("seed = 7", "seed = 8")
    with open(s2, "w") as f:
        f.write(t)
    tune(a, s2, d)
    check(read(os.path.join(d, "progress.csv")) != read(os.path.join(outs[0], "progress.csv")), "another seed, another run")


def check_common_random_numbers(a):
    # The tuner's per-run figures for the starting gains are the campaign engine's runs 0..3 of the same spec
    # (the same draws, the same numbers); the first evaluation is the start, and re-evaluating the start at
    # the end (runs_before.csv) gives the same objective: every candidate sees the same draws.
    s = spec(a)
    d = fresh(a, "crn")
    tune(a, s, d)
    c = fresh(a, "crn_campaign")
    run([a.campaign, s, "--out", c])
    camp = rows(os.path.join(c, "runs.csv"))
    before = rows(os.path.join(d, "runs_before.csv"))
    check(len(camp) == len(before) == 4, "four runs each")
    for x, y in zip(camp, before):
        check(float(x["e_window_m"]) == float(y["e_window_m"]), f"run {x['run']}: e_window_m equals wmr-campaign's")
        check(float(x["u_window_peak_V"]) == float(y["u_window_peak_V"]), f"run {x['run']}: u_window equals wmr-campaign's")
    prog = rows(os.path.join(d, "progress.csv"))
    ew = sorted(float(r["e_window_m"]) for r in before)
    pos = 0.95 * (len(ew) - 1)
    i = math.floor(pos)
    p95 = ew[i] + (ew[i + 1] - ew[i]) * (pos - i)
    check(abs(float(prog[0]["p95_e_window_m"]) - p95) <= 1e-12, "evaluation 1 = the start on the same draws")
    with open(os.path.join(d, "report.md")) as f:
        rep = f.read()
    check("holdout" in rep and "seed 7" in rep, "the report names the tuning seed and the holdout")


def check_constraints(a):
    # Every candidate lies in the log box [x0 / 10, 10 x0]; a command limit of 2 V makes the limit penalty
    # active and its value for the tuned gains is what their runs say; tuned.ini is a configuration every
    # program reads (wmr-sim --config --check-config).
    s = spec(a, extra="command_limit_V = 2")
    d = fresh(a, "cons")
    tune(a, s, d)
    start = {"k1": 50, "k2": 100, "lambda": 2.2, "kd": 10}
    prog = rows(os.path.join(d, "progress.csv"))
    for r in prog:
        for k, v in start.items():
            x = float(r[k])
            check(v / 10 * (1 - 1e-9) <= x <= v * 10 * (1 + 1e-9), f"eval {r['eval']}: {k} = {x} inside [{v / 10}, {v * 10}]")
    best = min(prog, key=lambda r: float(r["objective"]))
    check(float(prog[0]["limit_excess"]) > 0, "the start exceeds a 2 V limit: the penalty is active")
    check(float(best["objective"]) <= float(prog[0]["objective"]), "the tuned gains are no worse than the start")
    # The penalty of the tuned gains, recomputed from their per-run figures: mean of max(0, u_window / 2 V - 1).
    after = rows(os.path.join(d, "runs_after.csv"))
    excess = sum(max(0.0, float(r["u_window_peak_V"]) / 2.0 - 1.0) for r in after) / len(after)
    check(abs(excess - float(best["limit_excess"])) <= 1e-12 * max(1.0, excess),
          f"limit penalty of the tuned gains {best['limit_excess']} == recomputed {excess}")
    sat = sum(float(r["saturated_fraction"]) for r in after) / len(after)
    check(abs(sat - float(best["saturated_fraction"])) <= 1e-12, "saturated-time penalty recomputed")
    run([a.sim, "--config", os.path.join(d, "tuned.ini"), "--check-config"])
    with open(os.path.join(d, "tuned.ini")) as f:
        t = f.read()
    check(f"sofbc_K1 = {float(best['k1']):.17g}".split(".")[0] in t, "tuned.ini carries the tuned K1")


def check_small_budget(a):
    s = spec(a)
    for b in ("9", "1"):
        p = run([a.tune, s, "--out", fresh(a, "small"), "--budget", b], expect=2)
        err = p.stderr.strip()
        check("--budget" in err and "too small" in err and "\n" not in err, f"--budget {b}: one line naming it: {err!r}")
        check(not os.path.exists(os.path.join(a.work, "small", "tuned.ini")), f"--budget {b}: no output")


def check_bad_input(a):
    s = spec(a)
    out = fresh(a, "bad")
    for args, word in ((["--budget", "x"], "--budget"), (["--budget", "12.5"], "--budget"), (["--runs", "0"], "--runs"),
                       (["--holdout-runs", "-1"], "--holdout-runs"), (["-j", "0"], "-j"), (["--bogus"], "unknown option"),
                       (["--controller", "lqr"], "--controller")):
        p = run([a.tune, s, "--out", out, *args], expect=2)
        err = p.stderr.strip()
        check(word in err and "\n" not in err, f"{args}: exit 2, one line naming {word}: {err!r}")
    p = run([a.tune, "--out", out], expect=2)
    check("SPEC" in p.stderr, "no SPEC: exit 2")
    bad = os.path.join(a.work, "bad.ini")
    with open(bad, "w") as f:
        f.write("[campaign]\nruns = 2\n[perturb]\nmc_kg = uniform(5, 1)\n")
    p = run([a.tune, bad, "--out", out], expect=2)
    check(p.stderr.startswith(f"{bad}:4: "), f"a spec error names the line: {p.stderr.strip()!r}")
    check(not os.path.exists(os.path.join(out, "tuned.ini")), "bad input: no output")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--tune", required=True)
    ap.add_argument("--campaign", required=True)
    ap.add_argument("--sim", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("check", choices=["determinism", "common_random_numbers", "constraints", "small_budget", "bad_input"])
    a = ap.parse_args()
    a.work = os.path.join(a.work, a.check)
    os.makedirs(a.work, exist_ok=True)
    globals()["check_" + a.check](a)
    if FAILED:
        print(f"{len(FAILED)} check(s) failed")
        sys.exit(1)


if __name__ == "__main__":
    main()
