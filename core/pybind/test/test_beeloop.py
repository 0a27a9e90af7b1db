"""The beeloop Python package against the CLI: the same config and seed give
the same bytes, a bad config the same message, stepping the same run as
running, and Ctrl-C an interrupted run with its folder written.

Run by ctest (python.package) with PYTHONPATH at the build's python/ folder,
BEELOOP_CLI the build's beeloop and BEELOOP_SOURCE_DIR the repository.
"""

import json
import os
import signal
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import beeloop

SOURCE = Path(os.environ["BEELOOP_SOURCE_DIR"])
CLI = os.environ["BEELOOP_CLI"]
HOVER = SOURCE / "configs" / "hover.yaml"
SHORT = {"run.duration_s": 6, "run.plot": False}


def cli_run(out: Path, *settings: str) -> subprocess.CompletedProcess:
    args = [CLI, "run", str(HOVER), "-q", "-o", str(out)]
    for s in settings:
        args += ["--set", s]
    return subprocess.run(args, capture_output=True, text=True)


def test_a_run_writes_the_bytes_the_cli_writes(tmp_path):
    assert cli_run(tmp_path / "cli", "run.duration_s=6", "run.plot=false").returncode == 0
    result = beeloop.run(HOVER, SHORT, output_dir=tmp_path / "py")
    assert result.status == "completed"
    for name in ("timeseries.csv", "metrics.json"):
        assert (tmp_path / "py" / name).read_bytes() == (tmp_path / "cli" / name).read_bytes(), name
    # The resolved config differs only in the folder it names.
    assert (tmp_path / "py" / "config.yaml").read_text().replace(str(tmp_path / "py"), "OUT") == \
        (tmp_path / "cli" / "config.yaml").read_text().replace(str(tmp_path / "cli"), "OUT")
    # The arrays are the file's columns, the dicts its JSON.
    assert result.metrics == json.loads((tmp_path / "cli" / "metrics.json").read_text())
    table = np.loadtxt(tmp_path / "cli" / "timeseries.csv", delimiter=",", skiprows=1)
    assert np.array_equal(result.timeseries["Xdot_mps"], table[:, 4])
    assert result.timeseries["t_s"].shape == (600,)
    assert result.metrics["max_abs_velocity_mps"] == np.max(np.abs(result.timeseries["Xdot_mps"]))


def test_a_loaded_config_can_be_run_and_shows_its_resolved_yaml(tmp_path):
    config = beeloop.load_config(HOVER, {"run.duration_s": 2.5, "run.plot": False,
                                         "sensor.resolution_px": 32},
                                 output_dir=tmp_path / "loaded")
    assert "resolution_px: 32" in config.yaml
    result = beeloop.run(config)
    assert result.output_dir == tmp_path / "loaded"
    assert result.timeseries["t_s"].shape == (250,)
    assert result.metadata["beeloop_version"] == beeloop.__version__


def test_stepping_runs_the_same_loop_as_running(tmp_path):
    beeloop.run(HOVER, SHORT, output_dir=tmp_path / "ran")
    with beeloop.Simulation(HOVER, SHORT, output_dir=tmp_path / "stepped") as sim:
        assert sim.ticks_total == 600
        xs = []
        while sim.step():
            xs.append(sim.state["planar"]["x_world_m"])
            if sim.ticks_done == 100:
                frame = sim.last_frame
                assert frame.dtype == np.uint8 and frame.shape == (64, 64)
                assert frame.std() > 0, "the rendered meadow has texture"
                assert sim.command["thrust_N"] > 0
        assert sim.ticks_done == 600
    assert sim.result.status == "completed"
    for name in ("timeseries.csv", "metrics.json"):
        assert (tmp_path / "stepped" / name).read_bytes() == (tmp_path / "ran" / name).read_bytes()
    # Row k is the state at tick k's start, so the state after step k is row k + 1's.
    x = sim.result.timeseries["X_m"]
    assert np.array_equal(np.array(xs[:-1]), x[1:])


