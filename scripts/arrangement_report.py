#!/usr/bin/env python3
"""The arrangement sweep's figures (docs/sweep.md, "Sensor arrangement").

Reads a finished `beeloop sweep configs/sweeps/arrangement.yaml` folder and
adds, per point, what the sweep's summary leaves out for a 6-DOF run: the
peak horizontal speed and its convergence time (metrics.json), and how far
rigid_hover's flow-based estimate strayed from the truth (the RMS over the
run of the world velocity error, from timeseries.csv). Writes

  OUT/arrangement_summary.csv   summary.csv's columns and those three
  OUT/arrangement.png           boxes per arrangement, one panel per resolution
  OUT/arrangement_medians.md    the medians per arrangement and resolution

Usage: scripts/arrangement_report.py SWEEP_DIR OUT_DIR
"""
import csv
import io
import json
import math
import os
import statistics
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "core",
                                "python"))
from beeloop_script import pyplot, save_png, write_atomically  # noqa: E402


def velocity_error_rms(timeseries):
    with open(timeseries, newline="") as f:
        rows = list(csv.DictReader(f))
    total, n = 0.0, 0
    for r in rows:
        for axis in "XYZ":
            e = float(r[f"controller_est_{axis}dot_mps"]) - float(r[f"{axis}dot_mps"])
            total += e * e
            n += 1
    return math.sqrt(total / n) if n else math.nan


def number(text):
    try:
        return float(text)
    except (TypeError, ValueError):
        return math.nan


def median(values):
    """The median of the finite values; NaN when there are none."""
    v = [x for x in values if math.isfinite(x)]
    return statistics.median(v) if v else math.nan


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    sweep, out = sys.argv[1], sys.argv[2]
    summary = os.path.join(sweep, "summary.csv")
    if not os.path.isfile(summary):
        sys.exit(f"{summary}: no such file (run the sweep first)")
    with open(summary, newline="") as f:
        rows = list(csv.DictReader(f))
    extra = ["max_horizontal_speed_mps", "convergence_time_horizontal_s", "velocity_error_rms_mps"]
    for r in rows:
        folder = os.path.join(sweep, "points", r["point"])
        if r["status"] != "completed":
            for k in extra:
                r[k] = "nan"
            continue
        with open(os.path.join(folder, "metrics.json")) as f:
            m = json.load(f)
        r["max_horizontal_speed_mps"] = repr(m["max_horizontal_speed_mps"])
        c = m["convergence_time_horizontal_s"]
        r["convergence_time_horizontal_s"] = "nan" if c is None else repr(c)
        r["velocity_error_rms_mps"] = repr(velocity_error_rms(os.path.join(folder, "timeseries.csv")))
    os.makedirs(out, exist_ok=True)
    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=list(rows[0].keys()), lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    write_atomically(os.path.join(out, "arrangement_summary.csv"), text.getvalue())

    arrangements = list(dict.fromkeys(r["arrangement"] for r in rows))
    resolutions = list(dict.fromkeys(r["resolution"] for r in rows))
    metrics = [
        ("max_horizontal_speed_mps", "peak horizontal speed (m/s)"),
        ("convergence_time_horizontal_s", "horizontal convergence (s)"),
        ("velocity_error_rms_mps", "estimate's velocity error, RMS (m/s)"),
    ]
    plt = pyplot()
    fig, axes = plt.subplots(len(metrics), len(resolutions), figsize=(5 * len(resolutions), 9),
                             sharey="row", squeeze=False)
    for j, res in enumerate(resolutions):
        for i, (key, label) in enumerate(metrics):
            ax = axes[i][j]
            data = [[number(r[key]) for r in rows if r["arrangement"] == a and r["resolution"] == res]
                    for a in arrangements]
            ax.boxplot([[x for x in d if math.isfinite(x)] or [math.nan] for d in data],
                       labels=arrangements)
            ax.grid(axis="y", alpha=0.3)
            if j == 0:
                ax.set_ylabel(label)
            if i == 0:
                ax.set_title(f"{res} px")
            if i == len(metrics) - 1:
                ax.set_xlabel("sensors @ depression below the horizon (deg)")
    fig.suptitle("Sensor arrangement (configs/sweeps/arrangement.yaml): the 6-DOF hover on the "
                 "flow, 3-D gust and turbulence, 3 seeds a box")
    fig.tight_layout()
    save_png(fig, os.path.join(out, "arrangement.png"))

    lines = ["| arrangement | px | peak horizontal speed (m/s) | convergence (s) | velocity error RMS (m/s) | total mass (mg) | total power (mW) |",
             "|---|---|---|---|---|---|---|"]
    for a in arrangements:
        for res in resolutions:
            sel = [r for r in rows if r["arrangement"] == a and r["resolution"] == res]
            lines.append("| {} | {} | {:.3f} | {:.2f} | {:.4f} | {:.1f} | {:.2f} |".format(
                a, res, median(number(r["max_horizontal_speed_mps"]) for r in sel),
                median(number(r["convergence_time_horizontal_s"]) for r in sel),
                median(number(r["velocity_error_rms_mps"]) for r in sel),
                median(number(r["total_mass_mg"]) for r in sel),
                median(number(r["total_power_mW"]) for r in sel)))
    write_atomically(os.path.join(out, "arrangement_medians.md"), "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
