#!/usr/bin/python3
"""Throughput of wmr-campaign against plain wmr-sim runs, Scenario 1. A benchmark, not a test.

  campaign_throughput.py --sim WMR_SIM --campaign WMR_CAMPAIGN [--repeats R] [--runs N] [--runs-2core M]
                         [--full] [--rss-tf S] [--json FILE] [--work DIR]

1. Per core: R rounds (default 5), each one plain `wmr-sim --scenario s1 --controller sofbc --quiet --out D`
   (what a user runs: it writes log.csv + metrics.json) and one `wmr-campaign SPEC -j 1` of N runs
   (default 10) of Scenario 1, SOFBC, no perturbation (every run = the wmr-sim run). Rounds alternate the
   two, so a change of the machine's load hits both. Per-run wall and CPU (user+sys) time, medians over the
   rounds; runs/s per core and the ratio campaign/wmr-sim (target >= 0.9).
2. Two cores: one `wmr-campaign SPEC -j 2` of M runs (default 400) -> runs/s and the projected time of
   10,000 runs (target < 15 min), from the wall time (what this machine gives now, with its other load) and
   from the CPU time / 2 (two idle cores); --full runs the 10,000 for real (about 4 min of two idle cores).
   A "run" is one closed-loop simulation (one controller on one draw). Peak RSS of that campaign too.
3. `wmr-sim --scenario s1 --tf S` (default 14000) peak RSS from /usr/bin/time -v (target < 20 MB; it was
   589 MB before wmr-sim streamed its log).
Timing never fails anything (the machine is shared): exit 0 unless a program fails (1); with --json FILE the
numbers are written as JSON too.
"""
import argparse
import json
import os
import re
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

TARGET_RATIO = 0.9
TARGET_10K_S = 15 * 60
TARGET_RSS_MB = 20.0


def spec_text(runs, seed=1):
    return ("# bench/campaign_throughput.py: Scenario 1, SOFBC, no perturbation (each run = wmr-sim --scenario s1)\n"
            "[campaign]\nruns = %d\nseed = %d\nscenario = s1\ncontrollers = sofbc\n" % (runs, seed))


