"""The K disturbances a tuning run scores every call on, the same for every call."""

from typing import NamedTuple

from rwalk_drake.experiment.latin_hypercube import Stratum
from rwalk_drake.tuning.config import TuningConfig
from rwalk_drake.tuning.seeds import design_seed, tuning_seeds


class Disturbance(NamedTuple):
    """One of a run's K disturbances: the seed of its draw, and how it is drawn."""

    seed: int
    randomised: bool
    stratum: Stratum | None = None


def disturbance_plan(config: TuningConfig) -> list[Disturbance]:
    """The run's K disturbances, the same for every call.

    One disturbance: the run's seed and the nominal disturbance. K >= 2: the
    K seeds of :func:`~rwalk_drake.tuning.seeds.tuning_seeds`, randomised;
    with ``disturbance_draws`` "stratified", "ends" or "corner" draw k is
    stratum k of a Latin hypercube whose permutations come from
    :func:`~rwalk_drake.tuning.seeds.design_seed` ("ends": its values on the
    lattice that includes both ends of every range, except a whole-turn
    direction range, spaced evenly around the circle; "corner": the same, with
    draw 0 at every range's worst end).
    """
    if config.disturbances == 1:
        return [Disturbance(int(config.seed), False)]
    seeds = tuning_seeds(config.seed, config.disturbances)
    if config.disturbance_draws == "independent":
        return [Disturbance(s, True) for s in seeds]
    design = design_seed(config.seed)
    corner = config.disturbance_draws == "corner"
    ends = corner or config.disturbance_draws == "ends"
    return [
        Disturbance(s, True, Stratum(k, len(seeds), design, include_ends=ends, worst_corner=corner))
        for k, s in enumerate(seeds)
    ]
