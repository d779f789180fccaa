"""A scenario's model errors: nominal values, seeded draws within their ranges, bad input."""

import subprocess
import sys

import numpy as np
import pytest

from rwalk_drake.common.errors import ConfigError
from rwalk_drake.experiment.latin_hypercube import Stratum
from rwalk_drake.experiment.model_error_schedule import SCALAR_ERRORS, ModelErrorSchedule
from rwalk_drake.experiment.scenarios import load_experiment, make_walk_config, packaged_scenarios
from rwalk_drake.robot.model_errors import ModelErrors

CASE = packaged_scenarios()["model_error"].model_errors


def test_the_packaged_case_nominal_values():
    config = make_walk_config("model_error", 1.0, 1.0)
    errors = config.model_errors
    assert errors.payload_mass == CASE.payload_mass == 3.75
    assert errors.payload_offset == CASE.payload_offset
    assert errors.mass_scale_range == [CASE.mass_scale] * 2
    assert errors.angle_bias_range == [CASE.angle_bias] * 2
    assert errors.actuation_delay == CASE.actuation_delay
    assert errors.any()
    config.validate()
    # The other cases have none.
    for name in ("none", "push", "friction", "push_friction"):
        assert make_walk_config(name, 1, 1, seed=3, randomised=True).model_errors == ModelErrors()


def test_draws_are_seeded_and_within_their_ranges():
    drawn = [make_walk_config("model_error", 1, 1, seed=s, randomised=True) for s in range(12)]
    again = make_walk_config("model_error", 1, 1, seed=0, randomised=True)
    assert again.model_errors == drawn[0].model_errors
    assert drawn[1].model_errors != drawn[0].model_errors
    for config in drawn:
        config.validate()
        errors = config.model_errors
        for name, _, _ in SCALAR_ERRORS:
            low, high = getattr(CASE, name + "_range")
            assert low <= getattr(errors, name) <= high, name
        for name in ("payload_offset", "torso_com_offset"):
            jitter = getattr(CASE, name + "_jitter")
            offset = np.subtract(getattr(errors, name), getattr(CASE, name))
            assert np.all(np.abs(offset) <= jitter), name
        assert errors.mass_scale_range == CASE.mass_scale_range
        steps = errors.actuation_delay / config.plant.time_step
        assert steps == round(steps)
    assert len({c.model_errors.payload_mass for c in drawn}) == len(drawn)
    assert len({c.model_errors.actuation_delay for c in drawn}) == 4  # 2, 4, 6 or 8 ms


def test_model_errors_are_drawn_after_the_pushes_and_the_friction():
    override = "{model_error: true, model_errors: {payload_mass_range: [1, 2]}}"
    with_errors = load_experiment(overrides=[f"scenarios: {{push_friction: {override}}}"])
    for seed in (0, 5):
        plain = make_walk_config("push_friction", 1, 1, seed=seed, randomised=True)
        mixed = make_walk_config(
            "push_friction", 1, 1, seed=seed, randomised=True, scenarios=with_errors.scenarios
        )
        assert mixed.plant.friction == plain.plant.friction
        assert mixed.pushes == plain.pushes
        assert 1.0 <= mixed.model_errors.payload_mass <= 2.0


def test_a_lattice_design_covers_each_errors_range():
    masses = []
    for k in range(4):
        config = make_walk_config(
            "model_error", 1, 1, seed=10 + k, randomised=True,
            stratum=Stratum(k, 4, design_seed=3, include_ends=True),
        )  # fmt: skip
        masses.append(config.model_errors.payload_mass)
    np.testing.assert_allclose(sorted(masses), np.linspace(2.5, 5.0, 4))


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("{payload_mass: -1.0}", r"model_errors\.payload_mass must be a finite number >= 0 kg"),
        ("{inertia_scale_range: [-1.0, 0.1]}", r"inertia_scale_range must stay above"),
        ("{inertia_scale: -1.0}", r"model_errors\.inertia_scale must stay above -1"),
        ("{mass_scale_range: [-2.0, 0.1]}", r"model_errors\.mass_scale_range"),
        ("{actuation_delay: 0.003}", r"actuation_delay must be a multiple of the plant"),
        ("{actuation_delay_range: [0.002, 0.005]}", r"model_errors\.actuation_delay_range\[1\]"),
        ("{torque_noise_range: [-1.0, 1.0]}", r"model_errors\.torque_noise_range"),
    ],
)
def test_bad_model_errors_are_refused_naming_the_field(override, message):
    with pytest.raises(ConfigError, match=message) as info:
        load_experiment(overrides=[f"scenarios: {{model_error: {{model_errors: {override}}}}}"])
    assert "scenario 'model_error'" in str(info.value)
    assert "\n" not in str(info.value)


def test_the_schedules_defaults_are_no_error():
    errors = ModelErrorSchedule().realise(None, 0.002)
    assert errors == ModelErrors() and not errors.any()
    assert not ModelErrorSchedule().realise(np.random.default_rng(1), 0.002).any()


def test_the_command_line_refuses_a_negative_payload_with_exit_2(tmp_path):
    result = subprocess.run(
        [sys.executable, "-m", "rwalk_drake.cli.main", "walk", "--scenario", "model_error",
         "--duration", "0.1", "--out", str(tmp_path),
         "--set", "scenarios: {model_error: {model_errors: {payload_mass: -3}}}"],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert result.returncode == 2, result.stderr
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "model_errors.payload_mass" in lines[0], result.stderr


def test_an_evaluation_draws_and_records_the_model_errors():
    from rwalk_drake.experiment.evaluation import EvaluationRequest, evaluate

    experiment = load_experiment()
    request = EvaluationRequest(
        {"beta": 1.0, "gamma": 1.0}, "model_error", 0.05, seed=4, randomised=True,
        experiment=experiment,
    )  # fmt: skip
    record = evaluate(request)
    drawn = make_walk_config("model_error", 1, 1, seed=4, randomised=True).model_errors
    assert record["disturbance"]["model_errors"]["payload_mass"] == drawn.payload_mass
    assert not record["fell"], record["fall_reason"]
    plain = evaluate(EvaluationRequest({"beta": 1.0, "gamma": 1.0}, "none", 0.05, seed=4))
    assert "model_errors" not in plain["disturbance"]
