#!/usr/bin/python3
"""Markdown tables of a wmr-campaign campaign, for a report (campaigns/*/REPORT.md).

usage: campaign_table.py DIR [--limit-V V]

Reads DIR/summary.json and DIR/runs.csv (wmr-campaign's outputs) and prints to stdout:
  1. per controller: runs, success rate with its 95 % Wilson interval, e_f p50/p95/max (mm), rms e p50 (m),
     peak |u_a| p50/p95/max (V), share of runs whose peak |u_a| exceeds the limit, saturated fraction
     p50/p95 and mean, convergence time p50, NaN / diverged / never-converged counts;
  2. success rate per controller against each perturbation: integer draws (delay_cycles) per value, the
     others in terciles of their range.
Exit 0 ok, 1 unreadable input.
"""
import argparse
import csv
import json
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from plot_campaign import as_float, draw_columns, truthy, wilson  # noqa: E402


def fmt(x, scale=1.0, digits=2):
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return f"{x * scale:.{digits}f}"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("dir")
    ap.add_argument("--limit-V", type=float, default=24.0)
    args = ap.parse_args()
    try:
        with open(os.path.join(args.dir, "summary.json")) as f:
            summary = json.load(f)
        with open(os.path.join(args.dir, "runs.csv"), newline="") as f:
            reader = csv.DictReader(f)
            header = list(reader.fieldnames or [])
            rows = list(reader)
    except (OSError, ValueError) as e:
        print(f"campaign_table.py: {e}", file=sys.stderr)
        sys.exit(1)
    ctrls = summary["controllers"]
    by_ctrl = {}
    for r in rows:
        by_ctrl.setdefault(r["controller"], []).append(r)

    print(f"Campaign: {summary.get('runs')} runs x {len(ctrls)} controllers, scenario {summary.get('scenario')}, "
          f"t_f = {summary.get('tf_s')} s, seed {summary.get('seed')}, spec CRC-32 {summary.get('spec_crc32')}.")
    print()
    print("| controller | runs | success rate [95 % CI] | e_f p50 / p95 / max (mm) | rms e p50 (m) | "
          f"peak \\|u_a\\| p50 / p95 / max (V) | runs with peak > {args.limit_V:g} V | saturated fraction "
          "p50 / p95 / mean | convergence time p50 (s) | NaN / diverged / never converged |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name, c in ctrls.items():
        ef, up, sat, conv, rms = (c["e_final_m"], c["u_peak_V"], c["saturated_fraction"], c["convergence_time_s"],
                                  c["rms_e_table3_m"])
        rr = by_ctrl.get(name, [])
        peaks = [as_float(r["u_peak_V"]) for r in rr]
        above = sum(1 for p in peaks if p is not None and p > args.limit_V)
        sats = [as_float(r["saturated_fraction"]) for r in rr]
        sats = [s for s in sats if s is not None]
        mean_sat = sum(sats) / len(sats) if sats else float("nan")
        lo, hi = c["success_rate_ci95"]
        print(f"| {name} | {c['runs']} | {100 * c['success_rate']:.1f} % [{100 * lo:.1f}, {100 * hi:.1f}] | "
              f"{fmt(ef['p50'], 1e3)} / {fmt(ef['p95'], 1e3)} / {fmt(ef['max'], 1e3)} | {fmt(rms['p50'], 1, 3)} | "
              f"{fmt(up['p50'], 1, 1)} / {fmt(up['p95'], 1, 1)} / {fmt(up['max'], 1, 1)} | "
              f"{above} ({100 * above / max(1, len(rr)):.1f} %) | "
              f"{fmt(sat['p50'], 1, 3)} / {fmt(sat['p95'], 1, 3)} / {fmt(mean_sat, 1, 3)} | "
              f"{fmt(conv['p50'], 1, 1)} | {c['nan']} / {c['diverged']} / {c['never_converged']} |")
    print()

    draws = draw_columns(header, rows, set())
    if not draws:
        return
    names = list(by_ctrl)
    print("Success rate against each perturbation (95 % Wilson interval; n runs per cell):")
    print()
    print("| perturbation | range | " + " | ".join(names) + " |")
    print("|---|---|" + "---|" * len(names))
    for d in draws:
        values = [as_float(r[d]) for r in rows]
        lo, hi = min(values), max(values)
        integer = all(float(v).is_integer() for v in values) and hi - lo <= 10
        if integer:
            cells = [(v, v, f"{int(v)}") for v in range(int(lo), int(hi) + 1)]
        else:
            e = [lo + (hi - lo) * k / 3 for k in range(4)]
            cells = [(e[k], e[k + 1], f"[{e[k]:.4g}, {e[k + 1]:.4g}{']' if k == 2 else ')'}") for k in range(3)]
        for k, (a, b, label) in enumerate(cells):
            out = []
            for n in names:
                sel = []
                for r in by_ctrl[n]:
                    v = as_float(r[d])
                    inside = (v == a) if integer else (a <= v < b or (k == len(cells) - 1 and v == b))
                    if inside:
                        sel.append(truthy(r["success"]))
                p, l, h = wilson(sum(sel), len(sel))
                out.append(f"{100 * p:.1f} % [{100 * l:.1f}, {100 * h:.1f}] (n = {len(sel)})" if sel else "-")
            print(f"| {d if k == 0 else ''} | {label} | " + " | ".join(out) + " |")
    print()


if __name__ == "__main__":
    main()
