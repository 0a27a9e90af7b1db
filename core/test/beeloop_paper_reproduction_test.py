#!/usr/bin/env python3
"""Tests of core/python/beeloop_paper_reproduction.py: docs/paper-reproduction.md's
generated blocks are current for docs/data/table1_summary.csv, the output is
deterministic, and on a small synthetic sweep written here the medians, hinges,
counts, censoring, Spearman's rho and the LK/II pairing equal values worked out
by hand. Run from anywhere: python3 core/test/beeloop_paper_reproduction_test.py
"""
import csv
import math
import os
import subprocess
import sys
import tempfile
import unittest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SCRIPT = os.path.join(ROOT, "core", "python", "beeloop_paper_reproduction.py")
sys.path.insert(0, os.path.join(ROOT, "core", "python"))
import beeloop_paper_reproduction as rep  # noqa: E402


def run(*args):
    return subprocess.run([sys.executable, SCRIPT, *args], cwd=ROOT,
                          capture_output=True, text=True)


def block(text, name):
    start = text.index(f"<!-- beeloop_paper_reproduction.py {name} -->")
    return text[start:text.index(f"<!-- end {name} -->", start)]


def row(text, prefix):
    for line in text.splitlines():
        if line.startswith("| " + prefix + " |"):
            return [c.strip() for c in line.strip("|").split("|")]
    raise AssertionError(f"no row '{prefix}' in:\n{text}")


class Doc(unittest.TestCase):
    def test_page_is_current(self):
        r = run("docs/data/table1_summary.csv", "--lk-variant",
                "docs/data/table1_lk_opencv_summary.csv", "--doc", "docs/paper-reproduction.md",
                "--check")
        self.assertEqual(r.returncode, 0, r.stderr)

    def test_deterministic_and_folder_argument(self):
        a, b = run("docs/data/table1_summary.csv"), run("docs/data/table1_summary.csv")
        self.assertEqual(a.returncode, 0, a.stderr)
        self.assertEqual(a.stdout, b.stdout)
        with tempfile.TemporaryDirectory() as d:
            with open(os.path.join(ROOT, "docs", "data", "table1_summary.csv")) as f:
                text = f.read()
            with open(os.path.join(d, "summary.csv"), "w") as f:
                f.write(text)
            c = run(d)
        self.assertEqual(c.returncode, 0, c.stderr)
        self.assertEqual(c.stdout, a.stdout.replace("`table1_summary.csv`", "`summary.csv`"))

    def test_missing_input(self):
        r = run("no/such/summary.csv")
        self.assertEqual(r.returncode, 2)
        self.assertIn("no such file", r.stderr)


class Spearman(unittest.TestCase):
    def test_known_values(self):
        self.assertAlmostEqual(rep.spearman([1, 2, 3, 4], [10, 20, 30, 40]), 1.0)
        self.assertAlmostEqual(rep.spearman([1, 2, 3, 4], [4, 3, 2, 1]), -1.0)
        # ranks of y: 1, 2.5, 2.5, 4 -> 4.5 / sqrt(5 * 4.5)
        self.assertAlmostEqual(rep.spearman([1, 2, 3, 4], [1, 2, 2, 3]), 4.5 / math.sqrt(22.5))
        self.assertIsNone(rep.spearman([1, 2, 3], [5, 5, 5]))
        self.assertIsNone(rep.spearman([1, 2], [1, 2]))


# Synthetic sweep: one gust, resolutions 32/64, fields of view 70/90/110, one
# rate. LK: max |X'| = base(res) + f(fov), base 0.5 / 0.3, f 0 / 0.01 / 0.05;
# II: LK's + 0.1; convergence time 10 x max |X'|. II at 32 px, 110 deg hit the
# ground; II at 64 px, 90 deg never converged (censored at 120 s).
BASE = {"32": 0.5, "64": 0.3}
FOVT = {"70": 0.0, "90": 0.01, "110": 0.05}


def synthetic(path):
    cols = ["point", rep.FLOW, rep.WIND, rep.RES, rep.FOV, rep.RATE, "status", rep.VEL, rep.CONV]
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        i = 0
        for flow, extra in (("lucas_kanade", 0.0), ("image_interpolation", 0.1)):
            for res in ("32", "64"):
                for fov in ("70", "90", "110"):
                    vel = round(BASE[res] + FOVT[fov] + extra, 6)
                    status, conv = "completed", f"{round(10 * vel, 6)}"
                    if flow == "image_interpolation" and (res, fov) == ("32", "110"):
                        status, conv = "hit_ground", "nan"
                    if flow == "image_interpolation" and (res, fov) == ("64", "90"):
                        conv = "nan"
                    w.writerow([f"p{i:03d}", flow, "impulse", res, fov, "40", status, vel, conv])
                    i += 1


