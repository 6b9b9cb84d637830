#!/usr/bin/python3
"""Board tests (CTest label board): boots the emulated onboard computer (tools/board/run-in-board.sh:
qemu-system-aarch64, Debian's arm64 kernel, SJA1000 controllers can0/can1 on one qemu CAN bus), runs
tests/board/board_guest.sh GROUP there, then checks what it left in WORK.

  bringup  can0 and can1 as deploy/ says (80-can0.network's BitRate and RestartSec, 80-can0.link's
           TransmitQueueLength, read here independently of deploy/can-up.sh), ERROR-ACTIVE, an SJA1000;
           a frame sent on can0 arrives on can1.
  loop     the closed loop per case PROFILE:MODE:RATE:SECONDS (aarch64-static wmr-firmware on can0,
           wmr-emulator on can1, fig3 gains from |e(0)| = 0.87 m): both exit 0 (real time: the firmware may
           end with 4, a latched driver fault: its reaction to missed cycles); lockstep runs every cycle
           with no timeout and converges; real time covers the run (ran + missed); the firmware never
           drives on stale pose data; the final 0 V command is sent. Missed cycles, ENOBUFS, receive
           overruns, bus state changes, exec-time percentiles and real-time convergence are printed
           (emulation on a shared host: informational).
  burst    one real-time case while cangen floods can2 with foreign frames: the same checks, and every
           frame the burst cost the loop is counted somewhere (missed cycles, stale pose, overruns).
  deploy   deploy/install.sh into the guest's /, the firmware started with the installed unit's ExecStart
           line and stopped by SIGTERM (the unit's KillSignal) once the emulator's run is over: it ran the
           configuration it was given (stats config_file), in real time, converged, and exited 0.
Timing is never a pass/fail criterion (TCG emulation on a shared machine)."""
import argparse
import csv
import json
import math
import os
import re
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
SRC = os.path.dirname(os.path.dirname(HERE))
RUNNER = os.path.join(SRC, "tools", "board", "run-in-board.sh")
GUEST = os.path.join(HERE, "board_guest.sh")
POSE_STALE_CYCLES = 3  # the firmware's default [supervisor] pose_stale_cycles (--pose-stale)


def fail(msg):
    print("FAIL: " + msg)
    sys.exit(1)


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        fail(path + " is empty")
    return rows


def read_json(path):
    with open(path) as f:
        return json.load(f)


def systemd_value(path, key):
    """The last KEY= of a systemd-networkd file (comments dropped)."""
    val = None
    with open(path) as f:
        for line in f:
            line = line.split("#", 1)[0].strip()
            if line.startswith(key + "="):
                val = line.split("=", 1)[1].strip()
    if val is None:
        fail("%s has no %s=" % (path, key))
    return val


def deploy_can_settings():
    net = os.path.join(SRC, "deploy", "80-can0.network")
    link = os.path.join(SRC, "deploy", "80-can0.link")
    br = systemd_value(net, "BitRate")
    mult = {"K": 1000, "M": 1000000}.get(br[-1:].upper(), 1)
    bitrate = int(br[:-1] if mult != 1 else br) * mult
    rs = systemd_value(net, "RestartSec")
    restart_ms = int(rs[:-2]) if rs.endswith("ms") else int(round(float(rs.rstrip("s")) * 1000))
    qlen = int(systemd_value(link, "TransmitQueueLength"))
    return bitrate, restart_ms, qlen


