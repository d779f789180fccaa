"""The tuning loop: ask a batch, evaluate it through an executor, journal it, tell.

The first evaluation is at the upper bounds (1000, 1000, ...) as in the paper,
then batches of ``workers`` points (``Optimizer.ask(n_points=workers)``,
constant liar) are evaluated at once through a ``concurrent.futures``-style
executor (:mod:`rwalk_drake.tuning.executors`).

Every weight setting (a *call*) is scored on K disturbances
(``TuningConfig.disturbances``): K = 1 is the scenario's nominal disturbance
(the paper's setting); K >= 2 are K disturbances drawn from the scenario's
ranges with the seeds :func:`~rwalk_drake.tuning.seeds.tuning_seeds`, the same
K for every call (common random numbers: the differences between calls come
from the weights), and J is their mean. By default the K draws form a Latin
hypercube over the ranges (``disturbance_draws``, :class:`Disturbance`), so
they cover each range's ends. The K rollouts of every call of a
batch are submitted at once, so they share the worker pool.

The evaluator is any picklable callable ``evaluator(request) -> dict`` taking
an :class:`~rwalk_drake.experiment.evaluation.EvaluationRequest` and
returning at least ``cost`` (float) and ``fell`` (bool), and optionally
``fall_reason`` and ``wall_time_s`` plus other keys, which are recorded too.
The default is ``rwalk_drake.experiment.evaluation.evaluate`` (the full-body
walking simulation).

Each line of ``evaluations.jsonl`` holds ``call`` (1-based, in the optimiser's
order), ``batch``, ``batch_size``, one key per searched weight (``beta``,
``gamma``, ...), ``alpha``, ``cost`` (J, the mean over the disturbances),
``fell`` (any disturbance fell), ``falls`` (how many), ``fall_reason``,
``wall_time_s`` (summed over the disturbances) and, with one disturbance, the
evaluator's other keys; with K, ``disturbances`` holds one entry per
disturbance (``seed``, ``cost``, ``fell``, ``fall_reason``, ``wall_time_s``
and the evaluator's other keys). A call is written once all its K rollouts
have finished.

With ``TuningConfig.confirm_candidates`` N >= 1, the last call is followed by
:func:`~rwalk_drake.tuning.confirmation.confirm`: the N walking calls of
lowest surrogate mean and the walking call of lowest J are re-scored on
``confirm_trials`` fresh randomised disturbances in the same executor, and
the one with the fewest falls, then the lowest mean J, becomes the
recommendation of ``result.json`` (DIR/confirmation.json holds the scores).

Resuming (``resume=True``) replays the optimiser: for every logged batch it
asks for the same number of points again (the random state advances exactly
as in the first run) and tells it the logged results, evaluating only the
calls that are missing from the log (in flight when the run stopped, or on a
truncated last line; a call interrupted after some of its K rollouts is
evaluated again whole). So an interrupted and resumed run has the same history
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
from typing import NamedTuple

import numpy as np

from rwalk_drake.experiment.evaluation import (
    EvaluationRequest,
    Evaluator,
    experiment_fingerprint,
    experiment_yaml,
)
from rwalk_drake.experiment.latin_hypercube import Stratum
from rwalk_drake.experiment.scenarios import ExperimentConfig, load_experiment
from rwalk_drake.tuning.config import TuningConfig
from rwalk_drake.tuning.confirmation import Confirmation, confirm
from rwalk_drake.tuning.dispatch import (
    cost_and_fall,
    default_evaluator,
    evaluator_name,
    run_evaluation,
)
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
from rwalk_drake.tuning.optimizer import WeightOptimizer
from rwalk_drake.tuning.report import Replay, TuningResult, finish
from rwalk_drake.tuning.seeds import design_seed, tuning_seeds


class Disturbance(NamedTuple):
    """One of a run's K disturbances: the seed of its draw, and how it is drawn."""

    seed: int
    randomised: bool
    stratum: Stratum | None = None


def disturbance_plan(config: TuningConfig) -> list[Disturbance]:
    """The run's K disturbances, the same for every call.

    One disturbance: the run's seed and the nominal disturbance. K >= 2: the
    K seeds of :func:`~rwalk_drake.tuning.seeds.tuning_seeds`, randomised;
    with ``disturbance_draws`` "stratified", "ends" or "corner" draw k is
    stratum k of a Latin hypercube whose permutations come from
    :func:`~rwalk_drake.tuning.seeds.design_seed` ("ends": its values on the
    lattice that includes both ends of every range, except a whole-turn
    direction range, spaced evenly around the circle; "corner": the same, with
    draw 0 at every range's worst end).
    """
    if config.disturbances == 1:
        return [Disturbance(int(config.seed), False)]
    seeds = tuning_seeds(config.seed, config.disturbances)
    if config.disturbance_draws == "independent":
        return [Disturbance(s, True) for s in seeds]
    design = design_seed(config.seed)
    corner = config.disturbance_draws == "corner"
    ends = corner or config.disturbance_draws == "ends"
    return [
        Disturbance(s, True, Stratum(k, len(seeds), design, include_ends=ends, worst_corner=corner))
        for k, s in enumerate(seeds)
    ]


