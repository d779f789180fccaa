"""Confirming a tuning's choice: its few best walking calls re-scored on fresh disturbances.

A call's J under K disturbances is a mean over the K draws the whole run
shares, and 30 calls on K = 4 draws leave the choice among the good calls
partly to chance. Measured in case (d) on the periodic lattice
(``runs/reproduce_periodic``): the recommendation
(:mod:`~rwalk_drake.tuning.recommendation`), call 21 at (661.2, 69.4), fell in
2 of 20 held-out trials; the lowest J seen, call 23 at (126.4, 65.9), walked
all 20. On this module's 8 fresh draws both walked, with mean J 39.7 and 31.4
(``runs/reproduce_confirm/tuning/push_friction/confirmation.json``).

:func:`confirm` takes as candidates the ``candidates`` walking calls of lowest
surrogate mean and the walking call of lowest J (all calls if none walked),
runs each on the same ``trials`` fresh randomised disturbances
(:func:`~rwalk_drake.tuning.seeds.confirmation_seeds`: never one the tuning
met, never one that a validation with the run's own seed holds out; a stream
independent of any other seed's), and chooses the
candidate with the fewest falls, then the lowest mean J, then the earliest
call. Each candidate's trials are written to
``DIR/confirmation/call-<n>/validation.json`` when they finish, so a rerun
redoes only the candidates that had not finished on the same scenario,
duration, experiment and disturbances; ``DIR/confirmation.json`` holds the
candidates, their scores and the choice.
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses as dc
import json
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from rwalk_drake.common.errors import ConfigError
from rwalk_drake.common.json_safe import write_json
from rwalk_drake.experiment.evaluation import Evaluator, experiment_fingerprint
from rwalk_drake.experiment.scenarios import ExperimentConfig, load_experiment
from rwalk_drake.tuning.config import TuningConfig
from rwalk_drake.tuning.optimizer import surrogate_mean
from rwalk_drake.tuning.robustness import (
    VALIDATION_NAME,
    RobustnessError,
    measure_robustness,
)
from rwalk_drake.tuning.seeds import confirmation_seeds

CONFIRMATION_NAME = "confirmation.json"

#: How ``confirmation.json`` names the rule.
RULE = (
    "of the candidates (the walking calls of lowest surrogate mean, and the walking call of "
    "lowest J; all calls if every one fell), the one with the fewest falls on fresh "
    "disturbances, then the lowest mean J"
)


@dc.dataclass(frozen=True)
class Confirmation:
    """The confirmed choice and what it was chosen from.

    Args:
        call: the chosen candidate's call.
        weights: its weights, ``alpha`` and the searched ones (name -> value).
        candidates: per candidate, in the order tried: ``call``, ``weights``,
            ``cost`` (the tuning's J), ``surrogate_cost``, ``falls``,
            ``trials``, ``cost_mean`` and ``cost_mean_ci95`` on the fresh
            disturbances.
        evaluated: how many candidates this call simulated (the others were
            read from an earlier run's files).
    """

    call: int
    weights: dict[str, float]
    candidates: list[dict]
    evaluated: int = 0


def confirmation_candidates(
    config: TuningConfig,
    records: Sequence[dict],
    count: int,
    mean: Callable[[np.ndarray], np.ndarray] | None = None,
) -> list[tuple[dict, float]]:
    """The calls to confirm, each with its surrogate mean J.

    The ``count`` walking calls of lowest surrogate mean (ties: the earlier
    call), then the walking call of lowest J if it is not among them; all
    calls stand in for the walking ones if every call fell.

    Args:
        config: the run's settings.
        records: its evaluation records.
        count: candidates by surrogate mean, >= 1.
        mean: the surrogate's mean (fitted here if None).

    Raises:
        ConfigError: ``count`` < 1 or no records.
    """
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise ConfigError(f"confirmation candidates must be an integer >= 1; got {count!r}.")
    if not records:
        raise ConfigError("a confirmation needs at least one evaluation record.")
    pool = [r for r in records if not r["fell"]] or list(records)
    names = config.names
    if len(records) == 1:
        means = np.array([float(records[0]["cost"])])
    else:
        mean = surrogate_mean(config, records) if mean is None else mean
        means = np.asarray(mean(np.array([[float(r[n]) for n in names] for r in pool])))
    order = sorted(range(len(pool)), key=lambda i: (float(means[i]), int(pool[i]["call"])))
    chosen = order[:count]
    lowest = min(range(len(pool)), key=lambda i: (float(pool[i]["cost"]), int(pool[i]["call"])))
    if lowest not in chosen:
        chosen.append(lowest)
    return [(pool[i], float(means[i])) for i in chosen]


def choose(scores: Sequence[dict]) -> int:
    """Index of the score of fewest ``falls``, then lowest ``cost_mean``, then earliest ``call``."""
    if not scores:
        raise ConfigError("nothing to choose from: no confirmation scores.")
    return min(
        range(len(scores)),
        key=lambda i: (int(scores[i]["falls"]), float(scores[i]["cost_mean"]), scores[i]["call"]),
    )


def _finished(folder: Path, expected: dict, seeds: list[int]) -> dict | None:
    """The candidate's summary if ``folder`` holds its trials on exactly ``seeds``.

    ``expected`` names the fields that must match too: ``weights``,
    ``scenario``, ``duration``, ``seed`` and ``experiment_sha256``.
    """
    path = folder / VALIDATION_NAME
    if not path.is_file():
        return None
    try:
        summary = json.loads(path.read_text())
    except ValueError:
        return None  # a file cut short: the candidate is run again
    same = (
        all(summary.get(k) == v for k, v in expected.items())
        and [int(r["seed"]) for r in summary.get("records", [])] == seeds
    )
    return summary if same else None


def confirm(
    config: TuningConfig,
    records: Sequence[dict],
    out_dir: str | Path,
    *,
    candidates: int = 3,
    trials: int = 8,
    evaluator: Evaluator | None = None,
    experiment: ExperimentConfig | None = None,
    workers: int = 1,
    executor: str | cf.Executor = "local",
    scheduler: str | None = None,
    progress: Callable[[str], None] | None = print,
) -> Confirmation:
    """Re-scores the run's best candidates on fresh disturbances and chooses one.

    Args:
        config: the tuning run's settings (scenario, seed, duration, weights).
        records: its evaluation records (``evaluations.jsonl``).
        out_dir: the run's folder DIR: writes DIR/confirmation/ and
            DIR/confirmation.json.
        candidates: walking calls of lowest surrogate mean to confirm, >= 1
            (the walking call of lowest J joins them).
        trials: fresh randomised disturbances per candidate, >= 1.
        evaluator: as for :func:`~rwalk_drake.tuning.robustness.measure_robustness`.
        experiment: the run's experiment configuration.
        workers: trials at once (local processes).
        executor: "local", "dask", or an Executor to use.
        scheduler: the Dask scheduler's address (default: the run's).
        progress: receives one line per finished trial and per candidate.

    Raises:
        ConfigError: bad arguments.
        RobustnessError: a trial failed; the message names the candidate's call
            (the candidates finished before it are kept).
    """
    if isinstance(trials, bool) or not isinstance(trials, int) or trials < 1:
        raise ConfigError(f"confirmation trials must be an integer >= 1; got {trials!r}.")
    out = Path(out_dir)
    say = progress if progress is not None else (lambda line: None)
    seeds = confirmation_seeds(int(config.seed), trials)
    experiment = load_experiment(None) if experiment is None else experiment
    duration = None if config.duration is None else float(config.duration)
    scores = []
    evaluated = 0
    for record, surrogate_cost in confirmation_candidates(config, records, candidates):
        call = int(record["call"])
        weights = {"alpha": float(config.alpha), **{n: float(record[n]) for n in config.names}}
        folder = out / "confirmation" / f"call-{call}"
        expected = {
            "weights": weights,
            "scenario": config.scenario,
            "duration": duration,
            "seed": int(config.seed),
            "experiment_sha256": experiment_fingerprint(experiment),
        }
        summary = _finished(folder, expected, seeds)
        if summary is None:
            say(f"confirming call {call} on {trials} fresh disturbances")
            try:
                summary = measure_robustness(
                    weights,
                    config.scenario,
                    trials,
                    seed=int(config.seed),
                    evaluator=evaluator,
                    workers=workers,
                    executor=executor,
                    scheduler=config.scheduler if scheduler is None else scheduler,
                    scheduler_timeout=config.scheduler_timeout,
                    duration=duration,
                    experiment=experiment,
                    out_dir=folder,
                    progress=progress,
                    seeds=seeds,
                )
            except RobustnessError as err:
                raise RobustnessError(
                    f"confirming call {call}: {err} (the candidates confirmed before it are "
                    f"kept in {out / 'confirmation'}; rerun to retry)"
                ) from None
            evaluated += 1
        scores.append(
            {
                "call": call,
                "weights": weights,
                "cost": float(record["cost"]),
                "surrogate_cost": surrogate_cost,
                "falls": int(summary["falls"]),
                "trials": int(summary["trials"]),
                "cost_mean": float(summary["cost_mean"]),
                "cost_mean_ci95": summary["cost_mean_ci95"],
            }
        )
        say(
            f"call {call}: {summary['falls']}/{summary['trials']} fell, "
            f"mean J {summary['cost_mean']:.4g} on the fresh disturbances"
        )
    best = scores[choose(scores)]
    write_json(
        out / CONFIRMATION_NAME,
        {
            "rule": RULE,
            "trials": trials,
            "seeds": seeds,
            "candidates": scores,
            "chosen_call": best["call"],
            "chosen_weights": best["weights"],
        },
    )
    say(f"confirmed: call {best['call']} ({RULE})")
    return Confirmation(
        call=best["call"], weights=best["weights"], candidates=scores, evaluated=evaluated
    )
