"""The whole-body tracking cost of the iLQG controller.

Every term is a weighted squared residual ``0.5 * sum_i w_i r_i^2`` whose
Jacobian with respect to the tangent state ``dx = [dq (27), dv (27)]`` comes
from Drake's kinematic Jacobians (Gauss-Newton: the curvature of the residuals
is dropped; an orientation residual ``log(R R_ref')`` takes the frame's angular
velocity Jacobian as its Jacobian). The reference is evaluated once per knot
(:class:`KnotTargets`), then residuals, gradients and Hessians of all knots are
computed together in numpy. The residuals (:data:`RESIDUAL_BLOCKS`), with the
units of their weights:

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
from collections.abc import Sequence
from typing import Protocol

import numpy as np
from numpy.typing import NDArray
from pydrake.math import RigidTransform

from rwalk_drake.common.checks import finite_vector, non_negative
from rwalk_drake.control.internal_model import Kinematics, WholeBodyModel, rotation_log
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
        swing_lead: A swing sole tracks the plan this far ahead of the knot's
            time, s (>= 0), so that it lands on time rather than late behind
            a target that slows to zero at the planned touchdown.
    """

    com_position: list[float] = dataclasses.field(default_factory=lambda: [2e3, 2e3, 2e3])
    com_velocity: list[float] = dataclasses.field(default_factory=lambda: [200.0, 200.0, 200.0])
    stance_foot_position: float = 2e3
    stance_foot_rotation: float = 2e2
    swing_foot_position: float = 1e4
    swing_foot_rotation: float = 1e2
    torso_rotation: float = 2e2
    pelvis_rotation: float = 1e2
    posture: float = 2.0
    joint_velocity: float = 0.1
    base_velocity: float = 0.1
    torque: float = 1e-3
    final_scale: float = 5.0
    swing_lead: float = 0.0

    def validate(self) -> None:
        """Raise :class:`ConfigError` if a weight is negative or not finite."""
        for field in dataclasses.fields(self):
            name, value = f"controller.cost.{field.name}", getattr(self, field.name)
            if isinstance(value, list):
                for i, v in enumerate(finite_vector(name, value, 3)):
                    non_negative(f"{name}[{i}]", v)
            else:
                non_negative(name, value)


#: Rows of the state residual (72), in order, with their lengths.
RESIDUAL_BLOCKS: tuple[tuple[str, int], ...] = (
    ("com_position", 3),
    ("com_velocity", 3),
    ("left_sole_position", 3),
    ("left_sole_rotation", 3),
    ("right_sole_position", 3),
    ("right_sole_rotation", 3),
    ("torso_rotation", 3),
    ("pelvis_rotation", 3),
    ("posture", 21),
    ("joint_velocity", 21),
    ("base_velocity", 6),
)


def _block_rows() -> dict[str, slice]:
    rows, start = {}, 0
    for name, size in RESIDUAL_BLOCKS:
        rows[name] = slice(start, start + size)
        start += size
    return rows


#: The rows of each block of :data:`RESIDUAL_BLOCKS`, by name.
RESIDUAL_ROWS: dict[str, slice] = _block_rows()
_RESIDUAL_SIZE = sum(size for _, size in RESIDUAL_BLOCKS)
# The orientation residuals, in the order of the model's KINEMATIC_FRAMES.
_ROTATION_BLOCKS = (
    "left_sole_rotation",
    "right_sole_rotation",
    "torso_rotation",
    "pelvis_rotation",
)
# The blocks up to the pelvis orientation depend on the positions through
# Drake's Jacobians; the joint and base blocks are coordinates of the state.
_KINEMATIC_ROWS = RESIDUAL_ROWS["pelvis_rotation"].stop
# The value alone (line search) takes the residuals that are differences of
# vectors (60: CoM, sole positions, joints, base velocity) in one piece, and an
# orientation residual's squared norm as its squared angle, from a trace.
_LINEAR_BLOCKS = (
    "com_position",
    "com_velocity",
    "left_sole_position",
    "right_sole_position",
    "posture",
    "joint_velocity",
    "base_velocity",
)
_LINEAR_ROWS = np.concatenate(
    [np.arange(RESIDUAL_ROWS[b].start, RESIDUAL_ROWS[b].stop) for b in _LINEAR_BLOCKS]
)
# One weight per orientation residual: its blocks' three rows share it.
_ROTATION_ROWS = np.array([RESIDUAL_ROWS[b].start for b in _ROTATION_BLOCKS])
_POSTURE = RESIDUAL_ROWS["posture"]
_JOINT_VELOCITY = RESIDUAL_ROWS["joint_velocity"]
_BASE_VELOCITY = RESIDUAL_ROWS["base_velocity"]
_COM_VELOCITY = RESIDUAL_ROWS["com_velocity"]


