#!/usr/bin/env python3
"""cia402 profile over the UDP bus (wmr-firmware + wmr-emulator --driver-profile cia402 as two processes, lockstep),
inside a private network namespace only (run through tests/replay/in_netns.sh). Each case asserts an outcome:

  s1           Scenario 1, 140 s: converges (e_f < 0.1 m on both outputs); prints the Table III indices;
               the start-up (reset, boot-up, 30 SDOs, NMT start, controlword walk) takes < 40 cycles
  emcy         the left drive faults at 30 s (EMCY 0x2310): supervisor driver_fault and mode off within 3
               cycles, the plant gets 0 N m on that wheel from then on, one clear stderr line with the code
  sdo-abort    the right drive aborts the SDO to 0x1A00:3 with 0x06040042: never driven, stderr names
               object, subindex and abort code
  never-boot   the left drive never boots: never driven, "drive never booted"
  fault-start  the right drive is in Fault at power-on: fault reset, then Scenario 1 is tracked (RUN reached)
  heartbeat    the right drive's heartbeat stops at 20 s: "heartbeat lost", motors off, within 0.35 s + 3 cycles
  quick-stop   the left drive's quick-stop input at 20 s: "quick stop active", motors off within 3 cycles
  tshark       a run with an EMCY recorded to pcap by wmr-record; tshark's CANopen dissector
               (-d can.subdissector,canopen) names NMT (reset communication, start, stop), SYNC (counter
               1..240), every SDO download request/response of the configuration with its index/subindex,
               uploads, PDO1 rx/tx, heartbeats (boot-up, operational) and the EMCY with its error code

usage: cia402_hil_check.py CASE --bin-dir BUILD --work DIR [--bus socketcan:vcan0 --no-netns]
(--no-netns with a socketcan bus: the vcan guest, tests/vcan; the UDP bus only ever in a private netns.)
"""
import argparse
import csv
import json
import os
import shutil
import subprocess
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "support"))
from netns_check import expect, private_netns  # noqa: E402

BUS = "udp:239.74.163.9:5402"  # --bus overrides (socketcan:vcan0 in the vcan guest)
PERIOD_S = 0.02


class Bins:
    def __init__(self, d):
        self.fw = os.path.join(d, "firmware/runtime/wmr-firmware")
        self.emu = os.path.join(d, "sim/node/wmr-emulator")
        self.hil = os.path.join(d, "sim/node/wmr-hil-log")
        self.rec = os.path.join(d, "tools/record/wmr-record")


