#!/usr/bin/python3
"""The command-line flags of the robot configuration against the key table (CTest label cli).

  key_flags_check.py --work DIR PROGRAM=PATH...     (PROGRAM: wmr-firmware, wmr-emulator, wmr-sim, ...)

The key table is read from `wmr-firmware --print-config` (every key with its unit and range). For every
program:
  - its --help lists the key flags as "--FLAG N = --set SECTION.KEY: [LO, HI] UNIT (...)": each flag names a
    key of the table with the table's range and unit, is spelled as the key ('-' for '_') unless it is one
    of the short names, and the set of flags is the same in every program;
  - no flag is defined twice: a flag appears once in the --help, and no program option is spelled as a
    key's flag (that would be a second definition of the key);
  - a file that sets the VESC ids (10, 11) and vesc_min_input_V (18) keeps them under --driver-profile vesc
    (the flag overrides [drivers] profile only), as --print-config shows;
  - ids in hex: --vesc-right-id 0x0A and --set bus.right_node_id=0x07 give 10 and 7;
  - one line, exit 2, naming the option, for each kind of error: a missing value, a bad number, an unknown
    option (with the nearest name), a value out of the key's range (with the range), an unknown --set key.
"""
import argparse
import os
import re
import subprocess
import sys

SHORT = {"--controller", "--nu", "--command-limit", "--mode", "--pose-stale", "--max-speed", "--bus",
         "--driver-profile", "--pose-source"}
# Programs whose run needs more than a configuration to reach --print-config (none of those here).
EXTRA = {"wmr-sim": ["--out", "/nonexistent-never-created"], "wmr-replay": ["--through-firmware", "/nonexistent.log"]}


def run(cmd, **kw):
    return subprocess.run(cmd, capture_output=True, text=True, timeout=30, **kw)


def key_table(firmware):
    """{section.key: (unit, lo, hi, kind)} from --print-config's comments."""
    p = run([firmware, "--print-config"])
    if p.returncode != 0:
        raise SystemExit("FAIL: wmr-firmware --print-config exit %d: %s" % (p.returncode, p.stderr))
    table, section = {}, None
    for line in p.stdout.splitlines():
        m = re.match(r"^\[(\w+)\]$", line)
        if m:
            section = m.group(1)
            continue
        m = re.match(r"^(?:# )?(\w+) = .*?   # (.*), (?:default|flag|file:\d+)$", line)
        if not m or section is None:
            continue
        desc = m.group(2)
        r = re.match(r"^(?:(.*?) )?\[([-+0-9.e]+), ([-+0-9.e]+)\]", desc)
        if r:
            table["%s.%s" % (section, m.group(1))] = ((r.group(1) or "").strip(), float(r.group(2)), float(r.group(3)),
                                                      "number")
        else:
            table["%s.%s" % (section, m.group(1))] = ("", None, None, desc)
    return table


