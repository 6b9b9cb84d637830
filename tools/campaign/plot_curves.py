#!/usr/bin/python3
"""The verdict's curves from wmr-campaign summary.json files: success rate against T_f and against the
tolerance, one line per (summary, controller), Wilson 95 % bands.

usage: plot_curves.py OUT_DIR [LABEL=]SUMMARY.json ...

Writes OUT_DIR/success_vs_tf.png (summary success_vs_tf) and OUT_DIR/success_vs_tol.png (success_vs_tol);
a curve with no points is left out. Exit 0 ok, 1 unreadable input, 2 usage.
"""
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def load(spec):
    label, _, path = spec.rpartition("=")
    with open(path) as f:
        return (label or os.path.basename(os.path.dirname(os.path.abspath(path))) or path), json.load(f)


def draw(items, key, xkey, xlabel, title, path, logx=False):
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    drawn = 0
    for label, s in items:
        for name, c in s["controllers"].items():
            pts = c.get(key) or []
            if not pts:
                continue
            xs = [p[xkey] for p in pts]
            ys = [100 * p["success_rate"] for p in pts]
            lo = [100 * p["success_rate_ci95"][0] for p in pts]
            hi = [100 * p["success_rate_ci95"][1] for p in pts]
            tag = name.upper() if len(items) == 1 else f"{name.upper()}, {label}"
            line, = ax.plot(xs, ys, marker="o", label=tag)
            ax.fill_between(xs, lo, hi, color=line.get_color(), alpha=0.15)
            drawn += 1
    if logx:
        ax.set_xscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("success rate (%)")
    ax.set_ylim(-2, 102)
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    if drawn:
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        print(f"plot_curves.py: wrote {path}")
    plt.close(fig)
    return drawn


def main():
    if len(sys.argv) < 3:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    out = sys.argv[1]
    try:
        items = [load(a) for a in sys.argv[2:]]
    except (OSError, ValueError) as e:
        print(f"plot_curves.py: {e}", file=sys.stderr)
        sys.exit(1)
    os.makedirs(out, exist_ok=True)
    v = items[0][1].get("verdict", {})
    draw(items, "success_vs_tf", "tf_s", "T_f (s): the verdict's window ends here",
         f"success vs T_f (window {v.get('window_s', '?')} s, tol {v.get('tol_m', '?')} m)",
         os.path.join(out, "success_vs_tf.png"))
    draw(items, "success_vs_tol", "tol_m", "tolerance on max |e| over the window (m)",
         f"success vs tolerance (T_f {items[0][1].get('tf_s')} s, window {v.get('window_s', '?')} s)",
         os.path.join(out, "success_vs_tol.png"), logx=True)


if __name__ == "__main__":
    main()
