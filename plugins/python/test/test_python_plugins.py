"""The `python` controller and flow plugins against the C++ plugins they port:
the hover law in Python flies configs/hover.yaml to hover_controller's
metrics (within 1e-9), Image Interpolation in Python gives
image_interpolation's flow; from the CLI (the plugin's own interpreter) and
from the beeloop package (the host's). A class's parameters get every
plugin's checks and messages, and its exceptions name the slot, the class,
the phase and the traceback.

Run by ctest (python.plugins) with PYTHONPATH at the build's python/ folder,
BEELOOP_CLI the build's beeloop and BEELOOP_SOURCE_DIR the repository.
"""

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import beeloop

SOURCE = Path(os.environ["BEELOOP_SOURCE_DIR"])
CLI = os.environ["BEELOOP_CLI"]
HOVER = SOURCE / "configs" / "hover.yaml"
HOVER_LAW = ["controller.plugin=python", "controller.module=beeloop.examples.hover_law",
             "controller.class=HoverLaw"]
PY_II = ["flow.plugin=python", "flow.module=beeloop.examples.image_interpolation",
         "flow.class=ImageInterpolation"]


def cli(*args, cwd=None):
    env = dict(os.environ)
    return subprocess.run([CLI, *map(str, args)], capture_output=True, text=True, cwd=cwd, env=env)


def cli_run(out, *settings, config=HOVER, cwd=None):
    args = ["run", config, "-q", "-o", out]
    for s in settings:
        args += ["--set", s]
    return cli(*args, cwd=cwd)


def table(folder):
    return np.loadtxt(Path(folder) / "timeseries.csv", delimiter=",", skiprows=1)


def metrics(folder):
    return json.loads((Path(folder) / "metrics.json").read_text())


def assert_metrics_close(a, b, rtol=1e-9):
    assert a.keys() == b.keys()
    for key in a:
        if isinstance(a[key], (int, float)) and not isinstance(a[key], bool):
            assert a[key] == pytest.approx(b[key], rel=rtol, abs=1e-12), key
        else:
            assert a[key] == b[key], key


def test_the_hover_law_in_python_flies_hover_as_hover_controller(tmp_path):
    # The whole main job, 120 s: the paper's estimator and K, ported.
    assert cli_run(tmp_path / "cpp", "run.plot=false").returncode == 0
    done = cli_run(tmp_path / "py", "run.plot=false", *HOVER_LAW)
    assert done.returncode == 0, done.stderr
    assert_metrics_close(metrics(tmp_path / "py"), metrics(tmp_path / "cpp"))
    a, b = table(tmp_path / "py"), table(tmp_path / "cpp")
    assert a.shape == b.shape == (12000, a.shape[1])
    assert np.allclose(a, b, rtol=1e-9, atol=1e-12)
    meta = json.loads((tmp_path / "py" / "metadata.json").read_text())
    text = json.dumps(meta)
    assert "beeloop.examples.hover_law.HoverLaw" in text and "python_module_sha256" in text
    # The gain beeloop.control designed is hover_controller's K.
    cpp_meta = json.dumps(json.loads((tmp_path / "cpp" / "metadata.json").read_text()))
    assert '"K"' in text and '"K"' in cpp_meta


@pytest.mark.parametrize("settings", [
    ["controller.design=lqr"],
    # The seeded attitude noise (a port of std::mt19937_64 and its Box-Muller
    # draw) and the one-gain de-rotation.
    ["controller.attitude_noise_std_rad=0.01", "controller.attitude_rate_noise_std_radps=0.05",
     "controller.derotation=calibrated"],
], ids=["lqr", "attitude_noise"])
def test_the_hover_laws_other_modes_are_ported_too(tmp_path, settings):
    common = ["run.duration_s=8", "run.plot=false", *settings]
    assert cli_run(tmp_path / "cpp", *common).returncode == 0
    done = cli_run(tmp_path / "py", *common, *HOVER_LAW)
    assert done.returncode == 0, done.stderr
    assert np.allclose(table(tmp_path / "py"), table(tmp_path / "cpp"), rtol=1e-9, atol=1e-12)


