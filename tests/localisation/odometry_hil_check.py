#!/usr/bin/python3
"""The robot without a localisation system, and runs that fail loudly (label odometry; docs/localisation.md).

Runs inside a private network namespace (unshare -n; refuses to run anywhere else), each case one of:
  lockstep-s1-native           S1 on wheel odometry, no localisation node: scripts/run-main.sh over the UDP
                               bus in lockstep, log.csv and metrics.json identical to wmr-sim on odometry
  small-indoor-{native,vesc,cia402}  configs/examples/small_indoor.ini on odometry per driver profile:
                               converges (e_f against the TRUE pose), odometry drift small, log.csv and
                               metrics.json identical to wmr-sim's for the profile
  sender                       tools/localisation/wmr_pose_sender.py as the only localisation: the emulator's
                               node off (--no-localisation), its measurements fed to the sender over UDP
                               (--pose-out), the sender's frames to the firmware, real time: converges
  wrong-polarity-{native,vesc,cia402}  an emulated left counter that counts down going forwards: with
                               left_polarity = normal the start-up polarity check stops the motors within
                               3 s of driving and the run exits 4; with = inverted it converges
  cia402-never-boot            a cia402 run whose left drive never boots exits 4 (never drove)
  diverging-gains              a diverging gain set: wmr-sim exits 5, run-main.sh exits 5, metrics.json diverged
  realtime-{native,vesc,cia402}  real time on odometry, no localisation node (Fig. 3, 10 s) on --bus (CTest
                               vcan.odometry_realtime_*: SocketCAN vcan0 in the vcan guest, --no-netns):
                               converges against the TRUE pose
usage: odometry_hil_check.py CASE --root SRC --bin-dir BUILD --work DIR [--bus SPEC --no-netns]
"""
import argparse
import csv
import math
import os
import re
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "support"))
from json_strict import load  # noqa: E402
from netns_check import lo_only_netns as setup_netns  # noqa: E402

BUS = "udp:239.74.163.2"
S1_START = ["--set", "initial_x_m=50", "--set", "initial_y_m=20", "--set", "initial_phi_rad=-3.141592653589793"]


def fail(msg):
    print("FAIL: " + msg)
    sys.exit(1)


def expect(cond, msg):
    print(("ok   " if cond else "FAIL ") + msg)
    if not cond:
        sys.exit(1)


def run_main(a, out, *args):
    """scripts/run-main.sh in this namespace (WMR_RUN_MAIN_IN_NETNS: it does not make another)."""
    cmd = [os.path.join(a.root, "scripts", "run-main.sh"), "--no-build", "--no-plots", "--build-dir", a.bin_dir,
           "--out", out] + list(args)
    print("+ " + " ".join(cmd))
    env = dict(os.environ, WMR_RUN_MAIN_IN_NETNS="1")
    p = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
    print(p.stdout[-3000:])
    print(p.stderr[-2000:])
    return p


def odometry_result(out):
    m = load(os.path.join(out, "metrics.json"))
    print("e_f %.4g / %.4g m against the true pose, odometry drift max %.4g m final %.4g m, rms_e_table3 %.4g / %.4g m"
          % (*m["e_final"], m["odometry_drift_max_m"], m["odometry_drift_final_m"], *m["rms_e_table3"]))
    return m


def case_lockstep_s1_native(a):
    out = os.path.join(a.work, "run")
    p = run_main(a, out, "--pose-source", "odometry", *S1_START)
    expect(p.returncode == 0, f"run-main exit 0 (got {p.returncode})")
    expect("log.csv identical to wmr-sim --wire-quantisation (7000 rows)" in p.stdout, "lockstep log.csv = wmr-sim's")
    expect("metrics.json identical to wmr-sim --wire-quantisation" in p.stdout, "metrics.json = wmr-sim's")
    emu = open(os.path.join(out, "emulator.txt")).read()
    # No localisation node: per period 2 MotorStatus, heartbeats of the two drivers every 5th period only.
    expect("frames sent 16800," in emu, "the emulator sent no pose frames (16800 = 7000 x 2 + 1400 x 2)")
    m = odometry_result(out)
    expect(max(m["e_final"]) < 0.1, "S1 converges on odometry (e_f < 0.1 m against the true pose)")
    expect(m["odometry_drift_max_m"] < 0.01, "odometry drift below 1 cm over the 140 s")
    expect(m["diverged"] is False and m["estimate_runaway"] is False, "no bad-gain flag")


