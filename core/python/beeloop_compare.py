#!/usr/bin/env python3
"""Several beeloop runs side by side, after the paper's Fig. 10 (a hardware-
sensor run beside a sensor-model run): X' and Z' over time, true (solid) and
flow-estimated (dashed), one colour per run; the X-Z trajectories; and a table
of the Section IV metrics with each run's difference from the first.

Usage: beeloop_compare.py OUT.png RUN_DIR LABEL [RUN_DIR LABEL ...]

`beeloop compare` runs it after checking the folders and their columns.
Writes OUT.png atomically (temp file + rename).
"""
import os
import sys

# The shared module lies beside this script (source, build and install trees);
# named explicitly so that python3 -P or PYTHONSAFEPATH still finds it.
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from beeloop_script import BadInput, pyplot, read_csv_rows, read_json  # noqa: E402

plt = pyplot()
from matplotlib.lines import Line2D  # noqa: E402

from beeloop_columns import Column as C  # noqa: E402  (generated: beeloop columns --python)
from beeloop_metrics import Metric as M  # noqa: E402  (generated: beeloop metrics --python)

COLUMNS = [C.t_s, C.X_m, C.Z_m, C.Xdot_mps, C.Zdot_mps, C.est_Xdot_mps, C.est_Zdot_mps]
# (metrics.json key, table heading); the heading's V is the metrics axis.
METRICS = [
    (M.max_abs_velocity_mps, "max |V'|\ntrue (m/s)"),
    (M.max_abs_velocity_estimate_mps, "max |V'|\nest. (m/s)"),
    (M.convergence_time_s, "conv.\ntrue (s)"),
    (M.convergence_time_estimate_s, "conv.\nest. (s)"),
]



def read_run(run_dir):
    path = os.path.join(run_dir, "timeseries.csv")
    rows = read_csv_rows(path, "the run's time series")
    if not rows:
        raise BadInput(f"{path}: no samples (expected a header and at least one row)")
    missing = [k for k in COLUMNS if k not in rows[0]]
    if missing:
        raise BadInput(f"{path}: expected the columns {', '.join(missing)}")
    try:
        series = {k: [float(r[k]) for r in rows] for k in COLUMNS}
    except (TypeError, ValueError) as e:
        raise BadInput(f"{path}: expected numbers: {e}") from None
    mpath = os.path.join(run_dir, "metrics.json")
    metrics = read_json(mpath, "the run's metrics")
    if not isinstance(metrics, dict):
        raise BadInput(f"{mpath}: expected a JSON object")
    return series, metrics


def value_text(v, is_time):
    if v is None:
        return "never" if is_time else "n/a"
    return f"{v:.3f}"


def difference_text(v, first, row):
    if row == 0:
        return "-"
    if v is None or first is None:
        return "n/a"
    return f"{v - first:+.3f}"


def main(out, runs):
    try:
        data = [(label, *read_run(run_dir)) for run_dir, label in runs]
    except BadInput as e:
        print(f"beeloop compare: {e}", file=sys.stderr)
        return 2
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]

    fig = plt.figure(figsize=(13, 8.5), dpi=100)
    grid = fig.add_gridspec(3, 2, width_ratios=[1.7, 1],
                            height_ratios=[1, 1, 0.25 + 0.12 * len(runs)])
    ax_x = fig.add_subplot(grid[0, 0])
    ax_z = fig.add_subplot(grid[1, 0], sharex=ax_x)
    ax_tr = fig.add_subplot(grid[0:2, 1])
    ax_table = fig.add_subplot(grid[2, :])

    for i, (label, s, _) in enumerate(data):
        c = colours[i % len(colours)]
        # The estimates are noisy: thin and under the true curves, which stay readable.
        for ax, v, v_est in ((ax_x, C.Xdot_mps, C.est_Xdot_mps), (ax_z, C.Zdot_mps, C.est_Zdot_mps)):
            ax.plot(s[C.t_s], s[v_est], color=c, lw=0.7, ls="--", alpha=0.7, zorder=2)
            ax.plot(s[C.t_s], s[v], color=c, lw=1.6, zorder=3)
        ax_tr.plot(s[C.X_m], s[C.Z_m], color=c, lw=1.2, label=label)
        ax_tr.plot(s[C.X_m][0], s[C.Z_m][0], "o", color=c, ms=4)

    runs_legend = [Line2D([], [], color=colours[i % len(colours)], lw=1.5, label=label)
                   for i, (label, _, _) in enumerate(data)]
    style_legend = [Line2D([], [], color="grey", lw=1.6, label="true"),
                    Line2D([], [], color="grey", lw=0.7, ls="--", label="flow estimate")]
    ax_x.legend(handles=runs_legend + style_legend, loc="upper right", fontsize=8)
    ax_x.set_ylabel("X' (m/s)")
    ax_x.set_title("X' (along the wind): true solid, estimate dashed", fontsize=10)
    ax_x.grid(alpha=0.3)
    ax_z.set_ylabel("Z' (m/s)")
    ax_z.set_xlabel("time (s)")
    ax_z.set_title("Z'", fontsize=10)
    ax_z.grid(alpha=0.3)
    ax_tr.set_xlabel("X (m)")
    ax_tr.set_ylabel("Z (m)")
    ax_tr.set_title("Trajectory (true; dot: start)", fontsize=10)
    ax_tr.grid(alpha=0.3)
    ax_tr.set_aspect("equal", adjustable="datalim")

    axis = "Z" if data[0][2].get("metrics_axis") == "z" else "X"
    headings = ["run", "status"]
    headings += [h.replace("V", axis) for _, h in METRICS]
    headings += ["d " + h.replace("V", axis) for _, h in METRICS]
    first = data[0][2]
    cells = []
    for row, (label, _, m) in enumerate(data):
        line = [label, m.get(M.status, "?")]
        line += [value_text(m.get(k), "time" in k) for k, _ in METRICS]
        line += [difference_text(m.get(k), first.get(k), row) for k, _ in METRICS]
        cells.append(line)
    ax_table.axis("off")
    table = ax_table.table(cellText=cells, colLabels=headings, loc="center", cellLoc="center")
    table.auto_set_font_size(False)
    table.set_fontsize(8)
    table.scale(1, 1.3)
    for (r, c), cell in table.get_celld().items():
        if r == 0:
            cell.set_height(cell.get_height() * 1.9)  # two-line headings
        elif c == 0:
            cell.get_text().set_color(colours[(r - 1) % len(colours)])
    table.auto_set_column_width(list(range(len(headings))))
    ax_table.set_title("Metrics (Section IV); d: difference from the first run", fontsize=10)

    fig.suptitle("beeloop compare: " + " vs ".join(label for label, _, _ in data), fontsize=11)
    fig.tight_layout()
    tmp = out + f".tmp.{os.getpid()}"
    try:
        fig.savefig(tmp, format="png")
        os.replace(tmp, out)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
    return 0


if __name__ == "__main__":
    args = sys.argv[1:]
    if len(args) < 3 or len(args) % 2 != 1:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    sys.exit(main(args[0], list(zip(args[1::2], args[2::2]))))
