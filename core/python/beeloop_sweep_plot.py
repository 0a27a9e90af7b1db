#!/usr/bin/env python3
"""Fig. 11-style summary of a beeloop sweep (paper Section IV).

Usage: beeloop_sweep_plot.py SUMMARY_CSV OUT_PNG [--panels A[,B]] [--bars X,Y,...]
           [--signal true|estimate] [--name NAME] [--estimator TEXT] [--limits-json PATH]

One panel per combination of the panel axes (rows: first axis, columns:
second). In each panel, the upper box plot (blue) is the convergence time of
X' and the lower one (green) the maximum |X'|; along the x axis, one box per
value of each bar axis, made of every point of the panel with that value (the
other bar axes vary inside the box). Points whose run did not complete (the bee
hit the ground), or that never converged, are left out of a box and counted in
the panel's title.

--signal picks the metrics: of the true velocity (the default; the paper's
Section IV text) or of the controller's flow-based estimate of it (its
Fig. 10 caption says Fig. 11's metrics are measured from the estimate). The title names the
sweep (--name, else the summary's folder), the signal and the estimator the
controller flies on (--estimator, else "its flow-based estimate").

Each y axis spans the boxes and their whiskers (1.5 IQR), not the extreme
points, so that one far point does not flatten every box; a point beyond the
axis is drawn as a mark at its edge, with the count and range beside it.
--limits-json writes each axis's limits and the points beyond them (for
tests). Writes OUT_PNG atomically (temp file + rename).
"""
import argparse
import json
import math
import os
import sys

# The shared module lies beside this script (source, build and install trees);
# named explicitly so that python3 -P or PYTHONSAFEPATH still finds it.
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from beeloop_script import BadInput, pyplot, read_csv_rows  # noqa: E402
from beeloop_metrics import Metric as M  # noqa: E402  (generated: beeloop metrics --python)

plt = pyplot()

LABELS = {
    "flow.plugin": "algorithm",
    "sensor.resolution_px": "resolution (px)",
    "sensor.fov_deg": "field of view (deg)",
    "run.loop_rate_hz": "loop rate (Hz)",
    "environment.wind": "wind",
    "environment.wind_peak_mps": "peak wind (m/s)",
    "environment.wind_rise_s": "gust rise (s)",
}
SHORT = {"lucas_kanade": "LK", "image_interpolation": "II", "lucas_kanade_opencv": "LK (cv)"}


def number(text):
    try:
        return float(text)
    except ValueError:
        return math.nan


def in_order(rows, key):
    """The values of `key` in grid order (the sweep file's order), each once."""
    return list(dict.fromkeys(r[key] for r in rows))


def percentile(sorted_values, q):
    """Linear-interpolation percentile (numpy's and matplotlib's default)."""
    n = len(sorted_values)
    pos = q * (n - 1)
    lo = math.floor(pos)
    hi = min(lo + 1, n - 1)
    return sorted_values[lo] + (sorted_values[hi] - sorted_values[lo]) * (pos - lo)


def whiskers(values):
    """(low, high) whisker ends of a box as matplotlib draws them: the most
    extreme points within 1.5 IQR of the quartiles."""
    v = sorted(values)
    q1, q3 = percentile(v, 0.25), percentile(v, 0.75)
    iqr = q3 - q1
    inside = [x for x in v if q1 - 1.5 * iqr <= x <= q3 + 1.5 * iqr]
    return min(inside), max(inside)


def axis_limits(groups):
    """The y range that holds every box and whisker of `groups` (lists of
    values), with 8 % of margin; from 0 when no value is negative."""
    ends = [whiskers(g) for g in groups if g]
    if not ends:
        return 0.0, 1.0
    lo, hi = min(e[0] for e in ends), max(e[1] for e in ends)
    span = hi - lo if hi > lo else max(abs(hi), 1e-9)
    bottom = lo - 0.08 * span
    if bottom < 0 <= min(min(g) for g in groups if g):
        bottom = 0.0
    return bottom, hi + 0.08 * span


