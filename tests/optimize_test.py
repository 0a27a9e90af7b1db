"""`beeloop optimize` end to end (real runs of configs/hover.yaml, shortened),
and its front and hypervolume against independent answers.

Run by ctest (optimize) with BEELOOP_CLI the build's beeloop,
BEELOOP_SOURCE_DIR the repository and PYTHONPATH the build's
share/beeloop/python.
"""

import csv
import itertools
import os
import random
import subprocess
from pathlib import Path

import pytest

# Every test skipped, not the module: pytest fails a run that collects none.
pytestmark = pytest.mark.skipif(
    bool(os.environ.get("BEELOOP_SKIP_OPTIMIZE_TEST")),
    reason=f"BEELOOP_SKIP_OPTIMIZE_TEST: {os.environ.get('BEELOOP_SKIP_OPTIMIZE_TEST')}")
optuna = pytest.importorskip("optuna")
import beeloop_optimize as bo  # noqa: E402

SOURCE = Path(os.environ["BEELOOP_SOURCE_DIR"])
CLI = os.environ["BEELOOP_CLI"]
HOVER = SOURCE / "configs" / "hover.yaml"
FIXTURES = os.environ.get("BEELOOP_FIXTURE_DIR", "")


def optimize(*args, env=None):
    return subprocess.run([CLI, "optimize", *map(str, args)], capture_output=True, text=True,
                          env=env)


def rows(folder):
    with open(folder / "summary.csv", newline="") as f:
        return list(csv.DictReader(f))


def write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text.replace("BASE", str(HOVER)))
    return p


# Four designs and six trials: two are repeats, answered from the study. The
# same command again completes a larger budget, two trials at once, and
# every design has one run folder.
def test_a_study_runs_resumes_and_answers_a_repeated_design_from_the_study(tmp_path):
    f = write(tmp_path, "two.yaml", """base: BASE
set: {run.duration_s: 4}
space:
  flow.plugin: [lucas_kanade, image_interpolation]
  sensor.resolution_px: [16, 32]
objectives: [max_abs_velocity_mps, total_power_mW]
trials: 6
sampler: random
seed: 4
""")
    out = tmp_path / "study"
    r = optimize(f, "-o", out)
    assert r.returncode == 0, r.stderr
    first = rows(out)
    assert len(first) == 6
    assert all(float(x["max_abs_velocity_mps"]) > 0 for x in first)  # the gust came
    cached = [x for x in first if x["cached_from"]]
    assert len(cached) >= 2
    # The same file and seed into another folder: the same bytes.
    again = tmp_path / "again"
    assert optimize(f, "-o", again, "--no-plot").returncode == 0
    assert (again / "summary.csv").read_bytes() == (out / "summary.csv").read_bytes()
    for x in cached:
        source = first[int(x["cached_from"])]
        assert (x["flow.plugin"], x["sensor.resolution_px"]) == (source["flow.plugin"],
                                                                source["sensor.resolution_px"])
        assert x["max_abs_velocity_mps"] == source["max_abs_velocity_mps"]
    r = optimize(f, "-o", out, "--trials", 9, "-j", 2)
    assert r.returncode == 0, r.stderr
    assert "6 trials finished, 3 to run" in r.stderr
    every = rows(out)
    assert sorted(int(x["trial"]) for x in every) == list(range(9))
    designs = {(x["flow.plugin"], x["sensor.resolution_px"]) for x in every}
    folders = sorted(p.name for p in (out / "trials").iterdir() if p.is_dir())
    assert len(folders) == len(designs) == len([x for x in every if not x["cached_from"]])
    for name in folders:
        assert (out / "trials" / name / "metadata.json").is_file()
    assert (out / "optimize.png").stat().st_size > 0
    # The front is what dominance over the summary's rows gives.
    points = [(float(x["max_abs_velocity_mps"]), float(x["total_power_mW"])) for x in every]
    front = {points[i] for i in range(len(points))
             if not any(all(a <= b for a, b in zip(q, points[i])) and q != points[i]
                        for q in points)}
    with open(out / "pareto.csv", newline="") as fh:
        on = {(float(x["max_abs_velocity_mps"]), float(x["total_power_mW"]))
              for x in csv.DictReader(fh)}
    assert on == front
    # Another file in the same folder is refused, not mixed in.
    other = write(tmp_path, "other.yaml", f.read_text().replace("[16, 32]", "[16, 48]"))
    r = optimize(other, "-o", out)
    assert r.returncode == 2
    assert "holds the study of another optimize file" in r.stderr


