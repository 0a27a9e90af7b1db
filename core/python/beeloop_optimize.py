#!/usr/bin/env python3
"""`beeloop optimize FILE -o DIR`: a multi-objective design search with Optuna
(docs/optimize.md).

An optimize file is a sweep file (docs/sweep.md) whose `axes` become a
`space`, each key a choice (a list, as an axis) or a range, and which names
what to minimise:

    base: ../hover.yaml
    set: {run.duration_s: 20}
    space:
      flow.plugin: [lucas_kanade, image_interpolation]    # a choice
      sensor.fov_deg: {float: [50, 130]}                  # a range
      sensor.resolution_px: {int: [16, 128], step: 16}
      controller.estimator_acceleration_noise_mps2: {float: [0.1, 10], log: true}
    objectives: [max_abs_velocity_mps, total_power_mW]
    trials: 100            # optional: the budget (--trials overrides)
    sampler: tpe           # optional: tpe | nsga2 | random (--sampler overrides)
    seed: 1                # optional: the sampler's seed (--seed overrides)

Every trial is an ordinary run folder, DIR/trials/tNNNN; DIR holds the study
(SQLite by default), summary.csv, pareto.csv and optimize.png. Run the same
command again to resume: the study is reloaded, finished trials are kept and
the budget is completed. A design already run is answered from the study's
finished trials, not run again. A trial whose run fails is recorded as
failed and the study goes on. Bad input exits 2 naming file:line:column.

As a module, the pieces the benchmarks use: `load_space`, `Objectives`,
`pareto_front`, `hypervolume`, `make_sampler`.
"""
import argparse
import csv
import io
import json
import math
import os
import subprocess
import sys
import threading
import time

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2

# summary.csv's metrics that can be minimised: the run's (metrics.json) and the
# design's cost (metadata.json).
RUN_OBJECTIVES = ("max_abs_velocity_mps", "convergence_time_s", "max_abs_velocity_estimate_mps",
                  "convergence_time_estimate_s", "max_horizontal_speed_mps",
                  "convergence_time_horizontal_s")
COST_OBJECTIVES = ("total_mass_mg", "total_power_mW")
OBJECTIVES = RUN_OBJECTIVES + COST_OBJECTIVES
# Costs span decades: they enter the hypervolume on a log scale.
LOG_OBJECTIVES = frozenset(COST_OBJECTIVES)
SAMPLERS = ("nsga2", "tpe", "random")
FILE_KEYS = ("base", "set", "space", "objectives", "trials", "sampler", "seed")


from beeloop_script import BadInput, pyplot, save_png, write_atomically  # noqa: E402


# ---------------------------------------------------------------- the file


def _where(path, node):
    m = node.start_mark
    return f"{path}:{m.line + 1}:{m.column + 1}"


def _scalar(node):
    import yaml
    return yaml.safe_load(yaml.serialize(node)) if node is not None else None


def _setting_key(path, node):
    import yaml
    if not isinstance(node, yaml.ScalarNode):
        raise BadInput(f"{_where(path, node)}: expected SECTION.KEY, found a {node.id}")
    k = node.value
    parts = k.split(".")
    ok = (len(parts) == 2 or (len(parts) in (3, 4) and parts[0] == "sensors")) and all(parts)
    if not ok or "=" in k:
        raise BadInput(f"{_where(path, node)}: expected SECTION.KEY (e.g. sensor.fov_deg) or "
                       f"sensors.NAME.KEY, found '{k}'")
    return k


def _set_text(value):
    """A value as --set text (YAML: lists in flow style, strings quoted when needed)."""
    import yaml
    # A lone scalar is dumped as a document with its end marker.
    text = yaml.safe_dump(value, default_flow_style=True, width=1 << 16)
    return text.removesuffix("\n...\n").strip()


