"""The paper's hover law (Fig. 8) in Python: the flow-based state estimate
and the state-feedback controller of `hover_controller`, line for line.

    controller:
      plugin: python
      module: beeloop.examples.hover_law
      class: HoverLaw

It takes `hover_controller`'s parameters (but the cost model's) and flies
configs/hover.yaml to the same metrics, the same bytes in practice (ctest
`python.plugins`). The gain K comes from beeloop.control, the library the C++
plugin designs with; the rest (the estimator, its seeded attitude noise, the
de-rotation, the law and its limits) is written here. Start a controller of
your own from it, or from `beeloop plugin new --slot controller --python NAME`.
"""

from __future__ import annotations

import math

import numpy as np

from beeloop import control
from beeloop.plugin import Command, Estimate, FlowGain, Limits, Param

_INF = float("inf")
_MASK64 = (1 << 64) - 1


class Mt19937_64:
    """std::mt19937_64, so that the attitude noise draws what the C++ estimator draws."""

    def __init__(self, seed: int) -> None:
        mt = [seed & _MASK64]
        for i in range(1, 312):
            mt.append((6364136223846793005 * (mt[-1] ^ (mt[-1] >> 62)) + i) & _MASK64)
        self._mt = mt
        self._index = 312

    def _twist(self) -> None:
        mt = self._mt
        for i in range(312):
            y = (mt[i] & 0xFFFFFFFF80000000) | (mt[(i + 1) % 312] & 0x7FFFFFFF)
            mt[i] = mt[(i + 156) % 312] ^ (y >> 1) ^ (0xB5026F5AA96619E9 if y & 1 else 0)
        self._index = 0

    def __call__(self) -> int:
        if self._index >= 312:
            self._twist()
        y = self._mt[self._index]
        self._index += 1
        y ^= (y >> 29) & 0x5555555555555555
        y ^= (y << 17) & 0x71D67FFFEDA60000
        y ^= (y << 37) & 0xFFF7EEE000000000
        y ^= y >> 43
        return y & _MASK64


def standard_normal(rng: Mt19937_64) -> float:
    """Box-Muller on two 53-bit uniforms, as the C++ estimator draws it."""
    u1 = ((rng() >> 11) + 1.0) * 2.0 ** -53
    u2 = (rng() >> 11) * 2.0 ** -53
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(6.283185307179586476925286766559 * u2)


