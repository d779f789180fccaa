"""The humanoid's MJCF twin: where it is, and its states in Drake's coordinates.

``models/humanoid.xml`` is the same robot as ``models/humanoid.sdf`` for MuJoCo
(both written by ``models/generate_humanoid.py``). Their coordinates differ:

========================  ====================================  ===================================
                          Drake (``x = [q, v]``)                MuJoCo (``qpos``, ``qvel``)
========================  ====================================  ===================================
pelvis orientation        ``q[0:4]`` quaternion w x y z         ``qpos[3:7]`` quaternion w x y z
pelvis position           ``q[4:7]``, world, m                  ``qpos[0:3]``, world, m
pelvis angular velocity   ``v[0:3]``, world frame, rad/s        ``qvel[3:6]``, pelvis frame, rad/s
pelvis linear velocity    ``v[3:6]``, world frame, m/s          ``qvel[0:3]``, world frame, m/s
joints                    Drake's tree order                    MuJoCo's (depth-first) order
========================  ====================================  ===================================

Tangent vectors differ likewise: the controller's ``dx = [dq, dv]`` rotates the
pelvis by ``dq[0:3]`` in the world frame, MuJoCo's (``mj_differentiatePos``,
``mjd_transitionFD``) by ``dq[3:6]`` in the pelvis frame.
:class:`MujocoStateMap` converts points, velocities, tangent vectors and
Jacobians exactly, both ways.
"""

from __future__ import annotations

import importlib.resources
import pathlib

import mujoco
import numpy as np
from numpy.typing import NDArray

from rwalk_drake.common.errors import ModelError

FloatArray = NDArray[np.float64]

__all__ = ["MujocoStateMap", "default_mjcf_file", "load_mjcf_model", "quaternion_matrix"]


def default_mjcf_file() -> pathlib.Path:
    """The packaged humanoid MJCF file (``models/humanoid.xml``)."""
    try:
        return pathlib.Path(str(importlib.resources.files("rwalk_drake.models") / "humanoid.xml"))
    except ModuleNotFoundError:
        return pathlib.Path(__file__).resolve().parents[2] / "models" / "humanoid.xml"


def load_mjcf_model(path: str | pathlib.Path | None = None) -> mujoco.MjModel:
    """Load the humanoid MJCF (the packaged one if ``path`` is None or empty).

    Raises:
        ModelError: The file is missing or MuJoCo cannot compile it.
    """
    path = pathlib.Path(path) if path else default_mjcf_file()
    if not path.is_file():
        raise ModelError(f"MJCF model file not found: '{path}'")
    try:
        return mujoco.MjModel.from_xml_path(str(path))
    except ValueError as err:
        first_line = str(err).strip().splitlines()[0] if str(err).strip() else "parse error"
        raise ModelError(f"cannot load MJCF model '{path}': {first_line}") from err


def quaternion_matrix(wxyz: FloatArray) -> FloatArray:
    """Rotation matrix (3, 3) of the quaternion ``[w, x, y, z]`` (normalised here)."""
    w, x, y, z = np.asarray(wxyz, dtype=float) / np.linalg.norm(wxyz)
    return np.array(
        [
            [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
            [2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)],
            [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)],
        ]
    )


def _skew(w: FloatArray) -> FloatArray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


