"""The iLQG controller's contract as a Drake LeafSystem.

Ports, the start-up solve and one periodic update from the standing state with
FixValue'd inputs, torque limits, a NaN state, and configuration errors. The
controller runs alone in a Simulator (``Simulator(controller, context)``): its
inputs are fixed in the context, ``Initialize()`` runs the start-up solve
(about 1 s), and ``AdvanceTo`` past a multiple of the control period runs the
periodic update (Drake processes an update at time t when it steps from t).
Each FixValue is made afresh: a kept handle dangles after the next FixValue.
"""

from __future__ import annotations

import dataclasses
import pickle

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import PortDataType
from threadpoolctl import threadpool_info, threadpool_limits

from rwalk_drake.common.errors import ConfigError
from rwalk_drake.control import ilqg_controller
from rwalk_drake.control.floating_base_state_space import FloatingBaseStateSpace
from rwalk_drake.control.ilqg_controller import (
    STATUS_CODES,
    ControllerMemory,
    IlqgController,
    IlqgControllerConfig,
    SolverStatistics,
    solve_time_statistics,
)
from rwalk_drake.control.standing_reference import StandingReference
from rwalk_drake.control.tracking_cost import WholeBodyCostConfig
from rwalk_drake.control.whole_body_problem import RelinearizationConfig
from rwalk_drake.ilqg import IlqgSettings

GOOD_STATUSES = {"converged", "max_iterations"}


@pytest.fixture(scope="module")
def controller() -> IlqgController:
    return IlqgController()


def standing_state(controller: IlqgController) -> np.ndarray:
    model = controller.model
    return np.concatenate([model.humanoid.standing_positions(), np.zeros(model.nv)])


def simulator_with_inputs(controller: IlqgController, x: np.ndarray) -> Simulator:
    """A Simulator of the controller alone, inputs fixed, not yet initialised."""
    context = controller.CreateDefaultContext()
    controller.get_state_input_port().FixValue(context, x)
    controller.get_walking_plan_input_port().FixValue(context, controller.standing_reference())
    return Simulator(controller, context)


def actuation(controller: IlqgController, simulator: Simulator) -> np.ndarray:
    return np.array(controller.get_actuation_output_port().Eval(simulator.get_context()))


def assert_torques_within_limits(controller: IlqgController, u: np.ndarray) -> None:
    limit = controller.model.humanoid.effort_limit
    assert u.shape == (21,)
    assert np.all(np.isfinite(u)), f"non-finite torques: {u}"
    excess = np.abs(u) - limit
    assert excess.max() <= 1e-9, f"torque limit exceeded by {excess.max():.3g} N m: {u}"


@pytest.fixture(scope="module")
def initialized(controller):
    """The controller after its start-up solve from the standing state (read only)."""
    simulator = simulator_with_inputs(controller, standing_state(controller))
    simulator.Initialize()
    return simulator


# -- ports --------------------------------------------------------------------


def statistics(controller: IlqgController, context) -> SolverStatistics:
    return SolverStatistics(np.array(controller.get_solver_statistics_output_port().Eval(context)))


def test_ports(controller):
    assert controller.num_input_ports() == 2
    assert controller.num_output_ports() == 2
    stats = controller.get_solver_statistics_output_port()
    assert (stats.get_name(), stats.size()) == ("solver_statistics", 7)
    assert controller.GetOutputPort("solver_statistics").get_index() == stats.get_index()
    state = controller.get_state_input_port()
    plan = controller.get_walking_plan_input_port()
    out = controller.get_actuation_output_port()
    assert (state.get_name(), state.size(), state.get_data_type()) == (
        "state",
        55,
        PortDataType.kVectorValued,
    )
    assert (plan.get_name(), plan.get_data_type()) == ("walking_plan", PortDataType.kAbstractValued)
    assert (out.get_name(), out.size(), out.get_data_type()) == (
        "actuation",
        21,
        PortDataType.kVectorValued,
    )
    assert controller.GetInputPort("state").get_index() == state.get_index()
    assert controller.GetInputPort("walking_plan").get_index() == plan.get_index()
    assert controller.GetOutputPort("actuation").get_index() == out.get_index()
    assert controller.control_period == pytest.approx(0.01)
    # The plan port's model value is the standing reference.
    assert isinstance(plan.Allocate().get_value(), StandingReference)


