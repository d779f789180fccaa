"""A :class:`~rwalk_drake.control.tracking_cost.TrackingReference` that stands still.

The controller's default input: the CoM held over the feet and both soles
flat on the ground, forever. It gives the same values as the pattern
generator's standing plan (``WalkingPlan.standing``), without the controller
depending on the planner.
"""

import dataclasses

import numpy as np
from numpy.typing import NDArray
from pydrake.math import RigidTransform, RotationMatrix

from rwalk_drake.robot.humanoid import SIDES, Side

FloatArray = NDArray[np.float64]


@dataclasses.dataclass(frozen=True)
class StandingReference:
    """Constant CoM, both feet down at fixed poses.

    Attributes:
        com: CoM position (3), m.
        feet: Sole centre (3, z = 0 on the ground) of each side, m.
        yaw: Heading of both soles, rad.
    """

    com: tuple[float, float, float]
    feet: dict[str, tuple[float, float, float]]
    yaw: float = 0.0

    def com_position(self, t: float) -> FloatArray:
        """CoM position (3), m (constant)."""
        return np.array(self.com, dtype=float)

    def com_velocity(self, t: float) -> FloatArray:
        """CoM velocity (3), m/s (zero)."""
        return np.zeros(3)

    def foot_pose(self, side: Side, t: float) -> RigidTransform:
        """Pose of the sole frame ``side`` in the world (constant)."""
        return RigidTransform(RotationMatrix.MakeZRotation(self.yaw), np.array(self.feet[side]))

    def contact(self, side: Side, t: float) -> bool:
        """Both feet are always on the ground."""
        if side not in SIDES:
            raise ValueError(f"unknown side {side!r}; valid sides are {list(SIDES)}")
        return True