def parse_ip(path):
    """The fields of `ip -details -statistics -statistics link show` we report and check."""
    text = open(path).read()
    out = {"text": text}

    def num(pattern, key):
        m = re.search(pattern, text)
        out[key] = int(m.group(1)) if m else None

    num(r"bitrate (\d+)", "bitrate")
    num(r"restart-ms (\d+)", "restart_ms")
    num(r"qlen (\d+)", "qlen")
    m = re.search(r"can state (\S+)", text)
    out["state"] = m.group(1) if m else None
    m = re.search(r"re-started bus-errors arbit-lost error-warn error-pass bus-off\s+(\d+)\s+(\d+)\s+(\d+)\s+(\d+)\s+(\d+)\s+(\d+)",
                  text)
    if m:
        for k, v in zip(("restarts", "bus_errors", "arbitration_lost", "error_warning", "error_passive", "bus_off"),
                        m.groups()):
            out[k] = int(v)
    m = re.search(r"RX:\s+bytes\s+packets\s+errors\s+dropped\s+missed\s+mcast\s+(\d+)\s+(\d+)\s+(\d+)\s+(\d+)\s+(\d+)", text)
    if m:
        out["rx_packets"], out["rx_errors"], out["rx_dropped"], out["rx_missed"] = (int(x) for x in m.groups()[1:5])
    m = re.search(r"RX errors:\s+length\s+crc\s+frame\s+fifo\s+overrun\s+(\d+)\s+(\d+)\s+(\d+)\s+(\d+)\s+(\d+)", text)
    if m:
        out["rx_fifo"], out["rx_overrun"] = int(m.group(4)), int(m.group(5))
    m = re.search(r"TX:\s+bytes\s+packets\s+errors\s+dropped\s+carrier\s+collsns\s+(\d+)\s+(\d+)\s+(\d+)\s+(\d+)", text)
    if m:
        out["tx_packets"], out["tx_errors"], out["tx_dropped"] = (int(x) for x in m.groups()[1:4])
    m = re.search(r"TX errors:\s+aborted\s+fifo\s+window\s+heartbt\s+transns\s+(\d+)\s+(\d+)\s+(\d+)\s+(\d+)\s+(\d+)", text)
    if m:
        out["tx_timeouts"] = int(m.group(5))
    return out


def ip_delta(d, ifc):
    a, b = parse_ip(os.path.join(d, "ip_%s_before.txt" % ifc)), parse_ip(os.path.join(d, "ip_%s_after.txt" % ifc))
    keys = ("rx_packets", "rx_dropped", "rx_missed", "rx_fifo", "rx_overrun", "tx_packets", "tx_dropped", "tx_errors",
            "tx_timeouts", "restarts", "bus_errors", "error_warning", "error_passive", "bus_off")
    delta = {k: (b.get(k) or 0) - (a.get(k) or 0) for k in keys}
    delta["state_after"] = b.get("state")
    return delta


def boot(args, guest_args, can=2):
    cmd = [RUNNER, "--build-dir", args.build_dir, "--kernel", args.kernel, "--timeout", str(args.timeout),
           "--can", str(can), "--", GUEST] + guest_args
    print("+ " + " ".join(cmd), flush=True)
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    print(p.stdout)
    m = re.search(r"boot to /init (\S+) s", p.stdout)
    print("board: boot to /init %s s (%s kernel)" % (m.group(1) if m else "n/a", args.kernel))
    return p.returncode, p.stdout


def err_norm(r):
    return math.hypot(float(r["e1_m"]), float(r["e2_m"]))


def percentile(xs, q):
    xs = sorted(xs)
    if not xs:
        return float("nan")
    return xs[min(len(xs) - 1, int(math.ceil(q * len(xs))) - 1)]


