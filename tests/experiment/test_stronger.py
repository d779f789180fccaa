"""The stronger version of a case: each disturbance scaled by its factor, nothing else."""

import dataclasses as dc

import pytest

from rwalk_drake.common.errors import ConfigError
from rwalk_drake.experiment.scenarios import make_walk_config, packaged_scenarios
from rwalk_drake.experiment.stronger import STRONGER, StrengthFactors, stronger

STEP = 0.002  # the plant's step, s


def test_stronger_pushes_are_1_4_times_as_strong_and_keep_their_timing():
    case = packaged_scenarios()["push"]
    strong = stronger(case, STRONGER, STEP)
    assert strong.pushes.magnitude == pytest.approx(1.4 * case.pushes.magnitude)
    assert strong.pushes.magnitude_range == pytest.approx([117.6, 196.0])
    assert strong.pushes.times == case.pushes.times
    assert strong.pushes.duration == case.pushes.duration
    assert strong.pushes.direction_range == case.pushes.direction_range
    assert strong.friction_range == case.friction_range  # friction_drop is off: untouched
    assert case.pushes.magnitude == 112.0  # the case itself is not changed


def test_stronger_friction_is_0_7_times_as_high():
    case = packaged_scenarios()["friction"]
    strong = stronger(case, STRONGER, STEP)
    assert strong.low_friction == pytest.approx(0.07)
    assert strong.friction_range == pytest.approx([0.056, 0.105])
    assert strong.pushes.magnitude == case.pushes.magnitude  # push is off: untouched


def test_push_friction_scales_both():
    case = packaged_scenarios()["push_friction"]
    strong = stronger(case, STRONGER, STEP)
    assert strong.pushes.magnitude_range == pytest.approx([56.0, 84.0])
    assert strong.friction_range == pytest.approx([0.084, 0.14])


def test_stronger_model_errors_are_1_5_times_as_large():
    case = packaged_scenarios()["model_error"]
    e, s = case.model_errors, stronger(case, STRONGER, STEP).model_errors
    assert s.payload_mass_range == pytest.approx([3.75, 7.5])
    assert s.payload_offset == e.payload_offset  # where the load sits is kept
    assert s.mass_scale_range == pytest.approx([-0.1875, 0.1875])
    assert s.torso_com_offset == pytest.approx([0.0375, 0.0, 0.0])
    assert s.torso_com_offset_jitter == pytest.approx(0.0375)
    assert s.coulomb_friction_range == pytest.approx([0.46875, 1.40625])
    assert s.coulomb_velocity == e.coulomb_velocity
    # 9 ms scaled: 4.5 plant steps, rounded half up to 5.
    assert s.actuation_delay == pytest.approx(0.010)
    # [0.003, 0.012] s scaled, widened to multiples of the 2 ms plant step.
    assert s.actuation_delay_range == pytest.approx([0.002, 0.012])
    assert s.angle_bias_range == pytest.approx([-0.009375, 0.009375])
    assert s.velocity_noise_range == pytest.approx([0.01875, 0.05625])


def test_a_stronger_draw_is_the_draw_scaled():
    cases = packaged_scenarios()
    cases["push_stronger"] = stronger(cases["push"], STRONGER, STEP)
    a = make_walk_config("push", 0, 0, seed=7, randomised=True, scenarios=cases)
    b = make_walk_config("push_stronger", 0, 0, seed=7, randomised=True, scenarios=cases)
    for p, q in zip(a.pushes, b.pushes, strict=True):
        assert q.start == p.start
        assert q.force == pytest.approx([1.4 * f for f in p.force])


def test_factors_must_be_positive_and_the_result_valid():
    case = packaged_scenarios()["model_error"]
    with pytest.raises(ConfigError, match="strength factor push"):
        stronger(case, StrengthFactors(push=0.0))
    case.model_errors = dc.replace(case.model_errors, mass_scale_range=[-0.7, 0.1])
    with pytest.raises(ConfigError, match="mass_scale_range"):
        stronger(case, STRONGER, STEP)
