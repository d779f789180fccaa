"""The controller's internal model of the humanoid: one SAP step and its Jacobians.

The iLQG controller plans on its own discrete MultibodyPlant (SAP, 0.01 s step,
the nominal ground friction), not on the simulated one. This module gives it:

* points ``x = [q (28), v (27)]`` with a unit quaternion for the pelvis, and
  tangent vectors ``dx = [dq (27), dv (27)]`` where ``dq`` uses the velocity
  coordinates: the pelvis rotation as a rotation vector in the world frame
  (Drake's floating-base angular velocity is expressed in the world frame), the
  pelvis translation and the joint angles as themselves;
* :meth:`WholeBodyModel.step`: one discrete step ``x[k+1] = f(x[k], u[k])``;
* :meth:`WholeBodyModel.step_derivatives`: the tangent Jacobians of that step,
  from AutoDiffXd on the same plant (75 derivatives: 27 + 27 + 21);
* kinematics with velocity-coordinate Jacobians (CoM, sole poses, torso
  orientation) for the tracking cost.

A position perturbation ``dq`` acts through ``q(dq) = q + N(q) dq`` with Drake's
velocity-to-qdot map ``N``, so a Jacobian with respect to ``v`` (Drake's
``CalcJacobian*`` with ``JacobianWrtVariable.kV``) is also the Jacobian with
respect to ``dq``.
"""

import dataclasses
import math

import numpy as np
from numpy.typing import NDArray
from pydrake.autodiffutils import ExtractGradient, ExtractValue, InitializeAutoDiff
from pydrake.geometry import CollisionFilterDeclaration, CollisionFilterManager, GeometrySet
from pydrake.math import RigidTransform
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import DiagramBuilder

from rwalk_drake.common.checks import one_of
from rwalk_drake.control.floating_base_state_space import FloatingBaseStateSpace
from rwalk_drake.robot.humanoid import SIDES, Humanoid, PlantConfig, Side, add_humanoid_plant

FloatArray = NDArray[np.float64]

#: The internal model's backends (:attr:`WholeBodyModelConfig.backend`).
MODEL_BACKENDS = ("drake", "mujoco")


@dataclasses.dataclass
class WholeBodyModelConfig:
    """The controller's internal plant.

    Args:
        time_step: Model step, s; also the control period of iLQG (0.01 s).
        friction: Friction coefficient the controller assumes, dimensionless.
        discrete_contact_approximation: SAP variant, as in :class:`PlantConfig`.
        penetration_allowance: Point-contact penetration allowance, m.
        backend: What computes the model: "drake" (this module's SAP plant) or
            "mujoco" (:mod:`rwalk_drake.control.mujoco_model`, the MJCF twin).
    """

    time_step: float = 0.01
    friction: float = 1.0
    discrete_contact_approximation: str = "sap"
    penetration_allowance: float = 0.001
    backend: str = "drake"

    def plant_config(self) -> PlantConfig:
        """The equivalent :class:`PlantConfig`."""
        return PlantConfig(
            time_step=self.time_step,
            friction=self.friction,
            discrete_contact_approximation=self.discrete_contact_approximation,
            penetration_allowance=self.penetration_allowance,
        )

    def validate(self) -> None:
        """Raise :class:`ConfigError` if a field is out of range."""
        self.plant_config().validate()
        one_of("controller.model.backend", self.backend, MODEL_BACKENDS)