class Synthetic(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "summary.csv")
            synthetic(path)
            r = run(path)
        assert r.returncode == 0, r.stderr
        cls.out = r.stdout

    def test_counts(self):
        b = block(self.out, "conventions")
        self.assertEqual(row(b, "lucas_kanade, impulse")[1:], ["6", "6", "6", "0"])
        self.assertEqual(row(b, "image_interpolation, impulse")[1:], ["6", "5", "4", "1"])

    def test_medians_hinges_and_rho(self):
        b = block(self.out, "fig11a")
        lk = row(b, "lucas_kanade, impulse, max abs(X') (m/s)")
        # 0.50, 0.51, 0.55: median 0.51, hinges (0.50+0.51)/2, (0.51+0.55)/2
        self.assertEqual(lk[1], "0.510 [0.505, 0.530] (3)")
        self.assertEqual(lk[2], "0.310 [0.305, 0.330] (3)")
        self.assertEqual(lk[3], "0")
        # x ranks 5,5,5,2,2,2 against y ranks 4,5,6,1,2,3: rho = sqrt(13.5 / 17.5)
        self.assertEqual(lk[4], f"{-math.sqrt(13.5 / 17.5):+.2f} (6)")
        self.assertEqual(lk[5], "paper")
        ii = row(b, "image_interpolation, impulse, max abs(X') (m/s)")
        self.assertEqual(ii[1], "0.605 [0.600, 0.610] (2)")
        self.assertEqual(ii[3], "1")
        iic = row(b, "image_interpolation, impulse, convergence time (s)")
        # 4.0, 4.5 and the censored 120: median 4.5, hinges 4.25, 62.25
        self.assertEqual(iic[2], "4.50 [4.25, 62.25] (3)")

    def test_field_of_view_slices(self):
        b = block(self.out, "independence")
        r = row(b, "field of view (deg) | lucas_kanade, impulse, max abs(X') (m/s)")
        # one slice per resolution, each rising with the field of view; overall
        # x ranks 1.5,3.5,5.5 twice against y ranks 4,5,6,1,2,3: 8 / sqrt(16 * 17.5)
        self.assertEqual(r[2:], ["2", f"{8 / math.sqrt(16 * 17.5):+.2f}", "2", "2", "0", "0",
                                 "+1.00"])

    def test_lk_against_ii(self):
        b = block(self.out, "fig11d")
        r = row(b, "impulse | all | max abs(X') (m/s)")
        self.assertEqual(r[3:], ["6", "5", "5 (100%)", "0 (0%)", "0", "1", "0",
                                 "-0.100 [-0.100, -0.100] (5)"])

    def test_parabola(self):
        # three points on an exact parabola in log2(px): 1 + (x - 6)^2 at 32/64/128
        a, b, c = rep.quadratic([5, 6, 7], [2, 1, 2])
        self.assertAlmostEqual(a, 1)
        self.assertAlmostEqual(-b / (2 * a), 6)
        self.assertAlmostEqual(c, 37)


# The one rule on a sweep with known slices: one gust; resolutions 32/64/128
# (i = 0, 1, 2), fields of view 70/90/110 (j), rates 40/60 (k). LK:
# 0.5 - 0.1 i + 0.01 j + 0.001 k, falling with resolution in all 6 slices.
# II: 0.3 + 0.05 i at 70 deg (rising), 0.5 - 0.05 i at 90 and 110 (falling).
# Convergence time 10 x that.
def ruled(path):
    cols = ["point", rep.FLOW, rep.WIND, rep.RES, rep.FOV, rep.RATE, "status", rep.VEL, rep.CONV]
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        n = 0
        for flow in ("lucas_kanade", "image_interpolation"):
            for i, res in enumerate(("32", "64", "128")):
                for j, fov in enumerate(("70", "90", "110")):
                    for k, rate in enumerate(("40", "60")):
                        if flow == "lucas_kanade":
                            v = 0.5 - 0.1 * i + 0.01 * j + 0.001 * k
                        else:
                            v = 0.3 + 0.05 * i if fov == "70" else 0.5 - 0.05 * i
                        v = round(v, 6)
                        w.writerow([f"p{n:03d}", flow, "impulse", res, fov, rate, "completed", v,
                                    round(10 * v, 6)])
                        n += 1


