#!/usr/bin/env python3
"""Does `beeloop optimize`'s search beat random search and the grid on Table I's
space? (docs/optimize.md, "Against the grid and random search")

The space is Table I's four axes as choices (flow algorithm, resolution,
field of view, frame rate: 120 designs per gust), the objectives max |X'| and
total power, minimised. Each design's answer is its row of
docs/data/table1_summary.csv: what `beeloop run` of that point gives, byte for
byte (same configuration, same seed), so a trial costs a lookup here and a
run in a real study. As in a real study a repeated design is answered from the
study and not counted as a run.

For each sampler (NSGA-II, multi-objective TPE, random) and seed 1-5, counts
the runs (distinct designs) and trials until the whole grid front is found,
and until the front found holds 99 % of the grid front's hypervolume
(reference point: each objective's worst over the grid plus 10 % of its span,
power in log10). Writes OUT/optimize_table1.csv and OUT/optimize_table1.png,
and prints the medians as a Markdown table.

Usage: scripts/optimize_benchmark.py table1 TABLE1_SUMMARY.csv OUT_DIR [--gust impulse]

And on a space too large to grid (configs/optimize/design.yaml), from real
studies, one per sampler and seed (`beeloop optimize ... --sampler S --seed N
-o BENCH/S_sN`): the hypervolume of each study's front after 50, 100 and 200
trials, as a fraction of the box from an ideal corner (0 m/s, 0 s, 100 mW) to
a stated reference point (1 m/s, 8.8 s, 1000 mW; power in log10), and
whether, at the end, the
optimiser's front dominates random's (every point of random's front matched
or beaten by one of the optimiser's). Writes OUT/optimize_design.csv and
OUT/optimize_design.png.

Usage: scripts/optimize_benchmark.py space BENCH OUT_DIR [--optimiser tpe]
"""
import argparse
import csv
import io
import math
import os
import statistics
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "core",
                                "python"))
import beeloop_optimize as bo  # noqa: E402
from beeloop_script import pyplot, save_png, write_atomically  # noqa: E402

AXES = ("flow.plugin", "sensor.resolution_px", "sensor.fov_deg", "run.loop_rate_hz")
OBJECTIVES = ("max_abs_velocity_mps", "total_power_mW")
SAMPLERS = ("nsga2", "tpe", "random")
SEEDS = (1, 2, 3, 4, 5)
MAX_TRIALS = 600


def load(path, gust):
    designs = {}
    with open(path, newline="") as f:
        for r in csv.DictReader(f):
            if r["environment.wind"] != gust:
                continue
            designs[tuple(r[a] for a in AXES)] = tuple(float(r[o]) for o in OBJECTIVES)
    return designs


def search(sampler, seed, designs, choices, grid_front, reference, grid_hv):
    import optuna
    import optuna.distributions as d
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(directions=["minimize"] * len(OBJECTIVES),
                                sampler=bo.make_sampler(sampler, seed))
    dist = {a: d.CategoricalDistribution(choices[a]) for a in AXES}
    seen, found = {}, []
    runs_to_front = runs_to_99 = trials_to_front = trials_to_99 = None
    curve = []
    for n in range(1, MAX_TRIALS + 1):
        trial = study.ask(dist)
        key = tuple(trial.params[a] for a in AXES)
        values = designs[key]
        study.tell(trial, values)
        if key not in seen:
            seen[key] = values
            found.append(bo.transformed(OBJECTIVES, values))
            front = [found[i] for i in bo.pareto_front(found)]
            hv = bo.hypervolume(front, reference)
            curve.append(hv / grid_hv)
            if trials_to_99 is None and hv >= 0.99 * grid_hv:
                trials_to_99, runs_to_99 = n, len(seen)
            if trials_to_front is None and grid_front <= set(seen):
                trials_to_front, runs_to_front = n, len(seen)
        if trials_to_front is not None and trials_to_99 is not None:
            break
    return {"sampler": sampler, "seed": seed, "runs_to_front": runs_to_front,
            "trials_to_front": trials_to_front, "runs_to_99": runs_to_99,
            "trials_to_99": trials_to_99}, curve


