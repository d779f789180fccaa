"""The walking diagram: its structure, a short closed-loop walk, and its metrics."""

import collections
import dataclasses
import json

import numpy as np
import pytest

from rwalk_drake.control.ilqg_controller import IlqgControllerConfig
from rwalk_drake.control.tracking_cost import WholeBodyCostConfig
from rwalk_drake.ilqg import IlqgSettings
from rwalk_drake.planning.config import PatternGeneratorConfig
from rwalk_drake.sim.diagram import WalkConfig, build_walking_diagram
from rwalk_drake.sim.objective import objective, samples_in
from rwalk_drake.sim.push_disturbance import Push
from rwalk_drake.sim.rollout import METRICS_KEYS, ROLLOUT_ARRAYS, compute_metrics, run_rollout


def test_diagram_structure():
    walking = build_walking_diagram(WalkConfig(duration=1.0))
    diagram = walking.diagram
    names = {system.get_name() for system in diagram.GetSystems()}
    for expected in (
        "plant",
        "scene_graph",
        "pattern_generator",
        "ilqg_controller",
        "com_kinematics",
        "plan_sampler",
        "state_log",
        "plan_log",
        "torque_log",
    ):
        assert expected in names, names
    assert walking.plant.num_velocities() == 27
    assert walking.plant.num_positions() == 28
    connections = {
        (src.get_name(), src.get_output_port(out).get_name(), dst.get_name(),
         dst.get_input_port(inp).get_name())
        for (dst, inp), (src, out) in diagram.connection_map().items()
    }  # fmt: skip
    for connection in (
        ("plant", "state", "com_kinematics", "state"),
        ("com_kinematics", "com_state", "pattern_generator", "com_state"),
        ("pattern_generator", "walking_plan", "ilqg_controller", "walking_plan"),
        ("pattern_generator", "walking_plan", "plan_sampler", "walking_plan"),
        ("plant", "state", "ilqg_controller", "state"),
        ("ilqg_controller", "actuation", "plant", "actuation"),
        ("plant", "state", "state_log", "data"),
    ):
        assert connection in connections, sorted(connections)
    assert walking.controller.get_actuation_output_port().size() == 21
    assert walking.pattern_generator.get_com_state_input_port().size() == 6


def test_a_rollout_validates_its_configuration_where_it_enters(monkeypatch):
    counts: collections.Counter[str] = collections.Counter()
    for cls in (
        WalkConfig, IlqgControllerConfig, IlqgSettings, WholeBodyCostConfig,
        PatternGeneratorConfig, Push,
    ):  # fmt: skip
        original = cls.validate

        def counted(self, *args, _original=original, _name=cls.__name__, **kwargs):
            counts[_name] += 1
            return _original(self, *args, **kwargs)

        monkeypatch.setattr(cls, "validate", counted)
    config = WalkConfig(duration=0.05, pushes=[Push(start=0.0, duration=0.02)])
    rollout = run_rollout(config)
    assert rollout.metrics["sim_time_s"] == pytest.approx(0.05)
    # Once, by run_rollout, with everything nested in it (the controller's two
    # solver settings among them), and not again in the MPC solves; the pattern
    # generator's configuration once more where the robot's numbers are filled in.
    assert counts == {
        "WalkConfig": 1,
        "IlqgControllerConfig": 1,
        "IlqgSettings": 2,
        "WholeBodyCostConfig": 1,
        "PatternGeneratorConfig": 2,
        "Push": 1,
    }


@pytest.fixture(scope="module")
def short_walk(tmp_path_factory):
    config = WalkConfig(duration=3.0)
    rollout = run_rollout(config)
    out = tmp_path_factory.mktemp("walk")
    rollout.save(out)
    return config, rollout, out


