"""One robot, two files: ``models/humanoid.xml`` (MuJoCo) is ``models/humanoid.sdf`` (Drake).

Both are written by ``models/generate_humanoid.py``. Checked here: the generator
reproduces both files byte for byte; the two files give the same masses,
inertias, CoMs, joint axes, limits, damping, rotor inertia (MuJoCo's armature),
torque limits, sole contact points and forward kinematics; and their dynamics
agree: exactly without contact, and within the stated tolerances with the
contact models (Drake SAP in the controller's internal model against MuJoCo's
soft contact with the parameters of models/README.md) from recorded walking.
"""

from __future__ import annotations

import dataclasses
import subprocess
import sys

import mujoco
import numpy as np
import pytest
from pydrake.geometry import Sphere
from pydrake.multibody.tree import JointActuatorIndex
from pydrake.systems.framework import DiagramBuilder

from rwalk_drake.control.internal_model import WholeBodyModel
from rwalk_drake.robot.humanoid import SIDES, PlantConfig, add_humanoid_plant
from rwalk_drake.robot.mujoco_state_map import load_mjcf_model, quaternion_matrix
from rwalk_drake.sim.touchdowns import lowest_corner_heights
from tests.support.mjcf_twin import (
    ROLLOUT_STEPS,
    WALKING_TIMES,
    mujoco_rollout,
    record_walking,
    state_map,
)
from tests.support.paths import ROOT

MODELS = ROOT / "models"


@pytest.fixture(scope="module")
def drake():
    builder = DiagramBuilder()
    parts = add_humanoid_plant(builder, PlantConfig(), use_sampled_output_ports=False)
    builder.Build()
    return parts


@pytest.fixture(scope="module")
def mj() -> mujoco.MjModel:
    return load_mjcf_model(MODELS / "humanoid.xml")


def mj_id(model, kind, name: str) -> int:
    i = mujoco.mj_name2id(model, kind, name)
    assert i >= 0, f"MJCF has no {kind} '{name}'"
    return i


def test_generator_reproduces_both_files(tmp_path):
    sdf, xml = tmp_path / "humanoid.sdf", tmp_path / "humanoid.xml"
    subprocess.run(
        [
            sys.executable,
            str(MODELS / "generate_humanoid.py"),
            "--out",
            str(sdf),
            "--mjcf",
            str(xml),
        ],
        check=True,
        capture_output=True,
    )
    assert sdf.read_bytes() == (MODELS / "humanoid.sdf").read_bytes()
    assert xml.read_bytes() == (MODELS / "humanoid.xml").read_bytes()


def test_options_are_the_internal_models(mj):
    assert mj.opt.timestep == WholeBodyModel().time_step == 0.01
    assert mj.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert mj.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    np.testing.assert_allclose(mj.opt.gravity, [0.0, 0.0, -9.81])


def test_masses_inertias_and_coms_agree(drake, mj):
    plant, instance = drake.plant, drake.humanoid.model_instance
    bodies = [plant.get_body(i) for i in plant.GetBodyIndices(instance)]
    assert len(bodies) == mj.nbody - 1  # MuJoCo's world body is body 0.
    assert mj.body_mass.sum() == pytest.approx(drake.humanoid.total_mass, abs=1e-9)
    for body in bodies:
        b = mj_id(mj, mujoco.mjtObj.mjOBJ_BODY, body.name())
        inertia = body.default_spatial_inertia()
        com = inertia.get_com()
        about_com = inertia.Shift(com).CalcRotationalInertia().CopyToFullMatrix3()
        R = quaternion_matrix(mj.body_iquat[b])
        assert mj.body_mass[b] == pytest.approx(inertia.get_mass(), abs=1e-12), body.name()
        np.testing.assert_allclose(mj.body_ipos[b], com, atol=1e-12, err_msg=body.name())
        np.testing.assert_allclose(
            R @ np.diag(mj.body_inertia[b]) @ R.T, about_com, atol=1e-10, err_msg=body.name()
        )


