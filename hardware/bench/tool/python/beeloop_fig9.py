#!/usr/bin/env python3
"""Fig. 9 of the paper for one `beeloop validate-sensor` folder: the histogram
of per-pixel differences between the chip and the sensor model on the same
images, with a dotted line at the mean, and the per-image fitted alignment.
Usage: beeloop_fig9.py DIR   (reads histogram.csv, images.csv, summary.json;
writes DIR/fig9.png atomically: temp file + rename).
"""
import csv
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main(out_dir):
    with open(os.path.join(out_dir, "histogram.csv"), newline="") as f:
        rows = list(csv.DictReader(f))
    diff = [int(r["difference_codes"]) for r in rows]
    count = [int(r["count"]) for r in rows]
    with open(os.path.join(out_dir, "images.csv"), newline="") as f:
        images = list(csv.DictReader(f))
    with open(os.path.join(out_dir, "summary.json")) as f:
        summary = json.load(f)
    total = sum(count)
    used = [d for d, c in zip(diff, count) if c > 0]
    lo, hi = (min(used), max(used)) if used else (-1, 1)
    pad = max(3, (hi - lo) // 10)

    fig, (ax, ax_align) = plt.subplots(1, 2, figsize=(11, 4.5), dpi=100,
                                       gridspec_kw={"width_ratios": [1.6, 1]})
    ax.bar(diff, [c / total for c in count], width=1.0, color="0.35")
    mean = summary["mean_diff_codes"]
    ax.axvline(mean, color="k", linestyle=":", linewidth=1.5, label=f"mean {mean:.2f}")
    ax.set_xlim(lo - pad, hi + pad)
    ax.set_xlabel("sensor - model (ADC codes)")
    ax.set_ylabel("fraction of pixels")
    ax.set_title(f"{summary['images']} views, {summary['pixels']} pixels: "
                 f"sd {summary['sd_diff_codes']:.2f}, mean |d| "
                 f"{summary['mean_abs_diff_codes']:.2f} codes")
    ax.legend()

    dx = [float(r["dx_px"]) for r in images]
    dy = [float(r["dy_px"]) for r in images]
    ax_align.scatter(dx, dy, s=14, color="C0")
    med = summary["alignment_median"]
    ax_align.scatter([med["dx_px"]], [med["dy_px"]], marker="x", s=60, color="C3",
                     label=f"median ({med['dx_px']:.2f}, {med['dy_px']:.2f}) px, "
                           f"scale {med['scale']:.3f}")
    ax_align.axhline(0, color="0.7", linewidth=0.8)
    ax_align.axvline(0, color="0.7", linewidth=0.8)
    ax_align.set_xlabel("fitted shift x (px)")
    ax_align.set_ylabel("fitted shift y (px)")
    ax_align.set_title("model -> sensor alignment per view")
    ax_align.legend(fontsize=8)
    fig.suptitle(f"Sensor vs model (paper Fig. 9): {summary['board']} on {summary['device']}")
    fig.tight_layout()
    out = os.path.join(out_dir, "fig9.png")
    tmp = out + ".tmp.png"
    fig.savefig(tmp)
    os.replace(tmp, out)
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 2:
        print("usage: beeloop_fig9.py DIR", file=sys.stderr)
        sys.exit(2)
    sys.exit(main(sys.argv[1]))