class Dimension:
    """One key of the space: a choice among values, or an int or float range."""

    def __init__(self, key, kind, values=None, low=None, high=None, log=False, step=None):
        self.key, self.kind, self.values = key, kind, values
        self.low, self.high, self.log, self.step = low, high, log, step

    def distribution(self):
        import optuna.distributions as d
        if self.kind == "choice":
            return d.CategoricalDistribution([_set_text(v) for v in self.values])
        if self.kind == "int":
            return d.IntDistribution(self.low, self.high, log=self.log, step=self.step or 1)
        return d.FloatDistribution(self.low, self.high, log=self.log, step=self.step)

    def ends(self):
        """Values that bound the dimension, for checking before any run."""
        if self.kind == "choice":
            return [_set_text(v) for v in self.values]
        return [_set_text(self.low), _set_text(self.high)]

    def as_text(self, value):
        return value if self.kind == "choice" else _set_text(value)


def _dimension(path, key, node):
    import yaml
    if isinstance(node, yaml.SequenceNode):
        values = [_scalar(v) for v in node.value]
        if not values:
            raise BadInput(f"{_where(path, node)}: space.{key}: expected a non-empty list of "
                           "choices")
        texts = [_set_text(v) for v in values]
        for i, t in enumerate(texts):
            if t in texts[:i]:
                raise BadInput(f"{_where(path, node.value[i])}: space.{key}: choice {t} appears "
                               "twice")
        return Dimension(key, "choice", values=values)
    if not isinstance(node, yaml.MappingNode):
        raise BadInput(f"{_where(path, node)}: space.{key}: expected a list of choices or a range "
                       "({int: [LOW, HIGH]} or {float: [LOW, HIGH]}, with log: true or step: S)")
    fields = {}
    for k, v in node.value:
        if k.value in fields:
            raise BadInput(f"{_where(path, k)}: space.{key}: '{k.value}' appears twice")
        if k.value not in ("int", "float", "log", "step"):
            raise BadInput(f"{_where(path, k)}: space.{key}: unknown key '{k.value}'; expected "
                           "int or float, and log or step")
        fields[k.value] = (k, v)
    kinds = [k for k in ("int", "float") if k in fields]
    if len(kinds) != 1:
        raise BadInput(f"{_where(path, node)}: space.{key}: expected exactly one of int: [LOW, "
                       "HIGH] and float: [LOW, HIGH]")
    kind = kinds[0]
    bounds_node = fields[kind][1]
    bounds = _scalar(bounds_node)
    number = int if kind == "int" else (int, float)
    if (not isinstance(bounds, list) or len(bounds) != 2
            or not all(isinstance(b, number) and not isinstance(b, bool) for b in bounds)):
        raise BadInput(f"{_where(path, bounds_node)}: space.{key}: expected {kind}: [LOW, HIGH], "
                       f"two {'integers' if kind == 'int' else 'numbers'}, found "
                       f"{_set_text(bounds)}")
    low, high = bounds
    if not low < high:
        raise BadInput(f"{_where(path, bounds_node)}: space.{key}: expected LOW < HIGH, found "
                       f"[{low}, {high}]")
    log = False
    if "log" in fields:
        log = _scalar(fields["log"][1])
        if not isinstance(log, bool):
            raise BadInput(f"{_where(path, fields['log'][1])}: space.{key}: log: expected true "
                           "or false")
        if log and low <= 0:
            raise BadInput(f"{_where(path, bounds_node)}: space.{key}: a log range needs LOW > "
                           f"0, found {low}")
    step = None
    if "step" in fields:
        step = _scalar(fields["step"][1])
        if (not isinstance(step, number) or isinstance(step, bool) or step <= 0
                or (kind == "int" and (high - low) % step != 0)):
            raise BadInput(f"{_where(path, fields['step'][1])}: space.{key}: step: expected a "
                           f"positive {'integer that divides HIGH - LOW' if kind == 'int' else 'number'}")
        if log:
            raise BadInput(f"{_where(path, fields['step'][1])}: space.{key}: give log or step, "
                           "not both")
    if kind == "float":
        low, high = float(low), float(high)
    return Dimension(key, kind, low=low, high=high, log=log, step=step)