def test_joints_and_actuators_agree(drake, mj):
    plant = drake.plant
    h = drake.humanoid
    assert mj.nu == plant.num_actuators() == 21
    for i, joint in enumerate(h.actuated_joints):
        j = mj_id(mj, mujoco.mjtObj.mjOBJ_JOINT, joint.name())
        dof = mj.jnt_dofadr[j]
        name = joint.name()
        assert mj.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE, name
        # Every link frame is axis-aligned with its parent's at q = 0: the
        # axes in the child frames are comparable as they are.
        np.testing.assert_allclose(mj.jnt_axis[j], joint.revolute_axis(), atol=1e-15)
        assert mj.jnt_limited[j], name
        np.testing.assert_allclose(
            mj.jnt_range[j],
            [joint.position_lower_limits()[0], joint.position_upper_limits()[0]],
            atol=1e-15,
        )
        assert mj.dof_damping[dof] == pytest.approx(joint.default_damping(), abs=1e-15), name
        actuator = plant.get_joint_actuator(JointActuatorIndex(i))  # Drake's actuator i.
        assert actuator.joint().name() == name
        reflected = actuator.default_rotor_inertia() * actuator.default_gear_ratio() ** 2
        assert mj.dof_armature[dof] == pytest.approx(reflected, abs=1e-15), name
        # MuJoCo's actuator i drives Drake's actuator i's joint, gear 1, the same limits.
        assert mj.actuator_trnid[i, 0] == j, name
        assert mj.actuator_gear[i, 0] == 1.0
        assert mj.actuator_ctrllimited[i]
        np.testing.assert_allclose(
            mj.actuator_ctrlrange[i], [-actuator.effort_limit(), actuator.effort_limit()]
        )


def test_only_the_sole_spheres_touch_the_ground_at_the_sdfs_points(drake, mj):
    plant, inspector = drake.plant, drake.scene_graph.model_inspector()
    colliding = [g for g in range(mj.ngeom) if mj.geom_contype[g] or mj.geom_conaffinity[g]]
    ground = mj_id(mj, mujoco.mjtObj.mjOBJ_GEOM, "ground")
    assert mj.geom_type[ground] == mujoco.mjtGeom.mjGEOM_PLANE
    soles = [g for g in colliding if g != ground]
    assert len(soles) == 8
    for side in ("left", "right"):
        foot = drake.humanoid.foot_bodies[side]
        expected = []
        for geometry in plant.GetCollisionGeometriesForBody(foot):
            shape = inspector.GetShape(geometry)
            assert isinstance(shape, Sphere)
            pose = inspector.GetPoseInFrame(geometry)
            expected.append((*pose.translation(), shape.radius()))
        body = mj_id(mj, mujoco.mjtObj.mjOBJ_BODY, foot.name())
        found = [
            (*mj.geom_pos[g], mj.geom_size[g, 0])
            for g in soles
            if mj.geom_bodyid[g] == body and mj.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE
        ]
        np.testing.assert_allclose(sorted(found), sorted(expected), atol=1e-12, err_msg=side)
        for g in soles:  # Soles touch the ground, never each other.
            assert mj.geom_conaffinity[g] == 0 and mj.geom_contype[g] & mj.geom_conaffinity[ground]


