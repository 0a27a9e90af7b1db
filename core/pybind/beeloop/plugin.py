"""Controllers and flow estimators written in Python (docs/python.md, "Plugins in Python").

A configuration names the class in the controller or flow slot:

    controller:
      plugin: python
      module: my_pkg.my_controller    # imported as `import my_pkg.my_controller`
      class: MyController
      gain: 2.0                        # one of MyController.PARAMETERS

The class declares its parameters in PARAMETERS and implements the methods of
the C++ interface, in Python spelling; the values it gets and returns are
the types below (numpy arrays for vectors and images):

    class MyController:
        PARAMETERS = [Param("gain", float, default=1.0, min=0, doc="...")]

        def configure(self, params): ...          # dict: name -> value
        def step(self, input): ...                # ControlInput -> Command
        def estimate(self): ...                   # -> Estimate

    class MyFlow:
        PARAMETERS = []
        def configure(self, params): ...
        def step(self, frame): ...                # SensorFrame -> Flow

Optional methods, with what leaving them out means:
    start(context)                      RunContext; nothing to reset
    stop()                              nothing to release
    wants_flow_gain_calibration()       False (controller)
    set_flow_gain(gain)                 FlowGain, after a calibration pan (controller)
    gain()                              FlowGain or None (controller)
    limits()                            Limits or None: unbounded (controller)
    check_plant(motion)                 "planar" or "6-DOF" -> "" if it flies it (controller)
    cost()                              (mass_mg, power_mW): unknown
    metadata()                          dict: name -> str, number or array
    record_columns() / record_values()  extra timeseries.csv columns and this tick's values
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

__all__ = ["Attitude", "BodyState", "Command", "ControlInput", "Estimate", "Flow", "FlowGain",
           "Limits", "Param", "PlanarState", "RunContext", "SensorFlow", "SensorFrame"]

_NAN = float("nan")
_TYPES = {bool: 1, int: 2, float: 3, str: 4, list: 5}
_TYPE_NAMES = "bool, int, float, str or list (of numbers)"


@dataclass(frozen=True)
class Param:
    """One parameter of a Python plugin, checked by beeloop as a C++ plugin's
    are: its YAML key (snake_case with a unit suffix; "group.key" for a
    sub-section), its type, its default (None: the key is required), the
    inclusive bounds of a number or of a list's items, a string's allowed
    values, and one line of documentation."""
    name: str
    type: type
    default: Any = None
    unit: str = ""
    min: float | None = None
    max: float | None = None
    choices: Sequence[str] | None = None
    doc: str = ""


def _yaml_text(value: Any, kind: type, where: str) -> str:
    """A default as the YAML text the C++ schema holds."""
    if kind is bool:
        if not isinstance(value, (bool, np.bool_)):
            raise TypeError(f"{where}: default: expected a bool, found {value!r}")
        return "true" if value else "false"
    if kind is int:
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
            raise TypeError(f"{where}: default: expected an int, found {value!r}")
        return str(int(value))
    if kind is float:
        if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
            raise TypeError(f"{where}: default: expected a number, found {value!r}")
        return repr(float(value))
    if kind is str:
        if not isinstance(value, str):
            raise TypeError(f"{where}: default: expected a str, found {value!r}")
        return json.dumps(value)
    if not isinstance(value, (list, tuple, np.ndarray)):
        raise TypeError(f"{where}: default: expected a list of numbers, found {value!r}")
    return "[" + ", ".join(_yaml_text(v, float, where) for v in value) + "]"


def _param_specs(cls: type) -> list[tuple]:
    """cls.PARAMETERS as (name, type code, unit, default YAML or None, min,
    max, choices "a|b" or None, doc) tuples, for the C++ plugin."""
    qualified = f"{cls.__module__}.{cls.__qualname__}"
    declared = getattr(cls, "PARAMETERS", [])
    if not isinstance(declared, (list, tuple)):
        raise TypeError(f"{qualified}.PARAMETERS: expected a list of beeloop.plugin.Param, "
                        f"found {type(declared).__name__}")
    out = []
    for i, p in enumerate(declared):
        where = f"{qualified}.PARAMETERS[{i}]"
        if not isinstance(p, Param):
            raise TypeError(f"{where}: expected a beeloop.plugin.Param, found {p!r}")
        name_ok = isinstance(p.name, str) and p.name.count(".") <= 1 and all(
            part.isidentifier() and part.isascii() and part[0].islower()
            for part in p.name.split("."))
        if not name_ok:
            raise ValueError(f"{where}: name: expected a snake_case key with its unit "
                             f"(torque_max_Nm), or group.key, found {p.name!r}")
        where = f"{qualified}.PARAMETERS[{i}] ('{p.name}')"
        if p.type not in _TYPES:
            raise TypeError(f"{where}: type: expected {_TYPE_NAMES}, found {p.type!r}")
        default = None if p.default is None else _yaml_text(p.default, p.type, where)
        bounds = []
        for label, bound in (("min", p.min), ("max", p.max)):
            if bound is not None and (p.type not in (int, float, list) or isinstance(bound, bool)
                                      or not isinstance(bound, (int, float))):
                raise TypeError(f"{where}: {label}: expected a number for a number or list "
                                f"parameter, found {bound!r}")
            bounds.append(_NAN if bound is None else float(bound))
        choices = None
        if p.choices is not None:
            if p.type is not str or isinstance(p.choices, str) or not p.choices or not all(
                    isinstance(c, str) and c and "|" not in c for c in p.choices):
                raise TypeError(f"{where}: choices: expected a non-empty list of strings (without "
                                f"'|') for a str parameter, found {p.choices!r}")
            choices = "|".join(p.choices)
        out.append((p.name, _TYPES[p.type], str(p.unit), default, bounds[0], bounds[1], choices,
                    str(p.doc)))
    return out


def _vector(values: Sequence[float]) -> np.ndarray:
    a = np.array(values, dtype=np.float64)
    a.flags.writeable = False
    return a


@dataclass(slots=True)
class RunContext:
    """The run a component is started in (C++ RunContext)."""
    loop_period_s: float
    plant_step_s: float
    seed: int
    real_time: bool


@dataclass(slots=True)
class Attitude:
    """Orientation of the body (or sensor) axes in the world, w x y z, and the
    rates about those axes. psi_rad and psidot_radps are the paper's planar
    angle and rate (exact for a planar attitude)."""
    orientation_wxyz: np.ndarray
    angular_velocity_radps: np.ndarray
    psi_rad: float
    psidot_radps: float


@dataclass(slots=True)
class Flow:
    """One flow vector for the whole sensor, px/s in image axes (u right, v
    down), and what comes with it (C++ FlowEstimate; docs/frames.md). A flow
    plugin returns one; NaN fields are "not computed"."""
    flow_x_px_per_s: float = 0.0
    flow_y_px_per_s: float = 0.0
    confidence: float = 0.0
    valid_pixels: int = 0
    rotation_x_px_per_s_per_radps: float = _NAN
    rotation_y_px_per_s_per_radps: float = _NAN
    rate_radps: np.ndarray = field(default_factory=lambda: _vector([_NAN] * 3))
    rate_sigma_radps: np.ndarray = field(default_factory=lambda: _vector([_NAN] * 3))
    translation_over_depth_per_s: np.ndarray = field(default_factory=lambda: _vector([_NAN] * 3))
    translation_sigma_per_s: np.ndarray = field(default_factory=lambda: _vector([_NAN] * 3))
    time_s: float = 0.0


@dataclass(slots=True)
class PlanarState:
    """The paper's planar state (C++ PlanarBodyState)."""
    x_world_m: float
    z_world_m: float
    psi_rad: float
    xdot_world_mps: float
    zdot_world_mps: float
    psidot_radps: float
    y_world_m: float


