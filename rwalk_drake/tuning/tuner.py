"""Bayesian optimisation of the pattern generator's weights (paper section 3).

The tuner minimises the walking cost J(beta, gamma) (alpha = 1 fixed) with a
Gaussian-process surrogate from scikit-optimize; this module is the only one
that imports it. The first evaluation is at the upper bounds (1000, 1000, ...)
as in the paper, then batches of ``workers`` points (``Optimizer.ask(n_points=
workers)``, constant liar) are evaluated at once through a
``concurrent.futures``-style executor (:mod:`rwalk_drake.tuning.executors`).

The objective is any picklable callable ``objective(weights, scenario,
duration, seed, config_file) -> dict`` returning at least ``cost`` (float) and
``fell`` (bool), and optionally ``fall_reason`` and ``wall_time_s`` plus other
keys, which are recorded too. The default is
``rwalk_drake.experiment.evaluation.evaluate`` (the full-body walking simulation).

Files in the output folder DIR:

- ``run.json``: the run's configuration and its fingerprint (the settings that
  decide the history); a folder holding another run is never mixed with this one.
- ``evaluations.jsonl``: one JSON line per finished evaluation, appended,
  flushed and fsync'ed as soon as it finishes (in completion order). Each line
  holds ``call`` (1-based, in the optimiser's order), ``batch``,
  ``batch_size``, one key per searched weight (``beta``, ``gamma``, ...),
  ``alpha``, ``cost``, ``fell``, ``fall_reason``, ``wall_time_s`` and the
  objective's other keys.
- ``result.json``, ``convergence.png``, ``surrogate.png`` and, with a replay
  writer, ``best_replay.html``.

Resuming (``resume=True``) replays the optimiser: for every logged batch it
asks for the same number of points again (the random state advances exactly
as in the first run) and tells it the logged results, evaluating only the
points that are missing from the log (in flight when the run stopped, or on a
truncated last line). So an interrupted and resumed run has the same history
as one that was never interrupted. Same seed and same ``workers``: the same
history (results are told in submission order, never completion order).
"""

import concurrent.futures as cf
import dataclasses as dc
import hashlib
import json
import math
import os
import time
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from rwalk_drake.common.errors import ConfigError, RwalkError
from rwalk_drake.common.json_safe import json_safe
from rwalk_drake.planning.config import MAX_WEIGHT, WEIGHT_BOUND
from rwalk_drake.tuning.executors import (
    DEFAULT_SCHEDULER_TIMEOUT,
    EXECUTORS,
    as_completed,
    make_executor,
    stop_executor,
)

SCENARIOS = ("none", "push", "friction", "push_friction")

#: Weights the tuner may search: the paper's (beta, gamma), or its future work
#: with each split into sagittal (x) and lateral (y) parts.
WEIGHT_NAMES = ("beta", "gamma", "beta_x", "beta_y", "gamma_x", "gamma_y")
PAPER_DIMENSIONS = ("beta", "gamma")
SPLIT_DIMENSIONS = ("beta_x", "beta_y", "gamma_x", "gamma_y")

ACQ_FUNCS = ("gp_hedge", "EI", "PI", "LCB")
ACQ_OPTIMIZERS = ("lbfgs", "sampling")

RUN_NAME = "run.json"
LOG_NAME = "evaluations.jsonl"
RESULT_NAME = "result.json"
CONVERGENCE_NAME = "convergence.png"
SURROGATE_NAME = "surrogate.png"
REPLAY_NAME = "best_replay.html"

#: The relative improvement of the best cost below which the tuning counts as settled.
SETTLE_TOLERANCE = 0.01

Objective = Callable[[dict[str, float], str, float | None, int, str | None], dict]
Replay = Callable[[dict[str, float], Path], None]


class TuningError(RwalkError):
    """The tuning cannot go on: an unreadable log, or an objective that failed."""


class TuningWarning(UserWarning):
    """Something in the output folder was repaired (e.g. a truncated last log line)."""


@dc.dataclass
class WeightDimension:
    """One searched weight of the pattern generator.

    Args:
        name: the weight's name as the objective knows it, one of WEIGHT_NAMES.
        low: lower bound (same unit as the weight), >= 0.
        high: upper bound, > low, <= 1e6. The first evaluation is at the upper
            bound of every dimension (the paper: 1000).
    """

    name: str = "beta"
    low: float = 0.0
    high: float = 1000.0