class Rule(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "summary.csv")
            ruled(path)
            r = run(path)
        assert r.returncode == 0, r.stderr
        cls.out = block(r.stdout, "verdicts")

    def test_sign_test(self):
        # 11 of 12: 2 (C(12,11) + C(12,12)) / 2^12; 6 of 6: 2 / 64; 3 of 6: 1.
        self.assertAlmostEqual(rep.sign_test(11, 12), 2 * 13 / 4096)
        self.assertAlmostEqual(rep.sign_test(6, 6), 2 / 64)
        self.assertEqual(rep.sign_test(3, 6), 1.0)
        self.assertEqual(rep.sign_test(0, 0), 1.0)

    def test_every_slice_the_papers_way_is_reproduced(self):
        lk = row(self.out, "(a) resolution (px) | lucas_kanade, impulse | max abs(X') (m/s)")
        self.assertEqual(lk[4], "6 / 0 / 0")
        self.assertEqual(lk[5], "0.0312")
        self.assertEqual(lk[7], "reproduced")
        self.assertEqual(lk[8], "")

    def test_a_split_by_another_axis_is_not_reproduced_and_named(self):
        ii = row(self.out, "(a) resolution (px) | image_interpolation, impulse | max abs(X') (m/s)")
        self.assertEqual(ii[4], "4 / 2 / 0")
        self.assertEqual(ii[5], "0.688")  # 2 (C(6,4) + C(6,5) + 1) / 64
        self.assertEqual(ii[7], "not reproduced")
        self.assertEqual(ii[8], "field of view: paper's at 90, 110; opposite at 70")

    def test_lk_against_ii_pairs_and_where_each_wins(self):
        d = row(self.out, "(d) LK better than II | LK and II, impulse | max abs(X') (m/s)")
        self.assertEqual(d[4], "10 / 8 / 0")
        self.assertEqual(d[7], "not reproduced")
        self.assertEqual(d[8], "resolution: LK better at 64, 128; II better at 32; "
                               "field of view: LK better at 90, 110; II better at 70")


class LkVariant(unittest.TestCase):
    """--lk-variant: another LK over the same grid, judged by the same rule
    against the same II points, with the changed verdicts marked."""

    def test_a_reversed_resolution_trend_changes_that_verdict_only(self):
        with tempfile.TemporaryDirectory() as d:
            path, variant = os.path.join(d, "summary.csv"), os.path.join(d, "variant.csv")
            ruled(path)
            with open(path) as f:
                rows = list(csv.DictReader(f))
            with open(variant, "w", newline="") as f:
                w = csv.DictWriter(f, fieldnames=list(rows[0]))
                w.writeheader()
                for r in rows:
                    if r[rep.FLOW] != "lucas_kanade":
                        continue
                    # max |X'| rises with resolution now: 0.3 + 0.1 i.
                    i = ("32", "64", "128").index(r[rep.RES])
                    v = round(0.3 + 0.1 * i + 0.01 * ("70", "90", "110").index(r[rep.FOV]), 6)
                    w.writerow(dict(r, **{rep.FLOW: "lucas_kanade_opencv", rep.VEL: v}))
            out = run(path, "--lk-variant", variant)
            self.assertEqual(out.returncode, 0, out.stderr)
            text = block(out.stdout, "lk_variant")
            res = row(text, "(a) resolution (px) | LK, impulse | max abs(X') (m/s)")
            self.assertEqual(res[3:7], ["6 / 0 / 0", "reproduced", "0 / 6 / 0", "contradicted"])
            self.assertEqual(res[8], "**yes**")
            conv = row(text, "(a) resolution (px) | LK, impulse | convergence time (s)")
            self.assertEqual(conv[8], "")
            self.assertIn("(18 points)", text)
            # Not one LK: refused, named.
            bad = run(path, "--lk-variant", path)
            self.assertEqual(bad.returncode, 2)
            self.assertIn("expected the points of one LK flow.plugin", bad.stderr)


if __name__ == "__main__":
    unittest.main()