def rotation_log(R: FloatArray) -> FloatArray:
    """Rotation vectors (rad) of rotation matrices (the SO(3) logarithm).

    Args:
        R: One rotation matrix (3, 3) or a stack of them (..., 3, 3).

    Returns:
        The rotation vectors (..., 3), angles in [0, pi], equal to Drake's
        ``RotationMatrix(R).ToAngleAxis()`` angle times axis.
    """
    R = np.asarray(R, dtype=float)
    shape = R.shape[:-2]
    R = R.reshape(-1, 3, 3)
    trace = R[..., 0, 0] + R[..., 1, 1] + R[..., 2, 2]
    cos = np.minimum(np.maximum(0.5 * (trace - 1.0), -1.0), 1.0)
    angle = np.arccos(cos)
    # 2 sin(angle) axis, from the skew-symmetric part.
    s = np.empty((*R.shape[:-2], 3))
    s[..., 0] = R[..., 2, 1] - R[..., 1, 2]
    s[..., 1] = R[..., 0, 2] - R[..., 2, 0]
    s[..., 2] = R[..., 1, 0] - R[..., 0, 1]
    # angle / (2 sin angle), with its Taylor series near 0 (sin is then ~angle).
    small = angle < 1e-4
    sin = np.sin(angle)
    sin[small] = 1.0
    scale = 0.5 * angle / sin
    scale[small] = 0.5 + angle[small] ** 2 / 12.0
    w = scale[..., None] * s
    near_pi = angle > math.pi - 1e-3
    if near_pi.any():
        # sin(angle) ~ 0: the axis from the symmetric part (1 - cos) a a' instead.
        Rp = R[near_pi]
        B = 0.5 * (Rp + np.swapaxes(Rp, -1, -2)) - cos[near_pi][:, None, None] * np.eye(3)
        diagonal = np.diagonal(B, axis1=-2, axis2=-1)
        i = np.argmax(diagonal, axis=-1)
        column = B[np.arange(B.shape[0]), :, i]
        axis = column / np.linalg.norm(column, axis=-1, keepdims=True)
        sign = np.where(np.einsum("ni,ni->n", axis, s[near_pi]) < 0.0, -1.0, 1.0)
        w[near_pi] = (sign * angle[near_pi])[:, None] * axis
    return w.reshape(*shape, 3)


def rotation_exp(w: FloatArray) -> FloatArray:
    """Rotation matrix of a rotation vector ``w`` (rad) (the SO(3) exponential)."""
    angle = float(np.linalg.norm(w))
    if angle < 1e-12:
        K = _skew(w)
        return np.eye(3) + K
    K = _skew(w / angle)
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * (K @ K)


def _skew(w: FloatArray) -> FloatArray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


@dataclasses.dataclass(frozen=True)
class Kinematics:
    """What the tracking cost needs of one state, in the world frame.

    Frames are, in this order, the left sole, the right sole, the torso and
    the pelvis (:data:`KINEMATIC_FRAMES`).

    Attributes:
        com_position: CoM position (3), m.
        com_velocity: CoM velocity (3), m/s.
        positions: Frame origins (4, 3), m.
        rotations: Frame orientations (4, 3, 3).
        com_jacobian: CoM position Jacobian (3, 27) in the velocity coordinates,
            or None.
        jacobians: Spatial Jacobians (4, 6, 27) of the frames, rows
            ``[angular; translational]``, or None.
    """

    com_position: FloatArray
    com_velocity: FloatArray
    positions: FloatArray
    rotations: FloatArray
    com_jacobian: FloatArray | None = None
    jacobians: FloatArray | None = None


#: The frames of :class:`Kinematics`, in order.
KINEMATIC_FRAMES = ("left_sole", "right_sole", "torso", "pelvis")