class Space:
    def __init__(self, path, base, fixed, dimensions, objectives, trials, sampler, seed, text):
        self.path, self.base, self.fixed, self.dimensions = path, base, fixed, dimensions
        self.objectives, self.trials, self.sampler, self.seed = objectives, trials, sampler, seed
        self.text = text

    def overrides(self, params):
        """The --set settings of a trial's parameters (the study's values by key)."""
        out = list(self.fixed)
        for d in self.dimensions:
            out.append(f"{d.key}={d.as_text(params[d.key])}")
        return out


def load_space(path):
    """Reads and checks an optimize file; raises BadInput naming file:line:column."""
    import yaml
    try:
        with open(path, encoding="utf-8") as f:
            text = f.read()
    except OSError as e:
        raise BadInput(f"{path}: cannot read: {e.strerror}")
    try:
        root = yaml.compose(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f"{path}:{mark.line + 1}:{mark.column + 1}" if mark else path
        raise BadInput(f"{where}: YAML syntax error: {getattr(e, 'problem', e)}")
    if not isinstance(root, yaml.MappingNode):
        raise BadInput(f"{path}: expected a mapping with base, space and objectives")
    found = {}
    for k, v in root.value:
        if k.value in found:
            raise BadInput(f"{_where(path, k)}: key '{k.value}' appears twice")
        if k.value not in FILE_KEYS:
            hint = " (an optimize file has a space, not axes)" if k.value == "axes" else ""
            raise BadInput(f"{_where(path, k)}: unknown key '{k.value}'{hint}; expected one of: "
                           f"{', '.join(FILE_KEYS)}")
        found[k.value] = (k, v)
    for needed in ("base", "space", "objectives"):
        if needed not in found:
            raise BadInput(f"{path}: missing key '{needed}'")
    base_node = found["base"][1]
    base = _scalar(base_node)
    if not isinstance(base, str) or not base:
        raise BadInput(f"{_where(path, base_node)}: base: expected the path of a run "
                       "configuration")
    base = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(path)), base))
    if not os.path.isfile(base):
        raise BadInput(f"{_where(path, base_node)}: base: no such file: {base}")
    fixed, keys = [], set()
    if "set" in found:
        node = found["set"][1]
        if not isinstance(node, yaml.MappingNode):
            raise BadInput(f"{_where(path, node)}: set: expected a mapping of SECTION.KEY: value")
        for k, v in node.value:
            key = _setting_key(path, k)
            if key in keys:
                raise BadInput(f"{_where(path, k)}: set: '{key}' appears twice")
            keys.add(key)
            fixed.append(f"{key}={_set_text(_scalar(v))}")
    node = found["space"][1]
    if not isinstance(node, yaml.MappingNode) or not node.value:
        raise BadInput(f"{_where(path, node)}: space: expected a non-empty mapping of "
                       "SECTION.KEY: choices or range")
    dimensions = []
    for k, v in node.value:
        key = _setting_key(path, k)
        if key in keys:
            raise BadInput(f"{_where(path, k)}: space: '{key}' is "
                           f"{'also under set' if any(f.startswith(key + '=') for f in fixed) else 'given twice'}")
        keys.add(key)
        d = _dimension(path, key, v)
        d.node = k
        dimensions.append(d)
    node = found["objectives"][1]
    objectives = _scalar(node)
    if (not isinstance(objectives, list) or not objectives
            or not all(isinstance(o, str) for o in objectives)):
        raise BadInput(f"{_where(path, node)}: objectives: expected a list of metric names")
    for i, o in enumerate(objectives):
        if o not in OBJECTIVES:
            raise BadInput(f"{_where(path, node.value[i])}: objectives: unknown '{o}'; expected "
                           f"any of: {', '.join(OBJECTIVES)} (all minimised)")
        if o in objectives[:i]:
            raise BadInput(f"{_where(path, node.value[i])}: objectives: '{o}' appears twice")
    trials, sampler, seed = 50, "tpe", 1
    if "trials" in found:
        trials = _scalar(found["trials"][1])
        if not isinstance(trials, int) or isinstance(trials, bool) or not 1 <= trials <= 100000:
            raise BadInput(f"{_where(path, found['trials'][1])}: trials: expected a whole number "
                           "from 1 to 100000")
    if "sampler" in found:
        sampler = _scalar(found["sampler"][1])
        if sampler not in SAMPLERS:
            raise BadInput(f"{_where(path, found['sampler'][1])}: sampler: expected one of "
                           f"{', '.join(SAMPLERS)}, found '{sampler}'")
    if "seed" in found:
        seed = _scalar(found["seed"][1])
        if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
            raise BadInput(f"{_where(path, found['seed'][1])}: seed: expected a whole number >= 0")
    return Space(path, base, fixed, dimensions, objectives, trials, sampler, seed, text)