def check_case(d, burst=False):
    profile, mode, rate, tf = open(os.path.join(d, "case")).read().split()[:4]
    rate, tf = int(rate), float(tf)
    name = "%s %s %d Hz" % (profile, mode, rate)
    n = int(round(tf * rate))
    rc_fw = int(open(os.path.join(d, "rc.firmware")).read())
    rc_emu = int(open(os.path.join(d, "rc.emulator")).read())
    # Real time on the emulated board: a run that ends in a latched driver fault (exit 4, hal/util/exit_status.hpp)
    # is the firmware's safety reaction to the host's timing (a CiA 402 drive's heartbeat consumer, 0x1016 =
    # 3 loop periods, trips when TCG delays the firmware by a few cycles): reported, and the
    # safety checks below still decide. Lockstep must end with 0.
    fw_ok = rc_fw == 0 or (mode == "realtime" and rc_fw == 4)
    if rc_fw == 4 and fw_ok:
        print("%s: the run ended in a latched fault (exit 4), the firmware's reaction to missed cycles:" % name)
        print("".join(l for l in open(os.path.join(d, "fw.out")) if "motors off" in l or "ended in" in l))
    if not fw_ok or rc_emu != 0:
        print(open(os.path.join(d, "fw.out")).read())
        print(open(os.path.join(d, "emu.out")).read())
        fail("%s: firmware exit %d, emulator exit %d" % (name, rc_fw, rc_emu))
    st = read_json(os.path.join(d, "fw_stats.json"))
    if st["driver_profile"] != profile or st["rate_hz"] != rate or st["mode"] != mode:
        fail("%s: the firmware ran %s %s %s Hz" % (name, st["driver_profile"], st["mode"], st["rate_hz"]))
    # The stats file and the start-up line name the build that ran (hal/util/version.hpp).
    if "aarch64-Linux static" not in st.get("version", "") or st["version"] not in open(os.path.join(d, "fw.out")).read():
        fail("%s: the stats file's version %r is not the aarch64-static build's start-up line" % (name, st.get("version")))
    ran, missed = st["cycles_run"], st["missed_cycles"]
    if mode == "lockstep":
        if ran != n or missed != 0 or st["lockstep_timeouts"] != 0:
            fail("%s: %d of %d cycles, missed %d, lockstep timeouts %d" % (name, ran, n, missed, st["lockstep_timeouts"]))
    else:
        # k counts skipped cycles too: the loop ends at k >= n (a last overrun may jump past it).
        if not n <= ran + missed <= n + n // 10:
            fail("%s: the loop covered %d cycles (ran + missed), expected %d" % (name, ran + missed, n))
        if ran < n // 10:
            fail("%s: only %d of %d cycles ran" % (name, ran, n))
    if st["final_off_sent"] == 0 or st["final_off_failed"] != 0:
        fail("%s: final 0 V command sent %d, failed %d" % (name, st["final_off_sent"], st["final_off_failed"]))
    fw = read_csv(os.path.join(d, "fw.csv"))
    # Never drives on stale data: every cycle that commands the motors has a pose no older than the limit.
    stale = [r for r in fw if int(r["mode"]) == 1 and int(r["pose_age"]) > POSE_STALE_CYCLES]
    if stale:
        fail("%s: %d cycles drove on a pose older than %d cycles (first k %s, age %s)" % (
            name, len(stale), POSE_STALE_CYCLES, stale[0]["k"], stale[0]["pose_age"]))
    driving = sum(1 for r in fw if int(r["mode"]) == 1)
    plant = read_csv(os.path.join(d, "plant.csv"))
    e0 = err_norm(plant[0])
    t_end = float(plant[-1]["t_s"])
    e_end = max(err_norm(r) for r in plant if float(r["t_s"]) >= t_end - 2.0)
    converged = e_end < 0.4 * e0
    # Lockstep is deterministic: it must converge. In real time the emulated board runs at the host's mercy
    # (TCG; a loaded 2-core host makes the firmware miss a third of its cycles and the emulator's plant lag
    # behind): convergence is reported, and safety (above) is what fails the test.
    if mode == "lockstep" and not converged:
        fail("%s: no convergence: max |e| over the last 2 s %.3f m vs |e(0)| %.3f m" % (name, e_end, e0))
    ex = [float(r["exec_us"]) for r in fw]
    b = st["bus"]
    i0, i1 = ip_delta(d, "can0"), ip_delta(d, "can1")
    print("%-26s cycles %d/%d ran, missed %d, driving %d; |e| %.3f -> %.3f m (%s); ENOBUFS (tx would block) %d, tx dropped %d; "
          "rx dropped oldest %d, buffer full %d; stale pose on arrival %d; error frames %d, bus-off %d; exec us p50 %.0f "
          "p90 %.0f p99 %.0f max %.0f" % (
              name + ":", ran, n, missed, driving, e0, e_end, "converged" if converged else "NOT converged",
              b["tx_would_block"], b["tx_dropped"],
              st["rx_dropped_oldest"], st["rx_buffer_full"], st["pose_stale_on_arrival"], b["error_frames"],
              b["bus_off_events"], percentile(ex, 0.5), percentile(ex, 0.9), percentile(ex, 0.99), max(ex)))
    for ifc, dl in (("can0", i0), ("can1", i1)):
        print("  %s: rx %d (dropped %d, missed %d, fifo %d, overrun %d), tx %d (dropped %d, errors %d, timeouts %d); "
              "state changes: warning %d, passive %d, bus-off %d, restarts %d; now %s" % (
                  ifc, dl["rx_packets"], dl["rx_dropped"], dl["rx_missed"], dl["rx_fifo"], dl["rx_overrun"],
                  dl["tx_packets"], dl["tx_dropped"], dl["tx_errors"], dl["tx_timeouts"], dl["error_warning"],
                  dl["error_passive"], dl["bus_off"], dl["restarts"], dl["state_after"]))
    return st, i0, i1


