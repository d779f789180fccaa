"""The objective J: the paper's formula, the fall charge, and its invariance to early stops."""

import numpy as np
import pytest

from rwalk_drake.common.errors import ConfigError
from rwalk_drake.sim.objective import ObjectiveConfig, falling_penalty, objective, samples_in

V_DES = np.array([0.3, 0.0])


def test_falling_penalty_dead_band():
    assert falling_penalty(0.78, 0.78, 0.1) == 0.0
    assert falling_penalty(0.70, 0.78, 0.1) == 0.0
    assert falling_penalty(0.50, 0.78, 0.1) == pytest.approx(0.18)
    assert falling_penalty(1.00, 0.78, 0.1) == pytest.approx(0.12)


def test_j_is_the_sum_of_squared_velocity_errors_plus_the_penalty():
    rng = np.random.default_rng(0)
    v = V_DES + 0.05 * rng.standard_normal((100, 2))
    config = ObjectiveConfig(falling_penalty=500.0, height_threshold=0.05)
    parts = objective(v, V_DES, 0.60, False, 100, config, desired_height=0.78)
    by_hand = np.sum((v[:, 0] - 0.3) ** 2 + v[:, 1] ** 2) + 500.0 * (0.18 - 0.05)
    assert parts["cost"] == pytest.approx(by_hand, rel=1e-12)
    assert parts["unsimulated_error"] == 0.0


def test_a_fall_charges_standing_still_and_the_full_penalty():
    v = np.full((30, 2), V_DES)
    config = ObjectiveConfig()
    parts = objective(v, V_DES, 0.7, True, 100, config, desired_height=0.78)
    assert parts["velocity_error"] == pytest.approx(0.0)
    assert parts["unsimulated_error"] == pytest.approx(70 * 0.09)
    assert parts["penalty"] == pytest.approx(1000.0 * (0.78 - 0.1))


def test_a_fall_costs_more_than_any_walk_of_the_same_samples():
    """Cut at a fall, J carries the charge and the full penalty on top of the samples."""
    rng = np.random.default_rng(1)
    v = V_DES + 0.3 * rng.standard_normal((40, 2))
    config = ObjectiveConfig()
    fallen = objective(v, V_DES, 0.75, True, 100, config, desired_height=0.78)
    walked = objective(v, V_DES, 0.75, False, 40, config, desired_height=0.78)
    assert fallen["velocity_error"] == pytest.approx(walked["velocity_error"])
    assert fallen["cost"] == pytest.approx(
        walked["cost"] + 60 * float(V_DES @ V_DES) + config.falling_penalty * (0.78 - 0.1)
    )


def test_nan_velocity_is_a_fall_not_a_nan_cost():
    v = np.full((50, 2), V_DES)
    v[20:] = np.nan
    parts = objective(v, V_DES, np.nan, False, 50, ObjectiveConfig(), desired_height=0.78)
    assert np.isfinite(parts["cost"])
    assert parts["unsimulated_error"] == pytest.approx(30 * 0.09)
    assert parts["penalty"] > 0


def test_samples_in():
    assert samples_in(10.0, 0.01) == 1000
    assert samples_in(0.3, 0.1) == 3


@pytest.mark.parametrize(
    ("field", "value", "pattern"),
    [
        (
            "falling_penalty",
            -1.0,
            r"objective\.falling_penalty must be a finite number >= 0; got -1\.0",
        ),
        (
            "height_threshold",
            float("nan"),
            r"objective\.height_threshold must be a finite number >= 0 m; got nan",
        ),
        ("sample_period", 0.0, r"objective\.sample_period must be a finite number > 0 s"),
    ],
)
def test_bad_objective_config(field, value, pattern):
    config = ObjectiveConfig()
    setattr(config, field, value)
    with pytest.raises(ConfigError, match=pattern):
        config.validate()