def help_flags(prog, path):
    """(key flags {flag: (key, range text)}, program option names, every option name in order)."""
    p = run([path, "--help"])
    if p.returncode != 0:
        raise SystemExit("FAIL: %s --help exit %d" % (prog, p.returncode))
    flags, own, names = {}, [], []
    for line in p.stdout.splitlines():
        m = re.match(r"^  (--[\w-]+)(?: \S+)?\s+= --set (\w+\.\w+): (.*)$", line)
        if m:
            flags[m.group(1)] = (m.group(2), m.group(3))
            names.append(m.group(1))
            continue
        m = re.match(r"^  (--[\w-]+)[ ,]", line)
        if m and m.group(1) != "--set":
            own.append(m.group(1))
            names.append(m.group(1))
    return flags, own, names


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--work", required=True)
    ap.add_argument("programs", nargs="+")
    a = ap.parse_args()
    progs = dict(x.split("=", 1) for x in a.programs)
    os.makedirs(a.work, exist_ok=True)
    failures = []
    table = key_table(progs["wmr-firmware"])
    if len(table) < 80:
        failures.append("the key table read from --print-config has only %d keys" % len(table))
    derived = {"--" + k.split(".", 1)[1].replace("_", "-"): k for k in table}

    reference = None
    for prog, path in progs.items():
        flags, own, names = help_flags(prog, path)
        if not flags:
            failures.append("%s --help lists no key flags" % prog)
            continue
        for flag, (key, rng) in flags.items():
            if key not in table:
                failures.append("%s: %s names no key (%s)" % (prog, flag, key))
                continue
            unit, lo, hi, kind = table[key]
            if lo is not None:
                m = re.match(r"^\[([-+0-9.e]+), ([-+0-9.e]+)\](?: ([^(]*?))? \(", rng)
                if not m or float(m.group(1)) != lo or float(m.group(2)) != hi or (m.group(3) or "") != unit:
                    failures.append("%s: %s range %r is not the key's [%g, %g] %s" % (prog, flag, rng, lo, hi, unit))
            elif not rng.startswith(kind.split(",")[0]):
                failures.append("%s: %s words %r are not the key's %r" % (prog, flag, rng, kind))
            if flag not in SHORT and derived.get(flag) != key:
                failures.append("%s: %s is not spelled as its key %s" % (prog, flag, key))
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            failures.append("%s: defined twice in --help: %s" % (prog, dup))
        second = sorted(o for o in own if o in derived)
        if second:
            failures.append("%s: program options spelled as key flags (a second definition): %s" % (prog, second))
        if reference is None:
            reference = (prog, flags)
        elif prog == "wmr-replay":  # its --bus is the output bus of a replay, not [bus] interface
            if set(flags.items()) ^ set(reference[1].items()) != {("--bus", reference[1].get("--bus"))}:
                failures.append("%s: key flags differ from %s's (besides --bus)" % (prog, reference[0]))
        elif flags != reference[1]:
            failures.append("%s: key flags differ from %s's: %s" % (prog, reference[0],
                                                                     sorted(set(flags.items()) ^ set(reference[1].items()))))
        print("ok   %s: %d key flags, %d program options" % (prog, len(flags), len(own)))

    # --driver-profile vesc keeps the file's VESC settings; hex ids.
    ini = os.path.join(a.work, "vesc_ids.ini")
    with open(ini, "w") as f:
        f.write("[drivers]\nvesc_right_id = 10\nvesc_left_id = 11\nvesc_min_input_V = 18\nvesc_max_duty = 0.9\n")
    for prog, path in progs.items():
        extra = EXTRA.get(prog, [])
        p = run([path, "--config", ini, "--driver-profile", "vesc", "--print-config"] + extra)
        want = {"profile": "vesc", "vesc_right_id": "10", "vesc_left_id": "11", "vesc_min_input_V": "18",
                "vesc_max_duty": "0.9"}
        got = {m.group(1): m.group(2) for m in re.finditer(r"^(\w+) = (\S+)", p.stdout, re.M) if m.group(1) in want}
        if p.returncode != 0 or got != want:
            failures.append("%s --config (vesc ids 10,11) --driver-profile vesc: exit %d, got %s, want %s; %s"
                            % (prog, p.returncode, got, want, p.stderr.strip()))
        else:
            print("ok   %s: --driver-profile vesc keeps the file's VESC ids 10,11 and vesc_min_input_V 18" % prog)
        p = run([path, "--driver-profile", "cia402", "--vesc-right-id", "0x0A", "--set", "bus.right_node_id=0x07",
                 "--print-config"] + extra)
        got = {m.group(1): m.group(2) for m in re.finditer(r"^(\w+) = (\S+)", p.stdout, re.M)}
        if p.returncode != 0 or got.get("vesc_right_id") != "10" or got.get("right_node_id") != "7" \
                or got.get("left_node_id") != "6":
            failures.append("%s: hex ids: exit %d, vesc_right_id %s right_node_id %s left_node_id %s; %s"
                            % (prog, p.returncode, got.get("vesc_right_id"), got.get("right_node_id"),
                               got.get("left_node_id"), p.stderr.strip()))
        else:
            print("ok   %s: --vesc-right-id 0x0A = 10, --set bus.right_node_id=0x07 = 7 (left stays 6)" % prog)

        # One message per kind of error.
        cases = [
            (["--nu"], "--nu: value is missing"),
            (["--nu", "abc"], "'abc' is not a number"),
            (["--nu", " 1"], "white space"),
            (["--nuu", "1"], "unknown option '--nuu' (nearest: --nu"),
            (["--vesc-min-input-V", "101"], "[0, 100] V"),
            (["--command-limit", "1e5"], "[0, 10000] V"),
            (["--vesc-right-id", "0x100"], "[0, 254]"),
            (["--driver-profile", "can"], "native|vesc|cia402"),
            (["--set", "drivers.vesc_min_inputV=1"], "nearest: drivers.vesc_min_input_V"),
            (["--set", "novalue"], "is not KEY=VALUE"),
            (["--driver-profile", "native", "--right-node-id", "7"], "the DBC's fixed ids"),
        ]
        for args, text in cases:
            p = run([path] + extra + ["--print-config"] + args)
            lines = [l for l in p.stderr.splitlines() if l.strip()]
            if p.returncode != 2 or len(lines) != 1 or text not in lines[0] or not lines[0].startswith(prog + ": "):
                failures.append("%s %s: exit %d, stderr %r (want one line with %r)" % (prog, " ".join(args),
                                                                                     p.returncode, lines, text))
            else:
                print("ok   %s %-40s -> %s" % (prog, " ".join(repr(x) if x != x.strip() else x for x in args), lines[0]))
    if os.path.exists("/nonexistent-never-created"):
        failures.append("wmr-sim created its --out directory in a usage error")
    for f in failures:
        print("FAIL: " + f)
    print("%d failures" % len(failures))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
