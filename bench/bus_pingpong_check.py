#!/usr/bin/python3
"""wmr-bus-pingpong (bench/bus_pingpong.cpp) works and fails as documented, in a private network namespace.

  in_netns.sh /usr/bin/python3 bench/bus_pingpong_check.py --pingpong build/release/bench/wmr-bus-pingpong

Functional only (its timing is bench/hil_ratio.py's business, never asserted here):
  * a 500-cycle run (and a 100-cycle one with --no-telemetry): both exit 0, the controller's JSON parses, 500 cycles, no timeout, no rejected frame, and
    it received exactly the native lockstep answers: 4 per cycle plus 3 heartbeats every 5th cycle (one
    repeated start-up answer tolerated);
  * no partner: each role ends with status 1 and one line within its --startup-timeout-ms;
  * the plant killed mid-run: the controller ends with status 1, still valid JSON, lockstep_timeouts 1;
  * a plant of fewer cycles: the controller ends with status 1, valid JSON, its wall_s without the timed-out wait;
  * stdout not writable (/dev/full): the controller ends with status 1 and one line (never 0 without a result);
  * bad numbers and options: status 2 and one line naming the option, never a signal;
  * bench/hil_ratio.py: --reps < 1, a --tf / --strace-tf below one cycle or not finite: status 1 and one line.
"""
import argparse
import json
import math
import os
import signal
import subprocess
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "support"))
from netns_check import expect, private_netns  # noqa: E402

