#!/usr/bin/env python3
"""The emulated bench under frame loss: max |X'| at 0, 1, 4 and 10 % of frames lost.

Runs configs/hover_hwil_emulated.yaml (LK, 64 px, 90 deg, 100 Hz, impulse gust,
real time) once per loss rate with `frame_interval: measured`, each frame
corrupted on the link with probability p (sensor.emulator.frame_loss_rate:
its checksum fails, so it is lost), and prints the Markdown table of
docs/hardware.md. Each run takes its flight time in wall time.

    scripts/bench_loss_table.py [--beeloop build/release/bin/beeloop] [--duration 120]
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile

RATES = (0.0, 0.01, 0.04, 0.10)


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    root = os.path.dirname(here)
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--beeloop", default=os.path.join(root, "build", "release", "bin", "beeloop"))
    ap.add_argument("--config", default=os.path.join(root, "configs", "hover_hwil_emulated.yaml"))
    ap.add_argument("--duration", type=float, default=120.0)
    ap.add_argument("--interval", default="measured", choices=("measured", "nominal"))
    args = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory(prefix="beeloop-loss-") as work:
        for rate in RATES:
            out = os.path.join(work, f"loss_{rate:g}")
            cmd = [args.beeloop, "run", args.config, "-o", out, "-q",
                   "--set", f"run.duration_s={args.duration}",
                   "--set", "run.plot=false",
                   "--set", f"sensor.frame_interval={args.interval}",
                   "--set", f"sensor.emulator.frame_loss_rate={rate}"]
            print(f"loss {100 * rate:g} %: {' '.join(cmd)}", file=sys.stderr, flush=True)
            done = subprocess.run(cmd, capture_output=True, text=True)
            if done.returncode not in (0, 1):
                sys.exit(f"error: {' '.join(cmd)} exited {done.returncode}:\n{done.stderr}")
            with open(os.path.join(out, "metrics.json")) as f:
                m = json.load(f)
            rows.append((rate, m))
    base = rows[0][1]["max_abs_velocity_mps"]
    print(f"| frames lost | max \\|X'\\| (m/s) | vs. no loss | frames lost (corrupt) | "
          f"interval fallbacks | catch-up frames | late ticks | status |")
    print("|---|---|---|---|---|---|---|---|")
    for rate, m in rows:
        v = m["max_abs_velocity_mps"]
        print(f"| {100 * rate:g} % | {v:.4f} | {100 * (v / base - 1):+.1f} % | "
              f"{m['frames_lost']} ({m['frames_lost_corrupt']}) | {m['interval_fallbacks']} | "
              f"{m['catch_up_frames']} | {m['late_ticks']} | {m['status']} |")


if __name__ == "__main__":
    main()
