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
from the weights), and the call's J is their mean (``aggregate`` "mean", the
default) or their CVaR (``aggregate`` "cvar": the mean of the
ceil(``cvar_fraction`` K) largest; :mod:`~rwalk_drake.tuning.aggregates`).
By default the K draws form a Latin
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
``gamma``, ...), ``alpha``, ``cost`` (the call's J: the mean over the
disturbances, or their CVaR with ``aggregate`` "cvar", which adds
``cost_mean``, the mean), ``fell`` (any disturbance fell), ``falls`` (how many), ``fall_reason``,
``wall_time_s`` (summed over the disturbances) and, with one disturbance, the
evaluator's other keys; with K, ``disturbances`` holds one entry per
disturbance (``seed``, ``cost``, ``fell``, ``fall_reason``, ``wall_time_s``
and the evaluator's other keys), so either aggregate can be recomputed from
a line (:func:`~rwalk_drake.tuning.aggregates.record_score`). A call is
written once all its K rollouts have finished.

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

:func:`tune` is short: it sets the run up and hands it to a loop whose steps
are named (as Optuna's ``Study.optimize`` hands its study to ``_optimize``):
``_resume`` (check the folder, read the log), then per batch ``_ask``,
``_submit``, ``_collect`` (which journals every call as it finishes, ``_journal``)
and ``_tell``; the rollouts run through one
:class:`~rwalk_drake.tuning.service.EvaluationService`, which the
confirmation shares.
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses as dc
import math
import os
import time
import warnings
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

import numpy as np

from rwalk_drake.experiment.evaluation import (
    EvaluationRequest,
    Evaluator,
    experiment_fingerprint,
    experiment_yaml,
)
from rwalk_drake.experiment.scenarios import ExperimentConfig, load_experiment
from rwalk_drake.tuning.config import TuningConfig
from rwalk_drake.tuning.confirmation import Confirmation, confirm_with
from rwalk_drake.tuning.dispatch import default_evaluator, evaluator_name
from rwalk_drake.tuning.disturbances import Disturbance, disturbance_plan
from rwalk_drake.tuning.errors import TuningError, TuningWarning
from rwalk_drake.tuning.journal import (
    LOG_NAME,
    RESULT_NAME,
    append_record,
    call_record,
    check_folder,
    outcome,
    read_log,
    run_fingerprint,
    run_folder,
    write_run,
)
from rwalk_drake.tuning.optimizer import WeightOptimizer
from rwalk_drake.tuning.report import Replay, TuningResult, finish
from rwalk_drake.tuning.service import (
    EvaluationService,
    Finished,
    RequestTemplate,
    WeightSetting,
)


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
        out_dir: the output folder DIR (created if needed; removed again, with
            the run.json written, if the run fails before its first evaluation).
        evaluator: a picklable ``f(request) -> dict`` (see the module's
            docstring); the request's ``weights`` hold ``alpha`` and the
            searched weights. Default: ``rwalk_drake.experiment.evaluation.evaluate``.
        experiment: the loaded experiment configuration sent with every request
            (default: the defaults of :class:`ExperimentConfig`); the
            fingerprint of its walk and the run's scenario
            (:meth:`ExperimentConfig.of_scenario`) is part of the run's, so
            other scenarios may be added or changed and the run still resumes.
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
        ConfigError: bad settings, or DIR holds another run (or this one
            without resume, or a run.json whose settings were edited).
        TuningError: an unreadable log, or an evaluator that raised or returned
            a bad result (the calls finished before it are in the log).
        RobustnessError: a confirmation trial failed; result.json is then
            written without the confirmation, and a rerun with ``resume``
            confirms again, reusing the candidates that had finished.
    """
    config.validate()
    _warn_single_rollout_cvar(config)
    evaluator = default_evaluator() if evaluator is None else evaluator
    experiment = load_experiment(None) if experiment is None else experiment
    with run_folder(Path(out_dir)) as out:
        run = _resume(config, out, evaluator, experiment, resume, progress)
        with EvaluationService.for_tuning(config, evaluator, executor) as service:
            write_run(out, run.fingerprint, config, experiment_yaml(run.template.experiment))
            records = _optimize(run, service)
            confirmation = _confirm_or_finish(run, records, service, plots)
    result = finish(config, out, records, replay, plots, confirmation)
    _say_result(run, result)
    return result


def _warn_single_rollout_cvar(config: TuningConfig) -> None:
    """TuningWarning: the CVaR of one rollout is that rollout, the mean's score."""
    if config.aggregate == "cvar" and config.disturbances == 1:
        warnings.warn(
            "aggregate 'cvar' with one disturbance scores every call by its one rollout, "
            "as the mean does: give K >= 2 disturbances (--disturbances) for a tail",
            TuningWarning,
            stacklevel=3,
        )


@dc.dataclass
class _Run:
    """The state of one tuning run while its loop goes on.

    Args:
        config: the run's settings.
        out: its folder DIR.
        fingerprint: the settings that decide its history (run.json).
        template: what every request of the run shares.
        disturbances: the K disturbances of every call.
        logged: the records of an earlier session, by call (resume).
        optimizer: the surrogate, replayed over the logged batches.
        say: where the progress lines go.
        history: the records of this run so far, by call.
        evaluated: calls evaluated in this session.
        best: the lowest J seen so far.
        start: when this session began (``time.perf_counter``, s).
        warned: the resume's mismatch warning was given.
        repeats_said: the line on repeated points was said.
    """

    config: TuningConfig
    out: Path
    fingerprint: dict
    template: RequestTemplate
    disturbances: list[Disturbance]
    logged: dict[int, dict]
    optimizer: WeightOptimizer
    say: Callable[[str], None]
    history: dict[int, dict] = dc.field(default_factory=dict)
    evaluated: int = 0
    best: float = math.inf
    start: float = dc.field(default_factory=time.perf_counter)
    warned: bool = False
    repeats_said: bool = False


@dc.dataclass
class _Batch:
    """One batch of calls: their numbers, points, and the calls to evaluate."""

    number: int
    calls: list[int]
    points: dict[int, list[float]]
    pending: list[int]

    @property
    def size(self) -> int:
        return len(self.calls)


def _silent(line: str) -> None:
    del line


def _resume(
    config: TuningConfig,
    out: Path,
    evaluator: Evaluator,
    experiment: ExperimentConfig,
    resume: bool,
    progress: Callable[[str], None] | None,
) -> _Run:
    """The run's state: the folder checked against this run, the log of a resumed one read."""
    scenario = experiment.scenario(config.scenario)
    fingerprint = run_fingerprint(
        config,
        evaluator_name(evaluator),
        # What the walks depend on: the walk and this scenario (not the others).
        experiment_fingerprint(experiment.of_scenario(config.scenario)),
        periodic_draws=scenario.has_periodic_draws(),
    )
    check_folder(out, fingerprint, config, resume)
    log_path = out / LOG_NAME
    logged = {int(r["call"]): r for r in read_log(log_path, config.names)} if resume else {}
    say = progress if progress is not None else _silent
    if resume:
        say(f"resuming: {len(logged)} evaluations in {log_path}, target {config.calls} calls")
    return _Run(
        config=config,
        out=out,
        fingerprint=fingerprint,
        template=RequestTemplate.of_tuning(config, experiment),
        disturbances=disturbance_plan(config),
        logged=logged,
        optimizer=WeightOptimizer(config),
        say=say,
        best=min((r["cost"] for r in logged.values()), default=math.inf),
    )


def _optimize(run: _Run, service: EvaluationService) -> list[dict]:
    """The loop: ask a batch, submit its calls, collect and journal them, tell; the records."""
    call = batch = 0
    while call < run.config.calls or any(c > call for c in run.logged):
        asked = _ask(run, batch, call)
        requests, owners = _submit(run, asked)
        _collect(run, asked, service.run(requests), owners)
        _tell(run, asked)
        call += asked.size
        batch += 1
    return [run.history[n] for n in sorted(run.history)]


def _ask(run: _Run, batch: int, call: int) -> _Batch:
    """The batch's points: the optimiser's, or the logged ones for the calls in the log."""
    config = run.config
    in_log = [r for r in run.logged.values() if r["batch"] == batch]
    size = int(in_log[0]["batch_size"]) if in_log else min(config.workers, config.calls - call)
    proposed = run.optimizer.ask(batch, size)
    _say_repeats(run, batch)
    asked = _Batch(batch, list(range(call + 1, call + size + 1)), {}, [])
    for number, point in zip(asked.calls, proposed, strict=True):
        record = run.logged.get(number)
        if record is None:
            asked.points[number] = point
            asked.pending.append(number)
            continue
        asked.points[number] = WeightSetting.of_record(config, record).point
        run.history[number] = record
        if not run.warned and not _same_point(asked.points[number], point):
            warnings.warn(
                f"resume: call {number} in the log is not the point the optimiser "
                "proposes now (another scikit-optimize version or BLAS?); continuing "
                "from the logged points, the history will differ from an "
                "uninterrupted run.",
                TuningWarning,
                stacklevel=4,
            )
            run.warned = True
    return asked


def _same_point(a: Sequence[float], b: Sequence[float]) -> bool:
    return bool(np.allclose(a, b, rtol=1e-12, atol=1e-9))


def _say_repeats(run: _Run, batch: int) -> None:
    """Says once that the optimiser has begun to propose evaluated points again."""
    if run.optimizer.repeats and not run.repeats_said:
        run.say(
            f"the search has converged: from batch {batch} on, the optimiser proposes points "
            "it has already evaluated, and scikit-optimize evaluates a random point instead "
            "(said once)"
        )
        run.repeats_said = True


def _submit(run: _Run, asked: _Batch) -> tuple[list[EvaluationRequest], list[tuple[int, int]]]:
    """The K requests of every call to evaluate, and whose (call, disturbance) each is."""
    requests: list[EvaluationRequest] = []
    owners: list[tuple[int, int]] = []
    for number in asked.pending:
        setting = WeightSetting.of_point(run.config, asked.points[number])
        for k, disturbance in enumerate(run.disturbances):
            requests.append(run.template.request(setting, disturbance))
            owners.append((number, k))
    return requests, owners


def _collect(
    run: _Run, asked: _Batch, finished: Iterable[Finished], owners: list[tuple[int, int]]
) -> None:
    """Journals every call as soon as its K rollouts are in; raises the first failure
    once the batch's other calls are in (so the log keeps every finished call)."""
    outcomes: dict[int, dict[int, dict]] = {n: {} for n in asked.pending}
    failure: TuningError | None = None
    for done in finished:
        number, k = owners[done.index]
        searched = WeightSetting.of_point(run.config, asked.points[number]).searched
        try:
            outcomes[number][k] = _entry(run, done, number, k, searched)
        except TuningError as err:
            failure = failure or err
            continue
        if len(outcomes[number]) == len(run.disturbances):
            ordered = [outcomes[number][i] for i in range(len(run.disturbances))]
            _journal(
                run, call_record(run.config, number, asked.number, asked.size, searched, ordered)
            )
    if failure is not None:
        raise failure


def _entry(run: _Run, done: Finished, number: int, k: int, searched: dict[str, float]) -> dict:
    """The checked outcome of call ``number``'s rollout under disturbance ``k``;
    TuningError naming the call and its weights if the evaluator failed."""
    if isinstance(done.error, TuningError):
        raise done.error
    if done.error is not None:
        raise TuningError(
            f"the evaluator failed at call {number} {searched}: "
            f"{type(done.error).__name__}: {done.error}"
        )
    try:
        return outcome(done.result, run.disturbances[k].seed)
    except TuningError as err:
        raise TuningError(f"{err} at {searched}") from None


def _journal(run: _Run, record: dict) -> None:
    """Appends a finished call to the log and says its progress line."""
    append_record(run.out / LOG_NAME, record)
    number = int(record["call"])
    run.history[number] = record
    run.evaluated += 1
    run.best = min(run.best, record["cost"])
    calls = run.config.calls
    done = len(run.history) + sum(1 for c in run.logged if c not in run.history)
    elapsed = time.perf_counter() - run.start
    left = elapsed / run.evaluated * max(calls - done, 0)
    searched = WeightSetting.of_record(run.config, record).searched
    shown = "  ".join(f"{k}={v:8.2f}" for k, v in searched.items())
    fell = ""
    if record["fell"]:
        k = len(run.disturbances)
        fell = " (fell)" if k == 1 else f" ({record['falls']}/{k} fell)"
    score = f"J={record['cost']:.4g}"
    if run.config.aggregate == "cvar":
        score = f"CVaR J={record['cost']:.4g} (mean {record['cost_mean']:.4g})"
    run.say(
        f"[{done:>{len(str(calls))}}/{calls}] call {number}  {shown}  "
        f"{score}{fell}  best={run.best:.4g}  "
        f"elapsed {_format_time(elapsed)}  left ~{_format_time(left)}"
    )


def _format_time(seconds: float) -> str:
    seconds = round(seconds)
    hours, rest = divmod(seconds, 3600)
    minutes, secs = divmod(rest, 60)
    return f"{hours}:{minutes:02d}:{secs:02d}" if hours else f"{minutes}:{secs:02d}"


def _tell(run: _Run, asked: _Batch) -> None:
    """Tells the optimiser the batch's costs (each call's score by the run's aggregate),
    in submission order."""
    run.optimizer.tell(
        [asked.points[n] for n in asked.calls],
        [float(run.history[n]["cost"]) for n in asked.calls],
    )


def _confirm_or_finish(
    run: _Run, records: list[dict], service: EvaluationService, plots: bool
) -> Confirmation | None:
    """The confirmation (None without one); if it fails, result.json without it, then the error."""
    try:
        return _confirm(run, records, service)
    except Exception:  # not on Ctrl-C: the calls are logged either way
        run.say("the confirmation failed; writing the tuning's result without it")
        finish(run.config, run.out, records, None, plots)
        raise


def _confirm(run: _Run, records: list[dict], service: EvaluationService) -> Confirmation | None:
    """The confirmation of ``config.confirm_candidates`` candidates, or None without one.

    A scenario that randomises nothing is not confirmed: its trials would all
    be the same rollout, which the tuning has already measured.
    """
    config = run.config
    if not config.confirm_candidates:
        return None
    if not run.template.experiment.scenario(config.scenario).disturbs():
        run.say(
            f"no confirmation: scenario '{config.scenario}' pushes nothing and keeps the "
            "friction, so every trial would repeat the tuning's rollout"
        )
        return None
    count = int(config.confirm_candidates)
    run.say(
        f"confirmation: up to {count} walking call{'s' if count > 1 else ''} of lowest "
        f"surrogate mean and the lowest J seen, on {config.confirm_trials} fresh "
        "disturbances (candidates already confirmed in this folder are reused)"
    )
    return confirm_with(
        service,
        config,
        records,
        run.out,
        run.template,
        candidates=count,
        trials=int(config.confirm_trials),
        progress=run.say,
    )


def _say_result(run: _Run, result: TuningResult) -> None:
    """The two closing lines: the lowest J seen, and the recommendation."""
    run.say(
        f"best J={result.best_cost:.4g} at call {result.best_call}: "
        + ", ".join(f"{k}={v:.2f}" for k, v in result.best_weights.items())
        + f"; settled after {result.calls_to_settle} calls; wrote {run.out / RESULT_NAME}"
    )
    chosen = result.recommended
    how = (
        f"lowest surrogate mean J={chosen.surrogate_cost:.4g}"
        if result.confirmation is None
        else f"confirmed on {run.config.confirm_trials} fresh disturbances"
    )
    run.say(
        f"recommended ({how}, measured "
        f"J={chosen.cost:.4g}{', fell: every call fell' if chosen.fell else ''}) "
        f"at call {chosen.call}: " + ", ".join(f"{k}={v:.2f}" for k, v in chosen.weights.items())
    )