def dimensions_for(names: Sequence[str], low: float = 0.0, high: float = 1000.0) -> list:
    """WeightDimensions over [low, high] for the given names (e.g. SPLIT_DIMENSIONS)."""
    return [WeightDimension(name=name, low=low, high=high) for name in names]


def _paper_dimensions() -> list[WeightDimension]:
    return dimensions_for(PAPER_DIMENSIONS)


@dc.dataclass
class TuningConfig:
    """Settings of one tuning run. Call :meth:`validate` after loading from YAML.

    Args:
        scenario: the disturbance scenario, one of SCENARIOS.
        calls: number of evaluations of the objective, >= 1 (the paper: 30).
        seed: random state of the optimiser, and the seed handed to every
            evaluation (the tuning's rollouts use the nominal disturbance, so
            it only matters to a randomised objective), >= 0.
        workers: points evaluated at once (the batch size of ``ask``), >= 1;
            with the local executor also the number of processes. The default,
            2, fits the 2-core machines this project targets; it is a fixed
            number (not the core count) because the history depends on it.
        executor: "local" (processes on this machine) or "dask" (a cluster).
        scheduler: the Dask scheduler's address, e.g. "tcp://host:8786" (dask only).
        scheduler_timeout: seconds to wait for the Dask scheduler, > 0.
        duration: simulated walking time of each evaluation, s, > 0 (5 s by
            default: both pushes of the push scenarios and 1.5 s after the
            second; a 5 s rollout costs about 30-40 s of wall time here);
            None: the walking configuration's own (10 s).
        alpha: the fixed CoM velocity weight handed to the objective ((m/s)^-2).
        dimensions: the searched weights and their bounds; the default is the
            paper's beta, gamma in [0, 1000].
        initial_points: evaluations before the surrogate is used, counting the
            first one at the upper bounds (the rest are random), >= 1.
        acq_func: scikit-optimize's acquisition function, one of ACQ_FUNCS.
        acq_optimizer: how the acquisition is minimised, one of ACQ_OPTIMIZERS.
        config_file: a YAML file handed to the objective (the walking
            configuration), or None for its defaults.
    """

    scenario: str = "none"
    calls: int = 30
    seed: int = 0
    workers: int = 2
    executor: str = "local"
    scheduler: str = ""
    scheduler_timeout: float = DEFAULT_SCHEDULER_TIMEOUT
    duration: float | None = 5.0
    alpha: float = 1.0
    dimensions: list[WeightDimension] = dc.field(default_factory=_paper_dimensions)
    initial_points: int = 6
    acq_func: str = "gp_hedge"
    acq_optimizer: str = "lbfgs"
    config_file: str | None = None

    def validate(self) -> None:
        """Raises ConfigError naming the first field out of range."""
        if self.scenario not in SCENARIOS:
            raise ConfigError(
                f"Scenario '{self.scenario}' not known. Valid names are: {list(SCENARIOS)}"
            )
        _integer("calls", self.calls, 1)
        _integer("seed", self.seed, 0)
        _integer("workers", self.workers, 1)
        _integer("initial_points", self.initial_points, 1)
        if self.executor not in EXECUTORS:
            raise ConfigError(
                f"Executor '{self.executor}' not known. Valid names are: {list(EXECUTORS)}"
            )
        if self.executor == "dask" and not self.scheduler:
            raise ConfigError("executor 'dask' needs a scheduler address (--scheduler).")
        if self.executor != "dask" and self.scheduler:
            raise ConfigError("a scheduler address is only used with executor 'dask'.")
        for name in ("scheduler_timeout", "duration"):
            value = getattr(self, name)
            if name == "duration" and value is None:
                continue
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ConfigError(f"{name} must be a positive number; got {value!r}.")
        if not (math.isfinite(self.alpha) and 0.0 <= self.alpha <= MAX_WEIGHT):
            raise ConfigError(f"alpha must be in [0, {MAX_WEIGHT:g}]; got {self.alpha!r}.")
        if self.acq_func not in ACQ_FUNCS:
            raise ConfigError(
                f"acq_func '{self.acq_func}' not known. Valid names are: {list(ACQ_FUNCS)}"
            )
        if self.acq_optimizer not in ACQ_OPTIMIZERS:
            raise ConfigError(
                f"acq_optimizer '{self.acq_optimizer}' not known. "
                f"Valid names are: {list(ACQ_OPTIMIZERS)}"
            )
        self._validate_dimensions()

    def _validate_dimensions(self) -> None:
        if not self.dimensions:
            raise ConfigError("dimensions must name at least one weight.")
        names = [dim.name for dim in self.dimensions]
        for dim in self.dimensions:
            if dim.name not in WEIGHT_NAMES:
                raise ConfigError(
                    f"Weight '{dim.name}' not known. Valid names are: {list(WEIGHT_NAMES)}"
                )
            if names.count(dim.name) > 1:
                raise ConfigError(f"weight '{dim.name}' appears twice in dimensions.")
            for part in ("x", "y"):
                if dim.name in ("beta", "gamma") and f"{dim.name}_{part}" in names:
                    raise ConfigError(
                        f"weights '{dim.name}' and '{dim.name}_{part}' cannot both be "
                        "searched (the split weights replace the plain one)."
                    )
            if not (math.isfinite(dim.low) and math.isfinite(dim.high)):
                raise ConfigError(
                    f"bounds of '{dim.name}' must be finite; got {dim.low!r}, {dim.high!r}."
                )
            if dim.low >= dim.high:
                raise ConfigError(
                    f"bounds of '{dim.name}' are reversed or empty: low {dim.low:g} >= "
                    f"high {dim.high:g}."
                )
            if dim.low < 0.0 or dim.high > WEIGHT_BOUND:
                raise ConfigError(
                    f"bounds of '{dim.name}' must lie in [0, {WEIGHT_BOUND:g}]; got "
                    f"[{dim.low:g}, {dim.high:g}]."
                )

    @property
    def names(self) -> list[str]:
        """The searched weights' names, in order."""
        return [dim.name for dim in self.dimensions]

    @property
    def initial_point(self) -> list[float]:
        """The first evaluated point: every weight at its upper bound."""
        return [float(dim.high) for dim in self.dimensions]


