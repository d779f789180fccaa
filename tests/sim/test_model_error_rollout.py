"""Closed-loop rollouts with model errors: zero errors change nothing, real ones change the walk."""

import numpy as np
import pytest

from rwalk_drake.experiment.scenarios import load_experiment, make_walk_config
from rwalk_drake.robot.model_errors import ModelErrors
from rwalk_drake.sim.diagram import WalkConfig
from rwalk_drake.sim.rollout import run_rollout

DURATION = 0.3


@pytest.fixture(scope="module")
def nominal():
    return run_rollout(WalkConfig(duration=DURATION))


def _assert_same_arrays(a, b):
    assert a.arrays.keys() == b.arrays.keys()
    for name, values in a.arrays.items():
        np.testing.assert_array_equal(b.arrays[name], values, err_msg=name)


@pytest.mark.slow
def test_a_scenario_with_zero_model_errors_is_todays_rollout_bit_for_bit(nominal):
    experiment = load_experiment(
        overrides=["scenarios: {none: {model_error: true}}", f"walk: {{duration: {DURATION}}}"]
    )
    for randomised in (False, True):
        config = make_walk_config(
            "none", 1.0, 1.0, randomised=randomised, base=experiment.walk,
            scenarios=experiment.scenarios,
        )  # fmt: skip
        assert config.model_errors == ModelErrors()
        rollout = run_rollout(config)
        _assert_same_arrays(nominal, rollout)
        assert rollout.cost == nominal.cost


@pytest.mark.slow
@pytest.mark.parametrize(
    "errors",
    [
        ModelErrors(payload_mass=3.0, mass_scale_range=[-0.1, 0.1]),
        ModelErrors(actuation_delay=0.004, torque_noise=1.0),
        ModelErrors(angle_bias_range=[0.005, 0.005], velocity_noise=0.02),
        ModelErrors(joint_damping=0.5, coulomb_friction=0.5),
    ],
)
def test_each_kind_of_error_changes_the_walk_and_keeps_it_standing(nominal, errors):
    rollout = run_rollout(WalkConfig(duration=DURATION, model_errors=errors))
    assert not rollout.fell, rollout.fall_reason
    assert not np.array_equal(rollout.arrays["torques"], nominal.arrays["torques"])
    again = run_rollout(WalkConfig(duration=DURATION, model_errors=errors))
    _assert_same_arrays(rollout, again)  # Seeded: the same rollout twice.
