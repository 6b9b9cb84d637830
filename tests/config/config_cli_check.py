#!/usr/bin/python3
"""The robot configuration on the command line of the four programs (CTest labels config;fault).

  config_cli_check.py CASE --bin-dir BUILD_DIR --src SOURCE_DIR --work DIR

CASE:
  bad-files   every tests/config/bad/*.ini (its first line: "# expect: LINE: MESSAGE", optionally a second
              "# programs: P..."; default all four programs) given to wmr-firmware, wmr-sim, wmr-emulator and
              wmr-replay --through-firmware with --check-config: exit 2, stdout empty, exactly one line on
              stderr that contains "FILE:LINE: MESSAGE"; an unreadable file (a directory, a missing file):
              exit 2, one line "FILE:0: cannot read: ..."; `wmr-firmware --check-config` names the line of an
              unknown key.
  agree       the shipped configs/paper/*.ini: the four programs accept each (exit 0) and report the same
              fingerprint, equal to the built-in --scenario's; --print-config of each program is itself a valid
              configuration that every program reads back to the same fingerprint; flags override the file
              (source "flag") and change the fingerprint.
"""
import argparse
import os
import re
import subprocess
import sys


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
        if prog == "wmr-replay":  # the firmware's cycle offline: the log is not read for --check/--print-config
            return [self.paths[prog], "--through-firmware", "/dev/null"] + args
        return [self.paths[prog]] + args

    def run(self, prog, args):
        r = subprocess.run(self.cmd(prog, args), capture_output=True, text=True, timeout=60)
        return r.returncode, r.stdout, r.stderr


FP = re.compile(r"fingerprint (0x[0-9a-f]{8})")


def fingerprint(progs, prog, args):
    rc, out, err = progs.run(prog, args + ["--check-config"])
    if rc != 0:
        fail("%s %s --check-config: exit %d\n%s%s" % (prog, " ".join(args), rc, out, err))
    m = FP.search(out)
    if not m:
        fail("%s --check-config printed no fingerprint: %r" % (prog, out))
    return m.group(1)


def case_bad_files(progs, src, work):
    bad_dir = os.path.join(src, "tests", "config", "bad")
    files = sorted(f for f in os.listdir(bad_dir) if f.endswith(".ini"))
    if len(files) < 15:
        fail("only %d bad files" % len(files))
    checked = 0
    for name in files:
        path = os.path.join(bad_dir, name)
        lines = open(path).read().splitlines()
        m = re.match(r"# expect: (\d+): (.*)$", lines[0])
        if not m:
            fail(name + ": first line is not '# expect: LINE: MESSAGE'")
        line, message = m.group(1), m.group(2)
        programs = list(progs.paths)
        if len(lines) > 1 and lines[1].startswith("# programs:"):
            programs = lines[1].split(":", 1)[1].split()
        want = "%s:%s: %s" % (path, line, message)
        for prog in programs:
            rc, out, err = progs.run(prog, ["--config", path, "--check-config"])
            err_lines = err.splitlines()
            if rc != 2:
                fail("%s %s: exit %d, expected 2\n%s%s" % (prog, name, rc, out, err))
            if out or len(err_lines) != 1:
                fail("%s %s: expected one line on stderr and nothing on stdout, got %r / %r" % (prog, name, out, err))
            if want not in err_lines[0]:
                fail("%s %s: %r does not contain %r" % (prog, name, err_lines[0], want))
            checked += 1
        print("ok: %-24s -> %s (%s)" % (name, want.split(":", 1)[1], ", ".join(programs)))
    # Unreadable: a directory and a missing file.
    for path, what in ((bad_dir, "Is a directory"), (os.path.join(work, "missing.ini"), "No such file or directory")):
        for prog in progs.paths:
            rc, out, err = progs.run(prog, ["--config", path, "--check-config"])
            want = "%s:0: cannot read: %s" % (path, what)
            if rc != 2 or out or len(err.splitlines()) != 1 or want not in err:
                fail("%s --config %s: exit %d, %r / %r (expected %r)" % (prog, path, rc, out, err, want))
            checked += 1
    print("ok: unreadable files (a directory, a missing file) rejected by all four programs")
    # The issue's own example: wmr-firmware --check-config with an unknown key prints the line number.
    cfg = os.path.join(work, "typo.ini")
    with open(cfg, "w") as f:
        f.write("[robot]\nwheel_radius_m = 0.05\nhalf_track_m = 0.1\n\n[controller]\nsofbc_K3 = 50 50\n")
    rc, out, err = progs.run("wmr-firmware", ["--check-config", "--config", cfg])
    if rc != 2 or ("%s:6: unknown key 'sofbc_K3' in [controller]" % cfg) not in err:
        fail("wmr-firmware --check-config on an unknown key: exit %d, %r" % (rc, err))
    print("ok: " + err.strip())
    print("OK: %d rejections checked (%d bad files)" % (checked, len(files)))


