#!/usr/bin/env python3
"""The numbers of docs/paper-reproduction.md: each Fig. 11 finding of the paper
checked against a Table I sweep's summary.csv, as Markdown blocks.

Usage: beeloop_paper_reproduction.py [SUMMARY | SWEEP_FOLDER] [--lk-variant SUMMARY]
                                     [--doc PAGE (--check | --update)]

SUMMARY defaults to docs/data/table1_summary.csv; a folder means its
summary.csv. Without --doc the blocks go to stdout. With --doc, each block of
PAGE between "<!-- beeloop_paper_reproduction.py NAME -->" and "<!-- end NAME -->"
is compared with (--check: exit 1 and name the stale blocks) or replaced by
(--update) the block NAME computed here.

Conventions (also printed in the "conventions" block):
- Panels are (flow.plugin, environment.wind), never pooled.
- Cells are "median [q1, q3] (n)": quartiles are Tukey's hinges (the medians
  of the lower and upper halves, the middle value in both), as
  beeloop_sweep_medians.py does.
- Points that did not complete (status other than "completed", e.g. hit the
  ground) are left out of every statistic and counted.
- A completed point whose convergence time does not exist (it never stayed
  under 0.1 m/s) gets the run length (--run-length, 120 s) as its
  convergence time: censored at the worst value, so it ranks last.
- Spearman's rho: Pearson correlation of the ranks, ties given their average
  rank; "-" where either side is constant or n < 3. Direction: "paper" when
  rho has the paper's sign and |rho| >= 0.3, "opposite" when it has the
  other sign and |rho| >= 0.3, "flat" otherwise.
- Verdicts (block "verdicts"): one rule for every trend and for LK against
  II, from the directions within the slices that hold the other axes fixed,
  a sign test and the pooled direction (block_verdicts says the thresholds);
  for the true metrics and the estimate's alike.
Pure standard library; the same input gives the same bytes.
"""
import argparse
import math
import os
import re
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from beeloop_script import BadInput, read_csv_rows  # noqa: E402
from beeloop_metrics import Metric as M  # noqa: E402  (generated: beeloop metrics --python)
from beeloop_sweep_medians import hinges  # noqa: E402

NAME = "beeloop_paper_reproduction.py"
FLOW, WIND = "flow.plugin", "environment.wind"
RES, FOV, RATE = "sensor.resolution_px", "sensor.fov_deg", "run.loop_rate_hz"
VEL, CONV = M.max_abs_velocity_mps, M.convergence_time_s
METRICS = [(VEL, "max abs(X') (m/s)", "{:.3f}"), (CONV, "convergence time (s)", "{:.2f}")]
# The same of the controller's flow-based estimate of X': the paper's Fig. 10
# caption has the metrics "measured from X-hat for Fig. 11", its Fig. 11
# caption the convergence time of X-hat and the maximum of X-dot, its
# Section IV text both of X-dot.
ALL_METRICS = METRICS + [
    (M.max_abs_velocity_estimate_mps, "estimate's max abs(X') (m/s)", "{:.3f}"),
    (M.convergence_time_estimate_s, "estimate's convergence time (s)", "{:.2f}")]
FACTORS = [(RES, "resolution (px)", "a"), (FOV, "field of view (deg)", "c"),
           (RATE, "loop rate (Hz)", "b")]
# The paper's sign of the factor-metric trend (Section IV): resolution and
# loop rate lower both metrics, a wider field of view raises both.
PAPER_SIGN = {RES: -1, RATE: -1, FOV: +1}
THRESHOLD = 0.3
# G at 64 px, 90 deg (px/s per m/s, lateral): the emulated bench's calibration
# pan of configs/hover_hwil_emulated.yaml (docs/hardware.md).
GAIN_64_90 = 17.585


def number(text):
    try:
        return float(text)
    except (TypeError, ValueError):
        return math.nan