@pytest.mark.slow
def test_a_short_walk_stays_up_steps_and_moves_forward(short_walk):
    _, rollout, _ = short_walk
    m = rollout.metrics
    assert not rollout.fell, rollout.fall_reason
    assert m["steps"] >= 2
    assert m["distance_m"] >= 0.3
    assert m["pelvis_height_min_m"] > 0.7
    assert m["footstep_error_max_m"] < 0.03
    assert m["qp_failures"] == 0


@pytest.mark.slow
def test_metrics_json_agrees_with_the_arrays(short_walk):
    config, _, out = short_walk
    metrics = json.loads((out / "metrics.json").read_text())
    arrays = dict(np.load(out / "rollout.npz"))
    assert set(ROLLOUT_ARRAYS) == set(arrays)
    for key in METRICS_KEYS:
        assert key in metrics, key
    # Distance, steps and RMSE recomputed from the arrays.
    com = arrays["com_position"]
    assert metrics["distance_m"] == pytest.approx(com[-1, 0] - com[0, 0])
    assert metrics["steps"] == len(arrays["touchdown_time"])
    assert metrics["steps_planned"] == len(arrays["footstep_index"])
    assert metrics["steps"] >= metrics["steps_planned"] - 1
    lags = arrays["touchdown_time"] - arrays["touchdown_planned_time"]
    assert metrics["touchdown_lag_median_s"] == pytest.approx(np.nanmedian(lags))
    assert metrics["touchdown_lag_max_s"] == pytest.approx(np.nanmax(np.abs(lags)))
    assert arrays["q"].shape == (arrays["time"].size, 28)
    assert arrays["v"].shape == (arrays["time"].size, 27)
    first_touchdown = arrays["footstep_time"][0]
    after = arrays["time"] > first_touchdown
    error = arrays["com_velocity"][after, :2] - arrays["desired_velocity"]
    assert metrics["velocity_rmse_mps"] == pytest.approx(np.sqrt(np.mean(np.sum(error**2, axis=1))))
    assert metrics["com_height_final_m"] == pytest.approx(com[-1, 2])
    again = compute_metrics(arrays, first_touchdown)
    assert again["distance_m"] == pytest.approx(metrics["distance_m"])
    # J by hand: the velocity samples every 0.01 s, no fall, so no penalty
    # while the CoM height stays within the threshold.
    period = config.objective.sample_period
    n = samples_in(config.duration, period)
    t = arrays["time"]
    idx = [int(np.argmin(np.abs(t - period * (i + 1)))) for i in range(n)]
    v = arrays["com_velocity"][idx, :2]
    by_hand = float(np.sum((v - arrays["desired_velocity"]) ** 2))
    assert metrics["cost"] == pytest.approx(by_hand, rel=1e-9)
    assert objective(v, arrays["desired_velocity"], com[-1, 2], False, n, config.objective, 0.78)[
        "cost"
    ] == pytest.approx(by_hand)


@pytest.mark.slow
def test_stopping_at_a_fall_gives_the_same_j_as_simulating_on():
    pushes = [Push(body="torso", start=0.1, duration=0.2, force=[0.0, 800.0, 0.0])]
    config = WalkConfig(duration=0.8, pushes=pushes)
    stopped = run_rollout(config, stop_on_fall=True)
    went_on = run_rollout(config, stop_on_fall=False)
    assert stopped.fell and went_on.fell
    assert stopped.metrics["sim_time_s"] < went_on.metrics["sim_time_s"] == pytest.approx(0.8)
    assert stopped.fall_reason == went_on.fall_reason
    assert stopped.cost == pytest.approx(went_on.cost, rel=1e-9)
    assert stopped.metrics["cost_penalty"] == pytest.approx(1000.0 * (0.78 - 0.1), rel=1e-3)


def test_metrics_name_delta_only_when_it_is_set():
    unset = run_rollout(WalkConfig(duration=0.02))
    assert "delta" not in unset.metrics
    config = WalkConfig(duration=0.02)
    config.pattern_generator = dataclasses.replace(config.pattern_generator, delta=5.0)
    assert run_rollout(config).metrics["delta"] == 5.0