# ---------------------------------------------------------------- fronts


def transformed(objectives, values):
    """The values as the hypervolume sees them: costs on a log10 scale."""
    return [math.log10(v) if o in LOG_OBJECTIVES else v for o, v in zip(objectives, values)]


def pareto_front(points):
    """Indices of the non-dominated points (all objectives minimised)."""
    front = []
    for i, p in enumerate(points):
        dominated = False
        for j, q in enumerate(points):
            if j != i and all(a <= b for a, b in zip(q, p)) and any(a < b for a, b in zip(q, p)):
                dominated = True
                break
        if not dominated:
            front.append(i)
    return front


def hypervolume(points, reference):
    """The volume dominated by `points` and bounded by `reference` (minimised), exact
    for any number of objectives by slicing along the first."""
    pts = [p for p in points if all(a < r for a, r in zip(p, reference))]
    if not pts:
        return 0.0
    if len(reference) == 1:
        return reference[0] - min(p[0] for p in pts)
    pts.sort(key=lambda p: p[0])
    volume = 0.0
    for i, p in enumerate(pts):
        upper = pts[i + 1][0] if i + 1 < len(pts) else reference[0]
        if upper > p[0]:
            volume += (upper - p[0]) * hypervolume([q[1:] for q in pts[:i + 1]], reference[1:])
    return volume


NSGA2_POPULATION = 20


def make_sampler(name, seed):
    import warnings

    import optuna
    # TPE's multivariate mode is marked experimental in Optuna 3.1: said once in docs/optimize.md.
    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)
    if name == "nsga2":
        return optuna.samplers.NSGAIISampler(seed=seed, population_size=NSGA2_POPULATION)
    if name == "tpe":
        return optuna.samplers.TPESampler(seed=seed, multivariate=True, n_startup_trials=10)
    return optuna.samplers.RandomSampler(seed=seed)


# ---------------------------------------------------------------- running


def run_trial(beeloop, space, params, folder):
    """Runs one design; returns (values or None, status, message)."""
    args = [beeloop, "run", space.base, "-q", "-o", folder, "--set", "run.plot=false"]
    for s in space.overrides(params):
        args += ["--set", s]
    done = subprocess.run(args, capture_output=True, text=True)
    metrics_path = os.path.join(folder, "metrics.json")
    meta_path = os.path.join(folder, "metadata.json")
    if not (os.path.isfile(metrics_path) and os.path.isfile(meta_path)):
        last = (done.stderr or done.stdout).strip().splitlines()
        return None, "failed", last[-1] if last else f"exit status {done.returncode}"
    with open(metrics_path) as f:
        metrics = json.load(f)
    if metrics.get("status") == "interrupted":
        # Cut short (Ctrl-C, SIGTERM): partial figures are not the design's.
        return None, "interrupted", "the run was interrupted"
    with open(meta_path) as f:
        cost = json.load(f).get("cost", {})
    duration = _duration(folder)
    values = []
    for o in space.objectives:
        v = cost.get(o) if o in COST_OBJECTIVES else metrics.get(o)
        if v is None and o.startswith("convergence_time"):
            v = duration  # never converged: the whole run
        if v is None or not isinstance(v, (int, float)) or not math.isfinite(v):
            return None, "failed", f"{o} is {v!r} in the run's files"
        values.append(float(v))
    return values, metrics.get("status", "unknown"), ""


def _duration(folder):
    import yaml
    with open(os.path.join(folder, "config.yaml")) as f:
        return float(yaml.safe_load(f)["run"]["duration_s"])


