"""The tuning loop: ask a batch, evaluate it through an executor, journal, tell.

The first evaluation is at the upper bounds (1000, 1000, ...) as in the paper,
then batches of ``workers`` points (``Optimizer.ask(n_points=workers)``,
constant liar) are evaluated at once through a ``concurrent.futures``-style
executor (:mod:`rwalk_drake.tuning.executors`).

The objective is any picklable callable ``objective(weights, scenario,
duration, seed, config_file) -> dict`` returning at least ``cost`` (float) and
``fell`` (bool), and optionally ``fall_reason`` and ``wall_time_s`` plus other
keys, which are recorded too. The default is
``rwalk_drake.experiment.evaluation.evaluate`` (the full-body walking simulation).

Each line of ``evaluations.jsonl`` holds ``call`` (1-based, in the optimiser's
order), ``batch``, ``batch_size``, one key per searched weight (``beta``,
``gamma``, ...), ``alpha``, ``cost``, ``fell``, ``fall_reason``,
``wall_time_s`` and the objective's other keys.

Resuming (``resume=True``) replays the optimiser: for every logged batch it
asks for the same number of points again (the random state advances exactly
as in the first run) and tells it the logged results, evaluating only the
points that are missing from the log (in flight when the run stopped, or on a
truncated last line). So an interrupted and resumed run has the same history
as one that was never interrupted. Same seed and same ``workers``: the same
history (results are told in submission order, never completion order).
"""

import concurrent.futures as cf
import math
import os
import time
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from rwalk_drake.tuning.config import TuningConfig
from rwalk_drake.tuning.errors import TuningError, TuningWarning
from rwalk_drake.tuning.executors import as_completed, make_executor, stop_executor
from rwalk_drake.tuning.journal import (
    LOG_NAME,
    RESULT_NAME,
    append_record,
    prepare_folder,
    read_log,
    run_fingerprint,
)
from rwalk_drake.tuning.optimizer import make_optimizer, propose
from rwalk_drake.tuning.report import Replay, TuningResult, finish

Objective = Callable[[dict[str, float], str, float | None, int, str | None], dict]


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
    prepare_folder(out, fingerprint, config, resume)
    log_path = out / LOG_NAME
    logged = {int(r["call"]): r for r in read_log(log_path, config.names)} if resume else {}
    say = progress if progress is not None else (lambda line: None)
    if resume:
        say(f"resuming: {len(logged)} evaluations in {log_path}, target {config.calls} calls")

    optimizer = make_optimizer(config)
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
            proposed = propose(optimizer, config, batch, size)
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
    result = finish(config, out, records, optimizer, replay, plots)
    say(
        f"best J={result.best_cost:.4g} at call {result.best_call}: "
        + ", ".join(f"{k}={v:.2f}" for k, v in result.best_weights.items())
        + f"; settled after {result.calls_to_settle} calls; wrote {out / RESULT_NAME}"
    )
    return result
