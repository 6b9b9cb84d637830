#!/usr/bin/python3
"""Bad command-line input to every host program: a table of cases per program (CTest, labels unit;fault).

  cli_table_check.py PROGRAM_NAME --bin PATH --work DIR

For every case: exit status 2 (a usage error, never a signal, never a hang), exactly one line on stderr
that names the option (and, for numbers, the accepted range "[lo, hi]"), and nothing created or
overwritten: an existing output file keeps its content, an output directory is not created, no other
file appears in the work directory.
"""
import argparse
import os
import shutil
import subprocess
import sys

SENTINEL = "sentinel: must survive a usage error\n"

# Every number option gets the same hostile values where they apply.
NON_NUMBERS = ["abc", "", " 5", "5 ", "0x10", "1e", "nan", "inf", "-inf", "1e999"]


def number_cases(option, extra_bad=()):
    return [([option, v], option, True) for v in NON_NUMBERS + list(extra_bad)]


def tables(work):
    plant = os.path.join(work, "plant.csv")
    log = os.path.join(work, "in.log")
    out_file = os.path.join(work, "out.file")  # existing output: must keep its content
    out_dir = os.path.join(work, "newdir")     # output directory: must not be created
    cfg_dir = os.path.join(work, "cfgdir")
    t = {}
    # (args, option named in the message, message gives a range)
    t["wmr-sim"] = (["--out", out_dir, "--quiet"], [
        *number_cases("--tf", ["1e12", "0", "-1", "0.001", "1000000.5"]),
        *number_cases("--step", ["1e-300", "0", "-0.001", "0.5"]),
        *number_cases("--nu", ["0", "-1"]),
        *number_cases("--command-limit", ["-1", "1e9"]),
        *number_cases("--noise", ["-1"]),
        *number_cases("--mismatch", ["-100", "1e6"]),
        (["--seed", "-1"], "--seed", True), (["--seed", "1.5"], "--seed", True),
        (["--seed", "18446744073709551616"], "--seed", True), (["--seed", "nan"], "--seed", True),
        (["--set", "r_m=0"], "--set", True), (["--set", "mc_kg=inf"], "--set", True),
        (["--set", "step_s=1e-300"], "--set", True),
        (["--config", cfg_dir], "--config", False),
        (["--config", os.path.join(work, "missing.cfg")], "--config", False),
        (["--tf"], "--tf", False),
    ])
    t["wmr-emulator"] = (["--bus", "loopback", "--log", out_file, "--quiet"], [
        *number_cases("--watchdog-ms", ["0", "1e9", "-5"]),
        (["--lockstep-spin-us", "-1"], "--lockstep-spin-us", True),
        (["--lockstep-spin-us", "10001"], "--lockstep-spin-us", True),
        (["--lockstep-spin-us", "1.5"], "--lockstep-spin-us", True),
        *number_cases("--tf", ["1e12", "0"]),
        *number_cases("--idle-timeout", ["0", "1e9"]),
        *number_cases("--pose-stop", ["-1", "1e9"]),
        *number_cases("--fault-at", ["-1"]),
        (["--fault-bits", "256"], "--fault-bits", True), (["--fault-bits", "-1"], "--fault-bits", True),
        (["--fault-bits", "1.5"], "--fault-bits", True),
        (["--fault-driver", "4"], "--fault-driver", True), (["--fault-driver", "0"], "--fault-driver", True),
        (["--fault-driver", "1.5"], "--fault-driver", True),
        (["--initial-pose", "1,2,nan"], "--initial-pose", True), (["--initial-pose", "1,2"], "--initial-pose", False),
        (["--initial-pose", "1,2,3,4"], "--initial-pose", False),
        (["--seed", "abc"], "--seed", True), (["--step", "1e-300"], "--step", True),
        (["--noise", "inf"], "--noise", True),
        (["--config", cfg_dir], "--config", False),
        (["--watchdog-ms"], "--watchdog-ms", False),
    ])
    t["wmr-hil-log"] = (["--plant", plant, "--out", out_dir], [
        *number_cases("--dt", ["0", "5", "-0.02"]),
        *number_cases("--u-max", ["0", "-1", "1e9"]),
        (["--dt"], "--dt", False),
    ])
    t["wmr-record"] = (["--bus", "loopback", "--candump", out_file, "--quiet"], [
        *number_cases("--count", ["0", "-1", "1.5", "1e3", "18446744073709551616"]),
        *number_cases("--ring", ["18446744073709551615", "4398046511104", "10", "-1"]),
        *number_cases("--duration", ["0", "-1", "1e300"]),
        (["--count"], "--count", False),
        *number_cases("-n", ["0", "-1", "1.5"]),
        *number_cases("-T", ["0", "-1", "1.5", "1000000001"]),
        (["--filter", "12G:7FF"], "--filter", False), (["--filter", "123"], "--filter", False),
        (["--filter", "123456789:7FF"], "--filter", False), (["--filter", ":7FF"], "--filter", False),
        (["--iface", "a b"], "--iface", False), (["--iface", "x" * 16], "--iface", False),
        (["--iface", ""], "--iface", False), (["-l"], "-l", False),
    ])
    t["wmr-replay"] = ([log, "--bus", "loopback", "--dry-run", "--no-rt"], [
        *number_cases("--loop", ["-1", "1.5", "1e3", "18446744073709551616"]),
        *number_cases("--speed", ["1e-300", "0", "-1", "1e9"]),
        *number_cases("--skip-gaps", ["-1"]),
        (["--through-firmware", "--nu", "nan"], "--nu", True),
        (["--through-firmware", "--nu", "0"], "--nu", True),
        (["--through-firmware", "--pose-stale", "0"], "--pose-stale", True),
        (["--through-firmware", "--pose-stale", "1.5"], "--pose-stale", True),
        (["--through-firmware", "--first-cycle", "-1"], "--first-cycle", True),
        (["--through-firmware", "--set", "controller.sofbc_K1=inf,1"], "--set", True),
        (["--through-firmware", "--set", "controller.sofbc_K1=abc"], "--set", True),
        (["--through-firmware", "--set", "controller.nope=1"], "--set", False),
        (["--through-firmware", "--mode", "fast"], "--mode", False),
        *number_cases("--cia402-torque-per-volt-Nm-per-V", ["0", "1e9"]),
        *number_cases("--cia402-gear-ratio", ["0.5", "1e9"]),
        (["--cia402-max-torque-permille", "0"], "--cia402-max-torque-permille", True),
        (["--cia402-max-torque-permille", "1.5"], "--cia402-max-torque-permille", True),
        (["--cia402-max-torque-permille", "40000"], "--cia402-max-torque-permille", True),
        (["--right-node-id", "0"], "--right-node-id", True), (["--right-node-id", "128"], "--right-node-id", True),
        (["--left-node-id", "0x80"], "--left-node-id", True), (["--left-node-id", "1,2"], "--left-node-id", True),
        (["--loop"], "--loop", False),
        *number_cases("-l", ["0", "-1", "1.5", "j"]),
        *number_cases("-g", ["-1", "1.5", "1000001"]),
        *number_cases("-s", ["-1", "1e7"]),
        (["-l"], "-l", False),
    ])
    t["wmr-canlog"] = (["convert", log, out_file], [
        (["--iface", ""], "--iface", False), (["--iface", "a b"], "--iface", False),
        (["--iface", "x" * 16], "--iface", False), (["--iface"], "--iface", False),
    ])
    t["wmr-canlog-gen"] = (["-o", out_file], [
        *number_cases("--count", ["-1", "1.5", "1e9"]),
        *number_cases("--period-us", ["-1", "1.5", "1e9"]),
        *number_cases("--jitter-us", ["-1"]),
        *number_cases("--start-s", ["1e20", "-1"]),
        (["--seed", "-1"], "--seed", True),
        (["--count"], "--count", False),
    ])
    t["wmr-canlog-bench"] = (["--no-python", "--file", log], [
        *number_cases("--frames", ["0", "-1", "1e9"]),
        *number_cases("--repeat", ["0", "-1", "1000"]),
    ])
    return t


