"""The MuJoCo internal model: state maps, the step, its Jacobians, the kinematics.

:class:`MujocoWholeBodyModel` works in the controller's coordinates (Drake's
points, the world-frame rotation tangent) on MuJoCo's model. Checked here:

* the conversion of points, velocities and tangent vectors between Drake's and
  MuJoCo's coordinates is exact both ways (and MuJoCo's own velocities of the
  pelvis are Drake's);
* its step is the MJCF's ``mj_step``, equal to the Drake model's to rounding
  without contact (and within tests/robot/test_mjcf_model.py's tolerances with it);
* its A, B (``mjd_transitionFD``, forward differences, mapped) equal central
  differences of its own step in the controller's tangent coordinates;
* its kinematics (CoM, soles, torso, pelvis, their Jacobians) are the Drake
  model's, and its Jacobians the finite differences of its poses;
* the contact mode switches a foot's ground contact off, as in the Drake model;
* the closed loop walks with it (slow).
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

from rwalk_drake.common.errors import ConfigError
from rwalk_drake.control.internal_model import WholeBodyModel, WholeBodyModelConfig
from rwalk_drake.control.model_backends import make_whole_body_model
from rwalk_drake.control.mujoco_model import MujocoWholeBodyModel
from rwalk_drake.sim.diagram import WalkConfig
from rwalk_drake.sim.rollout import run_rollout
from tests.robot.test_mjcf_model import ONE_STEP_TOLERANCE, errors
from tests.support.mjcf_twin import WALKING_TIMES, mujoco_rollout, record_walking

FD_STEP = 1e-6
#: In the air the dynamics are smooth: forward (eps 1e-6) against central
#: differences, measured 4e-6 on entries up to 4.
FREE_FX_TOLERANCE = 4e-5
#: In contact MuJoCo's impedance changes over 1 mm of penetration, so forward
#: differences carry a curvature error: measured 1e-3 to 4e-3 of the largest
#: entry (70-230, the contact's d(v+)/d(pelvis height)).
CONTACT_FX_RELATIVE_TOLERANCE = 2e-2
FU_TOLERANCE = 1e-6  # absolute, on entries up to 0.3 (measured 1e-7)


@pytest.fixture(scope="module")
def mj() -> MujocoWholeBodyModel:
    return make_whole_body_model(WholeBodyModelConfig(backend="mujoco"))


@pytest.fixture(scope="module")
def drake() -> WholeBodyModel:
    return WholeBodyModel()


@pytest.fixture
def mode_reset(mj, drake):
    yield
    mj.set_contact_mode(True, True)
    drake.set_contact_mode(True, True)


def random_state(model, rng, lift: float = 0.0) -> np.ndarray:
    """A state near standing, turned and moving at random, lifted by ``lift`` m.

    The joint angles stay 0.1 rad inside their limits.
    """
    h = model.humanoid
    x = np.concatenate([h.standing_positions(), np.zeros(model.nv)])
    dx = np.concatenate([0.2 * rng.standard_normal(model.nv), rng.standard_normal(model.nv)])
    dx[:3] = rng.uniform(-2.0, 2.0, size=3)  # Large rotations too.
    dx[5] += lift
    x = model.integrate(x, dx)
    index = [j.position_start() for j in h.actuated_joints]
    x[index] = np.clip(x[index], h.position_lower + 0.1, h.position_upper - 0.1)
    return x


def test_factory_and_backend_validation(mj, drake):
    assert isinstance(mj, MujocoWholeBodyModel)
    assert isinstance(make_whole_body_model(), WholeBodyModel)
    with pytest.raises(ConfigError, match=r"backend 'bullet'.*\['drake', 'mujoco'\]"):
        make_whole_body_model(WholeBodyModelConfig(backend="bullet"))
    assert (mj.nq, mj.nv, mj.nu, mj.nx, mj.time_step) == (28, 27, 21, 54, 0.01)
    np.testing.assert_array_equal(mj.u_max, drake.u_max)
    assert mj.mj_model.opt.timestep == mj.time_step


def test_state_conversion_is_exact_both_ways(mj):
    smap, model = mj.state_map, mj.mj_model
    data = mujoco.MjData(model)
    rng = np.random.default_rng(1)
    pelvis = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "pelvis")
    for _ in range(5):
        x = random_state(mj, rng)
        qpos, qvel = smap.to_mujoco(x)
        np.testing.assert_allclose(smap.from_mujoco(qpos, qvel), x, rtol=0, atol=1e-15)
        back = smap.to_mujoco(smap.from_mujoco(qpos, qvel))
        np.testing.assert_allclose(back[0], qpos, rtol=0, atol=1e-15)
        np.testing.assert_allclose(back[1], qvel, rtol=0, atol=1e-15)
        # MuJoCo's own world-frame pelvis velocity is Drake's [w; v].
        data.qpos[:], data.qvel[:] = qpos, qvel
        mujoco.mj_forward(model, data)
        velocity = np.empty(6)
        mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_BODY, pelvis, velocity, 0)
        np.testing.assert_allclose(velocity, x[28:34], rtol=0, atol=1e-13)


def test_tangent_maps_are_mujocos_integration_in_the_controllers_coordinates(mj):
    smap, model = mj.state_map, mj.mj_model
    rng = np.random.default_rng(2)
    h = 1e-6
    for _ in range(3):
        x = random_state(mj, rng)
        T, T_inverse = smap.tangent_to_drake(x), smap.tangent_to_mujoco(x)
        np.testing.assert_allclose(T @ T_inverse, np.eye(mj.nx), atol=1e-14)
        d_mujoco = rng.standard_normal(mj.nx)
        moved = []
        for sign in (1.0, -1.0):
            qpos, qvel = smap.to_mujoco(x)
            mujoco.mj_integratePos(model, qpos, sign * h * d_mujoco[: mj.nv], 1.0)
            moved.append(smap.from_mujoco(qpos, qvel + sign * h * d_mujoco[mj.nv :]))
        d_drake = (mj.difference(x, moved[0]) - mj.difference(x, moved[1])) / (2 * h)
        np.testing.assert_allclose(d_drake, T @ d_mujoco, rtol=0, atol=1e-8)


def test_step_is_mj_step_and_equals_drakes_in_the_air(mj, drake):
    rng = np.random.default_rng(3)
    for _ in range(3):
        x = random_state(mj, rng, lift=1.0)
        u = rng.uniform(0.2 * mj.u_min, 0.2 * mj.u_max)  # No joint reaches its limit.
        x_mj = mj.step(x, u)
        np.testing.assert_allclose(
            x_mj, mujoco_rollout(mj.mj_model, mj.state_map, x, u[None])[0], rtol=0, atol=1e-15
        )
        e = errors(drake, drake.step(x, u), x_mj)
        angle = np.linalg.norm(x_mj[28:31]) * mj.time_step
        assert e.pop("pelvis orientation (rad)") < angle**3 / 12 * 1.01 + 1e-9
        for name, value in e.items():
            assert value < 1e-9, (name, value)


def test_step_is_a_function_of_the_state_and_nan_safe(mj):
    x = np.concatenate([mj.humanoid.standing_positions(), np.zeros(mj.nv)])
    u = np.zeros(mj.nu)
    first = mj.step(x, u)
    mj.step(random_state(mj, np.random.default_rng(4)), u)  # Another warm start.
    np.testing.assert_array_equal(mj.step(x, u), first)
    assert np.isnan(mj.step(np.full_like(x, np.nan), u)).all()
    x1, fx, fu = mj.step_derivatives(x, np.full(mj.nu, np.nan))
    assert np.isnan(x1).all() and np.isnan(fx).all() and np.isnan(fu).all()


def central_differences(model, x, u, h):
    """Central differences of the step in the controller's tangent coordinates."""
    x1 = model.step(x, u)
    fx = np.empty((model.nx, model.nx))
    for j in range(model.nx):
        dx = np.zeros(model.nx)
        dx[j] = h
        plus = model.difference(x1, model.step(model.integrate(x, dx), u))
        minus = model.difference(x1, model.step(model.integrate(x, -dx), u))
        fx[:, j] = (plus - minus) / (2 * h)
    fu = np.empty((model.nx, model.nu))
    for j in range(model.nu):
        du = np.zeros(model.nu)
        du[j] = h
        plus = model.difference(x1, model.step(x, u + du))
        fu[:, j] = (plus - model.difference(x1, model.step(x, u - du))) / (2 * h)
    return fx, fu