def main():
    if len(sys.argv) > 1 and sys.argv[1] == "space":
        return space_main(sys.argv[2:])
    if len(sys.argv) > 1 and sys.argv[1] == "table1":
        del sys.argv[1]
    p = argparse.ArgumentParser()
    p.add_argument("summary")
    p.add_argument("out")
    p.add_argument("--gust", default="impulse")
    args = p.parse_args()
    designs = load(args.summary, args.gust)
    if len(designs) != 120:
        sys.exit(f"{args.summary}: expected 120 designs in the {args.gust} gust, "
                 f"found {len(designs)}")
    choices = {a: sorted({k[i] for k in designs}, key=lambda v: (len(v), v))
               for i, a in enumerate(AXES)}
    keys = list(designs)
    points = [bo.transformed(OBJECTIVES, designs[k]) for k in keys]
    front_idx = bo.pareto_front(points)
    grid_front = {keys[i] for i in front_idx}
    reference = bo.reference_point(OBJECTIVES, [designs[k] for k in keys])
    grid_hv = bo.hypervolume([points[i] for i in front_idx], reference)
    results, curves = [], {}
    for sampler in SAMPLERS:
        for seed in SEEDS:
            r, curve = search(sampler, seed, designs, choices, grid_front, reference, grid_hv)
            results.append(r)
            curves.setdefault(sampler, []).append(curve)
            print(f"{sampler} seed {seed}: {r}", file=sys.stderr)
    os.makedirs(args.out, exist_ok=True)
    text = io.StringIO()
    w = csv.DictWriter(text, fieldnames=list(results[0]), lineterminator="\n")
    w.writeheader()
    w.writerows(results)
    write_atomically(os.path.join(args.out, "optimize_table1.csv"), text.getvalue())

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for sampler, colour in zip(SAMPLERS, ("C0", "C1", "C2")):
        n = max(len(c) for c in curves[sampler])
        padded = [c + [c[-1]] * (n - len(c)) for c in curves[sampler]]
        med = [statistics.median(col) for col in zip(*padded)]
        lo = [min(col) for col in zip(*padded)]
        hi = [max(col) for col in zip(*padded)]
        xs = range(1, n + 1)
        ax.plot(xs, med, color=colour, label=f"{sampler} (median of {len(SEEDS)} seeds)")
        ax.fill_between(xs, lo, hi, color=colour, alpha=0.15)
    ax.axhline(0.99, color="grey", lw=0.8, ls="--")
    ax.set_xlabel("runs (distinct designs)")
    ax.set_ylabel("hypervolume / the grid front's")
    ax.set_xlim(1, 120)
    ax.set_title(f"Table I space, {args.gust} gust: max |X'| and total power (log10); "
                 f"grid front {len(grid_front)} designs", fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    save_png(fig, os.path.join(args.out, "optimize_table1.png"))

    def span(key, sampler):
        # A seed that never got there within MAX_TRIALS trials counts as more than that.
        v = sorted((r[key] if r[key] is not None else math.inf)
                   for r in results if r["sampler"] == sampler)
        shown = [f"not within {MAX_TRIALS} trials" if math.isinf(x) else f"{x:g}" for x in v]
        return f"{shown[len(v) // 2]} ({shown[0]} to {shown[-1]})"

    print(f"grid front: {len(grid_front)} of {len(designs)} designs: "
          + "; ".join(" ".join(k) for k in sorted(grid_front)))
    print(f"reference point: {reference}")
    print("| sampler | runs to the whole front | trials to it | runs to 99 % of its "
          "hypervolume | trials to it |")
    print("|---|---|---|---|---|")
    for s in SAMPLERS:
        print(f"| {s} | {span('runs_to_front', s)} | {span('trials_to_front', s)} | "
              f"{span('runs_to_99', s)} | {span('trials_to_99', s)} |")


BUDGETS = (50, 100, 200)


def read_study(folder, objectives):
    with open(os.path.join(folder, "summary.csv"), newline="") as f:
        rows = sorted(csv.DictReader(f), key=lambda r: int(r["trial"]))
    return [tuple(float(r[o]) for o in objectives) if r["state"] == "complete" else None
            for r in rows]


def weakly_dominates(a, b):
    return all(x <= y for x, y in zip(a, b))


def space_main(argv):
    p = argparse.ArgumentParser(prog="optimize_benchmark.py space")
    p.add_argument("bench")
    p.add_argument("out")
    p.add_argument("--optimiser", default="tpe")
    p.add_argument("--objectives", default="max_abs_velocity_mps,convergence_time_s,"
                   "total_power_mW")
    # A stated reference point (the objectives' own units): a hover pushed to 1 m/s has
    # failed, 8.8 s is the 8 s run and 10 %, 1000 mW is seven times the cheapest design.
    p.add_argument("--reference", default="1.0,8.8,1000")
    p.add_argument("--ideal", default="0,0,100",
                   help="the corner the hypervolume is a fraction of the box from")
    args = p.parse_args(argv)
    objectives = tuple(args.objectives.split(","))
    reference = bo.transformed(objectives, [float(x) for x in args.reference.split(",")])
    ideal = bo.transformed(objectives, [float(x) for x in args.ideal.split(",")])
    box = 1.0
    for r, i in zip(reference, ideal):
        box *= r - i
    studies = {}
    for name in sorted(os.listdir(args.bench)):
        folder = os.path.join(args.bench, name)
        if os.path.isfile(os.path.join(folder, "summary.csv")):
            sampler, seed = name.rsplit("_s", 1)
            studies[(sampler, int(seed))] = read_study(folder, objectives)
    rows, curves = [], {}
    for (sampler, seed), values in sorted(studies.items()):
        row = {"sampler": sampler, "seed": seed, "trials": len(values),
               "failed": sum(v is None for v in values)}
        curve = [hv / box for hv in bo.hypervolume_curve(values, objectives, reference)]
        curves.setdefault(sampler, []).append(curve)
        for b in BUDGETS:
            row[f"hypervolume_at_{b}"] = curve[b - 1] if len(curve) >= b else ""
        rows.append(row)
    # At the end: does the optimiser's front dominate random's, seed by seed?
    for row in rows:
        if row["sampler"] != args.optimiser:
            row["front_dominates_random"] = ""
            continue
        mine = [v for v in studies[(args.optimiser, row["seed"])] if v is not None]
        theirs = [v for v in studies.get(("random", row["seed"]), []) if v is not None]
        mine_front = [mine[i] for i in bo.pareto_front(mine)]
        theirs_front = [theirs[i] for i in bo.pareto_front(theirs)]
        covered = sum(any(weakly_dominates(m, t) for m in mine_front) for t in theirs_front)
        row["front_dominates_random"] = f"{covered}/{len(theirs_front)}"
    os.makedirs(args.out, exist_ok=True)
    text = io.StringIO()
    fields = ["sampler", "seed", "trials", "failed"] + [f"hypervolume_at_{b}" for b in BUDGETS] \
        + ["front_dominates_random"]
    w = csv.DictWriter(text, fieldnames=fields, lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    write_atomically(os.path.join(args.out, "optimize_design.csv"), text.getvalue())

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for sampler, colour in zip(sorted(curves), ("C0", "C1", "C2")):
        n = min(len(c) for c in curves[sampler])
        cols = list(zip(*[c[:n] for c in curves[sampler]]))
        xs = range(1, n + 1)
        ax.plot(xs, [statistics.median(c) for c in cols], color=colour,
                label=f"{sampler} (median of {len(curves[sampler])} seeds)")
        ax.fill_between(xs, [min(c) for c in cols], [max(c) for c in cols], color=colour,
                        alpha=0.15)
    ax.set_xlabel("finished trials")
    ax.set_ylabel("hypervolume, fraction of the box")
    ax.set_title(f"configs/optimize/design.yaml: max |X'|, convergence, total power (log10); "
                 f"box {args.ideal} to {args.reference}", fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    save_png(fig, os.path.join(args.out, "optimize_design.png"))
    print(f"reference point: {args.reference}; ideal corner: {args.ideal}")
    print("| sampler | " + " | ".join(f"hypervolume at {b} trials" for b in BUDGETS) + " |")
    print("|---" * (len(BUDGETS) + 1) + "|")
    for sampler in sorted(curves):
        cells = []
        for b in BUDGETS:
            v = [r[f"hypervolume_at_{b}"] for r in rows
                 if r["sampler"] == sampler and r[f"hypervolume_at_{b}"] != ""]
            cells.append(f"{statistics.median(v):.3f} ({min(v):.3f}-{max(v):.3f})" if v else "")
        print(f"| {sampler} | " + " | ".join(cells) + " |")
    for r in rows:
        if r["front_dominates_random"]:
            print(f"seed {r['seed']}: {args.optimiser}'s front covers "
                  f"{r['front_dominates_random']} of random's front points")


if __name__ == "__main__":
    main()
