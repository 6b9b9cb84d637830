#!/usr/bin/python3
"""Write the generated tables of a campaign report from its committed summary.json files.

usage: make_report.py REPORT.md [--check]

REPORT.md holds blocks
    <!-- generated: KIND [LABEL=]SUMMARY ... -->
    (the table: replaced on every run)
    <!-- end generated -->
SUMMARY paths are relative to REPORT.md's folder. KIND:
  headline   per controller: verdict (success rate, Wilson 95 %), tracks / within the limit, max |e| over
             the final window p50/p95/max, e_f p50/p95, settling time p50, peak |u_a| p50/p95 (whole run) and
             over the window p95, saturated fraction mean-free p95, NaN / diverged
  compare    one row per (LABEL, controller): success [CI], e_window p50 / p95, settle p50, peak |u_a| p95
  curve_tf   success rate against T_f (summary success_vs_tf), a column per (LABEL, controller)
  curve_tol  success rate against the tolerance (success_vs_tol)
  provenance spec CRC-32, robot fingerprint, runs, T_f, window, tolerance, controller_reset per summary
  bad_gains  one row per (LABEL, controller): the runs metrics.json's rules flag (summary bad_gains:
             diverged, chatter at the limit, estimate runaway, any of them); "-" for a summary written
             before the counts existed
Every number in the tables comes from the summaries: the prose around them is written by hand.
--check: exit 1 (and say which block) when REPORT.md is not what this script writes. Exit 2: bad input.
"""
import json
import math
import os
import re
import sys

BLOCK = re.compile(r"(<!-- generated: ([^>]*?) -->\n)(.*?)(<!-- end generated -->)", re.S)


def load(base, spec):
    label, _, path = spec.rpartition("=")
    with open(os.path.join(base, path)) as f:
        return (label or path), json.load(f)


def pct(x, digits=1):
    return f"{100 * x:.{digits}f} %"


def rate(c):
    lo, hi = c["success_rate_ci95"]
    return f"{pct(c['success_rate'])} [{100 * lo:.1f}, {100 * hi:.1f}]"


def mm(x):
    return f"{1000 * x:.0f}"


def num(x, digits=1):
    if x is None or not math.isfinite(x):
        return "-"
    return f"{x:.{digits}f}"


def stat(c, key, p, f=num):
    s = c.get(key)
    if not s or s.get("n", 0) == 0:
        return "-"
    return f(s[p])


def headline(items):
    out = ["| controller | success [95 % CI] | tracks / within the limit | max \\|e\\| in the window p50 / p95 / max (mm) "
           "| e_f p50 / p95 (mm) | settling time p50 / p95 (s) (settled runs) | peak \\|u_a\\| p50 / p95 (V) | "
           "peak \\|u_a\\| in the window p95 (V) | NaN / diverged |",
           "|---|---|---|---|---|---|---|---|---|"]
    for label, s in items:
        for name, c in s["controllers"].items():
            n = c["runs"]
            out.append(
                f"| {name.upper()} | **{rate(c)}** | {c['tracks']} / {c['limit_ok']} of {n} | "
                f"{stat(c, 'e_window_m', 'p50', mm)} / {stat(c, 'e_window_m', 'p95', mm)} / {stat(c, 'e_window_m', 'max', mm)} | "
                f"{stat(c, 'e_final_m', 'p50', mm)} / {stat(c, 'e_final_m', 'p95', mm)} | "
                f"{stat(c, 'settle_time_s', 'p50')} / {stat(c, 'settle_time_s', 'p95')} ({c['settle_time_s']['n']}) | "
                f"{stat(c, 'u_peak_V', 'p50')} / {stat(c, 'u_peak_V', 'p95')} | {stat(c, 'u_window_peak_V', 'p95')} | "
                f"{c['nan']} / {c['diverged']} |")
    return out


def compare(items):
    out = ["| campaign | controller | runs | success [95 % CI] | max \\|e\\| in the window p50 / p95 (mm) | "
           "settling time p50 (s) | peak \\|u_a\\| p95 (V) |",
           "|---|---|---|---|---|---|---|"]
    for label, s in items:
        for name, c in s["controllers"].items():
            out.append(f"| {label} | {name.upper()} | {c['runs']} | {rate(c)} | "
                       f"{stat(c, 'e_window_m', 'p50', mm)} / {stat(c, 'e_window_m', 'p95', mm)} | "
                       f"{stat(c, 'settle_time_s', 'p50')} | {stat(c, 'u_peak_V', 'p95')} |")
    return out


