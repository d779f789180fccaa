"""Scenarios: their parameters, seeded randomisation, and bad input."""

import math

import numpy as np
import pytest
from pydrake.common.yaml import yaml_dump_typed

from rwalk_drake.common.errors import ConfigError, ModelError
from rwalk_drake.experiment.scenarios import (
    SCENARIOS,
    ExperimentConfig,
    load_experiment,
    make_walk_config,
)
from rwalk_drake.sim.diagram import WalkConfig, build_walking_diagram
from rwalk_drake.sim.push_disturbance import Push


def test_the_four_cases():
    assert SCENARIOS == ("none", "push", "friction", "push_friction")
    none = make_walk_config("none", 1.0, 1.0)
    assert none.pushes == [] and none.plant.friction == none.nominal_friction
    push = make_walk_config("push", 1.0, 1.0)
    assert len(push.pushes) == 2 and push.plant.friction == push.nominal_friction
    friction = make_walk_config("friction", 1.0, 1.0)
    assert friction.pushes == [] and friction.plant.friction < friction.nominal_friction
    both = make_walk_config("push_friction", 400.0, 2.0)
    assert len(both.pushes) == 2 and both.plant.friction < both.nominal_friction
    assert both.pattern_generator.beta == 400.0 and both.pattern_generator.gamma == 2.0


def test_planner_and_controller_keep_assuming_the_nominal_friction():
    config = make_walk_config("friction", 1.0, 1.0, duration=0.5)
    walking = build_walking_diagram(config)
    assert walking.pattern_generator.config.friction_coefficient == config.nominal_friction
    assert walking.controller.model.config.friction == config.nominal_friction
    assert config.plant.friction == pytest.approx(0.1)


def test_same_seed_same_disturbance_different_seed_different():
    a = make_walk_config("push_friction", 1.0, 1.0, seed=7, randomised=True)
    b = make_walk_config("push_friction", 1.0, 1.0, seed=7, randomised=True)
    c = make_walk_config("push_friction", 1.0, 1.0, seed=8, randomised=True)
    assert a.plant.friction == b.plant.friction
    assert [p.force for p in a.pushes] == [p.force for p in b.pushes]
    assert [p.start for p in a.pushes] == [p.start for p in b.pushes]
    assert a.plant.friction != c.plant.friction
    assert [p.force for p in a.pushes] != [p.force for p in c.pushes]
    assert 0.12 <= a.plant.friction <= 0.2
    for push in a.pushes:
        assert 40.0 <= np.linalg.norm(push.force) <= 60.0
    pushed = make_walk_config("push", 1.0, 1.0, seed=7, randomised=True)
    assert (
        0.08 <= make_walk_config("friction", 1, 1, seed=7, randomised=True).plant.friction <= 0.15
    )
    for push in pushed.pushes:
        assert 60.0 <= np.linalg.norm(push.force) <= 100.0


def test_nominal_push_is_lateral():
    config = make_walk_config("push", 1.0, 1.0)
    force = np.array(config.pushes[0].force)
    assert force[0] == pytest.approx(0.0, abs=1e-9)
    assert force[1] == pytest.approx(80.0)
    assert config.pushes[0].duration * np.linalg.norm(force) == pytest.approx(8.0)


@pytest.mark.parametrize(
    ("kwargs", "pattern"),
    [
        ({"scenario": "wind"}, r"unknown scenario 'wind'; valid scenarios: \['none', 'push'"),
        ({"beta": -1.0}, r"beta must be a number in \[0, 1000\]"),
        ({"beta": 1000.5}, r"beta must be a number in \[0, 1000\]"),
        ({"gamma": math.nan}, r"gamma must be a number in \[0, 1000\]"),
    ],
)
def test_bad_scenario_arguments(kwargs, pattern):
    args = {"scenario": "push", "beta": 1.0, "gamma": 1.0} | kwargs
    with pytest.raises(ConfigError, match=pattern):
        make_walk_config(args["scenario"], args["beta"], args["gamma"])


def test_yaml_round_trip_and_unknown_key(tmp_path):
    path = tmp_path / "experiment.yaml"
    path.write_text(yaml_dump_typed(ExperimentConfig()))
    loaded = load_experiment(path)
    assert loaded.scenarios.push.pushes.magnitude == 80.0
    bad = tmp_path / "bad.yaml"
    bad.write_text("walk:\n  duration: 3.0\nscenarios:\n  push:\n    strength: 2\n")
    with pytest.raises(ConfigError, match="strength"):
        load_experiment(bad)


def test_yaml_value_out_of_range_is_caught_after_loading(tmp_path):
    path = tmp_path / "experiment.yaml"
    path.write_text("walk:\n  duration: -1.0\n")
    with pytest.raises(ConfigError, match="duration must be a finite number > 0 s"):
        load_experiment(path)


def test_push_on_a_body_that_does_not_exist():
    config = WalkConfig(duration=0.5, pushes=[Push(body="tail")])
    with pytest.raises(
        ModelError, match=r"Push body 'tail' not found\. Valid names are: \[.*torso"
    ):
        build_walking_diagram(config)
