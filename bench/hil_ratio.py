#!/usr/bin/python3
"""HIL speed: lockstep over the UDP bus (two processes) against the in-process simulation, in one run.

  bench/hil_ratio.py [--build-dir build/release] [--scenario s2] [--tf S] [--reps 5] [--bus udp:...]
                     [--spin-us default,0] [--no-floor] [--no-strace] [--strace-tf S] [--keep DIR] [--fifo PRIO]
                     [--cpu LIST]

Inside ONE private network namespace (the script re-runs itself under `unshare -n`, brings lo up and
routes 224.0.0.0/4 to it; it refuses to run in a namespace with other interfaces), alternately, --reps times:
  * in process: `wmr-sim --scenario S --wire-quantisation` (its log.csv and metrics.json included);
  * lockstep, once per --spin-us variant: wmr-emulator + wmr-firmware (as scripts/run-main.sh and
    tests/runtime/hil_check.py start them) with `--lockstep-spin-us N` on both ("default": no flag, the
    programs' default; 0: block at once, no polling), wall time from starting the emulator to both having
    exited (their CSV logs included);
  * the bus floor, unless --no-floor: `wmr-bus-pingpong --role plant` + `--role controller` (bench/bus_pingpong.cpp),
    the same number of cycles of exactly the frames of a native lockstep cycle, the same bus code, filters and
    default spin, and nothing else (no controller, no plant, no log): what the bus alone costs on this machine;
    and the same without the firmware's two telemetry frames (--no-telemetry), the fewest frames a cycle has.
Prints the 1-minute load average over the run, the median (and min/max) wall times, cycles per second, the
CPU seconds (user / system) of each run's programs (with spin 0 they are work; a spinner's polls add to them) and
the ratio lockstep / in-process per variant, and the floor's ratio to both. Each variant's first lockstep run is merged (wmr-hil-log) and
checked byte for byte against the in-process log.csv (a fast but wrong run is no result). Then, unless
--no-strace, one more lockstep run of --strace-tf seconds per variant under `strace -f -c` per process:
system calls per cycle, total and by call (strace slows the run: no timing; a spinning process makes
many empty polls, so its counts there say little).
Timing only: nothing here is a pass/fail test; exit status 1 only if an option is bad (--reps < 1, a --tf or
--strace-tf below one cycle or not finite), a run or program fails (one line, no traceback) or the logs differ.
"""
import argparse
import json
import math
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DT_S = 0.02


def in_private_netns():
    out = subprocess.run(["ip", "-o", "link", "show"], capture_output=True, text=True, check=True).stdout
    names = [line.split(":")[1].strip().split("@")[0] for line in out.splitlines() if line.strip()]
    return names == ["lo"]


def enter_netns():
    if os.environ.get("WMR_HIL_RATIO_IN_NETNS") == "1":
        if not in_private_netns():
            sys.exit("hil_ratio: not in a private network namespace")
        subprocess.run(["ip", "link", "set", "lo", "up"], check=True)
        subprocess.run(["ip", "route", "replace", "224.0.0.0/4", "dev", "lo", "src", "127.0.0.1"], check=True)
        # python-can's default IPv6 group (ff15::...) works on lo through a local route (see hal/can/README.md).
        subprocess.run(["ip", "-6", "route", "replace", "local", "ff00::/8", "dev", "lo", "table", "local"],
                       check=False)
        return
    ns = ["unshare", "-n"] if os.geteuid() == 0 else ["unshare", "-rn"]
    env = dict(os.environ, WMR_HIL_RATIO_IN_NETNS="1")
    os.execvpe(ns[0], ns + [sys.executable, os.path.abspath(__file__)] + sys.argv[1:], env)


def spin_args(spin):
    """--lockstep-spin-us for both programs: "default" passes nothing (the programs' own default)."""
    return [] if spin == "default" else ["--lockstep-spin-us", spin]


