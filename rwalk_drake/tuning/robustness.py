"""Robustness of a weight setting on held-out randomised disturbances (``rwalk validate``).

Trial i draws the scenario's disturbance (push timing, size and direction,
friction) from the seed :func:`~rwalk_drake.tuning.seeds.held_out_seeds`
derives from the user's seed and i: the same for every number of trials (a
longer run extends a shorter one), and from a seed stream disjoint from the
tuning's K disturbance seeds (:mod:`rwalk_drake.tuning.seeds`). Each trial is
one :class:`~rwalk_drake.experiment.evaluation.EvaluationRequest` with
``randomised=True``, run by the same evaluator as the tuning's (default
``rwalk_drake.experiment.evaluation.evaluate``). Trials run in parallel through
:mod:`rwalk_drake.tuning.executors`; the summary does not depend on where or in
which order they ran.

``DIR/validation.json`` holds ``trials``, ``falls``, ``fall_rate``,
``fall_rate_ci95`` (Wilson), ``cost_mean``, ``cost_mean_ci95`` (percentile
bootstrap, seeded from the user's seed), ``cost_std`` (sample standard
deviation, 0 for one trial), the weights, the scenario, the seed and one
record per trial. With ``against`` (a second weight setting), both settings
meet the same disturbances and ``comparison`` holds the second one's summary
and ``paired``: the mean per-trial difference of J (these weights minus the
other ones) with its bootstrap interval, and the trials where only one of the
two fell.
"""

from __future__ import annotations

import concurrent.futures as cf
import math
import os
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import numpy as np

from rwalk_drake.common.errors import ConfigError, RwalkError
from rwalk_drake.common.json_safe import write_json
from rwalk_drake.common.weights import WEIGHTS
from rwalk_drake.experiment.evaluation import (
    EvaluationRequest,
    Evaluator,
    experiment_fingerprint,
)
from rwalk_drake.experiment.scenarios import ExperimentConfig, load_experiment
from rwalk_drake.tuning.dispatch import cost_and_fall, default_evaluator, run_evaluation
from rwalk_drake.tuning.executors import (
    DEFAULT_SCHEDULER_TIMEOUT,
    as_completed,
    make_executor,
    stop_executor,
)
from rwalk_drake.tuning.seeds import BOOTSTRAP_STREAM, held_out_seeds
from rwalk_drake.tuning.statistics import bootstrap_mean_ci95, wilson_ci95

VALIDATION_NAME = "validation.json"

#: Trials of ``rwalk validate`` unless told otherwise. Fall rates of 0.2 and 0.6
#: have Wilson intervals [0.04, 0.62] and [0.23, 0.88] at n = 5, but [0.08, 0.42]
#: and [0.39, 0.78] at n = 20.
DEFAULT_TRIALS = 20


class RobustnessError(RwalkError):
    """A robustness trial failed (the evaluator raised or returned a bad result)."""


def _check(
    weights: Mapping[str, float],
    scenario: str,
    trials: int,
    seed: int,
    workers: int,
    duration: float | None,
) -> None:
    for name, value, minimum in (("trials", trials, 1), ("seed", seed, 0), ("workers", workers, 1)):
        if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
            raise ConfigError(f"{name} must be an integer >= {minimum}; got {value!r}.")
    if not weights:
        raise ConfigError("validate needs the weights to check (e.g. beta and gamma).")
    WEIGHTS.check_all(weights)
    if duration is not None and not (math.isfinite(duration) and duration > 0):
        raise ConfigError(f"duration must be > 0 s; got {duration!r}.")


def _bootstrap_rng(seed: int, which: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(BOOTSTRAP_STREAM, which)))


def _summary(records: list[dict], seed: int, which: int) -> dict:
    costs = np.array([r["cost"] for r in records])
    falls = sum(1 for r in records if r["fell"])
    n = len(records)
    return {
        "trials": n,
        "falls": falls,
        "fall_rate": falls / n,
        "fall_rate_ci95": list(wilson_ci95(falls, n)),
        "cost_mean": float(costs.mean()),
        "cost_mean_ci95": list(bootstrap_mean_ci95(costs, _bootstrap_rng(seed, which))),
        "cost_std": float(costs.std(ddof=1)) if n > 1 else 0.0,
    }


def paired_difference(a: list[dict], b: list[dict], seed: int) -> dict:
    """The paired comparison of two settings' trials on the same disturbances, in order.

    Args:
        a, b: the trial records (``cost``, ``fell``) of the two settings, trial by trial.
        seed: the validation's seed (the bootstrap draws from its stream).

    Returns:
        ``cost_difference_mean`` (J of a minus J of b, averaged over the trials)
        with its bootstrap 95% interval ``cost_difference_ci95``, and the
        trials where only a, only b, or both fell.
    """
    difference = np.array([x["cost"] - y["cost"] for x, y in zip(a, b, strict=True)])
    pairs = [(x["fell"], y["fell"]) for x, y in zip(a, b, strict=True)]
    return {
        "cost_difference_mean": float(difference.mean()),
        "cost_difference_ci95": list(bootstrap_mean_ci95(difference, _bootstrap_rng(seed, 2))),
        "falls_only_these": sum(1 for x, y in pairs if x and not y),
        "falls_only_other": sum(1 for x, y in pairs if y and not x),
        "falls_both": sum(1 for x, y in pairs if x and y),
    }


