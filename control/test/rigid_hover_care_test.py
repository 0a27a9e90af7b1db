#!/usr/bin/env python3
"""The 6-DOF hover LQR against scipy: rigid_hover_design_dump prints beeloop's design (its own
numeric linearisation and Riccati solver); this script derives the linear model about hover by
hand (docs/control.md), solves the CARE with scipy.linalg.solve_continuous_are, and compares the
gain and the closed-loop poles."""
import json
import subprocess
import sys

import numpy as np
import scipy.linalg

d = json.loads(subprocess.run([sys.argv[1]], check=True, capture_output=True, text=True).stdout)
m, g, b, r = d["mass_kg"], d["gravity_mps2"], d["wing_drag_Nspm"], d["wing_offset_m"]
J = np.array(d["inertia_kgm2"][0])
c_w = (d["body_thickness_m"] / 2 + 2 / 3 * d["wing_length_m"]) ** 2 * b
P, TH, V, W = 0, 3, 6, 9  # position, attitude, velocity, rate blocks
A = np.zeros((12, 12))
B = np.zeros((12, 4))
for i in range(3):
    A[P + i, V + i] = 1
    A[TH + i, W + i] = 1
# X'' = g th_z - b/m (X' + r w_z);  Y'' = -g th_y - b/m (Y' - r w_y);  Z'' = dF/m
A[V + 0, TH + 2], A[V + 0, V + 0], A[V + 0, W + 2] = g, -b / m, -b * r / m
A[V + 1, TH + 1], A[V + 1, V + 1], A[V + 1, W + 1] = -g, -b / m, b * r / m
# J w' = tau + r_w x f_drag, and the rotational drag about the lift axis
A[W + 0, W + 0] = -c_w / J[0]
A[W + 1, V + 1], A[W + 1, W + 1] = r * b / J[1], -r * r * b / J[1]
A[W + 2, V + 0], A[W + 2, W + 2] = -r * b / J[2], -r * r * b / J[2]
B[V + 2, 0] = 1 / m
for i in range(3):
    B[W + i, 1 + i] = 1 / J[i]
Q, R = np.array(d["Q"]), np.array(d["R"])
Pcare = scipy.linalg.solve_continuous_are(A, B, Q, R)
K = np.linalg.solve(R, B.T @ Pcare)
poles = np.sort_complex(np.linalg.eigvals(A - B @ K))
ours = np.sort_complex(np.array(d["poles_re"][0]) + 1j * np.array(d["poles_im"][0]))
K_ours = np.array(d["K"])
gain_error = np.abs(K_ours - K).max() / np.abs(K).max()
pole_error = np.abs(ours - poles).max() / np.abs(poles).max()
print("scipy poles:", np.array2string(poles, precision=4))
print(f"gain error {gain_error:.2e} of max |K|, pole error {pole_error:.2e} of max |pole|")
ok = gain_error < 1e-5 and pole_error < 1e-5 and poles.real.max() < 0
sys.exit(0 if ok else 1)
