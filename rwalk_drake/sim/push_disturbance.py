"""External pushes on the robot at scheduled times, as a Drake LeafSystem.

The ``applied_spatial_force`` output (a list of
:class:`~pydrake.multibody.plant.ExternallyAppliedSpatialForce`) connects to
the plant's input of the same name. Each :class:`Push` acts on a named body,
at a point fixed in it, with a constant world-frame force (and optional
torque) during ``[start, start + duration)``.
"""

import dataclasses

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce, MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex
from pydrake.systems.framework import Context, LeafSystem

from rwalk_drake.common.checks import finite_vector, non_negative, positive
from rwalk_drake.common.errors import ModelError


@dataclasses.dataclass
class Push:
    """One push.

    Args:
        body: Name of the body pushed (e.g. "torso").
        start: Time the push begins, s (>= 0).
        duration: How long it acts, s (> 0).
        force: World-frame force [x, y, z], N.
        torque: World-frame torque [x, y, z], N m.
        point: Application point in the body frame, m.
    """

    body: str = "torso"
    start: float = 1.0
    duration: float = 0.1
    force: list[float] = dataclasses.field(default_factory=lambda: [0.0, 50.0, 0.0])
    torque: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    point: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.15])

    def validate(self) -> None:
        """Raise :class:`ConfigError` if a field is out of range."""
        non_negative("push start", self.start, "s")
        positive("push duration", self.duration, "s")
        finite_vector("push force", self.force, 3, "N")
        finite_vector("push torque", self.torque, 3, "N m")
        finite_vector("push point", self.point, 3, "m")

    def is_active(self, t: float) -> bool:
        """Whether the push acts at time ``t``, s."""
        return self.start <= t < self.start + self.duration

    @property
    def impulse(self) -> float:
        """Magnitude of the linear impulse, N s."""
        return float(np.linalg.norm(self.force)) * self.duration


class PushDisturbance(LeafSystem):
    """Outputs the active pushes as ``applied_spatial_force``.

    Args:
        plant: The plant whose bodies are pushed (for the body indices).
        pushes: The schedule.
        model_instance: Where to look the body names up (default: any instance).
        _checked: Internal: the caller has validated ``pushes`` already.

    Raises:
        ModelError: A push names a body that the plant does not have (the
            message lists the valid names).
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        pushes: list[Push],
        model_instance=None,
        *,
        _checked: bool = False,
    ) -> None:
        super().__init__()
        self._pushes = [dataclasses.replace(p) for p in pushes]
        self._body_indices = []
        instances = (
            [model_instance]
            if model_instance is not None
            else [ModelInstanceIndex(i) for i in range(plant.num_model_instances())]
        )
        bodies = {
            plant.get_body(index).name(): plant.get_body(index)
            for instance in instances
            for index in plant.GetBodyIndices(instance)
        }
        for push in self._pushes:
            if not _checked:
                push.validate()
            if push.body not in bodies:
                raise ModelError(
                    f"Push body '{push.body}' not found. Valid names are: {sorted(bodies)}"
                )
            body = bodies[push.body]
            self._body_indices.append(body.index())
        self._output = self.DeclareAbstractOutputPort(
            "applied_spatial_force",
            lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._calc,
        )

    @property
    def pushes(self) -> list[Push]:
        """The schedule (copies)."""
        return [dataclasses.replace(p) for p in self._pushes]

    def get_applied_spatial_force_output_port(self):
        """Output port ``applied_spatial_force``."""
        return self._output

    def active_force(self, t: float) -> np.ndarray:
        """Sum of the world-frame forces acting at time ``t`` (3), N."""
        total = np.zeros(3)
        for push in self._pushes:
            if push.is_active(t):
                total += push.force
        return total

    def _calc(self, context: Context, output: AbstractValue) -> None:
        t = context.get_time()
        forces = []
        for push, index in zip(self._pushes, self._body_indices, strict=True):
            if not push.is_active(t):
                continue
            applied = ExternallyAppliedSpatialForce()
            applied.body_index = index
            applied.p_BoBq_B = np.asarray(push.point, dtype=float)
            applied.F_Bq_W = SpatialForce(
                tau=np.asarray(push.torque, dtype=float), f=np.asarray(push.force, dtype=float)
            )
            forces.append(applied)
        output.set_value(forces)
