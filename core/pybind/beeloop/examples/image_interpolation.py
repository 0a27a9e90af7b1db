"""Srinivasan's Image Interpolation Algorithm in Python (numpy): the one-shot
solve of `image_interpolation` (iterations 1, no turn prior), with its
rotational response, for the flow slot.

    flow:
      plugin: python
      module: beeloop.examples.image_interpolation
      class: ImageInterpolation

The normal sums are exact integers, as the C++ plugin's are, and the solve
takes the same double operations in the same order, so the flow agrees with
`image_interpolation`'s to rounding (ctest `python.plugins` bounds it at
1e-9 relative and flies a hover on it). docs/flow-algorithms.md has the
algorithm.
"""

from __future__ import annotations

import math

import numpy as np

from beeloop.plugin import Flow, Param


class ImageInterpolation:
    """Flow from one frame pair: I2 - I1 regressed on I1's shifted differences."""

    PARAMETERS = [
        Param("shift_px", int, 1, unit="px", min=1, max=4,
              doc="Reference shift of the shifted copies (1 = the classic algorithm)"),
        Param("border_px", int, 0, unit="px", min=0, max=64,
              doc="Extra border left out on each side"),
        Param("min_eigenvalue", float, 0.05, unit="(levels/px)^2", min=1e-9,
              doc="Below this the frame counts as textureless (confidence 0)"),
    ]

    def configure(self, p: dict) -> None:
        self.s = p["shift_px"]
        self.border = p["border_px"]
        self.min_eigenvalue = p["min_eigenvalue"]

    def start(self, context) -> None:
        self.period_s = context.loop_period_s
        self.previous = None

    def step(self, frame) -> Flow:
        out = Flow()
        prev = self.previous
        if prev is not None and prev.shape == frame.image.shape:
            out = self._solve(prev, frame)
        self.previous = frame.image.astype(np.int64)
        self.previous_exposure_s = frame.exposure_time_s
        self.previous_time_s = frame.time_s
        return out

    def _solve(self, I1: np.ndarray, frame) -> Flow:
        interval_s = frame.exposure_time_s - self.previous_exposure_s
        periods = max(1.0, math.floor((frame.time_s - self.previous_time_s) / self.period_s + 0.5))
        rate_hz = 1.0 / interval_s if interval_s > 0 else 1.0 / (periods * self.period_s)
        ratio = frame.focal_x_px / frame.focal_y_px
        q = ratio if math.isfinite(ratio) and ratio > 0 else 1.0
        I2 = frame.image.astype(np.int64)
        s, m = self.s, self.s + self.border
        h, w = I1.shape
        y0, y1, x0, x1 = m, h - m, m, w - m
        count = float(max(0, x1 - x0)) * float(max(0, y1 - y0))
        if count <= 0.0:
            return Flow()
        a2 = I1[y0:y1, x0 - s:x1 - s] - I1[y0:y1, x0 + s:x1 + s]
        b2 = I1[y0 - s:y1 - s, x0:x1] - I1[y0 + s:y1 + s, x0:x1]
        e = I2[y0:y1, x0:x1] - I1[y0:y1, x0:x1]
        ys = np.arange(y0, y1, dtype=np.int64)[:, None]
        xs = np.arange(x0, x1, dtype=np.int64)[None, :]
        # Exact integer sums, as doubles (every one is far below 2^53).
        aa, ab, bb = (float(v.sum()) for v in (a2 * a2, a2 * b2, b2 * b2))
        ae, be = float((a2 * e).sum()), float((b2 * e).sum())
        aa_y, ab_y = float((a2 * a2 * ys).sum()), float((a2 * b2 * ys).sum())
        ab_x, bb_x = float((a2 * b2 * xs).sum()), float((b2 * b2 * xs).sum())
        scale = 1.0 / (4.0 * s * s * count)
        maa, mab, mbb = aa * scale, ab * scale, bb * scale
        half_trace = 0.5 * (maa + mbb)
        root = float(np.hypot(0.5 * (maa - mbb), mab))  # the C library's hypot, as C++'s
        lambda_min, lambda_max = half_trace - root, half_trace + root
        if not lambda_min >= self.min_eigenvalue:
            return Flow()
        det = aa * bb - ab * ab
        dx = 2.0 * s * (bb * ae - ab * be) / det
        dy = 2.0 * s * (aa * be - ab * ae) / det
        # Rotational response: the solve applied to the residual of the
        # rotational field r_x = q (y - cy), r_y = -(x - cx) / q.
        cx, cy = 0.5 * (w - 1), 0.5 * (h - 1)
        rhs_a = q * (aa_y - cy * aa) - (ab_x - cx * ab) / q
        rhs_b = q * (ab_y - cy * ab) - (bb_x - cx * bb) / q
        return Flow(flow_x_px_per_s=dx * rate_hz, flow_y_px_per_s=dy * rate_hz,
                    confidence=lambda_min / lambda_max, valid_pixels=int(count),
                    rotation_x_px_per_s_per_radps=(bb * rhs_a - ab * rhs_b) / det,
                    rotation_y_px_per_s_per_radps=(aa * rhs_b - ab * rhs_a) / det,
                    time_s=frame.time_s)
