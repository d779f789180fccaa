"""How the simulated humanoid differs from the model the planner and the controller use.

:class:`ModelErrors` holds one rollout's realised plant-side errors (the
scenario's ranges are drawn in :mod:`rwalk_drake.experiment.model_error_schedule`):
a payload on the torso, per-body mass and inertia scale errors, an offset of
the torso's centre of mass, extra joint damping and Coulomb friction, an
actuation delay and torque noise, and noise and a bias on the measured state.
The default is no error at all, and a rollout without errors is built and run
exactly as before (:meth:`ModelErrors.any`).

The inertial and damping errors are *parameters* of the simulated plant's
Context (:func:`apply_model_errors`); the plant's default parameters, and so
every context made with ``CreateDefaultContext`` (the controller's model, the
CoM the pattern generator replans from, the standing pose), stay nominal.
The others are LeafSystems of :mod:`rwalk_drake.sim` placed around the plant.
"""

# No `from __future__ import annotations`: this dataclass loads from YAML.

import dataclasses

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex, RigidBody, RotationalInertia, SpatialInertia
from pydrake.systems.framework import Context

from rwalk_drake.common.checks import finite, finite_vector, interval, non_negative, positive
from rwalk_drake.common.errors import ConfigError

#: Sub-seeds of the draws made from a rollout's seed, one stream each
#: (``numpy.random.default_rng([seed, stream])``).
BODY_SCALE_STREAM = 101
ANGLE_BIAS_STREAM = 102
TORQUE_NOISE_STREAM = 103
MEASUREMENT_NOISE_STREAM = 104

#: How close to an integer number of plant steps an actuation delay must be
#: (relative to one step).
DELAY_STEP_TOLERANCE = 1e-9


def delay_steps(name: str, delay: float, time_step: float) -> int:
    """``delay`` (s) as a whole number of plant steps of ``time_step`` (s).

    Raises:
        ConfigError: ``delay`` is negative, not finite, or not a multiple of
            ``time_step`` (the message names ``name``).
    """
    non_negative(name, delay, "s")
    steps = delay / time_step
    if abs(steps - round(steps)) > DELAY_STEP_TOLERANCE * max(1.0, steps):
        raise ConfigError(
            f"{name} must be a multiple of the plant step {time_step:g} s; got {delay!r} s "
            f"({steps:.4g} steps)."
        )
    return round(steps)


def scale(name: str, value: float) -> float:
    """A fractional scale error: a finite number above -1 (a scale above -100 %)."""
    if not (finite(name, value) > -1.0):
        raise ConfigError(
            f"{name} must stay above -1 (a scale error at or below -100 % leaves no mass or "
            f"inertia); got {value!r}."
        )
    return float(value)


def scale_range(name: str, value: list[float]) -> tuple[float, float]:
    """A range of fractional scale errors: [low, high] with -1 < low (a scale above -100 %)."""
    low, high = interval(name, value)
    if low <= -1.0:
        raise ConfigError(
            f"{name} must stay above -1 (a scale error at or below -100 % leaves no mass or "
            f"inertia); got {value!r}."
        )
    return low, high


