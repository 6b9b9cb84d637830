#!/usr/bin/python3
"""Record/replay over the UDP multicast bus, inside a private network namespace (CTests, label replay).

  udp_netns_check.py burst     --gen G --record R --replay P --work DIR
  udp_netns_check.py roundtrip --gen G --record R --replay P --work DIR

Run it as `unshare -n udp_netns_check.py ...` (see in_netns.sh): it refuses to run in the host's network
namespace, brings lo up and routes 224.0.0.0/4 to lo, so no datagram ever leaves this namespace.

burst:     20,000 frames at full speed (wmr-replay --ignore-timestamps) into wmr-record: every frame arrives,
           in order, the drop counter says 0.
roundtrip: a generated log (data, remote, error frames) is played (wmr-replay) and recorded (wmr-record)
           -> R0; R0 is replayed by wmr-replay and, in the same run, by python-can's can.player (R0 without
           error frames, see below), each recorded again -> R1, R2. R1 and R2 must hold exactly the frames
           they were given, in order; the inter-frame timing error against R0
           (median, p99) is printed for both, side by side. Timing is reported, never a pass/fail criterion.
           The recorders are stopped by SIGINT: the files must be complete and flushed.
firmware:  a lockstep Scenario 1 run (wmr-firmware + wmr-emulator, 140 s) is recorded; wmr-replay
           --through-firmware on that log must say identical (exit 0); with a changed gain, and with one
           recorded MotorCommand altered late in the log, it must exit 1 and name the first divergence.
           A plant frame moved after the firmware's reaction (the recorder's view of a multicast bus is
           not causal) still replays identically; moved past the next cycle's command it diverges.
           The same for a 5 s real-time run (--mode realtime): identical, and a changed nu diverges.
"""
import argparse
import os
import re
import shutil
import signal
import subprocess
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "support"))
from netns_check import private_netns  # noqa: E402

SKIP = 77
GROUP = "239.74.163.2"
BUS = "udp:" + GROUP


def read_log(path):
    """[(t_s, key)] with key = the frame text (id#data): an independent minimal reader."""
    out = []
    with open(path, encoding="ascii") as f:
        for line in f:
            if not line.startswith("("):
                continue
            ts, _iface, frame = line.split()[:3]
            out.append((float(ts[1:-1]), frame))
    return out


def read_stats(path):
    with open(path, encoding="ascii") as f:
        return dict(l.strip().split("=", 1) for l in f if "=" in l)


class Recorder:
    def __init__(self, binary, log, extra=()):
        self.log = log
        self.p = subprocess.Popen([binary, "--bus", BUS, "--candump", log, *extra],
                                  stderr=subprocess.PIPE, text=True)
        line = self.p.stderr.readline()  # "wmr-record: recording from ..." once the bus is open
        if "recording from" not in line:
            raise SystemExit(f"wmr-record did not start: {line}{self.p.stderr.read()}")

    def stop(self, sig=signal.SIGINT):
        if self.p.poll() is None:
            self.p.send_signal(sig)
        rest = self.p.stderr.read()
        rc = self.p.wait(timeout=30)
        sys.stdout.write(rest)
        if rc != 0:
            raise SystemExit(f"wmr-record exit {rc}")
        return read_stats(self.log + ".stats")


