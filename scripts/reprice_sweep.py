#!/usr/bin/env python3
"""Rewrite a finished sweep's cost columns under the current cost model.

Usage: reprice_sweep.py [--beeloop BIN] [--jobs N] [--duration S] [--keep DIR | --from DIR]
                        SWEEP_YAML SUMMARY_CSV [PARETO_CSV [PARETO_PNG]]

A design's mass and power depend on its parts and sizes, never on how its
flight went: the cost model prices the frame size, the loop rate and the
algorithm (docs/cost-models.md). So a sweep's cost columns under a new cost
model come from a run of the same grid cut to S seconds (default 0.25: a few
frames), without flying the 120 s again. This script runs that sweep
(`beeloop sweep`, the file's own grid with run.duration_s = S), checks that
its points are the summary's (the same ids and axis values), and rewrites in
SUMMARY_CSV only the columns named *_mass_mg and *_power_mW, every other byte
as it was. --keep DIR keeps the short sweep in DIR; --from DIR takes a kept
one instead of running it (one short sweep for two summaries of one grid). PARETO_CSV is rewritten from the new columns with the sweep's
front rule (completed points with every objective known, none matched or
beaten on all of max |X'|, convergence time, total power and total mass while
beaten on one), and PARETO_PNG redrawn (beeloop_pareto_plot.py).

Every file is written atomically. Exit 2 on bad input, 1 when the short sweep
fails or its points are not the summary's.
"""
import argparse
import csv
import io
import math
import os
import subprocess
import sys
import tempfile

try:
    import yaml
except ImportError:
    sys.exit("reprice_sweep.py: PyYAML is not installed for this Python (Debian: apt install "
             "python3-yaml)")

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, os.path.join(ROOT, "core", "python"))
from beeloop_optimize import pareto_front  # noqa: E402
from beeloop_script import number, write_atomically  # noqa: E402

OBJECTIVES = ["max_abs_velocity_mps", "convergence_time_s", "total_power_mW", "total_mass_mg"]


def is_cost(column):
    return column.endswith("_mass_mg") or column.endswith("_power_mW")


def read_table(path):
    """The header, the rows as lists, and the line ending the file uses."""
    with open(path, newline="") as f:
        text = f.read()
    ending = "\r\n" if "\r\n" in text else "\n"
    rows = list(csv.reader(io.StringIO(text)))
    if not rows:
        raise ValueError(f"{path}: empty, expected a summary.csv header")
    for line, row in enumerate(rows[1:], start=2):
        if len(row) != len(rows[0]):
            raise ValueError(f"{path}:{line}: expected {len(rows[0])} cells as in its header, "
                             f"found {len(row)}")
    return rows[0], rows[1:], ending


def format_table(header, rows, ending):
    out = io.StringIO()
    csv.writer(out, lineterminator=ending).writerows([header] + rows)
    return out.getvalue()


def front_rows(header, rows):
    """The rows on the Pareto front, in the summary's order."""
    col = {name: i for i, name in enumerate(header)}
    candidates, objectives = [], []
    for i, row in enumerate(rows):
        values = [number(row[col[o]]) for o in OBJECTIVES]
        if row[col["status"]] == "completed" and all(math.isfinite(v) for v in values):
            candidates.append(i)
            objectives.append(values)
    return [rows[candidates[k]] for k in pareto_front(objectives)]