@dataclasses.dataclass
class ModelErrors:
    """One rollout's plant-side errors (all zero: the plant is the model).

    Args:
        payload_mass: A point mass rigidly fixed to the torso, kg (>= 0).
        payload_offset: Its position in the torso frame, m.
        mass_scale_range: Each body's mass is multiplied by 1 + e, e drawn
            uniformly in [low, high] for each body independently from the
            rollout's seed ([e, e]: every body by e); low > -1.
        inertia_scale_range: The same for each body's rotational inertia about
            its centre of mass, drawn independently of the mass.
        torso_com_offset: Shift of the torso's centre of mass in its frame, m
            (its central inertia unchanged).
        joint_damping: Viscous damping added to every actuated joint's own,
            N m s/rad (>= 0).
        coulomb_friction: Coulomb friction torque of every actuated joint, N m
            (>= 0), smoothed as ``-coulomb_friction * tanh(v / coulomb_velocity)``.
        coulomb_velocity: The smoothing velocity v0 of the friction, rad/s (> 0).
        actuation_delay: The controller's torques reach the plant this late, s
            (a multiple of the plant step).
        torque_noise: Standard deviation of a Gaussian torque added to every
            actuator at every plant step, N m (>= 0).
        angle_noise: Standard deviation of the Gaussian noise on every measured
            joint angle and on the measured pelvis orientation (a rotation
            vector, per axis), rad (>= 0).
        velocity_noise: The same on the joint velocities and the pelvis angular
            velocity, rad/s (>= 0).
        linear_velocity_noise: The same on the pelvis linear velocity, m/s (>= 0).
        angle_bias_range: A constant bias on each measured joint angle and each
            axis of the pelvis orientation, rad, drawn for each of them
            uniformly in [low, high] from the rollout's seed.
    """

    payload_mass: float = 0.0
    payload_offset: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    mass_scale_range: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0])
    inertia_scale_range: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0])
    torso_com_offset: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    joint_damping: float = 0.0
    coulomb_friction: float = 0.0
    coulomb_velocity: float = 0.1
    actuation_delay: float = 0.0
    torque_noise: float = 0.0
    angle_noise: float = 0.0
    velocity_noise: float = 0.0
    linear_velocity_noise: float = 0.0
    angle_bias_range: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0])

    def validate(self, time_step: float) -> None:
        """Raise :class:`ConfigError` naming the first bad field.

        Args:
            time_step: The plant step, s (the actuation delay is a multiple of it).
        """
        p = "model_errors."
        non_negative(p + "payload_mass", self.payload_mass, "kg")
        finite_vector(p + "payload_offset", self.payload_offset, 3, "m")
        scale_range(p + "mass_scale_range", self.mass_scale_range)
        scale_range(p + "inertia_scale_range", self.inertia_scale_range)
        finite_vector(p + "torso_com_offset", self.torso_com_offset, 3, "m")
        non_negative(p + "joint_damping", self.joint_damping, "N m s/rad")
        non_negative(p + "coulomb_friction", self.coulomb_friction, "N m")
        positive(p + "coulomb_velocity", self.coulomb_velocity, "rad/s")
        delay_steps(p + "actuation_delay", self.actuation_delay, time_step)
        non_negative(p + "torque_noise", self.torque_noise, "N m")
        non_negative(p + "angle_noise", self.angle_noise, "rad")
        non_negative(p + "velocity_noise", self.velocity_noise, "rad/s")
        non_negative(p + "linear_velocity_noise", self.linear_velocity_noise, "m/s")
        interval(p + "angle_bias_range", self.angle_bias_range, unit="rad")

    def changes_inertia(self) -> bool:
        """Whether a body's mass, centre of mass or inertia differs from the model's."""
        return bool(
            self.payload_mass != 0.0
            or any(self.mass_scale_range)
            or any(self.inertia_scale_range)
            or any(self.torso_com_offset)
        )

    def changes_parameters(self) -> bool:
        """Whether the plant's Context parameters differ from its defaults (inertia, damping)."""
        return self.changes_inertia() or self.joint_damping != 0.0

    def acts(self) -> bool:
        """Whether the torques reach the plant late or noisy."""
        return self.actuation_delay != 0.0 or self.torque_noise != 0.0

    def measures(self) -> bool:
        """Whether the state the controller and the planner read is noisy or biased."""
        return bool(
            self.angle_noise != 0.0
            or self.velocity_noise != 0.0
            or self.linear_velocity_noise != 0.0
            or any(self.angle_bias_range)
        )

    def any(self) -> bool:
        """Whether the plant differs from the model at all."""
        return (
            self.changes_parameters() or self.acts() or self.measures() or self.coulomb_friction > 0
        )

    def angle_bias(self, seed: int, count: int) -> np.ndarray:
        """The constant bias of ``count`` measured angles, rad, drawn from ``seed``."""
        rng = np.random.default_rng([seed, ANGLE_BIAS_STREAM])
        return rng.uniform(*self.angle_bias_range, size=count)


def scaled_bodies(plant: MultibodyPlant, instance: ModelInstanceIndex) -> list[RigidBody]:
    """The bodies whose inertia a scale error changes: those of ``instance`` with mass, in order."""
    bodies = [plant.get_body(i) for i in plant.GetBodyIndices(instance)]
    return [b for b in bodies if b.default_mass() > 0.0]


