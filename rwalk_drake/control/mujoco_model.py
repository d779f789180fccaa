"""The controller's internal model on MuJoCo: the step, its Jacobians, the kinematics.

:class:`MujocoWholeBodyModel` gives the problem and the cost what
:class:`~rwalk_drake.control.internal_model.WholeBodyModel` gives them, in the
same coordinates (Drake's points ``x = [q (28), v (27)]`` and the controller's
tangent vectors ``dx = [dq (27), dv (27)]``), computed on the MJCF twin of the
robot (``models/humanoid.xml``):

* :meth:`~MujocoWholeBodyModel.step`: one ``mj_step`` (0.01 s, MuJoCo's soft
  contact with the parameters of models/README.md);
* :meth:`~MujocoWholeBodyModel.step_derivatives`: ``mjd_transitionFD`` (forward
  differences) in MuJoCo's tangent space, mapped exactly to the controller's;
* kinematics from ``mj_kinematics``/``mj_comPos``, ``mj_jacSubtreeCom``,
  ``mj_jacBody``, ``mj_jacSite``, their Jacobians mapped to Drake's velocities.

The contact mode (which sole may touch the ground) switches the collision of a
foot's four sole spheres on and off, as the Drake model's collision filters do.
Names and limits (actuated joints, effort limits, the standing pose) come from
the Drake plant of the same robot, so the controller sees one humanoid.
"""

from __future__ import annotations

import mujoco
import numpy as np
from numpy.typing import NDArray
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.tree import Frame
from pydrake.systems.framework import DiagramBuilder

from rwalk_drake.common.errors import ModelError
from rwalk_drake.control.floating_base_state_space import FloatingBaseStateSpace
from rwalk_drake.control.internal_model import (
    KINEMATIC_FRAMES,
    Kinematics,
    WholeBodyModelConfig,
)
from rwalk_drake.robot.humanoid import SIDES, Humanoid, Side, add_humanoid_plant
from rwalk_drake.robot.mujoco_state_map import MujocoStateMap, load_mjcf_model

FloatArray = NDArray[np.float64]

__all__ = ["FD_EPSILON", "MujocoWholeBodyModel"]

#: Step of ``mjd_transitionFD``'s forward differences (MuJoCo's usual value).
FD_EPSILON = 1e-6

_BAD_STATE_WARNINGS = (
    mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADQPOS,
)


