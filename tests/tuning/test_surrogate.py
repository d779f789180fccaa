"""The surrogate of a finished history, read at chosen points (no simulation)."""

from __future__ import annotations

import itertools
import math
import warnings

import numpy as np
import pytest

from rwalk_drake.tuning.config import TuningConfig
from rwalk_drake.tuning.optimizer import SurrogateAt, surrogate_at, surrogate_mean

LEVELS = [0.0, 3.0, 10.0, 30.0, 100.0, 300.0, 1000.0]


def _bowl(beta: float, gamma: float) -> float:
    """J = 5 at (9, 30), rising with the squared distance in log10(1 + w)."""
    ub, ug = math.log10(1 + beta), math.log10(1 + gamma)
    return 5.0 + 20.0 * (ub - 1.0) ** 2 + 20.0 * (ug - math.log10(31.0)) ** 2


@pytest.fixture(scope="module")
def history():
    return [
        {"beta": b, "gamma": g, "cost": _bowl(b, g)} for b, g in itertools.product(LEVELS, LEVELS)
    ]


def test_its_mean_is_surrogate_mean_and_its_band_brackets_it(history):
    config = TuningConfig()
    points = [[9.0, 30.0], [0.0, 1000.0], [500.0, 2.0]]
    at = surrogate_at(config, history, points)
    assert np.array_equal(at.mean, surrogate_mean(config, history)(np.array(points)))
    assert np.all(at.low < at.mean) and np.all(at.mean < at.high)
    # log(1 + J) is modelled, so the band is a factor on 1 + J, the same both ways.
    np.testing.assert_allclose((1 + at.high) / (1 + at.mean), (1 + at.mean) / (1 + at.low))
    np.testing.assert_allclose(at.at_sigmas(-1.0), at.low)
    np.testing.assert_allclose(at.at_sigmas(0.0), at.mean)
    lcb = at.at_sigmas(-1.96)
    assert np.all(lcb < at.low)
    np.testing.assert_allclose(np.log1p(lcb), np.log1p(at.mean) - 1.96 * at.modelled_std)


def test_the_chance_of_beating_a_cost_is_a_probability_that_grows_with_it(history):
    config = TuningConfig()
    at = surrogate_at(config, history, [[9.0, 30.0], [1000.0, 0.0]])
    chances = [at.chance_below(cost) for cost in (1.0, 10.0, 100.0, 1e4)]
    for lower, higher in itertools.pairwise(chances):
        assert np.all(lower <= higher)
    assert np.all(chances[-1] > 0.99)
    # At the bowl's bottom (J = 5) beating 10 is near certain; at a far corner
    # (J about 100) near impossible.
    assert chances[1][0] > 0.9 and chances[1][1] < 0.1


def test_its_length_scales_are_in_decades_of_each_weight(history):
    config = TuningConfig()
    scales = surrogate_at(config, history, [[9.0, 30.0]]).length_scales
    assert list(scales) == ["beta", "gamma"]
    # The bowl is isotropic in u and its curvature sets one scale for both
    # weights; a scale in [0, 1] coordinates (not multiplied by the 3 decades
    # searched) would be three times smaller.
    assert scales["beta"] == pytest.approx(scales["gamma"], rel=0.25)
    assert 1.0 < scales["beta"] < 3.0


def test_in_the_linear_space_its_length_scales_are_in_units_of_w(history):
    config = TuningConfig(search_space="linear")
    scales = surrogate_at(config, history, [[9.0, 30.0]]).length_scales
    # The bowl is in log10(1 + w): in w it varies over tens to hundreds.
    assert 10.0 < scales["beta"] < 1000.0 and 10.0 < scales["gamma"] < 1000.0


def test_where_it_is_certain_the_chance_is_zero_or_one():
    config = TuningConfig(cost_transform="raw")
    at = SurrogateAt(
        config=config,
        mean=np.array([5.0, 5.0, 5.0]),
        low=np.array([5.0, 4.0, 5.0]),
        high=np.array([5.0, 6.0, 5.0]),
        length_scales={"beta": 1.0, "gamma": 1.0},
        modelled_mean=np.array([5.0, 5.0, 5.0]),
        modelled_std=np.array([0.0, 1.0, 0.0]),
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        np.testing.assert_allclose(at.chance_below(6.0), [1.0, 0.8413447, 1.0], rtol=1e-6)
        np.testing.assert_allclose(at.chance_below(5.0), [0.0, 0.5, 0.0])
