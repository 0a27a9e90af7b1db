#!/usr/bin/env python3
"""Performance against cost for a beeloop sweep (docs/cost-models.md).

Usage: beeloop_pareto_plot.py SUMMARY_CSV PARETO_CSV OUT_PNG

Two panels: the maximum |X'| of every completed point against the design's
total power, and against its total mass; the points of the Pareto front
(pareto.csv: no other point is as good or better on max |X'|, convergence
time, power and mass, and better on one) are marked and labelled with their
point id. A cost that spans more than a decade is drawn on a log axis.
Colour: the flow algorithm, when the sweep varies it. Writes
OUT_PNG atomically (temp file + rename).
"""
import math
import os
import sys

# The shared module lies beside this script (source, build and install trees);
# named explicitly so that python3 -P or PYTHONSAFEPATH still finds it.
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from beeloop_script import BadInput, number, pyplot, read_csv_rows  # noqa: E402
from beeloop_metrics import Metric as M  # noqa: E402  (generated: beeloop metrics --python)

plt = pyplot()

COLOURS = ["tab:blue", "tab:orange", "tab:green", "tab:purple", "tab:brown"]



def read(path):
    rows = read_csv_rows(path, "a sweep table (summary.csv, pareto.csv)")
    for key in ("point", M.status):
        if rows and key not in rows[0]:
            raise BadInput(f"{path}: expected a '{key}' column (a sweep table)")
    return rows


def main(argv):
    if len(argv) != 4:
        sys.stderr.write(__doc__)
        return 2
    try:
        rows = [r for r in read(argv[1]) if r[M.status] == "completed"]
        front = {r["point"] for r in read(argv[2])}
    except BadInput as e:
        sys.stderr.write(f"beeloop_pareto_plot: {e}\n")
        return 2
    out = argv[3]
    if not rows:
        sys.stderr.write("beeloop_pareto_plot: no completed points to draw\n")
        return 1
    groups = sorted({r.get("flow.plugin", "") for r in rows})
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5), sharey=True)
    for ax, key, label in ((axes[0], "total_power_mW", "total power (mW)"),
                           (axes[1], "total_mass_mg", "total mass (mg)")):
        for g, group in enumerate(groups):
            pts = [r for r in rows if r.get("flow.plugin", "") == group]
            ax.scatter([number(r[key]) for r in pts],
                       [number(r[M.max_abs_velocity_mps]) for r in pts],
                       s=18, color=COLOURS[g % len(COLOURS)], alpha=0.6,
                       label=group or "points")
        on = [r for r in rows if r["point"] in front]
        ax.scatter([number(r[key]) for r in on], [number(r[M.max_abs_velocity_mps]) for r in on],
                   s=70, facecolors="none", edgecolors="red", linewidths=1.5,
                   label="Pareto front (4 objectives)")
        for r in on:
            ax.annotate(r["point"], (number(r[key]), number(r[M.max_abs_velocity_mps])),
                        textcoords="offset points", xytext=(4, 4), fontsize=7, color="red")
        # A cost that spans more than a decade (LK's power against II's) on a
        # log axis, or the cheap designs, where the front is, share one pixel.
        values = [v for v in (number(r[key]) for r in rows) if v > 0 and math.isfinite(v)]
        if values and max(values) > 10 * min(values):
            ax.set_xscale("log")
            label = label.replace(")", ", log scale)")
        ax.set_xlabel(label)
        ax.grid(alpha=0.3, which="both")
    axes[0].set_ylabel("max |X'| (m/s)")
    axes[0].legend(fontsize=8)
    fig.suptitle(f"Performance against cost: {len(rows)} completed points, "
                 f"{len(front)} on the front")
    fig.tight_layout()
    tmp = f"{out}.tmp.{os.getpid()}.png"
    fig.savefig(tmp, dpi=110)
    os.replace(tmp, out)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
