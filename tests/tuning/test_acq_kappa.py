"""TuningConfig.acq_kappa: the exploration constant of the lower confidence bound."""

from __future__ import annotations

import dataclasses
import math

import pytest

from rwalk_drake.common.errors import ConfigError
from rwalk_drake.tuning.journal import fingerprint_differences, run_fingerprint
from rwalk_drake.tuning.optimizer import WeightOptimizer
from rwalk_drake.tuning.tuner import TuningConfig

CONFIG = TuningConfig(acq_func="LCB", acq_optimizer="sampling", initial_points=4, seed=1)


def bowl(point: list[float]) -> float:
    """A cost with its minimum at w = (9, 9), in the tuner's log space."""
    return 5.0 + 40.0 * math.fsum((math.log10(1.0 + w) - 1.0) ** 2 for w in point)


def asked_points(config: TuningConfig, batches: int = 6) -> list[list[float]]:
    """The points a run of 2 workers asks on :func:`bowl`."""
    optimizer = WeightOptimizer(config)
    points: list[list[float]] = []
    for batch in range(batches):
        asked = optimizer.ask(batch, 2)
        optimizer.tell(asked, [bowl(p) for p in asked])
        points += asked
    return points


def test_kappa_is_scikit_optimizes_default_and_a_negative_one_is_named():
    assert CONFIG.acq_kappa == 1.96
    with pytest.raises(ConfigError, match=r"acq_kappa must be a finite number >= 0; got -1.0"):
        dataclasses.replace(CONFIG, acq_kappa=-1.0).validate()


def test_a_kappa_for_an_acquisition_that_ignores_it_is_refused():
    dataclasses.replace(CONFIG, acq_func="gp_hedge", acq_kappa=1.0).validate()
    with pytest.raises(ConfigError, match=r"acq_kappa is used only by .*'EI' ignores it"):
        dataclasses.replace(CONFIG, acq_func="EI", acq_kappa=1.0).validate()


@pytest.mark.parametrize(
    ("acq_func", "acq_optimizer"), [("LCB", "sampling"), ("gp_hedge", "lbfgs")]
)
def test_the_default_kappa_asks_the_points_it_asked_before_it_could_be_chosen(
    acq_func, acq_optimizer
):
    """1.96 is what scikit-optimize uses when no kappa is given (gp_hedge, lbfgs: the
    tuner's defaults)."""
    from skopt import Optimizer
    from skopt.space import Real

    config = dataclasses.replace(CONFIG, acq_func=acq_func, acq_optimizer=acq_optimizer)
    points = asked_points(config, batches=4)
    space = [Real(0.0, math.log10(1001.0)), Real(0.0, math.log10(1001.0))]
    plain = Optimizer(
        space,
        base_estimator="GP",
        n_initial_points=4,
        acq_func=acq_func,
        acq_optimizer=acq_optimizer,
        random_state=1,
    )
    upper = [math.log10(1001.0)] * 2
    theirs: list[list[float]] = []
    for batch in range(4):
        asked = plain.ask(n_points=1 if batch == 0 else 2)
        if batch == 0:
            asked = [upper, *asked]  # the tuner's first point, then the design's
        weights = [[10.0**u - 1.0 for u in x] for x in asked]
        plain.tell(asked, [math.log1p(bowl(w)) for w in weights])
        theirs += weights
    flat = [w for point in theirs for w in point]
    # The tuner tells u computed from w, which differs from the asked u in the last
    # digits; lbfgs carries that into the 8th digit of the next points.
    assert [w for point in points for w in point] == pytest.approx(flat, rel=1e-6)


def test_a_smaller_kappa_moves_the_acquired_points_and_repeats_when_seeded():
    small = dataclasses.replace(CONFIG, acq_kappa=0.5)
    points, default = asked_points(small), asked_points(CONFIG)
    assert points[:4] == default[:4]  # the initial points do not use the acquisition
    assert points[4:] != default[4:]
    assert asked_points(small) == points


def test_only_a_kappa_other_than_the_default_enters_the_fingerprint():
    """Runs made before the field existed used 1.96: their fingerprints still match."""
    before = run_fingerprint(CONFIG, "e:v", "sha")
    assert "acq_kappa" not in before
    small = run_fingerprint(dataclasses.replace(CONFIG, acq_kappa=0.5), "e:v", "sha")
    assert small["acq_kappa"] == 0.5
    assert fingerprint_differences(before, small) == ["acq_kappa=1.96 (this run: 0.5)"]
