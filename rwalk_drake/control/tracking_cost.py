"""The whole-body tracking cost of the iLQG controller.

Every term is a weighted squared residual ``0.5 * sum_i w_i r_i^2`` whose
Jacobian with respect to the tangent state ``dx = [dq (27), dv (27)]`` comes
from Drake's kinematic Jacobians (Gauss-Newton: the curvature of the residuals
is dropped). The residuals, with the units of their weights:

* CoM position (m) and velocity (m/s) against the reference;
* each sole's position (m) and orientation (rad, rotation vector) against the
  planned foot pose: a stance foot stays where it is planned, a swing foot
  follows its swing trajectory;
* torso and pelvis orientation (rad) against upright, heading midway between
  the planned feet;
* posture: joint angles (rad) against the nominal standing pose;
* joint velocities (rad/s) and torques (N m), as regularisers.
"""

import dataclasses
import math
from typing import Protocol

import numpy as np
from numpy.typing import NDArray
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from rwalk_drake.common.checks import finite_vector, non_negative
from rwalk_drake.control.internal_model import WholeBodyModel, rotation_log
from rwalk_drake.ilqg import CostTerms
from rwalk_drake.robot.humanoid import SIDES, Side

FloatArray = NDArray[np.float64]


class TrackingReference(Protocol):
    """What the controller tracks: :class:`rwalk_drake.planning.walking_plan.WalkingPlan`
    provides it (a standing plan too). Times are absolute simulation times, s.
    """

    def com_position(self, t: float) -> FloatArray:
        """Desired CoM position (3), m."""

    def com_velocity(self, t: float) -> FloatArray:
        """Desired CoM velocity (3), m/s."""

    def foot_pose(self, side: Side, t: float) -> RigidTransform:
        """Desired pose of the sole frame ``side`` in the world."""

    def contact(self, side: Side, t: float) -> bool:
        """Whether foot ``side`` is planned to be on the ground at ``t``."""


@dataclasses.dataclass
class WholeBodyCostConfig:
    """Weights of the whole-body cost (each multiplies 0.5 * residual^2).

    Args:
        com_position: CoM position weight [x, y, z], 1/m^2.
        com_velocity: CoM velocity weight [x, y, z], 1/(m/s)^2.
        stance_foot_position: Stance sole position weight, 1/m^2.
        stance_foot_rotation: Stance sole orientation weight, 1/rad^2.
        swing_foot_position: Swing sole position weight, 1/m^2.
        swing_foot_rotation: Swing sole orientation weight, 1/rad^2.
        torso_rotation: Torso orientation weight (upright, planned heading), 1/rad^2.
        pelvis_rotation: Pelvis orientation weight, 1/rad^2.
        posture: Joint-angle weight toward the standing pose, 1/rad^2.
        joint_velocity: Joint-velocity weight, 1/(rad/s)^2.
        base_velocity: Pelvis velocity weight (angular, linear), 1/(unit/s)^2.
        torque: Torque weight, 1/(N m)^2.
        final_scale: Multiplier of the state terms at the final knot.
    """

    com_position: list[float] = dataclasses.field(default_factory=lambda: [2e3, 2e3, 2e3])
    com_velocity: list[float] = dataclasses.field(default_factory=lambda: [200.0, 200.0, 200.0])
    stance_foot_position: float = 2e3
    stance_foot_rotation: float = 2e2
    swing_foot_position: float = 2e3
    swing_foot_rotation: float = 1e2
    torso_rotation: float = 2e2
    pelvis_rotation: float = 1e2
    posture: float = 2.0
    joint_velocity: float = 0.1
    base_velocity: float = 0.1
    torque: float = 1e-3
    final_scale: float = 5.0

    def validate(self) -> None:
        """Raise :class:`ConfigError` if a weight is negative or not finite."""
        for field in dataclasses.fields(self):
            name, value = f"controller.cost.{field.name}", getattr(self, field.name)
            if isinstance(value, list):
                for i, v in enumerate(finite_vector(name, value, 3)):
                    non_negative(f"{name}[{i}]", v)
            else:
                non_negative(name, value)


class WholeBodyCost:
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
