#!/usr/bin/env python3
"""Per-tick cost of the `python` plugins against the C++ plugins they port
(docs/python.md, "Cost"): the hover law in Python against hover_controller
on the 120 s hover job, and Image Interpolation in Python against
image_interpolation at 32, 64 and 128 px (20 s). Each pair runs C++ then
Python, three rounds, so that the machine's drift falls on both; the
figures to read are the per-tick means from metadata.json's timing and
their ratios.

    benchmarks/python_plugins.py [BEELOOP] OUT_DIR

Writes OUT_DIR/python_plugins.csv (case, plugin, round, px, wall_s, slot_us)
and prints the medians.
"""

import csv
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
HOVER = ROOT / "configs" / "hover.yaml"
CASES = [
    # case, slot, px, C++ settings, Python settings
    ("controller", "controller", 64, [],
     ["controller.plugin=python", "controller.module=beeloop.examples.hover_law",
      "controller.class=HoverLaw"]),
] + [
    (f"flow_{px}", "flow", px, ["flow.plugin=image_interpolation", "run.duration_s=20"],
     ["flow.plugin=python", "flow.module=beeloop.examples.image_interpolation",
      "flow.class=ImageInterpolation", "run.duration_s=20"])
    for px in (32, 64, 128)
]


def main() -> int:
    args = sys.argv[1:]
    if len(args) not in (1, 2):
        print(__doc__, file=sys.stderr)
        return 2
    cli = args[0] if len(args) == 2 else str(ROOT / "build" / "release" / "bin" / "beeloop")
    out = Path(args[-1])
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for rnd in (1, 2, 3):
        for case, slot, px, cpp, py in CASES:
            for plugin, settings in (("cpp", cpp), ("python", py)):
                folder = out / f"{case}-{plugin}"
                command = [cli, "run", str(HOVER), "-q", "-o", str(folder), "--set",
                           "run.plot=false", "--set", f"sensor.resolution_px={px}"]
                for s in settings:
                    command += ["--set", s]
                start = time.perf_counter()
                subprocess.run(command, check=True)
                wall = time.perf_counter() - start
                timing = json.loads((folder / "metadata.json").read_text())["timing"]
                rows.append({"case": case, "plugin": plugin, "round": rnd, "px": px,
                             "wall_s": f"{wall:.2f}",
                             "slot_us": f"{timing[f'{slot}_mean_s'] * 1e6:.1f}"})
                print(f"round {rnd} {case} {plugin}: {wall:.2f} s, {slot} "
                      f"{rows[-1]['slot_us']} us/tick", flush=True)
    with open(out / "python_plugins.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    print("median per tick (C++, Python, ratio; wall s C++, Python):")
    for case, slot, *_ in CASES:
        med = {p: statistics.median(float(r["slot_us"]) for r in rows
                                    if r["case"] == case and r["plugin"] == p)
               for p in ("cpp", "python")}
        wall = {p: statistics.median(float(r["wall_s"]) for r in rows
                                     if r["case"] == case and r["plugin"] == p)
                for p in ("cpp", "python")}
        print(f"  {case}: {slot} {med['cpp']:.1f} us, {med['python']:.1f} us, "
              f"x{med['python'] / med['cpp']:.1f}; wall {wall['cpp']:.1f} s, {wall['python']:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