def test_no_policy_before_initialisation_gives_zero_torques(controller):
    context = controller.CreateDefaultContext()
    controller.get_state_input_port().FixValue(context, standing_state(controller))
    assert controller.memory(context).policy is None
    u = controller.get_actuation_output_port().Eval(context)
    np.testing.assert_array_equal(u, np.zeros(21))


# -- solves -------------------------------------------------------------------


def test_startup_solve_from_standing_gives_finite_torques_within_limits(controller, initialized):
    memory = controller.memory(initialized.get_context())
    assert isinstance(memory, ControllerMemory)
    assert (memory.solves, memory.failures) == (1, 0)
    assert memory.last_status in GOOD_STATUSES, memory.last_status
    assert memory.policy is not None and memory.policy.t0 == 0.0
    u = actuation(controller, initialized)
    assert_torques_within_limits(controller, u)
    # Standing needs torque at the knees (in actuator order, by name).
    humanoid = controller.model.humanoid
    for side in ("left", "right"):
        knee = u[humanoid.actuator_index(f"{side}_knee")]
        assert abs(knee) > 1.0, f"{side} knee torque {knee:.3g} N m: not holding the weight"
    # Symmetric pose and plan, symmetric sagittal torques.
    for joint in ("hip_y", "knee", "ankle_y"):
        left = u[humanoid.actuator_index(f"left_{joint}")]
        right = u[humanoid.actuator_index(f"right_{joint}")]
        assert left == pytest.approx(right, abs=1e-3 + 1e-3 * abs(left)), joint


def test_one_periodic_update_from_standing():
    # A controller of its own, so that this test's solve count does not depend
    # on the module fixture's.
    controller = IlqgController()
    simulator = simulator_with_inputs(controller, standing_state(controller))
    simulator.Initialize()
    simulator.AdvanceTo(0.015)  # the update at t = 0.01
    memory = controller.memory(simulator.get_context())
    assert (memory.solves, memory.failures) == (2, 0)
    assert memory.last_status in GOOD_STATUSES, memory.last_status
    assert memory.policy.t0 == pytest.approx(0.01)
    assert_torques_within_limits(controller, actuation(controller, simulator))
    stats = statistics(controller, simulator.get_context())
    assert (stats.solves, stats.failures) == (2, 0)
    assert stats.status in {STATUS_CODES[s] for s in GOOD_STATUSES}
    assert stats.status == STATUS_CODES[memory.last_status]
    assert 0.0 < stats.solve_seconds < 60.0
    assert stats.iterations == 1  # one MPC iteration
    assert stats.regularisation == memory.regularisation
    assert 0 <= stats.jacobians <= 20  # the Jacobian library may serve every knot
    # The metrics merge repeated rows of one solve and leave out the start-up one.
    startup = [1.0, 0.0, 0.5, 8.0, 0.0, 1e-3, 20.0]
    rows = np.array([[np.nan] * 7, startup, startup, stats[:], stats[:]])
    figures = solve_time_statistics(rows)
    assert figures["controller_step_ms_median"] == pytest.approx(1e3 * stats.solve_seconds)
    assert figures["controller_step_ms_p95"] == pytest.approx(1e3 * stats.solve_seconds)
    assert figures["controller_failures"] == 0
    assert solve_time_statistics(rows[:3])["controller_step_ms_median"] == pytest.approx(500.0)