def small_indoor(a, profile):
    out = os.path.join(a.work, "run")
    p = run_main(a, out, "--config", os.path.join(a.root, "configs", "examples", "small_indoor.ini"),
                 "--pose-source", "odometry", "--driver-profile", profile)
    expect(p.returncode == 0, f"run-main exit 0 (got {p.returncode})")
    # Every profile: wmr-sim's model of the profile's wire (vesc, cia402: the in-process pair) gives this log.
    expect("log.csv identical to wmr-sim --wire-quantisation (3000 rows)" in p.stdout, "lockstep log.csv = wmr-sim's")
    expect("metrics.json identical to wmr-sim --wire-quantisation" in p.stdout, "metrics.json = wmr-sim's")
    m = odometry_result(out)
    expect(max(m["e_final"]) < 0.05, f"{profile}: converges (e_f < 0.05 m against the true pose)")
    expect(m["odometry_drift_final_m"] < 0.02, f"{profile}: odometry drift at the end below 2 cm")
    fw = open(os.path.join(out, "firmware.txt")).read()
    expect("pose source odometry" in fw, "the firmware says it runs on odometry")


def merge_err(a, work):
    subprocess.run([os.path.join(a.bin_dir, "sim/node/wmr-hil-log"), "--plant", os.path.join(work, "plant.csv"),
                    "--out", os.path.join(work, "hil")], check=True)
    with open(os.path.join(work, "hil", "log.csv"), newline="") as f:
        return list(csv.DictReader(f))