def body_scales(
    errors: ModelErrors, bodies: list[RigidBody], seed: int
) -> dict[str, tuple[float, float]]:
    """Each body's (mass, inertia) fractional error, drawn from ``seed`` in the body order."""
    rng = np.random.default_rng([seed, BODY_SCALE_STREAM])
    scales = {}
    for body in bodies:
        mass = float(rng.uniform(*errors.mass_scale_range))
        inertia = float(rng.uniform(*errors.inertia_scale_range))
        scales[body.name()] = (mass, inertia)
    return scales


def _central_matrix(inertia: SpatialInertia) -> np.ndarray:
    """The rotational inertia about the centre of mass, kg m^2 (3 x 3)."""
    mass, com = inertia.get_mass(), inertia.get_com()
    about_origin = inertia.CalcRotationalInertia().CopyToFullMatrix3()
    return about_origin - mass * (float(com @ com) * np.eye(3) - np.outer(com, com))


def _spatial_inertia(mass: float, com: np.ndarray, central: np.ndarray) -> SpatialInertia:
    """A body's spatial inertia from its mass (kg), CoM (m) and central inertia (kg m^2)."""
    c = central
    rotational = RotationalInertia(c[0, 0], c[1, 1], c[2, 2], c[0, 1], c[0, 2], c[1, 2])
    return SpatialInertia.MakeFromCentralInertia(mass, com, rotational)


def perturbed_inertia(
    nominal: SpatialInertia,
    scale: tuple[float, float],
    com_offset: np.ndarray | None = None,
    payload: tuple[float, np.ndarray] | None = None,
) -> SpatialInertia:
    """A body's inertia with its scale errors, then a CoM shift, then a point-mass payload.

    Args:
        nominal: The model's spatial inertia about the body origin, body frame.
        scale: (mass, inertia) fractional errors: mass times 1 + e_m, central
            rotational inertia times 1 + e_I, the CoM where it was.
        com_offset: Shift of the CoM in the body frame, m.
        payload: (mass in kg, position in the body frame in m) of a point mass.
    """
    mass = nominal.get_mass() * (1.0 + scale[0])
    com = np.array(nominal.get_com())
    central = _central_matrix(nominal) * (1.0 + scale[1])
    if com_offset is not None:
        com = com + com_offset
    if payload is not None and payload[0] > 0.0:
        m_p, p = payload[0], np.asarray(payload[1], dtype=float)
        total = mass + m_p
        combined = (mass * com + m_p * p) / total
        for m, c in ((mass, com), (m_p, p)):
            d = c - combined
            central = central + m * (float(d @ d) * np.eye(3) - np.outer(d, d))
        mass, com = total, combined
    return _spatial_inertia(mass, com, central)


def apply_model_errors(
    plant: MultibodyPlant,
    context: Context,
    instance: ModelInstanceIndex,
    errors: ModelErrors,
    seed: int,
    torso: str = "torso",
) -> None:
    """Set the inertial and damping errors in the plant's ``context`` (its parameters).

    Args:
        plant: The simulated plant (finalized).
        context: The plant's own context in the simulation.
        instance: The humanoid's model instance.
        errors: The realised errors (validated).
        seed: The rollout's seed (the per-body scale draws).
        torso: The body that carries the payload and whose CoM moves.
    """
    if errors.changes_inertia():
        bodies = scaled_bodies(plant, instance)
        scales = body_scales(errors, bodies, seed)
        offset = np.asarray(errors.torso_com_offset, dtype=float)
        payload = (errors.payload_mass, np.asarray(errors.payload_offset, dtype=float))
        for body in bodies:
            is_torso = body.name() == torso
            inertia = perturbed_inertia(
                body.default_spatial_inertia(),
                scales[body.name()],
                com_offset=offset if is_torso else None,
                payload=payload if is_torso else None,
            )
            body.SetSpatialInertiaInBodyFrame(context, inertia)
    if errors.joint_damping != 0.0:
        for joint in actuated_joints(plant, instance):
            joint.SetDampingVector(context, joint.default_damping_vector() + errors.joint_damping)


def actuated_joints(plant: MultibodyPlant, instance: ModelInstanceIndex) -> list:
    """The joints of ``instance`` that an actuator drives, in actuator order."""
    joints = [plant.get_joint_actuator(a).joint() for a in plant.GetJointActuatorIndices()]
    return [j for j in joints if j.model_instance() == instance]