def _integer(name: str, value: Any, minimum: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int | float) or int(value) != value:
        raise ConfigError(f"{name} must be an integer >= {minimum}; got {value!r}.")
    if value < minimum:
        raise ConfigError(f"{name} must be an integer >= {minimum}; got {value!r}.")


def load_tuning_config(path: str | os.PathLike) -> TuningConfig:
    """Reads a TuningConfig from YAML (unknown keys are rejected) and validates it."""
    from pydrake.common.yaml import yaml_load_typed

    try:
        text = Path(path).read_text()
    except OSError as err:
        raise ConfigError(f"cannot read the tuning configuration '{path}': {err}") from None
    try:
        config = yaml_load_typed(schema=TuningConfig, data=text)
    except RuntimeError as err:
        raise ConfigError(f"{path}: {err}") from None
    config.validate()
    return config


@dc.dataclass
class TuningResult:
    """What :func:`tune` found.

    Args:
        best_weights: the searched weights of the lowest cost (name -> value).
        best_cost: the lowest cost J.
        best_call: the 1-based call that found it.
        calls: evaluations in the history.
        calls_to_settle: the first call after which the best cost improves by
            less than 1% to the end.
        history: the evaluation records in call order (as in evaluations.jsonl).
        out_dir: the output folder.
    """

    best_weights: dict[str, float]
    best_cost: float
    best_call: int
    calls: int
    calls_to_settle: int
    history: list[dict]
    out_dir: Path


def default_objective() -> Objective:
    """The full-body walking objective (imported now).

    It is ``rwalk_drake.experiment.evaluation.evaluate``.
    """
    try:
        from rwalk_drake.experiment.evaluation import evaluate
    except ImportError as err:
        raise TuningError(
            "the walking objective rwalk_drake.experiment.evaluation.evaluate "
            f"cannot be imported: {err}"
        ) from None
    return evaluate