def _same_point(a: Sequence[float], b: Sequence[float]) -> bool:
    return bool(np.allclose(a, b, rtol=1e-12, atol=1e-9))


def _format_time(seconds: float) -> str:
    seconds = round(seconds)
    hours, rest = divmod(seconds, 3600)
    minutes, secs = divmod(rest, 60)
    return f"{hours}:{minutes:02d}:{secs:02d}" if hours else f"{minutes}:{secs:02d}"


def _outcome(out: object, seed: int, weights: dict[str, float]) -> dict:
    """One disturbance's result, checked: ``cost``, ``fell``, ``fall_reason``, ... ."""
    try:
        cost, fell = cost_and_fall(out, TuningError)
    except TuningError as err:
        raise TuningError(f"{err} at {weights}") from None
    entry = {"seed": int(seed), **out}  # type: ignore[dict-item]
    entry.update(cost=cost, fell=fell, fall_reason=str(entry.get("fall_reason", "")))
    entry["wall_time_s"] = float(entry.get("wall_time_s", math.nan))
    return entry


def _record(
    config: TuningConfig,
    call: int,
    batch: int,
    size: int,
    point: Sequence[float],
    outcomes: list[dict],
) -> dict:
    """The journal line of one call from its K disturbances' outcomes (in disturbance order)."""
    record: dict = {"call": call, "batch": batch, "batch_size": size}
    record.update({name: float(v) for name, v in zip(config.names, point, strict=True)})
    falls = sum(1 for o in outcomes if o["fell"])
    reasons = list(dict.fromkeys(o["fall_reason"] for o in outcomes if o["fall_reason"]))
    record.update(
        {
            "alpha": float(config.alpha),
            "cost": float(np.mean([o["cost"] for o in outcomes])),
            "fell": falls > 0,
            "falls": falls,
            "fall_reason": "; ".join(reasons),
            "wall_time_s": float(sum(o["wall_time_s"] for o in outcomes)),
        }
    )
    if config.disturbances == 1:
        for key, value in outcomes[0].items():
            if key not in record and key != "seed":
                record[key] = value
    else:
        record["disturbances"] = outcomes
    return record