def measure_robustness(
    weights: Mapping[str, float],
    scenario: str,
    trials: int = DEFAULT_TRIALS,
    seed: int = 0,
    evaluator: Evaluator | None = None,
    *,
    against: Mapping[str, float] | None = None,
    workers: int = 1,
    executor: str | cf.Executor = "local",
    scheduler: str = "",
    scheduler_timeout: float = DEFAULT_SCHEDULER_TIMEOUT,
    duration: float | None = None,
    experiment: ExperimentConfig | None = None,
    out_dir: str | os.PathLike | None = None,
    progress: Callable[[str], None] | None = print,
    seeds: Sequence[int] | None = None,
) -> dict:
    """Runs ``trials`` randomised rollouts of ``weights``; returns (and writes) the summary.

    Args:
        weights: the pattern generator's weights, e.g. {"alpha": 1, "beta": 400, "gamma": 2}.
        scenario: a name among the experiment configuration's scenarios.
        trials: number of held-out randomised disturbances, >= 1.
        seed: the seed the trial seeds and the bootstrap derive from, >= 0.
        evaluator: a picklable ``f(request) -> dict`` with ``cost`` and
            ``fell``; default ``rwalk_drake.experiment.evaluation.evaluate``.
        against: a second weight setting evaluated on the same disturbances
            (the comparison mode); None: only ``weights``.
        workers: trials at once (local processes), >= 1.
        executor: "local", "dask", or an Executor to use (not shut down here).
        scheduler: the Dask scheduler's address (with "dask").
        scheduler_timeout: seconds to wait for the scheduler.
        duration: simulated time of each trial, s (None: the configuration's own).
        experiment: the loaded experiment configuration sent with every trial
            (default: the defaults of :class:`ExperimentConfig`).
        out_dir: where to write validation.json (None: nowhere).
        progress: receives one line per finished trial (None: silent).
        seeds: the trials' disturbance seeds, ``trials`` of them (default: the
            held-out ones, :func:`~rwalk_drake.tuning.seeds.held_out_seeds` of
            ``seed``); a confirmation passes its own
            (:func:`~rwalk_drake.tuning.seeds.confirmation_seeds`).

    Raises:
        ConfigError: bad arguments or an unusable executor.
        RobustnessError: a trial's evaluator raised or returned no cost.
    """
    _check(weights, scenario, trials, seed, workers, duration)
    settings = [dict(weights)]
    if against is not None:
        _check(against, scenario, trials, seed, workers, duration)
        settings.append(dict(against))
    if experiment is None:
        experiment = load_experiment(None)
    case = experiment.scenario(scenario)
    if not case.disturbs():
        warnings.warn(
            f"scenario '{scenario}' has no disturbance to randomise: every trial is the "
            "same rollout",
            stacklevel=2,
        )
    if evaluator is None:
        evaluator = default_evaluator()
    if seeds is None:
        seeds = held_out_seeds(seed, trials)
    else:
        seeds = list(seeds)
        if len(seeds) != trials:
            raise ConfigError(f"seeds must hold one seed per trial ({trials}); got {len(seeds)}.")
        for s in seeds:
            if isinstance(s, bool) or not isinstance(s, (int, np.integer)) or s < 0:
                raise ConfigError(f"seeds must be integers >= 0; got {s!r}.")
        seeds = [int(s) for s in seeds]
    own = not isinstance(executor, cf.Executor)
    pool = make_executor(executor, workers, scheduler, scheduler_timeout) if own else executor
    say = progress if progress is not None else (lambda line: None)
    results: list[list[dict | None]] = [[None] * trials for _ in settings]
    start = time.perf_counter()
    total = trials * len(settings)
    futures: dict = {}
    try:
        futures = {
            pool.submit(
                run_evaluation,
                evaluator,
                EvaluationRequest(
                    weights=w,
                    scenario=scenario,
                    duration=duration,
                    seed=s,
                    randomised=True,
                    experiment=experiment,
                ),
            ): (j, i)
            for i, s in enumerate(seeds)
            for j, w in enumerate(settings)
        }
        for done, future in enumerate(as_completed(futures), start=1):
            j, i = futures[future]
            try:
                out = future.result()
                cost, fell = cost_and_fall(out, RobustnessError)
            except Exception as err:
                raise RobustnessError(
                    f"trial {i} (seed {seeds[i]}) failed: {type(err).__name__}: {err}"
                ) from None
            record = {"trial": i, "seed": seeds[i], **out, "cost": cost, "fell": fell}
            record.setdefault("fall_reason", "")
            results[j][i] = record
            label = "" if len(settings) == 1 else f" of setting {j + 1}"
            reason = f" (fell: {record['fall_reason']})" if fell else ""
            say(
                f"[{done:>{len(str(total))}}/{total}] trial {i}{label} seed {seeds[i]}  "
                f"J={cost:.4g}{reason}  elapsed {time.perf_counter() - start:.0f} s"
            )
    except BaseException:
        if own:
            stop_executor(pool)
        else:  # the caller's pool: free it of this call's trials that have not started
            for future in futures:
                future.cancel()
        raise
    if own:
        pool.shutdown(wait=True)
    records = [[r for r in rows if r is not None] for rows in results]
    summary = {
        **_summary(records[0], seed, 0),
        "weights": {k: float(v) for k, v in weights.items()},
        "scenario": scenario,
        "seed": seed,
        "duration": duration,
        "experiment_sha256": experiment_fingerprint(experiment),
        "records": records[0],
    }
    if against is not None:
        summary["comparison"] = {
            **_summary(records[1], seed, 1),
            "weights": {k: float(v) for k, v in against.items()},
            "paired": paired_difference(records[0], records[1], seed),
            "records": records[1],
        }
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        write_json(out / VALIDATION_NAME, summary)
    return summary
