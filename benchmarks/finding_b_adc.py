#!/usr/bin/env python3
"""Finding (b) for Image Interpolation with and without the 8-bit ADC: the
table of docs/paper-reproduction.md, "Is it the ADC?".

Usage: finding_b_adc.py SUMMARY [--table1 docs/data/table1_summary.csv]

SUMMARY is configs/sweeps/finding_b_ii_adc.yaml's (the flow reads the
response before the ADC); the 8-bit side is Table I's own II points at the
same resolutions. For each side and gust: the medians over the (resolution,
field of view) slices at each loop rate of the true and the estimated max
|X'|, and the slices whose metric falls or rises with the rate, judged by the
rule of docs/paper-reproduction.md (beeloop_paper_reproduction.judge).
Pure standard library; the same input gives the same bytes.
"""
import argparse
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "core", "python"))
import beeloop_paper_reproduction as pr  # noqa: E402
from beeloop_metrics import Metric as M  # noqa: E402
from beeloop_script import BadInput, read_csv_rows  # noqa: E402

ADC = "adc"
METRICS = [(M.max_abs_velocity_mps, "max abs(X'), true (m/s)"),
           (M.max_abs_velocity_estimate_mps, "max abs(X'), estimate (m/s)")]


def table(rows, run_length):
    s = pr.Sweep(rows, run_length)
    rates = pr.levels(rows, pr.RATE)
    head = ["ADC", "gust", f"not completed, {' / '.join(rates)} Hz"]
    for _, name in METRICS:
        head += [f"{name}, {' / '.join(rates)} Hz", "slices falling / rising", "verdict (p)"]
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for adc in pr.in_order(rows, ADC):
        for wind in pr.in_order(rows, pr.WIND):
            part = [r for r in rows if r[ADC] == adc and r[pr.WIND] == wind]
            lost = [sum(1 for r in part if r[pr.RATE] == rate and r[M.status] != "completed")
                    for rate in rates]
            cells = [adc, wind, " / ".join(str(n) for n in lost)]
            for metric, _ in METRICS:
                medians = []
                for rate in rates:
                    v = [s.value(r, metric) for r in part if r[pr.RATE] == rate]
                    v = [x for x in v if x is not None]
                    medians.append(f"{pr.median(v):.3f}" if v else "-")
                trends = pr.slice_trends(s, part, pr.RATE, metric)["slices"].values()
                falling = sum(1 for rho, _ in trends if rho is not None and rho < 0)
                rising = sum(1 for rho, _ in trends if rho is not None and rho > 0)
                xs = [float(r[pr.RATE]) for r in part if s.value(r, metric) is not None]
                ys = [s.value(r, metric) for r in part if s.value(r, metric) is not None]
                pooled = pr.direction(pr.spearman(xs, ys), pr.PAPER_SIGN[pr.RATE])
                verdict, p = pr.judge(falling, rising, pooled)
                cells += [" / ".join(medians), f"{falling} / {rising}", f"{verdict} ({p:.2g})"]
            out.append("| " + " | ".join(cells) + " |")
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("summary", help="finding_b_ii_adc's summary.csv or its folder")
    ap.add_argument("--table1", default="docs/data/table1_summary.csv",
                    help="Table I's summary.csv (its II points are the 8-bit side)")
    ap.add_argument("--run-length", type=float, default=120.0)
    a = ap.parse_args()
    path = os.path.join(a.summary, "summary.csv") if os.path.isdir(a.summary) else a.summary
    try:
        unquantised = read_csv_rows(path, "finding_b_ii_adc's summary.csv (beeloop sweep)")
        table1 = read_csv_rows(a.table1, "Table I's summary.csv (beeloop sweep)")
        for rows in (unquantised, table1):
            for k in (pr.WIND, pr.RES, pr.FOV, pr.RATE, M.status):
                if not rows or k not in rows[0]:
                    raise BadInput(f"expected a column '{k}' in every summary")
    except BadInput as e:
        print(e, file=sys.stderr)
        return 2
    resolutions = {r[pr.RES] for r in unquantised}
    rows = [dict(r, **{ADC: "8bit"}) for r in table1
            if r.get(pr.FLOW) == "image_interpolation" and r[pr.RES] in resolutions]
    rows += [dict(r, **{ADC: "unquantised", pr.FLOW: "image_interpolation"}) for r in unquantised]
    print("\n".join(table(rows, a.run_length)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