class MujocoStateMap:
    """Drake's humanoid coordinates <-> MuJoCo's, matched by joint name.

    Args:
        model: The MuJoCo model (one free joint, then hinges).
        joint_names: The hinge joints in Drake's position order (the same order
            as Drake's velocities for this tree of revolute joints).
        drake_position_index: Index in Drake's ``q`` of each joint of ``joint_names``.
        drake_velocity_index: Index in Drake's ``v`` of each joint.

    Raises:
        ModelError: The MJCF lacks a joint or has a different number of them.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        joint_names: list[str],
        drake_position_index: NDArray[np.int64],
        drake_velocity_index: NDArray[np.int64],
    ) -> None:
        if model.nq != 7 + len(joint_names) or model.nv != 6 + len(joint_names):
            raise ModelError(
                f"MJCF has nq = {model.nq}, nv = {model.nv}; the SDF has "
                f"{len(joint_names)} joints and a floating base"
            )
        if model.jnt_type[0] != mujoco.mjtJoint.mjJNT_FREE:
            raise ModelError("the MJCF's first joint must be the pelvis free joint")
        self.nq, self.nv = model.nq, model.nv
        mj_qpos, mj_dof = [], []
        for name in joint_names:
            j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
            if j < 0:
                raise ModelError(f"MJCF has no joint '{name}'")
            mj_qpos.append(model.jnt_qposadr[j])
            mj_dof.append(model.jnt_dofadr[j])
        self._dq = np.asarray(drake_position_index, dtype=int)
        self._dv = np.asarray(drake_velocity_index, dtype=int)
        self._mq = np.array(mj_qpos, dtype=int)
        self._mv = np.array(mj_dof, dtype=int)
        # Velocity permutation: MuJoCo dof index of each Drake velocity index.
        self._v_to_mj = np.empty(self.nv, dtype=int)
        self._v_to_mj[:6] = [3, 4, 5, 0, 1, 2]  # Drake [w, v] -> MuJoCo [v, w].
        self._v_to_mj[self._dv] = self._mv

    # -- points and velocities -------------------------------------------
    def to_mujoco(self, x: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``(qpos, qvel)`` of the Drake state ``x = [q (nq), v (nv)]``."""
        x = np.asarray(x, dtype=float)
        q, v = x[: self.nq], x[self.nq :]
        qpos = np.empty(self.nq)
        qpos[0:3] = q[4:7]
        qpos[3:7] = q[0:4]
        qpos[self._mq] = q[self._dq]
        return qpos, self.velocity_to_mujoco(q[0:4], v)

    def from_mujoco(self, qpos: FloatArray, qvel: FloatArray) -> FloatArray:
        """The Drake state ``x = [q, v]`` of MuJoCo's ``qpos``, ``qvel``."""
        q = np.empty(self.nq)
        q[0:4] = qpos[3:7]
        q[4:7] = qpos[0:3]
        q[self._dq] = qpos[self._mq]
        R = quaternion_matrix(qpos[3:7])
        v = np.empty(self.nv)
        v[0:3] = R @ qvel[3:6]
        v[3:6] = qvel[0:3]
        v[self._dv] = qvel[self._mv]
        return np.concatenate([q, v])

    def velocity_to_mujoco(self, wxyz: FloatArray, v: FloatArray) -> FloatArray:
        """MuJoCo's ``qvel`` of Drake's ``v`` at the pelvis orientation ``wxyz``."""
        R = quaternion_matrix(wxyz)
        qvel = np.empty(self.nv)
        qvel[0:3] = v[3:6]
        qvel[3:6] = R.T @ v[0:3]
        qvel[self._mv] = v[self._dv]
        return qvel

    def velocity_jacobian_to_drake(self, wxyz: FloatArray, J: FloatArray) -> FloatArray:
        """A Jacobian (rows x nv) w.r.t. MuJoCo's ``qvel``, made one w.r.t. Drake's ``v``.

        ``J_drake = J S`` with ``qvel = S v``; ``J`` is w.r.t. MuJoCo's position
        tangent too, and the result w.r.t. the controller's ``dq``.
        """
        R = quaternion_matrix(wxyz)
        J = np.asarray(J, dtype=float)
        out = J[:, self._v_to_mj]  # Columns in Drake's order, before the frame change.
        out[:, 0:3] = J[:, 3:6] @ R.T
        return out

    # -- tangent vectors -------------------------------------------------
    def tangent_to_drake(self, x: FloatArray) -> FloatArray:
        """``T (2 nv x 2 nv)`` with ``dx_drake = T dx_mujoco`` at the Drake state ``x``.

        The pelvis rotation ``dq`` is ``R`` times MuJoCo's; the angular velocity
        change is ``R dw_body - [w_world]x R dtheta_body`` (the world-frame
        angular velocity depends on the orientation).
        """
        x = np.asarray(x, dtype=float)
        nq, nv = self.nq, self.nv
        R = quaternion_matrix(x[0:4])
        w_world = x[nq : nq + 3]
        T = np.zeros((2 * nv, 2 * nv))
        T[0:3, 3:6] = R
        T[3:6, 0:3] = np.eye(3)
        T[self._dv, self._mv] = 1.0
        T[nv : nv + 3, nv + 3 : nv + 6] = R
        T[nv : nv + 3, 3:6] = -_skew(w_world) @ R
        T[nv + 3 : nv + 6, nv : nv + 3] = np.eye(3)
        T[nv + self._dv, nv + self._mv] = 1.0
        return T

    def tangent_to_mujoco(self, x: FloatArray) -> FloatArray:
        """The inverse of :meth:`tangent_to_drake` at ``x``."""
        x = np.asarray(x, dtype=float)
        nq, nv = self.nq, self.nv
        R = quaternion_matrix(x[0:4])
        w_world = x[nq : nq + 3]
        Ti = np.zeros((2 * nv, 2 * nv))
        Ti[3:6, 0:3] = R.T
        Ti[0:3, 3:6] = np.eye(3)
        Ti[self._mv, self._dv] = 1.0
        Ti[nv + 3 : nv + 6, nv : nv + 3] = R.T
        Ti[nv + 3 : nv + 6, 0:3] = R.T @ _skew(w_world)
        Ti[nv : nv + 3, nv + 3 : nv + 6] = np.eye(3)
        Ti[nv + self._mv, nv + self._dv] = 1.0
        return Ti