def test_beeloop_control_designs_hover_controllers_gain(tmp_path):
    assert cli_run(tmp_path / "cpp", "run.duration_s=0.5", "run.plot=false").returncode == 0
    meta = json.loads((tmp_path / "cpp" / "metadata.json").read_text())

    def find(node, key):
        if isinstance(node, dict):
            if key in node:
                return node[key]
            for v in node.values():
                found = find(v, key)
                if found is not None:
                    return found
        return None

    K_cpp = np.array(find(meta, "K"), dtype=float).reshape(2, 6)
    A, B = beeloop.control.linearize_hover(500e-6, 1.31e-9)
    K, achieved = beeloop.control.place_poles(
        A, B, [-4 + 3j, -4 - 3j, -3 + 3j, -3 - 3j, -6 + 6j, -6 - 6j])
    assert np.allclose(K, K_cpp, rtol=1e-14, atol=0)  # metadata.json's digits
    # Independently: the closed loop has the poles asked for.
    poles = np.sort_complex(np.linalg.eigvals(A - B @ K))
    assert np.allclose(poles, np.sort_complex(np.array(
        [-4 + 3j, -4 - 3j, -3 + 3j, -3 - 3j, -6 + 6j, -6 - 6j])), atol=1e-6)
    with pytest.raises(ValueError):
        beeloop.control.linearize_hover(-1, 1e-9)


def test_a_python_controller_runs_under_the_package_as_under_the_cli(tmp_path):
    settings = ["run.duration_s=6", "run.plot=false", *HOVER_LAW]
    assert cli_run(tmp_path / "cli", *settings).returncode == 0
    result = beeloop.run(HOVER, settings, output_dir=tmp_path / "py")
    assert result.status == "completed"
    for name in ("timeseries.csv", "metrics.json"):
        assert (tmp_path / "py" / name).read_bytes() == (tmp_path / "cli" / name).read_bytes()
    # Stepped tick by tick, the same run.
    with beeloop.Simulation(HOVER, settings, output_dir=tmp_path / "stepped") as sim:
        while sim.step():
            pass
    assert (tmp_path / "stepped" / "timeseries.csv").read_bytes() == \
        (tmp_path / "cli" / "timeseries.csv").read_bytes()


def test_image_interpolation_in_python_gives_the_cpp_flow(tmp_path):
    settings = ["run.duration_s=4", "run.plot=false", "flow.plugin=image_interpolation",
                "sensor.resolution_px=32"]
    assert cli_run(tmp_path / "cpp", *settings).returncode == 0
    done = cli_run(tmp_path / "py", *settings, *PY_II)
    assert done.returncode == 0, done.stderr
    a, b = table(tmp_path / "py"), table(tmp_path / "cpp")
    assert a.shape == b.shape
    assert np.allclose(a, b, rtol=1e-9, atol=1e-12)
    assert_metrics_close(metrics(tmp_path / "py"), metrics(tmp_path / "cpp"))


CLASSES = textwrap.dedent('''\
    import numpy as np
    from beeloop.plugin import Command, Estimate, Flow, Param

    class Fails:
        PARAMETERS = [Param("fail_at_s", float, 0.5, unit="s", min=0, doc="When to raise"),
                      Param("mode", str, "step", choices=["step", "configure"])]

        def configure(self, params):
            if params["mode"] == "configure":
                raise ValueError("fail_at_s: not in configure mode")
            self.fail_at_s = params["fail_at_s"]

        def step(self, i):
            if i.time_s >= self.fail_at_s:
                raise RuntimeError("the controller gave up")
            return Command.planar(4.905e-3, 0.0)

        def estimate(self):
            return [0.0] * 6

    class Hovers:
        def configure(self, params):
            pass

        def step(self, i):
            assert i.flow.rate_radps.shape == (3,)
            assert i.true_state.position_world_m.shape == (3,)
            assert len(i.sensors) == 1 and i.sensors[0].flow.confidence == i.flow.confidence
            return {"thrust_N": 500e-6 * 9.81, "torque_body_Nm": np.zeros(3)}

        def estimate(self):
            return Estimate()

        def record_columns(self):
            return ["flow_u_seen_px_per_s"]

        def record_values(self):
            return [1.5]

    class MeanFlow:
        def configure(self, params):
            pass

        def step(self, frame):
            assert frame.image.dtype == np.uint8 and frame.image.ndim == 2
            return Flow(confidence=float(frame.image.mean() > 0), valid_pixels=frame.image.size)

    class BadParams:
        PARAMETERS = [Param("window", int, 3.5)]

    class NoEstimate:
        def configure(self, params):
            pass

        def step(self, i):
            return Command.planar(0.0, 0.0)

    class NoThrust(NoEstimate):
        def step(self, i):
            return None

        def estimate(self):
            return Estimate()
''')


