#!/usr/bin/env python3
"""Fig. 10-style picture of one beeloop run: trajectory in the X-Z plane, and
X', Z' over time, true against flow-estimated. Usage: beeloop_plot.py RUN_DIR

Writes RUN_DIR/plot.png atomically (temp file + rename).
"""
import csv
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main(run_dir):
    path = os.path.join(run_dir, "timeseries.csv")
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        rows = list(reader)
    if not rows:
        print(f"{path}: no samples", file=sys.stderr)
        return 1
    col = {k: [float(r[k]) for r in rows] for k in rows[0].keys()}
    metrics = {}
    mpath = os.path.join(run_dir, "metrics.json")
    if os.path.exists(mpath):
        with open(mpath) as f:
            metrics = json.load(f)

    t = col["t_s"]
    fig = plt.figure(figsize=(11, 6.5), dpi=100)
    grid = fig.add_gridspec(2, 2, width_ratios=[1.6, 1])
    ax_x = fig.add_subplot(grid[0, 0])
    ax_z = fig.add_subplot(grid[1, 0], sharex=ax_x)
    ax_tr = fig.add_subplot(grid[0, 1])
    ax_txt = fig.add_subplot(grid[1, 1])

    ax_x.plot(t, col["Xdot_mps"], color="tab:red", lw=1.2, label="X' true")
    ax_x.plot(t, col["est_Xdot_mps"], color="black", lw=0.9, ls="--", label="X' flow estimate")
    ax_x.plot(t, col["wind_X_mps"], color="tab:blue", lw=0.8, alpha=0.6, label="wind X")
    ax_x.set_ylabel("X' (m/s)")
    ax_x.legend(loc="upper right", fontsize=8)
    ax_x.grid(alpha=0.3)
    ax_z.plot(t, col["Zdot_mps"], color="tab:red", lw=1.2, label="Z' true")
    ax_z.plot(t, col["est_Zdot_mps"], color="black", lw=0.9, ls="--", label="Z' flow estimate")
    ax_z.set_ylabel("Z' (m/s)")
    ax_z.set_xlabel("time (s)")
    ax_z.legend(loc="upper right", fontsize=8)
    ax_z.grid(alpha=0.3)

    ax_tr.plot(col["X_m"], col["Z_m"], color="tab:red", lw=1.2, label="true")
    ax_tr.plot(col["est_X_m"], col["est_Z_m"], color="black", lw=0.9, ls="--", label="estimate")
    ax_tr.plot(col["X_m"][0], col["Z_m"][0], "o", color="tab:green", label="start")
    ax_tr.set_xlabel("X (m)")
    ax_tr.set_ylabel("Z (m)")
    ax_tr.set_title("Trajectory", fontsize=10)
    ax_tr.legend(fontsize=8)
    ax_tr.grid(alpha=0.3)
    ax_tr.set_aspect("equal", adjustable="datalim")

    ax_txt.axis("off")

    def fmt(v, unit):
        return "never" if v is None else f"{v:.3f} {unit}"

    axis = "Z" if metrics.get("metrics_axis") == "z" else "X"
    lines = [
        f"status: {metrics.get('status', '?')}",
        f"max |{axis}'| true: {fmt(metrics.get('max_abs_velocity_mps'), 'm/s')}",
        f"max |{axis}'| estimated: {fmt(metrics.get('max_abs_velocity_estimate_mps'), 'm/s')}",
        f"convergence true: {fmt(metrics.get('convergence_time_s'), 's')}",
        f"convergence estimated: {fmt(metrics.get('convergence_time_estimate_s'), 's')}",
    ]
    ax_txt.text(0.0, 0.95, "\n".join(lines), va="top", family="monospace", fontsize=9)
    fig.suptitle(os.path.basename(os.path.abspath(run_dir)))
    fig.tight_layout()
    out = os.path.join(run_dir, "plot.png")
    tmp = out + f".tmp.{os.getpid()}.png"
    fig.savefig(tmp)
    os.replace(tmp, out)
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    sys.exit(main(sys.argv[1]))