def ranks(values):
    order = sorted(range(len(values)), key=lambda i: values[i])
    r = [0.0] * len(values)
    i = 0
    while i < len(order):
        j = i
        while j + 1 < len(order) and values[order[j + 1]] == values[order[i]]:
            j += 1
        for k in range(i, j + 1):
            r[order[k]] = (i + j) / 2 + 1
        i = j + 1
    return r


def spearman(x, y):
    """Spearman's rho with average ranks for ties; None when undefined."""
    if len(x) < 3:
        return None
    rx, ry = ranks(x), ranks(y)
    mx, my = sum(rx) / len(rx), sum(ry) / len(ry)
    sxy = sum((a - mx) * (b - my) for a, b in zip(rx, ry))
    sxx = sum((a - mx) ** 2 for a in rx)
    syy = sum((b - my) ** 2 for b in ry)
    if sxx == 0 or syy == 0:
        return None
    return sxy / math.sqrt(sxx * syy)


def median(v):
    s = sorted(v)
    n = len(s)
    return s[n // 2] if n % 2 else (s[n // 2 - 1] + s[n // 2]) / 2


def fmt_rho(rho):
    return "-" if rho is None else f"{rho:+.2f}"


def direction(rho, sign):
    if rho is None or abs(rho) < THRESHOLD:
        return "flat"
    return "paper" if (rho > 0) == (sign > 0) else "opposite"


def levels(rows, key):
    return sorted({r[key] for r in rows}, key=float)


def in_order(rows, key):
    seen = []
    for r in rows:
        if r[key] not in seen:
            seen.append(r[key])
    return seen


class Sweep:
    def __init__(self, rows, run_length, lk="lucas_kanade"):
        self.rows = rows
        self.run_length = run_length
        self.lk = lk  # the flow.plugin that is "LK" in (d)
        self.panels = [(f, w) for f in in_order(rows, FLOW) for w in in_order(rows, WIND)
                       if any(r[FLOW] == f and r[WIND] == w for r in rows)]

    def value(self, r, metric):
        """The metric of a completed point (convergence time censored), else None."""
        if r[M.status] != "completed" or metric not in r:
            return None
        v = number(r[metric])
        if math.isnan(v):
            return self.run_length if metric in (CONV, M.convergence_time_estimate_s) else None
        return v

    def panel(self, p):
        return [r for r in self.rows if (r[FLOW], r[WIND]) == p]


def cell(values, fmt):
    if not values:
        return "-"
    q1, q3 = hinges(values)
    return f"{fmt.format(median(values))} [{fmt.format(q1)}, {fmt.format(q3)}] ({len(values)})"


def block_conventions(s):
    out = [f"Source: `{s.source}`, {len(s.rows)} points; run length for censored "
           f"convergence times {s.run_length:g} s. Cells: median [Tukey hinges] (n over "
           f"completed points). Spearman's rho over completed points, ties at average "
           f"rank; direction \"paper\" / \"opposite\" at |rho| >= {THRESHOLD}, "
           f"\"flat\" below.", "",
           "| panel | points | completed | converged | completed, never converged (censored) |",
           "|---|---|---|---|---|"]
    for p in s.panels:
        rows = s.panel(p)
        done = [r for r in rows if r[M.status] == "completed"]
        conv = [r for r in done if not math.isnan(number(r[CONV]))]
        out.append(f"| {', '.join(p)} | {len(rows)} | {len(done)} | {len(conv)} | "
                   f"{len(done) - len(conv)} |")
    return out


def block_factor(s, factor):
    vals = levels(s.rows, factor)
    sign = PAPER_SIGN[factor]
    out = [f"| panel, metric | " + " | ".join(vals) +
           f" | not completed | rho (n) | direction (paper: {'+' if sign > 0 else '-'}) |",
           "|---" * (len(vals) + 4) + "|"]
    for p in s.panels:
        rows = s.panel(p)
        lost = sum(r[M.status] != "completed" for r in rows)
        for metric, title, fmt in ALL_METRICS:
            if metric not in rows[0]:
                continue
            cells, xs, ys = [], [], []
            for v in vals:
                got = [s.value(r, metric) for r in rows if r[factor] == v]
                got = [g for g in got if g is not None]
                cells.append(cell(got, fmt))
                xs += [float(v)] * len(got)
                ys += got
            rho = spearman(xs, ys)
            out.append(f"| {', '.join(p)}, {title} | " + " | ".join(cells) +
                       f" | {lost} | {fmt_rho(rho)} ({len(xs)}) | {direction(rho, sign)} |")
    return out


def block_lk_vs_ii(s):
    key = lambda r: (r[WIND], r[RES], r[FOV], r[RATE])  # noqa: E731
    lk = {key(r): r for r in s.rows if r[FLOW] == s.lk}
    ii = {key(r): r for r in s.rows if r[FLOW] == "image_interpolation"}
    pairs = sorted(set(lk) & set(ii), key=lambda k: (k[0], float(k[1]), float(k[2]), float(k[3])))
    out = ["| wind | resolution | metric | pairs | both completed | LK better | II better | "
           "tie | only LK completed | only II completed | median LK - II [hinges] |",
           "|---|---|---|---|---|---|---|---|---|---|---|"]
    groups = []
    for w in in_order(s.rows, WIND):
        for res in levels(s.rows, RES) + ["all"]:
            groups.append((w, res))
    groups.append(("all", "all"))
    for w, res in groups:
        mine = [k for k in pairs if w in ("all", k[0]) and res in ("all", k[1])]
        for metric, title, fmt in METRICS:
            better_lk = better_ii = tie = only_lk = only_ii = 0
            diffs = []
            for k in mine:
                a, b = s.value(lk[k], metric), s.value(ii[k], metric)
                if a is None and b is None:
                    continue
                if b is None:
                    only_lk += 1
                elif a is None:
                    only_ii += 1
                else:
                    diffs.append(a - b)
                    better_lk += a < b
                    better_ii += a > b
                    tie += a == b
            n = len(diffs)
            frac = lambda c: f"{c} ({c / n:.0%})" if n else "0"  # noqa: E731
            out.append(f"| {w} | {res} | {title} | {len(mine)} | {n} | {frac(better_lk)} | "
                       f"{frac(better_ii)} | {tie} | {only_lk} | {only_ii} | "
                       f"{cell(diffs, '{:+.3f}' if metric == VEL else '{:+.2f}')} |")
    return out


def quadratic(xs, ys):
    """Least-squares y = a x^2 + b x + c (normal equations, Cramer's rule)."""
    s = [sum(x ** k for x in xs) for k in range(5)]
    t = [sum(y * x ** k for x, y in zip(xs, ys)) for k in (2, 1, 0)]
    m = [[s[4], s[3], s[2]], [s[3], s[2], s[1]], [s[2], s[1], s[0]]]
    det = lambda a: (a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1])  # noqa: E731
                     - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
                     + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]))
    d = det(m)
    coef = []
    for col in range(3):
        mc = [row[:] for row in m]
        for i in range(3):
            mc[i][col] = t[i]
        coef.append(det(mc) / d)
    return coef