def call_objective(
    objective: Objective,
    weights: dict[str, float],
    scenario: str,
    duration: float | None,
    seed: int,
    config_file: str | None,
) -> dict:
    """Runs one evaluation (in a worker); adds ``wall_time_s`` if the objective does not."""
    start = time.perf_counter()
    result = dict(objective(weights, scenario, duration, seed, config_file))
    result.setdefault("wall_time_s", time.perf_counter() - start)
    return result


def objective_name(objective: Callable) -> str:
    """``module:qualname`` of a callable (recorded in run.json)."""
    module = getattr(objective, "__module__", None) or type(objective).__module__
    name = getattr(objective, "__qualname__", None) or type(objective).__qualname__
    return f"{module}:{name}"


def run_fingerprint(config: TuningConfig, objective: Callable) -> dict:
    """The settings that decide the history; a resumed run must match them exactly.

    ``calls`` (a resumed run may go further), ``workers`` (the batch sizes are
    in the log) and the executor are not part of it.
    """
    config_sha256 = None
    if config.config_file:
        try:
            config_sha256 = hashlib.sha256(Path(config.config_file).read_bytes()).hexdigest()
        except OSError as err:
            raise ConfigError(f"cannot read config_file '{config.config_file}': {err}") from None
    return {
        "objective": objective_name(objective),
        "scenario": config.scenario,
        "seed": int(config.seed),
        "duration": None if config.duration is None else float(config.duration),
        "alpha": float(config.alpha),
        "dimensions": [[d.name, float(d.low), float(d.high)] for d in config.dimensions],
        "initial_points": int(config.initial_points),
        "acq_func": config.acq_func,
        "acq_optimizer": config.acq_optimizer,
        "config_file": config.config_file,
        "config_sha256": config_sha256,
    }


def calls_to_settle(costs: Sequence[float], tolerance: float = SETTLE_TOLERANCE) -> int:
    """The first (1-based) call after which the best cost improves by less than ``tolerance``.

    That is the smallest i with ``best_i - best_N <= tolerance * |best_i|``,
    best_i being the running minimum after call i.
    """
    if len(costs) == 0:
        raise ValueError("calls_to_settle needs at least one cost")
    best = np.minimum.accumulate(np.asarray(costs, dtype=float))
    final = best[-1]
    for i, value in enumerate(best):
        if value - final <= tolerance * abs(value):
            return i + 1
    return len(costs)  # not reached: the last call always qualifies


# ---------------------------------------------------------------------------
# The log


def read_log(path: Path, names: Sequence[str]) -> list[dict]:
    """Reads evaluations.jsonl, repairing a truncated last line (TuningWarning).

    A last line cut short by a kill is removed from the file (its point will be
    evaluated again); a complete last line missing only its newline gets one.
    Any other unreadable line raises TuningError.
    """
    if not path.exists():
        return []
    data = path.read_bytes()
    lines = data.split(b"\n")
    records: list[dict] = []
    good_bytes = 0
    for index, line in enumerate(lines):
        last = index == len(lines) - 1
        if last and line == b"":
            break
        try:
            record = json.loads(line)
            _check_record(record, names)
        except (ValueError, TuningError) as err:
            if last:
                warnings.warn(
                    f"{path}: the last line is incomplete (the run stopped while writing "
                    "it); it is skipped and its point will be evaluated again.",
                    TuningWarning,
                    stacklevel=2,
                )
                with path.open("r+b") as file:
                    file.truncate(good_bytes)
                break
            raise TuningError(
                f"{path}: line {index + 1} is not an evaluation record ({err}); "
                "repair or remove the line."
            ) from None
        if last:  # complete, but the newline was not written
            with path.open("ab") as file:
                file.write(b"\n")
        good_bytes += len(line) + 1
        records.append(record)
    calls = [record["call"] for record in records]
    if len(set(calls)) != len(calls):
        raise TuningError(f"{path}: a call appears twice; the log is corrupt.")
    return records


def _check_record(record: Any, names: Sequence[str]) -> None:
    if not isinstance(record, dict):
        raise TuningError("not a JSON object")
    required = ["call", "batch", "batch_size", "cost", "fell", *names]
    missing = [key for key in required if key not in record]
    if missing:
        raise TuningError(f"missing keys {missing}")


def append_record(path: Path, record: dict) -> None:
    """Appends one JSON line and forces it to disk before returning."""
    line = json.dumps(json_safe(record), allow_nan=False) + "\n"
    with path.open("a", encoding="utf-8") as file:
        file.write(line)
        file.flush()
        os.fsync(file.fileno())


