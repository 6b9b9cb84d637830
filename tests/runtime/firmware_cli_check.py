#!/usr/bin/python3
"""wmr-firmware's command line (CTest labels unit;fault): every bad numeric option is exit 2 with ONE line on
stderr naming the option and its range, never a signal, never a run. The bus is `loopback` (nothing leaves
the process); every bad case fails before the bus is opened. The one good run goes over the UDP bus inside a
private network namespace (unshare -n: nothing reaches the host network), since wmr-firmware links no
in-process loopback hub.

usage: firmware_cli_check.py WMR_FIRMWARE [RUNNER...]
"""
import subprocess
import sys

# (option, bad value, text the one line must contain: the documented range)
BAD = [
    ("--tf", "0.001", "[0.02, 10000000]"),       # rounds to 0 cycles: once meant "run forever"
    ("--tf", "0", "[0.02, 10000000]"),
    ("--tf", "-1", "[0.02, 10000000]"),
    ("--tf", "nan", "[0.02, 10000000]"),
    ("--tf", "inf", "[0.02, 10000000]"),
    ("--tf", "1e999", "[0.02, 10000000]"),
    ("--tf", "10s", "[0.02, 10000000]"),
    ("--tf", " 10", "[0.02, 10000000]"),
    ("--tf", "0x10", "[0.02, 10000000]"),
    ("--tf", "", "[0.02, 10000000]"),
    ("--cycles", "0", "[1, 500000000]"),
    ("--cycles", "-5", "[1, 500000000]"),
    ("--cycles", "1.5", "[1, 500000000]"),
    ("--cycles", "99999999999999999999", "[1, 500000000]"),
    ("--lockstep-timeout-ms", "9223372036855", "[1, 3600000]"),  # * 1e6 was signed overflow
    ("--lockstep-timeout-ms", "0", "[1, 3600000]"),
    ("--lockstep-timeout-ms", "-1", "[1, 3600000]"),
    ("--max-lockstep-timeouts", "-1", "[0, 1000000]"),
    ("--lockstep-spin-us", "-1", "[0, 10000]"),
    ("--lockstep-spin-us", "10001", "[0, 10000]"),
    ("--lockstep-spin-us", "1.5", "[0, 10000]"),
    ("--max-lockstep-timeouts", "3.0", "[0, 1000000]"),
    ("--pose-stale", "0", "[1, 1000]"),
    ("--pose-stale", "4294967296", "[1, 1000]"),
    ("--nu", "0", "[1e-06, 1000000]"),
    ("--nu", "-1", "[1e-06, 1000000]"),
    ("--nu", "NaN", "[1e-06, 1000000]"),
    # Key flags: the key table's ranges (firmware/config/robot_config.cpp), the same as in a file and --set.
    ("--command-limit", "-0.5", "[0, 10000]"),
    ("--command-limit", "1e5", "[0, 10000]"),
    ("--max-speed", "0", "[0.1, 100]"),
    ("--max-speed", "1e3", "[0.1, 100]"),
    ("--driver-profile", "can", "native|vesc|cia402"),
    ("--vesc-right-id", "255", "[0, 254]"),
    ("--vesc-right-id", "a", "[0, 254]"),
    ("--vesc-left-id", "0x100", "[0, 254]"),
    ("--vesc-left-id", "0x", "[0, 254]"),
    ("--vesc-nominal-V", "0", "[1, 100]"),
    ("--vesc-max-duty", "1.5", "[0.01, 1]"),
    ("--vesc-max-duty", "nan", "[0.01, 1]"),
    ("--vesc-status-timeout-cycles", "0", "[1, 1000]"),
    ("--vesc-min-input-V", "-1", "[0, 100]"),
    ("--set", "drivers.vesc_min_input_V=-1", "[0, 100]"),
    ("--sched-fifo", "0", "[1, 99]"),
    ("--sched-fifo", "100", "[1, 99]"),
    ("--cpu", "-1", "[0, "),
    ("--cpu", "100000", "[0, "),
]
MISSING = ["--tf", "--cycles", "--nu", "--lockstep-timeout-ms", "--bus"]


def main():
    prog = sys.argv[1:]
    if not prog:
        print(__doc__)
        return 2
    failures = 0

    def check(args, want_option, want_text=None):
        nonlocal failures
        p = subprocess.run(prog + args, capture_output=True, text=True, timeout=20)
        lines = [l for l in p.stderr.splitlines() if l.strip()]
        problems = []
        if p.returncode < 0:
            problems.append("killed by signal %d" % -p.returncode)
        elif p.returncode != 2:
            problems.append("exit %d, expected 2" % p.returncode)
        if len(lines) != 1:
            problems.append("%d stderr lines, expected 1: %r" % (len(lines), lines))
        elif want_option not in lines[0] or (want_text is not None and want_text not in lines[0]):
            problems.append("message %r does not name %s %s" % (lines[0], want_option, want_text or ""))
        if p.stdout.strip():
            problems.append("stdout not empty: %r" % p.stdout[:200])
        if problems:
            failures += 1
            print("FAIL %s: %s" % (" ".join(args), "; ".join(problems)))
        else:
            print("ok   %-40s -> %s" % (" ".join(repr(a) if a == "" or a != a.strip() else a for a in args), lines[0]))

    for opt, val, rng in BAD:
        check(["--bus", "loopback", opt, val], opt, rng)
    for opt in MISSING:
        args = ["--bus", "loopback", opt] if opt != "--bus" else [opt]
        check(args, opt)
    check(["--bus", "loopback", "--tf", "1", "--cycles", "5"], "--tf")
    check(["--bus", "loopback", "--bogus"], "--bogus")
    # --help documents every range it enforces.
    h = subprocess.run(prog + ["--help"], capture_output=True, text=True, timeout=20)
    if h.returncode != 0:
        failures += 1
        print("FAIL --help exit %d" % h.returncode)
    for text in ("[0.02, 10000000]", "[1, 500000000]", "[1, 3600000]", "[0, 1000000]", "[1, 1000]",
                 "[1e-06, 1000000]", "[0, 10000]", "[0.1, 100]", "[1, 99]"):
        if text not in h.stdout + h.stderr:
            failures += 1
            print("FAIL --help does not document the range %s" % text)
    # A good value still runs: 1 cycle on the UDP bus in a private netns, final mode-off reported; nothing
    # answers, so the run never drove: exit 4 (hal/util/exit_status.hpp kExitNeverDrove).
    netns = ["unshare", "-n", "sh", "-c",
             'ip link set lo up && ip route add 224.0.0.0/4 dev lo && exec "$@"', "netns"]
    g = subprocess.run(netns + prog + ["--bus", "udp:239.74.163.2:43113", "--tf", "0.02"], capture_output=True,
                       text=True, timeout=20)
    if g.returncode != 4 or "final mode-off 0 V to both drivers: sent" not in g.stdout or "never drove" not in g.stderr:
        failures += 1
        print("FAIL --tf 0.02: exit %d, stdout %r, stderr %r" % (g.returncode, g.stdout, g.stderr))
    else:
        print("ok   --tf 0.02 runs one cycle: " + g.stdout.splitlines()[0])
    print("%d bad cases, %d failures" % (len(BAD) + len(MISSING) + 2, failures))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