def vertex_px(log2_x):
    """The vertex in px, or "-" for a straight line (no vertex) or one beyond 2^60 px."""
    return "-" if math.isnan(log2_x) or abs(log2_x) > 60 else f"{2 ** log2_x:.0f}"


def block_parabola(s):
    out = ["Quadratic least-squares fit of the per-level medians against "
           "x = log2(resolution px) (the levels are equally spaced in x): a > 0 opens "
           "upwards (U, a minimum), a < 0 downwards (a maximum, an inverted U); the "
           "vertex is at x = -b / 2a.", "",
           "| panel, metric | medians 32 / 64 / 128 / 256 px | a | vertex (px) | "
           "vertex inside 32-256 px | shape |",
           "|---|---|---|---|---|---|"]
    vals = levels(s.rows, RES)
    for p in s.panels:
        rows = s.panel(p)
        for metric, title, fmt in METRICS:
            xs, ys = [], []
            for v in vals:
                got = [s.value(r, metric) for r in rows if r[RES] == v]
                got = [g for g in got if g is not None]
                if got:
                    xs.append(math.log2(float(v)))
                    ys.append(median(got))
            if len(xs) < 3:
                out.append(f"| {', '.join(p)}, {title} | - | - | - | - | - |")
                continue
            a, b, _ = quadratic(xs, ys)
            vx = -b / (2 * a) if a != 0 else math.nan
            inside = min(xs) <= vx <= max(xs)
            shape = ("U (minimum inside)" if a > 0 else "inverted U (maximum inside)") \
                if inside else ("convex, monotone over the range" if a > 0
                                else "concave, monotone over the range")
            out.append(f"| {', '.join(p)}, {title} | " +
                       " / ".join(fmt.format(y) for y in ys) +
                       f" | {a:+.4f} | {vertex_px(vx)} | {'yes' if inside else 'no'} | {shape} |")
    return out