@pytest.mark.parametrize(
    ("label", "mode", "lift"),
    [
        ("standing", (True, True), 0.0),
        ("right foot in swing", (True, False), 0.0),
        ("in the air", (True, True), 1.0),
    ],
)
def test_jacobians_are_the_steps_derivatives(mj, mode_reset, label, mode, lift):
    mj.set_contact_mode(*mode)
    x = np.concatenate([mj.humanoid.standing_positions(), np.zeros(mj.nv)])
    x[6] += lift
    u = np.random.default_rng(5).uniform(0.2 * mj.u_min, 0.2 * mj.u_max)
    x1, fx, fu = mj.step_derivatives(x, u)
    np.testing.assert_array_equal(x1, mj.step(x, u))
    fx_fd, fu_fd = central_differences(mj, x, u, FD_STEP)
    tolerance = FREE_FX_TOLERANCE if lift else CONTACT_FX_RELATIVE_TOLERANCE * np.abs(fx_fd).max()
    assert np.abs(fx - fx_fd).max() < tolerance, label
    assert np.abs(fu - fu_fd).max() < FU_TOLERANCE, label


def test_contact_mode_lifts_a_foot_off_the_ground_as_in_drake(mj, drake, mode_reset):
    x = np.concatenate([mj.humanoid.standing_positions(), np.zeros(mj.nv)])
    u = np.zeros(mj.nu)
    both = mj.step(x, u)
    for model in (mj, drake):
        model.set_contact_mode(True, False)
    x_mj, x_drake = mj.step(x, u), drake.step(x, u)
    assert mj.contact_mode == (True, False)
    # The right foot falls through the ground in both models: its sole sinks
    # under gravity (about g dt^2 = 1 mm in one step) while the left holds.
    for state in (x_mj, x_drake):
        model = mj if state is x_mj else drake
        model.set_state(state)
        right = model.sole_pose("right", jacobian=False)[0].translation()[2]
        left = model.sole_pose("left", jacobian=False)[0].translation()[2]
        assert right < left - 1e-4
    mj.set_contact_mode(True, True)
    np.testing.assert_array_equal(mj.step(x, u), both)


