#!/usr/bin/env python3
"""CTests of wmr-campaign (label campaign), one check per invocation:

  campaign_check.py --campaign BIN --sim BIN --work DIR CHECK
  CHECK: run_alone | jobs | shards | zero_spread | bad_specs | strict_outputs | merge_rejects

run_alone      run i alone (--run i) gives the row of run i inside the whole campaign, and its metrics.json
               holds the row's Table III values; its log.csv is the wmr-sim log format
jobs           -j 1, 2 and 4 write byte-identical runs.csv, summary.json, shard.ini
shards         --shard 0/3, 1/3, 2/3 merged (given in any order) == the whole campaign, byte for byte;
               contiguous selection is not used (index % N == I), checked from the rows
zero_spread    a spec whose perturbations have no spread (constants at the nominal values, uniform(a, a),
               normal(m, 0, ...)) reproduces wmr-sim --seed <noise_seed> exactly (log.csv and metrics.json
               bytes), and a real spread changes the metrics
bad_specs      unknown distribution / key / section, min > max, NaN, bad numbers, bad --shard: exit 2 and
               one line SPEC:LINE naming the problem
strict_outputs summary.json loads with tests/support/json_strict.py and agrees with runs.csv (read with
               python's csv): counts, success rate, Wilson interval, percentiles recomputed here
merge_rejects  merge refuses a missing shard, a shard given twice and shards of another campaign (exit 1)
bad_gains      the bad-gain flags of metrics.json (diverged, chatter_at_limit, estimate_runaway) per row of
               runs.csv (sim_diverged, chatter_at_limit, estimate_runaway) equal each run's own metrics.json
               (--run I), summary.json's bad_gains counts are their sums, and each flag is raised where it
               must be: the paper's OFBC chatters at the limit and its estimate runs away in Scenario 2, a
               small indoor robot with Lambda = 200 diverges, the SOFBC with the paper's gains raises none
Runs are short (T_f of a few seconds) so every check takes a second or two.
"""
import argparse
import csv
import math
import os
import shutil
import subprocess
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "support"))
import json_strict  # noqa: E402

SPEC = """# test campaign
[campaign]
runs = {runs}
seed = 4242
scenario = s1
tf_s = {tf}
controllers = sofbc, ofbc, soft
tol_m = 100

[gains.soft]
kind = sofbc
nu = 2

[perturb]
mc_kg_factor = uniform(0.7, 1.3)
ka1_factor = normal(1, 0.1, 0.7, 1.3)
r_m = uniform(0.098, 0.102)
noise_sigma_m = uniform(0, 0.01)
heading_noise_sigma_rad = uniform(0, 0.01)
delay_cycles = uniform(0, 2)
pose_loss_rate = 0.05
pose_loss_burst_cycles = uniform(1, 3)
command_step_V = uniform(0, 0.1)
x0_offset_m = uniform(-1, 1)
phi0_offset_rad = normal(0, 0.1, -0.3, 0.3)
"""

FAILED = []


def check(cond, what):
    if not cond:
        FAILED.append(what)
        print("FAIL:", what)


def run(cmd, expect=0):
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=240)
    if p.returncode != expect:
        print("command:", " ".join(cmd), "\nstdout:", p.stdout, "\nstderr:", p.stderr)
        raise SystemExit(f"exit {p.returncode}, expected {expect}")
    return p


def read(path):
    with open(path, "rb") as f:
        return f.read()


def write_spec(work, runs=9, tf=3, text=None):
    path = os.path.join(work, "spec.ini")
    with open(path, "w") as f:
        f.write(text if text is not None else SPEC.format(runs=runs, tf=tf))
    return path