def block_independence(s):
    out = ["Spearman's rho of each factor against the metric within every slice that "
           "fixes the other two factors (the panel fixed too); \"same sign\" counts the "
           "slices whose rho has the sign of the panel's overall rho (from the factor "
           "blocks), \"paper\" those with the paper's sign; slices with rho undefined "
           "(constant, or under 3 completed points) are counted apart.", "",
           "| factor | panel, metric | slices | overall rho | same sign | paper's sign | "
           "opposite to paper | rho = 0 or undefined | median slice rho |",
           "|---|---|---|---|---|---|---|---|---|"]
    for factor, fname, _ in FACTORS:
        others = [f for f, _, _ in FACTORS if f != factor]
        sign = PAPER_SIGN[factor]
        for p in s.panels:
            rows = s.panel(p)
            for metric, title, _ in METRICS:
                xs, ys = [], []
                for r in rows:
                    v = s.value(r, metric)
                    if v is not None:
                        xs.append(float(r[factor]))
                        ys.append(v)
                overall = spearman(xs, ys)
                slices = sorted({tuple(r[o] for o in others) for r in rows},
                                key=lambda k: tuple(float(x) for x in k))
                rhos = []
                for sl in slices:
                    sx, sy = [], []
                    for r in rows:
                        if tuple(r[o] for o in others) == sl:
                            v = s.value(r, metric)
                            if v is not None:
                                sx.append(float(r[factor]))
                                sy.append(v)
                    rhos.append(spearman(sx, sy))
                defined = [x for x in rhos if x is not None and x != 0]
                same = sum(1 for x in defined if overall is not None and (x > 0) == (overall > 0))
                paper = sum(1 for x in defined if (x > 0) == (sign > 0))
                med = fmt_rho(median(defined)) if defined else "-"
                out.append(f"| {fname} | {', '.join(p)}, {title} | {len(slices)} | "
                           f"{fmt_rho(overall)} | {same if overall is not None else '-'} | "
                           f"{paper} | {len(defined) - paper} | {len(rhos) - len(defined)} | "
                           f"{med} |")
    return out


# The one rule for every verdict of a trend (findings a, b, c) and of LK
# against II (d); docs/paper-reproduction.md, "The rule".
SLICE_SHARE = 2 / 3  # of the slices with a direction
SIGN_TEST_P = 0.05   # two-sided


def sign_test(k, m):
    """Two-sided sign test: the chance of a split at least as uneven as k of m
    under a fair coin."""
    if m == 0:
        return 1.0
    k = max(k, m - k)
    tail = sum(math.comb(m, i) for i in range(k, m + 1)) / 2 ** m
    return min(1.0, 2 * tail)


def judge(agree, oppose, pooled_direction):
    """The verdict from the slices' directions (agree / oppose the paper) and
    the pooled direction ("paper", "opposite", "flat")."""
    m = agree + oppose
    p = sign_test(agree, m)
    if m and agree / m >= SLICE_SHARE and p <= SIGN_TEST_P and pooled_direction != "opposite":
        return "reproduced", p
    if m and oppose / m >= SLICE_SHARE and p <= SIGN_TEST_P and pooled_direction != "paper":
        return "contradicted", p
    return "not reproduced", p