class HoverLaw:
    """Flow-based state estimate + pole-placement (or LQR) hover, in Python."""

    PARAMETERS = [
        Param("design", str, "pole_placement", choices=["pole_placement", "lqr"],
              doc="How K is designed on the hover linearisation"),
        Param("poles_real", list, [-4, -4, -3, -3, -6, -6], unit="1/s",
              doc="Real parts of the six closed-loop poles (pole_placement)"),
        Param("poles_imag", list, [3, -3, 3, -3, 6, -6], unit="1/s",
              doc="Imaginary parts, in conjugate pairs (pole_placement)"),
        Param("pole_scale", float, 1.0, min=0.05, max=20, doc="Every pole times this"),
        Param("lqr_q_diag", list, [], min=0, doc="Diagonal of Q; empty = Bryson's rule (lqr)"),
        Param("lqr_r_diag", list, [], min=0, doc="Diagonal of R; empty = defaults (lqr)"),
        Param("mass_mg", float, 500.0, unit="mg", min=1, max=1e6,
              doc="The controller's model of the vehicle mass"),
        Param("inertia_zz_gmm2", float, 1.31, unit="g mm^2", min=1e-6, max=1e6,
              doc="The controller's model of I_zz"),
        Param("thrust_max_weight_multiple", float, 2.0, min=1e-3, max=100,
              doc="Upper thrust limit as a multiple of m g"),
        Param("torque_max_Nm", float, 1e-6, unit="N m", min=1e-15, max=1, doc="|tau| limit"),
        Param("flow_gain", str, "calibrate", choices=["calibrate", "config"],
              doc="calibrate: the framework's pan measures G; config: the values below"),
        Param("gain_u_px_per_s_per_mps", float, -32.0, unit="px/s per m/s",
              doc="Flow u per m/s along y_b (flow_gain: config)"),
        Param("gain_v_px_per_s_per_mps", float, 32.0, unit="px/s per m/s",
              doc="Flow v per m/s along x_b (flow_gain: config)"),
        Param("derotation", str, "per_pixel", choices=["per_pixel", "calibrated", "none"],
              doc="Remove the flow of yaw before reading velocity"),
        Param("attitude_noise_std_rad", float, 0.0, unit="rad", min=0, max=10,
              doc="Gaussian noise on the measured psi"),
        Param("attitude_rate_noise_std_radps", float, 0.0, unit="rad/s", min=0, max=1000,
              doc="Gaussian noise on the measured psi'"),
        Param("attitude_bias_rad", float, 0.0, unit="rad", min=-1, max=1, doc="Bias on psi"),
        Param("attitude_rate_bias_radps", float, 0.0, unit="rad/s", min=-100, max=100,
              doc="Bias on psi'"),
    ]

    def configure(self, p: dict) -> None:
        mass_kg = p["mass_mg"] * 1e-6
        weight_N = mass_kg * 9.81
        A, B = control.linearize_hover(mass_kg, p["inertia_zz_gmm2"] * 1e-9)
        if p["design"] == "pole_placement":
            re, im = p["poles_real"], p["poles_imag"]
            if len(re) != 6 or len(im) != 6:
                raise ValueError(f"poles_real: expected 6 real and 6 imaginary parts, got "
                                 f"{len(re)} and {len(im)}")
            s = p["pole_scale"]
            K, _ = control.place_poles(A, B, [complex(s * r, s * i) for r, i in zip(re, im)])
        else:
            q = p["lqr_q_diag"] or [(1 / d) ** 2 for d in (0.05, 0.2, 0.1, 0.2, 0.1, 1.0)]
            r = p["lqr_r_diag"] or [(1 / (0.25 * weight_N)) ** 2, (1 / 0.1e-6) ** 2]
            K, _ = control.solve_lqr(A, B, np.diag(q), np.diag(r))
        self.K = [[float(v) for v in row] for row in K]
        self.u_hover = (weight_N, 0.0)
        self.thrust_max_N = p["thrust_max_weight_multiple"] * weight_N
        self.torque_max_Nm = p["torque_max_Nm"]
        self.calibrate = p["flow_gain"] == "calibrate"
        self.derotation = p["derotation"]
        self.gain_u = p["gain_u_px_per_s_per_mps"]
        self.gain_v = p["gain_v_px_per_s_per_mps"]
        if not (math.isfinite(self.gain_u) and self.gain_u != 0 and math.isfinite(self.gain_v)
                and self.gain_v != 0):
            raise ValueError("gain_u_px_per_s_per_mps and gain_v_px_per_s_per_mps: expected "
                             "finite non-zero gains")
        self.rotation_u = self.rotation_v = 0.0
        self.noise = (p["attitude_noise_std_rad"], p["attitude_rate_noise_std_radps"])
        self.bias = (p["attitude_bias_rad"], p["attitude_rate_bias_radps"])

    # The flow-gain calibration hooks.
    def wants_flow_gain_calibration(self) -> bool:
        return self.calibrate

    def set_flow_gain(self, g: FlowGain) -> None:
        self.gain_u = g.lateral_px_per_s_per_mps
        self.gain_v = g.vertical_px_per_s_per_mps
        use_h = self.derotation != "none"
        self.rotation_u = g.rotation_u_px_per_s_per_radps if use_h else 0.0
        self.rotation_v = g.rotation_v_px_per_s_per_radps if use_h else 0.0

    def gain(self) -> FlowGain:
        return FlowGain(self.gain_u, self.gain_v, self.rotation_u, self.rotation_v)

    def start(self, context) -> None:
        self.rng = Mt19937_64(context.seed)
        self.x = [0.0] * 6  # [x, x', y, y', psi, psi'] in body axes
        self.have_flow = False

    def _attitude(self, psi: float, psidot: float) -> None:
        # Both draws every update, so that the sequence depends only on the seed.
        n_psi = standard_normal(self.rng)
        n_rate = standard_normal(self.rng)
        self.x[4] = psi + self.bias[0] + self.noise[0] * n_psi
        self.x[5] = psidot + self.bias[1] + self.noise[1] * n_rate

    def step(self, i) -> Command:
        f, x, T = i.flow, self.x, i.period_s
        psi, psidot = i.attitude.psi_rad, i.attitude.psidot_radps
        have_response = math.isfinite(f.rotation_x_px_per_s_per_radps)
        if not f.confidence > 0 and self.have_flow:
            self._attitude(psi, psidot)  # no information: hold the velocity
        else:
            if self.derotation == "per_pixel" and have_response:
                ru, rv = f.rotation_x_px_per_s_per_radps, f.rotation_y_px_per_s_per_radps
            else:
                ru, rv = self.rotation_u, self.rotation_v
            self._attitude(psi, psidot)
            x[1] = (f.flow_y_px_per_s - rv * x[5]) / self.gain_v
            x[3] = (f.flow_x_px_per_s - ru * x[5]) / self.gain_u
        x[0] += x[1] * T
        x[2] += x[3] * T
        self.have_flow = self.have_flow or f.confidence > 0
        u = []
        for row, hover in zip(self.K, self.u_hover):
            acc = 0.0
            for k, v in zip(row, x):
                acc += k * v
            u.append(hover - acc)
        thrust = min(max(u[0], 0.0), self.thrust_max_N)
        torque = min(max(u[1], -self.torque_max_Nm), self.torque_max_Nm)
        return Command.planar(thrust, torque)

    def estimate(self) -> Estimate:
        return Estimate(*self.x)

    def limits(self) -> Limits:
        return Limits(0.0, self.thrust_max_N, (_INF, _INF, self.torque_max_Nm))

    def check_plant(self, motion: str) -> str:
        return "" if motion == "planar" else "HoverLaw is the paper's planar law"

    def metadata(self) -> dict:
        return {"K": np.array(self.K)}