def case_agree(progs, src, work):
    for scenario in ("fig3", "s1", "s2"):
        path = os.path.join(src, "configs", "paper", scenario + ".ini")
        fps = {prog: fingerprint(progs, prog, ["--config", path]) for prog in progs.paths}
        builtin = {prog: fingerprint(progs, prog, ["--scenario", scenario]) for prog in progs.paths}
        if len(set(fps.values()) | set(builtin.values())) != 1:
            fail("%s: fingerprints differ: file %s, built-in %s" % (scenario, fps, builtin))
        # --print-config of every program reads back (by every program) to the same fingerprint.
        for prog in progs.paths:
            rc, out, err = progs.run(prog, ["--config", path, "--print-config"])
            if rc != 0 or err:
                fail("%s --print-config: exit %d %r" % (prog, rc, err))
            printed = os.path.join(work, "%s-%s.ini" % (prog, scenario))
            with open(printed, "w") as f:
                f.write(out)
            for reader in progs.paths:
                got = fingerprint(progs, reader, ["--config", printed])
                if got != fps["wmr-firmware"]:
                    fail("%s read %s's --print-config to %s, expected %s" % (reader, prog, got, fps["wmr-firmware"]))
        print("ok: %s: fingerprint %s in all four programs, file == built-in, --print-config reads back" %
              (scenario, fps["wmr-firmware"]))
    # Sources: default / file:LINE / flag, and a flag overrides the file.
    cfg = os.path.join(work, "partial.ini")
    with open(cfg, "w") as f:
        f.write("# a partial file\n[loop]\nrate_hz = 100\n\n[plant]\nmc_kg = 12\n")
    rc, out, err = progs.run("wmr-sim", ["--config", cfg, "--nu", "0.5", "--print-config"])
    if rc != 0:
        fail("wmr-sim --print-config: %d %s" % (rc, err))
    for needle in ("rate_hz = 100   # Hz [20, 500], file:3", "sofbc_nu = 0.5   # [1e-06, 1000000], flag",
                   "lookahead_m = 0.15   # m [0.001, 10], default", "mc_kg = 12   # file:6", "r_m = 0.1   # [robot]"):
        if needle not in out:
            fail("wmr-sim --print-config lacks %r:\n%s" % (needle, out))
    base = fingerprint(progs, "wmr-firmware", ["--config", cfg])
    flagged = fingerprint(progs, "wmr-firmware", ["--config", cfg, "--set", "rate_hz=200"])
    if base == flagged:
        fail("--set rate_hz=200 did not change the fingerprint")
    rc, out, err = progs.run("wmr-firmware", ["--config", cfg, "--set", "rate_hz=200", "--print-config"])
    if "rate_hz = 200   # Hz [20, 500], flag" not in out:
        fail("wmr-firmware --set did not override the file:\n" + out)
    print("ok: sources default / file:LINE / flag; a flag overrides the file and changes the fingerprint")
    # Geometry: the plant takes [robot]'s unless [plant] gives its own (a calibration error), in both hosts.
    robot = os.path.join(work, "small.ini")
    with open(robot, "w") as f:
        f.write("[robot]\nwheel_radius_m = 0.05\nhalf_track_m = 0.1\n[plant]\nb_m = 0.11\n")
    for prog in ("wmr-sim", "wmr-emulator"):
        rc, out, err = progs.run(prog, ["--config", robot, "--print-config"])
        for needle in ("r_m = 0.05   # [robot]", "b_m = 0.11   # file:5", "L_m = 0.15   # [robot]"):
            if rc != 0 or needle not in out:
                fail("%s --print-config lacks %r:\n%s" % (prog, needle, out))
    print("ok: the plant geometry follows [robot] unless [plant] sets it (wmr-sim, wmr-emulator)")
    print("OK")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("case", choices=["bad-files", "agree"])
    ap.add_argument("--bin-dir", required=True)
    ap.add_argument("--src", required=True)
    ap.add_argument("--work", required=True)
    a = ap.parse_args()
    os.makedirs(a.work, exist_ok=True)
    progs = Programs(a.bin_dir)
    {"bad-files": case_bad_files, "agree": case_agree}[a.case](progs, a.src, a.work)


if __name__ == "__main__":
    main()
