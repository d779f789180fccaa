"""A scenario's plant-side model errors: nominal values and the ranges of their randomisation.

:class:`ModelErrorSchedule` is the ``model_errors`` field of a
:class:`~rwalk_drake.experiment.scenarios.ScenarioConfig` (used when its
``model_error`` is True). :meth:`ModelErrorSchedule.realise` turns it into one
rollout's :class:`~rwalk_drake.robot.model_errors.ModelErrors`: the nominal
values, or with a generator the draws from the ranges, made after the
friction and the pushes (so the draws of those stay what they were), each a
quantity of a Latin hypercube design when the generator is one. The per-body
mass and inertia errors and the per-angle bias are drawn later, from the
rollout's seed, once the plant's bodies are known
(:func:`~rwalk_drake.robot.model_errors.body_scales`): there the realised
errors carry their range.
"""

# No `from __future__ import annotations`: this dataclass loads from YAML.

import dataclasses

import numpy as np

from rwalk_drake.common.checks import finite, finite_vector, interval, non_negative, positive
from rwalk_drake.experiment.latin_hypercube import LatinHypercubeDraws, uniform_draw
from rwalk_drake.robot.model_errors import ModelErrors, delay_steps, scale, scale_range

#: The scalar errors: (field, unit, worst end of its range). Each has a nominal
#: value and a ``<field>_range``.
SCALAR_ERRORS: tuple[tuple[str, str, str | None], ...] = (
    ("payload_mass", "kg", "high"),
    ("joint_damping", "N m s/rad", None),
    ("coulomb_friction", "N m", "high"),
    ("actuation_delay", "s", "high"),
    ("torque_noise", "N m", "high"),
    ("angle_noise", "rad", "high"),
    ("velocity_noise", "rad/s", "high"),
    ("linear_velocity_noise", "m/s", "high"),
)

#: The offsets (3-vectors, m): each has a nominal value and a ``<field>_jitter``.
OFFSET_ERRORS = ("payload_offset", "torso_com_offset")


def _pair() -> list[float]:
    return [0.0, 0.0]


def _vector() -> list[float]:
    return [0.0, 0.0, 0.0]