class MujocoWholeBodyModel:
    """One MuJoCo step of the humanoid, with tangent Jacobians in the controller's convention.

    Args:
        config: The internal model (its ``time_step``, s, and ``friction`` are
            MuJoCo's; ``penetration_allowance`` and
            ``discrete_contact_approximation`` are SAP's and apply to the Drake
            plant that only names the robot here).
        mjcf_file: The MJCF of the robot; None: the packaged ``humanoid.xml``.
        _checked: Internal: the caller has validated ``config`` already.
    """

    def __init__(
        self,
        config: WholeBodyModelConfig | None = None,
        mjcf_file: str | None = None,
        *,
        _checked: bool = False,
    ) -> None:
        self.config = config or WholeBodyModelConfig()
        if not _checked:
            self.config.validate()
        builder = DiagramBuilder()
        parts = add_humanoid_plant(
            builder, self.config.plant_config(), use_sampled_output_ports=False, _checked=True
        )
        builder.Build()
        self.plant = parts.plant
        self.humanoid: Humanoid = parts.humanoid

        model = load_mjcf_model(mjcf_file)
        model.opt.timestep = self.config.time_step
        self.mj_model = model
        self._data = mujoco.MjData(model)  # Kinematic queries (set_state).
        self._step_data = mujoco.MjData(model)  # Steps and their derivatives.
        joints = self.humanoid.actuated_joints
        self.state_map = MujocoStateMap(
            model,
            [j.name() for j in joints],
            np.array([j.position_start() for j in joints]),
            np.array([j.velocity_start() for j in joints]),
        )
        self.nq = self.plant.num_positions()
        self.nv = self.plant.num_velocities()
        self.nu = self.plant.num_actuators()
        self.nx = 2 * self.nv
        if (model.nq, model.nv, model.nu) != (self.nq, self.nv, self.nu):
            raise ModelError(
                f"MJCF (nq, nv, nu) = {(model.nq, model.nv, model.nu)} differs from the SDF's "
                f"{(self.nq, self.nv, self.nu)}"
            )
        for i, joint in enumerate(joints):
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, model.actuator_trnid[i, 0])
            if name != joint.name():
                raise ModelError(f"MJCF actuator {i} drives '{name}', Drake's '{joint.name()}'")
        self.state_space = FloatingBaseStateSpace(self.nq, self.nv)
        self.time_step = self.config.time_step
        self.u_min = -self.humanoid.effort_limit
        self.u_max = self.humanoid.effort_limit

        self._pelvis = self._id(mujoco.mjtObj.mjOBJ_BODY, "pelvis")
        # Kinematic frames: (is_site, id), in KINEMATIC_FRAMES order.
        self._frames = {
            "left_sole": (True, self._id(mujoco.mjtObj.mjOBJ_SITE, "left_sole")),
            "right_sole": (True, self._id(mujoco.mjtObj.mjOBJ_SITE, "right_sole")),
            "torso": (False, self._id(mujoco.mjtObj.mjOBJ_BODY, "torso")),
            "pelvis": (False, self._pelvis),
        }
        self._kinematic_frames = [self._frames[name] for name in KINEMATIC_FRAMES]
        ground = self._id(mujoco.mjtObj.mjOBJ_GEOM, "ground")
        self._sole_geoms = {}
        for side in SIDES:
            foot = self._id(mujoco.mjtObj.mjOBJ_BODY, f"{side}_foot")
            self._sole_geoms[side] = np.array(
                [
                    g
                    for g in range(model.ngeom)
                    if model.geom_bodyid[g] == foot and model.geom_contype[g]
                ]
            )
        self._sole_contype = {
            side: model.geom_contype[g].copy() for side, g in self._sole_geoms.items()
        }
        friction_geoms = np.concatenate([[ground], *self._sole_geoms.values()])
        model.geom_friction[friction_geoms, 0] = self.config.friction
        self._contact_mode = (True, True)
        self._state_key = b""
        self._jacp = np.zeros((3, self.nv))
        self._jacr = np.zeros((3, self.nv))
        self.set_state(np.concatenate([self.humanoid.standing_positions(), np.zeros(self.nv)]))

    def _id(self, kind: mujoco.mjtObj, name: str) -> int:
        i = mujoco.mj_name2id(self.mj_model, kind, name)
        if i < 0:
            raise ModelError(f"MJCF has no {kind.name[6:].lower()} '{name}'")
        return i

    # -- contact schedule ---------------------------------------------------
    def set_contact_mode(self, left: bool, right: bool) -> None:
        """Let (True) or forbid (False) each sole to touch the ground in the model.

        A foot in swing has its sole spheres' collision switched off, as the
        Drake model filters them out against the ground.
        """
        mode = (bool(left), bool(right))
        if mode == self._contact_mode:
            return
        for side, enabled in zip(SIDES, mode, strict=True):
            geoms = self._sole_geoms[side]
            self.mj_model.geom_contype[geoms] = self._sole_contype[side] if enabled else 0
        self._contact_mode = mode

    @property
    def contact_mode(self) -> tuple[bool, bool]:
        """Whether the (left, right) sole may touch the ground in the model."""
        return self._contact_mode

    # -- points and tangent vectors --------------------------------------
    def difference(self, x_from: FloatArray, x_to: FloatArray) -> FloatArray:
        """Tangent vector ``dx`` (54) with ``integrate(x_from, dx) == x_to``."""
        return self.state_space.difference(x_from, x_to)

    def integrate(self, x: FloatArray, dx: FloatArray) -> FloatArray:
        """The point ``x (+) dx``: rotate the pelvis by ``dx[:3]`` in the world frame."""
        return self.state_space.integrate(x, dx)

    # -- dynamics ---------------------------------------------------------
    def _load(self, x: FloatArray, u: FloatArray) -> mujoco.MjData:
        """The stepping data at ``x``, ``u``, its solver warm start cleared.

        Clearing the warm start makes the step a function of ``(x, u)`` alone.
        """
        data = self._step_data
        data.qpos[:], data.qvel[:] = self.state_map.to_mujoco(x)
        data.ctrl[:] = u
        data.qacc_warmstart[:] = 0.0
        data.time = 0.0
        for warning in _BAD_STATE_WARNINGS:
            data.warning[warning].number = 0
        return data

    def _diverged(self, data: mujoco.MjData) -> bool:
        return any(data.warning[w].number for w in _BAD_STATE_WARNINGS)

    def _next_state(self, data: mujoco.MjData) -> FloatArray:
        x_next = self.state_map.from_mujoco(data.qpos, data.qvel)
        x_next[:4] /= np.linalg.norm(x_next[:4])
        return x_next

    def step(self, x: FloatArray, u: FloatArray) -> FloatArray:
        """One step of the MuJoCo model: ``x[k+1]`` (55) from ``x``, ``u`` (Drake's coordinates).

        NaN in, NaN out (also when MuJoCo reports a diverged state).
        """
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(u))):
            return np.full(self.nq + self.nv, np.nan)
        data = self._load(x, u)
        mujoco.mj_step(self.mj_model, data)
        if self._diverged(data):
            return np.full(self.nq + self.nv, np.nan)
        return self._next_state(data)

    def step_derivatives(
        self, x: FloatArray, u: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Next state and the tangent Jacobians of the step, by forward differences.

        Returns:
            ``(x_next, fx, fu)``: the next point (55), ``fx`` (54 x 54) and ``fu``
            (54 x 21) with ``difference(x_next, f(x (+) dx, u + du)) ~= fx dx + fu du``.
            All NaN if ``x`` or ``u`` is not finite or the step diverges.
        """
        nan = (
            np.full(self.nq + self.nv, np.nan),
            np.full((self.nx, self.nx), np.nan),
            np.full((self.nx, self.nu), np.nan),
        )
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(u))):
            return nan
        A = np.empty((self.nx, self.nx))
        B = np.empty((self.nx, self.nu))
        data = self._load(x, u)
        mujoco.mjd_transitionFD(self.mj_model, data, FD_EPSILON, False, A, B, None, None)
        mujoco.mj_step(self.mj_model, data)  # transitionFD leaves the state at (x, u).
        if self._diverged(data) or not (np.all(np.isfinite(A)) and np.all(np.isfinite(B))):
            return nan
        x_next = self._next_state(data)
        to_drake = self.state_map.tangent_to_drake(x_next)
        fx = to_drake @ A @ self.state_map.tangent_to_mujoco(x)
        fu = to_drake @ B
        return x_next, fx, fu

    # -- kinematics for the cost ------------------------------------------
    def set_state(self, x: FloatArray) -> None:
        """Set the kinematic data's state (for the queries below).

        A state equal, bit for bit, to the one set last is left alone.
        """
        x = np.ascontiguousarray(x, dtype=float)
        key = x.tobytes()
        if key != self._state_key:
            data = self._data
            data.qpos[:], data.qvel[:] = self.state_map.to_mujoco(x)
            mujoco.mj_kinematics(self.mj_model, data)
            mujoco.mj_comPos(self.mj_model, data)
            self._wxyz = x[:4].copy()
            self._v = x[self.nq :].copy()
            self._state_key = key

    def _to_drake(self, J: FloatArray) -> FloatArray:
        return self.state_map.velocity_jacobian_to_drake(self._wxyz, J)

    def _com(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        mujoco.mj_jacSubtreeCom(self.mj_model, self._data, self._jacp, self._pelvis)
        J = self._to_drake(self._jacp)
        return self._data.subtree_com[self._pelvis].copy(), J @ self._v, J

    def _pose(self, is_site: bool, i: int) -> tuple[FloatArray, FloatArray]:
        data = self._data
        if is_site:
            return data.site_xpos[i].copy(), data.site_xmat[i].reshape(3, 3).copy()
        return data.xpos[i].copy(), data.xmat[i].reshape(3, 3).copy()

    def _spatial_jacobian(self, is_site: bool, i: int) -> FloatArray:
        """Rows ``[angular; translational]`` of the frame origin, world frame."""
        if is_site:
            mujoco.mj_jacSite(self.mj_model, self._data, self._jacp, self._jacr, i)
        else:
            mujoco.mj_jacBody(self.mj_model, self._data, self._jacp, self._jacr, i)
        return self._to_drake(np.vstack([self._jacr, self._jacp]))

    def kinematics(self, x: FloatArray, jacobian: bool = True) -> Kinematics:
        """CoM and the poses of the :data:`KINEMATIC_FRAMES` at ``x`` (with Jacobians)."""
        self.set_state(x)
        n = len(self._kinematic_frames)
        positions = np.empty((n, 3))
        rotations = np.empty((n, 3, 3))
        for k, (is_site, i) in enumerate(self._kinematic_frames):
            positions[k], rotations[k] = self._pose(is_site, i)
        p_com, v_com, J_com = self._com()
        if not jacobian:
            return Kinematics(p_com, v_com, positions, rotations)
        jacobians = np.empty((n, 6, self.nv))
        for k, (is_site, i) in enumerate(self._kinematic_frames):
            jacobians[k] = self._spatial_jacobian(is_site, i)
        return Kinematics(p_com, v_com, positions, rotations, J_com, jacobians)

    def com(self, jacobian: bool = True) -> tuple[FloatArray, FloatArray, FloatArray | None]:
        """CoM position (3), velocity (3), and the position Jacobian (3 x 27) or None."""
        p, v, J = self._com()
        return p, v, (J if jacobian else None)

    def frame_pose(
        self, frame: Frame, jacobian: bool = True
    ) -> tuple[RigidTransform, FloatArray | None]:
        """World pose of ``frame`` (a sole frame or a body frame of the Drake
        humanoid, found by name) and its spatial Jacobian (6 x 27: [w; v]) or None."""
        name = frame.name()
        if name in self._frames:
            is_site, i = self._frames[name]
        else:
            is_site, i = False, self._id(mujoco.mjtObj.mjOBJ_BODY, frame.body().name())
            if frame.body().body_frame().index() != frame.index():
                raise ModelError(f"frame '{name}' is neither a body frame nor a sole frame")
        p, R = self._pose(is_site, i)
        X = RigidTransform(RotationMatrix(R), p)
        return X, (self._spatial_jacobian(is_site, i) if jacobian else None)

    def sole_pose(
        self, side: Side, jacobian: bool = True
    ) -> tuple[RigidTransform, FloatArray | None]:
        """World pose of the sole frame ``side`` and its spatial Jacobian (or None)."""
        return self.frame_pose(self.humanoid.sole_frames[side], jacobian)
