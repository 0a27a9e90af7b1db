#!/usr/bin/env python3
"""Tests of core/python/beeloop_sweep_plot.py (Fig. 11): each y axis spans
the boxes and whiskers, not a far point, which is listed as beyond the axis;
the whiskers are matplotlib's (1.5 IQR); --signal estimate plots the
estimate's metrics. On a synthetic summary written here, against values
worked out by hand. Run with Debian's python3 (matplotlib).
"""
import csv
import json
import os
import subprocess
import sys
import tempfile
import unittest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SCRIPT = os.path.join(ROOT, "core", "python", "beeloop_sweep_plot.py")
sys.path.insert(0, os.path.join(ROOT, "core", "python"))
import beeloop_sweep_plot as plot  # noqa: E402

COLUMNS = ["point", "flow.plugin", "sensor.resolution_px", "status", "max_abs_velocity_mps",
           "convergence_time_s", "max_abs_velocity_estimate_mps", "convergence_time_estimate_s",
           "settling", "thrust_limit_fraction", "torque_limit_fraction"]


def summary(path):
    """Two resolutions of one algorithm: at 32 px convergence 4.0-4.5 s and
    one point at 90 s; at 64 px 3.0-3.5 s. The estimate's metrics are twice
    the true ones."""
    rows = []
    for res, times in (("32", [4.0, 4.1, 4.2, 4.3, 4.4, 4.5, 90.0]),
                       ("64", [3.0, 3.1, 3.2, 3.3, 3.4, 3.5])):
        for k, c in enumerate(times):
            v = 0.1 + 0.01 * k
            rows.append([f"p{len(rows):03d}", "lucas_kanade", res, "completed", v, c, 2 * v, 2 * c,
                         "converged", 0, 0])
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(COLUMNS)
        w.writerows(rows)


class Whiskers(unittest.TestCase):
    def test_whiskers_are_the_furthest_points_within_one_and_a_half_iqr(self):
        # Quartiles of 4.0..4.5 and 90 (7 points): q1 4.15, q3 4.45, IQR 0.3,
        # so the upper fence is 4.9: the whisker ends at 4.5, 90 is beyond.
        self.assertEqual(plot.whiskers([4.0, 4.1, 4.2, 4.3, 4.4, 4.5, 90.0]), (4.0, 4.5))
        self.assertEqual(plot.whiskers([1.0]), (1.0, 1.0))
        lo, hi = plot.axis_limits([[4.0, 4.1, 4.2, 4.3, 4.4, 4.5, 90.0], [3.0, 3.5]])
        self.assertAlmostEqual(hi, 4.5 + 0.08 * 1.5)
        self.assertAlmostEqual(lo, 3.0 - 0.08 * 1.5)
        self.assertEqual(plot.axis_limits([[0.01, 1.0]])[0], 0.0, "no negative value: from 0")


class Figure(unittest.TestCase):
    def run_plot(self, *extra):
        d = tempfile.mkdtemp()
        csv_path, png, limits = (os.path.join(d, n) for n in ("summary.csv", "f.png", "l.json"))
        summary(csv_path)
        r = subprocess.run([sys.executable, SCRIPT, csv_path, png, "--bars",
                            "sensor.resolution_px", "--name", "synthetic", "--limits-json", limits,
                            *extra], capture_output=True, text=True)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertTrue(os.path.getsize(png) > 0)
        with open(limits) as f:
            return json.load(f)["panels"][0]

    def test_the_far_point_is_beyond_the_axis_and_listed(self):
        panel = self.run_plot()
        bottom, top = panel["convergence"]["ylim"]
        self.assertAlmostEqual(top, 4.5 + 0.08 * 1.5)
        self.assertAlmostEqual(bottom, 3.0 - 0.08 * 1.5)
        self.assertEqual(panel["convergence"]["beyond"],
                         [{"position": 0, "side": "above", "values": [90.0]}])
        self.assertEqual(panel["max_velocity"]["beyond"], [])

    def test_the_estimate_signal_plots_the_estimates_metrics(self):
        panel = self.run_plot("--signal", "estimate")
        self.assertAlmostEqual(panel["convergence"]["ylim"][1], 9.0 + 0.08 * 3.0)
        self.assertEqual(panel["convergence"]["beyond"][0]["values"], [180.0])


if __name__ == "__main__":
    unittest.main()
