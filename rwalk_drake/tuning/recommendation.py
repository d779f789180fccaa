"""Which evaluated weights a tuning recommends: the lowest surrogate mean, not the lowest J seen.

The lowest J observed is the paper's answer (its Fig. 3 plots the running
minimum), and on a deterministic objective it is the right one. Under
disturbances the objective is noisy in the weights: a rollout that survives a
strong push by a hair scores like a robust one, and its neighbour one unit
away falls, so the call of lowest J can be a lucky one.

The Gaussian process of the tuning models this noise (scikit-optimize's GP has
a Gaussian noise term), so its posterior mean at an evaluated point averages
the point's J with its neighbours'. :func:`recommend` returns the evaluated
point of lowest posterior mean among the calls without a fall (all calls if
every one fell), from a GP fitted afresh on the whole history with the run's
seed: the same journal gives the same recommendation, whether the run was
resumed or not. A call is never recommended for being where the surrogate
extrapolates; only weights that were simulated are. If every call fell, the
recommendation is the call of lowest surrogate mean among all, and its
``fell`` says so.

A call's J is its score by the run's aggregate (``aggregate``,
:mod:`~rwalk_drake.tuning.aggregates`): the mean of its K rollouts, or their
CVaR. The surrogate is fitted on that score, so under "cvar" the
recommendation is the walking call of lowest surrogate CVaR: the same rule
on the objective the run chose.

The rule is not always the better one: the surrogate's mean can also favour
a call beside one that fell. Which of the two holds up is what the
confirmation measures (:mod:`~rwalk_drake.tuning.confirmation`); the results
of the reproduction are in ``docs/results.md``.
"""

from __future__ import annotations

import dataclasses as dc
from collections.abc import Callable, Sequence

import numpy as np

from rwalk_drake.tuning.config import TuningConfig
from rwalk_drake.tuning.optimizer import surrogate_mean

#: How ``result.json`` names the rule (its ``recommendation`` field).
RULE = (
    "the evaluated weights without a fall of lowest surrogate mean J "
    "(of all calls if every call fell)"
)


@dc.dataclass(frozen=True)
class Recommendation:
    """The weights a tuning recommends.

    Args:
        call: the 1-based call that evaluated them.
        weights: the searched weights (name -> value).
        cost: the J that call measured.
        surrogate_cost: the surrogate's mean there, back-transformed to units
            of J (with the log transform, ``expm1`` of the mean of log(1 + J)).
        fell: whether that call fell (only when every call fell).
    """

    call: int
    weights: dict[str, float]
    cost: float
    surrogate_cost: float
    fell: bool = False


def recommend(
    config: TuningConfig,
    records: Sequence[dict],
    mean: Callable[[np.ndarray], np.ndarray] | None = None,
) -> Recommendation:
    """The evaluated point of lowest surrogate mean among the calls without a fall.

    Args:
        config: the run's settings (weights, search space, cost transform, seed).
        records: the evaluation records in call order (``evaluations.jsonl``).
        mean: the surrogate's mean, ``surrogate_mean(config, records)`` (fitted
            here if None; pass it to share one fit with a figure).

    Raises:
        ValueError: ``records`` is empty.
    """
    if not records:
        raise ValueError("recommend needs at least one evaluation record")
    names = config.names
    points = np.array([[float(r[name]) for name in names] for r in records])
    if len(records) == 1:  # nothing to fit a surrogate on
        means = np.array([float(records[0]["cost"])])
    else:
        mean = surrogate_mean(config, records) if mean is None else mean
        means = np.asarray(mean(points), dtype=float)
    walked = np.array([not r["fell"] for r in records])
    candidates = np.flatnonzero(walked) if walked.any() else np.arange(len(records))
    index = int(candidates[np.argmin(means[candidates])])
    record = records[index]
    return Recommendation(
        call=int(record["call"]),
        weights={name: float(record[name]) for name in names},
        cost=float(record["cost"]),
        surrogate_cost=float(means[index]),
        fell=bool(record["fell"]),
    )