def test_kinematics_are_drakes(mj, drake):
    rng = np.random.default_rng(6)
    for _ in range(4):
        x = random_state(mj, rng)
        a, b = mj.kinematics(x), drake.kinematics(x)
        for name in (
            "com_position",
            "com_velocity",
            "positions",
            "rotations",
            "com_jacobian",
            "jacobians",
        ):
            np.testing.assert_allclose(
                getattr(a, name), getattr(b, name), rtol=0, atol=1e-12, err_msg=name
            )
        mj.set_state(x)
        drake.set_state(x)
        for side in ("left", "right"):
            (X_mj, J_mj), (X_dr, J_dr) = mj.sole_pose(side), drake.sole_pose(side)
            np.testing.assert_allclose(X_mj.GetAsMatrix34(), X_dr.GetAsMatrix34(), atol=1e-12)
            np.testing.assert_allclose(J_mj, J_dr, atol=1e-12)
        X_mj, J_mj = mj.frame_pose(mj.humanoid.torso.body_frame())
        np.testing.assert_allclose(X_mj.translation(), b.positions[2], atol=1e-12)
        np.testing.assert_allclose(X_mj.rotation().matrix(), b.rotations[2], atol=1e-12)
        np.testing.assert_allclose(J_mj, b.jacobians[2], atol=1e-12)
        p, _, J = mj.com()
        np.testing.assert_allclose(p, b.com_position, atol=1e-12)
        np.testing.assert_allclose(J, b.com_jacobian, atol=1e-12)


def test_kinematic_jacobians_are_the_poses_derivatives(mj):
    x = random_state(mj, np.random.default_rng(7))
    k0 = mj.kinematics(x)
    h = 1e-6
    for j in range(mj.nv):
        dx = np.zeros(mj.nx)
        dx[j] = h
        plus, minus = mj.kinematics(mj.integrate(x, dx)), mj.kinematics(mj.integrate(x, -dx))
        np.testing.assert_allclose(
            (plus.com_position - minus.com_position) / (2 * h), k0.com_jacobian[:, j], atol=1e-8
        )
        np.testing.assert_allclose(
            (plus.positions - minus.positions) / (2 * h), k0.jacobians[:, 3:, j], atol=1e-8
        )
        # Angular rows: R+ R-' ~ exp(2 h w_j) with w_j the world-frame column.
        for f in range(4):
            dR = plus.rotations[f] @ minus.rotations[f].T
            w = np.array([dR[2, 1] - dR[1, 2], dR[0, 2] - dR[2, 0], dR[1, 0] - dR[0, 1]]) / 2
            np.testing.assert_allclose(w / (2 * h), k0.jacobians[f, :3, j], atol=1e-8)


@pytest.mark.slow
def test_step_agrees_with_drakes_from_walking_states(mj, drake):
    states, torques = record_walking()
    for k in [0, *(round(t / mj.time_step) for t in WALKING_TIMES)]:
        e = errors(drake, drake.step(states[k], torques[k]), mj.step(states[k], torques[k]))
        for name, value in e.items():
            assert value < ONE_STEP_TOLERANCE[name], f"t = {k * 0.01:.2f} s: {name} {value:.3g}"


@pytest.mark.slow
def test_the_controller_walks_3_s_on_the_mujoco_backend():
    """The closed loop (Drake plant, pattern generator) with the MuJoCo internal model.

    Measured: no fall, 4 steps, 0.78 m, velocity RMSE 0.092 m/s, median
    touch-down lag 0.028 s, J 4.12 (the Drake backend: 4 steps, 0.78 m,
    0.095 m/s, 0.023 s, J 4.23; MuJoCo's default impedance, whose stance soles
    sink: 0.096 m/s, 0.052 s, J 4.29).
    """
    config = WalkConfig(duration=3.0)
    config.controller = dataclasses.replace(
        config.controller,
        model=dataclasses.replace(config.controller.model, backend="mujoco"),
    )
    rollout = run_rollout(config)
    assert not rollout.fell, rollout.fall_reason
    metrics = rollout.metrics
    assert metrics["steps"] >= 4
    assert metrics["distance_m"] >= 0.7
    assert metrics["velocity_rmse_mps"] <= 0.11
    assert metrics["touchdown_lag_median_s"] <= 0.035
    assert metrics["controller_failures"] == 0
