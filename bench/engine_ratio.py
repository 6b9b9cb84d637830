#!/usr/bin/python3
"""The engine's speed against a reference build, side by side in one run, and its logs byte for byte.

usage: engine_ratio.py (--old BUILD_DIR | --old-commit REV) --new BUILD_DIR [--work DIR] [--repeat N]
                       [--no-callgrind]

BUILD_DIR is a build tree (e.g. /work/main/build/release, the starting point, and build/release).
--old-commit REV builds the reference beside the new code instead: `git archive REV` of this repository
unpacked into WORK/ref-REV/src (outside the repository's work tree, no git worktree), configured as a
Release build (tests off) and only wmr-sim, wmr_bench_control and wmr-step-driver built (nice, -j2; a
second call reuses the build). Measures:
  1. wmr-sim (s1 sofbc, s2 sofbc, s1 ofbc; the log written): log.csv of old and new must be byte-identical,
     metrics.json too, or (a reference from before fields were added) hold the same value for every field of
     the old file (exit 1 otherwise); CPU time (user + sys of the child, the minimum and the median of N
     interleaved runs each) and, under callgrind, instructions of a whole run (deterministic: the number to trust on a shared
     machine); ratios new / old.
  2. the control step: BM_SofbcStep / BM_OfbcStep of bench/wmr_bench_control (Google Benchmark, the minimum
     and the median of N repetitions, old and new interleaved) and, under callgrind, instructions per step of bench/wmr-step-driver
     (bench/step_instructions.py's method); ratios new / old.
Prints one line per figure and the targets (step time <= 0.90x, wmr-sim CPU with its log <= 0.82x); timing
never fails it (exit 0 unless a log differs or a program fails; 77 when valgrind is missing and callgrind
was asked for).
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

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
REF_TARGETS = ["wmr-sim", "wmr_bench_control", "wmr-step-driver"]


def build_reference(rev, work):
    """git archive REV -> WORK/ref-REV/src, a Release build of REF_TARGETS; returns the build directory."""
    sha = subprocess.run(["git", "-C", REPO, "rev-parse", "--verify", rev + "^{commit}"], capture_output=True,
                         text=True)
    if sha.returncode != 0:
        sys.exit(f"engine_ratio.py: --old-commit: '{rev}' is not a commit of {REPO}")
    root = os.path.join(work, "ref-" + sha.stdout.strip()[:12])
    src, build = os.path.join(root, "src"), os.path.join(root, "build")
    if not os.path.isdir(src):
        os.makedirs(src + ".part", exist_ok=True)
        arch = subprocess.Popen(["git", "-C", REPO, "archive", sha.stdout.strip()], stdout=subprocess.PIPE)
        subprocess.run(["tar", "-x", "-C", src + ".part"], stdin=arch.stdout, check=True)
        if arch.wait() != 0:
            sys.exit("engine_ratio.py: git archive failed")
        os.rename(src + ".part", src)
    env = dict(os.environ, CCACHE_BASEDIR=src)  # ccache hits across trees of the same sources
    cfg = ["cmake", "-S", src, "-B", build, "-G", "Ninja", "-DCMAKE_BUILD_TYPE=Release", "-DWMR_BUILD_TESTS=OFF"]
    for cmd in (cfg, ["nice", "cmake", "--build", build, "-j2", "--target"] + REF_TARGETS):
        p = subprocess.run(cmd, capture_output=True, text=True, env=env)
        if p.returncode != 0:
            sys.exit(f"engine_ratio.py: building {rev} failed: {' '.join(cmd)}\n{p.stdout[-2000:]}{p.stderr[-2000:]}")
    return build

CASES = [("s1", "sofbc"), ("s2", "sofbc"), ("s1", "ofbc")]


def child_cpu(cmd):
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def callgrind_total(cmd, work, toggle=None):
    out = os.path.join(work, "cg.out")
    full = ["valgrind", "--tool=callgrind", "--callgrind-out-file=" + out]
    if toggle:
        full.append("--toggle-collect=" + toggle)
    res = subprocess.run(full + cmd, capture_output=True, text=True)
    if res.returncode != 0:
        sys.exit(f"engine_ratio.py: {' '.join(cmd)} under callgrind failed: {res.stderr[-1000:]}")
    m = re.search(r"Collected : (\d+)", res.stderr)
    if not m:
        sys.exit("engine_ratio.py: no callgrind total")
    return int(m.group(1))


def read(path):
    with open(path, "rb") as f:
        return f.read()


def same_outputs(old_dir, new_dir):
    """log.csv byte-identical, and metrics.json byte-identical or (a reference from before fields were added)
    every field of the old file present in the new one with the same value, bit for bit."""
    if read(os.path.join(old_dir, "log.csv")) != read(os.path.join(new_dir, "log.csv")):
        return False, "log.csv DIFFERS"
    old, new = (read(os.path.join(d, "metrics.json")) for d in (old_dir, new_dir))
    if old == new:
        return True, "log.csv and metrics.json byte-identical"
    o, n = json.loads(old), json.loads(new)
    if all(k in n and json.dumps(n[k]) == json.dumps(v) for k, v in o.items()):
        return True, f"log.csv byte-identical, metrics.json the same values (+{len(n) - len(o)} new fields)"
    return False, "metrics.json DIFFERS"


def bench_ns(binary, name, repeat):
    res = subprocess.run([binary, f"--benchmark_filter=^{name}$", f"--benchmark_repetitions={repeat}",
                          "--benchmark_format=json", "--benchmark_min_time=0.2s"], capture_output=True, text=True)
    if res.returncode != 0:
        res = subprocess.run([binary, f"--benchmark_filter=^{name}$", f"--benchmark_repetitions={repeat}",
                              "--benchmark_format=json", "--benchmark_min_time=0.2"], capture_output=True, text=True)
    if res.returncode != 0:
        sys.exit(f"engine_ratio.py: {binary} {name} failed: {res.stderr[-500:]}")
    data = json.loads(res.stdout)
    return [b["cpu_time"] for b in data["benchmarks"] if b.get("run_type") == "iteration"]


def main():
    ap = argparse.ArgumentParser()
    old = ap.add_mutually_exclusive_group(required=True)
    old.add_argument("--old")
    old.add_argument("--old-commit")
    ap.add_argument("--new", required=True)
    ap.add_argument("--work")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--no-callgrind", action="store_true")
    a = ap.parse_args()
    if not a.no_callgrind and shutil.which("valgrind") is None:
        print("engine_ratio.py: valgrind is not installed (apt-get install valgrind) or pass --no-callgrind")
        sys.exit(77)
    work = a.work or tempfile.mkdtemp(prefix="engine_ratio_")
    os.makedirs(work, exist_ok=True)
    if a.old_commit:
        a.old = build_reference(a.old_commit, work)
        print(f"reference: {a.old_commit} built in {a.old}")
    sim = {v: os.path.join(d, "sim", "wmr-sim") for v, d in (("old", a.old), ("new", a.new))}
    failed = False
    cpu_ratios = []
    for scenario, ctrl in CASES:
        dirs = {v: os.path.join(work, f"{v}-{scenario}-{ctrl}") for v in sim}
        cmd = {v: [sim[v], "--scenario", scenario, "--controller", ctrl, "--out", dirs[v], "--quiet"] for v in sim}
        cpu = {"old": [], "new": []}
        for _ in range(a.repeat):
            for v in ("old", "new"):
                cpu[v].append(child_cpu(cmd[v]))
        same, note = same_outputs(dirs["old"], dirs["new"])
        failed = failed or not same
        r = min(cpu["new"]) / min(cpu["old"])
        rm = statistics.median(cpu["new"]) / statistics.median(cpu["old"])
        cpu_ratios.append(r)
        print(f"wmr-sim {scenario} {ctrl}: {note}; CPU of {a.repeat} runs: "
              f"min old {min(cpu['old']) * 1e3:.0f} ms, new {min(cpu['new']) * 1e3:.0f} ms, ratio {r:.3f}; median "
              f"old {statistics.median(cpu['old']) * 1e3:.0f} ms, new {statistics.median(cpu['new']) * 1e3:.0f} ms, "
              f"ratio {rm:.3f}")
        if not a.no_callgrind:
            short = {v: cmd[v][:] for v in sim}
            for v in sim:
                short[v][short[v].index("--out") + 1] += "-cg"
                short[v] += ["--tf", "20"]
            ir = {v: callgrind_total(short[v], work) for v in sim}
            print(f"wmr-sim {scenario} {ctrl} --tf 20 under callgrind: instructions old {ir['old']:,}, new "
                  f"{ir['new']:,}, ratio {ir['new'] / ir['old']:.3f}")
    print(f"wmr-sim CPU ratio (target <= 0.82): worst {max(cpu_ratios):.3f}")
    bench = {v: os.path.join(d, "bench", "wmr_bench_control") for v, d in (("old", a.old), ("new", a.new))}
    driver = {v: os.path.join(d, "bench", "wmr-step-driver") for v, d in (("old", a.old), ("new", a.new))}
    for name, ctrl in (("BM_SofbcStep", "sofbc"), ("BM_OfbcStep", "ofbc")):
        if all(os.path.exists(b) for b in bench.values()):
            ns = {"old": [], "new": []}
            for _ in range(a.repeat):  # interleaved, so both see the same machine load
                for v in ("old", "new"):
                    ns[v] += bench_ns(bench[v], name, 1)
            lo = {v: min(ns[v]) for v in ns}
            med = {v: statistics.median(ns[v]) for v in ns}
            print(f"{name} ({a.repeat} repetitions each): min old {lo['old']:.1f} ns, new {lo['new']:.1f} ns, ratio "
                  f"{lo['new'] / lo['old']:.3f}; median old {med['old']:.1f} ns, new {med['new']:.1f} ns, ratio "
                  f"{med['new'] / med['old']:.3f} (target <= 0.90)")
        if not a.no_callgrind and all(os.path.exists(d) for d in driver.values()):
            per = {}
            for v in driver:
                lo = callgrind_total([driver[v], "--controller", ctrl, "--scenario", "s1", "--steps", "200"], work,
                                     "*control_step_once*")
                hi = callgrind_total([driver[v], "--controller", ctrl, "--scenario", "s1", "--steps", "1200"], work,
                                     "*control_step_once*")
                per[v] = (hi - lo) / 1000
            print(f"{ctrl} step under callgrind: instructions old {per['old']:.0f}, new {per['new']:.0f}, ratio "
                  f"{per['new'] / per['old']:.3f}")
    if failed:
        print("engine_ratio.py: FAIL: a log differs from the reference build's")
        sys.exit(1)


if __name__ == "__main__":
    main()