def pair_cmds(a, work, tf, spin, wrap_emu=(), wrap_fw=()):
    emu = list(wrap_emu) + a.prio + [a.emu, "--bus", a.bus, "--mode", "lockstep", "--scenario", a.scenario, "--tf", str(tf),
                            "--log", os.path.join(work, "plant.csv"), "--idle-timeout", "20", "--quiet"] + spin_args(spin)
    fw = list(wrap_fw) + a.prio + [a.fw, "--bus", a.bus, "--mode", "lockstep", "--scenario", a.scenario, "--tf", str(tf),
                          "--log", os.path.join(work, "firmware.csv"), "--stats", os.path.join(work, "fw_stats.json")
                          ] + spin_args(spin)
    return emu, fw


def run_two(first, second, what):
    """Starts `first` (the side that waits for Sync(0)), runs `second` to its end, waits for `first`; exits
    on a failure of either. Returns (wall seconds from starting `first` to both having exited, second's stdout)."""
    t0 = time.monotonic()
    p1 = subprocess.Popen(first, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    p2 = subprocess.run(second, capture_output=True, text=True, timeout=900)
    try:
        _, err1 = p1.communicate(timeout=120)
    except subprocess.TimeoutExpired:
        p1.kill()
        _, err1 = p1.communicate()
    wall = time.monotonic() - t0
    if p2.returncode != 0 or p1.returncode != 0:
        sys.exit("hil_ratio: %s run failed (%s %d, %s %d)\n%s\n%s" %
                 (what[0], what[2], p2.returncode, what[1], p1.returncode, p2.stderr, err1))
    return wall, p2.stdout


def run_pair(a, work, tf, spin, wrap_emu=(), wrap_fw=()):
    emu_cmd, fw_cmd = pair_cmds(a, work, tf, spin, wrap_emu, wrap_fw)
    return run_two(emu_cmd, fw_cmd, ("lockstep", "emulator", "firmware"))[0]


def run_floor(a, cycles, telemetry=True):
    """The bus floor: wall time from starting the pingpong's plant to both having exited."""
    cmd = a.prio + [a.pingpong, "--bus", a.bus, "--cycles", str(cycles)] + ([] if telemetry else ["--no-telemetry"])
    wall, out = run_two(cmd + ["--role", "plant"], cmd + ["--role", "controller"], ("bus floor", "plant", "controller"))
    res = json.loads(out)
    if res.get("cycles") != cycles or res.get("lockstep_timeouts") != 0 or res.get("telemetry") != telemetry:
        sys.exit("hil_ratio: bus floor run incomplete: %s" % out.strip())
    return wall


def run_sim(a, work, tf):
    out = os.path.join(work, "sim")
    t0 = time.monotonic()
    subprocess.run(a.prio + [a.sim, "--scenario", a.scenario, "--tf", str(tf), "--wire-quantisation", "--out", out, "--quiet"],
                   check=True, stdout=subprocess.DEVNULL)
    return time.monotonic() - t0


def check_identical(a, work):
    subprocess.run([a.hil, "--plant", os.path.join(work, "plant.csv"), "--firmware", os.path.join(work, "firmware.csv"),
                    "--out", os.path.join(work, "hil")], check=True, stdout=subprocess.DEVNULL)
    with open(os.path.join(work, "hil", "log.csv"), "rb") as f1, open(os.path.join(work, "sim", "log.csv"), "rb") as f2:
        x, y = f1.read(), f2.read()
    if x != y:
        sys.exit("hil_ratio: lockstep log.csv DIFFERS from wmr-sim --wire-quantisation")
    return x.count(b"\n") - 1


def parse_strace_c(path):
    """strace -c summary -> {syscall: calls} (the table strace -c -o writes)."""
    calls = {}
    with open(path) as f:
        for line in f:
            p = line.split()
            # % time, seconds, usecs/call, calls, [errors], syscall
            if len(p) >= 5 and p[0].replace(".", "", 1).isdigit() and p[-1] not in ("total",):
                try:
                    n = int(p[3])
                except ValueError:
                    continue
                calls[p[-1]] = n
    return calls


def strace_run(a, work, tf, spin):
    cycles = int(round(tf / DT_S))
    so_emu = os.path.join(work, "strace_emu.txt")
    so_fw = os.path.join(work, "strace_fw.txt")
    run_pair(a, work, tf, spin, wrap_emu=["strace", "-f", "-c", "-o", so_emu], wrap_fw=["strace", "-f", "-c", "-o", so_fw])
    res = {}
    for name, path in (("firmware", so_fw), ("emulator", so_emu)):
        res[name] = parse_strace_c(path)
    return cycles, res


class Cpu:
    """CPU seconds (user, system) of the children a measured run started: RUSAGE_CHILDREN deltas (the runs
    are sequential, so a delta is that run's programs; a spinning program's empty polls count too)."""

    def __init__(self):
        self.user, self.sys = [], []

    def timed(self, fn, *args, **kw):
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        wall = fn(*args, **kw)
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        self.user.append(r1.ru_utime - r0.ru_utime)
        self.sys.append(r1.ru_stime - r0.ru_stime)
        return wall

    def fmt(self):
        return "cpu user %.3f s + system %.3f s (medians)" % (statistics.median(self.user), statistics.median(self.sys))


def fmt_stats(xs):
    return "median %.3f s (min %.3f, max %.3f, n %d)" % (statistics.median(xs), min(xs), max(xs), len(xs))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--build-dir", default=os.path.join(ROOT, "build", "release"))
    ap.add_argument("--scenario", default="s2")
    ap.add_argument("--tf", type=float, default=None, help="seconds of simulated time (default: the scenario's)")
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--bus", default="udp:239.74.163.2")
    ap.add_argument("--no-floor", action="store_true", help="skip the bus floor (wmr-bus-pingpong)")
    ap.add_argument("--no-strace", action="store_true")
    ap.add_argument("--strace-tf", type=float, default=40.0)
    ap.add_argument("--keep", default=None, help="keep the work files in DIR")
    ap.add_argument("--fifo", type=int, default=0, metavar="PRIO",
                    help="run every measured program (both sides) under chrt -f PRIO (root): shows the cost of our "
                         "code rather than the wake-up latency of a loaded machine")
    ap.add_argument("--cpu", default="", metavar="LIST",
                    help="run every measured program under taskset -c LIST (e.g. 1: both sides share one core)")
    ap.add_argument("--spin-us", default="default,0", metavar="LIST",
                    help="lockstep variants, each measured in every repetition: --lockstep-spin-us of both programs, "
                         "'default' = their own default (default: default,0)")
    a = ap.parse_args()
    spins = [x.strip() for x in a.spin_us.split(",") if x.strip()]
    for x in spins:
        if x != "default" and not (x.isdigit() and 0 <= int(x) <= 10000):
            sys.exit("hil_ratio: --spin-us: '%s' is not 'default' or an integer in [0, 10000]" % x)
    if not spins:
        sys.exit("hil_ratio: --spin-us: empty list")
    if a.reps < 1:
        sys.exit("hil_ratio: --reps: %d is not an integer >= 1" % a.reps)
    for name, v in (("--tf", a.tf), ("--strace-tf", a.strace_tf)):
        if v is not None and not (math.isfinite(v) and v >= DT_S):
            sys.exit("hil_ratio: %s: %s is not a finite number of seconds >= %g (one cycle)" % (name, v, DT_S))
    a.prio = (["chrt", "-f", str(a.fifo)] if a.fifo > 0 else []) + (["taskset", "-c", a.cpu] if a.cpu else [])
    if a.bus.startswith("udp"):
        enter_netns()
    b = a.build_dir
    a.fw = os.path.join(b, "firmware/runtime/wmr-firmware")
    a.emu = os.path.join(b, "sim/node/wmr-emulator")
    a.hil = os.path.join(b, "sim/node/wmr-hil-log")
    a.sim = os.path.join(b, "sim/wmr-sim")
    a.pingpong = os.path.join(b, "bench/wmr-bus-pingpong")
    for p in (a.fw, a.emu, a.hil, a.sim) + (() if a.no_floor else (a.pingpong,)):
        if not os.access(p, os.X_OK):
            sys.exit("hil_ratio: missing " + p)
    tf = a.tf if a.tf is not None else (400.0 if a.scenario == "s2" else 140.0)
    cycles = int(round(tf / DT_S))
    work = a.keep or tempfile.mkdtemp(prefix="wmr_hil_ratio_")
    os.makedirs(work, exist_ok=True)
    try:
        lock, sim, floor, floor_min = {x: [] for x in spins}, [], [], []
        cpu_lock, cpu_sim, cpu_floor, cpu_floor_min = {x: Cpu() for x in spins}, Cpu(), Cpu(), Cpu()
        load = [os.getloadavg()[0]]
        for i in range(a.reps):
            sim.append(cpu_sim.timed(run_sim, a, work, tf))
            for x in spins:
                lock[x].append(cpu_lock[x].timed(run_pair, a, work, tf, x))
                if i == 0:
                    rows = check_identical(a, work)
                    print("lockstep (spin %s) log.csv identical to wmr-sim --wire-quantisation (%d rows)" % (x, rows))
            if not a.no_floor:
                floor.append(cpu_floor.timed(run_floor, a, cycles))
                floor_min.append(cpu_floor_min.timed(run_floor, a, cycles, telemetry=False))
            load.append(os.getloadavg()[0])
        ms = statistics.median(sim)
        print("scenario %s, %d cycles, bus %s, %d repetitions (alternating), 1-min load average %.2f .. %.2f" % (
            a.scenario, cycles, a.bus, a.reps, min(load), max(load)))
        print("in process (wmr-sim):   %s = %.0f cycles/s; %s" % (fmt_stats(sim), cycles / ms, cpu_sim.fmt()))
        for x in spins:
            ml = statistics.median(lock[x])
            print("lockstep, spin %-7s: %s = %.0f cycles/s; %s" % (x, fmt_stats(lock[x]), cycles / ml, cpu_lock[x].fmt()))
        if floor:
            mf = statistics.median(floor)
            mfm = statistics.median(floor_min)
            print("bus floor (pingpong):    %s = %.0f cycles/s; %s" % (fmt_stats(floor), cycles / mf, cpu_floor.fmt()))
            print("  without telemetry:     %s = %.0f cycles/s; %s" % (fmt_stats(floor_min), cycles / mfm,
                                                                    cpu_floor_min.fmt()))
        for x in spins:
            print("ratio lockstep / in-process (medians), spin %s: %.2f" % (x, statistics.median(lock[x]) / ms))
        if floor:
            print("ratio bus floor / in-process (medians): %.2f (the bus alone, no controller, plant or log)" % (mf / ms))
            print("ratio bus floor without telemetry / in-process (medians): %.2f" % (mfm / ms))
            for x in spins:
                print("ratio lockstep / bus floor (medians), spin %s: %.2f" % (x, statistics.median(lock[x]) / mf))
        if not a.no_strace and shutil.which("strace"):
            for x in spins:
                n, res = strace_run(a, work, a.strace_tf, x)
                total = 0
                for name, calls in res.items():
                    s = sum(calls.values())
                    total += s
                    top = sorted(calls.items(), key=lambda kv: -kv[1])[:6]
                    print("syscalls %s (spin %s): %.1f per cycle (%s)" % (
                        name, x, s / n, ", ".join("%s %.2f" % (k, v / n) for k, v in top)))
                print("syscalls per cycle, both processes (spin %s): %.1f (strace -f -c, %d cycles, startup included)" % (
                    x, total / n, n))
    finally:
        if a.keep is None:
            shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    try:
        main()
    except subprocess.CalledProcessError as e:  # its own message is on stderr above: no traceback, no result
        sys.exit("hil_ratio: %s failed (status %d)" % (" ".join(map(str, e.cmd[:4])), e.returncode))
