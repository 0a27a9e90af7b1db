#!/usr/bin/env python3
"""Per-panel medians and interquartile ranges of a sweep's summary.csv, as
Markdown: one table per metric, one row per panel (a combination of the panel
axes), one column per value of one bar axis. Medians never pool two panels, so
a trend in a row is a trend within one algorithm and gust.

Usage: beeloop_sweep_medians.py SUMMARY --panels flow.plugin,environment.wind --by sensor.resolution_px

Cells are "median [q1, q3] (n)" over the completed points of the cell; the
convergence time counts only points that converged, and says how many did not.
Quartiles are the midpoints of the lower and upper halves (Tukey's hinges), so
a cell of one point reads "x [x, x]". Exit 2 on a missing file or column.
"""
import argparse
import csv
import math
import os
import statistics
import sys

# summary.csv names its metric columns as metrics.json's keys.
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from beeloop_metrics import Metric as M  # noqa: E402  (generated: beeloop metrics --python)

METRICS = [(M.max_abs_velocity_mps, "max abs(X') (m/s)", "{:.3f}"),
           (M.convergence_time_s, "convergence time (s)", "{:.2f}")]


def number(text):
    try:
        return float(text)
    except (TypeError, ValueError):
        return math.nan


def hinges(values):
    v = sorted(values)
    half = len(v) // 2
    lower, upper = v[:half + len(v) % 2], v[half:]
    return statistics.median(lower), statistics.median(upper)


def in_order(rows, key):
    seen = []
    for r in rows:
        if r[key] not in seen:
            seen.append(r[key])
    try:
        return sorted(seen, key=float)
    except ValueError:
        return seen


def cell(rows, column, fmt):
    done = [r for r in rows if r[M.status] == "completed"]
    values = [number(r[column]) for r in done]
    finite = [v for v in values if not math.isnan(v)]
    note = []
    if len(done) < len(rows):
        note.append(f"{len(rows) - len(done)} not completed")
    if len(finite) < len(done):
        note.append(f"{len(done) - len(finite)} never converged")
    if not finite:
        return "-" + (f" ({'; '.join(note)})" if note else "")
    q1, q3 = hinges(finite)
    text = (f"{fmt.format(statistics.median(finite))} [{fmt.format(q1)}, {fmt.format(q3)}] "
            f"({len(finite)})")
    return text + (f"; {', '.join(note)}" if note else "")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("summary")
    ap.add_argument("--panels", required=True)
    ap.add_argument("--by", required=True)
    a = ap.parse_args()
    try:
        with open(a.summary, newline="") as f:
            rows = list(csv.DictReader(f))
    except OSError as e:
        print(f"{a.summary}: cannot read: {e}", file=sys.stderr)
        return 2
    panels = [p for p in a.panels.split(",") if p]
    for k in panels + [a.by, M.status] + [m for m, _, _ in METRICS]:
        if not rows or k not in rows[0]:
            print(f"{a.summary}: expected a column '{k}'", file=sys.stderr)
            return 2
    groups = []
    for r in rows:
        key = tuple(r[p] for p in panels)
        if key not in groups:
            groups.append(key)
    values = in_order(rows, a.by)
    print(f"<!-- {os.path.basename(sys.argv[0])} {os.path.basename(a.summary)} "
          f"--panels {a.panels} --by {a.by} -->")
    for column, title, fmt in METRICS:
        print(f"\n| {title}, by {a.by} | " + " | ".join(values) + " |")
        print("|---" * (len(values) + 1) + "|")
        for key in groups:
            mine = [r for r in rows if tuple(r[p] for p in panels) == key]
            cells = [cell([r for r in mine if r[a.by] == v], column, fmt) for v in values]
            print(f"| {', '.join(key)} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