def case_sender(a):
    work = a.work
    os.makedirs(work, exist_ok=True)
    port = 47311
    tf = 10
    sender = subprocess.Popen(["/usr/bin/python3", os.path.join(a.root, "tools", "localisation", "wmr_pose_sender.py"),
                               "--bus", BUS, "--input", f"udp:{port}"],
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    first = sender.stdout.readline()
    if not first.rstrip().endswith(": ready"):
        sender.kill()
        fail("the sender did not start: %s%s" % (first, sender.communicate()[0]))
    print(first.rstrip())
    emu_cmd = [os.path.join(a.bin_dir, "sim/node/wmr-emulator"), "--bus", BUS, "--mode", "realtime", "--scenario", "fig3",
               "--tf", str(tf), "--initial-pose", "3.5,7.5,0.46", "--no-localisation", "--pose-out", f"udp:{port}",
               "--log", os.path.join(work, "plant.csv")]
    fw_cmd = [os.path.join(a.bin_dir, "firmware/runtime/wmr-firmware"), "--bus", BUS, "--mode", "realtime",
              "--scenario", "fig3", "--tf", str(tf), "--log", os.path.join(work, "firmware.csv"),
              "--stats", os.path.join(work, "stats.json")]
    print("+ " + " ".join(emu_cmd))
    print("+ " + " ".join(fw_cmd))
    emu = subprocess.Popen(emu_cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    fw = subprocess.run(fw_cmd, capture_output=True, text=True, timeout=120)
    emu_out, _ = emu.communicate(timeout=60)
    sender.terminate()
    s_out, _ = sender.communicate(timeout=30)
    print(fw.stdout[-1500:], fw.stderr[-800:], emu_out[-800:], s_out)
    expect(fw.returncode == 0, f"wmr-firmware exit 0 (got {fw.returncode})")
    expect(emu.returncode == 0, f"wmr-emulator exit 0 (got {emu.returncode})")
    st = load(os.path.join(work, "stats.json"))
    pairs = st.get("pose_pairs", st.get("counters", {}).get("pose_pairs"))
    print("firmware stats: pose pairs", pairs)
    sent = int(s_out.split("poses sent")[0].split()[-1]) if "poses sent" in s_out else 0
    expect(sent >= 250, f"the sender sent {sent} poses (10 s at 50 Hz, real time)")
    rows = merge_err(a, work)
    err = [math.hypot(float(r["e1_m"]), float(r["e2_m"])) for r in rows]
    e0 = err[0]
    tail = [e for r, e in zip(rows, err) if float(r["t_s"]) >= tf - 2.0]
    fwrows = list(csv.DictReader(open(os.path.join(work, "firmware.csv"), newline="")))
    driving = sum(1 for r in fwrows if r["mode"] == "1")
    print("|e(0)| = %.3f m, max |e| over the last 2 s = %.3f m; %d of %d cycles drove" % (e0, max(tail), driving, len(fwrows)))
    expect(driving > len(fwrows) // 2, "the firmware drove on the sender's poses")
    expect(max(tail) < 0.4 * e0, "the loop converges on the external sender's poses")


def wrong_polarity(a, profile):
    """The emulator's left counter counts down going forwards (--counter-inverted L). left_polarity = normal:
    the firmware's start-up polarity check stops the motors within the first seconds of driving and the run
    exits 4 with a message naming the wheel and the key; left_polarity = inverted: no fault, it converges."""
    cfg = os.path.join(a.root, "configs", "examples", "small_indoor.ini")
    inverted = ["--no-compare", "--driver-profile", profile, "--emulator-args", "--counter-inverted L"]
    out = os.path.join(a.work, "wrong")
    p = run_main(a, out, "--config", cfg, "--pose-source", "odometry", *inverted)
    expect(p.returncode == 4, f"{profile}: run-main exit 4 on the wrong polarity (got {p.returncode})")
    fw = open(os.path.join(out, "firmware.txt")).read()
    expect("odometry polarity check FAILED: the left wheel's counter moved against its command" in fw and
           "[localisation] left_polarity is wrong" in fw and "exit status 4" in fw,
           f"{profile}: the firmware names the left wheel, its key, and exits 4")
    expect("the right wheel's counter" not in fw, f"{profile}: and not the right wheel")
    rows = list(csv.DictReader(open(os.path.join(out, "firmware.csv"), newline="")))
    rate = 1.0 / (float(rows[1]["t_s"]) - float(rows[0]["t_s"]))
    faulted = [int(r["k"]) for r in rows if r["reason"] == "15"]
    drove = [int(r["k"]) for r in rows if r["mode"] == "1"]
    expect(faulted and drove, f"{profile}: it drove, then fault odometry_polarity (15)")
    first_drive_s = drove[0] / rate
    fault_s = faulted[0] / rate
    print(f"{profile}: first driving cycle at {first_drive_s:.3f} s, polarity fault at {fault_s:.3f} s")
    expect(fault_s - first_drive_s < 3.0, f"{profile}: stopped within 3 s of driving ({fault_s - first_drive_s:.2f} s)")
    expect(not any(k >= faulted[0] for k in drove), f"{profile}: no driving cycle after the fault (latched)")
    out = os.path.join(a.work, "right")
    p = run_main(a, out, "--config", cfg, "--pose-source", "odometry", "--set", "left_polarity=inverted", *inverted)
    expect(p.returncode == 0, f"{profile}: left_polarity = inverted: run-main exit 0 (got {p.returncode})")
    fw = open(os.path.join(out, "firmware.txt")).read()
    expect("polarity check FAILED" not in fw, f"{profile}: left_polarity = inverted: no polarity fault")
    m = odometry_result(out)
    expect(max(m["e_final"]) < 0.05, f"{profile}: and the run converges (e_f < 0.05 m)")


def case_cia402_never_boot(a):
    out = os.path.join(a.work, "run")
    p = run_main(a, out, "--driver-profile", "cia402", "--tf", "4", "--no-compare",
                 "--emulator-args", "--drive-never-boot L")
    expect(p.returncode == 4, f"run-main exit 4 (got {p.returncode})")
    fw = open(os.path.join(out, "firmware.txt")).read()
    expect("never drove" in fw and "exit status 4" in fw, "the firmware says it never drove, exit status 4")
    expect("drive never booted" in fw, "and names the drive that never booted")


def case_diverging_gains(a):
    cfg = os.path.join(a.root, "configs", "examples", "small_indoor.ini")
    bad = ["--set", "sofbc_Lambda_per_s=200"]
    sim_out = os.path.join(a.work, "sim")
    p = subprocess.run([os.path.join(a.bin_dir, "sim/wmr-sim"), "--config", cfg, "--out", sim_out] + bad,
                       capture_output=True, text=True, timeout=300)
    print(p.stdout, p.stderr)
    expect(p.returncode == 5, f"wmr-sim exit 5 (got {p.returncode})")
    expect("diverged         YES" in p.stdout, "the summary says diverged")
    m = load(os.path.join(sim_out, "metrics.json"))
    expect(m["diverged"] is True and m["error_max_after_settle_m"] > m["divergence_bound_m"],
           "metrics.json: diverged, max |e| after settling %.3g m > bound %.3g m" % (
               m["error_max_after_settle_m"], m["divergence_bound_m"]))
    good = subprocess.run([os.path.join(a.bin_dir, "sim/wmr-sim"), "--config", cfg, "--out", sim_out + "_good", "--quiet"],
                          capture_output=True, text=True, timeout=300)
    expect(good.returncode == 0 and load(os.path.join(sim_out + "_good", "metrics.json"))["diverged"] is False,
           "the tuned gains do not diverge (exit 0)")
    out = os.path.join(a.work, "run")
    p = run_main(a, out, "--config", cfg, *bad)
    expect(p.returncode == 5, f"run-main exit 5 on the diverging gains (got {p.returncode})")


def realtime_attempt(a, profile, out):
    """One real-time run on wheel odometry, no localisation node: Scenario Fig. 3 (10 s, the robot 0.87 m off the
    path) through scripts/run-main.sh --mode realtime --pose-source odometry, on a.bus (the vcan guest:
    SocketCAN vcan0). Converges: max |e| against the TRUE pose over [tf - 3 s, tf - 0.5 s] below 0.4 |e(0)|;
    the firmware drove in most cycles and no polarity fault. Returns (why it failed or None, cycles missed)."""
    tf = 10
    p = run_main(a, out, "--mode", "realtime", "--bus", a.bus, "--scenario", "fig3", "--tf", str(tf),
                 "--driver-profile", profile, "--pose-source", "odometry",
                 "--set", "initial_x_m=3.5", "--set", "initial_y_m=7.5", "--set", "initial_phi_rad=0.46",
                 "--emulator-args", "--initial-pose 3.5,7.5,0.46")
    fw = open(os.path.join(out, "firmware.txt")).read()
    missed = re.search(r"missed (\d+)", fw)
    n_missed = int(missed.group(1)) if missed else 0
    if p.returncode != 0:
        return f"{profile}: run-main exit 0 (got {p.returncode})", n_missed
    if "pose source odometry" not in fw or "polarity check FAILED" in fw:
        return f"{profile}: the firmware ran on odometry, no polarity fault", n_missed
    fwrows = list(csv.DictReader(open(os.path.join(out, "firmware.csv"), newline="")))
    driving = sum(1 for r in fwrows if r["mode"] == "1")
    rows = list(csv.DictReader(open(os.path.join(out, "log.csv"), newline="")))
    err = [math.hypot(float(r["e1_m"]), float(r["e2_m"])) for r in rows]
    tail = [e for r, e in zip(rows, err) if tf - 3.0 <= float(r["t_s"]) <= tf - 0.5]
    at_end = [e for r, e in zip(rows, err) if float(r["t_s"]) <= tf - 0.5][-1]
    print("%s on %s: |e(0)| = %.3f m, max |e| over [%d, %.1f] s = %.4f m, |e| at %.1f s = %.4f m against the TRUE "
          "pose; %d of %d cycles drove, %d missed" % (profile, a.bus, err[0], tf - 3, tf - 0.5, max(tail), tf - 0.5,
                                                      at_end, driving, len(fwrows), n_missed))
    if n_missed * 4 > n_missed + len(fwrows):
        # A host so loaded that the loop missed more than a quarter of its deadlines: its convergence says
        # nothing about the firmware (deadlines are not pass/fail); reported, and the test is skipped.
        print(f"NOT JUDGED: the loop missed {n_missed} of {n_missed + len(fwrows)} cycles (a loaded host)")
        sys.exit(77)
    if driving <= len(fwrows) // 2:
        return f"{profile}: the firmware drove in most cycles", n_missed
    if max(tail) >= 0.4 * err[0]:
        return f"{profile}: converges in real time on odometry", n_missed
    return None, n_missed


def realtime_odometry(a, profile):
    """realtime_attempt, judged. A first attempt that failed while the loop missed deadlines (a loaded host:
    stale-status faults and controller resets follow missed cycles) is run once more, and the second attempt
    decides; a failure without a missed cycle fails at once."""
    for attempt in range(2):
        why, n_missed = realtime_attempt(a, profile, os.path.join(a.work, "run%d" % attempt))
        if why is None:
            print("ok   " + profile + ": converges in real time on odometry (attempt %d)" % (attempt + 1))
            return
        if attempt == 0 and n_missed > 0:
            print(f"RETRY: not met: {why}, with {n_missed} missed cycles (deadlines on a shared host)")
            continue
        fail(why)

CASES = {
    "lockstep-s1-native": case_lockstep_s1_native,
    "small-indoor-native": lambda a: small_indoor(a, "native"),
    "small-indoor-vesc": lambda a: small_indoor(a, "vesc"),
    "small-indoor-cia402": lambda a: small_indoor(a, "cia402"),
    "sender": case_sender,
    "wrong-polarity-native": lambda a: wrong_polarity(a, "native"),
    "wrong-polarity-vesc": lambda a: wrong_polarity(a, "vesc"),
    "wrong-polarity-cia402": lambda a: wrong_polarity(a, "cia402"),
    "cia402-never-boot": case_cia402_never_boot,
    "diverging-gains": case_diverging_gains,
    "realtime-native": lambda a: realtime_odometry(a, "native"),
    "realtime-vesc": lambda a: realtime_odometry(a, "vesc"),
    "realtime-cia402": lambda a: realtime_odometry(a, "cia402"),
}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("case", choices=sorted(CASES))
    ap.add_argument("--root", required=True)
    ap.add_argument("--bin-dir", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--bus", default=BUS, help="the realtime-* cases' bus (e.g. socketcan:vcan0 in the vcan guest)")
    ap.add_argument("--no-netns", action="store_true", help="run where the bus is (the vcan guest), no namespace")
    a = ap.parse_args()
    if not a.no_netns:
        setup_netns()
    os.makedirs(a.work, exist_ok=True)
    t0 = time.monotonic()
    CASES[a.case](a)
    print("OK (%.1f s)" % (time.monotonic() - t0))


if __name__ == "__main__":
    main()