def _write_json(path: Path, data: dict) -> None:
    temporary = path.with_name(path.name + ".tmp")
    temporary.write_text(json.dumps(json_safe(data), indent=2, allow_nan=False) + "\n")
    os.replace(temporary, path)


def _prepare_folder(out: Path, fingerprint: dict, config: TuningConfig, resume: bool) -> None:
    """Checks the folder's earlier run (if any) against this one; writes run.json."""
    log = out / LOG_NAME
    run = out / RUN_NAME
    has_log = log.exists() and log.stat().st_size > 0
    earlier = None
    if run.exists():
        try:
            earlier = json.loads(run.read_text())["fingerprint"]
        except (ValueError, KeyError, TypeError):
            earlier = None
    if has_log:
        if earlier is None:
            raise ConfigError(
                f"{out} holds {LOG_NAME} without a readable {RUN_NAME}: it cannot be "
                "matched to this run; choose another --out."
            )
        differences = [
            f"{key}={earlier.get(key)!r} (this run: {value!r})"
            for key, value in fingerprint.items()
            if earlier.get(key) != value
        ]
        if differences:
            raise ConfigError(
                f"{out} holds another run's evaluations ({'; '.join(differences)}); "
                "choose another --out."
            )
        if not resume:
            raise ConfigError(
                f"{out} already holds evaluations of this run; pass --resume to continue "
                "it, or choose another --out."
            )
    _write_json(
        run,
        {"fingerprint": fingerprint, "config": dc.asdict(config), "calls": int(config.calls)},
    )


# ---------------------------------------------------------------------------
# The optimiser (the only place that knows scikit-optimize)


def _make_optimizer(config: TuningConfig, n_initial_points: int | None = None):
    from skopt import Optimizer
    from skopt.space import Real

    space = [Real(float(d.low), float(d.high), name=d.name) for d in config.dimensions]
    return Optimizer(
        space,
        base_estimator="GP",
        n_initial_points=config.initial_points if n_initial_points is None else n_initial_points,
        acq_func=config.acq_func,
        acq_optimizer=config.acq_optimizer,
        random_state=int(config.seed),
    )


def _propose(optimizer, config: TuningConfig, batch: int, size: int) -> list[list[float]]:
    """The points of one batch: the upper bounds first, then ``ask(n_points=...)``."""
    points: list[list[float]] = []
    if batch == 0:
        points.append(config.initial_point)
        size -= 1
    if size > 0:
        points += [[float(v) for v in x] for x in optimizer.ask(n_points=size)]
    return points


def surrogate_mean(config: TuningConfig, history: Sequence[dict], optimizer=None):
    """A function mapping points (n, d) in weight units to the surrogate's mean cost (n,).

    Uses the optimiser's last fitted GP, or fits one on the history.
    """
    if optimizer is None or not optimizer.models:
        optimizer = _make_optimizer(config, n_initial_points=1)
        optimizer.tell(
            [[float(r[name]) for name in config.names] for r in history],
            [float(r["cost"]) for r in history],
        )
    model = optimizer.models[-1]
    space = optimizer.space

    def mean(points: np.ndarray) -> np.ndarray:
        points = np.atleast_2d(np.asarray(points, dtype=float))
        return np.asarray(model.predict(space.transform(points.tolist())), dtype=float)

    return mean


# ---------------------------------------------------------------------------
# The loop


def _same_point(a: Sequence[float], b: Sequence[float]) -> bool:
    return bool(np.allclose(a, b, rtol=1e-12, atol=1e-9))


def _format_time(seconds: float) -> str:
    seconds = round(seconds)
    hours, rest = divmod(seconds, 3600)
    minutes, secs = divmod(rest, 60)
    return f"{hours}:{minutes:02d}:{secs:02d}" if hours else f"{minutes}:{secs:02d}"