# A command killed while a trial runs (the whole process group, as a lost
# login takes it) leaves that trial running in the study; the same command
# fails it, runs the budget to its end, and the killed trial's design is a
# design like any other.
def test_a_killed_study_resumes_to_its_budget(tmp_path):
    import signal
    import time
    f = write(tmp_path, "killed.yaml", """base: BASE
set: {run.duration_s: 6}
space:
  sensor.fov_deg: {float: [60, 120]}
objectives: [max_abs_velocity_mps]
trials: 4
sampler: random
""")
    out = tmp_path / "study"
    p = subprocess.Popen([CLI, "optimize", str(f), "-o", str(out)], stdout=subprocess.DEVNULL,
                         stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.monotonic() + 120
    # The second trial's run is under way (a run stages its folder as NAME.partial).
    while not (out / "trials" / "t0001.partial").exists():
        assert time.monotonic() < deadline and p.poll() is None
        time.sleep(0.05)
    os.killpg(p.pid, signal.SIGKILL)
    p.wait()
    r = optimize(f, "-o", out)
    assert r.returncode == 0, r.stderr
    # The killed trial counts against the budget, as a failed one.
    assert "2 trials finished, 2 to run" in r.stderr
    every = rows(out)
    assert [x["state"] for x in every] == ["complete", "fail", "complete", "complete"]
    assert (out / "trials" / "t0003" / "metadata.json").is_file()


SHARED = """base: BASE
set: {run.duration_s: 3}
space:
  sensor.fov_deg: {float: [60, 120]}
  sensor.resolution_px: {int: [16, 64], step: 16}
objectives: [max_abs_velocity_mps, total_power_mW]
trials: 8
sampler: random
"""


def _check_shared_study(out, logs, storage):
    import optuna
    study = optuna.load_study(study_name="beeloop", storage=storage)
    trials = study.get_trials()
    assert all(t.state == optuna.trial.TrialState.COMPLETE for t in trials)
    assert 8 <= len(trials) <= 9
    assert sorted(t.number for t in trials) == list(range(len(trials)))
    ran = [t for t in trials if "cached_from" not in t.user_attrs]
    folders = sorted(p.name for p in (out / "trials").iterdir() if p.is_dir())
    assert folders == sorted(f"t{t.number:04d}" for t in ran)
    assert all("t00" in log for log in logs)  # both workers ran some


def _two_workers(f, out, storage_arg):
    workers = [subprocess.Popen([CLI, "optimize", str(f), "-o", str(out), "--storage", storage_arg,
                                 "--seed", str(seed), "--no-plot"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
               for seed in (1, 2)]
    logs = []
    for w in workers:
        _, err = w.communicate(timeout=300)
        assert w.returncode == 0, err
        logs.append(err)
    return logs


def _postgres_bin():
    import glob
    found = sorted(glob.glob("/usr/lib/postgresql/*/bin/pg_ctl"))
    return os.path.dirname(found[-1]) if found else None



# Two workers, each its own command and seed, share one study through a
# journal file (as on a cluster's shared file system): the budget holds
# across them (one trial over at most, asked while the other ran its last),
# no trial number is given twice, and every trial that ran has its own folder.
@pytest.mark.filterwarnings("ignore::optuna.exceptions.ExperimentalWarning")
def test_two_workers_share_one_study_without_losing_or_repeating_a_trial(tmp_path):
    f = write(tmp_path, "shared.yaml", SHARED)
    out = tmp_path / "study"
    logs = _two_workers(f, out, "journal")
    _check_shared_study(out, logs, optuna.storages.JournalStorage(
        optuna.storages.JournalFileStorage(str(out / "study.journal"))))


# The same two workers on a real PostgreSQL server, which the test starts in
# a folder of its own (a Unix socket only, no TCP port) and stops.
@pytest.mark.skipif(_postgres_bin() is None, reason="needs PostgreSQL (apt-get install postgresql)")
def test_two_workers_share_a_postgresql_study(tmp_path):
    pytest.importorskip("psycopg2")
    import shutil
    import tempfile
    bindir = _postgres_bin()
    # The server refuses to run as root: as root, it runs as the postgres user,
    # in a folder that user can reach.
    as_user = []
    home = Path(tempfile.mkdtemp(prefix="beeloop_pg_"))
    if os.geteuid() == 0:
        import pwd
        user = pwd.getpwnam("postgres")
        os.chmod(home, 0o755)
        os.chown(home, user.pw_uid, user.pw_gid)
        as_user = ["runuser", "-u", "postgres", "--"]
    data, socket = home / "data", home
    try:
        subprocess.run(as_user + [f"{bindir}/initdb", "-D", str(data), "-A", "trust", "-U",
                                  "beeloop"], check=True, capture_output=True)
        subprocess.run(as_user + [f"{bindir}/pg_ctl", "-D", str(data), "-w", "-l",
                                  str(home / "server.log"), "-o",
                                  f"-k {socket} -c listen_addresses='' -p 54329", "start"],
                       check=True, capture_output=True)
        url = f"postgresql+psycopg2://beeloop@/postgres?host={socket}&port=54329"
        f = write(tmp_path, "shared.yaml", SHARED)
        out = tmp_path / "study"
        logs = _two_workers(f, out, url)
        _check_shared_study(out, logs, url)
    finally:
        subprocess.run(as_user + [f"{bindir}/pg_ctl", "-D", str(data), "-m", "fast", "stop"],
                       capture_output=True)
        shutil.rmtree(home, ignore_errors=True)


# `--slurm 2` on the private single-node cluster the sweep's tests start: a
# job array of two workers on one journal, the budget met across them; the
# same command without --slurm then finds it met and draws the figure.
@pytest.mark.filterwarnings("ignore::optuna.exceptions.ExperimentalWarning")
@pytest.mark.skipif("BEELOOP_SKIP_SLURM_TEST" in os.environ,
                    reason=os.environ.get("BEELOOP_SKIP_SLURM_TEST", ""))
def test_workers_run_as_a_slurm_job_array(tmp_path):
    import shutil
    import time
    if shutil.which("slurmctld") is None:
        pytest.skip("needs SLURM (apt-get install slurmctld slurmd slurm-client munge)")
    cluster = tmp_path / "cluster"
    script = str(SOURCE / "tests" / "slurm" / "single_node_cluster.sh")
    started = subprocess.run([script, "start", str(cluster)], capture_output=True, text=True)
    try:
        assert started.returncode == 0, started.stdout + started.stderr
        env = dict(os.environ, SLURM_CONF=str(cluster / "slurm.conf"))
        f = write(tmp_path, "shared.yaml", SHARED)
        out = tmp_path / "study"
        r = subprocess.run([CLI, "optimize", str(f), "-o", str(out), "--storage", "journal",
                            "--slurm", "2"], capture_output=True, text=True, env=env)
        assert r.returncode == 0, r.stderr
        job = (out / "slurm" / "job_id").read_text().strip()
        assert f"submitted worker array job {job} (2 workers)" in r.stderr
        assert "#SBATCH --array=0-1" in (out / "slurm" / "workers.sbatch").read_text()
        deadline = time.monotonic() + 600
        while subprocess.run(["squeue", "-h", "-j", job], capture_output=True, text=True,
                             env=env).stdout.strip():
            assert time.monotonic() < deadline, "the workers are still queued"
            time.sleep(0.5)
        logs = [(out / "slurm" / f"worker-{i}.log").read_text() for i in (0, 1)]
        _check_shared_study(out, logs, optuna.storages.JournalStorage(
            optuna.storages.JournalFileStorage(str(out / "study.journal"))))
        r = optimize(f, "-o", out, "--storage", "journal")
        assert r.returncode == 0, r.stderr
        assert "0 to run" in r.stderr
        assert (out / "optimize.png").stat().st_size > 0
        bad = optimize(f, "-o", tmp_path / "other", "--slurm", "2")
        assert bad.returncode == 2
        assert "give --storage journal" in bad.stderr
    finally:
        subprocess.run("scancel --user=\"$(id -un)\" >/dev/null 2>&1", shell=True)
        subprocess.run([script, "stop", str(cluster)], capture_output=True)


# A trial whose run fails (a flow plugin that fails as configured) is
# recorded as failed with the run's message, and the study goes on.
@pytest.mark.skipif(not FIXTURES, reason="needs the fixture plugins (BEELOOP_FIXTURE_DIR)")
def test_a_failed_trial_is_recorded_and_the_study_goes_on(tmp_path):
    f = write(tmp_path, "fail.yaml", """base: BASE
set: {run.duration_s: 2, flow.plugin: fixture_flow}
space:
  flow.fail_at_s: [-1, 0.5]
  sensor.resolution_px: [16, 32]
objectives: [max_abs_velocity_mps]
trials: 6
sampler: random
seed: 2
""")
    env = dict(os.environ, BEELOOP_PLUGIN_PATH=FIXTURES)
    out = tmp_path / "study"
    r = optimize(f, "-o", out, env=env)
    assert r.returncode == 0, r.stderr
    every = rows(out)
    assert len(every) == 6
    failed = [x for x in every if x["state"] == "fail"]
    assert failed and all(x["flow.fail_at_s"] == "0.5" for x in failed)
    assert all(x["state"] == "complete" for x in every if x["flow.fail_at_s"] == "-1")
    assert "failed" in r.stderr


# Bad files exit 2, naming the file, line and column and what was expected;
# a bound the run's own checks refuse is found before any run.
@pytest.mark.parametrize("body, message", [
    ("base: BASE\naxes: {sensor.fov_deg: [70]}\nobjectives: [total_power_mW]\n",
     ":2:1: unknown key 'axes' (an optimize file has a space, not axes)"),
    ("base: BASE\nspace:\n  sensor.fov_deg: {float: [130, 50]}\nobjectives: [total_power_mW]\n",
     ":3:27: space.sensor.fov_deg: expected LOW < HIGH"),
    ("base: BASE\nspace:\n  sensor.fov_deg: {float: [50, 130], log: true, step: 1}\n"
     "objectives: [total_power_mW]\n", "give log or step, not both"),
    ("base: BASE\nspace:\n  sensor.fov_deg: [70, 90]\nobjectives: [max_speed]\n",
     ":4:14: objectives: unknown 'max_speed'"),
    ("base: BASE\nspace:\n  fov_deg: [70, 90]\nobjectives: [total_power_mW]\n",
     ":3:3: expected SECTION.KEY"),
    ("base: BASE\nspace:\n  sensor.resolution_px: {int: [2, 64]}\nobjectives: [total_power_mW]\n",
     ":3:3: space.sensor.resolution_px = 2: "),
    ("base: BASE\nspace:\n  sensor.fov_deg: {int: [50, 130], step: 7}\n"
     "objectives: [total_power_mW]\n", "step: expected a positive integer that divides"),
])
def test_a_bad_file_names_its_line(tmp_path, body, message):
    f = write(tmp_path, "bad.yaml", body + "trials: 1\n")
    r = optimize(f, "-o", tmp_path / "study")
    assert r.returncode == 2, r.stderr
    # A located message follows the file's name; the others name the file somewhere.
    assert (f"{f}{message}" if message.startswith(":") else message) in r.stderr, r.stderr
    assert str(f) in r.stderr
    assert not (tmp_path / "study" / "trials").exists() or \
        not any((tmp_path / "study" / "trials").iterdir())


def union_volume(points, reference):
    """The volume of the union of the boxes [p, reference] by inclusion-exclusion."""
    total = 0.0
    for k in range(1, len(points) + 1):
        for subset in itertools.combinations(points, k):
            corner = [max(c) for c in zip(*subset)]
            v = 1.0
            for c, r in zip(corner, reference):
                v *= max(0.0, r - c)
            total += (-1) ** (k + 1) * v
    return total


def test_the_hypervolume_is_the_union_of_the_dominated_boxes():
    rng = random.Random(7)
    for dims in (1, 2, 3, 4):
        for _ in range(20):
            points = [[rng.random() for _ in range(dims)] for _ in range(rng.randint(1, 8))]
            reference = [1.0 + 0.1 * rng.random() for _ in range(dims)]
            assert bo.hypervolume(points, reference) == pytest.approx(
                union_volume(points, reference), rel=1e-12, abs=1e-15)


def test_the_front_is_the_points_nothing_dominates():
    rng = random.Random(3)
    points = [(rng.randint(0, 5), rng.randint(0, 5), rng.randint(0, 5)) for _ in range(60)]
    front = set(bo.pareto_front(points))
    for i, p in enumerate(points):
        dominated = any(all(a <= b for a, b in zip(q, p)) and q != p for q in points)
        assert (i in front) == (not dominated)