def check_burst(args):
    private_netns()
    gen = args.gen
    seq = os.path.join(args.work, "burst_in.log")
    out = os.path.join(args.work, "burst_rec.log")
    n = 20000
    subprocess.run([gen, "-o", seq, "--kinds", "seq", "--count", str(n)], check=True)
    pcap = os.path.join(args.work, "burst_rec.pcap")
    rec = Recorder(args.record, out, ["--count", str(n), "--duration", "15", "--pcap", pcap])
    subprocess.run([args.replay, seq, "--bus", BUS, "--ignore-timestamps"], check=True)
    rec.p.wait(timeout=60)
    stats = rec.stop()
    got = read_log(out)
    if int(stats["dropped"]) != 0 or int(stats["kernel_socket_drops"]) > 0:
        raise SystemExit(f"recorder dropped {stats['dropped']} frames in its ring, the kernel "
                         f"{stats['kernel_socket_drops']} datagrams")
    if len(got) != n:
        raise SystemExit(f"recorded {len(got)} of {n} frames")
    for k, (_, frame) in enumerate(got):
        seqno = int.from_bytes(bytes.fromhex(frame[4:12]), "little")
        if seqno != k:
            raise SystemExit(f"frame {k} carries sequence number {seqno}: lost or reordered")
    if shutil.which("tshark"):
        # the recorder's pcap holds the same frames (tshark decodes it as CAN)
        p = subprocess.run(["tshark", "-r", pcap, "-T", "fields", "-e", "can.id", "-e", "data.data"],
                           capture_output=True, text=True, check=True)
        rows = p.stdout.split("\n")[:-1]
        if len(rows) != n or any(int.from_bytes(bytes.fromhex(r.split("\t")[1][:8]), "little") != k
                                 for k, r in enumerate(rows)):
            raise SystemExit(f"the recorded pcap does not hold the {n} frames in order ({len(rows)} packets)")
        print(f"burst: tshark reads the recorded pcap: {len(rows)} CAN frames, in order")
    print(f"burst: {n} frames at full speed, all arrived in order, drop counter {stats['dropped']}, "
          f"kernel buffer overflows {stats['kernel_socket_drops']}, ring high water {stats['ring_high_water']}, "
          f"receive thread SCHED_FIFO {stats['rx_thread_sched_fifo']}")

    # The same burst while the recorder is frozen (SIGSTOP): the kernel buffer it asked for holds it all.
    if int(stats["udp_rcvbuf_bytes"]) >= 2 * n * 1500:
        out2 = os.path.join(args.work, "burst_frozen.log")
        rec = Recorder(args.record, out2, ["--count", str(n), "--duration", "30"])
        rec.p.send_signal(signal.SIGSTOP)
        subprocess.run([args.replay, seq, "--bus", BUS, "--ignore-timestamps", "--quiet"], check=True)
        rec.p.send_signal(signal.SIGCONT)
        rec.p.wait(timeout=40)
        st2 = rec.stop()
        got = read_log(out2)
        if len(got) != n or any(int.from_bytes(bytes.fromhex(f[4:12]), "little") != k for k, (_, f) in enumerate(got)):
            raise SystemExit(f"frozen recorder: {len(got)} of {n} frames in order; kernel drops "
                             f"{st2['kernel_socket_drops']}")
        print(f"burst: recorder frozen during the burst: all {n} frames arrived in order afterwards")
    else:
        print(f"burst: receive buffer {stats['udp_rcvbuf_bytes']} bytes (no CAP_NET_ADMIN?): frozen-recorder "
              "check not run")


def timing_errors(ref, got):
    """|inter-frame interval error| in microseconds, frame by frame."""
    return [abs((got[i][0] - got[i - 1][0]) - (ref[i][0] - ref[i - 1][0])) * 1e6 for i in range(1, len(ref))]


def pct(values, q):
    s = sorted(values)
    return s[min(len(s) - 1, int(q * (len(s) - 1) + 0.5))]


def same_frames(name, ref, got):
    if len(got) != len(ref):
        raise SystemExit(f"{name}: {len(got)} frames recorded, {len(ref)} expected")
    for k, (a, b) in enumerate(zip(ref, got)):
        if a[1] != b[1]:
            raise SystemExit(f"{name}: frame {k} differs: {b[1]} instead of {a[1]}")


