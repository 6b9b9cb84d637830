#!/usr/bin/python3
"""Fault tests of the recording/replay tools (issue 10; CTests, labels replay;fault). Each asserts an outcome.

  fault_check.py CASE --record R --replay P --gen G [--firmware F --emulator E] --work DIR

fulldisk  (private netns) wmr-record to /dev/full and to a 1 MiB tmpfs (private mount namespace): exit 1,
          the message gives the frames really written, which is the file's line count; the file never ends
          in a partial line.
pcap      a valid --candump path and a bad --pcap path: exit 1, the existing candump file is untouched.
truncate  a log truncated while wmr-replay plays it: no signal, exit 1, a message that says so.
plain     a plain `candump` log (no -L): exit 1 naming the expected format; a line with a leading blank is
          a frame; CAN FD lines under --lenient are "unsupported (CAN FD)", not malformed.
loop      a one-frame log with --loop 0 is paced (a pass lasts >= 1 ms), it does not spin.
estop     (private netns) a lockstep run with an EStop is recorded; the EStop line moved to between the
          previous cycle's MotorStatus pair and its MotorCommandR (where a third node's frame lands) still
          replays identical through --through-firmware; moved into the previous cycle's answer it diverges.
"""
import argparse
import os
import shutil
import signal
import subprocess
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "support"))
from netns_check import private_netns  # noqa: E402

BUS = "udp:239.74.163.3"


def expect(cond, what):
    if not cond:
        raise SystemExit("FAIL: " + what)
    print("ok: " + what)


def run(cmd, **kw):
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=kw.pop("timeout", 120), **kw)
    print(f"$ {' '.join(cmd)} -> exit {p.returncode}\n{p.stdout}{p.stderr}", end="")
    return p


def start_recorder(cmd):
    p = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True)
    line = p.stderr.readline()
    if "recording from" not in line:
        raise SystemExit(f"wmr-record did not start: {line}{p.stderr.read()}")
    return p


def written_count(stderr):
    for line in stderr.splitlines():
        if "frames written" in line:
            return int(line.split("wmr-record: ")[1].split()[0])
    raise SystemExit("no 'frames written' line")


def check_fulldisk(a):
    private_netns()
    src = os.path.join(a.work, "src.log")
    subprocess.run([a.gen, "-o", src, "--kinds", "seq", "--count", "100000"], check=True)
    # /dev/full: every write fails.
    stats = os.path.join(a.work, "devfull.stats")
    rec = start_recorder([a.record, "--bus", BUS, "--candump", "/dev/full", "--stats", stats, "--no-rt"])
    run([a.replay, src, "--bus", BUS, "--ignore-timestamps", "--no-rt", "--quiet"])
    try:
        _, err = rec.communicate(timeout=10)  # stops by itself on the write error
    except subprocess.TimeoutExpired:
        rec.send_signal(signal.SIGINT)
        _, err = rec.communicate(timeout=30)
    print(err, end="")
    expect(rec.returncode == 1, "wmr-record to /dev/full exits 1")
    expect(written_count(err) == 0 and "write failed" in err, "it reports 0 frames written and the write error")
    # A 1 MiB tmpfs in a private mount namespace: part of the log fits.
    if subprocess.run(["unshare", "-m", "true"], capture_output=True).returncode != 0:
        print("SKIP part: unshare -m not permitted")
        return
    mnt = os.path.join(a.work, "mnt")
    os.makedirs(mnt, exist_ok=True)
    script = (f"mount -t tmpfs -o size=1m tmpfs '{mnt}' || exit 77; "
              f"'{a.record}' --bus {BUS} --candump '{mnt}/x.log' --stats '{a.work}/tmpfs.stats' --no-rt & r=$!; "
              f"sleep 0.5; '{a.replay}' '{src}' --bus {BUS} --ignore-timestamps --no-rt --quiet; "
              f"sleep 1; kill -INT $r 2>/dev/null; wait $r; rc=$?; "
              f"echo LINES $(wc -l < '{mnt}/x.log') BYTES $(wc -c < '{mnt}/x.log') "
              f"LAST $(tail -c 1 '{mnt}/x.log' | od -An -tx1); umount '{mnt}'; exit $rc")
    p = run(["unshare", "-m", "sh", "-c", script], timeout=120)
    if p.returncode == 77:
        print("SKIP part: tmpfs mount not permitted")
        return
    info = next(l for l in p.stdout.splitlines() if l.startswith("LINES")).split()
    lines, size, last = int(info[1]), int(info[3]), info[5] if len(info) > 5 else ""
    n = written_count(p.stderr)
    expect(p.returncode == 1, "wmr-record to a full 1 MiB tmpfs exits 1")
    expect(0 < n < 100000 and n == lines, f"the reported count ({n}) is the file's line count ({lines})")
    expect(last == "0a" and size <= 1 << 20, "the file ends with a complete line")