def run_pair(b, work, tf, emu_args=(), fw_args=(), wait_log=None):
    """Lockstep run; returns (firmware rows, plant rows, firmware stderr, firmware rc). wait_log: a candump log
    being recorded; the emulator starts only once it holds the firmware's first SYNC (the firmware repeats
    SYNC(0) until answered), so the recording cannot miss the start, however loaded the machine."""
    plant = os.path.join(work, "plant.csv")
    fwlog = os.path.join(work, "firmware.csv")
    emu_cmd = [b.emu, "--bus", BUS, "--mode", "lockstep", "--scenario", "s1", "--tf", str(tf),
               "--driver-profile", "cia402", "--log", plant, "--quiet", *emu_args]
    fw = subprocess.Popen([b.fw, "--bus", BUS, "--mode", "lockstep", "--scenario", "s1", "--tf", str(tf),
                           "--driver-profile", "cia402", "--log", fwlog, "--stats", os.path.join(work, "stats.json"),
                           *fw_args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if wait_log is not None:
        deadline = time.monotonic() + 60
        while True:
            with open(wait_log) as fh:
                if any(" 080#" in line for line in fh):
                    break
            if time.monotonic() > deadline or fw.poll() is not None:
                fw.kill()
                raise SystemExit("the recorder never saw the firmware's SYNC")
            time.sleep(0.05)
    emu = subprocess.Popen(emu_cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    fout, ferr = fw.communicate(timeout=600)
    try:
        eout, eerr = emu.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        emu.kill()
        eout, eerr = emu.communicate()
    sys.stdout.write(fout + ferr + eout + eerr)
    expect(emu.returncode == 0, f"wmr-emulator exit 0 (got {emu.returncode})")
    with open(fwlog) as fh:
        fr = list(csv.DictReader(fh))
    with open(plant) as fh:
        pr = list(csv.DictReader(fh))
    return fr, pr, ferr, fw.returncode


def first_run_k(rows):
    for r in rows:
        if r["sup_state"] == "1":
            return int(r["k"])
    return None


def case_s1(b, work):
    fr, _, _, rc = run_pair(b, work, 140)
    expect(rc == 0, "wmr-firmware exit 0")
    expect(len(fr) == 7000, f"7000 cycles (got {len(fr)})")
    k_run = first_run_k(fr)
    expect(k_run is not None and k_run < 40, f"start-up done and RUN from cycle {k_run} (< 40)")
    out = os.path.join(work, "hil")
    subprocess.run([b.hil, "--plant", os.path.join(work, "plant.csv"), "--firmware", os.path.join(work, "firmware.csv"),
                    "--out", out], check=True)
    with open(os.path.join(out, "metrics.json")) as fh:
        m = json.load(fh)
    ef = m["e_final"]
    print("Table III (cia402, torque mode): rms_e %.2f / %.2f m, rms_u %.2f / %.2f V, rms_u_s %.2f / %.2f V, "
          "e_M %.2f / %.2f m, e_f %.4f / %.4f m" % (*m["rms_e_table3"], *m["rms_u_table3"], *m["rms_u_sat_table3"],
                                                 *m["e_max"], *ef))
    expect(abs(ef[0]) < 0.1 and abs(ef[1]) < 0.1, f"e_f below 0.1 m on both outputs ({ef[0]:.4f}, {ef[1]:.4f})")


def case_late(b, work):
    """Both drives answer late over UDP (right: every 3rd SYNC one SYNC late; left: every 5th two SYNCs late):
    Scenario 1 converges, RUN from the start-up on, never FAULT (no false latched fault)."""
    fr, _, err, rc = run_pair(b, work, 140, ["--drive-late", "R@3", "--drive-late", "L@5:2"])
    expect(rc == 0, "wmr-firmware exit 0")
    k_run = first_run_k(fr)
    expect(k_run is not None and k_run < 40, f"RUN from cycle {k_run} (< 40)")
    faults = [int(r["k"]) for r in fr if r["sup_state"] == "2"]
    expect(not faults and "cia402 drive" not in err, f"never FAULT, no drive fault ({faults[:3]})")
    last = fr[-1]
    expect(abs(float(last["e1_m"])) < 0.1 and abs(float(last["e2_m"])) < 0.1,
           f"converged: e = {float(last['e1_m']):.4f}, {float(last['e2_m']):.4f} m")


def off_from(rows, k0):
    """First cycle >= k0 with mode off (0), and whether it stays off."""
    first = None
    for r in rows:
        k = int(r["k"])
        if k < k0:
            continue
        if r["mode"] == "0":
            if first is None:
                first = k
        elif first is not None:
            return first, False
    return first, first is not None


def case_emcy(b, work):
    fr, pr, err, rc = run_pair(b, work, 40, ["--inject-drive-fault", "L@30:0x2310"])
    expect(rc == 4, f"wmr-firmware exit 4: ended in a latched fault (got {rc})")
    k0 = int(round(30 / PERIOD_S))
    expect(all(r["mode"] == "1" for r in fr if 100 <= int(r["k"]) < k0), "driving before the fault")
    first, stays = off_from(fr, k0)
    expect(first is not None and first - k0 <= 3 and stays, f"mode off from cycle {first} (fault at {k0}) and stays off")
    r = next(r for r in fr if int(r["k"]) == first)
    expect(r["reason"] == "4" and r["sup_state"] == "2", f"supervisor FAULT driver_fault at {first} ({r['reason']})")
    expect(int(r["fault_l"]) & 1, "left fault bit 0 (over-current class of 0x2310)")
    expect(all(float(p["u_as2_V"]) == 0.0 for p in pr if int(p["k"]) >= k0), "left wheel torque 0 from the fault on")
    expect("cia402 drive left (node 6): EMCY, error code 0x2310" in err, "stderr names the drive and the error code")


def case_sdo_abort(b, work):
    fr, pr, err, rc = run_pair(b, work, 4, ["--drive-sdo-abort", "R@0x1A00:3:0x06040042"])
    expect(rc == 4, f"wmr-firmware exit 4: never drove (got {rc})")
    expect(all(r["mode"] == "0" for r in fr), "never driven")
    expect(all(float(p["u_as1_V"]) == 0.0 and float(p["u_as2_V"]) == 0.0 for p in pr), "no torque on either wheel")
    expect("SDO aborted by the drive at object 0x1A00 sub 3, code 0x06040042" in err,
           "stderr: object, subindex and abort code")


def case_never_boot(b, work):
    fr, _, err, rc = run_pair(b, work, 4, ["--drive-never-boot", "L"])
    expect(rc == 4, f"wmr-firmware exit 4: the drives never booted, the run never drove (got {rc})")
    expect(all(r["mode"] == "0" for r in fr), "never driven")
    expect("cia402 drive left (node 6): drive never booted" in err, "stderr: drive never booted")
    k_f = next((int(r["k"]) for r in fr if r["fault_l"] != "0"), None)
    expect(k_f is not None and 95 <= k_f <= 105, f"left fault bits from cycle {k_f} (boot timeout 2 s = 100 cycles)")


def case_fault_start(b, work):
    fr, _, err, rc = run_pair(b, work, 20, ["--drive-fault-at-start", "R"])
    expect(rc == 0, "wmr-firmware exit 0")
    k_run = first_run_k(fr)
    expect(k_run is not None and k_run < 45, f"fault reset, then RUN from cycle {k_run}")
    expect("cia402 drive" not in err, "no drive fault reported")
    expect(all(r["mode"] == "1" for r in fr if int(r["k"]) >= k_run), "driving from then on")


def case_heartbeat(b, work):
    fr, _, err, _ = run_pair(b, work, 30, ["--drive-heartbeat-stop", "R@20"])
    k0 = int(round(20 / PERIOD_S))
    first, stays = off_from(fr, k0 - 5)
    expect(first is not None and stays, f"mode off from cycle {first} and stays off")
    expect(k0 + 10 <= first <= k0 + 18 + 3, f"off within heartbeat timeout (18 cycles) + 3 of the last heartbeat ({first})")
    expect("cia402 drive right (node 5): heartbeat lost" in err, "stderr: heartbeat lost")


def case_quick_stop(b, work):
    fr, _, err, _ = run_pair(b, work, 30, ["--drive-quick-stop", "L@20"])
    k0 = int(round(20 / PERIOD_S))
    first, stays = off_from(fr, k0)
    expect(first is not None and first - k0 <= 3 and stays, f"mode off from cycle {first} (quick stop at {k0})")
    expect("cia402 drive left (node 6): quick stop active, statusword 0x0217" in err, "stderr: quick stop active")


def tshark_rows(pcap, fields):
    cmd = ["tshark", "-d", "can.subdissector,canopen", "-r", pcap, "-T", "fields", "-E", "separator=|"]
    for f in fields:
        cmd += ["-e", f]
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        raise SystemExit(f"tshark exit {p.returncode}: {p.stderr}")
    return [dict(zip(fields, line.split("|"))) for line in p.stdout.splitlines()]


def case_tshark(b, work):
    if shutil.which("tshark") is None:
        print("SKIP: tshark not installed")
        sys.exit(77)
    pcap = os.path.join(work, "cia402.pcap")
    log = os.path.join(work, "cia402.log")
    rec = subprocess.Popen([b.rec, "--bus", BUS, "--candump", log, "--pcap", pcap, "--no-rt"],
                           stderr=subprocess.PIPE, text=True)
    line = rec.stderr.readline()
    if "recording from" not in line:
        raise SystemExit(f"wmr-record did not start: {line}{rec.stderr.read()}")
    _, _, _, rc = run_pair(b, work, 3, ["--inject-drive-fault", "L@2:0x2310"], wait_log=log)
    rec.send_signal(2)
    sys.stdout.write(rec.stderr.read())
    expect(rec.wait(timeout=30) == 0, "wmr-record exit 0")
    fields = ["can.id", "canopen.function_code", "canopen.node_id", "canopen.nmt_ctrl.cd", "canopen.nmt_ctrl.node_id",
              "canopen.sync.counter", "canopen.sdo.ccs", "canopen.sdo.scs", "canopen.sdo.main_idx",
              "canopen.sdo.sub_idx", "canopen.sdo.abort_code", "canopen.em.err_code", "canopen.em.err_reg",
              "canopen.nmt_guard.state", "canopen.pdo.data.bytes", "_ws.col.Info"]
    rows = tshark_rows(pcap, fields)
    with open(log) as fh:
        n_log = sum(1 for _ in fh)
    expect(len(rows) == n_log and n_log > 1000, f"tshark decoded {len(rows)} frames, the candump log has {n_log}")
    info = [r["_ws.col.Info"] for r in rows]

    def ids(v):
        return int(v, 0) if v else -1

    nmt = [(int(r["canopen.nmt_ctrl.cd"], 0), int(r["canopen.nmt_ctrl.node_id"], 0)) for r in rows
           if r["canopen.nmt_ctrl.cd"]]
    for node in (5, 6):
        expect((0x82, node) in nmt, f"NMT reset communication to node {node}")
        expect((0x01, node) in nmt, f"NMT start to node {node}")
        expect(nmt[-2:].count((0x02, node)) == 1, f"NMT stop to node {node} at the end")
    expect(any("NMT" in i and "Start" in i for i in info), "Info names 'NMT ... Start remote node'")
    syncs = [int(r["canopen.sync.counter"], 0) for r in rows if r["canopen.sync.counter"]]
    expect(len(syncs) >= 150 and all(1 <= c <= 240 for c in syncs), f"{len(syncs)} SYNCs, counters in 1..240")
    # SYNC(0) (counter 1) repeats until the emulator answers; from then on 1 + (k mod 240), one per cycle.
    i0 = 0
    while i0 + 1 < len(syncs) and syncs[i0 + 1] == 1:
        i0 += 1
    seq = syncs[i0:]
    expect(all(b == a % 240 + 1 for a, b in zip(seq, seq[1:])), f"SYNC counters count 1, 2, 3 ... ({seq[:5]})")
    expect(any(i.startswith("SYNC") for i in info), "Info names SYNC")
    # Every configuration write, request and response, with its index/subindex (both nodes).
    config = [(0x1019, 0), (0x1401, 1), (0x1402, 1), (0x1403, 1), (0x1801, 1), (0x1802, 1), (0x1803, 1),
              (0x6060, 0), (0x1400, 1), (0x1600, 0), (0x1600, 1), (0x1600, 2), (0x1400, 2), (0x1800, 1),
              (0x1A00, 0), (0x1A00, 1), (0x1A00, 2), (0x1A00, 3), (0x1800, 2), (0x6072, 0), (0x1017, 0),
              (0x1016, 1), (0x6007, 0)]
    for node in (5, 6):
        req = {(ids(r["canopen.sdo.main_idx"]), ids(r["canopen.sdo.sub_idx"])) for r in rows
               if ids(r["can.id"]) == 0x600 + node and r["canopen.sdo.ccs"] and int(r["canopen.sdo.ccs"], 0) == 1}
        rsp = {(ids(r["canopen.sdo.main_idx"]), ids(r["canopen.sdo.sub_idx"])) for r in rows
               if ids(r["can.id"]) == 0x580 + node and r["canopen.sdo.scs"] and int(r["canopen.sdo.scs"], 0) == 3}
        missing = [f"0x{i:04X}:{s}" for i, s in config if (i, s) not in req or (i, s) not in rsp]
        expect(not missing, f"node {node}: SDO download request + response for all {len(config)} objects {missing}")
        up = {(ids(r["canopen.sdo.main_idx"]), ids(r["canopen.sdo.sub_idx"])) for r in rows
              if ids(r["can.id"]) == 0x600 + node and r["canopen.sdo.ccs"] and int(r["canopen.sdo.ccs"], 0) == 2}
        expect({(0x1019, 0), (0x1000, 0), (0x6076, 0)} <= up, f"node {node}: SDO uploads of 0x1019, 0x1000 and 0x6076")
    expect(any("download request" in i.lower() for i in info), "Info names 'Initiate download request'")
    expect(any("download response" in i.lower() for i in info), "Info names 'Initiate download response'")
    rx = [r for r in rows if ids(r["can.id"]) in (0x205, 0x206) and r["canopen.pdo.data.bytes"]]
    tx = [r for r in rows if ids(r["can.id"]) in (0x185, 0x186) and r["canopen.pdo.data.bytes"]]
    expect(len(rx) > 200 and len(tx) > 200, f"PDOs decoded: {len(rx)} RPDO1, {len(tx)} TPDO1")
    expect(any("PDO1 (rx)" in i for i in info) and any("PDO1 (tx)" in i for i in info), "Info names PDO1 (rx)/(tx)")
    hb = [(ids(r["can.id"]), int(r["canopen.nmt_guard.state"], 0)) for r in rows if r["canopen.nmt_guard.state"]]
    for node in (5, 6):
        expect((0x700 + node, 0x00) in hb, f"boot-up of node {node}")
        expect((0x700 + node, 0x05) in hb, f"heartbeat 'operational' of node {node}")
    expect((0x704, 0x05) in hb, "the firmware's heartbeat (node 4)")
    em = [(ids(r["can.id"]), int(r["canopen.em.err_code"], 0)) for r in rows if r["canopen.em.err_code"]]
    expect((0x086, 0x2310) in em, f"EMCY 0x2310 from node 6 ({em})")
    expect(any("EMCY" in i for i in info), "Info names EMCY")


CASES = {"s1": case_s1, "emcy": case_emcy, "sdo-abort": case_sdo_abort, "never-boot": case_never_boot,
         "fault-start": case_fault_start, "heartbeat": case_heartbeat, "quick-stop": case_quick_stop,
         "tshark": case_tshark, "late": case_late}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("case", choices=sorted(CASES))
    ap.add_argument("--bin-dir", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--bus", default=BUS)
    ap.add_argument("--no-netns", action="store_true")
    a = ap.parse_args()
    globals()["BUS"] = a.bus
    if a.no_netns:
        if not a.bus.startswith("socketcan:"):
            raise SystemExit("--no-netns only with a socketcan: bus (UDP multicast stays in a private netns)")
    else:
        private_netns()
    os.makedirs(a.work, exist_ok=True)
    CASES[a.case](Bins(a.bin_dir), a.work)
    print(f"cia402 {a.case}: ok")
    return 0


if __name__ == "__main__":
    sys.exit(main())