@dataclasses.dataclass(frozen=True)
class KnotTargets:
    """The reference and the weights at a sequence of knots, evaluated once.

    Attributes:
        com_position: CoM targets (n, 3), m.
        com_velocity: CoM velocity targets (n, 3), m/s.
        sole_positions: Sole-centre targets (n, 2, 3) (left, right), m.
        rotations: Orientation targets (n, 4, 3, 3) of the left sole, right
            sole, torso and pelvis (the last two: upright, heading midway
            between the planned feet).
        weights: Residual weights (n, 72), including the final scale.
        contact: Planned contact (n, 2) (left, right) at each knot.
        linear_targets: Targets (n, 60) of the vector residuals, in the order
            CoM position and velocity, left and right sole positions, joint
            angles, joint velocities (0), base velocity (0).
        linear_weights: Their weights (n, 60).
        rotation_weights: Weights (n, 4) of the four orientation residuals.
    """

    com_position: FloatArray
    com_velocity: FloatArray
    sole_positions: FloatArray
    rotations: FloatArray
    weights: FloatArray
    contact: NDArray[np.bool_]
    linear_targets: FloatArray
    linear_weights: FloatArray
    rotation_weights: FloatArray

    def __len__(self) -> int:
        return int(self.com_position.shape[0])


class WholeBodyCost:
    """Evaluates the whole-body cost on a :class:`WholeBodyModel`, for many knots at once.

    The reference is evaluated once per knot (:meth:`targets`); the residuals
    and their Gauss-Newton derivatives are then computed for all knots together
    in numpy (:meth:`derivatives`), and the value alone for one knot
    (:meth:`value`, for the line search).

    Args:
        model: The controller's internal model (its double plant does the kinematics).
        config: The weights.
        nominal_joints: Posture target, joint angles in actuator order (21), rad.
        _checked: Internal: the caller has validated ``config`` already.
    """

    def __init__(
        self,
        model: WholeBodyModel,
        config: WholeBodyCostConfig,
        nominal_joints: FloatArray,
        *,
        _checked: bool = False,
    ) -> None:
        if not _checked:
            config.validate()
        self.model = model
        self.config = config
        nv, nq = model.nv, model.nq
        humanoid = model.humanoid
        # Joint angles and velocities sit after the 6 base velocity coordinates.
        self._joint_velocity_index = np.array(
            [j.velocity_start() for j in humanoid.actuated_joints]
        )
        self._joint_position_index = np.array(
            [j.position_start() for j in humanoid.actuated_joints]
        )
        self.nominal_joints = np.asarray(nominal_joints, dtype=float)
        self._nv, self._nq = nv, nq
        self._weight_table: dict[tuple[bool, bool, bool], FloatArray] = {}
        self._memo_reference: object | None = None
        self._memo: dict[int, tuple] = {}
        # Entries of x in the vector residuals: joint angles, joint and base velocities.
        self._value_index = np.concatenate(
            [self._joint_position_index, nq + self._joint_velocity_index, nq + np.arange(6)]
        )

    @staticmethod
    def _weights(c: WholeBodyCostConfig, stance: tuple[bool, bool]) -> FloatArray:
        """The weights (72) of the residual rows, ``stance`` the (left, right) contact."""
        block = {
            "com_position": c.com_position,
            "com_velocity": c.com_velocity,
            "torso_rotation": c.torso_rotation,
            "pelvis_rotation": c.pelvis_rotation,
            "posture": c.posture,
            "joint_velocity": c.joint_velocity,
            "base_velocity": c.base_velocity,
        }
        for side, down in zip(SIDES, stance, strict=True):
            block[f"{side}_sole_position"] = (
                c.stance_foot_position if down else c.swing_foot_position
            )
            block[f"{side}_sole_rotation"] = (
                c.stance_foot_rotation if down else c.swing_foot_rotation
            )
        return np.concatenate(
            [
                np.broadcast_to(np.asarray(block[name], dtype=float), (size,))
                for name, size in RESIDUAL_BLOCKS
            ]
        )

    # -- reference ----------------------------------------------------------
    def targets(
        self,
        reference: TrackingReference,
        times: Sequence[float],
        final: Sequence[bool],
        keys: Sequence[int] | None = None,
    ) -> KnotTargets:
        """Evaluate ``reference`` and the weights at ``times`` (s).

        Args:
            reference: What to track. It is taken as immutable: with ``keys``,
                the values of a knot already evaluated on the same object are
                reused.
            times: Knot times, s.
            final: Per knot, whether it is a final knot (state terms scaled by
                ``final_scale``).
            keys: Per knot, an integer naming its time (e.g. ``round(t / dt)``)
                under which its reference values are remembered for the next
                call with the same reference; None evaluates every knot.
        """
        n = len(times)
        c = self.config
        if keys is not None and self._memo_reference is not reference:
            self._memo_reference, self._memo = reference, {}
        com_p = np.empty((n, 3))
        com_v = np.empty((n, 3))
        soles = np.empty((n, 2, 3))
        rotations = np.empty((n, 4, 3, 3))
        weights = np.empty((n, _RESIDUAL_SIZE))
        contact = np.empty((n, 2), dtype=bool)
        for i, t in enumerate(times):
            row = self._memo.get(keys[i]) if keys is not None else None
            if row is None:
                row = self._reference_at(reference, t)
                if keys is not None:
                    self._memo[keys[i]] = row
            com_p[i], com_v[i], soles[i], rotations[i], contact[i] = row
            key = (bool(contact[i, 0]), bool(contact[i, 1]), bool(final[i]))
            if key not in self._weight_table:
                scale = c.final_scale if key[2] else 1.0
                self._weight_table[key] = scale * self._weights(c, key[:2])
            weights[i] = self._weight_table[key]
        if keys is not None:
            first = min(keys)
            for old in [k for k in self._memo if k < first]:
                del self._memo[old]
        linear = np.concatenate(
            [
                com_p,
                com_v,
                soles.reshape(n, 6),
                np.broadcast_to(self.nominal_joints, (n, self.nominal_joints.size)),
                np.zeros((n, _RESIDUAL_SIZE - _POSTURE.stop)),
            ],
            axis=1,
        )
        return KnotTargets(
            com_p,
            com_v,
            soles,
            rotations,
            weights,
            contact,
            linear,
            weights[:, _LINEAR_ROWS],
            weights[:, _ROTATION_ROWS],
        )

    def _reference_at(self, reference: TrackingReference, t: float) -> tuple:
        """CoM position and velocity, sole positions (2, 3), orientation targets
        (4, 3, 3) and contact (2) of ``reference`` at ``t``."""
        soles = np.empty((2, 3))
        rotations = np.empty((4, 3, 3))
        contact = np.empty(2, dtype=bool)
        sin_sum = cos_sum = 0.0
        for j, side in enumerate(SIDES):
            contact[j] = bool(reference.contact(side, t))
            lead = 0.0 if contact[j] else self.config.swing_lead
            X = reference.foot_pose(side, t + lead).GetAsMatrix34()
            soles[j] = X[:, 3]
            rotations[j] = X[:, :3]
            # The yaw of RollPitchYaw (the planned soles are level).
            yaw = math.atan2(X[1, 0], X[0, 0])
            sin_sum += math.sin(yaw)
            cos_sum += math.cos(yaw)
        heading = math.atan2(sin_sum, cos_sum)
        ch, sh = math.cos(heading), math.sin(heading)
        rotations[2] = rotations[3] = ((ch, -sh, 0.0), (sh, ch, 0.0), (0.0, 0.0, 1.0))
        return reference.com_position(t), reference.com_velocity(t), soles, rotations, contact

    # -- residuals ----------------------------------------------------------
    def _residuals(
        self,
        x: FloatArray,
        com_p: FloatArray,
        com_v: FloatArray,
        positions: FloatArray,
        rotations: FloatArray,
        targets: KnotTargets,
        knots: slice,
    ) -> FloatArray:
        """State residuals (n, 72) of the points ``x`` (n, 55) against ``targets[knots]``."""
        rows = RESIDUAL_ROWS
        r = np.empty((x.shape[0], _RESIDUAL_SIZE))
        r[:, rows["com_position"]] = com_p - targets.com_position[knots]
        r[:, _COM_VELOCITY] = com_v - targets.com_velocity[knots]
        soles = targets.sole_positions[knots]
        for j, side in enumerate(SIDES):
            r[:, rows[f"{side}_sole_position"]] = positions[:, j] - soles[:, j]
        # Orientation errors log(R R_ref') of the soles, torso and pelvis.
        errors = rotation_log(rotations @ np.swapaxes(targets.rotations[knots], -1, -2))
        for j, name in enumerate(_ROTATION_BLOCKS):
            r[:, rows[name]] = errors[:, j]
        r[:, _POSTURE] = x[:, self._joint_position_index] - self.nominal_joints
        velocities = x[:, self._nq :]
        r[:, _JOINT_VELOCITY] = velocities[:, self._joint_velocity_index]
        r[:, _BASE_VELOCITY] = velocities[:, :6]
        return r

    def value(
        self,
        kinematics: Kinematics,
        x: FloatArray,
        u: FloatArray | None,
        targets: KnotTargets,
        i: int,
    ) -> float:
        """Cost of one knot: the state terms at knot ``i`` of ``targets``, plus the
        torque term when ``u`` is given (a running knot)."""
        k = kinematics
        measured = np.concatenate(
            [k.com_position, k.com_velocity, k.positions[:2].reshape(6), x[self._value_index]]
        )
        e = measured - targets.linear_targets[i]
        # |log(R R_ref')|^2 = angle^2, cos(angle) = (trace(R R_ref') - 1) / 2.
        traces = np.einsum("bij,bij->b", k.rotations, targets.rotations[i])
        angles = np.arccos(np.minimum(np.maximum(0.5 * (traces - 1.0), -1.0), 1.0))
        value = 0.5 * float(targets.linear_weights[i] @ (e * e))
        value += 0.5 * float(targets.rotation_weights[i] @ (angles * angles))
        if u is not None:
            value += 0.5 * self.config.torque * float(u @ u)
        return value

    def derivatives(
        self,
        kinematics: Sequence[Kinematics],
        xs: FloatArray,
        us: FloatArray,
        targets: KnotTargets,
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Values, gradients and Gauss-Newton Hessians of the state terms at all knots.

        Args:
            kinematics: Per knot, with Jacobians (n of them).
            xs: The points (n, 55).
            us: Controls (m, nu) of the first m <= n knots (their torque terms
                enter the values only; their control derivatives are constant).
            targets: The n knots' targets.

        Returns:
            ``(values (n,), lx (n, 54), lxx (n, 54, 54))``.
        """
        n, nv = len(kinematics), self._nv
        r = self._residuals(
            xs,
            np.array([k.com_position for k in kinematics]),
            np.array([k.com_velocity for k in kinematics]),
            np.array([k.positions for k in kinematics]),
            np.array([k.rotations for k in kinematics]),
            targets,
            slice(None),
        )
        w = targets.weights
        wr = w * r
        values = 0.5 * np.einsum("ni,ni->n", wr, r)
        values[: us.shape[0]] += 0.5 * self.config.torque * np.einsum("ni,ni->n", us, us)
        # Position Jacobian of the kinematic rows (those of the CoM velocity
        # have none; they depend on v through the CoM Jacobian).
        rows = RESIDUAL_ROWS
        J = np.zeros((n, _KINEMATIC_ROWS, nv))
        J_com = np.array([k.com_jacobian for k in kinematics])
        frames = np.array([k.jacobians for k in kinematics])  # angular rows, then linear
        J[:, rows["com_position"]] = J_com
        for j, side in enumerate(SIDES):
            J[:, rows[f"{side}_sole_position"]] = frames[:, j, 3:]
        for j, name in enumerate(_ROTATION_BLOCKS):
            J[:, rows[name]] = frames[:, j, :3]
        lx = np.zeros((n, 2 * nv))
        lxx = np.zeros((n, 2 * nv, 2 * nv))
        k = _KINEMATIC_ROWS
        lx[:, :nv] = np.einsum("nij,ni->nj", J, wr[:, :k])
        lxx[:, :nv, :nv] = np.einsum("nij,nik->njk", J, w[:, :k, None] * J)
        lx[:, nv:] = np.einsum("nij,ni->nj", J_com, wr[:, _COM_VELOCITY])
        lxx[:, nv:, nv:] = np.einsum("nij,nik->njk", J_com, w[:, _COM_VELOCITY, None] * J_com)
        # The joint and base terms are the coordinates themselves: diagonal.
        q_rows = self._joint_velocity_index
        v_rows = nv + self._joint_velocity_index
        lx[:, q_rows] += wr[:, _POSTURE]
        lxx[:, q_rows, q_rows] += w[:, _POSTURE]
        lx[:, v_rows] += wr[:, _JOINT_VELOCITY]
        lxx[:, v_rows, v_rows] += w[:, _JOINT_VELOCITY]
        lx[:, nv : nv + 6] += wr[:, _BASE_VELOCITY]
        base = np.arange(nv, nv + 6)
        lxx[:, base, base] += w[:, _BASE_VELOCITY]
        return values, lx, lxx

    def control_terms(self, u: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(lu, luu, lux)`` of the torque term at control ``u`` (21)."""
        nu = u.shape[0]
        return (
            self.config.torque * u,
            self.config.torque * np.eye(nu),
            np.zeros((nu, 2 * self._nv)),
        )