def check_space(beeloop, space):
    """Every end of every dimension validated with the base before any run."""
    for d in space.dimensions:
        for value in d.ends():
            args = [beeloop, "validate", space.base]
            for s in space.fixed + [f"{d.key}={value}"]:
                args += ["--set", s]
            done = subprocess.run(args, capture_output=True, text=True)
            if done.returncode != 0:
                message = (done.stderr or done.stdout).strip().splitlines()
                raise BadInput(f"{_where(space.path, d.node)}: space.{d.key} = {value}: "
                               f"{message[-1] if message else 'refused'}")


class Study:
    """The Optuna study of a space in DIR, with the ask, run, tell loop."""

    def __init__(self, space, folder, storage, sampler, seed):
        import warnings

        import optuna
        optuna.logging.set_verbosity(optuna.logging.WARNING)
        # The journal storage and TPE's multivariate mode are marked experimental in
        # Optuna 3.1; docs/optimize.md says so once.
        warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)
        self.space, self.folder = space, folder
        os.makedirs(os.path.join(folder, "trials"), exist_ok=True)
        if storage == "sqlite":
            url = "sqlite:///" + os.path.abspath(os.path.join(folder, "study.db"))
            make_storage, tries = (lambda: optuna.storages.RDBStorage(url)), 1
        elif storage == "journal":
            journal = os.path.join(folder, "study.journal")
            make_storage, tries = (lambda: optuna.storages.JournalStorage(
                optuna.storages.JournalFileStorage(journal))), 1
        else:
            # Workers started together race to create the database's tables or the
            # study: the one that lost finds them made when it tries again.
            make_storage, tries = (lambda: optuna.storages.RDBStorage(storage)), 5
        for attempt in range(tries):
            try:
                self.study = optuna.create_study(
                    study_name="beeloop", storage=make_storage(), load_if_exists=True,
                    directions=["minimize"] * len(space.objectives),
                    sampler=make_sampler(sampler, seed))
                break
            except Exception:
                if attempt + 1 == tries:
                    raise
                time.sleep(0.5 + attempt)
        # A resumed study's sampler starts from the seed and the trials it holds, so
        # that it does not propose again what it proposed before it was stopped.
        held = len(self.study.get_trials(deepcopy=False))
        if held:
            self.study.sampler = make_sampler(sampler, seed + 1000003 * held)
        attrs = self.study.user_attrs
        if "space" not in attrs:
            self.study.set_user_attr("space", space.text)
            self.study.set_user_attr("objectives", space.objectives)
        elif attrs["space"] != space.text:
            raise BadInput(f"{space.path}: {folder} holds the study of another optimize file; "
                           "give another -o DIR, or the file it was made from")
        self.distributions = {d.key: d.distribution() for d in space.dimensions}
        self.lock = threading.Lock()
        self.inflight = {}  # designs running on this command's workers: their events

    def finished(self):
        import optuna
        states = (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.FAIL)
        return [t for t in self.study.get_trials(deepcopy=False) if t.state in states]

    def stale(self):
        """Trials a killed command left RUNNING (single-command storage): failed, to run again."""
        import optuna
        for t in self.study.get_trials(deepcopy=False,
                                       states=(optuna.trial.TrialState.RUNNING,)):
            self.study.tell(t.number, state=optuna.trial.TrialState.FAIL)

    def _finished_twin(self, params, number):
        import optuna
        for t in self.study.get_trials(deepcopy=False,
                                       states=(optuna.trial.TrialState.COMPLETE,)):
            if t.params == params and t.number != number:
                return t
        return None

    def one(self, beeloop, log, budget):
        """Asks, runs and tells one trial; False (and nothing done) once the study holds
        `budget` trials finished or running, whichever worker or command holds them."""
        import optuna
        key = None
        with self.lock:
            held = len(self.study.get_trials(deepcopy=False, states=(
                optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.FAIL,
                optuna.trial.TrialState.RUNNING)))
            if held >= budget:
                return False
            trial = self.study.ask(self.distributions)
            params = dict(trial.params)
            cached = self._finished_twin(params, trial.number)
            key = tuple(sorted(params.items()))
            running = self.inflight.get(key) if cached is None else None
            if cached is None and running is None:
                self.inflight[key] = threading.Event()
        if running is not None:
            # The same design is running on another worker of this command: its answer.
            running.wait()
            with self.lock:
                cached = self._finished_twin(params, trial.number)
        name = f"t{trial.number:04d}"
        if cached is not None:
            trial.set_user_attr("cached_from", cached.number)
            trial.set_user_attr("status", cached.user_attrs.get("status", ""))
            with self.lock:
                self.study.tell(trial, cached.values)
            log(f"{name}: the design of t{cached.number:04d}, answered from the study")
            return True
        folder = os.path.join(self.folder, "trials", name)
        try:
            values, status, message = run_trial(beeloop, self.space, params, folder)
            trial.set_user_attr("status", status)
            with self.lock:
                if values is None:
                    trial.set_user_attr("message", message)
                    self.study.tell(trial, state=optuna.trial.TrialState.FAIL)
                else:
                    self.study.tell(trial, values)
        finally:
            with self.lock:
                event = self.inflight.pop(key, None)
            if event is not None:
                event.set()
        shown = ", ".join(f"{o} {v:.4g}" for o, v in zip(self.space.objectives, values or []))
        log(f"{name}: {status}{': ' + shown if values else ': ' + message}")
        return True