BUS = "udp:239.74.163.2:43117"  # a port of its own: never mixes with another test's bus


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--pingpong", required=True)
    a = ap.parse_args()
    private_netns()
    base = [a.pingpong, "--bus", BUS]

    # A short run.
    n = 500
    plant = subprocess.Popen(base + ["--role", "plant", "--cycles", str(n)], stderr=subprocess.PIPE, text=True)
    ctl = subprocess.run(base + ["--role", "controller", "--cycles", str(n)], capture_output=True, text=True, timeout=120)
    _, plant_err = plant.communicate(timeout=60)
    expect(ctl.returncode == 0 and plant.returncode == 0,
           "500 cycles: controller %d, plant %d %s%s" % (ctl.returncode, plant.returncode, ctl.stderr, plant_err))
    res = json.loads(ctl.stdout)
    expect(res["role"] == "controller" and res["cycles"] == n and res["lockstep_timeouts"] == 0 and res["rejected"] == 0,
           "controller JSON: %s" % ctl.stdout.strip())
    want = 4 * n + 3 * ((n + 4) // 5)
    expect(want <= res["frames_in"] <= want + 7, "answer frames received %d (native lockstep: %d)" % (res["frames_in"], want))
    expect(math.isfinite(res["us_per_cycle"]) and res["us_per_cycle"] > 0 and res["wall_s"] > 0, "timing fields finite and > 0")
    expect(res["telemetry"] is True, "telemetry on by default")

    # --no-telemetry: the same answers (the plant does not depend on the telemetry frames).
    plant = subprocess.Popen(base + ["--role", "plant", "--cycles", "100"], stderr=subprocess.PIPE, text=True)
    ctl = subprocess.run(base + ["--role", "controller", "--cycles", "100", "--no-telemetry"], capture_output=True,
                         text=True, timeout=120)
    plant.communicate(timeout=60)
    res = json.loads(ctl.stdout)
    expect(ctl.returncode == 0 and plant.returncode == 0 and res["telemetry"] is False and res["cycles"] == 100 and
           res["frames_in"] >= 4 * 100 + 3 * 20, "--no-telemetry: %s" % ctl.stdout.strip())

    # No partner.
    for role in ("controller", "plant"):
        t0 = time.monotonic()
        r = subprocess.run(base + ["--role", role, "--startup-timeout-ms", "300"], capture_output=True, text=True, timeout=60)
        lines = [x for x in r.stderr.splitlines() if x.strip()]
        expect(r.returncode == 1 and len(lines) == 1 and "no " in lines[0],
               "%s alone: status %d, %r after %.2f s" % (role, r.returncode, r.stderr.strip(), time.monotonic() - t0))

    # The plant killed mid-run.
    plant = subprocess.Popen(base + ["--role", "plant", "--cycles", "10000000"], stderr=subprocess.DEVNULL)
    ctl = subprocess.Popen(base + ["--role", "controller", "--cycles", "10000000", "--timeout-ms", "300"],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(0.5)
    plant.send_signal(signal.SIGKILL)
    plant.wait()
    out, err = ctl.communicate(timeout=60)
    res = json.loads(out)
    expect(ctl.returncode == 1 and res["lockstep_timeouts"] == 1 and 0 < res["cycles"] < 10000000 and "no complete answer" in err,
           "plant killed: controller status %d, %s" % (ctl.returncode, out.strip()))

    # The plant does fewer cycles than the controller: status 1, valid JSON, and the timed-out wait is not in
    # the cycles' time (wall_s was 10 cycles plus the whole --timeout-ms; 10 cycles take far less than 2 s).
    plant = subprocess.Popen(base + ["--role", "plant", "--cycles", "10"], stderr=subprocess.DEVNULL)
    ctl = subprocess.run(base + ["--role", "controller", "--cycles", "1000", "--timeout-ms", "2000"], capture_output=True,
                         text=True, timeout=60)
    plant.communicate(timeout=60)
    res = json.loads(ctl.stdout)
    expect(ctl.returncode == 1 and plant.returncode == 0 and res["cycles"] == 10 and res["lockstep_timeouts"] == 1 and
           res["wall_s"] < 2.0, "plant of 10 cycles: controller status %d, %s" % (ctl.returncode, ctl.stdout.strip()))

    # The result cannot be written (stdout /dev/full): status 1 and one line, never 0; the plant still ends cleanly.
    plant = subprocess.Popen(base + ["--role", "plant", "--cycles", "50"], stderr=subprocess.PIPE, text=True)
    with open("/dev/full", "w") as full:
        ctl = subprocess.run(base + ["--role", "controller", "--cycles", "50"], stdout=full, stderr=subprocess.PIPE,
                             text=True, timeout=60)
    _, plant_err = plant.communicate(timeout=60)
    lines = [x for x in ctl.stderr.splitlines() if x.strip()]
    expect(ctl.returncode == 1 and len(lines) == 1 and "cannot write" in lines[0] and plant.returncode == 0,
           "stdout /dev/full: controller status %d %r, plant %d %r" % (ctl.returncode, ctl.stderr.strip(),
                                                                       plant.returncode, plant_err.strip()))

    # Usage errors.
    for args, option in ((["--cycles", "0"], "--cycles"), (["--cycles", "1e3"], "--cycles"),
                         (["--cycles", "10000001"], "--cycles"), (["--spin-us", "-1"], "--spin-us"),
                         (["--spin-us", "10001"], "--spin-us"), (["--timeout-ms", "nan"], "--timeout-ms"),
                         (["--startup-timeout-ms", ""], "--startup-timeout-ms"), (["--cycles"], "--cycles"),
                         (["--role", "robot"], "--role"), (["--frobnicate"], "--frobnicate")):
        r = subprocess.run([a.pingpong, "--role", "plant"] + args, capture_output=True, text=True, timeout=30)
        lines = [x for x in r.stderr.splitlines() if x.strip()]
        expect(r.returncode == 2 and len(lines) == 1 and option in lines[0],
               "%s: status %d, %r" % (" ".join(args), r.returncode, r.stderr.strip()))
    r = subprocess.run([a.pingpong], capture_output=True, text=True, timeout=30)
    expect(r.returncode == 2 and "usage" in r.stderr, "no --role: status 2 with the usage")

    # bench/hil_ratio.py (the floor's user): bad numbers end it at once with one line naming the option, no traceback.
    hil_ratio = os.path.join(os.path.dirname(os.path.abspath(__file__)), "hil_ratio.py")
    for args, option in ((["--reps", "0"], "--reps"), (["--reps", "-1"], "--reps"), (["--tf", "nan"], "--tf"),
                         (["--tf", "0"], "--tf"), (["--strace-tf", "inf"], "--strace-tf")):
        r = subprocess.run([sys.executable, hil_ratio] + args, capture_output=True, text=True, timeout=30)
        lines = [x for x in r.stderr.splitlines() if x.strip()]
        expect(r.returncode == 1 and len(lines) == 1 and lines[0].startswith("hil_ratio: " + option) and not r.stdout,
               "hil_ratio.py %s: status %d, %r" % (" ".join(args), r.returncode, r.stderr.strip()[-200:]))


if __name__ == "__main__":
    main()
