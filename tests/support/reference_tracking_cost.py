"""The tracking cost as it was first written: per term, per knot, in small arrays.

A slow, plain reference for the vectorised
:class:`rwalk_drake.control.tracking_cost.WholeBodyCost` (tests only).
"""

import math

import numpy as np
from numpy.typing import NDArray
from pydrake.math import RollPitchYaw, RotationMatrix

from rwalk_drake.control.internal_model import WholeBodyModel
from rwalk_drake.control.tracking_cost import TrackingReference, WholeBodyCostConfig
from rwalk_drake.ilqg import CostTerms
from rwalk_drake.robot.humanoid import SIDES

FloatArray = NDArray[np.float64]


def rotation_log(R: FloatArray) -> FloatArray:
    """Rotation vector (rad) of a rotation matrix, through Drake's angle-axis."""
    angle_axis = RotationMatrix(R).ToAngleAxis()
    return angle_axis.angle() * angle_axis.axis()


class ReferenceWholeBodyCost:
    """Evaluates the whole-body cost terms on a :class:`WholeBodyModel`.

    Args:
        model: The controller's internal model (its double plant does the kinematics).
        config: The weights.
        nominal_joints: Posture target, joint angles in actuator order (21), rad.
    """

    def __init__(
        self,
        model: WholeBodyModel,
        config: WholeBodyCostConfig,
        nominal_joints: FloatArray,
    ) -> None:
        config.validate()
        self.model = model
        self.config = config
        nv, nq = model.nv, model.nq
        humanoid = model.humanoid
        # Joint angles and velocities sit after the 6 base velocity coordinates.
        self._joint_position_rows = np.array([j.velocity_start() for j in humanoid.actuated_joints])
        self._joint_positions_q = np.array([j.position_start() for j in humanoid.actuated_joints])
        self.nominal_joints = np.asarray(nominal_joints, dtype=float)
        self._nv, self._nq = nv, nq
        self._pelvis_frame = humanoid.pelvis.body_frame()
        self._torso_frame = humanoid.torso.body_frame()
        n_joints = len(self._joint_position_rows)
        self._joint_selector = np.zeros((n_joints, nv))
        self._joint_selector[np.arange(n_joints), self._joint_position_rows] = 1.0
        self._base_selector = np.eye(6, nv)

    def _residuals(
        self,
        x: FloatArray,
        reference: TrackingReference,
        t: float,
        final: bool,
        jacobians: bool = True,
    ) -> tuple[list[FloatArray], list[FloatArray], list[FloatArray]]:
        """Residuals, their state Jacobians (m x 54, if asked) and weights, in blocks."""
        c = self.config
        model = self.model
        nv = self._nv
        model.set_state(x)
        residuals: list[FloatArray] = []
        blocks: list[FloatArray] = []
        weights: list[FloatArray] = []
        scale = c.final_scale if final else 1.0

        def add(r: FloatArray, jq: FloatArray | None, jv: FloatArray | None, w) -> None:
            residuals.append(r)
            weights.append(np.broadcast_to(np.asarray(w, dtype=float) * scale, r.shape))
            if jacobians:
                J = np.zeros((r.shape[0], 2 * nv))
                if jq is not None:
                    J[:, :nv] = jq
                if jv is not None:
                    J[:, nv:] = jv
                blocks.append(J)

        p, v, J_com = model.com(jacobian=jacobians)
        add(p - reference.com_position(t), J_com, None, c.com_position)
        add(v - reference.com_velocity(t), None, J_com, c.com_velocity)
        headings = []
        for side in SIDES:
            X, J = model.sole_pose(side, jacobian=jacobians)
            X_ref = reference.foot_pose(side, t)
            headings.append(RollPitchYaw(X_ref.rotation()).yaw_angle())
            stance = reference.contact(side, t)
            w_p = c.stance_foot_position if stance else c.swing_foot_position
            w_r = c.stance_foot_rotation if stance else c.swing_foot_rotation
            add(X.translation() - X_ref.translation(), None if J is None else J[3:], None, w_p)
            e = rotation_log(X.rotation().matrix() @ X_ref.rotation().matrix().T)
            add(e, None if J is None else J[:3], None, w_r)
        # Upright, heading midway between the planned feet.
        heading = math.atan2(sum(math.sin(h) for h in headings), sum(math.cos(h) for h in headings))
        upright = RotationMatrix.MakeZRotation(heading).matrix()
        for body_frame, weight in (
            (self._torso_frame, c.torso_rotation),
            (self._pelvis_frame, c.pelvis_rotation),
        ):
            X_body, J_body = model.frame_pose(body_frame, jacobian=jacobians)
            e = rotation_log(X_body.rotation().matrix() @ upright.T)
            add(e, None if J_body is None else J_body[:3], None, weight)
        add(x[self._joint_positions_q] - self.nominal_joints, self._joint_selector, None, c.posture)
        velocities = x[self._nq :]
        add(velocities[self._joint_position_rows], None, self._joint_selector, c.joint_velocity)
        add(velocities[:6], None, self._base_selector, c.base_velocity)
        return residuals, blocks, weights

    def running(
        self, x: FloatArray, u: FloatArray, reference: TrackingReference, t: float
    ) -> CostTerms:
        """Running cost at time ``t`` with derivatives (Gauss-Newton)."""
        r, J, w = self._residuals(x, reference, t, final=False)
        nu = u.shape[0]
        r.append(np.asarray(u, dtype=float))
        J.append(np.zeros((nu, 2 * self._nv)))
        w.append(np.full(nu, self.config.torque))
        residual = np.concatenate(r)
        r_x = np.vstack(J)
        r_u = np.zeros((residual.shape[0], nu))
        r_u[-nu:] = np.eye(nu)
        return CostTerms.gauss_newton(residual, r_x, r_u, np.concatenate(w))

    def final(self, x: FloatArray, reference: TrackingReference, t: float) -> CostTerms:
        """Final cost at time ``t`` with derivatives (Gauss-Newton)."""
        r, J, w = self._residuals(x, reference, t, final=True)
        return CostTerms.gauss_newton(np.concatenate(r), np.vstack(J), None, np.concatenate(w))

    def running_value(
        self, x: FloatArray, u: FloatArray, reference: TrackingReference, t: float
    ) -> float:
        """Running cost value only (for the line search)."""
        r, _, w = self._residuals(x, reference, t, final=False, jacobians=False)
        value = sum(0.5 * float(wi @ (ri * ri)) for ri, wi in zip(r, w, strict=True))
        return value + 0.5 * self.config.torque * float(u @ u)

    def final_value(self, x: FloatArray, reference: TrackingReference, t: float) -> float:
        """Final cost value only."""
        r, _, w = self._residuals(x, reference, t, final=True, jacobians=False)
        return sum(0.5 * float(wi @ (ri * ri)) for ri, wi in zip(r, w, strict=True))