@pytest.fixture
def project(tmp_path):
    """A researcher's folder: a module of classes and a config that uses it."""
    (tmp_path / "mine.py").write_text(CLASSES)
    config = HOVER.read_text().replace("plugin: hover_controller\n  design: pole_placement",
                                       "plugin: python\n  module: mine\n  class: Fails")
    (tmp_path / "hover.yaml").write_text(config)
    return tmp_path


def line_of(path, text):
    return next(n for n, line in enumerate(Path(path).read_text().splitlines(), 1) if text in line)


def test_an_exception_names_the_slot_the_class_the_phase_and_the_traceback(project):
    done = cli_run(project / "out", "run.duration_s=2", cwd=project, config="hover.yaml")
    assert done.returncode == 1
    err = done.stderr
    assert "controller plugin 'python' (mine.Fails) raised in step at t = 0.5 s" in err, err
    assert "Traceback (most recent call last)" in err
    assert f'mine.py", line {line_of(project / "mine.py", "the controller gave up")}' in err
    assert "RuntimeError: the controller gave up" in err
    assert metrics(project / "out")["status"] == "failed"
    # A result without a field names the call and the field.
    done = cli_run(project / "out4", "run.duration_s=1", "controller.class=NoThrust", cwd=project,
                   config="hover.yaml")
    assert done.returncode == 1
    assert ("controller plugin 'python' (mine.NoThrust), step at t = 0 s: returned None "
            "without 'thrust_N'") in done.stderr, done.stderr
    # A ValueError naming a parameter is bad input, at its line.
    done = cli_run(project / "out2", "controller.mode=configure", cwd=project, config="hover.yaml")
    assert done.returncode == 2, done.stderr
    assert "rejected parameter 'fail_at_s'" in done.stderr and "not in configure mode" in done.stderr
    # Under the package: RunError with the same text.
    with pytest.raises(beeloop.RunError, match=r"raised in step at t = 0.5 s"):
        beeloop.run(project / "hover.yaml", {"run.duration_s": 2, "run.plot": False,
                                             "controller.python_path": str(project)},
                    output_dir=project / "out3")


def test_a_python_class_parameters_are_checked_as_every_plugins(project):
    config = project / "hover.yaml"
    line = line_of(config, "class: Fails")
    text = config.read_text().replace("class: Fails", "class: Fails\n  fail_at_s: soon")
    (project / "typed.yaml").write_text(text)
    done = cli("validate", "typed.yaml", cwd=project)
    assert done.returncode == 2
    assert f"typed.yaml:{line + 1}:" in done.stderr
    assert "controller.fail_at_s: expected double >= 0 (s), found 'soon'" in done.stderr
    (project / "unknown.yaml").write_text(config.read_text().replace(
        "class: Fails", "class: Fails\n  fail_at: 1"))
    done = cli("validate", "unknown.yaml", cwd=project)
    assert done.returncode == 2
    assert "unknown key 'fail_at' (did you mean 'fail_at_s'?)" in done.stderr
    assert "expected one of: module, class, python_path, fail_at_s, mode" in done.stderr
    done = cli("validate", "hover.yaml", "--set", "controller.mode=later", cwd=project)
    assert done.returncode == 2 and "expected one of step, configure" in done.stderr.replace(
        "'", ""), done.stderr
    # The module or the class not found: at its line, with Python's reason.
    done = cli("validate", "hover.yaml", "--set", "controller.module=not_there", cwd=project)
    assert done.returncode == 2
    assert "controller.module: cannot import 'not_there'" in done.stderr
    assert "ModuleNotFoundError" in done.stderr
    # From another folder mine.py is not on Python's path (the config is found all the same).
    done = cli("validate", project / "hover.yaml", cwd=project / "..")
    assert done.returncode == 2
    assert "controller.module: cannot import 'mine'" in done.stderr, done.stderr
    done = cli("validate", "hover.yaml", "--set", "controller.class=Nope", cwd=project)
    assert done.returncode == 2 and "controller.class: module 'mine'" in done.stderr
    assert "hover.yaml: (from --set): " in done.stderr
    (project / "nope.yaml").write_text(config.read_text().replace("class: Fails", "class: Nope"))
    done = cli("validate", "nope.yaml", cwd=project)
    assert done.returncode == 2
    assert f"nope.yaml:{line}:10: controller.class: module 'mine'" in done.stderr, done.stderr
    assert "has no attribute 'Nope'" in done.stderr
    # A bad declaration is the class's error, named.
    done = cli("validate", "hover.yaml", "--set", "controller.class=BadParams", cwd=project)
    assert done.returncode == 2
    assert "mine.BadParams.PARAMETERS[0] ('window'): default: expected an int" in done.stderr
    done = cli("validate", "hover.yaml", "--set", "controller.class=NoEstimate", cwd=project)
    assert done.returncode == 2 and "has no method estimate()" in done.stderr