@dataclasses.dataclass
class ModelErrorSchedule:
    """How the simulated robot differs from the planner's and the controller's model.

    Every field defaults to no error. Randomised, a value is drawn uniformly
    in its ``_range`` (an offset: each axis within +- its ``_jitter`` of the
    nominal offset); not randomised, the nominal value is used.

    Args:
        payload_mass: A point mass fixed to the torso, kg (>= 0).
        payload_mass_range: Randomised: [low, high], kg.
        payload_offset: Its position in the torso frame, m.
        payload_offset_jitter: Randomised: each axis moves within +- this, m.
        mass_scale: Every body's mass is off by this fraction (0.1: 10 % heavier).
        mass_scale_range: Randomised: each body's fraction is drawn in
            [low, high] on its own (low > -1).
        inertia_scale: Every body's rotational inertia about its CoM is off by
            this fraction.
        inertia_scale_range: Randomised: per body, in [low, high] (low > -1).
        torso_com_offset: Shift of the torso's CoM in its frame, m.
        torso_com_offset_jitter: Randomised: each axis within +- this, m.
        joint_damping: Viscous damping added to every actuated joint, N m s/rad.
        joint_damping_range: Randomised: [low, high], N m s/rad.
        coulomb_friction: Coulomb friction torque of every actuated joint, N m.
        coulomb_friction_range: Randomised: [low, high], N m.
        coulomb_velocity: The friction's smoothing velocity v0 (tanh(v / v0)),
            rad/s (> 0; not randomised).
        actuation_delay: Delay of the torques, s (a multiple of the plant step).
        actuation_delay_range: Randomised: [low, high], s, ends multiples of the
            plant step; the draw is rounded to the nearest multiple.
        torque_noise: Standard deviation of the torque noise, N m.
        torque_noise_range: Randomised: [low, high], N m.
        angle_noise: Standard deviation of the noise on the measured joint
            angles and pelvis orientation, rad.
        angle_noise_range: Randomised: [low, high], rad.
        velocity_noise: On the measured joint and pelvis angular velocities, rad/s.
        velocity_noise_range: Randomised: [low, high], rad/s.
        linear_velocity_noise: On the measured pelvis linear velocity, m/s.
        linear_velocity_noise_range: Randomised: [low, high], m/s.
        angle_bias: Constant bias of every measured joint angle and pelvis
            orientation axis, rad.
        angle_bias_range: Randomised: each angle's bias drawn in [low, high], rad.
    """

    payload_mass: float = 0.0
    payload_mass_range: list[float] = dataclasses.field(default_factory=_pair)
    payload_offset: list[float] = dataclasses.field(default_factory=_vector)
    payload_offset_jitter: float = 0.0
    mass_scale: float = 0.0
    mass_scale_range: list[float] = dataclasses.field(default_factory=_pair)
    inertia_scale: float = 0.0
    inertia_scale_range: list[float] = dataclasses.field(default_factory=_pair)
    torso_com_offset: list[float] = dataclasses.field(default_factory=_vector)
    torso_com_offset_jitter: float = 0.0
    joint_damping: float = 0.0
    joint_damping_range: list[float] = dataclasses.field(default_factory=_pair)
    coulomb_friction: float = 0.0
    coulomb_friction_range: list[float] = dataclasses.field(default_factory=_pair)
    coulomb_velocity: float = 0.1
    actuation_delay: float = 0.0
    actuation_delay_range: list[float] = dataclasses.field(default_factory=_pair)
    torque_noise: float = 0.0
    torque_noise_range: list[float] = dataclasses.field(default_factory=_pair)
    angle_noise: float = 0.0
    angle_noise_range: list[float] = dataclasses.field(default_factory=_pair)
    velocity_noise: float = 0.0
    velocity_noise_range: list[float] = dataclasses.field(default_factory=_pair)
    linear_velocity_noise: float = 0.0
    linear_velocity_noise_range: list[float] = dataclasses.field(default_factory=_pair)
    angle_bias: float = 0.0
    angle_bias_range: list[float] = dataclasses.field(default_factory=_pair)

    def validate(self, time_step: float | None = None) -> None:
        """Raise :class:`ConfigError` naming the first bad field.

        Args:
            time_step: The plant step, s: if given, the delays must be multiples of it.
        """
        p = "model_errors."
        for name, unit, _ in SCALAR_ERRORS:
            non_negative(p + name, getattr(self, name), unit)
            interval(p + name + "_range", getattr(self, name + "_range"), 0.0, unit=unit)
        for name in OFFSET_ERRORS:
            finite_vector(p + name, getattr(self, name), 3, "m")
            non_negative(p + name + "_jitter", getattr(self, name + "_jitter"), "m")
        for name in ("mass_scale", "inertia_scale"):
            scale(p + name, getattr(self, name))
            scale_range(p + name + "_range", getattr(self, name + "_range"))
        positive(p + "coulomb_velocity", self.coulomb_velocity, "rad/s")
        finite("model_errors.angle_bias", self.angle_bias, "rad")
        interval(p + "angle_bias_range", self.angle_bias_range, unit="rad")
        if time_step is not None:
            delay_steps(p + "actuation_delay", self.actuation_delay, time_step)
            for i, end in enumerate(self.actuation_delay_range):
                delay_steps(f"{p}actuation_delay_range[{i}]", end, time_step)

    def realise(
        self, rng: np.random.Generator | LatinHypercubeDraws | None, time_step: float
    ) -> ModelErrors:
        """One rollout's errors: nominal if ``rng`` is None, else drawn from the ranges.

        Args:
            rng: The scenario's generator (after the friction and the pushes).
            time_step: The plant step, s (a drawn delay is rounded to a multiple).
        """
        values: dict[str, object] = {}
        for name, _, worst in SCALAR_ERRORS:
            if rng is None:
                values[name] = float(getattr(self, name))
            else:
                values[name] = uniform_draw(rng, *getattr(self, name + "_range"), worst=worst)
        for name in OFFSET_ERRORS:
            nominal, jitter = getattr(self, name), getattr(self, name + "_jitter")
            if rng is None:
                values[name] = [float(x) for x in nominal]
            else:
                values[name] = [float(x) + uniform_draw(rng, -jitter, jitter) for x in nominal]
        for name in ("mass_scale", "inertia_scale", "angle_bias"):
            nominal = float(getattr(self, name))
            values[name + "_range"] = (
                [nominal, nominal]
                if rng is None
                else [float(x) for x in getattr(self, name + "_range")]
            )
        if rng is not None:
            values["actuation_delay"] = round(values["actuation_delay"] / time_step) * time_step
        return ModelErrors(coulomb_velocity=float(self.coulomb_velocity), **values)
