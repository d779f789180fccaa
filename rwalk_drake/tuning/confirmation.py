"""Confirming a tuning's choice: its few best walking calls re-scored on fresh disturbances.

A call's J under K disturbances is a mean over the K draws the whole run
shares, so with a few tens of calls on a few draws the choice among the good
calls is partly left to chance: a call can owe its low J to draws it happened
to survive. Fresh disturbances, which no call of the tuning met, tell the
robust candidates from the lucky ones.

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

A run scored by the CVaR (``aggregate`` "cvar",
:mod:`~rwalk_drake.tuning.aggregates`) keeps this rule. Its candidates are
already its own: the surrogate models the run's score, so they are the
walking calls of lowest surrogate CVaR and the walking call of lowest CVaR.
Among them the fresh trials rank by falls first, and a fall is the rare bad
outcome the CVaR is chosen for, counted directly on draws the tuning never
met; the tie among equal falls is broken by the mean J, because with the
default 8 trials the CVaR of the worst quarter would rest on 2 rollouts, no
steadier than the tuning's score the confirmation is there to check. For
reading, each candidate's score of such a run adds ``cost_cvar``, the CVaR of
its trials at the run's fraction.
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses as dc
import json
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from rwalk_drake.common.checks import integer_at_least
from rwalk_drake.common.errors import ConfigError
from rwalk_drake.common.json_safe import write_json
from rwalk_drake.experiment.evaluation import Evaluator, experiment_fingerprint
from rwalk_drake.experiment.scenarios import ExperimentConfig, load_experiment
from rwalk_drake.tuning.aggregates import cvar
from rwalk_drake.tuning.config import TuningConfig
from rwalk_drake.tuning.dispatch import default_evaluator
from rwalk_drake.tuning.optimizer import surrogate_mean
from rwalk_drake.tuning.robustness import VALIDATION_NAME, RobustnessError, measure_with
from rwalk_drake.tuning.seeds import confirmation_seeds
from rwalk_drake.tuning.service import EvaluationService, RequestTemplate, WeightSetting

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
            disturbances (and ``cost_cvar``, their CVaR, in a run scored by it).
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
    integer_at_least("confirmation candidates", count, 1)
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
    integer_at_least("confirmation trials", trials, 1)
    experiment = load_experiment(None) if experiment is None else experiment
    borrowed = executor if isinstance(executor, cf.Executor) else None
    with EvaluationService(
        default_evaluator() if evaluator is None else evaluator,
        borrowed,
        kind="local" if borrowed is not None else executor,  # type: ignore[arg-type]
        workers=workers,
        scheduler=config.scheduler if scheduler is None else scheduler,
        timeout=config.scheduler_timeout,
    ) as service:
        return confirm_with(
            service,
            config,
            records,
            Path(out_dir),
            RequestTemplate.of_tuning(config, experiment),
            candidates=candidates,
            trials=trials,
            progress=progress,
        )


def confirm_with(
    service: EvaluationService,
    config: TuningConfig,
    records: Sequence[dict],
    out: Path,
    template: RequestTemplate,
    *,
    candidates: int,
    trials: int,
    progress: Callable[[str], None] | None = print,
) -> Confirmation:
    """:func:`confirm` with checked arguments, through ``service`` (the tuning's own).

    Args:
        service: where the trials run.
        config: the tuning run's settings.
        records: its evaluation records.
        out: the run's folder DIR.
        template: the scenario, duration and experiment of the run's requests.
        candidates: walking calls of lowest surrogate mean to confirm.
        trials: fresh randomised disturbances per candidate.
        progress: receives one line per finished trial and per candidate.
    """
    say = progress if progress is not None else (lambda line: None)
    seeds = confirmation_seeds(int(config.seed), trials)
    scores = []
    evaluated = 0
    for record, surrogate_cost in confirmation_candidates(config, records, candidates):
        setting = WeightSetting.of_record(config, record)
        summary, ran = _candidate(
            service, config, template, int(record["call"]), setting, out, seeds, progress
        )
        evaluated += ran
        score = {
            "call": int(record["call"]),
            "weights": setting.weights(),
            "cost": float(record["cost"]),
            "surrogate_cost": surrogate_cost,
            "falls": int(summary["falls"]),
            "trials": int(summary["trials"]),
            "cost_mean": float(summary["cost_mean"]),
            "cost_mean_ci95": summary["cost_mean_ci95"],
        }
        if config.aggregate == "cvar":
            trial_costs = [float(r["cost"]) for r in summary["records"]]
            score["cost_cvar"] = cvar(trial_costs, float(config.cvar_fraction))
        scores.append(score)
        say(
            f"call {record['call']}: {summary['falls']}/{summary['trials']} fell, "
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


def _candidate(
    service: EvaluationService,
    config: TuningConfig,
    template: RequestTemplate,
    call: int,
    setting: WeightSetting,
    out: Path,
    seeds: list[int],
    progress: Callable[[str], None] | None,
) -> tuple[dict, bool]:
    """One candidate's trials, read from DIR/confirmation/call-<n>/ if an earlier run
    left them on the same settings and seeds, else run; and whether they were run here."""
    folder = out / "confirmation" / f"call-{call}"
    expected = {
        "weights": setting.weights(),
        "scenario": template.scenario,
        "duration": template.duration,
        "seed": int(config.seed),
        "experiment_sha256": experiment_fingerprint(template.experiment),
    }
    summary = _finished(folder, expected, seeds)
    if summary is not None:
        return summary, False
    if progress is not None:
        progress(f"confirming call {call} on {len(seeds)} fresh disturbances")
    try:
        summary = measure_with(
            service,
            template,
            setting.weights(),
            seeds,
            seed=int(config.seed),
            out_dir=folder,
            progress=progress,
        )
    except RobustnessError as err:
        raise RobustnessError(
            f"confirming call {call}: {err} (the candidates confirmed before it are "
            f"kept in {out / 'confirmation'}; rerun to retry)"
        ) from None
    return summary, True
