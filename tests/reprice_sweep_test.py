#!/usr/bin/env python3
"""scripts/reprice_sweep.py against a real sweep.

A 16-point sweep (configs/sweeps/quick.yaml's grid, 3 s runs) is flown with
`beeloop sweep`; its summary.csv and pareto.csv are the reference. A copy of
the summary with every cost cell overwritten is repriced: the script's own
short sweep must give back the flown sweep's summary byte for byte (so cost
does not depend on the flight, and no other cell is touched), and its front
must be the one the sweep's C++ ParetoFront wrote (a second implementation).
A summary whose grid is not the sweep file's is refused, naming the point
and the axis; so is a short run that gives no costs for a point, and a kept
short sweep that a sweep would resume.

Usage: reprice_sweep_test.py BEELOOP_CLI SOURCE_DIR WORK_DIR
"""
import csv
import io
import os
import shutil
import subprocess
import sys
import unittest

BEELOOP, SOURCE, WORK = sys.argv[1:4] if len(sys.argv) == 4 else (None, None, None)


def run(*args):
    return subprocess.run(list(args), capture_output=True, text=True)


class RepriceSweepTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        shutil.rmtree(WORK, ignore_errors=True)
        os.makedirs(WORK)
        cls.sweep_file = os.path.join(WORK, "quick.yaml")
        with open(os.path.join(SOURCE, "configs", "sweeps", "quick.yaml")) as f:
            text = f.read()
        text = text.replace("base: ../hover.yaml",
                            f"base: {os.path.join(SOURCE, 'configs', 'hover.yaml')}")
        text = text.replace("run.duration_s: 20", "run.duration_s: 3")
        with open(cls.sweep_file, "w") as f:
            f.write(text)
        flown = run(BEELOOP, "sweep", cls.sweep_file, "-o", os.path.join(WORK, "flown"),
                    "--no-plot", "-j", "2")
        assert flown.returncode in (0, 1), flown.stderr
        with open(os.path.join(WORK, "flown", "summary.csv"), newline="") as f:
            cls.summary = f.read()
        with open(os.path.join(WORK, "flown", "pareto.csv"), newline="") as f:
            cls.pareto = f.read()

    def reprice(self, summary_text, *extra):
        summary = os.path.join(WORK, "summary.csv")
        with open(summary, "w", newline="") as f:
            f.write(summary_text)
        pareto = os.path.join(WORK, "pareto.csv")
        if os.path.exists(pareto):
            os.remove(pareto)
        r = run(sys.executable, os.path.join(SOURCE, "scripts", "reprice_sweep.py"),
                "--beeloop", BEELOOP, "--jobs", "2", *extra, self.sweep_file, summary, pareto)
        return r, summary, pareto

    def edited(self, edit):
        rows = list(csv.reader(io.StringIO(self.summary)))
        for row in rows[1:]:
            edit(rows[0], row)
        out = io.StringIO()
        csv.writer(out, lineterminator="\r\n" if "\r\n" in self.summary else "\n").writerows(rows)
        return out.getvalue()

    def test_cost_cells_come_back_from_a_short_run_and_nothing_else_moves(self):
        def spoil(header, row):
            for j, name in enumerate(header):
                if name.endswith("_power_mW") or name.endswith("_mass_mg"):
                    row[j] = "999"
        spoiled = self.edited(spoil)
        self.assertNotEqual(spoiled, self.summary)
        r, summary, pareto = self.reprice(spoiled)
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(summary, newline="") as f:
            self.assertEqual(f.read(), self.summary)
        with open(pareto, newline="") as f:
            self.assertEqual(f.read(), self.pareto)

    def test_a_summary_of_another_grid_is_refused(self):
        def move(header, row):
            if row[0] == "p003":
                row[header.index("sensor.resolution_px")] = "128"
        r, summary, _ = self.reprice(self.edited(move))
        self.assertEqual(r.returncode, 1)
        self.assertIn("p003: sensor.resolution_px = 128", r.stderr)
        with open(summary, newline="") as f:
            self.assertIn(",128,", f.read())  # left as it was

    def test_a_short_run_without_costs_never_blanks_a_number(self):
        # A short sweep (--from) whose p005 failed: it wrote no costs.
        def fail(header, row):
            if row[0] == "p005":
                row[header.index("status")] = "failed"
                for j, name in enumerate(header):
                    if name.endswith("_power_mW") or name.endswith("_mass_mg"):
                        row[j] = ""
        short = os.path.join(WORK, "failed_short")
        os.makedirs(os.path.join(short, "sweep"), exist_ok=True)
        with open(os.path.join(short, "sweep", "summary.csv"), "w", newline="") as f:
            f.write(self.edited(fail))
        r, summary, _ = self.reprice(self.summary, "--from", short)
        self.assertEqual(r.returncode, 1)
        self.assertIn("p005: its short run ended failed", r.stderr)
        with open(summary, newline="") as f:
            self.assertEqual(f.read(), self.summary)  # left as it was

    def test_a_kept_sweep_is_never_resumed(self):
        # A sweep resumes up-to-date points: --keep would hand back old costs.
        kept = os.path.join(WORK, "kept")
        os.makedirs(kept, exist_ok=True)
        with open(os.path.join(kept, "anything"), "w") as f:
            f.write("x")
        r, _, _ = self.reprice(self.summary, "--keep", kept)
        self.assertEqual(r.returncode, 2)
        self.assertIn("is not empty", r.stderr)
        r, _, _ = self.reprice(self.summary, "--keep", kept, "--from", kept)
        self.assertEqual(r.returncode, 2)
        self.assertIn("not allowed with", r.stderr)

    def test_a_file_that_is_not_a_summary_is_refused(self):
        r, _, _ = self.reprice("just,some\n1,2\n")
        self.assertEqual(r.returncode, 2)
        self.assertIn("expected `point` and `status` columns", r.stderr)


if __name__ == "__main__":
    if BEELOOP is None:
        print(__doc__)
        sys.exit(2)
    unittest.main(argv=sys.argv[:1])