def check_pcap(a):
    dump = os.path.join(a.work, "keep.log")
    content = "(0000000001.000000) can0 123#01\n"
    with open(dump, "w") as f:
        f.write(content)
    p = run([a.record, "--bus", "loopback", "--candump", dump, "--pcap", "/nonexistent/dir/x.pcap", "--no-rt"])
    expect(p.returncode == 1 and "/nonexistent/dir/x.pcap" in p.stderr, "a bad --pcap path is exit 1, named")
    expect(open(dump).read() == content, "the existing candump file is untouched")
    expect(not os.path.exists(dump + ".stats"), "no stats file written")
    p = run([a.gen, "-o", dump, "--pcap", "/nonexistent/dir/x.pcap"])
    expect(p.returncode == 1 and open(dump).read() == content, "wmr-canlog-gen: the same")


def check_truncate(a):
    log = os.path.join(a.work, "big.log")
    # 300,000 frames 10 us apart: 3 s of replay, ~10 MB (several read chunks).
    subprocess.run([a.gen, "-o", log, "--kinds", "data", "--count", "300000", "--period-us", "10"], check=True)
    size = os.path.getsize(log)
    p = subprocess.Popen([a.replay, log, "--bus", "loopback", "--dry-run", "--no-rt"], stderr=subprocess.PIPE,
                         text=True)
    time.sleep(0.5)
    os.truncate(log, size // 3)
    _, err = p.communicate(timeout=60)
    print(err, end="")
    expect(p.returncode >= 0, f"no signal (exit {p.returncode})")
    expect(p.returncode == 1 and "truncated while it was read" in err, "exit 1 with a clear message")


def check_plain(a):
    plain = os.path.join(a.work, "plain.log")
    with open(plain, "w") as f:
        f.write("  can0  123   [2]  11 22\n  can0  124   [1]  33\n")
    p = run([a.replay, plain, "--bus", "loopback", "--dry-run", "--no-rt"])
    expect(p.returncode == 1 and "candump -L" in p.stderr and "(SECONDS.MICROSECONDS) IFACE ID#DATA" in p.stderr,
           "a plain candump log is an error naming the expected format")
    lead = os.path.join(a.work, "lead.log")
    with open(lead, "w") as f:
        f.write("(0000000001.000000) can0 123#01\n (0000000001.000100) can0 124#02\n\t(0000000001.000200) can0 125#03\n")
    p = run([a.replay, lead, "--bus", "loopback", "--dry-run", "--ignore-timestamps", "--no-rt"])
    expect(p.returncode == 0 and "3 frames would be sent" in p.stderr, "lines with leading blanks are frames")
    fd = os.path.join(a.work, "fd.log")
    with open(fd, "w") as f:
        f.write("(0000000001.000000) can0 123#01\n(0000000001.000100) can0 124##1112233\n")
    p = run([a.replay, fd, "--bus", "loopback", "--dry-run", "--ignore-timestamps", "--no-rt", "--lenient"])
    expect(p.returncode == 0 and "1 CAN FD frames skipped: unsupported (CAN FD)" in p.stderr
           and "malformed" not in p.stderr, "CAN FD under --lenient is 'unsupported (CAN FD)'")
    p = run([a.replay, fd, "--bus", "loopback", "--dry-run", "--ignore-timestamps", "--no-rt"])
    expect(p.returncode == 1 and "unsupported (CAN FD)" in p.stderr, "CAN FD without --lenient: error, named")


def check_loop(a):
    one = os.path.join(a.work, "one.log")
    with open(one, "w") as f:
        f.write("(0000000001.000000) can0 123#01\n")
    for extra in ([], ["--ignore-timestamps"]):
        p = subprocess.Popen([a.replay, one, "--bus", "loopback", "--dry-run", "--no-rt", "--loop", "0", *extra],
                             stderr=subprocess.PIPE, text=True)
        t0 = time.monotonic()
        time.sleep(1.0)
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=30)
        wall_ms = (time.monotonic() - t0) * 1e3
        print(err, end="")
        sent = int(err.split("dry run: ")[1].split()[0])
        # At most one pass per millisecond (spinning sent millions); load can only make it fewer.
        expect(p.returncode == 0 and 0 < sent <= wall_ms + 50,
               f"--loop 0 {' '.join(extra)}: {sent} passes in {wall_ms:.0f} ms, paced")


