#!/usr/bin/env python3
"""Table I's cost front with the flow slot's arithmetic priced by the ARM binary's
measured instructions instead of operations x 1.5 cycles (docs/cost-models.md,
"Measured instructions").

    benchmarks/pareto_with_instructions.py SUMMARY_CSV INSTRUCTIONS_CSV

Each completed point's flow power above the microcontroller's static draw
(the arithmetic: operations x 1.5 cycles) is scaled by the measured
instructions per operation of the board's port of its algorithm at its frame
size (INSTRUCTIONS_CSV from benchmarks/board_instructions.py; held beyond the
largest size measured), at 1.5 cycles per instruction; the front over
(max |X'|, convergence time, total power, total mass) is taken before and
after. Prints both fronts and the points that leave or join it.
"""
import csv
import math
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "core", "python"))
from beeloop_optimize import pareto_front  # noqa: E402

STATIC_MW = 1.0  # cost_mcu_static_mW's default
OBJECTIVES = ["max_abs_velocity_mps", "convergence_time_s", "total_power_mW", "total_mass_mg"]


def front(rows):
    """The points of `rows` on the front (every objective minimised; a point
    missing one is left out)."""
    values = [[float(r[k]) for k in OBJECTIVES] for r in rows]
    kept = [i for i, v in enumerate(values) if not any(math.isnan(x) for x in v)]
    return [rows[kept[i]]["point"] for i in pareto_front([values[i] for i in kept])]


def main(argv):
    if len(argv) != 2:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    with open(argv[0]) as f:
        rows = [r for r in csv.DictReader(f) if r["status"] == "completed"]
    ipo = {}
    with open(argv[1]) as f:
        for r in csv.DictReader(f):
            ipo[(r["algorithm"], int(r["px"]))] = float(r["instructions_per_operation"])

    def ratio(algorithm, px):
        sizes = sorted(p for a, p in ipo if a == algorithm)
        return ipo[(algorithm, min(sizes, key=lambda s: abs(math.log(s / px))))]

    before = front(rows)
    scaled = []
    for r in rows:
        r = dict(r)
        flow = float(r["flow_power_mW"])
        new_flow = STATIC_MW + (flow - STATIC_MW) * ratio(r["flow.plugin"], int(r["sensor.resolution_px"]))
        r["total_power_mW"] = str(float(r["total_power_mW"]) - flow + new_flow)
        r["flow_power_mW"] = str(new_flow)
        scaled.append(r)
    after = front(scaled)
    by_point = {r["point"]: r for r in scaled}
    old = {r["point"]: r for r in rows}

    def describe(p, table):
        r = table[p]
        return (f"{p} ({r['flow.plugin']}, {r['sensor.resolution_px']} px, {r['sensor.fov_deg']} deg, "
                f"{r['run.loop_rate_hz']} Hz, {r['environment.wind']}: {float(r['total_power_mW']):.1f} mW, "
                f"max |X'| {float(r['max_abs_velocity_mps']):.3f} m/s)")

    print(f"front with operations x 1.5 cycles: {len(before)} points")
    for p in before:
        print("  " + describe(p, old))
    print(f"front with measured instructions x 1.5 cycles: {len(after)} points")
    for p in after:
        print("  " + describe(p, by_point))
    print("left the front: " + (", ".join(sorted(set(before) - set(after))) or "none"))
    print("joined the front: " + (", ".join(sorted(set(after) - set(before))) or "none"))
    powers = sorted(float(r["total_power_mW"]) for r in scaled)
    print(f"total power, measured instructions: {powers[0]:.1f} to {powers[-1]:.1f} mW "
          f"(operations: {min(float(r['total_power_mW']) for r in rows):.1f} to "
          f"{max(float(r['total_power_mW']) for r in rows):.1f} mW)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