def test_forward_kinematics_agree_in_the_same_frames(drake, mj):
    plant, h = drake.plant, drake.humanoid
    smap = state_map(mj, h)
    context = plant.CreateDefaultContext()
    data = mujoco.MjData(mj)
    rng = np.random.default_rng(3)
    for _ in range(3):
        q = h.standing_positions()
        q[:4] = rng.normal(size=4)
        q[:4] /= np.linalg.norm(q[:4])
        q[4:7] = rng.normal(size=3)
        q[7:] += rng.uniform(-0.4, 0.4, size=21)
        plant.SetPositions(context, q)
        data.qpos[:], data.qvel[:] = smap.to_mujoco(np.concatenate([q, np.zeros(27)]))
        mujoco.mj_kinematics(mj, data)
        for i in plant.GetBodyIndices(h.model_instance):
            body = plant.get_body(i)
            X = body.EvalPoseInWorld(context)
            b = mj_id(mj, mujoco.mjtObj.mjOBJ_BODY, body.name())
            np.testing.assert_allclose(data.xpos[b], X.translation(), atol=1e-12)
            np.testing.assert_allclose(
                data.xmat[b].reshape(3, 3), X.rotation().matrix(), atol=1e-12
            )
        for side in ("left", "right"):
            X = h.sole_pose(context, side)
            s = mj_id(mj, mujoco.mjtObj.mjOBJ_SITE, f"{side}_sole")
            np.testing.assert_allclose(data.site_xpos[s], X.translation(), atol=1e-12)


# -- dynamics ----------------------------------------------------------------
#: Without contact the two are the same rigid-body dynamics and the same
#: semi-implicit Euler step (damping implicit): they agree to rounding, but for
#: the quaternion update: Drake integrates qdot = N(q) v and normalises, a
#: rotation by 2 atan(a / 2) instead of MuJoCo's exponential by a = |w| dt, which
#: is a^3 / 12 short.
FREE_TOLERANCE = 1e-9


@pytest.fixture(scope="module")
def internal():
    return WholeBodyModel()


def errors(model: WholeBodyModel, x_drake: np.ndarray, x_mujoco: np.ndarray) -> dict:
    """Differences of two states in the controller's tangent coordinates."""
    e = model.difference(x_drake, x_mujoco)
    nv = model.nv
    return {
        "pelvis position (m)": np.linalg.norm(e[3:6]),
        "pelvis orientation (rad)": np.linalg.norm(e[0:3]),
        "joint angles (rad)": np.abs(e[6:nv]).max(),
        "pelvis linear velocity (m/s)": np.linalg.norm(e[nv + 3 : nv + 6]),
        "pelvis angular velocity (rad/s)": np.linalg.norm(e[nv : nv + 3]),
        "joint velocities (rad/s)": np.abs(e[nv + 6 :]).max(),
    }


def test_one_step_in_the_air_agrees_to_rounding(internal, mj):
    smap = state_map(mj, internal.humanoid)
    rng = np.random.default_rng(0)
    for _ in range(3):
        x = np.concatenate([internal.humanoid.standing_positions(), rng.normal(size=27)])
        x[6] += 1.0  # 1 m up: no contact in either model.
        x[:4] = rng.normal(size=4)
        x[:4] /= np.linalg.norm(x[:4])
        u = rng.uniform(internal.u_min, internal.u_max)
        x_drake = internal.step(x, u)
        e = errors(internal, x_drake, mujoco_rollout(mj, smap, x, u[None])[0])
        angle = np.linalg.norm(x_drake[28:31]) * internal.time_step
        assert e.pop("pelvis orientation (rad)") < angle**3 / 12 * 1.01 + FREE_TOLERANCE
        for name, value in e.items():
            assert value < FREE_TOLERANCE, (name, value)


