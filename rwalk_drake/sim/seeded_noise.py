"""Reproducible Gaussian noise indexed by the plant step, for the noise LeafSystems.

A noise sample is a pure function of the step index ``k`` (``round(t / dt)``),
so a system that adds noise needs no state for it: sample ``k`` is row
``k % BLOCK`` of block ``k // BLOCK``, drawn with
``numpy.random.default_rng([seed, stream, k // BLOCK])``. Every evaluation
inside one plant step sees the same sample, a rerun with the same seed sees
the same sequence, and two streams of one seed are independent.
"""

from __future__ import annotations

import numpy as np

#: Samples drawn at once (one generator per block).
BLOCK = 1000


class SeededNoise:
    """Gaussian samples of a fixed size and standard deviation, one per plant step.

    Args:
        std: Standard deviation of each element, in the signal's unit (>= 0):
            a scalar, or one value per element.
        size: Elements per sample.
        seed: The rollout's seed.
        stream: Which stream of that seed (each noise source its own).
    """

    def __init__(self, std: float | np.ndarray, size: int, seed: int, stream: int) -> None:
        self._std = np.broadcast_to(np.asarray(std, dtype=float), (size,)).copy()
        self._size = size
        self._seed = int(seed)
        self._stream = int(stream)
        self._block_index = -1
        self._block = np.zeros((BLOCK, size))  # A cache: a pure function of the block index.

    def sample(self, k: int) -> np.ndarray:
        """Sample ``k`` (>= 0): a new array of ``size`` elements."""
        block = k // BLOCK
        if block != self._block_index:
            rng = np.random.default_rng([self._seed, self._stream, block])
            self._block = rng.standard_normal((BLOCK, self._size)) * self._std
            self._block_index = block
        return self._block[k % BLOCK].copy()


def step_index(t: float, time_step: float) -> int:
    """The plant step at time ``t`` (s) of a plant stepping every ``time_step`` (s)."""
    return max(0, round(t / time_step))
