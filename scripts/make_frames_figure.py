#!/usr/bin/env python3
"""Draws docs/images/frames.png: the world frame, the body frame at hover and
turned by psi in the paper's X-Z plane, and the sensor's image axes
(docs/architecture.md, "Frames and the 3-D types")."""
import math
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt

out = sys.argv[1] if len(sys.argv) > 1 else "docs/images/frames.png"
fig, axes = plt.subplots(1, 2, figsize=(9, 4.2))


def arrow(ax, origin, d, color, label, offset=(0.06, 0.06)):
    ax.annotate("", xy=(origin[0] + d[0], origin[1] + d[1]), xytext=origin,
                arrowprops=dict(arrowstyle="->", color=color, lw=2))
    ax.text(origin[0] + d[0] + offset[0], origin[1] + d[1] + offset[1], label, color=color,
            fontsize=11)


# Left: the X-Z plane (the paper's Fig. 3), the body turned by psi.
ax = axes[0]
psi = math.radians(25)
arrow(ax, (0, 0), (1.1, 0), "k", "X")
arrow(ax, (0, 0), (0, 1.1), "k", "Z (up)")
ax.text(-0.2, -0.15, "Y into the page", fontsize=9)
c = (0.9, 0.6)
x_b = (0.7 * math.sin(psi), 0.7 * math.cos(psi))
y_b = (0.7 * math.cos(psi), -0.7 * math.sin(psi))
arrow(ax, c, x_b, "tab:red", "x_b (lift)")
arrow(ax, c, y_b, "tab:blue", "y_b")
ax.plot([c[0], c[0]], [c[1], c[1] + 0.6], "k:", lw=1)
ax.text(c[0] + 0.05, c[1] + 0.35, "psi", fontsize=11)
ax.plot(c[0], c[1], "o", color="tab:green")
ax.text(c[0] - 0.45, c[1] - 0.2, "z_b (camera)\ninto the page", color="tab:green", fontsize=9)
ax.set_title("planar: psi about z_b = +Y, Z to x_b")
ax.set_xlim(-0.3, 2.0)
ax.set_ylim(-0.3, 1.6)
ax.set_aspect("equal")
ax.axis("off")

# Right: the hover attitude in 3-D and the sensor's image axes.
ax = axes[1]
ax.text(0.0, 1.8, "hover: orientation q = (1/2, -1/2, -1/2, -1/2)", fontsize=9)
ax.text(0.0, 1.65, "x_b = +Z, y_b = +X, z_b = +Y", fontsize=9)
o = (0.6, 0.4)
arrow(ax, o, (0, 0.8), "tab:red", "x_b = Z: image up")
arrow(ax, o, (0.8, 0), "tab:blue", "y_b = X: image right")
arrow(ax, o, (0.45, 0.35), "tab:green", "z_b = Y: optical axis", offset=(0.04, 0.02))
ax.text(0.0, -0.1, "v_world = q.Rotate(v_body); body rates about x_b, y_b, z_b;\n"
        "torque_body_Nm about x_b, y_b, z_b (z: the paper's tau_psi)", fontsize=8)
ax.set_xlim(-0.1, 2.2)
ax.set_ylim(-0.3, 1.95)
ax.set_aspect("equal")
ax.axis("off")
fig.tight_layout()
fig.savefig(out, dpi=110)
print("wrote", out)
