"""Robustness of a weight setting on held-out randomised disturbances (``rwalk validate``).

Trial i draws the scenario's disturbance (push timing, size and direction,
friction) from the seed :func:`~rwalk_drake.tuning.seeds.held_out_seeds`
derives from the user's seed and i: the same for every number of trials (a
longer run extends a shorter one), and from a seed stream disjoint from the
tuning's K disturbance seeds (:mod:`rwalk_drake.tuning.seeds`). Each trial is
one :class:`~rwalk_drake.experiment.evaluation.EvaluationRequest` with
``randomised=True``, run by the same evaluator as the tuning's (default
``rwalk_drake.experiment.evaluation.evaluate``). Trials run in parallel through
an :class:`~rwalk_drake.tuning.service.EvaluationService`; the summary does not
depend on where or in which order they ran. :func:`measure_robustness` checks
its arguments and owns the service; :func:`measure_with` runs the trials of
settings checked before, through a caller's service (the confirmation's).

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
import os
import time
import warnings
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path

import numpy as np

from rwalk_drake.common.checks import integer_at_least, positive
from rwalk_drake.common.errors import ConfigError, RwalkError
from rwalk_drake.common.json_safe import write_json
from rwalk_drake.common.weights import WEIGHTS
from rwalk_drake.experiment.evaluation import Evaluator, experiment_fingerprint
from rwalk_drake.experiment.scenarios import ExperimentConfig, load_experiment
from rwalk_drake.tuning.dispatch import cost_and_fall, default_evaluator
from rwalk_drake.tuning.disturbances import Disturbance
from rwalk_drake.tuning.executors import DEFAULT_SCHEDULER_TIMEOUT
from rwalk_drake.tuning.seeds import BOOTSTRAP_STREAM, held_out_seeds
from rwalk_drake.tuning.service import EvaluationService, RequestTemplate
from rwalk_drake.tuning.statistics import bootstrap_mean_ci95, wilson_ci95

VALIDATION_NAME = "validation.json"

#: Trials of ``rwalk validate`` unless told otherwise. Fall rates of 0.2 and 0.6
#: have Wilson intervals [0.04, 0.62] and [0.23, 0.88] at n = 5, but [0.08, 0.42]
#: and [0.39, 0.78] at n = 20.
DEFAULT_TRIALS = 20


class RobustnessError(RwalkError):
    """A robustness trial failed (the evaluator raised or returned a bad result)."""


def _check(
    weights: Mapping[str, float], trials: int, seed: int, workers: int, duration: float | None
) -> None:
    integer_at_least("trials", trials, 1)
    integer_at_least("seed", seed, 0)
    integer_at_least("workers", workers, 1)
    if not weights:
        raise ConfigError("validate needs the weights to check (e.g. beta and gamma).")
    WEIGHTS.check_all(weights)
    if duration is not None:
        positive("duration", duration, "s")


def _checked_seeds(seeds: Iterable[int], trials: int) -> list[int]:
    seeds = list(seeds)
    if len(seeds) != trials:
        raise ConfigError(f"seeds must hold one seed per trial ({trials}); got {len(seeds)}.")
    return [integer_at_least("seeds", s, 0) for s in seeds]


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
    _check(weights, trials, seed, workers, duration)
    if against is not None:
        _check(against, trials, seed, workers, duration)
    experiment = load_experiment(None) if experiment is None else experiment
    if not experiment.scenario(scenario).disturbs():
        warnings.warn(
            f"scenario '{scenario}' has no disturbance to randomise: every trial is the "
            "same rollout",
            stacklevel=2,
        )
    seeds = held_out_seeds(seed, trials) if seeds is None else _checked_seeds(seeds, trials)
    borrowed = executor if isinstance(executor, cf.Executor) else None
    with EvaluationService(
        default_evaluator() if evaluator is None else evaluator,
        borrowed,
        kind="local" if borrowed is not None else executor,  # type: ignore[arg-type]
        workers=workers,
        scheduler=scheduler,
        timeout=scheduler_timeout,
    ) as service:
        return measure_with(
            service,
            RequestTemplate(scenario, duration, experiment.of_scenario(scenario)),
            weights,
            seeds,
            seed=seed,
            against=against,
            out_dir=out_dir,
            progress=progress,
        )


def measure_with(
    service: EvaluationService,
    template: RequestTemplate,
    weights: Mapping[str, float],
    seeds: Sequence[int],
    *,
    seed: int,
    against: Mapping[str, float] | None = None,
    out_dir: str | os.PathLike | None = None,
    progress: Callable[[str], None] | None = print,
) -> dict:
    """The trials of :func:`measure_robustness` with checked arguments, through ``service``.

    Args:
        service: where the trials run.
        template: the scenario, duration and experiment of every trial.
        weights: the weights to measure (and ``against``, a second setting).
        seeds: one disturbance seed per trial.
        seed: the seed the bootstrap derives from.
        against: a second weight setting on the same disturbances, or None.
        out_dir: where to write validation.json (None: nowhere).
        progress: receives one line per finished trial (None: silent).
    """
    settings = [dict(weights)] + ([] if against is None else [dict(against)])
    records = _trials(service, template, settings, list(seeds), progress)
    summary = {
        **_summary(records[0], seed, 0),
        "weights": {k: float(v) for k, v in weights.items()},
        "scenario": template.scenario,
        "seed": seed,
        "duration": template.duration,
        "experiment_sha256": experiment_fingerprint(template.experiment),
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


def _trials(
    service: EvaluationService,
    template: RequestTemplate,
    settings: list[dict],
    seeds: list[int],
    progress: Callable[[str], None] | None,
) -> list[list[dict]]:
    """Every setting's trial records, in trial order; one progress line per finished trial."""
    owners = [(j, i) for i in range(len(seeds)) for j in range(len(settings))]
    requests = [template.request(settings[j], Disturbance(seeds[i], True)) for j, i in owners]
    results: list[list[dict]] = [[{}] * len(seeds) for _ in settings]
    start = time.perf_counter()
    total = len(requests)
    for done, finished in enumerate(service.run(requests), start=1):
        j, i = owners[finished.index]
        try:
            if finished.error is not None:
                raise finished.error
            cost, fell = cost_and_fall(finished.result, RobustnessError)
        except Exception as err:
            raise RobustnessError(
                f"trial {i} (seed {seeds[i]}) failed: {type(err).__name__}: {err}"
            ) from None
        record = {"trial": i, "seed": seeds[i], **finished.result, "cost": cost, "fell": fell}
        record.setdefault("fall_reason", "")
        results[j][i] = record
        if progress is not None:
            label = "" if len(settings) == 1 else f" of setting {j + 1}"
            reason = f" (fell: {record['fall_reason']})" if fell else ""
            progress(
                f"[{done:>{len(str(total))}}/{total}] trial {i}{label} seed {seeds[i]}  "
                f"J={cost:.4g}{reason}  elapsed {time.perf_counter() - start:.0f} s"
            )
    return results