#: With contact: worst case over the standing state and the recorded walking
#: states of the measured agreement (models/README.md), times about 2. The
#: contact models differ (SAP's compliant point contact against MuJoCo's soft
#: constraints), so the velocities differ by the difference of the contact
#: impulses in one step, and the positions by that times the step.
ONE_STEP_TOLERANCE = {
    "pelvis position (m)": 1e-4,
    "pelvis orientation (rad)": 1e-3,
    "joint angles (rad)": 2.5e-3,
    "pelvis linear velocity (m/s)": 1e-2,
    "pelvis angular velocity (rad/s)": 0.07,
    "joint velocities (rad/s)": 0.25,
}
#: Over 0.2 s the Drake internal model's stance soles sink (0.1 mm a step
#: against the plant's SAP step, see test_stance_soles_hold_against_the_plants_step)
#: and MuJoCo's hold, so the two part by about 1 mm of pelvis height: measured
#: 1.05e-3 m, 6.8e-3 rad, 3.3e-2 rad, 2.2e-2 m/s, 0.15 rad/s, 0.48 rad/s (each
#: below the Drake internal model's own difference from the plant's 2 ms step,
#: 2.6e-3 m, 1.3e-2 rad, 4.3e-2 rad, 4.3e-2 m/s, 0.41 rad/s, 3.5 rad/s).
ROLLOUT_TOLERANCE = {
    "pelvis position (m)": 2e-3,
    "pelvis orientation (rad)": 1.4e-2,
    "joint angles (rad)": 7e-2,
    "pelvis linear velocity (m/s)": 4.5e-2,
    "pelvis angular velocity (rad/s)": 0.3,
    "joint velocities (rad/s)": 1.0,
}


@pytest.mark.slow
def test_predictions_agree_from_standing_and_walking_states(internal, mj):
    """One 0.01 s step and a 0.2 s rollout under the controller's recorded torques."""
    smap = state_map(mj, internal.humanoid)
    states, torques = record_walking()
    internal.set_contact_mode(True, True)
    starts = [0, *(round(t / internal.time_step) for t in WALKING_TIMES)]
    for k in starts:
        x, us = states[k], torques[k : k + ROLLOUT_STEPS]
        drake_states = []
        for u in us:
            x = internal.step(x, u)
            drake_states.append(x)
        mujoco_states = mujoco_rollout(mj, smap, states[k], us)
        for label, index, tolerance in (
            ("one step", 0, ONE_STEP_TOLERANCE),
            ("0.2 s", -1, ROLLOUT_TOLERANCE),
        ):
            e = errors(internal, drake_states[index], mujoco_states[index])
            for name, value in e.items():
                assert value < tolerance[name], f"t = {k * 0.01:.2f} s, {label}: {name} {value:.3g}"


#: A stance sole's mean height change in one 0.01 s step, MuJoCo minus the
#: simulated plant's SAP (2 ms steps, the torque held), over the soles touching
#: the ground in the recorded walk from 0.3 s on: measured -0.02 mm (MuJoCo's
#: default impedance, 0.9 to 0.95: -0.17 mm; the Drake internal model: -0.10 mm).
#: A model whose stance soles sink predicts the whole robot, the swing foot
#: with it, lower than it will be, and the foot lands late.
STANCE_SINK_TOLERANCE = 0.05e-3


@pytest.mark.slow
def test_stance_soles_hold_against_the_plants_step(internal, mj):
    """One step from the recorded walking states against the plant's SAP step."""
    plant_step = WholeBodyModel(dataclasses.replace(internal.config, time_step=0.002))
    plant_step.set_contact_mode(True, True)
    humanoid = internal.humanoid
    smap = state_map(mj, humanoid)
    states, torques = record_walking()
    heights = lowest_corner_heights(humanoid, states)
    context = humanoid.plant.CreateDefaultContext()

    def sole_heights(x: np.ndarray) -> np.ndarray:
        humanoid.plant.SetPositionsAndVelocities(context, x)
        return np.array([humanoid.sole_pose(context, s).translation()[2] for s in SIDES])

    sink = []
    for k in range(round(0.3 / internal.time_step), len(states) - 1):
        touching = heights[k] < 0.0
        if not touching.any():
            continue
        x = states[k]
        for _ in range(5):
            x = plant_step.step(x, torques[k])
        x_mj = mujoco_rollout(mj, smap, states[k], torques[k][None])[0]
        sink.extend((sole_heights(x_mj) - sole_heights(x))[touching])
    assert len(sink) > 100
    assert abs(np.mean(sink)) < STANCE_SINK_TOLERANCE, np.mean(sink)
