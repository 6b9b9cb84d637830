#!/usr/bin/python3
"""wmr-replay --through-firmware of a run recorded with [security] auth = cmac (labels replay;security).

wmr-firmware and wmr-emulator in lockstep over the UDP bus in a private network namespace (run it through
tests/replay/in_netns.sh), Scenario 1 for 4 s with the authenticated mode, recorded by wmr-record (candump -L);
once more without the mode. Then, through the firmware:
  1. with the recording's configuration (auth = cmac, the same key file): identical, the CommandMac frames
     (0x203) compared like every other output (one per cycle: 5 firmware frames per cycle with telemetry);
  2. without the configuration: exit 1, "NOT REPRODUCIBLE", naming the CommandMac frames and the key;
  3. with another key: exit 1, the first divergence at cycle 0 on the CommandMac frame, and the line that
     says the key is not the recording's;
  4. one recorded MAC altered at cycle 120: the first divergence exactly there, on CommandMac;
  5. a recording made without the mode, replayed with auth = cmac: exit 1, "NOT REPRODUCIBLE".

usage: auth_replay_check.py --bin-dir BUILD --work DIR
"""
import argparse
import os
import signal
import subprocess
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "support"))
from netns_check import expect, private_netns  # noqa: E402

BUS = "udp:239.74.163.21:5421"
TF = 4.0
CYCLES = 200  # 4 s at 50 Hz
KEY = "00112233445566778899aabbccddeeff"
OTHER_KEY = "ffeeddccbbaa99887766554433221100"
TAMPER_K = 120


def write_config(work, name, key_hex):
    key = os.path.join(work, name + ".key")
    with open(key, "w", encoding="ascii") as f:
        f.write(key_hex + "\n")
    os.chmod(key, 0o600)
    cfg = os.path.join(work, name + ".ini")
    with open(cfg, "w", encoding="ascii") as f:
        f.write("[security]\nauth = cmac\nkey_file = %s\n" % key)
    return cfg


def record(bins, work, name, config):
    log = os.path.join(work, name + ".log")
    rec = subprocess.Popen([bins["rec"], "--bus", BUS, "--candump", log], stderr=subprocess.PIPE, text=True)
    line = rec.stderr.readline()
    if "recording from" not in line:
        raise SystemExit("wmr-record did not start: " + line + rec.stderr.read())
    extra = ["--config", config] if config else []
    emu = subprocess.Popen([bins["emu"], "--bus", BUS, "--mode", "lockstep", "--scenario", "s1", "--tf", str(TF),
                            "--idle-timeout", "20", "--quiet"] + extra)
    fw = subprocess.run([bins["fw"], "--bus", BUS, "--mode", "lockstep", "--scenario", "s1", "--tf", str(TF),
                         "--lockstep-timeout-ms", "10000", "--quiet"] + extra, timeout=300)
    emu_rc = emu.wait(timeout=120)
    rec.send_signal(signal.SIGINT)
    rec.stderr.read()
    rec_rc = rec.wait(timeout=30)
    expect(fw.returncode == 0 and emu_rc == 0 and rec_rc == 0,
           "%s recorded (firmware %d, emulator %d, recorder %d)" % (name, fw.returncode, emu_rc, rec_rc))
    return log


def through(bins, log, config):
    args = [bins["replay"], "--through-firmware", log, "--scenario", "s1"] + (["--config", config] if config else [])
    p = subprocess.run(args, capture_output=True, text=True, timeout=300)
    print("$ wmr-replay --through-firmware %s%s -> exit %d\n%s%s" % (
        os.path.basename(log), " --config " + os.path.basename(config) if config else "", p.returncode, p.stdout,
        p.stderr))
    return p


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin-dir", required=True)
    ap.add_argument("--work", required=True)
    a = ap.parse_args()
    private_netns()
    os.makedirs(a.work, exist_ok=True)
    bins = {"fw": os.path.join(a.bin_dir, "firmware/runtime/wmr-firmware"),
            "emu": os.path.join(a.bin_dir, "sim/node/wmr-emulator"),
            "rec": os.path.join(a.bin_dir, "tools/record/wmr-record"),
            "replay": os.path.join(a.bin_dir, "tools/replay/wmr-replay")}
    cfg = write_config(a.work, "robot", KEY)
    other = write_config(a.work, "other", OTHER_KEY)
    log = record(bins, a.work, "auth", cfg)
    with open(log, encoding="ascii") as f:
        lines = f.readlines()
    macs = [i for i, line in enumerate(lines) if " 203#" in line]
    expect(len(macs) == CYCLES, "one CommandMac per cycle recorded (%d of %d)" % (len(macs), CYCLES))

    p = through(bins, log, cfg)
    expect(p.returncode == 0 and ("identical: %d cycles, %d firmware frames" % (CYCLES, 5 * CYCLES)) in p.stdout,
           "with the recording's key: identical, CommandMac compared (5 frames per cycle)")

    p = through(bins, log, None)
    expect(p.returncode == 1 and p.stdout.startswith("NOT REPRODUCIBLE") and "%d CommandMac frames" % CYCLES in p.stdout
           and "key_file" in p.stdout, "without the configuration: NOT REPRODUCIBLE, naming CommandMac and the key")

    p = through(bins, log, other)
    expect(p.returncode == 1 and "DIVERGENCE at cycle k=0 " in p.stdout and "[CommandMac MAC" in p.stdout
           and "key_file is not the key the recording was made with" in p.stdout,
           "another key: divergence at cycle 0 on CommandMac, the key named as the cause")

    tampered = os.path.join(a.work, "auth_tampered.log")
    head, data = lines[macs[TAMPER_K]].rstrip("\n").split("#")
    b = bytearray.fromhex(data)
    b[4] ^= 0x01
    lines[macs[TAMPER_K]] = head + "#" + b.hex().upper() + "\n"
    with open(tampered, "w", encoding="ascii") as f:
        f.writelines(lines)
    p = through(bins, tampered, cfg)
    expect(p.returncode == 1 and ("DIVERGENCE at cycle k=%d " % TAMPER_K) in p.stdout and "[CommandMac MAC" in p.stdout,
           "one altered MAC: the first divergence at k=%d on CommandMac" % TAMPER_K)

    plain = record(bins, a.work, "plain", None)
    p = through(bins, plain, cfg)
    expect(p.returncode == 1 and p.stdout.startswith("NOT REPRODUCIBLE") and "without the authenticated mode" in p.stdout,
           "a recording without the mode replayed with auth = cmac: NOT REPRODUCIBLE")
    p = through(bins, plain, None)
    expect(p.returncode == 0 and "identical: %d cycles" % CYCLES in p.stdout, "and without auth = cmac: identical")


if __name__ == "__main__":
    main()