def test_a_bad_config_raises_the_clis_message_with_its_location(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(HOVER.read_text().replace("resolution_px: 64", "resolution_px: sixty-four"))
    cli = subprocess.run([CLI, "validate", str(bad)], capture_output=True, text=True)
    assert cli.returncode == 2
    with pytest.raises(beeloop.ConfigError) as caught:
        beeloop.load_config(bad)
    message = str(caught.value)
    assert f"{bad}:" in message and "expected int" in message
    assert "error: " + message in cli.stderr
    with pytest.raises(beeloop.ConfigError, match="did you mean 'virtual_firefly'"):
        beeloop.load_config(HOVER, {"sensor.plugin": "virtual_fireflyy"})
    with pytest.raises(TypeError):
        beeloop.load_config(HOVER, {"run.duration_s": {"not": "a value"}})


def test_a_run_that_fails_raises_run_error_with_the_clis_message(tmp_path):
    # The emulated bench with a display that shows one grey: the calibration
    # pans measure a flow gain of 0, and the run fails before its first tick.
    bench = SOURCE / "configs" / "hover_hwil_emulated.yaml"
    settings = {"run.duration_s": 2, "sensor.emulator.uniform_from_frame": 1,
                "sensor.emulator.uniform_frames": 1000000, "sensor.emulator.uniform_value": 255}
    with pytest.raises(beeloop.RunError) as caught:
        beeloop.run(bench, settings, output_dir=tmp_path / "uniform")
    assert "run failed before its first tick" in str(caught.value)
    assert "outside the band" in str(caught.value)
    cli = subprocess.run([CLI, "run", str(bench), "-q", "-o", str(tmp_path / "uniform_cli")]
                         + [a for k, v in settings.items() for a in ("--set", f"{k}={v}")],
                         capture_output=True, text=True)
    assert cli.returncode == 1
    assert str(caught.value).replace(str(tmp_path / "uniform"), "OUT") in \
        cli.stderr.replace(str(tmp_path / "uniform_cli"), "OUT")
    # An output folder that is a file is bad input, found before any work.
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    with pytest.raises(beeloop.ConfigError):
        beeloop.run(HOVER, SHORT, output_dir=blocker)


def test_finishing_early_writes_an_interrupted_run(tmp_path):
    with beeloop.Simulation(HOVER, SHORT, output_dir=tmp_path / "early") as sim:
        for _ in range(30):
            assert sim.step()
        result = sim.finish()
    assert result.status == "interrupted"
    assert "ended by its host at t = 0.3 s" in result.metrics["status_message"]
    assert result.timeseries["t_s"].shape == (30,)
    # The next run in the process is not interrupted by the last one's request.
    assert beeloop.run(HOVER, {"run.duration_s": 0.5, "run.plot": False},
                       output_dir=tmp_path / "after").status == "completed"


def test_ctrl_c_ends_a_run_at_a_tick_with_its_folder_written(tmp_path):
    out = tmp_path / "interrupted"
    rows = tmp_path / "interrupted.partial" / "timeseries.partial.csv"

    def interrupt_once_under_way():
        # An event, not a time: the run's rows have reached the disk.
        for _ in range(6000):
            if rows.exists() and rows.stat().st_size > 0:
                break
            time.sleep(0.01)
        os.kill(os.getpid(), signal.SIGINT)

    threading.Thread(target=interrupt_once_under_way, daemon=True).start()
    with pytest.raises(KeyboardInterrupt):
        beeloop.run(HOVER, {"run.duration_s": 120, "run.plot": False}, output_dir=out)
    result = beeloop.read_run(out)
    assert result.status == "interrupted"
    assert 0 < result.timeseries["t_s"].shape[0] < 12000


def test_override_strings_stay_text(tmp_path):
    # Unquoted, "#" would start a YAML comment and the path would be cut.
    with pytest.raises(beeloop.ConfigError, match="no such #1.lut"):
        beeloop.run(HOVER, {"sensor.lut": str(tmp_path / "no such #1.lut")},
                    output_dir=tmp_path / "lut")
    assert beeloop._yaml_value(float("inf")) == ".inf"
    assert beeloop._yaml_value(np.bool_(True)) == "true"
    assert beeloop._yaml_value([1, 2.5, "a: b"]) == '[1, 2.5, "a: b"]'