def slice_trends(s, rows, factor, metric):
    """{slice: (rho, relative change from the factor's lowest to highest level)}
    over the slices that hold the other two Table I axes fixed."""
    others = [f for f, _, _ in FACTORS if f != factor]
    out = {}
    for sl in sorted({tuple(r[o] for o in others) for r in rows},
                     key=lambda k: tuple(float(x) for x in k)):
        pts = [(float(r[factor]), s.value(r, metric)) for r in rows
               if tuple(r[o] for o in others) == sl]
        pts = sorted((x, y) for x, y in pts if y is not None)
        rho = spearman([x for x, _ in pts], [y for _, y in pts])
        change = None
        if len(pts) >= 2 and pts[0][0] != pts[-1][0] and pts[0][1] > 0:
            change = (pts[-1][1] - pts[0][1]) / pts[0][1]
        out[sl] = (rho, change)
    return dict(others=others, slices=out)


def interaction(s, trends, sign):
    """Where the slices agree with the paper at some levels of a held axis and
    oppose it at others: "AXIS: paper at ..., opposite at ...", else ""."""
    notes = []
    for i, axis in enumerate(trends["others"]):
        by_level = {}
        for sl, (rho, _) in trends["slices"].items():
            if rho is not None and rho != 0:
                by_level.setdefault(sl[i], []).append((rho > 0) == (sign > 0))
        paper = [v for v, d in by_level.items() if len(d) >= 2 and sum(d) / len(d) >= SLICE_SHARE]
        opposite = [v for v, d in by_level.items()
                    if len(d) >= 2 and (len(d) - sum(d)) / len(d) >= SLICE_SHARE]
        if paper and opposite:
            name = dict((f, n) for f, n, _ in FACTORS)[axis].split(" (")[0]
            notes.append(f"{name}: paper's at {', '.join(sorted(paper, key=float))}; "
                         f"opposite at {', '.join(sorted(opposite, key=float))}")
    return "; ".join(notes)


