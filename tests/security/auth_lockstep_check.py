#!/usr/bin/env python3
"""[security] auth = cmac in lockstep (labels hil;security): wmr-firmware and wmr-emulator over the UDP bus
in a private network namespace, Scenario 1 for 10 s, once without and once with the authenticated mode.

Checks: (1) the firmware's log (every column but the wall-clock ones exec_us / latency_us) and the plant's
log are byte-identical with and without the MAC: the loop is the same, only CommandMac frames are added;
(2) with the mode on every cycle's CommandMac verified at the drivers (emulator stats mac_verified = cycles,
mac_rejected = 0); (3) a key file readable by the group is refused by both programs: exit 2 and one line
naming the key file, before any frame is sent.

usage: auth_lockstep_check.py --bin-dir BUILD_DIR --work DIR   (run under `unshare -n`)
"""
import argparse
import csv
import json
import os
import subprocess
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "support"))
from netns_check import lo_only_netns as setup_netns  # noqa: E402

BUS = "udp:239.74.163.21"
TF = 10
CYCLES = 500


def fail(msg):
    print("FAIL: " + msg)
    sys.exit(1)


def run_pair(bins, work, config):
    os.makedirs(work, exist_ok=True)
    extra = ["--config", config] if config else []
    emu = subprocess.Popen([bins["emu"], "--bus", BUS, "--mode", "lockstep", "--scenario", "s1", "--tf", str(TF),
                            "--log", os.path.join(work, "plant.csv"), "--stats", os.path.join(work, "emu.json"),
                            "--idle-timeout", "20"] + extra, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    fw = subprocess.run([bins["fw"], "--bus", BUS, "--mode", "lockstep", "--scenario", "s1", "--tf", str(TF),
                         "--log", os.path.join(work, "fw.csv"), "--lockstep-timeout-ms", "10000"] + extra,
                        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=300)
    emu_out = emu.communicate(timeout=300)[0]
    if fw.returncode != 0 or emu.returncode != 0:
        fail("%s: firmware %d, emulator %d\n%s\n%s" % (work, fw.returncode, emu.returncode, fw.stdout, emu_out))
    with open(os.path.join(work, "emu.json")) as f:
        stats = json.load(f)
    return stats


def firmware_rows(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    drop = {rows[0].index(c) for c in ("exec_us", "latency_us") if c in rows[0]}
    return [[v for i, v in enumerate(r) if i not in drop] for r in rows]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin-dir", required=True)
    ap.add_argument("--work", required=True)
    a = ap.parse_args()
    setup_netns()
    bins = {"fw": os.path.join(a.bin_dir, "firmware/runtime/wmr-firmware"),
            "emu": os.path.join(a.bin_dir, "sim/node/wmr-emulator")}
    os.makedirs(a.work, exist_ok=True)
    key = os.path.join(os.path.abspath(a.work), "robot.key")
    with open(key, "w") as f:
        f.write(os.urandom(16).hex() + "\n")
    os.chmod(key, 0o600)
    cfg = os.path.join(a.work, "auth.ini")
    with open(cfg, "w") as f:
        f.write("[security]\nauth = cmac\nkey_file = %s\n" % key)

    off = run_pair(bins, os.path.join(a.work, "off"), None)
    on = run_pair(bins, os.path.join(a.work, "on"), cfg)
    if firmware_rows(os.path.join(a.work, "off", "fw.csv")) != firmware_rows(os.path.join(a.work, "on", "fw.csv")):
        fail("the firmware's logs differ with and without the MAC")
    with open(os.path.join(a.work, "off", "plant.csv"), "rb") as f1, open(os.path.join(a.work, "on", "plant.csv"), "rb") as f2:
        if f1.read() != f2.read():
            fail("the plant's logs differ with and without the MAC")
    if off["mac_verified"] != 0 or on["mac_verified"] != CYCLES or on["mac_rejected"] != 0:
        fail("MACs verified off %d, on %d (want %d), rejected on %d" % (
            off["mac_verified"], on["mac_verified"], CYCLES, on["mac_rejected"]))
    if on["commands"] != off["commands"] or on["commands_rejected"] != 0:
        fail("commands on %d off %d, rejected on %d" % (on["commands"], off["commands"], on["commands_rejected"]))

    os.chmod(key, 0o640)
    for name in ("fw", "emu"):
        p = subprocess.run([bins[name], "--bus", BUS, "--mode", "lockstep", "--scenario", "s1", "--tf", "1",
                            "--config", cfg], capture_output=True, text=True, timeout=60)
        lines = p.stderr.strip().splitlines()
        if p.returncode != 2 or len(lines) != 1 or key not in lines[0] or "group/others" not in lines[0]:
            fail("%s with a group-readable key: exit %d, stderr %r" % (name, p.returncode, p.stderr))
    print("ok: %d cycles, firmware and plant logs identical with and without the MAC; %d MACs verified; "
          "a group-readable key refused by both programs" % (CYCLES, on["mac_verified"]))


if __name__ == "__main__":
    main()
