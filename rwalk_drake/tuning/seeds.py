"""Disturbance seeds: separate streams for the tuning and for the held-out trials.

Every seed is drawn from ``numpy.random.SeedSequence(seed, spawn_key=(stream,
i))`` as a 63-bit integer. The tuning's K disturbances of a run with seed s
are stream :data:`TUNING_STREAM` of s, the robustness trials' are stream
:data:`HELD_OUT_STREAM`: two spawn keys give independent streams, so a
held-out disturbance is never one the tuning saw (a coincidence of two 63-bit
seeds has a probability of about K * N / 2**63), and :func:`held_out_seeds`
also drops any seed of the tuning's first :data:`EXCLUDED_TUNING_SEEDS`.
The bootstrap of the intervals draws from :data:`BOOTSTRAP_STREAM`, and the
permutations of a stratified (Latin hypercube) design of the tuning's K
disturbances from :data:`DESIGN_STREAM`. A confirmation of a tuning's best
calls (:mod:`rwalk_drake.tuning.confirmation`) draws fresh disturbances from
:data:`CONFIRMATION_STREAM`, clear of the tuning's seeds and of the held-out ones.
"""

import numpy as np

TUNING_STREAM = 0
HELD_OUT_STREAM = 1
BOOTSTRAP_STREAM = 2
DESIGN_STREAM = 3
CONFIRMATION_STREAM = 4

#: How many of the tuning's seeds :func:`held_out_seeds` keeps clear of.
EXCLUDED_TUNING_SEEDS = 64
#: How many of the held-out seeds :func:`confirmation_seeds` keeps clear of.
EXCLUDED_HELD_OUT_SEEDS = 1024


def stream_seed(seed: int, stream: int, index: int) -> int:
    """The ``index``-th seed of ``stream`` derived from ``seed`` (a 63-bit integer)."""
    state = np.random.SeedSequence(int(seed), spawn_key=(int(stream), int(index)))
    return int(state.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1))


def tuning_seeds(seed: int, count: int) -> list[int]:
    """The K disturbance seeds of a tuning run: fixed for the whole run (common random numbers)."""
    return [stream_seed(seed, TUNING_STREAM, i) for i in range(count)]


def design_seed(seed: int) -> int:
    """Seed of the Latin hypercube permutations of a tuning run with ``seed``."""
    return stream_seed(seed, DESIGN_STREAM, 0)


def _seeds_avoiding(seed: int, stream: int, count: int, excluded: set[int]) -> list[int]:
    """The first ``count`` seeds of ``stream`` that are not in ``excluded``."""
    seeds: list[int] = []
    index = 0
    while len(seeds) < count:
        candidate = stream_seed(seed, stream, index)
        if candidate not in excluded:
            seeds.append(candidate)
        index += 1
    return seeds


def held_out_seeds(seed: int, count: int) -> list[int]:
    """Seeds of robustness trials 0..count-1, disjoint from ``tuning_seeds(seed, K)``.

    The same for every count, so more trials extend fewer. A seed of the
    tuning's first :data:`EXCLUDED_TUNING_SEEDS` is skipped (it never happens
    by more than chance, and then the next one of the held-out stream is taken).
    """
    return _seeds_avoiding(
        seed, HELD_OUT_STREAM, count, set(tuning_seeds(seed, EXCLUDED_TUNING_SEEDS))
    )


def confirmation_seeds(seed: int, count: int) -> list[int]:
    """Seeds of the fresh disturbances that confirm a tuning run with ``seed``.

    Stream :data:`CONFIRMATION_STREAM`, skipping any seed of the tuning's first
    :data:`EXCLUDED_TUNING_SEEDS` and of the first :data:`EXCLUDED_HELD_OUT_SEEDS`
    held-out seeds of ``seed``: a confirmation never reuses a disturbance the
    tuning met, and never one that a validation with the same seed holds out.
    """
    excluded = set(tuning_seeds(seed, EXCLUDED_TUNING_SEEDS))
    excluded |= set(held_out_seeds(seed, EXCLUDED_HELD_OUT_SEEDS))
    return _seeds_avoiding(seed, CONFIRMATION_STREAM, count, excluded)
