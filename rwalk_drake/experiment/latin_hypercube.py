"""Stratified disturbance draws: K draws that form a Latin hypercube over a scenario's ranges.

A scenario's randomised disturbance is a sequence of uniform draws (the low
friction coefficient, then each push's start jitter, magnitude and direction,
then the model errors of
:meth:`rwalk_drake.experiment.model_error_schedule.ModelErrorSchedule.realise`;
see :func:`rwalk_drake.experiment.scenarios.make_walk_config`). K independent
draws can all miss an end of a range: with K = 4 and friction in [0.08, 0.15],
the chance that none falls below 0.095 is (1 - 0.214)^4 = 0.38. A Latin
hypercube of K draws splits every range into K equal bands and gives each
draw a different band of every quantity, so the K draws always cover the
whole range of each one, its worst end included (McKay, Beckman and Conover
1979).

Draw ``index`` of a design meets, in its d-th uniform quantity, the band
``permutation_d[index]`` of K, where ``permutation_d`` is a permutation of
range(K) drawn from ``numpy.random.default_rng([design_seed, d])``: the same
for all K draws of the design, independent across quantities. The position
inside the band comes from the draw's own generator (its disturbance seed).

A design with ``include_ends`` places its K values of every quantity evenly
from the low end of the range to the high end, both included (band b of K at
the fraction b / (K - 1); the middle for K = 1): the same Latin hypercube of
bands without the jitter inside them, so that the K draws always meet each
range's extremes (for instance the lowest friction coefficient) instead of
stopping up to one band short of them. A periodic quantity (an angle whose
range is a whole turn, where the two ends are the same direction) is placed at
the fraction b / K instead, so that its K values are K different directions
evenly around the circle (-180, -90, 0 and 90 degrees for K = 4 on [-pi, pi])
and none is repeated; K = 1 still takes the middle of the range.

A design with ``worst_corner`` also puts draw 0 at the joint worst corner: in
every quantity whose worst end is known (the caller says which, for instance
the lowest friction coefficient and the largest push), draw 0 meets the band
of that end, and the draw that the permutation gave it meets draw 0's band
instead. The design stays a Latin hypercube, but its K draws no longer pair
the ends of different quantities at random: with K = 4 and independent
permutations, the draw with the lowest friction meets the strongest pushes of
both pushes with probability 1/16, so a tuning could be robust to each end on
its own and still fall where they meet.
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np

from rwalk_drake.common.checks import integer_at_least
from rwalk_drake.common.errors import ConfigError

#: The version of the lattice of ``include_ends`` designs, part of a tuning
#: run's fingerprint: 2 places a periodic quantity (a push direction over a
#: whole turn) at band / K; version 1 placed it at band / (K - 1) like the
#: others, which gave the same direction at both ends of its range.
LATTICE_VERSION = 2

#: The ends of a range that :meth:`LatinHypercubeDraws.uniform` can name as the worst.
WORST_ENDS = ("low", "high")


@dc.dataclass(frozen=True)
class Stratum:
    """Which draw of a Latin hypercube design a randomised disturbance is.

    Args:
        index: the draw, 0 <= index < count.
        count: K, the draws in the design, >= 1.
        design_seed: seed of the design's permutations, >= 0 (shared by its K draws).
        include_ends: place the K values of each quantity evenly over its
            range, ends included (a periodic quantity: evenly around its
            circle), instead of at a random position in each band.
        worst_corner: give draw 0 the worst band of every quantity whose
            worst end is known.
    """

    index: int
    count: int
    design_seed: int
    include_ends: bool = False
    worst_corner: bool = False

    def validate(self) -> Stratum:
        """Checks the fields; returns self.

        Raises:
            ConfigError: a field that is not an integer in its range.
        """
        integer_at_least("stratum count", self.count, 1)
        integer_at_least("stratum design_seed", self.design_seed, 0)
        integer_at_least("stratum index", self.index, 0, self.count - 1)
        for name in ("include_ends", "worst_corner"):
            value = getattr(self, name)
            if not isinstance(value, bool):
                raise ConfigError(f"stratum {name} must be a bool; got {value!r}.")
        return self


class LatinHypercubeDraws:
    """A stand-in for ``numpy.random.Generator.uniform`` that draws one stratum of a design.

    Args:
        stratum: the draw of the design.
        rng: the draw's own generator (the position inside each band).
    """

    def __init__(self, stratum: Stratum, rng: np.random.Generator) -> None:
        self._stratum = stratum  # checked where it entered (a request, make_walk_config)
        self._rng = rng
        self._quantity = 0

    def band(self, quantity: int, worst: str | None = None) -> int:
        """The band, in range(K), of this draw's ``quantity``-th uniform quantity.

        Args:
            quantity: the quantity's place in the sequence of draws.
            worst: which end of the quantity's range is the worst, "low" or
                "high", or None if neither is (only a ``worst_corner`` design
                uses it).
        """
        s = self._stratum
        if worst is not None and worst not in WORST_ENDS:
            raise ConfigError(
                f"the worst end of a quantity must be one of {list(WORST_ENDS)} or None; "
                f"got {worst!r}."
            )
        permutation = np.random.default_rng([s.design_seed, quantity]).permutation(s.count)
        if s.worst_corner and worst is not None:
            holder = int(np.flatnonzero(permutation == (0 if worst == "low" else s.count - 1))[0])
            permutation[[0, holder]] = permutation[[holder, 0]]
        return int(permutation[s.index])

    def uniform(
        self, low: float, high: float, worst: str | None = None, periodic: bool = False
    ) -> float:
        """The next quantity in [low, high]: in this draw's band of it, or at its lattice point.

        With ``include_ends`` the value is ``low + (high - low) * band / (K - 1)``
        (``(low + high) / 2`` for K = 1) and the draw's generator is not used.
        ``worst`` ("low", "high" or None) names the range's worst end, which a
        ``worst_corner`` design gives to draw 0. ``periodic`` says that ``low``
        and ``high`` are the same point (an angle over a whole turn): with
        ``include_ends`` the lattice is then ``low + (high - low) * band / K``,
        which does not repeat that point; a periodic quantity has no worst end.

        Raises:
            ConfigError: a ``worst`` that is not one of :data:`WORST_ENDS` or
                None, or a ``worst`` given for a periodic quantity.
        """
        if periodic and worst is not None:
            raise ConfigError(
                f"a periodic quantity has no worst end (its two ends are one point); got {worst!r}."
            )
        band = self.band(self._quantity, worst)
        self._quantity += 1
        count = self._stratum.count
        if self._stratum.include_ends:
            if count == 1:
                fraction = 0.5
            else:
                fraction = band / count if periodic else band / (count - 1)
        else:
            fraction = (band + self._rng.random()) / count
        return float(low + (high - low) * fraction)


def uniform_draw(
    rng: np.random.Generator | LatinHypercubeDraws,
    low: float,
    high: float,
    worst: str | None = None,
    periodic: bool = False,
) -> float:
    """The next uniform draw in [low, high] of a disturbance quantity.

    Args:
        rng: an independent generator, or one draw of a Latin hypercube design.
        low, high: the range.
        worst: the range's harder end, "low" or "high", if it has one: a
            stronger push and a lower friction coefficient are the harder
            disturbances, and a design with ``worst_corner`` gives that end to
            its draw 0 (this module).
        periodic: the range's two ends are the same point (an angle over a
            whole turn), so a lattice design must not place a value at both.

    An independent draw ignores ``worst`` and ``periodic``.
    """
    if isinstance(rng, LatinHypercubeDraws):
        return rng.uniform(low, high, worst=worst, periodic=periodic)
    return float(rng.uniform(low, high))
