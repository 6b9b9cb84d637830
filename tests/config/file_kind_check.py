#!/usr/bin/python3
"""Input files that are not what they seem (CTest labels config;fault).

  file_kind_check.py CASE --bin-dir BUILD_DIR --work DIR

CASE:
  fifo        an empty FIFO (no writer) as --config (wmr-firmware, wmr-sim, wmr-emulator, wmr-replay
              --through-firmware), as --plant-config (wmr-sim, wmr-emulator) and as the waypoint file of a
              configuration (all four): exit 2 and one line on stderr naming the path and "a FIFO, not a
              regular file"; a character device (/dev/zero) as --config likewise. No hang, judged by progress:
              the program either exits or is seen blocked in the kernel on the FIFO (/proc/PID/wchan
              wait_for_partner / pipe_read / pipe_wait), which fails at once; the wall limit is only a
              generous back-stop.
  waypoints   waypoint files that --check-config must refuse with FILE:LINE: a step of 1e-100 s (the spline
              would be NaN), a NUL byte, a UTF-8 byte order mark (named as such, its bytes not in the
              message), a 1e-100 m segment of an untimed file; and a 1 ms step still accepted.
"""
import argparse
import os
import subprocess
import sys
import time

BLOCKED = ("wait_for_partner", "pipe_read", "pipe_wait", "fifo_open")
WALL_LIMIT_S = 120.0  # back-stop only: a loaded machine is slow, a blocked program is caught by its wchan


def fail(msg):
    print("FAIL: " + msg)
    sys.exit(1)


class Programs:
    def __init__(self, bin_dir):
        self.paths = {
            "wmr-firmware": os.path.join(bin_dir, "firmware/runtime/wmr-firmware"),
            "wmr-sim": os.path.join(bin_dir, "sim/wmr-sim"),
            "wmr-emulator": os.path.join(bin_dir, "sim/node/wmr-emulator"),
            "wmr-replay": os.path.join(bin_dir, "tools/replay/wmr-replay"),
        }
        for p in self.paths.values():
            if not os.access(p, os.X_OK):
                fail("missing program " + p)

    def cmd(self, prog, args):
        if prog == "wmr-replay":
            return [self.paths[prog], "--through-firmware", "/dev/null"] + args
        return [self.paths[prog]] + args


def run_bounded(cmd):
    """Runs cmd to its end; fails at once when it is seen blocked on a FIFO (progress, not wall time)."""
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    t0 = time.monotonic()
    while p.poll() is None:
        try:
            with open("/proc/%d/wchan" % p.pid) as f:
                wchan = f.read().strip()
        except OSError:
            wchan = ""
        if wchan in BLOCKED:
            p.kill()
            p.communicate()
            fail("%s: blocked in the kernel on the FIFO (wchan %s): a hang" % (" ".join(cmd), wchan))
        if time.monotonic() - t0 > WALL_LIMIT_S:
            p.kill()
            p.communicate()
            fail("%s: no exit within %.0f s" % (" ".join(cmd), WALL_LIMIT_S))
        time.sleep(0.01)
    out, err = p.communicate()
    return p.returncode, out, err


def expect_refusal(progs, prog, args, needles):
    rc, out, err = run_bounded(progs.cmd(prog, args))
    lines = err.splitlines()
    if rc != 2 or len(lines) != 1 or any(n not in lines[0] for n in needles):
        fail("%s %s: exit %d, stderr %r (expected exit 2 and one line with %s)" % (prog, " ".join(args), rc, err,
                                                                                   needles))
    print("ok: %-12s %s -> %s" % (prog, " ".join(args), lines[0]))