def test_a_python_flow_and_controller_fly_together_with_their_columns(project):
    out = project / "both"
    done = cli_run(out, "run.duration_s=1", "run.plot=false", "controller.class=Hovers",
                   "flow.plugin=python", "flow.module=mine", "flow.class=MeanFlow",
                   cwd=project, config="hover.yaml")
    assert done.returncode == 0, done.stderr
    header = (out / "timeseries.csv").read_text().splitlines()[0]
    assert "controller_flow_u_seen_px_per_s" in header
    column = header.split(",").index("controller_flow_u_seen_px_per_s")
    assert set(table(out)[:, column]) == {1.5}


def test_a_ctrl_c_inside_a_python_plugin_ends_the_run_as_interrupted(tmp_path):
    (tmp_path / "stopper.py").write_text(textwrap.dedent('''\
        import signal
        from beeloop.examples.hover_law import HoverLaw

        class Stopper(HoverLaw):
            def step(self, i):
                if abs(i.time_s - 1.0) < 1e-9:
                    signal.raise_signal(signal.SIGINT)  # Ctrl-C, as a notebook's
                return HoverLaw.step(self, i)
    '''))
    settings = {"run.duration_s": 3, "run.plot": False, "controller.plugin": "python",
                "controller.module": "stopper", "controller.class": "Stopper",
                "controller.python_path": str(tmp_path)}
    with pytest.raises(KeyboardInterrupt):
        beeloop.run(HOVER, settings, output_dir=tmp_path / "stopped")
    m = metrics(tmp_path / "stopped")
    assert m["status"] == "interrupted"
    assert 1.0 <= m["end_time_s"] <= 1.2
    # The next run in the same interpreter runs normally.
    settings["controller.class"] = "HoverLaw"
    settings["controller.module"] = "beeloop.examples.hover_law"
    assert beeloop.run(HOVER, settings, output_dir=tmp_path / "after").status == "completed"


@pytest.mark.parametrize("slot", ["controller", "flow"])
def test_plugin_new_python_writes_a_class_that_passes_its_test(tmp_path, slot):
    project = tmp_path / f"my_{slot}"
    done = cli("plugin", "new", "--slot", slot, "--python", f"my_{slot}", "-o", project)
    assert done.returncode == 0, done.stderr
    assert sorted(p.name for p in project.iterdir()) == sorted(
        [f"my_{slot}.py", f"test_my_{slot}.py", f"my_{slot}.yaml", ".gitignore"])
    assert "python3 -m pytest" in done.stdout
    # Its own test passes as generated: the class on known inputs, and a flight.
    tested = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider"],
                            cwd=project, capture_output=True, text=True)
    assert tested.returncode == 0, tested.stdout + tested.stderr
    # Its config runs from its folder, as the CLI's next steps say.
    ran = cli("run", f"my_{slot}.yaml", "-q", "--set", "run.duration_s=2", "--set",
              "run.plot=false", cwd=project)
    assert ran.returncode == 0, ran.stderr
    assert metrics(project / "runs" / f"my_{slot}")["status"] == "completed"


def test_plugin_new_python_refuses_other_slots(tmp_path):
    done = cli("plugin", "new", "--slot", "plant", "--python", "my_plant", "-o", tmp_path / "p")
    assert done.returncode == 2
    assert "--python makes a controller or a flow class" in done.stderr
