"""The humanoid's state space: a floating base (unit quaternion + position) and joints.

Points ``x = [q (nq), v (nv)]`` with ``q = [wxyz (4), xyz (3), joints]``;
tangent vectors ``dx = [dq (nv), dv (nv)]`` with the pelvis rotation as a
rotation vector in the world frame (Drake's floating-base angular velocity is
expressed in the world frame), everything else as itself. This is the same
geometry as :meth:`WholeBodyModel.difference` and
:meth:`WholeBodyModel.integrate`, as a small value object that holds no model,
so an :class:`~rwalk_drake.ilqg.IlqgPolicy` that keeps it pickles and copies
cheaply.
"""

import dataclasses

import numpy as np
from numpy.typing import NDArray

# The same quaternion maps as WholeBodyModel.difference / integrate, so that a
# policy evaluated here gives the model's numbers to the last bit.
from rwalk_drake.control.internal_model import (
    _quaternion_difference,
    _quaternion_integrate,
)

__all__ = ["FloatingBaseStateSpace"]

FloatArray = NDArray[np.float64]


@dataclasses.dataclass(frozen=True)
class FloatingBaseStateSpace:
    """SO(3) x R^(nq - 4) x R^nv, the state space of a floating-base robot.

    Attributes:
        nq: Number of positions (4 quaternion + 3 translation + joints).
        nv: Number of velocities (nq - 1).
    """

    nq: int
    nv: int

    def difference(self, x_from: FloatArray, x_to: FloatArray) -> FloatArray:
        """Tangent vector ``dx`` (2 nv) with ``integrate(x_from, dx) == x_to``."""
        nq, nv = self.nq, self.nv
        dx = np.empty(2 * nv)
        dx[:3] = _quaternion_difference(x_from[:4], x_to[:4])
        dx[3:nv] = x_to[4:nq] - x_from[4:nq]
        dx[nv:] = x_to[nq:] - x_from[nq:]
        return dx

    def integrate(self, x: FloatArray, dx: FloatArray) -> FloatArray:
        """The point ``x (+) dx``: rotate the pelvis by ``dx[:3]`` in the world frame."""
        nq, nv = self.nq, self.nv
        out = np.array(x, dtype=float)
        out[:4] = _quaternion_integrate(x[:4], dx[:3])
        out[4:nq] += dx[3:nv]
        out[nq:] += dx[nv:]
        return out