def _record(
    config: TuningConfig, call: int, batch: int, size: int, point: Sequence[float], out: dict
) -> dict:
    try:
        cost = float(out["cost"])
        fell = out["fell"]
    except (KeyError, TypeError, ValueError) as err:
        raise TuningError(
            f"the objective must return a dict with 'cost' and 'fell'; got {out!r} ({err})"
        ) from None
    if not math.isfinite(cost):
        weights = dict(zip(config.names, point, strict=True))
        raise TuningError(f"the objective returned a non-finite cost {cost!r} at {weights}")
    record: dict = {"call": call, "batch": batch, "batch_size": size}
    record.update({name: float(v) for name, v in zip(config.names, point, strict=True)})
    record.update(
        {
            "alpha": float(config.alpha),
            "cost": cost,
            "fell": bool(fell),
            "fall_reason": str(out.get("fall_reason", "")),
            "wall_time_s": float(out.get("wall_time_s", math.nan)),
        }
    )
    for key, value in out.items():
        if key not in record:
            record[key] = value
    return record


def tune(
    config: TuningConfig,
    out_dir: str | os.PathLike,
    objective: Objective | None = None,
    *,
    resume: bool = False,
    executor: cf.Executor | None = None,
    replay: Replay | None = None,
    progress: Callable[[str], None] | None = print,
    plots: bool = True,
) -> TuningResult:
    """Runs (or resumes) the Bayesian optimisation of the pattern generator's weights.

    Args:
        config: the run's settings (validated here).
        out_dir: the output folder DIR (created if needed).
        objective: a picklable ``f(weights, scenario, duration, seed,
            config_file) -> dict``; ``weights`` holds ``alpha`` and the
            searched weights. Default: ``rwalk_drake.experiment.evaluation.evaluate``.
        resume: continue the run logged in DIR/evaluations.jsonl.
        executor: where to evaluate (not shut down here); default: built from
            ``config.executor``, ``config.workers``, ``config.scheduler``.
        replay: ``replay(best_weights, DIR/best_replay.html)`` called at the end.
        progress: receives one line per finished evaluation (None: silent).
        plots: write convergence.png and surrogate.png.

    Returns:
        The best weights, the history and the convergence figures.

    Raises:
        ConfigError: bad settings, or DIR holds another run (or this one without resume).
        TuningError: an unreadable log, or an objective that raised or returned
            a bad result (the evaluations finished before it are in the log).
    """
    config.validate()
    if objective is None:
        objective = default_objective()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    fingerprint = run_fingerprint(config, objective)
    _prepare_folder(out, fingerprint, config, resume)
    log_path = out / LOG_NAME
    logged = {int(r["call"]): r for r in read_log(log_path, config.names)} if resume else {}
    say = progress if progress is not None else (lambda line: None)
    if resume:
        say(f"resuming: {len(logged)} evaluations in {log_path}, target {config.calls} calls")

    optimizer = _make_optimizer(config)
    own_executor = executor is None
    if own_executor:
        executor = make_executor(
            config.executor, config.workers, config.scheduler, config.scheduler_timeout
        )
    history: dict[int, dict] = {}
    start = time.perf_counter()
    evaluated = 0
    best_so_far = min((r["cost"] for r in logged.values()), default=math.inf)
    mismatch_warned = False
    call = 0
    batch = 0
    try:
        while call < config.calls or any(c > call for c in logged):
            in_log = [r for r in logged.values() if r["batch"] == batch]
            size = (
                int(in_log[0]["batch_size"]) if in_log else min(config.workers, config.calls - call)
            )
            proposed = _propose(optimizer, config, batch, size)
            batch_calls = list(range(call + 1, call + size + 1))
            points: dict[int, list[float]] = {}
            pending: list[int] = []
            for number, point in zip(batch_calls, proposed, strict=True):
                record = logged.get(number)
                if record is None:
                    points[number] = point
                    pending.append(number)
                    continue
                points[number] = [float(record[name]) for name in config.names]
                history[number] = record
                if not _same_point(points[number], point) and not mismatch_warned:
                    warnings.warn(
                        f"resume: call {number} in the log is not the point the optimiser "
                        "proposes now (another scikit-optimize version or BLAS?); continuing "
                        "from the logged points, the history will differ from an "
                        "uninterrupted run.",
                        TuningWarning,
                        stacklevel=2,
                    )
                    mismatch_warned = True
            futures = {
                executor.submit(
                    call_objective,
                    objective,
                    {
                        "alpha": float(config.alpha),
                        **dict(zip(config.names, points[n], strict=True)),
                    },
                    config.scenario,
                    None if config.duration is None else float(config.duration),
                    int(config.seed),
                    config.config_file,
                ): n
                for n in pending
            }
            failure: TuningError | None = None
            for future in as_completed(futures):
                number = futures[future]
                weights = dict(zip(config.names, points[number], strict=True))
                try:
                    record = _record(config, number, batch, size, points[number], future.result())
                except TuningError as err:
                    failure = failure or err
                    continue
                except Exception as err:
                    failure = failure or TuningError(
                        f"the objective failed at call {number} {weights}: "
                        f"{type(err).__name__}: {err}"
                    )
                    continue
                append_record(log_path, record)
                history[number] = record
                evaluated += 1
                best_so_far = min(best_so_far, record["cost"])
                done = len(history) + sum(1 for c in logged if c not in history)
                elapsed = time.perf_counter() - start
                left = elapsed / evaluated * max(config.calls - done, 0)
                shown = "  ".join(f"{k}={v:8.2f}" for k, v in weights.items())
                say(
                    f"[{done:>{len(str(config.calls))}}/{config.calls}] call {number}  {shown}  "
                    f"J={record['cost']:.4g}{' (fell)' if record['fell'] else ''}  "
                    f"best={best_so_far:.4g}  elapsed {_format_time(elapsed)}  "
                    f"left ~{_format_time(left)}"
                )
            if failure is not None:
                raise failure
            optimizer.tell(
                [points[n] for n in batch_calls], [float(history[n]["cost"]) for n in batch_calls]
            )
            call += size
            batch += 1
    except BaseException:
        if own_executor:
            stop_executor(executor)
        raise
    if own_executor:
        executor.shutdown(wait=True)

    records = [history[n] for n in sorted(history)]
    result = _finish(config, out, records, optimizer, replay, plots)
    say(
        f"best J={result.best_cost:.4g} at call {result.best_call}: "
        + ", ".join(f"{k}={v:.2f}" for k, v in result.best_weights.items())
        + f"; settled after {result.calls_to_settle} calls; wrote {out / RESULT_NAME}"
    )
    return result