def case_fifo(progs, work):
    fifo = os.path.join(work, "empty.fifo")
    os.mkfifo(fifo)
    for prog in progs.paths:
        expect_refusal(progs, prog, ["--config", fifo, "--check-config"], [fifo, "a FIFO, not a regular file"])
        expect_refusal(progs, prog, ["--config", "/dev/zero", "--check-config"],
                       ["/dev/zero", "a character device, not a regular file"])
    for prog in ("wmr-sim", "wmr-emulator"):
        expect_refusal(progs, prog, ["--plant-config", fifo, "--check-config"], [fifo, "a FIFO, not a regular file"])
    cfg = os.path.join(work, "route.ini")
    with open(cfg, "w") as f:
        f.write("[trajectory]\nkind = waypoints\nwaypoint_file = empty.fifo\ntiming = cruise\n"
                "cruise_speed_mps = 0.25\nmax_accel_mps2 = 0.2\n")
    for prog in progs.paths:
        expect_refusal(progs, prog, ["--config", cfg, "--check-config"], ["empty.fifo", "a FIFO, not a regular file"])
    print("OK")


def write(path, data):
    with open(path, "wb") as f:
        f.write(data)


def case_waypoints(progs, work):
    timed_head = b"[trajectory]\nkind = waypoints\nwaypoint_file = %s\ntiming = timed\n"
    untimed_head = b"[trajectory]\nkind = waypoints\nwaypoint_file = %s\ntiming = cruise\n" \
                   b"cruise_speed_mps = 0.25\nmax_accel_mps2 = 0.2\n"
    cases = [
        # name, config head, file bytes, expected line, needles
        ("tiny_step", timed_head, b"t_s,x_m,y_m\n0,0,0\n1e-100,1,0\n5,2,0\n", 3,
         ["is 1e-100 s after the previous waypoint", "shortest step is 0.001 s"]),
        ("nul", timed_head, b"t_s,x_m,y_m\n0,0,0\n2,1\x00,0\n5,2,0\n", 3, ["a NUL byte at column 4"]),
        ("bom", timed_head, b"\xef\xbb\xbft_s,x_m,y_m\n0,0,0\n5,2,0\n", 1, ["UTF-8 byte order mark (bytes EF BB BF)"]),
        ("tiny_segment", untimed_head, b"x_m,y_m\n0,0\n1e-100,0\n2,0\n", 3,
         ["1e-100 m from the previous waypoint", "shortest segment is 0.001 m"]),
    ]
    for name, head, data, line, needles in cases:
        wp = os.path.join(work, name + ".csv")
        write(wp, data)
        cfg = os.path.join(work, name + ".ini")
        write(cfg, head % os.path.basename(wp).encode())
        for prog in progs.paths:
            rc, out, err = run_bounded(progs.cmd(prog, ["--config", cfg, "--check-config"]))
            lines = err.splitlines()
            want = "%s:%d: " % (wp, line)
            if rc != 2 or len(lines) != 1 or want not in lines[0] or any(n not in lines[0] for n in needles):
                fail("%s %s: exit %d, stderr %r (expected exit 2, %r and %s)" % (prog, name, rc, err, want, needles))
            if "\ufeff" in err:
                fail("%s %s: the BOM is echoed in the message" % (prog, name))
        print("ok: %-12s -> %s" % (name, lines[0]))
    # The shortest accepted step: 1 ms.
    wp = os.path.join(work, "ms_step.csv")
    write(wp, b"t_s,x_m,y_m\n0,0,0\n0.001,0.0001,0\n5,1,0\n")
    cfg = os.path.join(work, "ms_step.ini")
    write(cfg, timed_head % b"ms_step.csv")
    for prog in progs.paths:
        rc, out, err = run_bounded(progs.cmd(prog, ["--config", cfg, "--check-config"]))
        if rc != 0:
            fail("%s: a 1 ms step refused: exit %d %r" % (prog, rc, err))
    print("ok: a 1 ms step is accepted by all four programs")
    print("OK")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("case", choices=["fifo", "waypoints"])
    ap.add_argument("--bin-dir", required=True)
    ap.add_argument("--work", required=True)
    a = ap.parse_args()
    os.makedirs(a.work, exist_ok=True)
    for f in os.listdir(a.work):
        os.unlink(os.path.join(a.work, f))
    progs = Programs(a.bin_dir)
    {"fifo": case_fifo, "waypoints": case_waypoints}[a.case](progs, a.work)


if __name__ == "__main__":
    main()
