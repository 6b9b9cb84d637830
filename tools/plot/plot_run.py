#!/usr/bin/python3
"""Plots of a wmr-sim run, like the paper's Figs. 3 and 4.

usage: plot_run.py RUN_DIR [RUN_DIR ...] [--labels A B ...] [--out DIR] [--u-max VOLTS]

Reads RUN_DIR/log.csv (written by wmr-sim). With one run it writes, into --out (default: the run dir):
  xy.png        X-Y path of the output point y as measured (y1_m, y2_m: what the controller was given) with
                the reference y_d (Fig. 3a), and the plant's true path of P0 (x0_m, y0_m)
  errors.png    output tracking errors e1, e2 (Fig. 3b)
  track_errors.png  the same error as along-track / cross-track components (along / across the reference's
                direction of travel, from y_d's finite differences) and |e|
  velocities.png    the plant's true body velocities v (m/s) and omega (rad/s)
  controls.png  control signals u_a (dashed) and applied u_as, with the +-u_max limit (Fig. 3c; --u-max, default
                the paper's 24 V)
  theta_hat.png estimated bound parameters theta_hat (Fig. 3d)
  overview.png  the six panels together
With several runs (e.g. SOFBC and OFBC of one scenario) the same panels overlay them (Fig. 4).
Uses Debian's python3-matplotlib with the Agg backend (no display needed).
"""
import argparse
import csv
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def read_log(run_dir):
    path = os.path.join(run_dir, "log.csv")
    with open(path, newline="") as f:
        reader = csv.reader(f)
        header = next(reader)
        cols = {name: [] for name in header}
        for row in reader:
            for name, value in zip(header, row):
                cols[name].append(float(value))
    return cols


def panel_xy(ax, runs):
    first = runs[0][1]
    ax.plot(first["yd1_m"], first["yd2_m"], "k--", lw=1.0, label="desired $y_d$")
    for label, c in runs:
        line, = ax.plot(c["y1_m"], c["y2_m"], lw=1.2, label=f"{label} measured $y$")
        ax.plot(c["y1_m"][0], c["y2_m"][0], "o", ms=4, color=line.get_color())
        ax.plot(c["x0_m"], c["y0_m"], ":", lw=0.9, color=line.get_color(), label=f"{label} true $P_0$")
    ax.set_xlabel("X (m)")
    ax.set_ylabel("Y (m)")
    ax.set_title("X-Y path of the look-ahead point")
    ax.axis("equal")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)


def panel_errors(ax, runs):
    for label, c in runs:
        ax.plot(c["t_s"], c["e1_m"], lw=1.0, label=f"{label} $e_1$")
        ax.plot(c["t_s"], c["e2_m"], lw=1.0, label=f"{label} $e_2$")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("e (m)")
    ax.set_title("Output tracking errors")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)


def track_components(c):
    """Along-track and cross-track error: e projected on the reference's unit tangent (y_d's central
    differences) and on its left normal; |e| = sqrt(e1^2 + e2^2)."""
    n = len(c["t_s"])
    along, cross, norm = [], [], []
    for k in range(n):
        a, b = max(k - 1, 0), min(k + 1, n - 1)
        tx, ty = c["yd1_m"][b] - c["yd1_m"][a], c["yd2_m"][b] - c["yd2_m"][a]
        length = math.hypot(tx, ty)
        e1, e2 = c["e1_m"][k], c["e2_m"][k]
        norm.append(math.sqrt(e1 * e1 + e2 * e2))
        if length > 0.0:
            along.append((e1 * tx + e2 * ty) / length)
            cross.append((-e1 * ty + e2 * tx) / length)
        else:  # the reference stands still: no direction of travel
            along.append(float("nan"))
            cross.append(float("nan"))
    return along, cross, norm


def panel_track_errors(ax, runs):
    for label, c in runs:
        along, cross, norm = track_components(c)
        ax.plot(c["t_s"], along, lw=1.0, label=f"{label} along-track")
        ax.plot(c["t_s"], cross, lw=1.0, label=f"{label} cross-track")
        ax.plot(c["t_s"], norm, "k-" if len(runs) == 1 else "-", lw=0.8, alpha=0.7, label=f"{label} $|e|$")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("e (m)")
    ax.set_title("Along-track / cross-track error (measured y vs $y_d$) and $|e|$")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)


def panel_velocities(ax, runs):
    for label, c in runs:
        ax.plot(c["t_s"], c["v1_mps"], lw=1.0, label=f"{label} true $v$ (m/s)")
        ax.plot(c["t_s"], c["v2_radps"], lw=1.0, label=f"{label} true $\\omega$ (rad/s)")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("v (m/s), $\\omega$ (rad/s)")
    ax.set_title("Plant's true body velocities")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)


def panel_controls(ax, runs, u_max=24.0):
    for label, c in runs:
        l1, = ax.plot(c["t_s"], c["u_as1_V"], lw=1.0, label=f"{label} $u_{{as1}}$ (right)")
        l2, = ax.plot(c["t_s"], c["u_as2_V"], lw=1.0, label=f"{label} $u_{{as2}}$ (left)")
        ax.plot(c["t_s"], c["u_a1_V"], "--", lw=0.6, color=l1.get_color(), alpha=0.6)
        ax.plot(c["t_s"], c["u_a2_V"], "--", lw=0.6, color=l2.get_color(), alpha=0.6)
    ax.axhline(u_max, color="r", lw=0.6, ls=":")
    ax.axhline(-u_max, color="r", lw=0.6, ls=":")
    ax.set_ylim(-1.6 * u_max, 1.6 * u_max)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("u (V)")
    ax.set_title("Control signals (dashed: commanded $u_a$, solid: applied $u_{as}$)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)


def panel_theta(ax, runs):
    for label, c in runs:
        for i in range(1, 5):
            ax.plot(c["t_s"], c[f"theta_hat{i}"], lw=1.0, label=f"{label} $\\hat\\theta_{i}$")
    ax.set_xlabel("t (s)")
    ax.set_ylabel(r"$\hat\theta$")
    ax.set_title("Estimated bound parameters")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+", help="wmr-sim output directories")
    ap.add_argument("--labels", nargs="*", help="one label per run (default: directory names)")
    ap.add_argument("--out", help="output directory (default: the first run directory)")
    ap.add_argument("--u-max", type=float, default=24.0, help="driver limit in V for the controls panel (default 24)")
    args = ap.parse_args(argv)
    labels = args.labels or [os.path.basename(os.path.normpath(r)) for r in args.runs]
    if len(labels) != len(args.runs):
        ap.error("need one label per run")
    runs = [(label, read_log(r)) for label, r in zip(labels, args.runs)]
    out = args.out or args.runs[0]
    os.makedirs(out, exist_ok=True)

    if not (args.u_max > 0 and args.u_max < 1e6):
        ap.error("--u-max: a voltage in (0, 1e6)")
    panels = [("xy", panel_xy), ("errors", panel_errors),
              ("controls", lambda ax, r: panel_controls(ax, r, args.u_max)), ("theta_hat", panel_theta),
              ("track_errors", panel_track_errors), ("velocities", panel_velocities)]
    for name, fn in panels:
        fig, ax = plt.subplots(figsize=(7, 5))
        fn(ax, runs)
        fig.tight_layout()
        fig.savefig(os.path.join(out, f"{name}.png"), dpi=110)
        plt.close(fig)
    fig, axes = plt.subplots(2, 3, figsize=(19, 9))
    for ax, (_, fn) in zip(axes.flat, panels):
        fn(ax, runs)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "overview.png"), dpi=100)
    plt.close(fig)
    print(f"plots written to {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
