#!/usr/bin/env python3
"""Fig. 10-style picture of one beeloop run: trajectory in the X-Z plane, and
X', Z' over time, true against flow-estimated. A run of a 6-DOF plant (its
series has the quaternion columns) gets the 3-D figure instead: the top and
side views of the trajectory, the attitude, and the four commands.
Usage: beeloop_plot.py RUN_DIR

Writes RUN_DIR/plot.png atomically (temp file + rename).
"""
import json
import os
import sys

# The shared module lies beside this script (source, build and install trees);
# named explicitly so that python3 -P or PYTHONSAFEPATH still finds it.
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from beeloop_script import BadInput, pyplot, read_csv_rows  # noqa: E402

plt = pyplot()

from beeloop_columns import Column as C  # noqa: E402  (generated: beeloop columns --python)
from beeloop_metrics import Metric as M  # noqa: E402  (generated: beeloop metrics --python)


COLUMNS = [C.t_s, C.X_m, C.Z_m, C.Xdot_mps, C.Zdot_mps, C.est_X_m, C.est_Z_m, C.est_Xdot_mps,
           C.est_Zdot_mps, C.wind_X_mps]
# Written by 6-DOF plants only (beeloop_columns.SIX_DOF_NAMES).
SIX_DOF_COLUMNS = [C.Y_m, C.Ydot_mps, C.roll_rad, C.pitch_rad, C.yaw_rad, C.cmd_thrust_N,
                   C.cmd_torque_x_Nm, C.cmd_torque_y_Nm, C.cmd_torque_Nm, C.wind_Y_mps]



def read_series(run_dir):
    """The time series' columns as floats; BadInput naming the file otherwise."""
    if not os.path.isdir(run_dir):
        raise BadInput(f"{run_dir}: expected a run folder, found "
                       f"{'a file' if os.path.exists(run_dir) else 'nothing'}")
    path = os.path.join(run_dir, "timeseries.csv")
    if not os.path.isfile(path):
        partial = os.path.join(run_dir, "timeseries.partial.csv")
        hint = (" (the run has not finished: timeseries.partial.csv holds the rows so far)"
                if os.path.isfile(partial) else " (is this a run folder?)")
        raise BadInput(f"{path}: no such file; expected the run's time series{hint}")
    rows = read_csv_rows(path, "the run's time series")
    if not rows:
        raise BadInput(f"{path}: no samples (expected a header and at least one row)")
    wanted = COLUMNS + (SIX_DOF_COLUMNS if C.q_w in rows[0] else [])
    missing = [k for k in wanted if k not in rows[0]]
    if missing:
        raise BadInput(f"{path}: expected the columns {', '.join(missing)}, found "
                       f"{', '.join(k for k in rows[0] if k is not None)}")
    col = {}
    for k in wanted:
        values = []
        for line, r in enumerate(rows, start=2):
            try:
                values.append(float(r[k]))
            except (TypeError, ValueError):
                shown = r[k] if r[k] is None or len(r[k]) <= 40 else r[k][:40] + "..."
                raise BadInput(f"{path}:{line}: {k}: expected a number, found {shown!r}") from None
        col[k] = values
    return col


FLOW_U = "flow_x_px_per_s"
FLOW_V = "flow_y_px_per_s"
RATE_SUFFIX = "flow_rate_{}_radps"


def sensor_columns(run_dir):
    """The flow of every sensor and every fitted body rate the time series holds,
    as {name: {column: values}}: "" is the first sensor (flow_x_px_per_s), NAME a
    further one of `sensors:` (NAME_flow_x_px_per_s); rates are the columns
    [NAME_]flow_rate_{x,y,z}_radps. With the body's true rate about z_b
    (psidot_radps). Empty when the run had one sensor and no fitted rates:
    nothing to add to plot.png."""
    path = os.path.join(run_dir, "timeseries.csv")
    rows = read_csv_rows(path, "the run's time series")
    header = [k for k in rows[0] if k is not None] if rows else []
    names = [""] + [k[:-len("_" + FLOW_U)] for k in header
                    if k.endswith("_" + FLOW_U) and not k.startswith("flow")]
    rates = [k for k in header if any(k.endswith(RATE_SUFFIX.format(a)) for a in "xyz")]
    if len(names) == 1 and not rates:
        return {}, []
    out = {}
    for name in names:
        prefix = name + "_" if name else ""
        wanted = [prefix + FLOW_U, prefix + FLOW_V] + [
            k for k in rates if k.startswith(prefix + "flow_rate") or
            (not name and k.startswith("flow_rate"))]
        out[name] = {k: [float(r[k]) for r in rows] for k in wanted if k in header}
    return out, [float(r[C.psidot_radps]) for r in rows]