def verdict_rows(s):
    """Every verdict of the rule, as dicts: finding, panel, metric, pooled (rho
    text), slices ("paper / opposite / none"), p, change, verdict, interaction."""
    out = []
    for factor, fname, letter in FACTORS:
        sign = PAPER_SIGN[factor]
        for p in s.panels:
            rows = s.panel(p)
            for metric, title, _ in ALL_METRICS:
                if metric not in rows[0]:
                    continue
                xs, ys = [], []
                for r in rows:
                    v = s.value(r, metric)
                    if v is not None:
                        xs.append(float(r[factor]))
                        ys.append(v)
                pooled = spearman(xs, ys)
                trends = slice_trends(s, rows, factor, metric)
                dirs = [rho for rho, _ in trends["slices"].values()]
                agree = sum(1 for d in dirs if d is not None and d != 0 and (d > 0) == (sign > 0))
                oppose = sum(1 for d in dirs if d is not None and d != 0 and (d > 0) != (sign > 0))
                verdict, pv = judge(agree, oppose, direction(pooled, sign))
                changes = [c for _, c in trends["slices"].values() if c is not None]
                out.append(dict(
                    finding=f"({letter}) {fname}", panel=", ".join(p), metric=title,
                    pooled=fmt_rho(pooled),
                    slices=f"{agree} / {oppose} / {len(dirs) - agree - oppose}", p=f"{pv:.3g}",
                    change=f"{median(changes):+.1%}" if changes else "-", verdict=verdict,
                    interaction=interaction(s, trends, sign)))
    # (d): each pair of points that differ only in the algorithm is a slice;
    # the paper's direction is LK lower.
    key = lambda r: (r[WIND], r[RES], r[FOV], r[RATE])  # noqa: E731
    lk = {key(r): r for r in s.rows if r[FLOW] == s.lk}
    ii = {key(r): r for r in s.rows if r[FLOW] == "image_interpolation"}
    for w in in_order(s.rows, WIND):
        pairs = sorted(k for k in set(lk) & set(ii) if k[0] == w)
        for metric, title, _ in ALL_METRICS:
            if metric not in s.rows[0]:
                continue
            better, worse, ties, ratios = 0, 0, 0, []
            by = {RES: {}, FOV: {}}
            for k in pairs:
                a, b = s.value(lk[k], metric), s.value(ii[k], metric)
                if a is None or b is None:
                    continue
                if a == b:
                    ties += 1
                    continue
                better += a < b
                worse += a > b
                if a > 0:
                    ratios.append(b / a)
                for axis, level in ((RES, k[1]), (FOV, k[2])):
                    by[axis].setdefault(level, []).append(a < b)
            verdict, pv = judge(better, worse, "flat")
            notes = []
            for axis in (RES, FOV):
                name = dict((f, n) for f, n, _ in FACTORS)[axis].split(" (")[0]
                lk_at = [v for v, d in by[axis].items() if len(d) >= 2 and sum(d) / len(d) >= SLICE_SHARE]
                ii_at = [v for v, d in by[axis].items()
                         if len(d) >= 2 and (len(d) - sum(d)) / len(d) >= SLICE_SHARE]
                if lk_at and ii_at:
                    notes.append(f"{name}: LK better at {', '.join(sorted(lk_at, key=float))}; "
                                 f"II better at {', '.join(sorted(ii_at, key=float))}")
            out.append(dict(
                finding="(d) LK better than II", panel=f"LK and II, {w}", metric=title,
                pooled="-", slices=f"{better} / {worse} / {ties}", p=f"{pv:.3g}",
                change=f"II / LK {median(ratios):.2f}" if ratios else "-", verdict=verdict,
                interaction="; ".join(notes)))
    return out


def block_verdicts(s):
    out = ["Every verdict by one rule (\"The rule\" above): the direction of the effect "
           "within each slice that holds the other two axes (and the panel) fixed, its "
           f"share and a two-sided sign test: **reproduced** when at least "
           f"{SLICE_SHARE:.0%} of the slices with a direction go the paper's way at "
           f"p <= {SIGN_TEST_P} and the pooled rho is not opposite (|rho| >= {THRESHOLD}), "
           "**contradicted** the same the other way, **not reproduced** otherwise. "
           "Change: the median over the slices of the metric's relative change from the "
           "factor's lowest to its highest level. Interaction: a held axis at some of "
           "whose levels the slices go the paper's way, and at others the opposite.", "",
           "| finding | panel | metric | pooled rho | slices paper / opposite / none | "
           "sign test p | median change | verdict | interaction |",
           "|---|---|---|---|---|---|---|---|---|"]
    for v in verdict_rows(s):
        out.append(f"| {v['finding']} | {v['panel']} | {v['metric']} | {v['pooled']} | "
                   f"{v['slices']} | {v['p']} | {v['change']} | {v['verdict']} | "
                   f"{v['interaction']} |")
    return out


