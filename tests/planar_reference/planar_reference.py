#!/usr/bin/env python3
"""Saved outputs of the planar configs, and the check that a build still gives them.

  planar_reference.py save  RUNS_DIR DATA_DIR   writes DATA_DIR/<config>/ from run folders
  planar_reference.py check BEELOOP CONFIGS_DIR DATA_DIR WORK_DIR
                                                runs each saved config and compares

What is saved per config (the outputs of beeloop 0.4.0, before the 3-D types):
  metrics.json          as written by the run;
  columns.json          per time-series column: its name, the SHA-256 of its exact text
                        (every row), its minimum and maximum;
  timeseries.csv.xz     every 5th row of timeseries.csv (the whole file would be 15 MB).

The check (docs/physics.md, "The planar results"): a column whose text hashes the same is
bit-identical; any other column must stay within 1e-6 of its saved range at every saved row,
and keep its name; every metric must be within 0.5 % (strings equal). The summary says which
columns, if any, are not bit-identical, and by how much they moved.
"""
import csv
import hashlib
import io
import json
import lzma
import math
import os
import subprocess
import sys

CONFIGS = os.environ.get("PLANAR_REFERENCE_CONFIGS", "hover hover_noisy hover_lqr_step hover_firefly_small").split()
EVERY = 5
COLUMN_TOLERANCE = 1e-6  # of the column's saved range
METRIC_TOLERANCE = 5e-3  # relative


def read_columns(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    return header, body


def column_digest(body, j):
    h = hashlib.sha256()
    for row in body:
        h.update(row[j].encode())
        h.update(b"\n")
    return h.hexdigest()


def save(runs_dir, data_dir):
    for config in CONFIGS:
        run = os.path.join(runs_dir, config)
        out = os.path.join(data_dir, config)
        os.makedirs(out, exist_ok=True)
        header, body = read_columns(os.path.join(run, "timeseries.csv"))
        columns = []
        for j, name in enumerate(header):
            values = [float(r[j]) for r in body]
            columns.append({"name": name, "sha256": column_digest(body, j),
                            "min": min(values), "max": max(values)})
        with open(os.path.join(out, "columns.json"), "w") as f:
            json.dump({"rows": len(body), "every": EVERY, "columns": columns}, f, indent=1)
            f.write("\n")
        text = io.StringIO()
        writer = csv.writer(text, lineterminator="\n")
        writer.writerow(header)
        for i in range(0, len(body), EVERY):
            writer.writerow(body[i])
        with lzma.open(os.path.join(out, "timeseries.csv.xz"), "wt", preset=9) as f:
            f.write(text.getvalue())
        with open(os.path.join(run, "metrics.json")) as src, \
                open(os.path.join(out, "metrics.json"), "w") as dst:
            dst.write(src.read())
        print(f"saved {config}: {len(body)} rows, {len(header)} columns")


def check_config(beeloop, configs_dir, data_dir, work_dir, config):
    saved = os.path.join(data_dir, config)
    run = os.path.join(work_dir, config)
    cmd = [beeloop, "run", os.path.join(configs_dir, config + ".yaml"), "-o", run, "-q"]
    result = subprocess.run(cmd, capture_output=True, text=True)
    if result.returncode != 0:
        return [f"{config}: `{' '.join(cmd)}` exited {result.returncode}:\n{result.stderr}"]
    problems = []
    with open(os.path.join(saved, "metrics.json")) as f:
        metrics_ref = json.load(f)
    with open(os.path.join(run, "metrics.json")) as f:
        metrics = json.load(f)
    for key, ref in metrics_ref.items():
        if key not in metrics:
            problems.append(f"{config}: metric {key} is missing")
            continue
        new = metrics[key]
        if isinstance(ref, (int, float)) and isinstance(new, (int, float)):
            if ref != new and abs(new - ref) > METRIC_TOLERANCE * abs(ref):
                problems.append(f"{config}: metric {key} = {new}, saved {ref} (over 0.5 %)")
            elif ref != new:
                print(f"  {config}: metric {key} moved {new - ref:+.3g} (saved {ref})")
        elif ref != new:
            problems.append(f"{config}: metric {key} = {new!r}, saved {ref!r}")
    with open(os.path.join(saved, "columns.json")) as f:
        columns = json.load(f)
    header, body = read_columns(os.path.join(run, "timeseries.csv"))
    if len(body) != columns["rows"]:
        problems.append(f"{config}: {len(body)} rows, saved {columns['rows']}")
        return problems
    with lzma.open(os.path.join(saved, "timeseries.csv.xz"), "rt") as f:
        saved_rows = list(csv.reader(f))
    saved_header, saved_body = saved_rows[0], saved_rows[1:]
    identical, moved = 0, []
    for k, column in enumerate(columns["columns"]):
        name = column["name"]
        if name not in header:
            problems.append(f"{config}: column {name} is missing")
            continue
        j = header.index(name)
        if column_digest(body, j) == column["sha256"]:
            identical += 1
            continue
        span = column["max"] - column["min"]
        worst = 0.0
        for i, saved_row in enumerate(saved_body):
            new = float(body[i * columns["every"]][j])
            ref = float(saved_row[saved_header.index(name)])
            if math.isnan(ref) and math.isnan(new):
                continue
            worst = max(worst, abs(new - ref))
        moved.append(f"{name} ({worst:.3g}, range {span:.3g})")
        if not worst <= COLUMN_TOLERANCE * span:
            problems.append(f"{config}: column {name} moved {worst:.3g}, over 1e-6 of its "
                            f"range {span:.3g}")
    print(f"  {config}: {identical} of {len(columns['columns'])} columns bit-identical"
          + (f"; moved: {', '.join(moved)}" if moved else ""))
    return problems


def check(beeloop, configs_dir, data_dir, work_dir):
    problems = []
    for config in CONFIGS:
        problems += check_config(beeloop, configs_dir, data_dir, work_dir, config)
    for p in problems:
        print("FAIL", p)
    return 1 if problems else 0


if __name__ == "__main__":
    if len(sys.argv) == 4 and sys.argv[1] == "save":
        save(sys.argv[2], sys.argv[3])
    elif len(sys.argv) == 6 and sys.argv[1] == "check":
        sys.exit(check(*sys.argv[2:]))
    else:
        print(__doc__)
        sys.exit(2)