def snapshot(work):
    out = {}
    for root, dirs, files in os.walk(work):
        for name in dirs + files:
            p = os.path.join(root, name)
            out[p] = open(p, "rb").read() if os.path.isfile(p) else None
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("program")
    ap.add_argument("--bin", required=True)
    ap.add_argument("--work", required=True)
    a = ap.parse_args()
    shutil.rmtree(a.work, ignore_errors=True)
    os.makedirs(os.path.join(a.work, "cfgdir"))
    with open(os.path.join(a.work, "out.file"), "w") as f:
        f.write(SENTINEL)
    with open(os.path.join(a.work, "in.log"), "w") as f:
        f.write("(0000000001.000000) can0 123#01\n(0000000001.010000) can0 124#02\n")
    with open(os.path.join(a.work, "plant.csv"), "w") as f:
        f.write("k,t_s\n0,0\n")
    base, cases = tables(a.work)[a.program]
    before = snapshot(a.work)
    failures = []
    for args, option, wants_range in cases:
        # The option's value last: a missing value is "--opt" at the end of the line.
        cmd = [a.bin] + base + args
        shown = " ".join(repr(x) if (x == "" or " " in x) else x for x in args)
        try:
            p = subprocess.run(cmd, capture_output=True, text=True, timeout=20, cwd=a.work)
        except subprocess.TimeoutExpired:
            failures.append(f"{shown}: did not exit within 20 s")
            continue
        lines = p.stderr.strip("\n").split("\n") if p.stderr.strip() else []
        problems = []
        if p.returncode < 0:
            problems.append(f"killed by signal {-p.returncode}")
        elif p.returncode != 2:
            problems.append(f"exit {p.returncode}, expected 2")
        if len(lines) != 1:
            problems.append(f"{len(lines)} stderr lines, expected 1")
        elif option not in lines[0]:
            problems.append(f"message does not name {option}")
        elif wants_range and "[" not in lines[0]:
            problems.append("message does not give the range")
        after = snapshot(a.work)
        if after != before:
            changed = sorted(set(after) ^ set(before) | {k for k in before if after.get(k) != before[k]})
            problems.append(f"files created or changed: {changed}")
            for k in changed:  # restore for the next case
                if k not in before:
                    shutil.rmtree(k, ignore_errors=True) if os.path.isdir(k) else os.remove(k)
                elif before[k] is not None:
                    open(k, "wb").write(before[k])
        status = "ok  " if not problems else "FAIL"
        print(f"{status} {a.program} {shown} -> exit {p.returncode}: {lines[0] if lines else ''}")
        if problems:
            failures.append(f"{shown}: {'; '.join(problems)}; stderr: {p.stderr!r}")
    print(f"{a.program}: {len(cases) - len(failures)}/{len(cases)} cases as expected")
    if failures:
        print("\n".join("FAIL: " + f for f in failures))
        sys.exit(1)


if __name__ == "__main__":
    main()
