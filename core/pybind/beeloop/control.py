"""beeloop's control-design library (C++ beeloop::control) from Python.

The same functions the C++ controllers design with, so that a controller
written in Python gets the same gain K as `hover_controller` for the same
poles (beeloop/examples/hover_law.py):

    A, B = beeloop.control.linearize_hover(mass_kg=500e-6, inertia_zz_kgm2=1.31e-9)
    K, achieved = beeloop.control.place_poles(A, B, [-4+3j, -4-3j, -3+3j, -3-3j, -6+6j, -6-6j])
    K, poles = beeloop.control.solve_lqr(A, B, Q, R)
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from . import _core

__all__ = ["linearize_hover", "place_poles", "solve_lqr"]


def linearize_hover(mass_kg: float, inertia_zz_kgm2: float) -> tuple[np.ndarray, np.ndarray]:
    """A (6 x 6) and B (6 x 2) of eqs. (1)-(3) about hover, for the state
    [x, x', y, y', psi, psi'] in body axes and the input [F, tau]."""
    return _core.linearize_hover(float(mass_kg), float(inertia_zz_kgm2))


def place_poles(A: np.ndarray, B: np.ndarray,
                poles: Sequence[complex]) -> tuple[np.ndarray, np.ndarray]:
    """K with eig(A - B K) = poles (Kautsky-Nichols-Van Dooren, as MATLAB's
    `place`), and the poles achieved. Complex poles come in conjugate pairs."""
    return _core.place_poles(np.asarray(A, dtype=np.float64), np.asarray(B, dtype=np.float64),
                             np.asarray(poles, dtype=np.complex128))


def solve_lqr(A: np.ndarray, B: np.ndarray, Q: np.ndarray,
              R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The LQR gain K = R^-1 B^T P and the closed-loop poles."""
    return _core.solve_lqr(*(np.asarray(m, dtype=np.float64) for m in (A, B, Q, R)))