# ---------------------------------------------------------------- outputs


def write_outputs(study, space, folder, plot=True):
    import optuna
    trials = sorted(study.get_trials(deepcopy=False), key=lambda t: t.number)
    trials = [t for t in trials if t.state in (optuna.trial.TrialState.COMPLETE,
                                                optuna.trial.TrialState.FAIL)]
    keys = [d.key for d in space.dimensions]
    header = (["trial", "state", "status", "cached_from"] + keys + list(space.objectives))
    complete = [t for t in trials if t.state == optuna.trial.TrialState.COMPLETE]
    front = set(complete[i].number for i in pareto_front([t.values for t in complete]))

    def table(rows):
        out = io.StringIO()
        w = csv.writer(out, lineterminator="\n")
        w.writerow(header)
        for t in rows:
            w.writerow([t.number, t.state.name.lower(), t.user_attrs.get("status", ""),
                        t.user_attrs.get("cached_from", "")]
                       + [t.params.get(k, "") for k in keys]
                       + (list(t.values) if t.values else [""] * len(space.objectives)))
        return out.getvalue()

    write_atomically(os.path.join(folder, "summary.csv"), table(trials))
    write_atomically(os.path.join(folder, "pareto.csv"),
                 table([t for t in complete if t.number in front]))
    if plot and complete:
        plot_study(complete, front, space, os.path.join(folder, "optimize.png"))


def hypervolume_curve(values_in_order, objectives, reference):
    """The front's hypervolume after each finished trial."""
    curve, seen = [], []
    for v in values_in_order:
        if v is not None:
            seen.append(transformed(objectives, v))
        curve.append(hypervolume([seen[i] for i in pareto_front(seen)], reference)
                     if seen else 0.0)
    return curve


def reference_point(objectives, all_values):
    """The worst value of each objective over the trials, 10 % beyond (log for costs)."""
    ref = []
    for i in range(len(objectives)):
        worst = max(transformed(objectives, v)[i] for v in all_values)
        best = min(transformed(objectives, v)[i] for v in all_values)
        ref.append(worst + 0.1 * max(worst - best, abs(worst) * 1e-3, 1e-12))
    return ref