def short_sweep(beeloop, sweep_yaml, duration, jobs, out_dir):
    with open(sweep_yaml) as f:
        sweep = yaml.safe_load(f)
    if not isinstance(sweep, dict) or "base" not in sweep:
        raise ValueError(f"{sweep_yaml}: expected a sweep file with a `base:` (docs/sweep.md)")
    sweep["base"] = os.path.normpath(
        os.path.join(os.path.dirname(os.path.abspath(sweep_yaml)), sweep["base"]))
    sweep.setdefault("set", {})["run.duration_s"] = duration
    sweep.pop("plot", None)
    short = os.path.join(out_dir, os.path.basename(sweep_yaml))
    with open(short, "w") as f:
        yaml.safe_dump(sweep, f, sort_keys=False)
    cmd = [beeloop, "sweep", short, "-o", os.path.join(out_dir, "sweep"), "--no-plot",
           "-j", str(jobs)]
    print(" ".join(cmd), file=sys.stderr, flush=True)
    if not os.access(beeloop, os.X_OK):
        raise ValueError(f"{beeloop}: no beeloop executable there (build it, or name it with "
                         f"--beeloop)")
    result = subprocess.run(cmd)
    # 1: some point did not complete (its bee hit the ground, or it failed): a
    # point whose costs are missing is refused below, by name.
    if result.returncode not in (0, 1):
        raise RuntimeError(f"`{' '.join(cmd)}` exited {result.returncode}")
    return read_table(os.path.join(out_dir, "sweep", "summary.csv"))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--beeloop", default=os.path.join(ROOT, "build", "release", "bin",
                                                          "beeloop"))
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--duration", type=float, default=0.25)
    kept = parser.add_mutually_exclusive_group()
    kept.add_argument("--keep", help="run the short sweep in this new (or empty) folder and "
                      "keep it")
    kept.add_argument("--from", dest="reuse", help="a short sweep kept by --keep: run none")
    parser.add_argument("sweep_yaml")
    parser.add_argument("summary_csv")
    parser.add_argument("pareto_csv", nargs="?")
    parser.add_argument("pareto_png", nargs="?")
    args = parser.parse_args()
    try:
        header, rows, ending = read_table(args.summary_csv)
        if "point" not in header or "status" not in header:
            raise ValueError(f"{args.summary_csv}: expected `point` and `status` columns "
                             f"(a sweep's summary.csv), found {header[:3]}")
    except (OSError, ValueError, yaml.YAMLError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if args.keep and os.path.isdir(args.keep) and os.listdir(args.keep):
        # A sweep resumes the points whose config is unchanged: a cost model
        # changed in code alone would come back with the old model's costs.
        print(f"error: {args.keep} is not empty: --keep runs a fresh short sweep, and a sweep "
              f"keeps points it finds up to date", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory(prefix="reprice-") as tmp:
        out_dir = args.keep or tmp
        os.makedirs(out_dir, exist_ok=True)
        try:
            if args.reuse:
                new_header, new_rows, _ = read_table(os.path.join(args.reuse, "sweep",
                                                                  "summary.csv"))
            else:
                new_header, new_rows, _ = short_sweep(args.beeloop, args.sweep_yaml, args.duration,
                                                      args.jobs, out_dir)
        except (OSError, ValueError, yaml.YAMLError) as e:
            print(f"error: {e}", file=sys.stderr)
            return 2
        except RuntimeError as e:
            print(f"error: {e}", file=sys.stderr)
            return 1
    new_col = {name: i for i, name in enumerate(new_header)}
    by_point = {row[new_col["point"]]: row for row in new_rows}
    # Axis columns: those between `point` and `status` in a summary.
    axes = header[1:header.index("status")]
    problems = []
    for name in [h for h in header if is_cost(h)]:
        if name not in new_col:
            problems.append(f"the short sweep has no `{name}` column")
    for row in rows:
        point = row[0]
        new = by_point.get(point)
        if new is None:
            problems.append(f"{point}: not in the short sweep")
            continue
        # A point that failed or was cut off writes no costs: never copy a
        # gap over a number.
        if new[new_col["status"]] in ("failed", "interrupted", "damaged", "not_run", ""):
            problems.append(f"{point}: its short run ended {new[new_col['status']] or 'unrun'} "
                            f"(its folder in the short sweep says why)")
            continue
        for j, name in enumerate(header):
            if (is_cost(name) and name in new_col and math.isfinite(number(row[j])) and
                    not math.isfinite(number(new[new_col[name]]))):
                problems.append(f"{point}: the short run gives no {name} "
                                f"({new[new_col[name]] or 'empty'}; the summary has {row[j]})")
        for k, axis in enumerate(axes, start=1):
            if axis not in new_col or new[new_col[axis]] != row[k]:
                problems.append(f"{point}: {axis} = {row[k]} in {args.summary_csv}, "
                                f"{new[new_col[axis]] if axis in new_col else 'absent'} "
                                f"in the short sweep")
    if problems:
        for p in problems[:20]:
            print(f"error: {p}", file=sys.stderr)
        return 1
    changed = 0
    for row in rows:
        new = by_point[row[0]]
        for j, name in enumerate(header):
            if is_cost(name) and row[j] != new[new_col[name]]:
                row[j] = new[new_col[name]]
                changed += 1
    write_atomically(args.summary_csv, format_table(header, rows, ending))
    print(f"{args.summary_csv}: {changed} cost cells of {len(rows)} points rewritten",
          file=sys.stderr)
    if args.pareto_csv:
        front = front_rows(header, rows)
        # An existing front keeps its own columns (a report may have added
        # columns to the summary that the sweep's pareto.csv does not have).
        out_header = header
        if os.path.exists(args.pareto_csv):
            try:
                out_header = read_table(args.pareto_csv)[0]
            except ValueError as e:
                print(f"error: {e}", file=sys.stderr)
                return 2
            if any(name not in header for name in out_header):
                print(f"error: {args.pareto_csv} has columns {args.summary_csv} lacks",
                      file=sys.stderr)
                return 1
        keep = [header.index(name) for name in out_header]
        front = [[row[j] for j in keep] for row in front]
        write_atomically(args.pareto_csv, format_table(out_header, front, ending))
        print(f"{args.pareto_csv}: {len(front)} points on the front: "
              f"{' '.join(r[0] for r in front)}", file=sys.stderr)
    if args.pareto_png:
        plot = subprocess.run([sys.executable, os.path.join(ROOT, "core", "python",
                                                            "beeloop_pareto_plot.py"),
                               args.summary_csv, args.pareto_csv, args.pareto_png])
        if plot.returncode != 0:
            print(f"error: {args.pareto_png} not drawn (beeloop_pareto_plot.py exited "
                  f"{plot.returncode}); the tables are written", file=sys.stderr)
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
