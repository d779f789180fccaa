"""The PatternGenerator LeafSystem, its config and the WalkingPlan contract."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydrake.common.yaml import yaml_load_typed
from pydrake.systems.analysis import Simulator

from rwalk_drake.common.errors import ConfigError, PlannerError
from rwalk_drake.planning.config import PatternGeneratorConfig
from rwalk_drake.planning.pattern_generator import PatternGenerator
from rwalk_drake.planning.walking_plan import WalkingPlan


def test_config_loads_from_yaml_and_rejects_unknown_keys():
    c = yaml_load_typed(
        schema=PatternGeneratorConfig,
        data="beta: 400.11\ngamma: 1.71\ncom_height: 0.76\nosqp: {eps_abs: 1.0e-5}\n",
    )
    c.validate()
    assert (c.beta, c.gamma, c.com_height, c.osqp.eps_abs) == (400.11, 1.71, 0.76, 1e-5)
    with pytest.raises(RuntimeError, match="unknown"):
        yaml_load_typed(schema=PatternGeneratorConfig, data="betta: 1.0\n")


@pytest.mark.parametrize(
    "field, value, error, match",
    [
        ("beta", -1.0, ConfigError, r"beta must be in \[0, 1e\+06\]"),
        ("gamma", float("nan"), ConfigError, "gamma must be in"),
        ("sampling_period", 0.0, ConfigError, r"sampling_period must be in \(0, 1\]"),
        ("sampling_period", -0.1, ConfigError, "sampling_period"),
        ("horizon_samples", 0, ConfigError, r"horizon_samples must be an integer in \[2, 200\]"),
        ("friction_cone", "cone", ConfigError, r"Valid values are: \['pyramid', 'octagon'\]"),
        ("desired_velocity", [1.0, 0.0, 0.0], PlannerError, "outside reach_polygon"),
        ("desired_velocity", [0.2, 0.0, 0.1], ConfigError, "yaw rate"),
        ("step_period", 0.75, ConfigError, "multiple of sampling_period"),
    ],
)
def test_bad_config_raises_the_package_error(field, value, error, match):
    c = PatternGeneratorConfig()
    setattr(c, field, value)
    with pytest.raises(error, match=match):
        c.validate()
    with pytest.raises(error, match=match):
        PatternGenerator(c)


def test_ports_and_periodic_update():
    c = PatternGeneratorConfig().validated()
    pg = PatternGenerator(c)
    assert pg.num_input_ports() == 1 and pg.num_output_ports() == 1
    assert pg.get_com_state_input_port().get_name() == "com_state"
    assert pg.get_com_state_input_port().size() == 6
    assert pg.get_walking_plan_output_port().get_name() == "walking_plan"
    assert pg.GetInputPort("com_state") is not None
    # Periodic update every T from t = 0 (plus one at initialization).
    sim = Simulator(pg)
    ctx = sim.get_mutable_context()
    pg.get_com_state_input_port().FixValue(ctx, _standing_com_state())
    sim.AdvanceTo(0.55)
    assert pg.replan_count(ctx) == 1 + 6
    assert pg.plan(ctx).start_time == pytest.approx(0.5)
    open_loop = PatternGenerator(c, open_loop=True)
    assert open_loop.num_input_ports() == 0
    with pytest.raises(PlannerError, match="no com_state"):
        open_loop.get_com_state_input_port()


def _standing_com_state(x=0.0, y=0.0, vx=0.0, vy=0.0):
    return np.array([x, y, 0.78, vx, vy, 0.0])


def test_closed_loop_plan_follows_the_measured_state():
    c = PatternGeneratorConfig().validated()
    pg = PatternGenerator(c)
    sim = Simulator(pg)
    ctx = sim.get_mutable_context()
    pg.get_com_state_input_port().FixValue(ctx, _standing_com_state())
    sim.Initialize()
    sim.AdvanceTo(0.25)
    assert pg.replan_count(ctx) == 4  # initialization + t = 0, 0.1, 0.2
    assert pg.failure_count(ctx) == 0
    measured = _standing_com_state(x=0.01, y=-0.005, vx=0.02)
    pg.get_com_state_input_port().FixValue(ctx, measured)  # FixValue again, never a kept handle
    sim.AdvanceTo(0.35)
    plan = pg.get_walking_plan_output_port().Eval(ctx)
    assert isinstance(plan, WalkingPlan)
    assert plan.converged and plan.start_time == pytest.approx(0.3)
    t0 = plan.start_time
    np.testing.assert_allclose(plan.com_position(t0), [0.01, -0.005, c.com_height], atol=1e-12)
    np.testing.assert_allclose(plan.com_velocity(t0), [0.02, 0.0, 0.0], atol=1e-12)
    # The plan is evaluable over the next 0.2 s and beyond, consistently.
    for t in np.linspace(t0, t0 + 1.5, 31):
        eps = 1e-6
        v_fd = (plan.com_position(t + eps) - plan.com_position(t - eps)) / (2 * eps)
        a_fd = (plan.com_velocity(t + eps) - plan.com_velocity(t - eps)) / (2 * eps)
        np.testing.assert_allclose(v_fd, plan.com_velocity(t), atol=1e-6)
        np.testing.assert_allclose(a_fd, plan.com_acceleration(t), atol=1e-5)
        zmp = plan.zmp(t)
        expect = plan.com_position(t)[:2] - c.com_height / c.gravity * plan.com_acceleration(t)[:2]
        np.testing.assert_allclose(zmp[:2], expect, atol=1e-12)
        np.testing.assert_allclose(plan.rcof(t), plan.com_acceleration(t)[:2] / c.gravity)
        for side in ("left", "right"):
            pose = plan.foot_pose(side, t)
            assert pose.translation()[2] >= 0.0
            p_fd = (plan.foot_position(side, t + eps) - plan.foot_position(side, t - eps)) / (
                2 * eps
            )
            np.testing.assert_allclose(p_fd, plan.foot_velocity(side, t), atol=1e-5)
            if plan.contact(side, t):
                assert plan.foot_position(side, t)[2] == 0.0
    assert plan.support(0.5) == "double"  # initial double support: 0 .. 0.9 s
    assert plan.support(1.0) == "right"  # first swing is the left foot
    assert plan.next_touchdown_time(0.5) == pytest.approx(1.6)


def test_forced_failure_keeps_the_previous_plan_and_counts():
    c = PatternGeneratorConfig(infeasible_fallback=[]).validated()
    pg = PatternGenerator(c)
    sim = Simulator(pg)
    ctx = sim.get_mutable_context()
    pg.get_com_state_input_port().FixValue(ctx, _standing_com_state())
    sim.AdvanceTo(0.15)
    before = pg.plan(ctx)
    assert pg.failure_count(ctx) == 0
    # A 3 m/s sideways velocity cannot be caught inside the reach: infeasible.
    pg.get_com_state_input_port().FixValue(ctx, _standing_com_state(vy=3.0))
    sim.AdvanceTo(0.25)
    assert pg.failure_count(ctx) == 1
    after = pg.get_walking_plan_output_port().Eval(ctx)
    assert not after.converged
    assert after.start_time == pytest.approx(0.2)
    for t in (0.2, 0.3, 0.5):
        np.testing.assert_allclose(after.com_position(t), before.com_position(t), atol=1e-12)
    # Recovers once the measurement is sensible again.
    pg.get_com_state_input_port().FixValue(ctx, _standing_com_state())
    sim.AdvanceTo(0.35)
    assert pg.failure_count(ctx) == 1
    assert pg.plan(ctx).converged


def test_infeasible_measurement_falls_back_toward_the_prediction():
    c = PatternGeneratorConfig().validated()
    assert c.infeasible_fallback == [0.5, 0.0]
    pg = PatternGenerator(c)
    sim = Simulator(pg)
    ctx = sim.get_mutable_context()
    pg.get_com_state_input_port().FixValue(ctx, _standing_com_state())
    sim.AdvanceTo(0.15)
    pg.get_com_state_input_port().FixValue(ctx, _standing_com_state(vy=3.0))
    sim.AdvanceTo(0.25)
    assert pg.failure_count(ctx) == 0
    assert pg.fallback_count(ctx) == 1
    plan = pg.plan(ctx)
    assert plan.converged and plan.start_time == pytest.approx(0.2)
    # Planned from a state between the prediction and the measurement: its
    # initial velocity is below the measured 3 m/s.
    assert abs(plan.com_velocity(0.2)[1]) < 3.0


def test_bad_fallback_weights():
    with pytest.raises(ConfigError, match="infeasible_fallback"):
        PatternGeneratorConfig(infeasible_fallback=[1.0]).validate()


def test_open_loop_walk_makes_ten_steps():
    c = PatternGeneratorConfig().validated()
    pg = PatternGenerator(c, open_loop=True)
    sim = Simulator(pg)
    sim.AdvanceTo(9.0)
    ctx = sim.get_context()
    assert pg.failure_count(ctx) == 0
    plan = pg.plan(ctx)
    landed = [f for f in plan.footsteps if f.touchdown_time <= 9.0]
    assert landed[-1].index == 10
    assert plan.com_velocity(9.0)[0] == pytest.approx(0.3, abs=0.1)


def test_standing_plan():
    plan = WalkingPlan.standing([0.0, 0.0], [0.0, 0.095], [0.0, -0.095], com_height=0.78)
    for t in (0.0, 1.0, 100.0):
        assert plan.support(t) == "double"
        assert plan.contact("left", t) and plan.contact("right", t)
        np.testing.assert_allclose(plan.com_position(t), [0.0, 0.0, 0.78])
        np.testing.assert_allclose(plan.com_velocity(t), 0.0)
        np.testing.assert_allclose(plan.foot_position("left", t), [0.0, 0.095, 0.0])
        np.testing.assert_allclose(plan.zmp(t), 0.0)
    assert math.isinf(plan.next_touchdown_time(0.0))
    with pytest.raises(PlannerError, match="Valid values are"):
        plan.foot_pose("middle", 0.0)


def test_swing_foot_is_smooth_with_the_apex_height():
    c = PatternGeneratorConfig(swing_apex_height=0.05).validated()
    pg = PatternGenerator(c, open_loop=True)
    sim = Simulator(pg)
    sim.AdvanceTo(1.0)
    plan = pg.plan(sim.get_context())
    t_lift, t_land = plan.gait.swing_interval(0)
    for t in (t_lift, t_land):
        np.testing.assert_allclose(plan.foot_velocity("left", t), 0.0, atol=1e-12)
    mid = 0.5 * (t_lift + t_land)
    assert plan.foot_position("left", mid)[2] == pytest.approx(0.05)
    assert not plan.contact("left", mid) and plan.support(mid) == "right"
    np.testing.assert_allclose(plan.foot_position("left", t_land)[:2], plan.footstep(1).xy)