def timed(cmd):
    """(wall s, cpu s of the child) of one command; exits 1 when it fails."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    res = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if res.returncode != 0:
        sys.exit("campaign_throughput.py: %s failed (%d): %s" % (" ".join(cmd), res.returncode, res.stderr[-1500:]))
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def peak_rss_kb(cmd):
    res = subprocess.run(["/usr/bin/time", "-v"] + cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    if res.returncode != 0:
        sys.exit("campaign_throughput.py: %s failed (%d): %s" % (" ".join(cmd), res.returncode, res.stderr[-1500:]))
    m = re.search(r"Maximum resident set size \(kbytes\): (\d+)", res.stderr)
    w = re.search(r"Elapsed \(wall clock\) time \(h:mm:ss or m:ss\): ([\d:.]+)", res.stderr)
    return int(m.group(1)), (w.group(1) if w else "?")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sim", required=True)
    ap.add_argument("--campaign", required=True)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--runs", type=int, default=10, help="runs per wmr-campaign call in part 1")
    ap.add_argument("--runs-2core", type=int, default=400)
    ap.add_argument("--full", action="store_true", help="run the 10,000 runs on 2 cores for real")
    ap.add_argument("--rss-tf", type=float, default=14000.0)
    ap.add_argument("--json")
    ap.add_argument("--work", help="scratch folder (default: a temp dir, removed)")
    args = ap.parse_args()
    if not (1 <= args.repeats <= 100 and 1 <= args.runs <= 100000 and 1 <= args.runs_2core <= 1000000):
        print("campaign_throughput.py: --repeats 1..100, --runs 1..100000, --runs-2core 1..1000000", file=sys.stderr)
        sys.exit(2)
    if shutil.which("/usr/bin/time") is None:
        print("campaign_throughput.py: /usr/bin/time is missing (Debian: time); RSS not measured", file=sys.stderr)
    work = args.work or tempfile.mkdtemp(prefix="wmr-campaign-bench.")
    os.makedirs(work, exist_ok=True)
    result = {}
    try:
        spec1 = os.path.join(work, "s1_per_core.ini")
        with open(spec1, "w") as f:
            f.write(spec_text(args.runs))
        sim_wall, sim_cpu, camp_wall, camp_cpu = [], [], [], []
        for _ in range(args.repeats):
            w, c = timed([args.sim, "--scenario", "s1", "--controller", "sofbc", "--quiet", "--out",
                          os.path.join(work, "sim")])
            sim_wall.append(w)
            sim_cpu.append(c)
            out = os.path.join(work, "camp1")
            shutil.rmtree(out, ignore_errors=True)
            w, c = timed([args.campaign, spec1, "--out", out, "-j", "1"])
            camp_wall.append(w / args.runs)
            camp_cpu.append(c / args.runs)
        m = {k: statistics.median(v) for k, v in
             (("sim_wall", sim_wall), ("sim_cpu", sim_cpu), ("camp_wall", camp_wall), ("camp_cpu", camp_cpu))}
        ratio_wall = m["sim_wall"] / m["camp_wall"]
        ratio_cpu = m["sim_cpu"] / m["camp_cpu"]
        print("per core, Scenario 1 SOFBC (medians of %d rounds; wmr-campaign: %d runs per call, -j 1):"
              % (args.repeats, args.runs))
        print("  wmr-sim       %.3f s wall  %.3f s cpu per run  -> %.2f runs/s (wall)  %.2f runs/s (cpu)"
              % (m["sim_wall"], m["sim_cpu"], 1 / m["sim_wall"], 1 / m["sim_cpu"]))
        print("  wmr-campaign  %.3f s wall  %.3f s cpu per run  -> %.2f runs/s (wall)  %.2f runs/s (cpu)"
              % (m["camp_wall"], m["camp_cpu"], 1 / m["camp_wall"], 1 / m["camp_cpu"]))
        print("  ratio campaign/wmr-sim: %.2fx wall, %.2fx cpu (target >= %.1fx): %s"
              % (ratio_wall, ratio_cpu, TARGET_RATIO, "met" if min(ratio_wall, ratio_cpu) >= TARGET_RATIO else
                 "NOT met"))
        result["per_core"] = dict(m, ratio_wall=ratio_wall, ratio_cpu=ratio_cpu, rounds=args.repeats,
                                  runs_per_call=args.runs)

        runs2 = 10000 if args.full else args.runs_2core
        spec2 = os.path.join(work, "s1_two_core.ini")
        with open(spec2, "w") as f:
            f.write(spec_text(runs2, seed=2))
        out = os.path.join(work, "camp2")
        shutil.rmtree(out, ignore_errors=True)
        cmd2 = [args.campaign, spec2, "--out", out, "-j", "2"]
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        rss2, _ = peak_rss_kb(cmd2) if shutil.which("/usr/bin/time") else (None, None)
        if rss2 is None:
            timed(cmd2)
        wall2 = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu2 = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        rate2 = runs2 / wall2
        t10k = 10000 / rate2
        # On a shared machine the wall time mostly measures the other load; the CPU time does not: 10,000
        # runs need 10,000 x (CPU per run) seconds of CPU, i.e. half of that on 2 cores of our own.
        t10k_cpu = 10000 * cpu2 / runs2 / 2
        load = os.getloadavg()[0]
        print("two cores (-j 2): %d runs in %.1f s wall = %.1f runs/s, %.1f s CPU (load average %.1f)"
              % (runs2, wall2, rate2, cpu2, load))
        print("  10,000 runs: %s %.1f min wall on this machine now; %.1f min on 2 idle cores (CPU time / 2)"
              " (target < 15 min): %s"
              % ("measured" if args.full else "projected", t10k / 60, t10k_cpu / 60,
                 "met" if min(t10k, t10k_cpu) < TARGET_10K_S else "NOT met"))
        if rss2 is not None:
            print("  wmr-campaign -j 2 peak RSS: %.1f MB" % (rss2 / 1024))
        result["two_core"] = dict(runs=runs2, wall_s=wall2, cpu_s=cpu2, runs_per_s=rate2, t_10k_s=t10k,
                                  t_10k_idle_s=t10k_cpu, load_average=load, measured=args.full, peak_rss_kb=rss2)

        if shutil.which("/usr/bin/time"):
            rss, elapsed = peak_rss_kb([args.sim, "--scenario", "s1", "--tf", "%g" % args.rss_tf, "--quiet", "--out",
                                        os.path.join(work, "simlong")])
            print("wmr-sim --scenario s1 --tf %g: peak RSS %.1f MB (target < %.0f MB): %s (%s wall)"
                  % (args.rss_tf, rss / 1024, TARGET_RSS_MB, "met" if rss / 1024 < TARGET_RSS_MB else "NOT met",
                     elapsed))
            result["sim_long"] = dict(tf_s=args.rss_tf, peak_rss_kb=rss, elapsed=elapsed)
    finally:
        if not args.work:
            shutil.rmtree(work, ignore_errors=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=1, sort_keys=True)
            f.write("\n")


if __name__ == "__main__":
    main()