def plot_study(complete, front, space, path):
    plt = pyplot()
    objs = space.objectives
    fig, (ax, hv) = plt.subplots(1, 2, figsize=(11, 4.5))
    xs = [t.values[0] for t in complete]
    ys = [t.values[1] if len(objs) > 1 else 0 for t in complete]
    sc = ax.scatter(xs, ys, c=[t.number for t in complete], cmap="viridis", s=18)
    on = sorted((t for t in complete if t.number in front), key=lambda t: t.values[0])
    ax.plot([t.values[0] for t in on], [t.values[1] if len(objs) > 1 else 0 for t in on],
            "r.-", label="front (all objectives)")
    ax.set_xlabel(objs[0])
    ax.set_ylabel(objs[1] if len(objs) > 1 else "")
    if len(objs) > 1 and objs[1] in LOG_OBJECTIVES:
        ax.set_yscale("log")
    if objs[0] in LOG_OBJECTIVES:
        ax.set_xscale("log")
    fig.colorbar(sc, ax=ax, label="trial")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(f"{len(complete)} trials, {len(front)} on the front")
    reference = reference_point(objs, [t.values for t in complete])
    curve = hypervolume_curve([t.values for t in complete], objs, reference)
    hv.plot(range(1, len(curve) + 1), curve)
    hv.set_xlabel("finished trials")
    hv.set_ylabel("hypervolume of the front")
    hv.set_title("reference: the worst of each objective + 10 % (costs in log10)", fontsize=9)
    fig.suptitle(f"beeloop optimize {os.path.basename(space.path)}: {space.sampler}, "
                 f"seed {space.seed}")
    fig.tight_layout()
    save_png(fig, path)
    plt.close(fig)


# ---------------------------------------------------------------- SLURM


def _shell_quote(text):
    return "'" + text.replace("'", "'\\''") + "'"


def submit_workers(args, space, folder, beeloop):
    """`--slurm N`: a job array of N workers, each this command on the shared storage
    with its own seed (the file's plus the task's index). Returns the exit status."""
    if args.slurm < 1 or args.slurm > 10000:
        raise BadInput(f"--slurm: expected a number of workers from 1 to 10000, found "
                       f"{args.slurm}")
    if args.storage == "sqlite":
        raise BadInput("--slurm: the workers share the study: give --storage journal (a shared "
                       "file system) or a database URL, not the default SQLite file")
    for a in args.sbatch_arg:
        if not a.startswith("--") or " " in a or "\n" in a:
            raise BadInput(f"--sbatch-arg: expected one option such as --account=lab (no "
                           f"spaces), found '{a}'")
    folder = os.path.abspath(folder)
    slurm = os.path.join(folder, "slurm")
    os.makedirs(slurm, exist_ok=True)
    # The study is created (or checked) here, once: the workers then only load it.
    Study(space, folder, args.storage, space.sampler, space.seed)
    command = [os.path.abspath(beeloop), "optimize", os.path.abspath(args.file), "-o", folder,
               "--storage", args.storage if args.storage != "journal" else "journal",
               "--trials", str(space.trials), "--sampler", space.sampler, "--no-plot"]
    lines = ["#!/bin/bash", "#SBATCH --job-name=beeloop-optimize",
             f"#SBATCH --array=0-{args.slurm - 1}",
             f"#SBATCH --output={os.path.join(slurm, 'worker-%a.log')}"]
    lines += [f"#SBATCH {a}" for a in args.sbatch_arg]
    lines += ["# One worker: its own seed, the shared study (docs/optimize.md).",
              "exec " + " ".join(_shell_quote(c) for c in command)
              + f" --seed $(({space.seed} + SLURM_ARRAY_TASK_ID))", ""]
    script = os.path.join(slurm, "workers.sbatch")
    write_atomically(script, "\n".join(lines))
    done = subprocess.run(["sbatch", "--parsable", script], capture_output=True, text=True)
    if done.returncode != 0:
        print(f"beeloop optimize: sbatch failed: {(done.stderr or done.stdout).strip()}",
              file=sys.stderr)
        return EXIT_FAILED
    job = done.stdout.strip().split(";")[0]
    write_atomically(os.path.join(slurm, "job_id"), job + "\n")
    print(f"beeloop optimize: submitted worker array job {job} ({args.slurm} workers) for "
          f"{folder}; once it is done, the same command without --slurm writes the figure",
          file=sys.stderr)
    return EXIT_OK


# ---------------------------------------------------------------- main


