#!/usr/bin/python3
"""Plots of a wmr-tune run: DIR/progress.png (objective per evaluation and the best so far) and
DIR/before_after.png (max |e| over the final window per tuning run, start vs tuned gains, sorted).

usage: plot_tune.py DIR    (reads DIR/progress.csv, DIR/runs_before.csv, DIR/runs_after.csv)
Exit 0 ok, 1 unreadable input.
"""
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def main():
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    d = sys.argv[1]
    try:
        prog = rows(os.path.join(d, "progress.csv"))
        before = rows(os.path.join(d, "runs_before.csv"))
        after = rows(os.path.join(d, "runs_after.csv"))
    except OSError as e:
        print(f"plot_tune.py: {e}", file=sys.stderr)
        sys.exit(1)
    ev = [int(r["eval"]) for r in prog]
    j = [float(r["objective"]) for r in prog]
    best = [min(j[:i + 1]) for i in range(len(j))]
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    ax.plot(ev, j, "o", ms=3, label="objective of the candidate")
    ax.plot(ev, best, "-", label="best so far")
    ax.set_yscale("log")
    ax.set_xlabel("evaluation")
    ax.set_ylabel("J (m)")
    ax.set_title("wmr-tune: objective progress")
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(os.path.join(d, "progress.png"), dpi=110)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for name, rs in (("start gains", before), ("tuned gains", after)):
        v = sorted(1000 * float(r["e_window_m"]) for r in rs)
        ax.plot(range(1, len(v) + 1), v, marker=".", label=name)
    ax.set_xlabel("tuning run (sorted)")
    ax.set_ylabel("max |e| over the final window (mm)")
    ax.set_title("tracking, start vs tuned gains (same draws)")
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(os.path.join(d, "before_after.png"), dpi=110)
    plt.close(fig)
    print(f"plot_tune.py: wrote {d}/progress.png, {d}/before_after.png")


if __name__ == "__main__":
    main()