def check_roundtrip(args):
    private_netns()
    gen = args.gen
    record = args.record
    replay = args.replay
    w = args.work
    src = os.path.join(w, "rt_source.log")
    # ~3 s of traffic: 1 ms period + 0..2 ms jitter; standard/extended data, remote and error frames
    subprocess.run([gen, "-o", src, "--kinds", "all", "--count", str(args.frames), "--period-us", "1000",
                    "--jitter-us", "2000", "--seed", "5"], check=True)

    r0 = os.path.join(w, "rt_R0.log")
    rec = Recorder(record, r0)
    subprocess.run([replay, src, "--bus", BUS, "--quiet"], check=True)
    time.sleep(0.3)
    st = rec.stop()
    ref = read_log(r0)
    same_frames("record of the generated traffic", read_log(src), ref)
    if st["stop"] != "signal":
        raise SystemExit(f"recorder stop reason {st['stop']}")

    results = {}
    r1 = os.path.join(w, "rt_R1_wmr.log")
    rec = Recorder(record, r1)
    p = subprocess.run([replay, r0, "--bus", BUS], capture_output=True, text=True)
    sys.stdout.write(p.stderr)
    if p.returncode != 0:
        raise SystemExit(f"wmr-replay exit {p.returncode}")
    time.sleep(0.3)
    st = rec.stop(signal.SIGTERM)  # SIGTERM stops as cleanly as SIGINT
    if st["stop"] != "signal":
        raise SystemExit(f"recorder stop reason {st['stop']}")
    got = read_log(r1)
    same_frames("wmr-replay", ref, got)
    results["wmr-replay"] = timing_errors(ref, got)

    # can.player gets R0 without its error frames: by default it does not send error frames, and
    # python-can 4.1's reader takes error frames without CAN_ERR_BUSERROR for extended data frames.
    r0_noerr = os.path.join(w, "rt_R0_no_error_frames.log")
    with open(r0, encoding="ascii") as fin, open(r0_noerr, "w", encoding="ascii") as fout:
        for line in fin:
            ident = line.split()[2].split("#")[0]
            if not (len(ident) == 8 and int(ident, 16) & 0x20000000):
                fout.write(line)
    ref_noerr = read_log(r0_noerr)
    r2 = os.path.join(w, "rt_R2_canplayer.log")
    rec = Recorder(record, r2)
    p = subprocess.run([args.python, "-m", "can.player", "-i", "udp_multicast", "-c", GROUP, r0_noerr],
                       capture_output=True, text=True)
    if p.returncode != 0:
        raise SystemExit(f"can.player exit {p.returncode}: {p.stderr[-2000:]}")
    time.sleep(0.3)
    rec.stop()
    got = read_log(r2)
    same_frames("python-can can.player", ref_noerr, got)
    results["can.player"] = timing_errors(ref_noerr, got)

    span = ref[-1][0] - ref[0][0]
    n_err = len(ref) - len(ref_noerr)
    print(f"\nround trip over {BUS}: {len(ref)} frames over {span:.2f} s (data, remote and {n_err} error frames);"
          f" identical through wmr-replay; identical through can.player on the {len(ref_noerr)} non-error frames")
    print(f"{'inter-frame timing error |dt_out - dt_in|':44s} {'median':>10s} {'p99':>10s} {'max':>10s}")
    for name, errs in results.items():
        print(f"{name:44s} {pct(errs, 0.5):8.1f}us {pct(errs, 0.99):8.1f}us {max(errs):8.1f}us")
    for name, r, base in (("wmr-replay", r1, ref), ("can.player", r2, ref_noerr)):
        got = read_log(r)
        drift = ((got[-1][0] - got[0][0]) - (base[-1][0] - base[0][0])) * 1e6
        print(f"{name:44s} end-to-end drift over the log: {drift:+.0f} us")