class WholeBodyModel:
    """One discrete SAP step of the humanoid, with tangent-space Jacobians.

    Args:
        config: The internal plant; :class:`WholeBodyModelConfig` defaults.
        _checked: Internal: the caller has validated ``config`` already.
    """

    def __init__(
        self, config: WholeBodyModelConfig | None = None, *, _checked: bool = False
    ) -> None:
        self.config = config or WholeBodyModelConfig()
        if not _checked:
            self.config.validate()
        builder = DiagramBuilder()
        parts = add_humanoid_plant(
            builder, self.config.plant_config(), use_sampled_output_ports=False, _checked=True
        )
        self.plant = parts.plant
        self.humanoid: Humanoid = parts.humanoid
        self._diagram = builder.Build()
        self._context = self._diagram.CreateDefaultContext()
        self._plant_context = self.plant.GetMyMutableContextFromRoot(self._context)

        self._diagram_ad = self._diagram.ToAutoDiffXd()
        self._plant_ad = self._diagram_ad.GetSubsystemByName(self.plant.get_name())
        self._context_ad = self._diagram_ad.CreateDefaultContext()
        self._plant_context_ad = self._plant_ad.GetMyMutableContextFromRoot(self._context_ad)

        self.nq = self.plant.num_positions()
        self.nv = self.plant.num_velocities()
        self.nu = self.plant.num_actuators()
        self.nx = 2 * self.nv
        self.state_space = FloatingBaseStateSpace(self.nq, self.nv)
        self.time_step = self.config.time_step
        self.u_min = -self.humanoid.effort_limit
        self.u_max = self.humanoid.effort_limit
        self._actuation_port = self.plant.get_actuation_input_port()
        self._actuation_port_ad = self._plant_ad.get_actuation_input_port()
        n_derivatives = self.nx + self.nu
        self._seed_v = np.zeros((self.nv, n_derivatives))
        self._seed_v[:, self.nv : 2 * self.nv] = np.eye(self.nv)
        self._seed_u = np.zeros((self.nu, n_derivatives))
        self._seed_u[:, self.nx :] = np.eye(self.nu)
        self._world = self.plant.world_frame()
        self._kinematic_frames = (
            self.humanoid.sole_frames["left"],
            self.humanoid.sole_frames["right"],
            self.humanoid.torso.body_frame(),
            self.humanoid.pelvis.body_frame(),
        )

        # Contact schedule: a foot planned in swing gets no contact with the
        # ground in the model (see set_contact_mode).
        scene_graph = parts.scene_graph
        scene_graph_ad = self._diagram_ad.GetSubsystemByName(scene_graph.get_name())
        self._filter_managers = [
            scene_graph.collision_filter_manager(
                scene_graph.GetMyMutableContextFromRoot(self._context)
            ),
            scene_graph_ad.collision_filter_manager(
                scene_graph_ad.GetMyMutableContextFromRoot(self._context_ad)
            ),
        ]
        ground = GeometrySet(self.plant.GetCollisionGeometriesForBody(self.plant.world_body()))
        self._swing_filters = {
            side: CollisionFilterDeclaration().ExcludeBetween(
                GeometrySet(
                    self.plant.GetCollisionGeometriesForBody(self.humanoid.foot_bodies[side])
                ),
                ground,
            )
            for side in SIDES
        }
        self._contact_mode = (True, True)
        self._filter_ids: list[tuple[CollisionFilterManager, object]] = []
        self._state_is_set = False
        self._state_key = b""

    # -- contact schedule ---------------------------------------------------
    def set_contact_mode(self, left: bool, right: bool) -> None:
        """Let (True) or forbid (False) each sole to touch the ground in the model.

        The controller plans over the pattern generator's contact schedule: a
        foot in swing has no contact in the model, so lifting it is a free
        motion in the Jacobians rather than a change of a stiff contact force.
        """
        mode = (bool(left), bool(right))
        if mode == self._contact_mode:
            return
        for manager, declaration_id in self._filter_ids:
            manager.RemoveDeclaration(declaration_id)
        self._filter_ids = []
        for side, enabled in zip(SIDES, mode, strict=True):
            if not enabled:
                for manager in self._filter_managers:
                    self._filter_ids.append(
                        (manager, manager.ApplyTransient(self._swing_filters[side]))
                    )
        self._contact_mode = mode
        # The plant's caches do not see the collision filters change: the next
        # set_state must invalidate them.
        self._state_is_set = False

    # -- points and tangent vectors --------------------------------------
    def difference(self, x_from: FloatArray, x_to: FloatArray) -> FloatArray:
        """Tangent vector ``dx`` (54) with ``integrate(x_from, dx) == x_to``."""
        return self.state_space.difference(x_from, x_to)

    def integrate(self, x: FloatArray, dx: FloatArray) -> FloatArray:
        """The point ``x (+) dx``: rotate the pelvis by ``dx[:3]`` in the world frame."""
        return self.state_space.integrate(x, dx)

    # -- dynamics ---------------------------------------------------------
    def step(self, x: FloatArray, u: FloatArray) -> FloatArray:
        """One discrete step of the internal plant: ``x[k+1]`` (55) from ``x``, ``u``.

        The returned quaternion is normalised. NaN in, NaN out (also when SAP
        fails to converge): the caller checks.
        """
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(u))):
            return np.full(self.nq + self.nv, np.nan)
        self.set_state(x)
        self._actuation_port.FixValue(self._plant_context, u)
        try:
            update = self.plant.EvalUniquePeriodicDiscreteUpdate(self._plant_context)
        except RuntimeError:  # SAP did not converge: a trial the solver rejects.
            return np.full(self.nq + self.nv, np.nan)
        x_next = update.value().copy().reshape(-1)
        norm = np.linalg.norm(x_next[:4])
        if norm > 0:
            x_next[:4] /= norm
        return x_next

    def step_derivatives(
        self, x: FloatArray, u: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Next state and the tangent Jacobians of the step, from AutoDiffXd.

        Returns:
            ``(x_next, fx, fu)``: the next point (55), ``fx`` (54 x 54) and ``fu``
            (54 x 21) with ``difference(x_next, f(x (+) dx, u + du)) ~= fx dx + fu du``.
            All NaN if ``x`` or ``u`` is not finite.
        """
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(u))):
            nan = np.nan
            return (
                np.full(self.nq + self.nv, nan),
                np.full((self.nx, self.nx), nan),
                np.full((self.nx, self.nu), nan),
            )
        q, v = x[: self.nq], x[self.nq :]
        self._state_is_set = False  # The double plant's positions are written below.
        self.plant.SetPositions(self._plant_context, q)
        N = self.plant.MakeVelocityToQDotMap(self._plant_context).toarray()
        seed_q = np.zeros((self.nq, self.nx + self.nu))
        seed_q[:, : self.nv] = N
        q_ad = InitializeAutoDiff(q, seed_q)
        v_ad = InitializeAutoDiff(v, self._seed_v)
        u_ad = InitializeAutoDiff(u, self._seed_u)
        self._plant_ad.SetPositionsAndVelocities(
            self._plant_context_ad, np.concatenate([q_ad, v_ad]).reshape(-1)
        )
        self._actuation_port_ad.FixValue(self._plant_context_ad, u_ad.reshape(-1))
        try:
            result = self._plant_ad.EvalUniquePeriodicDiscreteUpdate(self._plant_context_ad)
        except RuntimeError:  # SAP did not converge.
            return self.step_derivatives(np.full_like(x, np.nan), u)
        x_next_ad = result.value().reshape(-1)
        x_next = ExtractValue(x_next_ad).reshape(-1)
        gradient = ExtractGradient(x_next_ad)
        norm = np.linalg.norm(x_next[:4])
        x_next[:4] /= norm
        self.plant.SetPositions(self._plant_context, x_next[: self.nq])
        N_plus = self.plant.MakeQDotToVelocityMap(self._plant_context).toarray()
        jac = np.empty((self.nx, self.nx + self.nu))
        # The normalisation's Jacobian is a projection that N+ already applies,
        # up to the norm (close to 1); divide it out for the quaternion rows.
        jac[: self.nv] = N_plus @ np.vstack([gradient[:4] / norm, gradient[4 : self.nq]])
        jac[self.nv :] = gradient[self.nq :]
        return x_next, jac[:, : self.nx], jac[:, self.nx :]

    # -- kinematics for the cost ------------------------------------------
    def set_state(self, x: FloatArray) -> None:
        """Set the double plant's state (for the kinematic queries below).

        A state equal, bit for bit, to the one this method set last is left
        alone, so that the plant's cached kinematics survive (the cost at a
        knot and the step from it share them). Whatever else writes the
        double plant's state clears ``_state_is_set``.
        """
        x = np.ascontiguousarray(x, dtype=float)
        key = x.tobytes()
        if not (self._state_is_set and key == self._state_key):
            self.plant.SetPositionsAndVelocities(self._plant_context, x)
            self._state_key = key
            self._state_is_set = True

    def kinematics(self, x: FloatArray, jacobian: bool = True) -> Kinematics:
        """CoM and the poses of the :data:`KINEMATIC_FRAMES` at ``x`` (with Jacobians)."""
        self.set_state(x)
        plant, ctx, world = self.plant, self._plant_context, self._world
        positions = np.empty((len(self._kinematic_frames), 3))
        rotations = np.empty((len(self._kinematic_frames), 3, 3))
        for i, frame in enumerate(self._kinematic_frames):
            X = frame.CalcPoseInWorld(ctx).GetAsMatrix34()
            rotations[i] = X[:, :3]
            positions[i] = X[:, 3]
        p_com = plant.CalcCenterOfMassPositionInWorld(ctx)
        if not jacobian:
            v_com = plant.CalcCenterOfMassTranslationalVelocityInWorld(ctx)
            return Kinematics(p_com, v_com, positions, rotations)
        J_com = plant.CalcJacobianCenterOfMassTranslationalVelocity(
            ctx, JacobianWrtVariable.kV, world, world
        )
        v_com = J_com @ x[self.nq :]
        jacobians = np.empty((len(self._kinematic_frames), 6, self.nv))
        origin = np.zeros(3)
        for i, frame in enumerate(self._kinematic_frames):
            jacobians[i] = plant.CalcJacobianSpatialVelocity(
                ctx, JacobianWrtVariable.kV, frame, origin, world, world
            )
        return Kinematics(p_com, v_com, positions, rotations, J_com, jacobians)

    def com(self, jacobian: bool = True) -> tuple[FloatArray, FloatArray, FloatArray | None]:
        """CoM position (3), velocity (3), and the position Jacobian (3 x 27) or None."""
        ctx = self._plant_context
        p = self.plant.CalcCenterOfMassPositionInWorld(ctx)
        if not jacobian:
            return p, self.plant.CalcCenterOfMassTranslationalVelocityInWorld(ctx), None
        J = self.plant.CalcJacobianCenterOfMassTranslationalVelocity(
            ctx, JacobianWrtVariable.kV, self._world, self._world
        )
        v = J @ self.plant.GetVelocities(ctx)
        return p, v, J

    def frame_pose(self, frame, jacobian: bool = True) -> tuple[RigidTransform, FloatArray | None]:
        """World pose of ``frame`` and its spatial Jacobian (6 x 27: [w; v]) or None."""
        ctx = self._plant_context
        X = frame.CalcPoseInWorld(ctx)
        if not jacobian:
            return X, None
        J = self.plant.CalcJacobianSpatialVelocity(
            ctx, JacobianWrtVariable.kV, frame, np.zeros(3), self._world, self._world
        )
        return X, J

    def sole_pose(
        self, side: Side, jacobian: bool = True
    ) -> tuple[RigidTransform, FloatArray | None]:
        """World pose of the sole frame ``side`` and its spatial Jacobian (or None)."""
        return self.frame_pose(self.humanoid.sole_frames[side], jacobian)


__all__ = [
    "KINEMATIC_FRAMES",
    "MODEL_BACKENDS",
    "SIDES",
    "Kinematics",
    "WholeBodyModel",
    "WholeBodyModelConfig",
    "rotation_exp",
    "rotation_log",
]