def _blas_threads() -> set[int]:
    return {i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"}


def test_updates_run_on_one_blas_thread_and_leave_the_callers_limit(controller, monkeypatch):
    """A script that never limited BLAS gets the command line's single-threaded solves."""
    seen: list[set[int]] = []
    original = ilqg_controller.solve

    def recording_solve(*args, **kwargs):
        seen.append(_blas_threads())
        return original(*args, **kwargs)

    monkeypatch.setattr(ilqg_controller, "solve", recording_solve)
    with threadpool_limits(limits=2, user_api="blas"):
        assert _blas_threads() == {2}
        simulator = simulator_with_inputs(controller, standing_state(controller))
        simulator.Initialize()
        simulator.AdvanceTo(0.015)  # the update at t = 0.01
        assert seen == [{1}, {1}]  # the start-up solve and one update
        assert _blas_threads() == {2}


def test_startup_solve_is_deterministic(controller, initialized):
    again = simulator_with_inputs(controller, standing_state(controller))
    again.Initialize()
    np.testing.assert_array_equal(actuation(controller, again), actuation(controller, initialized))


def test_torques_are_clipped_to_the_limits_far_from_the_plan(controller, initialized):
    context = initialized.get_context().Clone()
    x = standing_state(controller)
    x[controller.model.nq :] = 5.0  # every velocity 5 rad/s or m/s: huge feedback
    controller.get_state_input_port().FixValue(context, x)
    u = np.array(controller.get_actuation_output_port().Eval(context))
    assert_torques_within_limits(controller, u)
    limit = controller.model.humanoid.effort_limit
    assert np.any(np.abs(u) >= limit - 1e-9), "expected some torques at their limit"


def test_contexts_do_not_share_the_controller_memory(controller, initialized):
    fresh = controller.CreateDefaultContext()
    memory = controller.memory(fresh)
    assert memory.solves == 0
    assert np.all(np.isnan(statistics(controller, fresh)[:])), "a fresh context has statistics"
    assert not memory.cache.entries, "a fresh context has cached Jacobians"


# -- the control law -------------------------------------------------------------


def old_interpolating_law(controller, policy, x, t):
    """The law ``IlqgController._calc_actuation`` ran before the policy owned it."""
    model = controller.model
    i = policy.knot_index(t)
    s = min(max((t - policy.t0) / policy.dt - i, 0.0), 1.0)
    if not np.all(np.isfinite(x)):
        return np.clip(policy.us[i], policy.u_min, policy.u_max)
    x_ref = policy.xs[i]
    if s > 0.0:
        x_ref = model.integrate(x_ref, s * model.difference(x_ref, policy.xs[i + 1]))
    u = policy.us[i] + policy.gains[i] @ model.difference(x_ref, x)
    if not np.all(np.isfinite(u)):
        u = policy.us[i]
    return np.clip(u, policy.u_min, policy.u_max)


def test_the_policy_runs_the_interpolating_law_and_pickles(controller, initialized):
    context = initialized.get_context().Clone()
    policy = controller.memory(context).policy
    assert policy.state_space == FloatingBaseStateSpace(28, 27)
    # No model, plan or cache inside: a few hundred kB of arrays, and it pickles.
    copy = pickle.loads(pickle.dumps(policy))
    rng = np.random.default_rng(5)
    x = standing_state(controller)
    x[7:28] += 0.02 * rng.normal(size=21)  # joint angles
    x[28:] += 0.1 * rng.normal(size=27)
    for t in (0.0, 0.004, 0.0099, 0.013):
        expected = old_interpolating_law(controller, policy, x, t)
        np.testing.assert_array_equal(policy.action(x, t), expected)
        np.testing.assert_array_equal(copy.action(x, t), expected)
    # The output port runs exactly that law.
    context.SetTime(0.004)
    controller.get_state_input_port().FixValue(context, x)
    np.testing.assert_array_equal(
        controller.get_actuation_output_port().Eval(context), policy.action(x, 0.004)
    )
    # Interpolation lands on the knots at s = 0 and s = 1 (the quaternion normalised).
    np.testing.assert_allclose(policy.reference_state(0.0), policy.xs[0], atol=1e-12)
    np.testing.assert_allclose(policy.reference_state(0.01), policy.xs[1], atol=1e-12)
    np.testing.assert_allclose(policy.reference_state(0.01 - 1e-13), policy.xs[1], atol=1e-9)


def test_floating_base_state_space_matches_the_model(controller):
    model = controller.model
    space = controller.state_space
    rng = np.random.default_rng(6)
    x = standing_state(controller)
    for _ in range(5):
        dx = 0.3 * rng.normal(size=54)
        y = model.integrate(x, dx)
        np.testing.assert_array_equal(space.integrate(x, dx), y)
        np.testing.assert_array_equal(space.difference(x, y), model.difference(x, y))
        np.testing.assert_allclose(space.difference(x, y), dx, atol=1e-9)


# -- NaN state ----------------------------------------------------------------


def nan_state(controller: IlqgController) -> np.ndarray:
    x = standing_state(controller)
    x[6] = np.nan  # pelvis height
    return x


def test_nan_state_at_startup_counts_a_failure_and_outputs_zero(controller):
    simulator = simulator_with_inputs(controller, nan_state(controller))
    simulator.Initialize()
    memory = controller.memory(simulator.get_context())
    assert (memory.solves, memory.failures, memory.last_status) == (1, 1, "nan_state")
    assert memory.policy is None
    stats = statistics(controller, simulator.get_context())
    assert (stats.solves, stats.failures, stats.status, stats.iterations) == (1, 1, -1, 0)
    np.testing.assert_array_equal(actuation(controller, simulator), np.zeros(21))


def test_nan_state_after_a_good_solve_keeps_the_previous_policy(controller):
    simulator = simulator_with_inputs(controller, standing_state(controller))
    simulator.Initialize()
    context = simulator.get_mutable_context()
    controller.get_state_input_port().FixValue(context, nan_state(controller))
    simulator.AdvanceTo(0.015)  # the update at t = 0.01 sees the NaN state
    memory = controller.memory(simulator.get_context())
    assert (memory.solves, memory.failures, memory.last_status) == (2, 1, "nan_state")
    assert memory.policy is not None
    assert memory.policy.t0 == pytest.approx(0.01)  # previous policy shifted by one knot
    assert_torques_within_limits(controller, actuation(controller, simulator))
    # The state comes back: the next update solves normally again.
    controller.get_state_input_port().FixValue(context, standing_state(controller))
    simulator.AdvanceTo(0.025)
    memory = controller.memory(simulator.get_context())
    assert (memory.solves, memory.failures) == (3, 1)
    assert memory.last_status in GOOD_STATUSES, memory.last_status
    assert_torques_within_limits(controller, actuation(controller, simulator))


# -- configuration ----------------------------------------------------------


@pytest.mark.parametrize(
    ("config", "message"),
    [
        (IlqgControllerConfig(horizon=-1), r"controller\.horizon must be an integer >= 1; got -1"),
        (IlqgControllerConfig(horizon=0), r"controller\.horizon must be an integer >= 1; got 0"),
        (IlqgControllerConfig(horizon=2.5), r"horizon must be an integer >= 1; got 2\.5"),
        (
            IlqgControllerConfig(cost=WholeBodyCostConfig(posture=-1.0)),
            r"controller\.cost\.posture must be a finite number >= 0; got -1\.0",
        ),
        (
            IlqgControllerConfig(cost=WholeBodyCostConfig(com_position=[1.0, -2.0, 1.0])),
            r"controller\.cost\.com_position\[1\] must be a finite number >= 0",
        ),
        (
            IlqgControllerConfig(cost=WholeBodyCostConfig(torque=float("nan"))),
            r"controller\.cost\.torque must be a finite number >= 0",
        ),
        (
            IlqgControllerConfig(relinearization=RelinearizationConfig(max_jacobians=0)),
            r"relinearization\.max_jacobians must be an integer >= 1; got 0",
        ),
        (
            IlqgControllerConfig(
                mpc_solver=IlqgSettings(
                    regularisation_initial=0.0, regularisation_min=1e-9, regularisation_max=1e-7
                )
            ),
            r"controller\.mpc_solver\.regularisation_max must be a finite number >= 1e-06",
        ),
    ],
    ids=["negative-horizon", "zero-horizon", "fractional-horizon", "negative-weight",
         "negative-com-weight", "nan-weight", "no-jacobians", "mpc-cap-below-warm-start"],
)  # fmt: skip
def test_bad_config_raises_config_error(config, message):
    with pytest.raises(ConfigError, match=message):
        IlqgController(config)


def test_config_errors_are_value_errors():
    with pytest.raises(ValueError, match="horizon"):
        IlqgControllerConfig(horizon=-3).validate()
    config = IlqgControllerConfig()
    config.validate()
    assert dataclasses.replace(config, horizon=5).horizon == 5
