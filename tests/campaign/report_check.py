#!/usr/bin/python3
"""campaign_report_fresh: a committed campaign report is what its summaries say, and its summaries are what
the current binary would write for their specs.

usage: report_check.py --campaign WMR_CAMPAIGN REPORT.md...

For each REPORT.md: tools/campaign/make_report.py --check (its generated tables equal the summaries), and
for every summary the report uses, the spec it came from (DIR/summary.json <- DIR/spec.ini,
DIR/results/NAME.summary.json <- DIR/NAME.ini) read by the current `wmr-campaign --print-config`: the
spec CRC-32 (the file's bytes) and the robot fingerprint (the configuration as this binary reads it, every
hashed key with its default) must be the summary's. A new hashed key, a changed default or an edited spec
fails here until the summaries are regenerated. Exit 0 ok, 1 a check failed.
"""
import argparse
import json
import os
import re
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
MAKE_REPORT = os.path.join(HERE, "..", "..", "tools", "campaign", "make_report.py")


def spec_of(summary):
    d, name = os.path.split(summary)
    if name == "summary.json":
        return os.path.join(d, "spec.ini")
    if os.path.basename(d) == "results" and name.endswith(".summary.json"):
        return os.path.join(os.path.dirname(d), name[: -len(".summary.json")] + ".ini")
    return None


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--campaign", required=True)
    ap.add_argument("reports", nargs="+")
    a = ap.parse_args()
    failed = 0
    for report in a.reports:
        p = subprocess.run(["/usr/bin/python3", MAKE_REPORT, report, "--check"], capture_output=True, text=True)
        if p.returncode != 0:
            print(f"FAIL: {report}: generated tables are stale:\n{p.stdout}{p.stderr}")
            failed += 1
        else:
            print(f"ok: {report}: tables equal their summaries")
        base = os.path.dirname(os.path.abspath(report))
        with open(report) as f:
            text = f.read()
        summaries = set()
        for directive in re.findall(r"<!-- generated: ([^>]*?) -->", text):
            for item in directive.split()[1:]:
                summaries.add(os.path.normpath(os.path.join(base, item.rpartition("=")[2])))
        for s in sorted(summaries):
            spec = spec_of(s)
            if spec is None or not os.path.exists(spec):
                print(f"FAIL: {s}: no spec beside it ({spec})")
                failed += 1
                continue
            with open(s) as f:
                js = json.load(f)
            p = subprocess.run([a.campaign, spec, "--print-config"], capture_output=True, text=True)
            m = re.search(r"spec CRC-32 ([0-9a-f]{8}), robot fingerprint ([0-9a-f]{8})", p.stdout)
            if p.returncode != 0 or not m:
                print(f"FAIL: {spec}: --print-config exit {p.returncode}: {p.stderr.strip()}")
                failed += 1
                continue
            crc, fp = m.groups()
            if crc != js["spec_crc32"] or fp != js["robot_fingerprint"]:
                print(f"FAIL: {os.path.relpath(s, base)}: spec CRC-32 {js['spec_crc32']} / fingerprint "
                      f"{js['robot_fingerprint']}, the current binary gives {crc} / {fp} for {os.path.relpath(spec, base)}: "
                      "regenerate the summary")
                failed += 1
            else:
                print(f"ok: {os.path.relpath(s, base)}: spec CRC-32 {crc}, fingerprint {fp}")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
