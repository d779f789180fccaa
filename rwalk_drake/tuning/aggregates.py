"""What a call scores: the mean of its K rollouts' J, or their conditional value at risk.

A call (one weight setting) is simulated under the run's K disturbances, each
rollout giving a cost J (dimensionless: the tracking cost of
:mod:`rwalk_drake.sim.rollout`, 700-900 for a fall) and whether it fell. The
run's ``aggregate`` (:class:`~rwalk_drake.tuning.config.TuningConfig`) turns
the K values of J into the one number the optimiser is told:

- ``mean``: the mean of the K values (the paper's objective with K = 1; the
  expected J under the disturbance distribution for K >= 2).
- ``cvar``: the conditional value at risk of fraction f (``cvar_fraction``,
  0 < f <= 1): the mean of the m largest of the K values, with
  m = ceil(f K) (at least 1, at most K). When f K is not an integer the
  tail is rounded up to whole rollouts, never interpolated: K = 6, f = 0.25
  gives f K = 1.5 and m = 2, the mean of the worst two. f K is rounded to 9
  decimals before the ceiling, so that a product that floating point puts
  just above an integer (0.1 * 30 = 3.0000000000000004) counts as that
  integer (m = 3, not 4). f = 1 is the mean of all K, bit for bit the
  ``mean`` aggregate (the m values are summed in disturbance order); with
  K = 1 both aggregates are the one rollout's J.

Each line of ``evaluations.jsonl`` keeps the K rollouts' J (its
``disturbances`` with K >= 2; with K = 1 the one rollout is the line itself),
so :func:`record_score` recomputes either aggregate from a record.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

#: The aggregates a call can be scored by.
AGGREGATES = ("mean", "cvar")

#: f K is rounded to this many decimals before the ceiling of :func:`tail_count`.
TAIL_DECIMALS = 9


def tail_count(rollouts: int, fraction: float) -> int:
    """m, the rollouts the CVaR of ``fraction`` of ``rollouts`` averages: ceil(f K), in [1, K].

    Args:
        rollouts: K, the rollouts of a call, >= 1.
        fraction: f, in (0, 1].

    Raises:
        ValueError: K < 1 or f outside (0, 1].
    """
    if rollouts < 1:
        raise ValueError(f"a CVaR needs at least one rollout; got {rollouts}")
    if not 0.0 < fraction <= 1.0:
        raise ValueError(f"the CVaR fraction must lie in (0, 1]; got {fraction!r}")
    m = math.ceil(round(fraction * rollouts, TAIL_DECIMALS))
    return min(max(m, 1), rollouts)


def cvar(costs: Sequence[float], fraction: float) -> float:
    """The mean of the ceil(f K) largest of the K costs (see the module's docstring).

    Args:
        costs: the K rollouts' J, in disturbance order.
        fraction: f, in (0, 1].
    """
    values = np.asarray(costs, dtype=float)
    m = tail_count(values.size, fraction)
    # The m largest (ties: the earlier disturbance), summed in disturbance order.
    worst = np.sort(np.argsort(-values, kind="stable")[:m])
    return float(np.mean(values[worst]))


def aggregate_costs(costs: Sequence[float], aggregate: str, fraction: float) -> float:
    """A call's score from its K rollouts' J, by ``aggregate`` (one of AGGREGATES).

    Args:
        costs: the K rollouts' J, in disturbance order, K >= 1.
        aggregate: "mean" or "cvar".
        fraction: f of "cvar" (not used by "mean").

    Raises:
        ValueError: an unknown aggregate, no costs, or (cvar) f outside (0, 1].
    """
    if len(costs) == 0:
        raise ValueError("a call's score needs at least one rollout")
    if aggregate == "mean":
        return float(np.mean(list(costs)))
    if aggregate == "cvar":
        return cvar(costs, fraction)
    raise ValueError(f"aggregate '{aggregate}' not known. Valid names are: {list(AGGREGATES)}")


def rollout_costs(record: Mapping) -> list[float]:
    """The J of each of a journal record's K rollouts, in disturbance order.

    A record of K >= 2 disturbances holds them in ``disturbances``; a record of
    one disturbance is that rollout, whose J is the record's ``cost``.
    """
    entries = record.get("disturbances")
    if entries is None:
        return [float(record["cost"])]
    return [float(entry["cost"]) for entry in entries]


def record_score(record: Mapping, aggregate: str, fraction: float = 0.25) -> float:
    """A journal record's score by ``aggregate``, recomputed from its rollouts.

    On a record of the run's own aggregate it is the record's ``cost``, bit
    for bit; a record of a ``cvar`` run recomputes its ``cost_mean`` with
    "mean", and one of a ``mean`` run its CVaR with "cvar".

    Args:
        record: one line of ``evaluations.jsonl``.
        aggregate: "mean" or "cvar".
        fraction: f of "cvar", in (0, 1].
    """
    return aggregate_costs(rollout_costs(record), aggregate, fraction)
