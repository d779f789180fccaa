"""Robustness of one weight setting on randomised disturbances (``rwalk validate``).

Trial i runs the objective with the seed :func:`trial_seeds` derives from the
user's seed and i (the same for every number of trials, so a longer validation
extends a shorter one). The default objective is
``rwalk_drake.experiment.evaluation.evaluate_randomised``, which draws the scenario's
disturbance (push timing and size, friction) from that seed. Trials run in
parallel through :mod:`rwalk_drake.tuning.executors`; the summary does not depend on
where or in which order they ran.

``DIR/validation.json`` holds ``trials``, ``falls``, ``fall_rate``,
``cost_mean``, ``cost_std`` (sample standard deviation, 0 for one trial), the
weights, the scenario, the seed and one record per trial.
"""

from __future__ import annotations

import concurrent.futures as cf
import json
import math
import os
import time
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np

from rwalk_drake.common.errors import ConfigError, RwalkError
from rwalk_drake.common.json_safe import json_safe
from rwalk_drake.planning.config import MAX_WEIGHT, TUNABLE_WEIGHTS, WEIGHT_BOUND
from rwalk_drake.tuning.executors import (
    DEFAULT_SCHEDULER_TIMEOUT,
    as_completed,
    make_executor,
    stop_executor,
)
from rwalk_drake.tuning.tuner import SCENARIOS, Objective, call_objective

VALIDATION_NAME = "validation.json"


class ValidationError(RwalkError):
    """A validation trial failed (the objective raised or returned a bad result)."""


def default_validation_objective() -> Objective:
    """``rwalk_drake.experiment.evaluation.evaluate_randomised`` (imported now)."""
    try:
        from rwalk_drake.experiment.evaluation import evaluate_randomised
    except ImportError as err:
        raise ValidationError(
            "the randomised walking objective "
            "rwalk_drake.experiment.evaluation.evaluate_randomised "
            f"cannot be imported: {err}"
        ) from None
    return evaluate_randomised


def trial_seeds(seed: int, trials: int) -> list[int]:
    """Seeds of trials 0..trials-1: independent streams of ``SeedSequence([seed, i])``."""
    return [int(np.random.SeedSequence([seed, i]).generate_state(1)[0]) for i in range(trials)]


def _check(
    weights: dict[str, float],
    scenario: str,
    trials: int,
    seed: int,
    workers: int,
    duration: float | None = None,
) -> None:
    if scenario not in SCENARIOS:
        raise ConfigError(f"Scenario '{scenario}' not known. Valid names are: {list(SCENARIOS)}")
    for name, value, minimum in (("trials", trials, 1), ("seed", seed, 0), ("workers", workers, 1)):
        if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
            raise ConfigError(f"{name} must be an integer >= {minimum}; got {value!r}.")
    if not weights:
        raise ConfigError("validate needs the weights to check (e.g. beta and gamma).")
    if scenario == "none":
        warnings.warn(
            "scenario 'none' has no disturbance to randomise: every trial is the same rollout",
            stacklevel=3,
        )
    for name, value in weights.items():
        if name not in TUNABLE_WEIGHTS:
            raise ConfigError(f"unknown weight '{name}'; valid names: {list(TUNABLE_WEIGHTS)}")
        bound = MAX_WEIGHT if name == "alpha" else WEIGHT_BOUND
        if not (isinstance(value, int | float) and math.isfinite(value) and 0 <= value <= bound):
            raise ConfigError(f"weight {name} must be a number in [0, {bound:g}]; got {value!r}.")
    if duration is not None and not (math.isfinite(duration) and duration > 0):
        raise ConfigError(f"duration must be > 0 s; got {duration!r}.")


def validate(
    weights: dict[str, float],
    scenario: str,
    trials: int,
    seed: int = 0,
    objective: Objective | None = None,
    *,
    workers: int = 1,
    executor: str | cf.Executor = "local",
    scheduler: str = "",
    scheduler_timeout: float = DEFAULT_SCHEDULER_TIMEOUT,
    duration: float | None = None,
    config_file: str | None = None,
    out_dir: str | os.PathLike | None = None,
    progress: Callable[[str], None] | None = print,
) -> dict:
    """Runs ``trials`` randomised rollouts of ``weights``; returns (and writes) the summary.

    Args:
        weights: the pattern generator's weights, e.g. {"alpha": 1, "beta": 400, "gamma": 2}.
        scenario: one of SCENARIOS.
        trials: number of randomised disturbances, >= 1.
        seed: the seed the trial seeds derive from, >= 0.
        objective: a picklable ``f(weights, scenario, duration, seed, config_file) -> dict``
            with ``cost`` and ``fell``; default ``evaluate_randomised``.
        workers: trials at once (local processes), >= 1.
        executor: "local", "dask", or an Executor to use (not shut down here).
        scheduler: the Dask scheduler's address (with "dask").
        scheduler_timeout: seconds to wait for the scheduler.
        duration: simulated time of each trial, s (None: the configuration's own).
        config_file: the walking configuration YAML handed to the objective.
        out_dir: where to write validation.json (None: nowhere).
        progress: receives one line per finished trial (None: silent).

    Raises:
        ConfigError: bad arguments or an unusable executor.
        ValidationError: a trial's objective raised or returned no cost.
    """
    _check(weights, scenario, trials, seed, workers, duration)
    if objective is None:
        objective = default_validation_objective()
    seeds = trial_seeds(seed, trials)
    own = not isinstance(executor, cf.Executor)
    pool = make_executor(executor, workers, scheduler, scheduler_timeout) if own else executor
    say = progress if progress is not None else (lambda line: None)
    results: list[dict | None] = [None] * trials
    start = time.perf_counter()
    try:
        futures = {
            pool.submit(
                call_objective, objective, dict(weights), scenario, duration, s, config_file
            ): i
            for i, s in enumerate(seeds)
        }
        for done, future in enumerate(as_completed(futures), start=1):
            i = futures[future]
            try:
                out = future.result()
                cost = float(out["cost"])
                fell = bool(out["fell"])
            except Exception as err:
                raise ValidationError(
                    f"trial {i} (seed {seeds[i]}) failed: {type(err).__name__}: {err}"
                ) from None
            record = {"trial": i, "seed": seeds[i], **out, "cost": cost, "fell": fell}
            record.setdefault("fall_reason", "")
            results[i] = record
            say(
                f"[{done:>{len(str(trials))}}/{trials}] trial {i} seed {seeds[i]}  "
                f"J={cost:.4g}{' (fell: ' + str(record['fall_reason']) + ')' if fell else ''}  "
                f"elapsed {time.perf_counter() - start:.0f} s"
            )
    except BaseException:
        if own:
            stop_executor(pool)
        raise
    if own:
        pool.shutdown(wait=True)
    records = [r for r in results if r is not None]
    costs = np.array([r["cost"] for r in records])
    falls = sum(1 for r in records if r["fell"])
    summary = {
        "trials": trials,
        "falls": falls,
        "fall_rate": falls / trials,
        "cost_mean": float(costs.mean()),
        "cost_std": float(costs.std(ddof=1)) if trials > 1 else 0.0,
        "weights": {k: float(v) for k, v in weights.items()},
        "scenario": scenario,
        "seed": seed,
        "duration": duration,
        "config_file": config_file,
        "records": records,
    }
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        (out / VALIDATION_NAME).write_text(
            json.dumps(json_safe(summary), indent=2, allow_nan=False) + "\n"
        )
    return summary
