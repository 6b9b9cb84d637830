#!/usr/bin/python3
"""plot_check.py WMR_CAMPAIGN SPEC PLOT_SCRIPT WORK: the CTest campaign_plots.

Runs the small campaign SPEC (`WMR_CAMPAIGN SPEC --out WORK/campaign -j 2`), then
`PLOT_SCRIPT WORK/campaign --out WORK/plots`, and checks every plot the issue asks for: the file exists, is
a real PNG (8-byte signature, an IHDR chunk first with its CRC, width and height 100..4000 px, an IEND chunk
last) and is larger than 8 KiB (an empty axis alone is ~6 KiB at these sizes). Exit 0 ok, 1 a check failed.
"""
import os
import shutil
import struct
import subprocess
import sys
import zlib

PLOTS = ("cdf_e_f.png", "success_vs.png", "peak_voltage.png", "success_vs_tf.png", "success_vs_tol.png")
MIN_BYTES = 8 * 1024


def check_png(path):
    with open(path, "rb") as f:
        data = f.read()
    if len(data) < MIN_BYTES:
        return f"{len(data)} bytes, expected more than {MIN_BYTES}"
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        return "no PNG signature"
    length, kind = struct.unpack(">I4s", data[8:16])
    if kind != b"IHDR" or length != 13:
        return "first chunk is not a 13-byte IHDR"
    body = data[12:12 + 4 + length]
    (crc,) = struct.unpack(">I", data[16 + length:20 + length])
    if zlib.crc32(body) != crc:
        return "IHDR CRC mismatch"
    width, height = struct.unpack(">II", data[16:24])
    if not (100 <= width <= 4000 and 100 <= height <= 4000):
        return f"implausible size {width}x{height}"
    if data[-8:-4] != b"IEND":
        return "no IEND chunk at the end (truncated?)"
    return None


def main():
    campaign, spec, plot, work = sys.argv[1:5]
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    out = os.path.join(work, "campaign")
    # --plots: wmr-campaign draws them itself (matplotlib is there: CTest adds this test only then).
    res = subprocess.run([campaign, spec, "--out", out, "-j", "2", "--plots"], capture_output=True, text=True)
    if res.returncode != 0:
        sys.exit(f"FAIL: wmr-campaign exited {res.returncode}: {res.stderr[-2000:]}")
    missing = [n for n in PLOTS if not os.path.exists(os.path.join(out, n))]
    if missing:
        sys.exit(f"FAIL: wmr-campaign --plots did not draw {missing} in {out}: {res.stderr[-2000:]}")
    plots = os.path.join(work, "plots")
    res = subprocess.run(["/usr/bin/python3", plot, out, "--out", plots], capture_output=True, text=True)
    if res.returncode != 0:
        sys.exit(f"FAIL: plot_campaign.py exited {res.returncode}: {res.stderr[-2000:]}")
    failed = 0
    for name in PLOTS:
        path = os.path.join(plots, name)
        if not os.path.exists(path):
            print(f"FAIL: {name} was not written", file=sys.stderr)
            failed += 1
            continue
        problem = check_png(path)
        if problem:
            print(f"FAIL: {name}: {problem}", file=sys.stderr)
            failed += 1
        else:
            print(f"ok: {name} ({os.path.getsize(path)} bytes)")
        if name not in res.stdout:
            print(f"FAIL: plot_campaign.py did not report {name}", file=sys.stderr)
            failed += 1
    # A run whose metrics went non-finite: wmr-campaign writes them as empty fields, which the plots read as
    # "no value" (the run still counts in the success rates); its rows must not break the plots.
    holes = os.path.join(work, "holes")
    os.makedirs(holes)
    shutil.copy(os.path.join(out, "summary.json"), holes)
    with open(os.path.join(out, "runs.csv")) as f:
        lines = f.read().splitlines()
    head = lines[0].split(",")
    first = lines[1].split(",")
    for i, name in enumerate(head):
        if name.startswith(("rms_", "e_max", "e_final", "u_peak", "saturated")):
            first[i] = ""
    lines[1] = ",".join(first)
    with open(os.path.join(holes, "runs.csv"), "w") as f:
        f.write("\n".join(lines) + "\n")
    res = subprocess.run(["/usr/bin/python3", plot, holes, "--out", os.path.join(holes, "plots")],
                         capture_output=True, text=True)
    if res.returncode != 0 or not all(os.path.exists(os.path.join(holes, "plots", n)) for n in PLOTS):
        print(f"FAIL: plot_campaign.py on a row with empty (non-finite) metrics: exit {res.returncode} "
              f"{res.stderr[-2000:]}", file=sys.stderr)
        failed += 1
    else:
        print("ok: a row with empty (non-finite) metrics is plotted as no value")
    # A broken input must be an error, not an empty plot.
    bad = os.path.join(work, "bad")
    os.makedirs(bad)
    with open(os.path.join(bad, "runs.csv"), "w") as f:
        f.write("run\n")
    res = subprocess.run(["/usr/bin/python3", plot, bad], capture_output=True, text=True)
    if res.returncode == 0 or any(os.path.exists(os.path.join(bad, n)) for n in PLOTS):
        print("FAIL: plot_campaign.py accepted a runs.csv without rows", file=sys.stderr)
        failed += 1
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
