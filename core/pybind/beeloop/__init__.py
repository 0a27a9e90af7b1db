"""beeloop from Python: load a configuration, run it, or step it tick by tick.

    import beeloop
    config = beeloop.load_config("configs/hover.yaml", {"run.duration_s": 10})
    result = beeloop.run(config)
    result.metrics["max_abs_velocity_mps"], result.timeseries["Xdot_mps"]

    with beeloop.Simulation(config) as sim:
        while sim.step():
            frame = sim.last_frame          # the sensor's image, numpy uint8
            if sim.state["planar"]["z_world_m"] < 0.1:
                break
    sim.result.metrics

The configuration goes through the CLI's own loader and the run through the
same loop, so the checks, the messages and the bytes written are those of
`beeloop run` (docs/python.md).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping

import numpy as np

from . import _core, control, plugin
from ._core import ConfigError, RunError, __version__

__all__ = ["Config", "ConfigError", "RunError", "RunResult", "Simulation", "control",
           "load_config", "plugin", "read_run", "run"]

Config = _core.Config


def _yaml_value(value: Any) -> str:
    """A Python value as the YAML text `--set KEY=VALUE` takes: strings
    double-quoted (JSON's quoting is YAML's), so that '#' or ': ' stay text."""
    if isinstance(value, (bool, np.bool_)):
        return "true" if value else "false"
    if value is None:
        return "null"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        v = float(value)
        if v != v:
            return ".nan"
        if v in (float("inf"), float("-inf")):
            return ".inf" if v > 0 else "-.inf"
        return repr(v)
    if isinstance(value, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_yaml_value(v) for v in value) + "]"
    if isinstance(value, (str, os.PathLike)):
        return json.dumps(os.fspath(value))
    raise TypeError(f"override value {value!r}: expected a bool, number, string or list of them")


def load_config(path: str | os.PathLike, overrides: Mapping[str, Any] | Iterable[str] | None = None,
                output_dir: str | os.PathLike | None = None) -> Config:
    """Reads and validates a run configuration, as `beeloop run PATH --set ...` does.

    `overrides` maps "SECTION.KEY" (also "SECTION.GROUP.KEY") to a value, or
    is a list of "SECTION.KEY=VALUE" strings. `output_dir` is `-o DIR`.
    Raises ConfigError with the CLI's message (file:line:column where known).
    """
    if overrides is None:
        texts: list[str] = []
    elif isinstance(overrides, Mapping):
        texts = [f"{key}={_yaml_value(value)}" for key, value in overrides.items()]
    else:
        texts = [str(o) for o in overrides]
    config = _core.load_config(os.fspath(path), texts)
    if output_dir is not None:
        config.set_output_dir(os.fspath(output_dir))
    return config


@dataclass
class RunResult:
    """A run folder, read: the metrics and metadata as dicts, the time series
    as one numpy array per column (float64, one row per tick)."""

    output_dir: Path
    status: str
    metrics: dict = field(repr=False)
    metadata: dict = field(repr=False)
    timeseries: dict = field(repr=False)


def read_run(output_dir: str | os.PathLike) -> RunResult:
    """Reads a run folder written by `beeloop run`, `beeloop.run` or a Simulation."""
    folder = Path(output_dir)
    with open(folder / "metrics.json") as f:
        metrics = json.load(f)
    with open(folder / "metadata.json") as f:
        metadata = json.load(f)
    series_path = folder / "timeseries.csv"
    with open(series_path) as f:
        header = f.readline().strip().split(",")
    table = np.loadtxt(series_path, delimiter=",", skiprows=1, ndmin=2)
    if table.shape[0] == 0:
        table = np.zeros((0, len(header)))
    timeseries = {name: np.ascontiguousarray(table[:, i]) for i, name in enumerate(header)}
    return RunResult(folder, metrics.get("status", ""), metrics, metadata, timeseries)


def _as_config(config: Config | str | os.PathLike, overrides, output_dir) -> Config:
    if isinstance(config, Config):
        if overrides:
            raise ValueError("overrides apply to a path: pass them to load_config instead")
        if output_dir is not None:
            config.set_output_dir(os.fspath(output_dir))
        return config
    return load_config(config, overrides, output_dir)


def run(config: Config | str | os.PathLike, overrides=None, output_dir=None) -> RunResult:
    """Runs a configuration to its end, as `beeloop run` does, and reads its folder.

    Ctrl-C ends the run at the next tick with its folder written (status
    "interrupted") and then raises KeyboardInterrupt. A failed run raises
    RunError with the CLI's message; its folder is written as the CLI writes it.
    """
    simulation = _core.Simulation(_as_config(config, overrides, output_dir))
    return read_run(simulation.run()["output_dir"])


class Simulation:
    """The loop tick by tick. Creating one claims the run folder, starts the
    components and runs the calibration pans; `step()` runs one tick and
    returns False once the run is over; `finish()` (or leaving a `with`
    block) writes the folder, the bytes a CLI run of the same configuration
    writes, and returns its RunResult (also kept as `result`)."""

    def __init__(self, config: Config | str | os.PathLike, overrides=None, output_dir=None):
        self.result: RunResult | None = None
        self._sim = _core.Simulation(_as_config(config, overrides, output_dir))
        self._sim.begin()  # a Ctrl-C during the pans ends the run there, written

    def step(self) -> bool:
        """Runs one loop tick; False (running none) once the run is over."""
        return self._sim.step()

    def finish(self) -> RunResult:
        """Ends the run and writes its folder. A run finished with ticks left
        is written as interrupted ("ended by its host"). Raises RunError if a
        component failed; the folder is written as the CLI writes it."""
        if self.result is None:
            self.result = read_run(self._sim.finish()["output_dir"])
        return self.result

    def __enter__(self) -> "Simulation":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if self._sim.running:
            self.finish()

    @property
    def state(self) -> dict:
        """The body's state now: position, orientation (w, x, y, z), velocity,
        body rates as numpy arrays, and the planar projection."""
        return self._sim.state

    @property
    def last_frame(self) -> np.ndarray:
        """The last tick's sensor image (height x width, uint8; a copy)."""
        return self._sim.last_frame

    @property
    def command(self) -> dict:
        """The controller's command at the last tick: thrust_N, torque_body_Nm."""
        return self._sim.command

    @property
    def flow(self) -> dict:
        """The flow estimate at the last tick."""
        return self._sim.flow

    @property
    def time_s(self) -> float:
        """Virtual time of the next tick."""
        return self._sim.time_s

    @property
    def ticks_done(self) -> int:
        return self._sim.ticks_done

    @property
    def ticks_total(self) -> int:
        return self._sim.ticks_total

    @property
    def running(self) -> bool:
        return self._sim.running

    @property
    def output_dir(self) -> Path:
        return Path(self._sim.output_dir)
