#!/usr/bin/python3
"""Plots of a wmr-campaign campaign.

usage: plot_campaign.py DIR [--out OUT_DIR] [--limit-V V] [--bins N]

Reads DIR/runs.csv (one row per (run, controller), written by `wmr-campaign SPEC --out DIR` or by
`wmr-campaign merge`) and, when present, DIR/summary.json (for the command limit). Writes into --out
(default DIR):
  cdf_e_f.png       empirical CDF of the final error e_f (Table III) per controller, log axis
  success_vs.png    success rate against each perturbation (the draws, binned in N equal-width bins, default 8),
                    one panel per perturbation, per controller, with 95 % Wilson intervals
  peak_voltage.png  distribution of the peak |u_a| (before saturation) per controller against the command
                    limit (24 V in the paper: Section V, u_as = sat(u_a))
Prints one line per file written. Exit 0 ok, 1 unreadable input, 2 bad option.
Uses Debian's python3-matplotlib with the Agg backend (no display needed).

Columns (tools/campaign/campaign.cpp, runs_csv_header): 'run', 'controller', then one column per [perturb] key
(the draws), then 'noise_seed' and the results. e_f is max(e_final1_m, e_final2_m) (the summary's e_final_m),
the peak voltage u_peak_V (max over both wheels of |u_a| before saturation), success the 0/1 flag. A draw with
zero spread (a constant perturbation) is left out of success_vs.png. Without a 'noise_seed' column (another
writer) the draws are the numeric columns that are not known result columns.
"""
import argparse
import csv
import json
import math
import os
import statistics
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

E_F = ("e_final_m", "e_f_m", "ef_m", "e_f")
E_F_PAIR = ("e_final1_m", "e_final2_m")
PEAK = ("u_peak_V", "peak_abs_u_a_V", "peak_u_a_V", "u_a_peak_V", "peak_u_V")
SUCCESS = ("success", "converged", "ok")
# Result and bookkeeping columns that are not draws (prefix match for families such as sat_*, fail_*).
NOT_DRAWS_PREFIXES = ("run", "controller", "gain", "e_", "ef", "rms", "peak", "u_", "sat", "success", "converged",
                      "ok", "fail", "t_conv", "conv", "iae", "ise", "itae", "max_", "mean_", "final", "theta",
                      "crc", "fingerprint", "seed", "steps", "lost", "flag", "diverged", "time")
DEFAULT_LIMIT_V = 24.0


def pick(header, candidates, what):
    for name in candidates:
        if name in header:
            return name
    # Fallback: a column that starts with the first candidate's stem (e.g. 'e_f_m' -> 'e_f').
    stem = candidates[0].rsplit("_", 1)[0]
    for name in header:
        if name.startswith(stem):
            return name
    sys.exit(f"plot_campaign.py: runs.csv has no {what} column (tried {', '.join(candidates)})")


def read_runs(path):
    try:
        with open(path, newline="") as f:
            reader = csv.DictReader(f)
            header = list(reader.fieldnames or [])
            rows = list(reader)
    except OSError as e:
        print(f"plot_campaign.py: cannot read {path}: {e.strerror}", file=sys.stderr)
        sys.exit(1)
    if not rows or "controller" not in header:
        print(f"plot_campaign.py: {path}: no rows or no 'controller' column", file=sys.stderr)
        sys.exit(1)
    return header, rows


def as_float(v):
    """A runs.csv number; None for "no value": an empty field is how wmr-campaign writes a non-finite metric
    (a run that went NaN/inf), and anything else that is not a finite number (another producer's nan)."""
    if v is None or v == "":
        return None
    try:
        x = float(v)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def truthy(v):
    s = str(v).strip().lower()
    return s in ("1", "true", "yes", "ok")


def wilson(k, n, z=1.959964):
    if n == 0:
        return (0.0, 0.0, 0.0)
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return (p, max(0.0, c - h), min(1.0, c + h))


def limit_from_summary(path):
    """The command limit from summary.json when it names one, else None."""
    try:
        with open(path) as f:
            summary = json.load(f)
    except (OSError, ValueError):
        return None
    stack = [summary]
    while stack:
        node = stack.pop()
        if isinstance(node, dict):
            for key, value in node.items():
                if key in ("command_limit_V", "limit_V", "u_max_V") and isinstance(value, (int, float)):
                    return float(value)
                stack.append(value)
        elif isinstance(node, list):
            stack.extend(node)
    return None