def tune(
    config: TuningConfig,
    out_dir: str | os.PathLike,
    evaluator: Evaluator | None = None,
    *,
    experiment: ExperimentConfig | None = None,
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
        evaluator: a picklable ``f(request) -> dict`` (see the module's
            docstring); the request's ``weights`` hold ``alpha`` and the
            searched weights. Default: ``rwalk_drake.experiment.evaluation.evaluate``.
        experiment: the loaded experiment configuration sent with every request
            (default: the defaults of :class:`ExperimentConfig`); its
            fingerprint is part of the run's.
        resume: continue the run logged in DIR/evaluations.jsonl.
        executor: where to evaluate the calls and the confirmation's trials
            (not shut down here); default: built from ``config.executor``,
            ``config.workers``, ``config.scheduler``.
        replay: ``replay(weights, path)`` called at the end for the lowest J seen
            (DIR/best_replay.html) and, when it is another call, the
            recommendation (DIR/recommended_replay.html; else a copy).
        progress: receives one line per finished call, and per trial of the
            confirmation (None: silent).
        plots: write convergence.png and surrogate.png.

    Returns:
        The best weights, the history and the convergence figures.

    Raises:
        ConfigError: bad settings, or DIR holds another run (or this one without resume).
        TuningError: an unreadable log, or an evaluator that raised or returned
            a bad result (the calls finished before it are in the log).
        RobustnessError: a confirmation trial failed; result.json is then
            written without the confirmation, and a rerun with ``resume``
            confirms again, reusing the candidates that had finished.
    """
    config.validate()
    if evaluator is None:
        evaluator = default_evaluator()
    if experiment is None:
        experiment = load_experiment(None)
    scenario = experiment.scenario(config.scenario)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    fingerprint = run_fingerprint(
        config,
        evaluator_name(evaluator),
        experiment_fingerprint(experiment),
        periodic_draws=scenario.has_periodic_draws(),
    )
    prepare_folder(out, fingerprint, config, resume, experiment_yaml(experiment))
    log_path = out / LOG_NAME
    logged = {int(r["call"]): r for r in read_log(log_path, config.names)} if resume else {}
    say = progress if progress is not None else (lambda line: None)
    if resume:
        say(f"resuming: {len(logged)} evaluations in {log_path}, target {config.calls} calls")

    disturbances = disturbance_plan(config)
    optimizer = WeightOptimizer(config)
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
            proposed = optimizer.ask(batch, size)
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
            weights_of = {
                n: {"alpha": float(config.alpha), **dict(zip(config.names, points[n], strict=True))}
                for n in pending
            }
            futures = {
                executor.submit(
                    run_evaluation,
                    evaluator,
                    EvaluationRequest(
                        weights=weights_of[n],
                        scenario=config.scenario,
                        duration=None if config.duration is None else float(config.duration),
                        seed=disturbance.seed,
                        randomised=disturbance.randomised,
                        experiment=experiment,
                        stratum=disturbance.stratum,
                    ),
                ): (n, k)
                for n in pending
                for k, disturbance in enumerate(disturbances)
            }
            outcomes: dict[int, dict[int, dict]] = {n: {} for n in pending}
            failure: TuningError | None = None
            for future in as_completed(futures):
                number, k = futures[future]
                searched = dict(zip(config.names, points[number], strict=True))
                try:
                    outcome = _outcome(future.result(), disturbances[k].seed, searched)
                except TuningError as err:
                    failure = failure or err
                    continue
                except Exception as err:
                    failure = failure or TuningError(
                        f"the evaluator failed at call {number} {searched}: "
                        f"{type(err).__name__}: {err}"
                    )
                    continue
                outcomes[number][k] = outcome
                if len(outcomes[number]) < len(disturbances):
                    continue
                record = _record(
                    config,
                    number,
                    batch,
                    size,
                    points[number],
                    [outcomes[number][i] for i in range(len(disturbances))],
                )
                append_record(log_path, record)
                history[number] = record
                evaluated += 1
                best_so_far = min(best_so_far, record["cost"])
                done = len(history) + sum(1 for c in logged if c not in history)
                elapsed = time.perf_counter() - start
                left = elapsed / evaluated * max(config.calls - done, 0)
                shown = "  ".join(f"{k}={v:8.2f}" for k, v in searched.items())
                fell = ""
                if record["fell"]:
                    fell = (
                        " (fell)"
                        if len(disturbances) == 1
                        else f" ({record['falls']}/{len(disturbances)} fell)"
                    )
                say(
                    f"[{done:>{len(str(config.calls))}}/{config.calls}] call {number}  {shown}  "
                    f"J={record['cost']:.4g}{fell}  best={best_so_far:.4g}  "
                    f"elapsed {_format_time(elapsed)}  left ~{_format_time(left)}"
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
    records = [history[n] for n in sorted(history)]
    try:
        confirmation = _confirm(config, records, out, evaluator, experiment, executor, progress)
    except BaseException as err:
        if own_executor:
            stop_executor(executor)
        if isinstance(err, Exception):  # not on Ctrl-C: the calls are logged either way
            say("the confirmation failed; writing the tuning's result without it")
            finish(config, out, records, None, plots)
        raise
    if own_executor:
        executor.shutdown(wait=True)

    result = finish(config, out, records, replay, plots, confirmation)
    say(
        f"best J={result.best_cost:.4g} at call {result.best_call}: "
        + ", ".join(f"{k}={v:.2f}" for k, v in result.best_weights.items())
        + f"; settled after {result.calls_to_settle} calls; wrote {out / RESULT_NAME}"
    )
    chosen = result.recommended
    how = (
        f"lowest surrogate mean J={chosen.surrogate_cost:.4g}"
        if confirmation is None
        else f"confirmed on {config.confirm_trials} fresh disturbances"
    )
    say(
        f"recommended ({how}, measured "
        f"J={chosen.cost:.4g}{', fell: every call fell' if chosen.fell else ''}) "
        f"at call {chosen.call}: " + ", ".join(f"{k}={v:.2f}" for k, v in chosen.weights.items())
    )
    return result


def _confirm(
    config: TuningConfig,
    records: list[dict],
    out: Path,
    evaluator: Evaluator,
    experiment: ExperimentConfig,
    executor: cf.Executor,
    progress: Callable[[str], None] | None,
) -> Confirmation | None:
    """The confirmation of ``config.confirm_candidates`` candidates, or None without one.

    A scenario that randomises nothing is not confirmed: its trials would all
    be the same rollout, which the tuning has already measured.
    """
    if not config.confirm_candidates:
        return None
    if not experiment.scenario(config.scenario).disturbs():
        if progress is not None:
            progress(
                f"no confirmation: scenario '{config.scenario}' pushes nothing and keeps the "
                "friction, so every trial would repeat the tuning's rollout"
            )
        return None
    if progress is not None:
        count = int(config.confirm_candidates)
        progress(
            f"confirmation: up to {count} walking call{'s' if count > 1 else ''} of lowest "
            f"surrogate mean and the lowest J seen, on {config.confirm_trials} fresh "
            "disturbances (candidates already confirmed in this folder are reused)"
        )
    return confirm(
        config,
        records,
        out,
        candidates=int(config.confirm_candidates),
        trials=int(config.confirm_trials),
        evaluator=evaluator,
        experiment=experiment,
        workers=int(config.workers),
        executor=executor,
        progress=progress,
    )