def block_lk_variant(s, variant):
    """The verdicts of LK's panels and of (d) with `variant`'s LK in place of
    the sweep's own, beside the own LK's, and whether they change."""
    ours = {(v["finding"], v["panel"].replace(s.lk, "LK"), v["metric"]): v
            for v in verdict_rows(s) if s.lk in v["panel"] or v["finding"].startswith("(d)")}
    theirs = {(v["finding"], v["panel"].replace(variant.lk, "LK"), v["metric"]): v
              for v in verdict_rows(variant)
              if variant.lk in v["panel"] or v["finding"].startswith("(d)")}
    out = [f"LK's verdicts with `{s.lk}` (the sweep's LK) and with `{variant.lk}` "
           f"({len([r for r in variant.rows if r[FLOW] == variant.lk])} points), by the same "
           "rule; (d) pairs each LK with the same II points. Slices: paper / opposite / "
           "none.", "",
           f"| finding | panel | metric | `{s.lk}` slices | verdict | `{variant.lk}` slices | "
           "verdict | median change (II / LK for d), each | changed |",
           "|---|---|---|---|---|---|---|---|---|"]
    changed = 0
    for k, a in ours.items():
        b = theirs.get(k)
        if b is None:
            continue
        differs = a["verdict"] != b["verdict"]
        changed += differs
        out.append(f"| {k[0]} | {k[1]} | {k[2]} | {a['slices']} | {a['verdict']} | "
                   f"{b['slices']} | {b['verdict']} | "
                   f"{a['change'].replace('II / LK ', '')} / {b['change'].replace('II / LK ', '')} | "
                   f"{'**yes**' if differs else ''} |")
    out += ["", f"{changed} of {len([k for k in ours if k in theirs])} verdicts change."]
    return out


def block_shift(s):
    vals_res, vals_fov, vals_rate = levels(s.rows, RES), levels(s.rows, FOV), levels(s.rows, RATE)
    out = [f"Image shift per frame (px) at 1 m/s lateral: G / rate, with G scaled from "
           f"the measured {GAIN_64_90} px/s per m/s at 64 px, 90 deg as "
           f"G = {GAIN_64_90} (res / 64) tan(45 deg) / tan(fov / 2) (the pinhole focal "
           f"length in px; the scene's depths held fixed). At the sweep's typical "
           f"max |X'| of 0.2 m/s multiply by 0.2.", "",
           "| resolution, fov | " + " | ".join(f"{v} Hz" for v in vals_rate) + " |",
           "|---" * (len(vals_rate) + 1) + "|"]
    for res in vals_res:
        for fov in vals_fov:
            g = GAIN_64_90 * float(res) / 64 / math.tan(math.radians(float(fov)) / 2)
            out.append(f"| {res} px, {fov} deg | " +
                       " | ".join(f"{g / float(rate):.3f}" for rate in vals_rate) + " |")
    return out


def block_fig10(s):
    """The sweep's points at the paper's Fig. 10 configuration (LK, 64 px, 90 deg,
    100 Hz), both gusts: the model side of Fig. 10."""
    cols = [(VEL, "max abs(X') (m/s)", "{:.3f}"), (CONV, "convergence time (s)", "{:.2f}"),
            (M.max_abs_velocity_estimate_mps, "max abs(X' estimate) (m/s)", "{:.3f}"),
            (M.convergence_time_estimate_s, "convergence time of the estimate (s)", "{:.2f}")]
    out = ["| point | wind | status | " + " | ".join(t for _, t, _ in cols) + " |",
           "|---" * (len(cols) + 3) + "|"]
    for r in s.rows:
        if (r[FLOW], r[RES], r[FOV], r[RATE]) == ("lucas_kanade", "64", "90", "100"):
            cells = []
            for c, _, f in cols:
                v = number(r.get(c))
                cells.append("-" if math.isnan(v) else f.format(v))
            out.append(f"| {r.get('point', '')} | {r[WIND]} | {r[M.status]} | " +
                       " | ".join(cells) + " |")
    return out


def blocks(s, variant=None):
    out = {"conventions": block_conventions(s), "fig10": block_fig10(s)}
    if variant is not None:
        out["lk_variant"] = block_lk_variant(s, variant)
    for factor, _, panel_letter in FACTORS:
        out[f"fig11{panel_letter}"] = block_factor(s, factor)
    out["fig11d"] = block_lk_vs_ii(s)
    out["fig11e"] = block_parabola(s)
    out["independence"] = block_independence(s)
    out["shift"] = block_shift(s)
    out["verdicts"] = block_verdicts(s)
    return {k: "\n".join(v) for k, v in out.items()}


BLOCK = re.compile(r"(<!-- " + re.escape(NAME) + r" (\w+) -->\n)(.*?)(<!-- end \2 -->)", re.S)