def draw_columns(header, rows, used):
    draws = []
    if "controller" in header and "noise_seed" in header:
        candidates = header[header.index("controller") + 1:header.index("noise_seed")]
    else:
        candidates = header
    for name in candidates:
        if name in used or name.startswith(NOT_DRAWS_PREFIXES):
            continue
        values = [as_float(r[name]) for r in rows]
        if any(v is None for v in values):
            continue
        if max(values) - min(values) <= 0.0:
            continue  # constant: nothing to bin
        draws.append(name)
    return draws


def plot_cdf(by_ctrl, ef_col, success_ef, out):
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for ctrl, rows in by_ctrl.items():
        values = sorted(v for v in (as_float(r[ef_col]) for r in rows) if v is not None)
        if not values:
            continue
        n = len(values)
        floor = max(min(v for v in values if v > 0) if any(v > 0 for v in values) else 1e-9, 1e-12)
        xs = [max(v, floor) for v in values]
        ys = [(i + 1) / n for i in range(n)]
        ax.step(xs, ys, where="post", lw=1.4, label=f"{ctrl} (n = {n}, median {statistics.median(values) * 1e3:.2f} mm)")
    if success_ef is not None:
        ax.axvline(success_ef, color="k", ls="--", lw=1.0, label=f"success threshold {success_ef * 1e3:g} mm")
    ax.set_xscale("log")
    ax.set_xlabel("final error $e_f$ (m)")
    ax.set_ylabel("fraction of runs with $e_f \\leq x$")
    ax.set_ylim(0, 1.02)
    ax.set_title("CDF of the final error per controller")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def plot_success(by_ctrl, success_col, draws, bins, out):
    n = max(1, len(draws))
    cols = min(3, n)
    nrows = (n + cols - 1) // cols
    fig, axes = plt.subplots(nrows, cols, figsize=(4.2 * cols, 3.2 * nrows), squeeze=False)
    for k, name in enumerate(draws):
        ax = axes[k // cols][k % cols]
        everything = [as_float(r[name]) for rows in by_ctrl.values() for r in rows]
        lo, hi = min(everything), max(everything)
        integer = all(float(v).is_integer() for v in everything) and hi - lo <= 20
        if integer:
            edges = [lo - 0.5 + i for i in range(int(hi - lo) + 2)]
        else:
            edges = [lo + (hi - lo) * i / bins for i in range(bins + 1)]
        nb = len(edges) - 1
        width = (edges[-1] - edges[0]) / nb
        for j, (ctrl, rows) in enumerate(by_ctrl.items()):
            ks = [0] * nb
            ns = [0] * nb
            for r in rows:
                v = as_float(r[name])
                b = min(nb - 1, max(0, int((v - edges[0]) / width)))
                ns[b] += 1
                ks[b] += truthy(r[success_col])
            xs, ps, lo_err, hi_err = [], [], [], []
            shift = (j - (len(by_ctrl) - 1) / 2) * width * 0.12
            for b in range(nb):
                if ns[b] == 0:
                    continue
                p, l, h = wilson(ks[b], ns[b])
                xs.append((edges[b] + edges[b + 1]) / 2 + shift)
                ps.append(p)
                lo_err.append(max(0.0, p - l))
                hi_err.append(max(0.0, h - p))
            ax.errorbar(xs, ps, yerr=[lo_err, hi_err], fmt="o-", ms=3.5, lw=1.1, capsize=2.5, label=ctrl)
        ax.set_xlabel(name)
        ax.set_ylabel("success rate")
        ax.set_ylim(-0.03, 1.03)
        ax.grid(True, alpha=0.3)
        if k == 0:
            ax.legend(fontsize=8)
    for k in range(len(draws), nrows * cols):
        axes[k // cols][k % cols].axis("off")
    if not draws:
        axes[0][0].text(0.5, 0.5, "no perturbation with spread", ha="center", va="center")
    fig.suptitle("Success rate against each perturbation (95 % Wilson intervals)")
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    plt.close(fig)


def plot_peak(by_ctrl, peak_col, limit_V, out):
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    series = {}
    for ctrl, rows in by_ctrl.items():
        series[ctrl] = [abs(v) for v in (as_float(r[peak_col]) for r in rows) if v is not None]
    everything = [v for s in series.values() for v in s]
    hi = max(everything + [limit_V * 1.1])
    log_axis = hi > 5 * limit_V  # e.g. an unsaturated design next to one asking for kilovolts
    if log_axis:
        lo = max(min([v for v in everything if v > 0] + [limit_V]) * 0.8, 1e-3)
        edges = [lo * (hi * 1.05 / lo) ** (i / 60) for i in range(61)]
    else:
        edges = [hi * i / 40 for i in range(41)]
    for ctrl, values in series.items():
        above = sum(v > limit_V for v in values)
        frac = above / len(values) if values else 0.0
        ax.hist(values, bins=edges, histtype="step", lw=1.4,
                label=f"{ctrl}: {100 * frac:.1f} % of runs above {limit_V:g} V")
    ax.axvline(limit_V, color="r", ls="--", lw=1.2, label=f"command limit {limit_V:g} V")
    if log_axis:
        ax.set_xscale("log")
    ax.set_xlabel("peak $|u_a|$ over the run (V)" + (", log scale" if log_axis else ""))
    ax.set_ylabel("runs")
    ax.set_title("Peak commanded voltage against the limit")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def main():
    ap = argparse.ArgumentParser(description="Plots of a wmr-campaign campaign.")
    ap.add_argument("dir")
    ap.add_argument("--out", help="output folder (default: DIR)")
    ap.add_argument("--limit-V", type=float, help="command limit (default: summary.json's, else 24)")
    ap.add_argument("--bins", type=int, default=8, help="bins per perturbation (2..50, default 8)")
    ap.add_argument("--success-ef-m", type=float, help="draw this e_f threshold on the CDF")
    args = ap.parse_args()
    if not 2 <= args.bins <= 50:
        print("plot_campaign.py: --bins: an integer in [2, 50]", file=sys.stderr)
        sys.exit(2)
    if args.limit_V is not None and not (math.isfinite(args.limit_V) and args.limit_V > 0):
        print("plot_campaign.py: --limit-V: a finite voltage > 0", file=sys.stderr)
        sys.exit(2)
    header, rows = read_runs(os.path.join(args.dir, "runs.csv"))
    if all(c in header for c in E_F_PAIR):
        for r in rows:
            a, b = as_float(r[E_F_PAIR[0]]), as_float(r[E_F_PAIR[1]])
            r["e_final_m"] = "" if a is None or b is None else repr(max(a, b))
        header.append("e_final_m")
    ef_col = pick(header, E_F, "e_f")
    peak_col = pick(header, PEAK, "peak |u_a|")
    success_col = pick(header, SUCCESS, "success")
    limit_V = args.limit_V or limit_from_summary(os.path.join(args.dir, "summary.json")) or DEFAULT_LIMIT_V
    by_ctrl = {}
    for r in rows:
        by_ctrl.setdefault(r["controller"], []).append(r)
    draws = draw_columns(header, rows, {ef_col, peak_col, success_col} | set(E_F_PAIR))
    out = args.out or args.dir
    os.makedirs(out, exist_ok=True)
    files = {
        "cdf_e_f.png": lambda p: plot_cdf(by_ctrl, ef_col, args.success_ef_m, p),
        "success_vs.png": lambda p: plot_success(by_ctrl, success_col, draws, args.bins, p),
        "peak_voltage.png": lambda p: plot_peak(by_ctrl, peak_col, limit_V, p),
    }
    for name, fn in files.items():
        path = os.path.join(out, name)
        fn(path)
        print(f"plot_campaign.py: wrote {path}")
    # The verdict's curves (success vs T_f, vs tolerance) from summary.json, when it has them.
    summary = os.path.join(args.dir, "summary.json")
    if os.path.exists(summary):
        sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
        import plot_curves  # noqa: E402
        item = plot_curves.load(summary)
        plot_curves.draw([item], "success_vs_tf", "tf_s", "T_f (s)", "success vs T_f", os.path.join(out, "success_vs_tf.png"))
        plot_curves.draw([item], "success_vs_tol", "tol_m", "tolerance (m)", "success vs tolerance",
                         os.path.join(out, "success_vs_tol.png"), logx=True)


if __name__ == "__main__":
    main()