def short_number(x):
    return f"{x:.3g}"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("summary")
    ap.add_argument("out")
    ap.add_argument("--panels", default="")
    ap.add_argument("--bars", default="")
    ap.add_argument("--signal", choices=("true", "estimate"), default="true")
    ap.add_argument("--name", default="")
    ap.add_argument("--estimator", default="its flow-based estimate")
    ap.add_argument("--limits-json", default="")
    a = ap.parse_args()
    if a.signal == "true":
        columns = (M.convergence_time_s, M.max_abs_velocity_mps)
        signal_text = "of the true velocity X'"
    else:
        columns = (M.convergence_time_estimate_s, M.max_abs_velocity_estimate_mps)
        signal_text = "of the flow-based estimate of X'"
    try:
        rows = read_csv_rows(a.summary, "a sweep's summary.csv")
    except BadInput as e:
        print(e, file=sys.stderr)
        return 2
    if not rows:
        print(f"{a.summary}: no points", file=sys.stderr)
        return 1
    panels = [p for p in a.panels.split(",") if p]
    bars = [b for b in a.bars.split(",") if b]
    for k in panels + bars:
        if k not in rows[0]:
            print(f"{a.summary}: no column '{k}' (expected an axis of the sweep)",
                  file=sys.stderr)
            return 2
    row_values = in_order(rows, panels[0]) if panels else [None]
    col_values = in_order(rows, panels[1]) if len(panels) > 1 else [None]

    fig = plt.figure(figsize=(max(6.0, 1.0 + 0.55 * sum(
        len({r[b] for r in rows}) for b in bars)) * len(col_values), 5.2 * len(row_values)),
        dpi=100)
    grid = fig.add_gridspec(2 * len(row_values), len(col_values), hspace=0.45, wspace=0.18)
    limits = []
    for i, rv in enumerate(row_values):
        for j, cv in enumerate(col_values):
            mine = [r for r in rows
                    if (rv is None or r[panels[0]] == rv) and (cv is None or r[panels[1]] == cv)]
            ran = [r for r in mine if r[M.status] not in ("not_run", "failed")]
            done = [r for r in ran if r[M.status] == "completed"]
            title_bits = []
            for k, v in ((panels[0] if panels else None, rv),
                         (panels[1] if len(panels) > 1 else None, cv)):
                if k is not None:
                    title_bits.append(f"{LABELS.get(k, k)} {SHORT.get(v, v)}")
            missing = len(mine) - len(ran)
            crashed = len(ran) - len(done)
            never = sum(1 for r in done if math.isnan(number(r[columns[0]])))
            notes = [f"{len(done)} of {len(mine)} points"]
            if crashed:
                notes.append(f"{crashed} hit the ground")
            if never:
                notes.append(f"{never} never converged")
            # The figures behind the two boxes (metrics.json; empty for older runs).
            cycling = sum(1 for r in done if r.get(M.settling) == "limit_cycle")
            saturated = sum(1 for r in done
                            if any(number(r.get(k) or "nan") > 0.1
                                   for k in (M.thrust_limit_fraction, M.torque_limit_fraction)))
            if cycling:
                notes.append(f"{cycling} limit-cycling")
            if saturated:
                notes.append(f"{saturated} at a limit in >10 % of ticks")
            if missing:
                notes.append(f"{missing} not run")
            ax_c = fig.add_subplot(grid[2 * i, j])
            ax_m = fig.add_subplot(grid[2 * i + 1, j], sharex=ax_c)
            panel_limits = {"title": ", ".join(title_bits)}
            for ax, column, colour, ylabel, key in (
                    (ax_c, columns[0], "#4f7fd0", "convergence time (s)", "convergence"),
                    (ax_m, columns[1], "#4caf50", "max |X'| (m/s)", "max_velocity")):
                data, labels, positions, group_edges = [], [], [], []
                x = 0
                for b in bars:
                    values = in_order(rows, b)
                    group_edges.append((x, x + len(values) - 1, LABELS.get(b, b)))
                    for v in values:
                        ys = [number(r[column]) for r in done if r[b] == v]
                        data.append([y for y in ys if not math.isnan(y)])
                        labels.append(SHORT.get(v, v))
                        positions.append(x)
                        x += 1
                    x += 1  # a gap between groups
                # An empty box (every point crashed) is drawn as nothing.
                shown = [(d, p) for d, p in zip(data, positions) if d]
                bottom, top = axis_limits([d for d, _ in shown])
                beyond = []
                if shown:
                    bp = ax.boxplot([d for d, _ in shown], positions=[p for _, p in shown],
                                    widths=0.6, patch_artist=True, showfliers=True)
                    for box in bp["boxes"]:
                        box.set_facecolor(colour)
                        box.set_alpha(0.75)
                    for med in bp["medians"]:
                        med.set_color("black")
                    ax.set_ylim(bottom, top)
                    # Points off the axis: a mark at the edge, their count and range.
                    edge = ax.get_xaxis_transform()
                    for d, p in shown:
                        for side, off, y in (("above", [v for v in d if v > top], 1.0),
                                             ("below", [v for v in d if v < bottom], 0.0)):
                            if not off:
                                continue
                            beyond.append({"position": p, "side": side, "values": sorted(off)})
                            ax.plot([p], [y], marker="^" if side == "above" else "v",
                                    color="#c62828", transform=edge, clip_on=False, ms=5)
                            span = (short_number(min(off)) if len(off) == 1 else
                                    f"{short_number(min(off))}-{short_number(max(off))}")
                            ax.annotate(f"{len(off)}: {span}", xy=(p, y), xycoords=edge,
                                        xytext=(4, -9 if side == "above" else 3),
                                        textcoords="offset points", fontsize=6, color="#c62828")
                panel_limits[key] = {"ylim": [bottom, top], "beyond": beyond}
                ax.set_xticks(positions)
                ax.set_xticklabels(labels, fontsize=8)
                ax.set_xlim(-0.8, max(positions) + 0.8)
                ax.set_ylabel(ylabel, fontsize=8)
                ax.grid(axis="y", alpha=0.3)
                for lo, hi, name in group_edges:
                    if ax is ax_m:
                        ax.annotate(name, xy=((lo + hi) / 2, 0), xycoords=("data", "axes fraction"),
                                    xytext=(0, -22), textcoords="offset points", ha="center",
                                    fontsize=8)
                    if lo > 0:
                        ax.axvline(lo - 1, color="grey", lw=0.6, alpha=0.5)
            ax_c.set_title(", ".join(title_bits + ["; ".join(notes)]), fontsize=9)
            plt.setp(ax_c.get_xticklabels(), visible=False)
            limits.append(panel_limits)
    name = a.name or os.path.basename(os.path.dirname(os.path.abspath(a.summary)))
    fig.suptitle(f"Sweep {name}: {len(rows)} points; metrics {signal_text}; "
                 f"the controller flies on {a.estimator}",
                 fontsize=10)
    if a.limits_json:
        tmp_json = a.limits_json + ".tmp"
        with open(tmp_json, "w") as f:
            json.dump({"signal": a.signal, "panels": limits}, f, indent=1)
        os.replace(tmp_json, a.limits_json)
    tmp = a.out + ".tmp.png"
    fig.savefig(tmp, bbox_inches="tight", metadata={"Software": None})
    plt.close(fig)
    os.replace(tmp, a.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
