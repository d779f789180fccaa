"""Scenarios: their parameters, seeded randomisation, and bad input."""

import math

import numpy as np
import pytest
from pydrake.common.yaml import yaml_dump_typed

from rwalk_drake.common.errors import ConfigError, ModelError
from rwalk_drake.experiment.scenarios import (
    PAPER_SCENARIOS,
    SCENARIOS,
    ExperimentConfig,
    load_experiment,
    make_walk_config,
    packaged_scenarios,
)
from rwalk_drake.sim.diagram import WalkConfig, build_walking_diagram
from rwalk_drake.sim.push_disturbance import Push


def test_the_four_cases():
    assert SCENARIOS == ("none", "push", "friction", "push_friction", "model_error")
    assert PAPER_SCENARIOS == SCENARIOS[:4]
    none = make_walk_config("none", 1.0, 1.0)
    assert none.pushes == [] and none.plant.friction == none.nominal_friction
    push = make_walk_config("push", 1.0, 1.0)
    assert len(push.pushes) == 2 and push.plant.friction == push.nominal_friction
    friction = make_walk_config("friction", 1.0, 1.0)
    assert friction.pushes == [] and friction.plant.friction < friction.nominal_friction
    both = make_walk_config("push_friction", 400.0, 2.0)
    assert len(both.pushes) == 2 and both.plant.friction < both.nominal_friction
    assert both.pattern_generator.beta == 400.0 and both.pattern_generator.gamma == 2.0


def test_which_scenarios_disturb():
    disturbs = {name: case.disturbs() for name, case in packaged_scenarios().items()}
    assert disturbs == {
        "none": False,
        "push": True,
        "friction": True,
        "push_friction": True,
        "model_error": True,
    }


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
        assert 84.0 <= np.linalg.norm(push.force) <= 140.0


def test_nominal_push_is_lateral():
    config = make_walk_config("push", 1.0, 1.0)
    force = np.array(config.pushes[0].force)
    assert force[0] == pytest.approx(0.0, abs=1e-9)
    assert force[1] == pytest.approx(112.0)
    assert config.pushes[0].duration * np.linalg.norm(force) == pytest.approx(11.2)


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
    assert loaded.scenarios["push"].pushes.magnitude == 112.0
    assert loaded == ExperimentConfig()
    bad = tmp_path / "bad.yaml"
    bad.write_text("walk:\n  duration: 3.0\nscenarios:\n  push:\n    strength: 2\n")
    with pytest.raises(
        ConfigError, match=r"unknown key 'strength' in scenarios\.push; valid keys are: \["
    ):
        load_experiment(bad)


def test_the_packaged_scenarios_are_package_data():
    assert set(packaged_scenarios()) == set(SCENARIOS)
    both = packaged_scenarios()["push_friction"]
    assert both.pushes.magnitude == 50.0 and both.low_friction == 0.15
    assert all(case.description for case in packaged_scenarios().values())
    # A fresh copy each time: changing one does not change the package's.
    packaged_scenarios()["push"].pushes.magnitude = 1.0
    assert packaged_scenarios()["push"].pushes.magnitude == 112.0


def test_a_new_scenario_is_a_yaml_entry(tmp_path):
    path = tmp_path / "experiment.yaml"
    path.write_text(
        "scenarios:\n"
        "  gentle_push:\n"
        "    description: one small push\n"
        "    push: true\n"
        "    pushes: {times: [0.1], magnitude: 10.0}\n"
    )
    experiment = load_experiment(path)
    assert list(experiment.scenarios) == [*SCENARIOS, "gentle_push"]
    config = make_walk_config(
        "gentle_push", 1.0, 1.0, base=experiment.walk, scenarios=experiment.scenarios
    )
    assert [p.start for p in config.pushes] == [0.1]
    assert np.linalg.norm(config.pushes[0].force) == pytest.approx(10.0)
    with pytest.raises(ConfigError, match=r"unknown scenario 'gentle_push'; valid scenarios"):
        make_walk_config("gentle_push", 1.0, 1.0)  # Not a packaged one.


def test_overrides_are_layered_in_order_over_the_file(tmp_path):
    path = tmp_path / "experiment.yaml"
    path.write_text("walk:\n  duration: 7.0\n  seed: 3\n")
    config = load_experiment(
        path,
        [
            "walk: {duration: 3}",
            "walk: {duration: 2, pattern_generator: {beta: 5}}",
            "scenarios: {push: {pushes: {magnitude: 20}}}",
        ],
    )
    assert config.walk.duration == 2.0
    assert config.walk.seed == 3  # From the file, untouched by the overrides.
    assert config.walk.pattern_generator.beta == 5.0
    assert config.walk.pattern_generator.gamma == 1.0
    assert config.scenarios["push"].pushes.magnitude == 20.0
    assert config.scenarios["push"].push  # Merged into the packaged entry, not replacing it.
    assert load_experiment(None, ["walk: {duration: 4}"]).walk.duration == 4.0


@pytest.mark.parametrize(
    ("text", "pattern"),
    [
        (
            "walk: [1,2",
            r"^config file '.*' is not valid YAML: expected ',' or '\]'.*\(line 2, column 1\)$",
        ),
        (
            'walk: {duration: "ten"}',
            r"^config file '.*': walk\.duration must be a number; got 'ten'$",
        ),
        ("walk: {seed: 1.5}", r"walk\.seed must be an integer; got 1\.5"),
        ("walk: {pushes: 3}", r"walk\.pushes must be a list; got 3"),
        ("walk: {durations: 3}", r"unknown key 'durations' in walk; valid keys are: \['scenario'"),
        ("[1, 2]", r"the document must be a mapping with keys among \['walk', 'scenarios'\]"),
        (
            "scenarios: {push: {low_friction: -1}}",
            r"scenario 'push': low_friction must be a finite",
        ),
    ],
)
def test_bad_yaml_is_one_config_error_naming_the_field(tmp_path, text, pattern):
    path = tmp_path / "experiment.yaml"
    path.write_text(text + "\n")
    with pytest.raises(ConfigError, match=pattern) as caught:
        load_experiment(path)
    assert "\n" not in str(caught.value)


def test_a_bad_override_is_named():
    with pytest.raises(ConfigError, match=r"^--set 'walk: \{duration: ten\}': walk\.duration must"):
        load_experiment(None, ["walk: {duration: 3}", "walk: {duration: ten}"])
    with pytest.raises(ConfigError, match=r"config file 'missing\.yaml' not found"):
        load_experiment("missing.yaml")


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