def group_bringup(args, work):
    rc, out = boot(args, ["bringup", work])
    if rc != 0:
        fail("the guest run failed (exit %d)" % rc)
    bitrate, restart_ms, qlen = deploy_can_settings()
    for ifc in ("can0", "can1"):
        ip = parse_ip(os.path.join(work, "ip_%s_up.txt" % ifc))
        if (ip["bitrate"], ip["restart_ms"], ip["qlen"]) != (bitrate, restart_ms, qlen):
            fail("%s: bitrate %s restart-ms %s qlen %s, deploy/ says %d %d %d" % (
                ifc, ip["bitrate"], ip["restart_ms"], ip["qlen"], bitrate, restart_ms, qlen))
        if ip["state"] != "ERROR-ACTIVE" or "sja1000" not in ip["text"] or "UP" not in ip["text"].split(">")[0]:
            fail("%s: not an SJA1000 up and ERROR-ACTIVE:\n%s" % (ifc, ip["text"]))
        print("%s: up, %s, bitrate %d, restart-ms %d, qlen %d, SJA1000 (kvaser_pci)" % (
            ifc, ip["state"], ip["bitrate"], ip["restart_ms"], ip["qlen"]))
    dump = open(os.path.join(work, "candump.txt")).read()
    if not re.search(r"\bcan1 123#DEADBEEF\b", dump):
        fail("the frame sent on can0 did not arrive on can1: %r" % dump)
    print("can0 -> can1: 123#DEADBEEF received; guest kernel %s" % open(os.path.join(work, "uname.txt")).read().strip())


def host_load():
    try:
        return open("/proc/loadavg").read().split()[0]
    except OSError:
        return "?"


def group_loop(args, work):
    print("host load average before the boot: %s" % host_load())
    rc, out = boot(args, ["loop", work, args.bin_dir] + args.cases)
    print("host load average after the run: %s" % host_load())
    for c in args.cases:
        p, m, r, _ = c.split(":")
        d = os.path.join(work, "%s-%s-%s" % (p, m, r))
        if not os.path.exists(os.path.join(d, "case")):
            fail("case %s did not finish in the guest (exit %d)" % (c, rc))
        check_case(d)
    # The guest's status is the first failing program's (board_guest.sh): each case's own statuses were
    # judged above, so only a status that none of them explains fails the run here.
    judged = set()
    for c in args.cases:
        p, m, r, _ = c.split(":")
        d = os.path.join(work, "%s-%s-%s" % (p, m, r))
        judged |= {int(open(os.path.join(d, f)).read()) for f in ("rc.firmware", "rc.emulator")}
    if rc != 0 and rc not in judged:
        fail("the guest run failed (exit %d)" % rc)
    print("OK: %d cases" % len(args.cases))


def group_burst(args, work):
    rc, out = boot(args, ["burst", work, args.bin_dir, args.cases[0], str(args.burst_frames)], can=3)
    p, m, r, _ = args.cases[0].split(":")
    d = os.path.join(work, "burst-%s-%s-%s" % (p, m, r))
    if not os.path.exists(os.path.join(d, "case")):
        fail("the burst case did not finish in the guest (exit %d)" % rc)
    st, i0, i1 = check_case(d, burst=True)
    if rc != 0:
        fail("the guest run failed (exit %d)" % rc)
    cg = open(os.path.join(d, "cangen.out")).read().strip()
    if int(open(os.path.join(d, "rc.cangen")).read()) != 0:
        fail("cangen failed: " + cg)
    # The burst reached the firmware's controller: every frame that left can2 (its TX count; cangen skips
    # those its queue refuses) arrived on can0 or is counted there as lost (beyond the emulator's frames
    # from can1), and the burst was a burst (at least 1000 frames, ~1 s of a full 500 kbit/s bus).
    i2 = ip_delta(d, "can2")
    sent = i2["tx_packets"]
    seen0 = i0["rx_packets"] + i0["rx_dropped"] + i0["rx_overrun"] + i0["rx_missed"] - i1["tx_packets"]
    foreign = st["drivers"]["frames_foreign_id"] + st["frames_unknown"]
    print("burst: %d foreign frames sent on can2 (cangen: %s); can0 received %d frames in all, lost %d (overrun %d, dropped %d); "
          "the firmware counted %d unknown/foreign frames, %d missed cycles, %d poses stale on arrival, rx buffer full %d" % (
              args.burst_frames, cg or "no output", i0["rx_packets"], i0["rx_overrun"] + i0["rx_dropped"] + i0["rx_missed"], i0["rx_overrun"],
              i0["rx_dropped"], foreign, st["missed_cycles"], st["pose_stale_on_arrival"], st["rx_buffer_full"]))
    print("burst: can2 sent %d of the %d frames; %d reached can0 (or were counted lost there)" % (
        sent, args.burst_frames, seen0))
    if sent < 1000:
        fail("the burst was no burst: can2 sent %d frames" % sent)
    if seen0 < sent:
        fail("can0 neither received nor counted %d of the %d foreign frames" % (sent - seen0, sent))
    print("OK")