def main(argv):
    parser = argparse.ArgumentParser(prog="beeloop optimize", description=__doc__.split("\n")[0])
    parser.add_argument("file")
    parser.add_argument("-o", dest="out", help="the study's folder (default "
                        "runs/optimize/<file stem>)")
    parser.add_argument("--trials", type=int, help="the budget of finished trials")
    parser.add_argument("--sampler", choices=SAMPLERS)
    parser.add_argument("--seed", type=int)
    parser.add_argument("--storage", default="sqlite",
                        help="sqlite (DIR/study.db, the default), journal (DIR/study.journal, "
                             "for a shared file system) or a database URL (postgresql://...)")
    parser.add_argument("-j", dest="jobs", type=int, default=1, help="trials at once")
    parser.add_argument("--no-plot", action="store_true")
    parser.add_argument("--check", action="store_true",
                        help="check the file and every end of its space against the base "
                             "configuration, and run nothing")
    parser.add_argument("--slurm", type=int, metavar="N",
                        help="submit N workers as a SLURM job array against the shared "
                             "--storage (journal or a database URL), and return")
    parser.add_argument("--sbatch-arg", action="append", default=[],
                        help="one more #SBATCH option for the workers (e.g. --partition=gpu)")
    parser.add_argument("--beeloop", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    beeloop = args.beeloop or "beeloop"
    try:
        import optuna  # noqa: F401
    except ImportError:
        print("beeloop optimize: needs Optuna (apt-get install python3-optuna)", file=sys.stderr)
        return EXIT_FAILED
    try:
        space = load_space(args.file)
        if args.trials is not None:
            if args.trials < 1:
                raise BadInput("--trials: expected a whole number >= 1")
            space.trials = args.trials
        if args.sampler:
            space.sampler = args.sampler
        if args.seed is not None:
            space.seed = args.seed
        if args.jobs < 1:
            raise BadInput("-j: expected a whole number >= 1")
        folder = args.out or os.path.join(
            "runs", "optimize", os.path.splitext(os.path.basename(args.file))[0])
        check_space(beeloop, space)
        if args.check:
            print(f"{args.file}: ok ({len(space.dimensions)} dimensions, {space.trials} trials "
                  f"of {space.sampler})")
            return EXIT_OK
        if args.slurm is not None:
            return submit_workers(args, space, folder, beeloop)
        study = Study(space, folder, args.storage, space.sampler, space.seed)
    except BadInput as e:
        print(f"beeloop optimize: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.storage == "sqlite":
        # The study of one command: a trial left RUNNING is one a killed command left.
        # (A journal or a database may be shared by workers: theirs are left alone.)
        study.stale()
    done = len(study.finished())
    left = space.trials - done
    print(f"beeloop optimize: {folder}: {done} trials finished, {max(left, 0)} to run "
          f"({space.sampler}, seed {space.seed})", file=sys.stderr)

    def log(line):
        print(line, file=sys.stderr, flush=True)

    errors = []

    def worker():
        while not errors:
            try:
                if not study.one(beeloop, log, space.trials):
                    return
                with study.lock:
                    write_outputs(study.study, space, folder, plot=False)
            except Exception as e:  # a fault of the tool, not of a trial: stop
                errors.append(e)
                return

    try:
        # Daemons: on Ctrl-C the command ends without waiting for the trials under way
        # (their runs get the signal too); the study fails them when it resumes.
        threads = [threading.Thread(target=worker, daemon=True) for _ in range(args.jobs)]
        for t in threads:
            t.start()
        for t in threads:
            while t.is_alive():
                t.join(0.2)
    except KeyboardInterrupt:
        print("beeloop optimize: interrupted; run the same command to resume", file=sys.stderr)
        return 130
    write_outputs(study.study, space, folder, plot=not args.no_plot)
    if errors:
        print(f"beeloop optimize: {errors[0]}", file=sys.stderr)
        return EXIT_FAILED
    import optuna
    failed = sum(1 for t in study.finished() if t.state == optuna.trial.TrialState.FAIL)
    print(f"  summary: {os.path.join(folder, 'summary.csv')} (front: "
          f"{os.path.join(folder, 'pareto.csv')}){'; ' + str(failed) + ' failed' if failed else ''}",
          file=sys.stderr)
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