def rows_of(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


FILES = ("runs.csv", "summary.json", "shard.ini")


def fresh(work, name):
    d = os.path.join(work, name)
    shutil.rmtree(d, ignore_errors=True)
    return d


def check_run_alone(a):
    spec = write_spec(a.work)
    whole = fresh(a.work, "whole")
    run([a.campaign, spec, "--out", whole, "-j", "2"])
    lines = read(os.path.join(whole, "runs.csv")).decode().splitlines()
    for i in (0, 5, 8):
        alone = fresh(a.work, f"alone{i}")
        run([a.campaign, spec, "--out", alone, "--run", str(i)])
        mine = read(os.path.join(alone, "runs.csv")).decode().splitlines()
        check(mine[0] == lines[0], "header of --run equals the campaign's")
        expected = [ln for ln in lines[1:] if ln.split(",")[0] == str(i)]
        check(len(expected) == 3 and mine[1:] == expected, f"run {i} alone == run {i} in the campaign")
        for r in rows_of(os.path.join(alone, "runs.csv")):
            m = json_strict.load(os.path.join(alone, r["controller"], "metrics.json"))
            check(float(r["e_final1_m"]) == m["e_final"][0] and float(r["rms_e2_table3_m"]) == m["rms_e_table3"][1],
                  f"run {i} {r['controller']}: metrics.json == its runs.csv row")
            log = rows_of(os.path.join(alone, r["controller"], "log.csv"))
            check(len(log) == round(3 / 0.02), f"run {i} {r['controller']}: full log ({len(log)} rows)")
    check(not os.path.exists(os.path.join(whole, "sofbc")), "no logs without --run")


def check_jobs(a):
    spec = write_spec(a.work, runs=10)
    outs = []
    for j in (1, 2, 4):
        d = fresh(a.work, f"j{j}")
        run([a.campaign, spec, "--out", d, "-j", str(j)])
        outs.append(d)
    for f in FILES:
        ref = read(os.path.join(outs[0], f))
        for d in outs[1:]:
            check(read(os.path.join(d, f)) == ref, f"{f}: -j 1 == {os.path.basename(d)}")
    rows = rows_of(os.path.join(outs[0], "runs.csv"))
    check([int(r["run"]) for r in rows] == [i for i in range(10) for _ in range(3)], "rows ordered by run index")
    check([r["controller"] for r in rows[:3]] == ["sofbc", "ofbc", "soft"], "then by controller, spec order")


def check_shards(a):
    spec = write_spec(a.work, runs=11)
    whole = fresh(a.work, "whole_s")
    run([a.campaign, spec, "--out", whole, "-j", "2"])
    shards = []
    for i in range(3):
        d = fresh(a.work, f"shard{i}")
        run([a.campaign, spec, "--out", d, "--shard", f"{i}/3", "-j", "1"])
        runs = sorted({int(r["run"]) for r in rows_of(os.path.join(d, "runs.csv"))})
        check(runs == list(range(i, 11, 3)), f"shard {i}/3 holds the runs with index % 3 == {i}: {runs}")
        shards.append(d)
    merged = fresh(a.work, "merged")
    run([a.campaign, "merge", "--out", merged, shards[2], shards[0], shards[1]])
    for f in FILES:
        check(read(os.path.join(merged, f)) == read(os.path.join(whole, f)), f"merged {f} == whole {f}")


def check_zero_spread(a):
    text = """[campaign]
runs = 4
seed = 99
scenario = s1
tf_s = 4
controllers = sofbc ofbc
[perturb]
mc_kg = uniform(10, 10)
ka1_factor = 1
viscous_friction_factor = normal(1, 0, 0.5, 1.5)
noise_sigma_m = constant(0.001)
delay_cycles = 0
pose_loss_rate = 0
command_step_V = 0
x0_offset_m = 0
"""
    spec = write_spec(a.work, text=text)
    d = fresh(a.work, "zero")
    run([a.campaign, spec, "--out", d, "--run", "3"])
    rows = rows_of(os.path.join(d, "runs.csv"))
    check(len(rows) == 2, "two controllers")
    for r in rows:
        sim_out = fresh(a.work, "zero_sim_" + r["controller"])
        run([a.sim, "--scenario", "s1", "--controller", r["controller"], "--tf", "4", "--seed", r["noise_seed"],
             "--out", sim_out, "--quiet"])
        for f in ("log.csv", "metrics.json"):
            check(read(os.path.join(sim_out, f)) == read(os.path.join(d, r["controller"], f)),
                  f"zero spread {r['controller']}: {f} == wmr-sim's")
    # One file for robot + mission + campaign: configs/paper/s1.ini (the robot configuration) with the
    # campaign sections appended gives the same runs as wmr-sim (the defaults are s1.ini's values).
    root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
    with open(os.path.join(root, "configs", "paper", "s1.ini")) as f:
        robot = f.read()
    spec = write_spec(a.work, text=robot + "\n[campaign]\nruns = 4\nseed = 99\ntf_s = 4\ncontrollers = sofbc ofbc\n")
    d1 = fresh(a.work, "robot_ini")
    run([a.campaign, spec, "--out", d1, "--run", "3"])
    for r in rows_of(os.path.join(d1, "runs.csv")):
        sim_out = os.path.join(a.work, "zero_sim_" + r["controller"])
        run([a.sim, "--scenario", "s1", "--controller", r["controller"], "--tf", "4", "--seed", r["noise_seed"],
             "--out", sim_out, "--quiet"])
        for f in ("log.csv", "metrics.json"):
            check(read(os.path.join(sim_out, f)) == read(os.path.join(d1, r["controller"], f)),
                  f"configs/paper/s1.ini + [campaign], {r['controller']}: {f} == wmr-sim's")
    # A robot key acts: [controller] sofbc_nu = 2 == a [gains.NAME] set with nu = 2, != nu = 1.
    base = "[campaign]\nruns = 2\nseed = 5\ntf_s = 4\ncontrollers = sofbc, g2\n[gains.g2]\nkind = sofbc\nnu = 2\n"
    spec = write_spec(a.work, text=base)
    dg = fresh(a.work, "gains")
    run([a.campaign, spec, "--out", dg])
    spec = write_spec(a.work, text=base.replace("controllers = sofbc, g2", "controllers = sofbc")
                      .replace("[gains.g2]\nkind = sofbc\nnu = 2\n", "") + "[controller]\nsofbc_nu = 2\n")
    dn = fresh(a.work, "nu2")
    run([a.campaign, spec, "--out", dn])
    g = {(r["run"], r["controller"]): r for r in rows_of(os.path.join(dg, "runs.csv"))}
    for r in rows_of(os.path.join(dn, "runs.csv")):
        check(r["rms_e1_table3_m"] == g[(r["run"], "g2")]["rms_e1_table3_m"], "[controller] sofbc_nu = 2 == [gains] nu = 2")
        check(r["rms_e1_table3_m"] != g[(r["run"], "sofbc")]["rms_e1_table3_m"], "nu = 2 != nu = 1")
    # And a spread really perturbs: the same run with mc_kg drawn differs from wmr-sim.
    spec = write_spec(a.work, text=text.replace("mc_kg = uniform(10, 10)", "mc_kg = uniform(5, 15)"))
    d2 = fresh(a.work, "zero2")
    run([a.campaign, spec, "--out", d2, "--run", "3", "--controller", "sofbc"])
    check(read(os.path.join(d2, "sofbc", "metrics.json")) != read(os.path.join(d, "sofbc", "metrics.json")),
          "a spread in mc_kg changes the metrics")
    for key, dist in (("delay_cycles", "2"), ("pose_loss_rate", "0.3"), ("command_step_V", "0.5"),
                      ("noise_sigma_m", "0.01"), ("x0_offset_m", "1"), ("disturbance_phase_rad", "1"),
                      ("disturbance_omega_radps", "0.1"), ("d_m", "0.08"), ("L_m", "0.2"), ("b_m", "0.32")):
        import re
        t = re.sub(rf"^{key} = .*$", f"{key} = {dist}", text, flags=re.M)
        if f"{key} = {dist}" not in t:
            t += f"{key} = {dist}\n"
        spec = write_spec(a.work, text=t)
        d3 = fresh(a.work, "zero3")
        run([a.campaign, spec, "--out", d3, "--run", "3", "--controller", "sofbc"])
        check(read(os.path.join(d3, "sofbc", "metrics.json")) != read(os.path.join(d, "sofbc", "metrics.json")),
              f"{key} = {dist} changes the metrics")


BAD = [
    # (spec text, line, words the message must contain)
    ("[campaign]\nruns = 2\ncontrollers = sofbc\n[perturb]\nmc_kg = gauss(10, 1)\n", 5, "unknown distribution"),
    ("[campaign]\nruns = 2\ncontrollers = sofbc\n[perturb]\nmc_kg = uniform(12, 8)\n", 5, "min > max"),
    ("[campaign]\nruns = 2\ncontrollers = sofbc\n[perturb]\nmc_kg = normal(10, 1, 12, 8)\n", 5, "min > max"),
    ("[campaign]\nruns = 2\ncontrollers = sofbc\n[perturb]\nmc_kg = uniform(nan, 8)\n", 5, "finite"),
    ("[campaign]\nruns = 2\ncontrollers = sofbc\n[perturb]\n\nmc_kg = nan\n", 6, "finite"),
    ("[campaign]\nruns = 2\ncontrollers = sofbc\n[perturb]\nmc_kgs = 3\n", 5, "unknown perturbation"),
    ("[campaign]\nruns = 2\nrunz = 3\ncontrollers = sofbc\n", 3, "unknown key"),
    ("[campaign]\nruns = 2\ncontrollers = sofbc\n[plant]\nmass = 3\n", 5, "unknown key"),
    ("[campaign]\nruns = 2\ncontrollers = sofbc\n[extra]\nx = 3\n", 5, "unknown section"),
    ("[campaign]\nruns = 2\ncontrollers = sofbc\n[perturb]\nmc_kg = uniform(0, 8)\n", 5, "range"),
    ("[campaign]\nruns = 2\ncontrollers = sofbc\n[perturb]\ndelay_cycles = uniform(0, 20)\n", 5, "range"),
    ("[campaign]\nruns = 2\ncontrollers = sofbc\n[perturb]\nmc_kg = 3\nmc_kg = 4\n", 6, "duplicate"),
    ("[campaign]\nruns = -1\ncontrollers = sofbc\n", 2, "runs"),
    ("[campaign]\nruns = 2\ncontrollers = sofbc lqr\n", 3, "lqr"),
    ("[campaign]\nruns = 2\ncontrollers = sofbc\nno equals sign\n", 4, "syntax"),
    ("[campaign]\nruns = 2\n[robot]\nwheel_radius_m = -1\n", 4, "wheel_radius_m"),
    ("[campaign]\nruns = 2\n[controller]\nsofbc_nuu = 1\n", 4, "sofbc_nu"),
    ("[campaign]\nruns = 2\n[controller]\n  # comment\nkind = lqr\n", 5, "lqr"),
    ("[campaign]\nruns = 2\ncontrollers = sofbc\n[gains.x]\nkind = sofbc\n", 5, "not in [campaign] controllers"),
    ("[campaign]\nruns = 2\ntf_s = 4\ntf_curve_s = 3, 2\n", 4, "increase"),
    ("[campaign]\nruns = 2\ntol_curve_m = 0.1, x\n", 3, "tol_curve_m"),
    ("[campaign]\nruns = 2\nwindow_s = 0\n", 3, "window_s"),
    ("[campaign]\nruns = 2\ncommand_limit_V = -1\n", 3, "command_limit_V"),
    ("[campaign]\nruns = 2\ntf_s = 4\ntf_curve_s = 5\n", 0, "beyond tf_s"),
]


def check_bad_specs(a):
    for n, (text, line, words) in enumerate(BAD):
        spec = os.path.join(a.work, f"bad{n}.ini")
        with open(spec, "w") as f:
            f.write(text)
        p = subprocess.run([a.campaign, spec, "--out", os.path.join(a.work, "bad_out")], capture_output=True,
                           text=True, timeout=60)
        err = p.stderr.strip()
        ok = p.returncode == 2 and err.startswith(f"{spec}:{line}: ") and words in err and "\n" not in err
        check(ok, f"bad spec {n} ({words}): exit {p.returncode}, stderr {err!r}")
        check(not os.path.exists(os.path.join(a.work, "bad_out", "runs.csv")), f"bad spec {n}: no outputs")
    good = write_spec(a.work, runs=3)
    for bad in ("3/3", "1/0", "a/2", "1", "-1/2", "1/2/3"):
        p = subprocess.run([a.campaign, good, "--out", os.path.join(a.work, "bad_out"), "--shard", bad],
                           capture_output=True, text=True, timeout=60)
        check(p.returncode == 2 and "--shard" in p.stderr, f"--shard {bad}: exit {p.returncode}")
    for args in (["--run", "3"], ["-j", "0"], ["--bogus"], ["--run", "1", "--shard", "0/2"]):
        p = subprocess.run([a.campaign, good, "--out", os.path.join(a.work, "bad_out"), *args],
                           capture_output=True, text=True, timeout=60)
        check(p.returncode == 2, f"{args}: exit {p.returncode}")
    run([a.campaign, good, "--check-config"])


def wilson(k, n, z=1.959963984540054):
    if n == 0:
        return 0.0, 1.0
    ph = k / n
    den = 1 + z * z / n
    c = (ph + z * z / (2 * n)) / den
    h = z * math.sqrt(ph * (1 - ph) / n + z * z / (4 * n * n)) / den
    return max(0.0, c - h), min(1.0, c + h)


def pct(v, p):
    if not v:
        return 0.0
    pos = p / 100 * (len(v) - 1)
    i = math.floor(pos)
    if i + 1 >= len(v):
        return v[-1]
    return v[i] + (v[i + 1] - v[i]) * (pos - i)


def check_strict_outputs(a):
    # tol_m = 0.02: some runs succeed, some do not (the interval is then not trivial).
    spec = write_spec(a.work, text=SPEC.format(runs=12, tf=3).replace("tol_m = 100", "tol_m = 45"))
    d = fresh(a.work, "strict")
    run([a.campaign, spec, "--out", d])
    s = json_strict.load(os.path.join(d, "summary.json"))
    rows = rows_of(os.path.join(d, "runs.csv"))
    with open(os.path.join(d, "runs.csv"), newline="") as f:
        width = {len(r) for r in csv.reader(f)}
    check(len(width) == 1, f"every runs.csv line has the header's field count: {width}")
    for r in rows:
        for k, v in r.items():
            if k != "controller":
                # every field is a finite number, or empty (a non-finite metric): never "nan"/"inf"
                check(v == "" or math.isfinite(float(v)), f"run {r['run']} {k} = {v!r}: a finite number or empty")
    check(s["runs"] == 12 and s["rows"] == 36 and s["selection"] == "all", "summary header")
    check(list(s["controllers"]) == ["sofbc", "ofbc", "soft"], "controllers in spec order")
    for name, c in s["controllers"].items():
        mine = [r for r in rows if r["controller"] == name]
        k = sum(int(r["success"]) for r in mine)
        check(c["runs"] == len(mine) == 12 and c["successes"] == k, f"{name}: counts")
        lo, hi = wilson(k, len(mine))
        check(abs(c["success_rate_ci95"][0] - lo) < 1e-12 and abs(c["success_rate_ci95"][1] - hi) < 1e-12,
              f"{name}: Wilson interval {c['success_rate_ci95']} vs {lo, hi}")
        ef = sorted(max(float(r["e_final1_m"]), float(r["e_final2_m"])) for r in mine)
        for p in (5, 50, 95):
            check(abs(c["e_final_m"][f"p{p}"] - pct(ef, p)) <= 1e-12 * max(1.0, ef[-1]), f"{name}: e_f p{p}")
        check(c["e_final_m"]["max"] == ef[-1], f"{name}: e_f max")
        up = sorted(float(r["u_peak_V"]) for r in mine)
        check(abs(c["u_peak_V"]["p50"] - pct(up, 50)) <= 1e-12 * up[-1], f"{name}: u_peak p50")
        for r in mine:
            # The windowed verdict: not diverged, max |e| over the final window <= tol_m and max |u_a| there
            # <= the command limit (24 V: the plant's u_max_V); e_f is a figure, not the verdict.
            tracks = r["diverged"] == "0" and r["e_window_m"] != "" and float(r["e_window_m"]) <= 45
            limit = r["u_window_peak_V"] != "" and float(r["u_window_peak_V"]) <= 24
            check(int(r["tracks"]) == int(tracks) and int(r["limit_ok"]) == int(limit),
                  f"{name} run {r['run']}: tracks / limit_ok flags")
            check(int(r["success"]) == int(tracks and limit), f"{name} run {r['run']}: success flag")
        check(c["tracks"] == sum(int(r["tracks"]) for r in mine), f"{name}: tracks count")
    rates = {c["success_rate"] for c in s["controllers"].values()}
    print("success rates", rates)
    # --print-config writes a spec that reads back to the same campaign (same runs.csv bytes).
    p = run([a.campaign, spec, "--print-config"])
    printed = os.path.join(a.work, "printed.ini")
    with open(printed, "w") as f:
        f.write(p.stdout)
    d2 = fresh(a.work, "printed")
    run([a.campaign, printed, "--out", d2])
    check(read(os.path.join(d2, "runs.csv")) == read(os.path.join(d, "runs.csv")), "--print-config reads back")


def norm(x):
    # |e| as the engine computes it: sqrt(e1^2 + e2^2) (not hypot: bit-exact comparisons)
    e1, e2 = float(x["e1_m"]), float(x["e2_m"])
    return math.sqrt(e1 * e1 + e2 * e2)


def check_window_verdict(a):
    # The verdict's figures read back from the run's own log (an independent reader): max |e| (Euclidean)
    # and max |u_a| over the rows with T - window <= t < T, the settling time (from when |e| <= tol_m holds
    # to the end), and the curves' counts in summary.json recomputed from runs.csv.
    text = SPEC.format(runs=6, tf=6).replace("tol_m = 100", "tol_m = 46\nwindow_s = 2\ntf_curve_s = 3, 4.5\n"
                                                              "tol_curve_m = 40, 45, 46, 60\ncommand_limit_V = 30")
    spec = write_spec(a.work, text=text)
    d = fresh(a.work, "window")
    run([a.campaign, spec, "--out", d])
    rows = rows_of(os.path.join(d, "runs.csv"))
    s = json_strict.load(os.path.join(d, "summary.json"))
    check(s["verdict"]["window_s"] == 2 and s["verdict"]["command_limit_V"] == 30, "summary.json names the rule")
    for name, c in s["controllers"].items():
        mine = [r for r in rows if r["controller"] == name]
        sound = [r for r in mine if r["diverged"] == "0"]
        tols = [p["tol_m"] for p in c["success_vs_tol"]]
        check(tols == [40, 45, 46, 60], f"{name}: tolerance curve points {tols}")
        for p in c["success_vs_tol"]:
            k = sum(1 for r in sound if float(r["e_window_m"]) <= p["tol_m"] and r["limit_ok"] == "1")
            check(p["successes"] == k, f"{name}: success at tol {p['tol_m']}: {p['successes']} vs {k}")
        tfs = [p["tf_s"] for p in c["success_vs_tf"]]
        check(tfs == [3, 4.5, 6], f"{name}: T_f curve points {tfs}")
        for p in c["success_vs_tf"][:-1]:
            col = f"e_window_at_{p['tf_s']:g}s_m"
            ucol = f"u_window_at_{p['tf_s']:g}s_V"
            k = sum(1 for r in sound if float(r[col]) <= 46 and float(r[ucol]) <= 30)
            check(p["successes"] == k, f"{name}: success at T_f {p['tf_s']}")
        check(c["success_vs_tf"][-1]["successes"] == c["successes"], f"{name}: the last T_f point is the verdict")
    d1 = fresh(a.work, "window_run")
    run([a.campaign, spec, "--out", d1, "--run", "2"])
    for r in rows_of(os.path.join(d1, "runs.csv")):
        with open(os.path.join(d1, r["controller"], "log.csv"), newline="") as f:
            log = list(csv.DictReader(f))
        for tf, ecol, ucol in ((6, "e_window_m", "u_window_peak_V"), (3, "e_window_at_3s_m", "u_window_at_3s_V"),
                               (4.5, "e_window_at_4.5s_m", "u_window_at_4.5s_V")):
            win = [x for x in log if tf - 2 - 1e-9 <= float(x["t_s"]) < tf - 1e-9]
            e = max(norm(x) for x in win)
            u = max(max(abs(float(x["u_a1_V"])), abs(float(x["u_a2_V"]))) for x in win)
            check(float(r[ecol]) == e, f"{r['controller']}: {ecol} {r[ecol]} == max |e| from log.csv {e}")
            check(float(r[ucol]) == u, f"{r['controller']}: {ucol} {r[ucol]} == max |u_a| from log.csv {u}")
        norms = [norm(x) for x in log]
        if norms[-1] <= 46:
            i = len(norms) - 1
            while i > 0 and norms[i - 1] <= 46:
                i -= 1
            check(float(r["settle_time_s"]) == float(log[i]["t_s"]), f"{r['controller']}: settle time")
        else:
            check(r["settle_time_s"] == "", f"{r['controller']}: never settled: empty settle_time_s")


def check_memory(a):
    # Memory O(1) in the run count (runs.csv and summary.json streamed, percentiles from a sketch): a trivial
    # run kind (one control period) at 500 and at 50,000 runs; peak RSS of each (getrusage of the child, in
    # its own process: ru_maxrss of RUSAGE_CHILDREN is the largest waited-for child) must be < 50 MB and the
    # 100x longer campaign may not grow it by more than 10 MB. (Measured by hand at 10^6 runs: 5.4 MB.)
    import resource
    rss = {}
    for n in (500, 50000):
        text = ("[campaign]\nruns = %d\nseed = 3\nscenario = s1\ntf_s = 0.02\ncontrollers = sofbc\n"
                "[perturb]\nmc_kg_factor = uniform(0.7, 1.3)\n" % n)
        spec = write_spec(a.work, text=text)
        d = fresh(a.work, f"mem{n}")
        probe = ("import resource, subprocess, sys\n"
                 "subprocess.run(sys.argv[1:], check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)\n"
                 "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)\n")
        p = subprocess.run([sys.executable, "-c", probe, a.campaign, spec, "--out", d, "-j", "2"],
                           capture_output=True, text=True, timeout=300)
        check(p.returncode == 0, f"{n} runs: exit {p.returncode} {p.stderr[-300:]}")
        rss[n] = int(p.stdout.split()[-1]) / 1024.0
        with open(os.path.join(d, "runs.csv")) as f:
            lines = sum(1 for _ in f)
        check(lines == n + 1, f"{n} runs: runs.csv has {lines - 1} rows")
        s = json_strict.load(os.path.join(d, "summary.json"))
        check(s["controllers"]["sofbc"]["runs"] == n, f"{n} runs summarised")
        print(f"{n} runs: peak RSS {rss[n]:.1f} MB")
    check(rss[50000] < 50, f"peak RSS at 50,000 runs {rss[50000]:.1f} MB < 50 MB")
    check(rss[50000] < rss[500] + 10, f"peak RSS grows by {rss[50000] - rss[500]:.1f} MB from 500 to 50,000 runs (< 10)")


def check_merge_rejects(a):
    spec = write_spec(a.work, runs=5)
    s = []
    for i in range(2):
        d = fresh(a.work, f"mr{i}")
        run([a.campaign, spec, "--out", d, "--shard", f"{i}/2"])
        s.append(d)
    out = fresh(a.work, "mr_out")
    run([a.campaign, "merge", "--out", out, s[0]], expect=1)
    run([a.campaign, "merge", "--out", out, s[0], s[0], s[1]], expect=1)
    other = write_spec(a.work, text=SPEC.format(runs=5, tf=3).replace("seed = 4242", "seed = 1"))
    d = fresh(a.work, "mr_other")
    run([a.campaign, other, "--out", d, "--shard", "1/2"])
    run([a.campaign, "merge", "--out", out, s[0], d], expect=1)
    check(not os.path.exists(os.path.join(out, "runs.csv")), "a refused merge writes nothing")
    run([a.campaign, "merge", "--out", out, s[1], s[0]])


BAD_GAIN_COLUMNS = {"sim_diverged": "diverged", "chatter_at_limit": "chatter_at_limit",
                    "estimate_runaway": "estimate_runaway"}


def check_bad_gains(a):
    here = os.path.dirname(os.path.abspath(__file__))
    examples = os.path.join(here, "..", "..", "configs", "examples")
    shutil.copy(os.path.join(examples, "small_indoor_path.csv"), a.work)
    with open(os.path.join(examples, "small_indoor.ini")) as f:
        indoor = f.read()
    specs = {
        "paper_s2": ("[campaign]\nruns = 2\nseed = 7\nscenario = s2\ntf_s = 60\ncontrollers = sofbc, ofbc\n"
                     "tol_m = 0.2\n\n[perturb]\nmc_kg_factor = uniform(0.9, 1.1)\n"),
        "indoor": (indoor + "\n[campaign]\nruns = 2\nseed = 7\ncontrollers = sofbc, steep\ntol_m = 0.1\n"
                   "window_s = 10\n\n[gains.steep]\nkind = sofbc\nlambda = 200\n\n"
                   "[perturb]\nmc_kg_factor = uniform(0.9, 1.1)\n"),
    }
    counts = {}
    for label, text in specs.items():
        spec = os.path.join(a.work, label + ".ini")
        with open(spec, "w") as f:
            f.write(text)
        d = fresh(a.work, label)
        run([a.campaign, spec, "--out", d, "--no-plots"])
        rows = rows_of(os.path.join(d, "runs.csv"))
        s = json_strict.load(os.path.join(d, "summary.json"))
        for i in (0, 1):
            alone = fresh(a.work, f"{label}_run{i}")
            run([a.campaign, spec, "--out", alone, "--run", str(i)])
            for r in [r for r in rows if r["run"] == str(i)]:
                m = json_strict.load(os.path.join(alone, r["controller"], "metrics.json"))
                for col, key in BAD_GAIN_COLUMNS.items():
                    check(r[col] in ("0", "1") and (r[col] == "1") == m[key],
                          f"{label} run {i} {r['controller']}: runs.csv {col} = {r[col]}, metrics.json {key} = {m[key]}")
        for name, c in s["controllers"].items():
            mine = [r for r in rows if r["controller"] == name]
            want = {key: sum(int(r[col]) for r in mine) for col, key in BAD_GAIN_COLUMNS.items()}
            want["any"] = sum(1 for r in mine if any(r[col] == "1" for col in BAD_GAIN_COLUMNS))
            check(c["bad_gains"] == want, f"{label} {name}: summary bad_gains {c['bad_gains']} == rows {want}")
            counts[f"{label}:{name}"] = c["bad_gains"]
    print("bad_gains", counts)
    for key in ("paper_s2:sofbc", "indoor:sofbc"):
        check(counts[key]["any"] == 0, f"{key}: the paper's / tuned SOFBC raises no bad-gain flag")
    check(counts["paper_s2:ofbc"]["chatter_at_limit"] == 2 and counts["paper_s2:ofbc"]["estimate_runaway"] == 2,
          "Scenario 2: the OFBC chatters at the limit and its estimate runs away in both runs")
    check(counts["indoor:steep"]["diverged"] == 2, "Lambda = 200 on the small indoor robot diverges in both runs")
    # tools/campaign/make_report.py's bad_gains block shows the same counts.
    report = os.path.join(a.work, "REPORT.md")
    with open(report, "w") as f:
        f.write("<!-- generated: bad_gains s2=paper_s2/summary.json indoor=indoor/summary.json -->\n"
                "<!-- end generated -->\n")
    make_report = os.path.join(here, "..", "..", "tools", "campaign", "make_report.py")
    run(["/usr/bin/python3", make_report, report])
    with open(report) as f:
        table = [ln.strip("|").split(" | ") for ln in f.read().splitlines()[3:-1]]
    shown = {f"{cells[0].strip()}:{cells[1].lower()}": [int(x) for x in cells[3:7]] for cells in table}
    for key, c in counts.items():
        label, name = key.split(":")
        want = [c["diverged"], c["chatter_at_limit"], c["estimate_runaway"], c["any"]]
        got = shown.get(("s2" if label == "paper_s2" else label) + ":" + name)
        check(got == want, f"make_report.py bad_gains row {key}: {got} == {want}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--campaign", required=True)
    ap.add_argument("--sim", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("check")
    a = ap.parse_args()
    a.work = os.path.join(a.work, a.check)
    shutil.rmtree(a.work, ignore_errors=True)
    os.makedirs(a.work)
    globals()["check_" + a.check](a)
    if FAILED:
        print(f"{len(FAILED)} check(s) failed")
        return 1
    print("ok")
    return 0


if __name__ == "__main__":
    sys.exit(main())