def check_candump(args):
    """wmr-record with candump's spellings: positional SPEC,FILTER,... (ID:MASK, 8-digit = 29-bit), -l (the
    candump-YYYY-MM-DD_HHMMSS.log name), -T MS (stop after MS without a frame), --iface; the log is read back
    by python-can's LogReader (and can-utils' log2long when installed)."""
    private_netns()
    import re
    log = os.path.join(args.work, "mixed.log")
    frames = ["123#01", "124#02", "00000123#03", "00000456#04", "456#05", "123#R", "7FF#06"]
    # candump: 123:7FF matches EFF and RTR too; 00000456:1FFFFFFF (EFF added to the id only, the mask has no
    # EFF bit) matches the standard 0x456 too.
    passes = ["123#01", "00000123#03", "00000456#04", "456#05", "123#R"]
    with open(log, "w") as f:
        for k, fr in enumerate(frames):
            f.write(f"(0000000001.{k * 1000:06d}) can0 {fr}\n")
    rec_dir = os.path.join(args.work, "rec")
    os.makedirs(rec_dir, exist_ok=True)
    for old in os.listdir(rec_dir):
        os.remove(os.path.join(rec_dir, old))
    t_idle_ms = 3000
    p = subprocess.Popen([args.record, f"{BUS},123:7FF,00000456:1FFFFFFF", "-l", "-T", str(t_idle_ms),
                          "--iface", "vcan1"], cwd=rec_dir, stderr=subprocess.PIPE, text=True)
    line = p.stderr.readline()
    if "recording from" not in line:
        raise SystemExit(f"wmr-record did not start: {line}{p.stderr.read()}")
    subprocess.run([args.replay, log, "--bus", BUS, "-t", "--quiet"], check=True)
    t0 = time.monotonic()
    rest = p.stderr.read()
    rc = p.wait(timeout=60)
    waited = time.monotonic() - t0
    sys.stdout.write(line + rest)
    if rc != 0:
        raise SystemExit(f"wmr-record exit {rc}")
    names = [n for n in os.listdir(rec_dir) if n.endswith(".log")]
    if len(names) != 1 or not re.fullmatch(r"candump-\d{4}-\d{2}-\d{2}_\d{6}\.log", names[0]):
        raise SystemExit(f"-l should write one candump-YYYY-MM-DD_HHMMSS.log, found {os.listdir(rec_dir)}")
    path = os.path.join(rec_dir, names[0])
    stats = read_stats(path + ".stats")
    if stats["stop"] != "idle-timeout" or stats["iface"] != "vcan1" or int(stats["filtered"]) != 2:
        raise SystemExit(f"stats: stop={stats['stop']} iface={stats['iface']} filtered={stats['filtered']}")
    got = [fr for _, fr in read_log(path)]
    if got != passes:
        raise SystemExit(f"recorded {got}, expected {passes}")
    import can
    msgs = list(can.LogReader(path))
    seen = [(m.arbitration_id, m.is_extended_id, m.is_remote_frame, m.channel) for m in msgs]
    want = [(0x123, False, False, "vcan1"), (0x123, True, False, "vcan1"), (0x456, True, False, "vcan1"),
            (0x456, False, False, "vcan1"), (0x123, False, True, "vcan1")]
    if seen != want:
        raise SystemExit(f"python-can reads {seen}, expected {want}")
    if shutil.which("log2long"):
        with open(path, "rb") as f:
            out = subprocess.run(["log2long"], stdin=f, capture_output=True, text=True, check=True).stdout
        if len(out.splitlines()) != len(passes):
            raise SystemExit(f"log2long read {len(out.splitlines())} frames")
    print(f"candump: {names[0]}, {len(got)} of {len(frames)} frames passed the filters, stopped by -T "
          f"{t_idle_ms} ms ({waited:.1f} s after the replay), read by python-can on vcan1")


