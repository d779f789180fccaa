"""Intervals for the robustness trials: Wilson for a fall rate, a seeded bootstrap for a mean."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

#: The normal quantile of a two-sided 95% interval.
Z95 = 1.959963984540054

#: Bootstrap resamples of :func:`bootstrap_mean_ci95`.
BOOTSTRAP_RESAMPLES = 10_000


def wilson_ci95(successes: int, trials: int) -> tuple[float, float]:
    """The Wilson score 95% interval of a proportion ``successes / trials``.

    ``(p + z^2/2n -+ z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n)`` with
    p = successes / n and z = 1.96; unlike p -+ z sqrt(p(1-p)/n) it stays in
    [0, 1] and is not empty at 0 or n.

    Raises:
        ValueError: trials < 1 or successes outside [0, trials].
    """
    if trials < 1 or not 0 <= successes <= trials:
        raise ValueError(f"need 0 <= successes <= trials, trials >= 1; got {successes}/{trials}")
    n = float(trials)
    p = successes / n
    z2 = Z95 * Z95
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = Z95 / (1 + z2 / n) * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n))
    return max(0.0, centre - half), min(1.0, centre + half)


def bootstrap_mean_ci95(
    values: Sequence[float], rng: np.random.Generator, resamples: int = BOOTSTRAP_RESAMPLES
) -> tuple[float, float]:
    """The percentile bootstrap 95% interval of the mean of ``values``.

    Draws ``resamples`` samples of len(values) with replacement from ``rng``
    and returns the 2.5% and 97.5% quantiles (linear interpolation) of their
    means. One value: (value, value).
    """
    x = np.asarray(values, dtype=float)
    if x.size == 0:
        raise ValueError("bootstrap_mean_ci95 needs at least one value")
    indices = rng.integers(0, x.size, size=(int(resamples), x.size))
    means = x[indices].mean(axis=1)
    low, high = np.quantile(means, [0.025, 0.975])
    return float(low), float(high)