def _finish(
    config: TuningConfig,
    out: Path,
    records: list[dict],
    optimizer,
    replay: Replay | None,
    plots: bool,
) -> TuningResult:
    costs = [float(r["cost"]) for r in records]
    best_index = int(np.argmin(costs))
    best = records[best_index]
    best_weights = {name: float(best[name]) for name in config.names}
    settle = calls_to_settle(costs)
    summary: dict = {f"best_{name}": value for name, value in best_weights.items()}
    summary.update(
        {
            "best_cost": costs[best_index],
            "best_call": int(best["call"]),
            "best_fell": bool(best["fell"]),
            "best_weights": {"alpha": float(config.alpha), **best_weights},
            "calls": len(records),
            "calls_to_settle": settle,
            "falls": sum(1 for r in records if r["fell"]),
            "scenario": config.scenario,
            "seed": int(config.seed),
            "duration": None if config.duration is None else float(config.duration),
            "workers": int(config.workers),
            "evaluation_wall_time_s": float(np.nansum([r["wall_time_s"] for r in records])),
        }
    )
    _write_json(out / RESULT_NAME, summary)
    if plots:
        from rwalk_drake.plotting import tuning as plots_tuning

        plots_tuning.plot_convergence(
            costs,
            [bool(r["fell"]) for r in records],
            out / CONVERGENCE_NAME,
            title=f"scenario '{config.scenario}'",
        )
        plots_tuning.plot_surrogate(
            surrogate_mean(config, records, optimizer),
            names=config.names,
            bounds=[(d.low, d.high) for d in config.dimensions],
            points=np.array([[float(r[name]) for name in config.names] for r in records]),
            costs=np.array(costs),
            best=np.array([best_weights[name] for name in config.names]),
            path=out / SURROGATE_NAME,
        )
    if replay is not None:
        replay({"alpha": float(config.alpha), **best_weights}, out / REPLAY_NAME)
    return TuningResult(
        best_weights=best_weights,
        best_cost=costs[best_index],
        best_call=int(best["call"]),
        calls=len(records),
        calls_to_settle=settle,
        history=records,
        out_dir=out,
    )
