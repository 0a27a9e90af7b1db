#!/usr/bin/env python3
"""Saved outputs of the planar configs, and the check that a build still gives them.

  planar_reference.py save  RUNS_DIR DATA_DIR   writes DATA_DIR/<config>/ from run folders
  planar_reference.py check BEELOOP CONFIGS_DIR DATA_DIR WORK_DIR
                                                runs each saved config and compares
  planar_reference.py sweep BEELOOP CONFIGS_DIR SUMMARY_CSV WORK_DIR
                                                reruns 16 points of Table I and compares
                                                them with the sweep's saved summary

What is saved per config (the outputs of beeloop 0.4.0, before the 3-D types):
  metrics.json          as written by the run;
  columns.json          per time-series column: its name, the SHA-256 of its exact text
                        (every row), its minimum and maximum;
  timeseries.csv.xz     every 5th row of timeseries.csv (the whole file would be 15 MB).

The sweep check reruns the 16 points of Table I (configs/sweeps/table1.yaml) at
32 and 64 px, 70 and 110 deg and 100 Hz, for both algorithms and both gusts (the
quick sweep's axes at Table I's 120 s), and compares every metric with
docs/data/table1_summary.csv, which the 0.4 build wrote.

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


# Table I's `set` (configs/sweeps/table1.yaml), applied to configs/hover.yaml.
TABLE1_SET = ["run.duration_s=120", "environment.wind_peak_mps=3.0",
              "environment.wind_direction_deg=0", "controller.derotation=none",
              "run.plot=false"]
TABLE1_AXES = ["flow.plugin", "environment.wind", "sensor.resolution_px", "sensor.fov_deg",
               "run.loop_rate_hz"]
TABLE1_METRICS = ["status", "max_abs_velocity_mps", "convergence_time_s",
                  "max_abs_velocity_estimate_mps", "convergence_time_estimate_s", "settling",
                  "rms_velocity_after_convergence_mps", "thrust_limit_fraction",
                  "torque_limit_fraction", "max_abs_psi_rad", "max_abs_psidot_radps"]


def sweep(beeloop, configs_dir, summary_csv, work_dir):
    with open(summary_csv, newline="") as f:
        rows = [r for r in csv.DictReader(f)
                if r["sensor.resolution_px"] in ("32", "64") and r["sensor.fov_deg"] in ("70", "110")
                and r["run.loop_rate_hz"] == "100"]
    if len(rows) != 16:
        print(f"FAIL {summary_csv}: expected 16 points at 32/64 px, 70/110 deg, 100 Hz, found "
              f"{len(rows)}")
        return 1
    problems, identical = [], 0
    for r in rows:
        run = os.path.join(work_dir, r["point"])
        cmd = [beeloop, "run", os.path.join(configs_dir, "hover.yaml"), "-q", "-o", run]
        for item in TABLE1_SET + [f"{axis}={r[axis]}" for axis in TABLE1_AXES]:
            cmd += ["--set", item]
        result = subprocess.run(cmd, capture_output=True, text=True)
        if result.returncode not in (0, 1):  # 1: the bee hit the ground, a result too
            problems.append(f"{r['point']}: `{' '.join(cmd)}` exited {result.returncode}:\n"
                            f"{result.stderr}")
            continue
        with open(os.path.join(run, "metrics.json")) as f:
            metrics = json.load(f)
        same = True
        for key in TABLE1_METRICS:
            saved, new = r[key], metrics.get(key)
            if key in ("status", "settling"):
                if saved != new:
                    problems.append(f"{r['point']}: {key} = {new!r}, saved {saved!r}")
                    same = False
                continue
            ref = math.nan if saved in ("", "nan") else float(saved)
            value = math.nan if new is None else float(new)
            if math.isnan(ref) and math.isnan(value):
                continue
            if value != ref:
                same = False
                if not abs(value - ref) <= METRIC_TOLERANCE * abs(ref):
                    problems.append(f"{r['point']}: {key} = {value}, saved {ref} (over 0.5 %)")
        identical += same
        print(f"  {r['point']} ({', '.join(r[a] for a in TABLE1_AXES)}): "
              f"{'identical' if same else 'moved'}")
    print(f"  {identical} of {len(rows)} points give the saved metrics bit for bit")
    for p in problems:
        print("FAIL", p)
    return 1 if problems else 0


if __name__ == "__main__":
    # Skipped only when BEELOOP_SKIP_PLANAR_REFERENCE is set (its value says why): the bytes
    # are the release build's; a sanitizer build checks memory, not them.
    why = os.environ.get("BEELOOP_SKIP_PLANAR_REFERENCE")
    if why is not None and len(sys.argv) > 1 and sys.argv[1] in ("check", "sweep"):
        print(f"planar reference skipped (BEELOOP_SKIP_PLANAR_REFERENCE): {why}")
        sys.exit(77)
    if len(sys.argv) == 4 and sys.argv[1] == "save":
        save(sys.argv[2], sys.argv[3])
    elif len(sys.argv) == 6 and sys.argv[1] == "check":
        sys.exit(check(*sys.argv[2:]))
    elif len(sys.argv) == 6 and sys.argv[1] == "sweep":
        sys.exit(sweep(*sys.argv[2:]))
    else:
        print(__doc__)
        sys.exit(2)