def apply_doc(text, computed):
    """(new text, stale names, unknown names) with every block of `text` replaced."""
    stale, unknown = [], []

    def sub(m):
        name = m.group(2)
        if name not in computed:
            unknown.append(name)
            return m.group(0)
        body = "\n" + computed[name] + "\n\n"
        if m.group(3) != body:
            stale.append(name)
        return m.group(1) + body + m.group(4)

    return BLOCK.sub(sub, text), stale, unknown


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("summary", nargs="?", default="docs/data/table1_summary.csv",
                    help="a sweep's summary.csv or its folder")
    ap.add_argument("--run-length", type=float, default=120.0,
                    help="seconds given to a completed point that never converged")
    ap.add_argument("--lk-variant", metavar="SUMMARY",
                    help="a sweep of another LK over the same grid (its one flow.plugin): "
                         "block lk_variant sets its verdicts beside the sweep's LK's")
    ap.add_argument("--lk-variant-plugin", default="lucas_kanade_opencv", metavar="NAME",
                    help="the variant's flow.plugin where its summary has no such column "
                         "(a sweep that sets it for every point)")
    ap.add_argument("--doc", help="a page with the generated blocks")
    mode = ap.add_mutually_exclusive_group()
    mode.add_argument("--check", action="store_true", help="exit 1 if a block of --doc is stale")
    mode.add_argument("--update", action="store_true", help="rewrite the blocks of --doc")
    a = ap.parse_args()
    path = a.summary
    if os.path.isdir(path):
        path = os.path.join(path, "summary.csv")
    try:
        rows = read_csv_rows(path, "a sweep's summary.csv (beeloop sweep)")
        for k in (FLOW, WIND, RES, FOV, RATE, M.status, VEL, CONV):
            if not rows or k not in rows[0]:
                raise BadInput(f"{path}: expected a column '{k}'")
        if a.doc:
            with open(a.doc) as f:
                text = f.read()
    except BadInput as e:
        print(e, file=sys.stderr)
        return 2
    except OSError as e:
        print(f"{a.doc}: cannot read: {e}", file=sys.stderr)
        return 2
    s = Sweep(rows, a.run_length)
    s.source = os.path.basename(os.path.normpath(path))
    variant = None
    if a.lk_variant:
        vpath = a.lk_variant
        if os.path.isdir(vpath):
            vpath = os.path.join(vpath, "summary.csv")
        try:
            vrows = read_csv_rows(vpath, "a sweep's summary.csv (beeloop sweep)")
        except BadInput as e:
            print(e, file=sys.stderr)
            return 2
        if vrows and FLOW not in vrows[0]:
            # A sweep that sets flow.plugin for every point (not an axis) has no such column.
            for r in vrows:
                r[FLOW] = a.lk_variant_plugin
        plugins = sorted({r.get(FLOW, "") for r in vrows})
        if len(plugins) != 1 or plugins[0] in ("", "image_interpolation"):
            print(f"{vpath}: expected the points of one LK flow.plugin, found "
                  f"{', '.join(plugins) or 'none'}", file=sys.stderr)
            return 2
        ii = [r for r in rows if r[FLOW] == "image_interpolation"]
        variant = Sweep(ii + vrows, a.run_length, lk=plugins[0])
    computed = blocks(s, variant)
    if not a.doc:
        for name, body in computed.items():
            print(f"<!-- {NAME} {name} -->\n\n{body}\n\n<!-- end {name} -->\n")
        return 0
    new, stale, unknown = apply_doc(text, computed)
    if unknown:
        print(f"{a.doc}: unknown blocks: {', '.join(unknown)}", file=sys.stderr)
        return 2
    if a.update:
        if new != text:
            with open(a.doc, "w") as f:
                f.write(new)
        return 0
    if stale:
        print(f"{a.doc}: stale blocks ({', '.join(stale)}); regenerate with "
              f"{NAME} {a.summary} --doc {a.doc} --update", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