@dataclass(slots=True)
class BodyState:
    """The plant's true state (C++ BodyState); NaN where none is known."""
    position_world_m: np.ndarray
    orientation_wxyz: np.ndarray
    velocity_world_mps: np.ndarray
    angular_velocity_body_radps: np.ndarray
    planar: PlanarState


@dataclass(slots=True)
class SensorFlow:
    """One sensor's flow at a tick, with its mount in the frame of the body's camera."""
    name: str
    mount_position_m: np.ndarray
    mount_orientation_wxyz: np.ndarray
    flow: Flow
    fresh: bool


@dataclass(slots=True)
class ControlInput:
    """What a controller sees each tick (C++ ControlInput)."""
    time_s: float
    period_s: float
    flow: Flow
    attitude: Attitude
    specific_force_body_mps2: np.ndarray
    true_state: BodyState
    sensors: tuple


@dataclass(slots=True)
class SensorFrame:
    """One 8-bit image from the sensor (C++ SensorFrame). `image` is a
    read-only uint8 array, height x width, valid for the call."""
    time_s: float
    image: np.ndarray
    exposure_time_s: float
    fresh: bool
    loss: str
    blind: bool
    focal_x_px: float
    focal_y_px: float
    attitude: Attitude


@dataclass(slots=True)
class Command:
    """Thrust along x_b and the three body torques (C++ Command)."""
    thrust_N: float
    torque_body_Nm: Sequence[float] = (0.0, 0.0, 0.0)

    @staticmethod
    def planar(thrust_N: float, torque_z_Nm: float) -> "Command":
        """The paper's command: thrust and the torque about z_b."""
        return Command(thrust_N, (0.0, 0.0, torque_z_Nm))


@dataclass(slots=True)
class Estimate:
    """The paper's state estimate [x, x', y, y', psi, psi'] in body axes."""
    x_body_m: float = 0.0
    xdot_body_mps: float = 0.0
    y_body_m: float = 0.0
    ydot_body_mps: float = 0.0
    psi_rad: float = 0.0
    psidot_radps: float = 0.0


@dataclass(slots=True)
class FlowGain:
    """Flow per m/s of motion and per rad/s of yaw (C++ FlowGain)."""
    lateral_px_per_s_per_mps: float
    vertical_px_per_s_per_mps: float
    rotation_u_px_per_s_per_radps: float = 0.0
    rotation_v_px_per_s_per_radps: float = 0.0


@dataclass(slots=True)
class Limits:
    """The command range a controller clamps to (C++ CommandLimits)."""
    thrust_min_N: float = float("-inf")
    thrust_max_N: float = float("inf")
    torque_max_Nm: Sequence[float] = (float("inf"), float("inf"), float("inf"))