def curve(items, key, head, fmt):
    cols = [(label, name) for label, s in items for name in s["controllers"]]
    points = []
    for label, s in items:
        for c in s["controllers"].values():
            for p in c[key]:
                v = p["tf_s" if key == "success_vs_tf" else "tol_m"]
                if v not in points:
                    points.append(v)
    points.sort()
    out = ["| " + head + " | " + " | ".join(f"{n.upper()} ({l})" if len(items) > 1 else n.upper() for l, n in cols) + " |",
           "|---|" + "---|" * len(cols)]
    for v in points:
        cells = []
        for label, s in items:
            for c in s["controllers"].values():
                hit = [p for p in c[key] if p["tf_s" if key == "success_vs_tf" else "tol_m"] == v]
                cells.append(pct(hit[0]["success_rate"]) if hit else "-")
        out.append(f"| {fmt(v)} | " + " | ".join(cells) + " |")
    return out


def provenance(items):
    out = ["| summary | spec CRC-32 | robot fingerprint | runs | T_f (s) | window (s) | tol (m) | controller_reset |",
           "|---|---|---|---|---|---|---|---|"]
    for label, s in items:
        v = s.get("verdict", {})
        out.append(f"| `{label}` | {s['spec_crc32']} | {s['robot_fingerprint']} | {s['runs']} | {s['tf_s']:g} | "
                   f"{v.get('window_s', 0):g} | {v.get('tol_m', 0):g} | {v.get('controller_reset', '-')} |")
    return out


def bad_gains(items):
    out = ["| campaign | controller | runs | diverged (\\|e\\| grew after settling) | chatter at the limit | "
           "estimate runaway | any of them |",
           "|---|---|---|---|---|---|---|"]
    for label, s in items:
        for name, c in s["controllers"].items():
            b = c.get("bad_gains")
            cells = [str(b[k]) if b else "-" for k in ("diverged", "chatter_at_limit", "estimate_runaway", "any")]
            out.append(f"| {label} | {name.upper()} | {c['runs']} | " + " | ".join(cells) + " |")
    return out


def render(base, directive):
    words = directive.split()
    kind, specs = words[0], words[1:]
    items = [load(base, sp) for sp in specs]
    if kind == "headline":
        lines = headline(items)
    elif kind == "compare":
        lines = compare(items)
    elif kind == "curve_tf":
        lines = curve(items, "success_vs_tf", "T_f (s)", lambda v: f"{v:g}")
    elif kind == "curve_tol":
        lines = curve(items, "success_vs_tol", "tolerance (m)", lambda v: f"{v:g}")
    elif kind == "provenance":
        lines = provenance(items)
    elif kind == "bad_gains":
        lines = bad_gains(items)
    else:
        raise ValueError(f"unknown block kind {kind!r}")
    return "\n".join(lines) + "\n"


def main():
    args = [a for a in sys.argv[1:] if a != "--check"]
    check = "--check" in sys.argv[1:]
    if len(args) != 1:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    path = args[0]
    base = os.path.dirname(os.path.abspath(path))
    try:
        with open(path) as f:
            text = f.read()
        stale = []

        def sub(m):
            new = render(base, m.group(2))
            if new != m.group(3):
                stale.append(m.group(2))
            return m.group(1) + new + m.group(4)

        out = BLOCK.sub(sub, text)
    except (OSError, ValueError, KeyError) as e:
        print(f"make_report.py: {path}: {e}", file=sys.stderr)
        sys.exit(2)
    if check:
        for s in stale:
            print(f"make_report.py: {path}: block '{s}' differs from its summaries (run make_report.py {path})")
        sys.exit(1 if stale else 0)
    if out != text:
        with open(path, "w") as f:
            f.write(out)
    print(f"make_report.py: {path}: {len(BLOCK.findall(text))} blocks, {len(stale)} rewritten")


if __name__ == "__main__":
    main()