def check_estop(a):
    private_netns()
    log = os.path.join(a.work, "estop_lockstep.log")
    rec = start_recorder([a.record, "--bus", BUS, "--candump", log, "--no-rt"])
    emu = subprocess.Popen([a.emulator, "--bus", BUS, "--mode", "lockstep", "--scenario", "s1", "--tf", "4",
                            "--estop-at", "2", "--idle-timeout", "20", "--quiet"])
    subprocess.run([a.firmware, "--bus", BUS, "--mode", "lockstep", "--scenario", "s1", "--tf", "4", "--quiet"],
                   check=False, timeout=120)
    emu.wait(timeout=60)
    time.sleep(0.3)
    rec.send_signal(signal.SIGINT)
    rec.communicate(timeout=30)
    # The whole run is in the log: nothing lost in the ring or the socket, and the recorder stopped on our
    # signal (after taking what its socket held: on a loaded machine its receiver may start only then).
    with open(log + ".stats") as f:
        st = dict(l.strip().split("=", 1) for l in f if "=" in l)
    expect(st["dropped"] == "0" and st["kernel_socket_drops"] == "0" and st["stop"] == "signal"
           and int(st["frames_written"]) == int(st["frames_received"]) > 0,
           f"wmr-record kept every frame ({st['frames_written']} written, stop {st['stop']})")
    with open(log, encoding="ascii") as f:
        lines = f.readlines()
    estop = [i for i, l in enumerate(lines) if " 001#" in l]
    expect(len(estop) == 1, "the recording holds one EStop")
    e = estop[0]
    # The previous cycle: its MotorCommandR is the last 201# before the EStop; its MotorStatus pair before that.
    cmd_prev = max(i for i in range(e) if " 201#" in lines[i])
    status_prev = max(i for i in range(cmd_prev) if " 182#" in lines[i])
    through = [a.replay, "--through-firmware", None, "--scenario", "s1"]

    def variant(name, at):
        moved = lines[:e] + lines[e + 1:]
        moved.insert(at, lines[e])
        path = os.path.join(a.work, name)
        with open(path, "w", encoding="ascii") as f:
            f.writelines(moved)
        return run([x if x is not None else path for x in through])

    p = run([x if x is not None else log for x in through])
    expect(p.returncode == 0 and "identical" in p.stdout, "the recorded lockstep run with an EStop is identical")
    p = variant("estop_after_status.log", cmd_prev)  # just before the previous cycle's MotorCommandR
    expect(p.returncode == 0 and "identical" in p.stdout,
           "an EStop recorded after a cycle's MotorStatus pair counts for the next cycle")
    p = variant("estop_in_answer.log", status_prev)  # before the previous cycle's MotorStatus L
    expect(p.returncode == 1 and "DIVERGENCE" in p.stdout, "an EStop inside the previous cycle's answer diverges")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("case")
    ap.add_argument("--record", required=True)
    ap.add_argument("--replay", required=True)
    ap.add_argument("--gen", required=True)
    ap.add_argument("--firmware")
    ap.add_argument("--emulator")
    ap.add_argument("--work", required=True)
    a = ap.parse_args()
    shutil.rmtree(a.work, ignore_errors=True)
    os.makedirs(a.work)
    globals()["check_" + a.case](a)
    print(f"{a.case}: all checks passed")


if __name__ == "__main__":
    main()