def group_deploy(args, work):
    rc, out = boot(args, ["deploy", work, args.bin_dir, str(args.seconds)])
    if rc != 0:
        fail("the guest run failed (exit %d)" % rc)
    unit = open(os.path.join(SRC, "deploy", "wmr-firmware.service")).read()
    line = open(os.path.join(work, "execstart.txt")).read().strip()
    if "--config /etc/wmr/robot.ini" not in line or line.split()[0] != "/usr/local/bin/wmr-firmware":
        fail("the installed unit's ExecStart is not the configured firmware: " + line)
    if "ExecStart=" + line.split()[0] not in unit:
        fail("the ExecStart read in the guest is not deploy/wmr-firmware.service's")
    st = read_json(os.path.join(work, "fw_stats.json"))
    if st["config_file"] != "/etc/wmr/robot.ini" or st["mode"] != "realtime" or st["result"] != "stopped":
        fail("the unit's firmware ran %s %s (%s)" % (st["config_file"], st["mode"], st["result"]))
    if "/etc/wmr/robot.ini" not in open(os.path.join(work, "install.out")).read():
        fail("install.sh did not check the configuration")
    if "--log /var/lib/wmr-firmware/cycles.csv" not in open(os.path.join(work, "fw.out")).read() and \
            not os.path.exists(os.path.join(work, "fw.csv")):
        fail("the environment file's extra flag did not reach the firmware")
    fw = read_csv(os.path.join(work, "fw.csv"))
    stale = [r for r in fw if int(r["mode"]) == 1 and int(r["pose_age"]) > POSE_STALE_CYCLES]
    if stale:
        fail("the unit's firmware drove on stale poses in %d cycles" % len(stale))
    plant = read_csv(os.path.join(work, "plant.csv"))
    e0 = err_norm(plant[0])
    e_end = max(err_norm(r) for r in plant if float(r["t_s"]) >= float(plant[-1]["t_s"]) - 2.0)
    print("deploy: ExecStart %s; ran %s (%s, %d Hz, profile %s, fingerprint %s, %s): %d cycles, missed %d, driving %d; "
          "plant |e| %.3f -> %.3f m" % (
              " ".join(line.split()), st["config_file"], st["mode"], st["rate_hz"], st["driver_profile"],
              st["config_fingerprint"], st["result"], st["cycles_run"], st["missed_cycles"], st["commands_enabled"],
              e0, e_end))
    if st["commands_enabled"] < st["cycles_run"] // 4:
        fail("the unit's firmware hardly drove: %d of %d cycles" % (st["commands_enabled"], st["cycles_run"]))
    print("OK")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("group", choices=("bringup", "loop", "burst", "deploy"))
    ap.add_argument("--build-dir", required=True, help="where run-in-board.sh keeps its image and runs")
    ap.add_argument("--bin-dir", help="the aarch64-static build tree (wmr-firmware, wmr-emulator)")
    ap.add_argument("--work", required=True)
    ap.add_argument("--kernel", default="arm64", choices=("arm64", "rt"))
    ap.add_argument("--timeout", type=int, default=600)
    ap.add_argument("--cases", nargs="*", default=[])
    ap.add_argument("--burst-frames", type=int, default=10000)
    ap.add_argument("--seconds", type=int, default=20)
    args = ap.parse_args()
    work = os.path.abspath(args.work)
    if os.path.isdir(work):
        subprocess.run(["rm", "-rf", work], check=True)
    os.makedirs(work)
    {"bringup": group_bringup, "loop": group_loop, "burst": group_burst, "deploy": group_deploy}[args.group](args, work)


if __name__ == "__main__":
    main()