def check_firmware(args):
    private_netns()
    w = args.work
    log = os.path.join(w, "s1_lockstep.log")
    rec = Recorder(args.record, log)
    emu = subprocess.Popen([args.emulator, "--bus", BUS, "--mode", "lockstep", "--scenario", "s1", "--tf", "140",
                            "--idle-timeout", "20", "--quiet"])
    subprocess.run([args.firmware, "--bus", BUS, "--mode", "lockstep", "--scenario", "s1", "--tf", "140", "--quiet"],
                   check=True, timeout=300)
    if emu.wait(timeout=60) != 0:
        raise SystemExit("wmr-emulator failed")
    time.sleep(0.3)
    st = rec.stop()
    frames = read_log(log)
    commands = [f for f in frames if f[1].startswith("201#")]
    print(f"recorded lockstep Scenario 1: {len(frames)} frames, {len(commands)} MotorCommandR, dropped {st['dropped']}")
    # 7000 cycles + the exit MotorCommand pair (mode off, 0 V) wmr-firmware sends on every way out; the
    # replay does not count it as a cycle.
    if len(commands) != 7001:
        raise SystemExit(f"expected 7000 cycles + the exit mode-off in the recording, got {len(commands)}")

    def through(logfile, *extra):
        p = subprocess.run([args.replay, "--through-firmware", logfile, "--scenario", "s1", *extra],
                           capture_output=True, text=True)
        print(f"$ wmr-replay --through-firmware {os.path.basename(logfile)} --scenario s1 {' '.join(extra)}"
              f"  -> exit {p.returncode}\n{p.stdout}{p.stderr}")
        return p

    def late_answers(out):
        m = re.search(r"(\d+) answers completed by frames recorded after", out)
        return int(m.group(1)) if m else -1

    p = through(log)
    if p.returncode != 0 or "identical: 7000 cycles" not in p.stdout:
        raise SystemExit("the unchanged firmware must reproduce the recording exactly")
    late0 = late_answers(p.stdout)  # the recording itself may hold some (the race below)
    p = through(log, "--set", "controller.sofbc_K1=50.5,50.5")
    if p.returncode != 1 or "DIVERGENCE at cycle" not in p.stdout:
        raise SystemExit("a changed gain must be reported as a divergence")
    # Alter one recorded MotorCommandL late in the log: the divergence must be found exactly there.
    tampered = os.path.join(w, "s1_tampered.log")
    with open(log, encoding="ascii") as f:
        lines = f.readlines()
    target_k = 5000
    seen = 0
    for i, line in enumerate(lines):
        if " 202#" in line:
            if seen == target_k:
                head, data = line.rstrip("\n").split("#")
                b = bytearray.fromhex(data)
                b[0] ^= 0x01  # 1 mV
                lines[i] = head + "#" + b.hex().upper() + "\n"
                break
            seen += 1
    with open(tampered, "w", encoding="ascii") as f:
        f.writelines(lines)
    p = through(tampered)
    if p.returncode != 1 or f"DIVERGENCE at cycle k={target_k} " not in p.stdout or "MotorCommandL" not in p.stdout:
        raise SystemExit(f"a 1 mV change of MotorCommandL at k={target_k} must be the first divergence")

    # A multicast bus does not order frames causally for a third socket: the recorder can queue the answer's
    # last frame after the firmware's reaction to it (seen in CI with the lockstep busy-poll). Move cycle
    # k's last plant frame after its MotorCommandR: still identical, counted as a late answer. Moved past
    # the next cycle's first command it cannot have been received in time: a divergence at k.
    def moved(name, target_k, past_commands):
        with open(log, encoding="ascii") as f:
            lines = f.readlines()
        starts = [i for i, line in enumerate(lines) if " 201#" in line]
        i = starts[target_k]
        j = i - 1
        while not any(f" {pid}#" in lines[j] for pid in ("181", "182", "300", "301")):
            j -= 1
        frame = lines.pop(j)
        lines.insert(starts[target_k + past_commands - 1], frame)  # after that MotorCommandR (indices shift by 1)
        out = os.path.join(w, name)
        with open(out, "w", encoding="ascii") as f:
            f.writelines(lines)
        return out
    p = through(moved("s1_reordered.log", 3000, 1))
    if p.returncode != 0 or "identical: 7000 cycles" not in p.stdout or late_answers(p.stdout) != late0 + 1:
        raise SystemExit("an answer frame recorded after the firmware's reaction must still replay identically")
    p = through(moved("s1_reordered_late.log", 3000, 2))
    if p.returncode != 1 or "DIVERGENCE at cycle k=3000 " not in p.stdout:
        raise SystemExit("an answer frame recorded after the next cycle's command must be a divergence at k=3000")

    # Real time (5 s): the drain boundary is not in the log; the replay resolves it from the outputs.
    rt = os.path.join(w, "s1_realtime.log")
    rec = Recorder(args.record, rt)
    emu = subprocess.Popen([args.emulator, "--bus", BUS, "--mode", "realtime", "--scenario", "s1", "--tf", "6",
                            "--quiet"])
    subprocess.run([args.firmware, "--bus", BUS, "--mode", "realtime", "--scenario", "s1", "--tf", "5", "--quiet"],
                   check=True, timeout=60)
    emu.wait(timeout=60)
    time.sleep(0.3)
    rec.stop()
    p = through(rt, "--mode", "realtime")
    if p.returncode != 0 or "identical:" not in p.stdout:
        raise SystemExit("the unchanged firmware must reproduce the real-time recording")
    p = through(rt, "--mode", "realtime", "--set", "controller.sofbc_nu=1.01")
    if p.returncode != 1 or "DIVERGENCE at cycle" not in p.stdout:
        raise SystemExit("a changed gain must be reported as a divergence (real time)")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("check", choices=["burst", "roundtrip", "firmware", "candump"])
    ap.add_argument("--firmware", help="wmr-firmware (firmware check)")
    ap.add_argument("--emulator", help="wmr-emulator (firmware check)")
    ap.add_argument("--gen", required=True, help="wmr-canlog-gen")
    ap.add_argument("--record", required=True, help="wmr-record")
    ap.add_argument("--replay", required=True, help="wmr-replay")
    ap.add_argument("--work", required=True)
    ap.add_argument("--python", default="/usr/bin/python3")
    ap.add_argument("--frames", type=int, default=1500)
    args = ap.parse_args()
    os.makedirs(args.work, exist_ok=True)
    {"burst": check_burst, "roundtrip": check_roundtrip, "firmware": check_firmware,
     "candump": check_candump}[args.check](args)


if __name__ == "__main__":
    main()
