#!/usr/bin/env python3
"""Instructions the bridge board's ARM binary executes per flow and per hover-law
step, measured under QEMU (docs/cost-models.md, "Measured instructions").

qemu-system-arm runs the mps2-an386 image with -icount shift=0 (one
instruction per nanosecond of virtual time); the board's timer brackets each
flow and each controller step and reports the count in its answer (kFlow and
kCommand's cycles: instructions, to 40). For each algorithm and frame size a
short hover run sends the virtual sensor's frames to the board (board_flow,
co-processor) and its flow to the board's hover law (board_hover); the
host's plugin of the same algorithm (image_interpolation; lucas_kanade with
one level and one solve) runs one tick for its operation count, the figure
the cost model multiplied by 1.5 cycles.

    benchmarks/board_instructions.py BEELOOP FIRMWARE_ELF OUT_CSV

Writes OUT_CSV (algorithm, px, pixels, instructions, instructions_per_pixel,
operations, instructions_per_operation, controller_instructions) and prints it
as a markdown table.
"""

import csv
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
HOVER = ROOT / "configs" / "hover.yaml"
SIZES = [32, 64, 128]
ALGORITHMS = {
    "image_interpolation": ["flow.plugin=image_interpolation"],
    "lucas_kanade": ["flow.plugin=lucas_kanade", "flow.pyramid_levels=1", "flow.iterations=1",
                     "flow.turn_prior=false"],
}
TICKS = 6  # the first has no pair


def start_qemu(elf):
    qemu = subprocess.Popen(
        ["qemu-system-arm", "-machine", "mps2-an386", "-display", "none", "-monitor", "none",
         "-serial", "pty", "-icount", "shift=0", "-kernel", str(elf)],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    line = qemu.stdout.readline()
    m = re.search(r"char device redirected to (/dev/pts/\d+)", line)
    if not m:
        qemu.kill()
        raise SystemExit(f"qemu-system-arm said no pty: {line!r}")
    # Held open: QEMU sees a connected pty from the first run on.
    holder = os.open(m.group(1), os.O_RDWR | os.O_NOCTTY)
    return qemu, holder, m.group(1)


def run(beeloop, out, settings):
    args = [beeloop, "run", str(HOVER), "-o", str(out), "-q", "--set", "run.plot=false",
            "--set", f"run.duration_s={TICKS * 0.01}", "--set", "controller.flow_gain=config"]
    for s in settings:
        args += ["--set", s]
    subprocess.run(args, check=True)


def column(csv_path, name):
    with open(csv_path) as f:
        return [float(r[name]) for r in csv.DictReader(f)]


def main(argv):
    if len(argv) != 3:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    beeloop, elf, out_csv = argv
    qemu, holder, pty = start_qemu(elf)
    rows = []
    try:
        board = lambda slot, timeout: [f"{slot}.transport=serial", f"{slot}.device={pty}",
                                       f"{slot}.connect_timeout_s=5", f"{slot}.{timeout}=5"]
        with tempfile.TemporaryDirectory() as tmp:
            for algorithm, host in ALGORITHMS.items():
                for px in SIZES:
                    out = Path(tmp) / f"{algorithm}_{px}"
                    t0 = time.monotonic()
                    run(beeloop, out, [f"sensor.resolution_px={px}", "flow.plugin=board_flow",
                                       f"flow.algorithm={algorithm}", "controller.plugin=board_hover"]
                        + board("flow", "flow_timeout_s") + board("controller", "command_timeout_s"))
                    flows = [c for c in column(out / "timeseries.csv", "flow_cycles") if c == c]
                    steps = [c for c in column(out / "timeseries.csv", "controller_cycles") if c == c]
                    host_out = Path(tmp) / f"host_{algorithm}_{px}"
                    run(beeloop, host_out, [f"sensor.resolution_px={px}"] + host)
                    meta = json.loads((host_out / "metadata.json").read_text())
                    ops = meta["components"]["flow"]["details"]["operations_per_frame"]
                    instructions = statistics.median(flows)
                    rows.append({
                        "algorithm": algorithm, "px": px, "pixels": px * px,
                        "instructions": int(instructions),
                        "instructions_per_pixel": round(instructions / (px * px), 2),
                        "operations": int(ops),
                        "instructions_per_operation": round(instructions / ops, 3),
                        "controller_instructions": int(statistics.median(steps)),
                    })
                    print(f"{algorithm} {px} px: {instructions:.0f} instructions "
                          f"({len(flows)} flows, {time.monotonic() - t0:.1f} s)", file=sys.stderr)
    finally:
        os.close(holder)
        qemu.terminate()
        qemu.wait()
    with open(out_csv, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    print("| algorithm | px | instructions per frame | per pixel | operations (model) | "
          "instructions per operation | hover-law step |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['algorithm']} | {r['px']} | {r['instructions']:,} | "
              f"{r['instructions_per_pixel']} | {r['operations']:,} | "
              f"{r['instructions_per_operation']} | {r['controller_instructions']} |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