def figure_sensors(col, sensors, psidot):
    """Each sensor's flow against time, and each fitted body rate against the
    body's true rate about z_b (the planar psi'; the 6-DOF body's rate about
    z_b, which a sensor's own axes see as its z_s only at the default mount)."""
    t = col[C.t_s]
    rows = len(sensors) + (1 if any(len(v) > 2 for v in sensors.values()) else 0)
    fig, axes = plt.subplots(rows, 1, figsize=(11, 2.4 * rows + 0.6), dpi=100, sharex=True,
                             squeeze=False)
    axes = [a[0] for a in axes]
    for ax, (name, columns) in zip(axes, sensors.items()):
        prefix = name + "_" if name else ""
        ax.plot(t, columns[prefix + FLOW_U], color="tab:red", lw=0.9, label="u")
        ax.plot(t, columns[prefix + FLOW_V], color="tab:blue", lw=0.9, label="v")
        ax.set_ylabel("flow (px/s)")
        ax.set_title(f"sensor {name}" if name else "first sensor", fontsize=10)
        ax.legend(loc="upper right", fontsize=8)
        ax.grid(alpha=0.3)
    if rows > len(sensors):
        ax = axes[-1]
        ax.plot(t, psidot, color="black", lw=1.2, label="true psi' (about z_b)")
        for name, columns in sensors.items():
            for k, values in columns.items():
                if "flow_rate_" in k and "sigma" not in k:
                    ax.plot(t, values, lw=0.8, alpha=0.8, label=k)
        ax.set_ylabel("rate (rad/s)")
        ax.set_title("body rates fitted to the flow field (sensor axes)", fontsize=10)
        ax.legend(loc="upper right", fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time (s)")
    return fig


def save_atomically(fig, out):
    tmp = out + f".tmp.{os.getpid()}.png"
    fig.savefig(tmp)
    os.replace(tmp, out)


def read_metrics(run_dir):
    """metrics.json, or {} (with a note) when it is missing or damaged: the
    plot is still worth drawing without the figures."""
    mpath = os.path.join(run_dir, "metrics.json")
    if not os.path.exists(mpath):
        return {}
    try:
        with open(mpath) as f:
            metrics = json.load(f)
        if isinstance(metrics, dict):
            return metrics
        print(f"{mpath}: expected a JSON object; drawing without the metrics", file=sys.stderr)
    except (OSError, UnicodeDecodeError, ValueError) as e:
        print(f"{mpath}: {e}; drawing without the metrics", file=sys.stderr)
    return {}


def main(run_dir):
    try:
        col = read_series(run_dir)
    except BadInput as e:
        print(f"beeloop plot: {e}", file=sys.stderr)
        return 2
    metrics = read_metrics(run_dir)
    if C.Y_m in col:
        fig = figure_six_dof(col, metrics, read_estimate(run_dir))
    else:
        fig = figure_planar(col, metrics)
    fig.suptitle(os.path.basename(os.path.abspath(run_dir)))
    fig.tight_layout()
    save_atomically(fig, os.path.join(run_dir, "plot.png"))
    # Several sensors, or body rates fitted to the flow: plot_sensors.png.
    sensors, psidot = sensor_columns(run_dir)
    if sensors:
        fig = figure_sensors(col, sensors, psidot)
        fig.suptitle(os.path.basename(os.path.abspath(run_dir)) + ": every sensor")
        fig.tight_layout()
        save_atomically(fig, os.path.join(run_dir, "plot_sensors.png"))
    return 0


def metric_lines(metrics):
    def fmt(v, unit):
        if v is None:
            return "never"
        return f"{v:.3f} {unit}" if isinstance(v, (int, float)) else f"{v} {unit}"

    axis = "Z" if metrics.get(M.metrics_axis) == "z" else "X"
    lines = [
        f"status: {metrics.get(M.status, '?')}",
        f"max |{axis}'| true: {fmt(metrics.get(M.max_abs_velocity_mps), 'm/s')}",
        f"max |{axis}'| estimated: {fmt(metrics.get(M.max_abs_velocity_estimate_mps), 'm/s')}",
        f"convergence true: {fmt(metrics.get(M.convergence_time_s), 's')}",
        f"convergence estimated: {fmt(metrics.get(M.convergence_time_estimate_s), 's')}",
    ]
    if M.max_horizontal_speed_mps in metrics:  # a 6-DOF run
        lines += [
            f"max horizontal speed: {fmt(metrics.get(M.max_horizontal_speed_mps), 'm/s')}",
            f"  along the gust: {fmt(metrics.get(M.max_abs_velocity_along_gust_mps), 'm/s')}",
            f"  across it: {fmt(metrics.get(M.max_abs_velocity_across_gust_mps), 'm/s')}",
            f"horizontal convergence: {fmt(metrics.get(M.convergence_time_horizontal_s), 's')}",
        ]
    return lines


# A controller flying on an estimate of its own (rigid_hover, estimator: flow).
ESTIMATE_COLUMNS = {axis: (f"controller_est_{axis}_m", f"controller_est_{axis}dot_mps")
                    for axis in "XYZ"}


def read_estimate(run_dir):
    """The controller's own world estimate of position and velocity, by
    column, or {} when the run has none."""
    rows = read_csv_rows(os.path.join(run_dir, "timeseries.csv"), "the run's time series")
    names = [c for pair in ESTIMATE_COLUMNS.values() for c in pair]
    if not rows or any(c not in rows[0] for c in names):
        return {}
    return {c: [float(r[c]) for r in rows] for c in names}


def figure_six_dof(col, metrics, estimate=None):
    """Top view, side view, attitude and commands of a 6-DOF run; with the
    controller's own estimate (`estimate`), it beside the truth, dashed."""
    estimate = estimate or {}
    t = col[C.t_s]
    fig = plt.figure(figsize=(12, 8), dpi=100)
    grid = fig.add_gridspec(3, 2)
    ax_top = fig.add_subplot(grid[0, 0])
    ax_side = fig.add_subplot(grid[0, 1])
    ax_v = fig.add_subplot(grid[1, 0])
    ax_att = fig.add_subplot(grid[1, 1], sharex=ax_v)
    ax_f = fig.add_subplot(grid[2, 0], sharex=ax_v)
    ax_tau = fig.add_subplot(grid[2, 1], sharex=ax_v)
    ax_top.plot(col[C.X_m], col[C.Y_m], color="tab:red", lw=1.2)
    ax_top.plot(col[C.X_m][0], col[C.Y_m][0], "o", color="tab:green", label="start")
    if estimate:
        ax_top.plot(estimate[ESTIMATE_COLUMNS["X"][0]], estimate[ESTIMATE_COLUMNS["Y"][0]],
                    color="black", lw=0.8, ls="--", label="estimate")
    ax_top.set_xlabel("X (m)")
    ax_top.set_ylabel("Y (m)")
    ax_top.set_title("Top view", fontsize=10)
    ax_top.set_aspect("equal", adjustable="datalim")
    ax_top.legend(fontsize=8)
    ax_side.plot(col[C.X_m], col[C.Z_m], color="tab:red", lw=1.2, label="X-Z")
    ax_side.plot(col[C.Y_m], col[C.Z_m], color="tab:blue", lw=1.0, label="Y-Z")
    ax_side.set_xlabel("X or Y (m)")
    ax_side.set_ylabel("Z (m)")
    ax_side.set_title("Side views", fontsize=10)
    ax_side.set_aspect("equal", adjustable="datalim")
    ax_side.legend(fontsize=8)
    ax_v.plot(t, col[C.Xdot_mps], color="tab:red", lw=1.1, label="X'")
    ax_v.plot(t, col[C.Ydot_mps], color="tab:blue", lw=1.1, label="Y'")
    ax_v.plot(t, col[C.Zdot_mps], color="tab:green", lw=1.1, label="Z'")
    for axis, colour in (("X", "tab:red"), ("Y", "tab:blue"), ("Z", "tab:green")):
        if estimate:
            ax_v.plot(t, estimate[ESTIMATE_COLUMNS[axis][1]], color=colour, lw=0.8, ls="--",
                      label=f"{axis}' estimate")
    ax_v.plot(t, col[C.wind_X_mps], color="tab:red", lw=0.7, alpha=0.4, ls=":", label="wind X")
    ax_v.plot(t, col[C.wind_Y_mps], color="tab:blue", lw=0.7, alpha=0.4, ls=":", label="wind Y")
    ax_v.set_ylabel("velocity (m/s)")
    ax_v.legend(loc="upper right", fontsize=7, ncol=2)
    for k, c, name in ((C.roll_rad, "tab:purple", "roll (x_b)"),
                       (C.pitch_rad, "tab:orange", "pitch (y_b)"),
                       (C.yaw_rad, "tab:cyan", "yaw (z_b, psi)")):
        ax_att.plot(t, col[k], color=c, lw=1.0, label=name)
    ax_att.set_ylabel("attitude from hover (rad)")
    ax_att.legend(loc="upper right", fontsize=7)
    ax_f.plot(t, [1e3 * f for f in col[C.cmd_thrust_N]], color="black", lw=1.0)
    ax_f.set_ylabel("thrust (mN)")
    ax_f.set_xlabel("time (s)")
    for k, c, name in ((C.cmd_torque_x_Nm, "tab:purple", "tau x_b"),
                       (C.cmd_torque_y_Nm, "tab:orange", "tau y_b"),
                       (C.cmd_torque_Nm, "tab:cyan", "tau z_b")):
        ax_tau.plot(t, [1e6 * v for v in col[k]], color=c, lw=0.9, label=name)
    ax_tau.set_ylabel("torque (uN m)")
    ax_tau.set_xlabel("time (s)")
    ax_tau.legend(loc="upper right", fontsize=7)
    for ax in (ax_top, ax_side, ax_v, ax_att, ax_f, ax_tau):
        ax.grid(alpha=0.3)
    ax_top.text(0.02, 0.02, "\n".join(metric_lines(metrics)), transform=ax_top.transAxes,
                fontsize=7, family="monospace", va="bottom")
    return fig


def figure_planar(col, metrics):
    """The paper's Fig. 10 layout."""
    t = col[C.t_s]
    fig = plt.figure(figsize=(11, 6.5), dpi=100)
    grid = fig.add_gridspec(2, 2, width_ratios=[1.6, 1])
    ax_x = fig.add_subplot(grid[0, 0])
    ax_z = fig.add_subplot(grid[1, 0], sharex=ax_x)
    ax_tr = fig.add_subplot(grid[0, 1])
    ax_txt = fig.add_subplot(grid[1, 1])

    ax_x.plot(t, col[C.Xdot_mps], color="tab:red", lw=1.2, label="X' true")
    ax_x.plot(t, col[C.est_Xdot_mps], color="black", lw=0.9, ls="--", label="X' flow estimate")
    ax_x.plot(t, col[C.wind_X_mps], color="tab:blue", lw=0.8, alpha=0.6, label="wind X")
    ax_x.set_ylabel("X' (m/s)")
    ax_x.legend(loc="upper right", fontsize=8)
    ax_x.grid(alpha=0.3)
    ax_z.plot(t, col[C.Zdot_mps], color="tab:red", lw=1.2, label="Z' true")
    ax_z.plot(t, col[C.est_Zdot_mps], color="black", lw=0.9, ls="--", label="Z' flow estimate")
    ax_z.set_ylabel("Z' (m/s)")
    ax_z.set_xlabel("time (s)")
    ax_z.legend(loc="upper right", fontsize=8)
    ax_z.grid(alpha=0.3)

    ax_tr.plot(col[C.X_m], col[C.Z_m], color="tab:red", lw=1.2, label="true")
    ax_tr.plot(col[C.est_X_m], col[C.est_Z_m], color="black", lw=0.9, ls="--", label="estimate")
    ax_tr.plot(col[C.X_m][0], col[C.Z_m][0], "o", color="tab:green", label="start")
    ax_tr.set_xlabel("X (m)")
    ax_tr.set_ylabel("Z (m)")
    ax_tr.set_title("Trajectory", fontsize=10)
    ax_tr.legend(fontsize=8)
    ax_tr.grid(alpha=0.3)
    ax_tr.set_aspect("equal", adjustable="datalim")

    ax_txt.axis("off")
    ax_txt.text(0.0, 0.95, "\n".join(metric_lines(metrics)), va="top", family="monospace",
                fontsize=9)
    return fig


if __name__ == "__main__":
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    sys.exit(main(sys.argv[1]))
