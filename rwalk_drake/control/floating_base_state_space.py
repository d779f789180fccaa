"""The humanoid's state space: a floating base (unit quaternion + position) and joints.

Points ``x = [q (nq), v (nv)]`` with ``q = [wxyz (4), xyz (3), joints]``;
tangent vectors ``dx = [dq (nv), dv (nv)]`` with the pelvis rotation as a
rotation vector in the world frame (Drake's floating-base angular velocity is
expressed in the world frame), everything else as itself.
:meth:`WholeBodyModel.difference` and :meth:`WholeBodyModel.integrate`
delegate to it, so the geometry is defined here once, in a small value object
that holds no model: an :class:`~rwalk_drake.ilqg.IlqgPolicy` that keeps it
pickles and copies cheaply.
"""

import dataclasses
import math

import numpy as np
from numpy.typing import NDArray

__all__ = ["FloatingBaseStateSpace", "quaternion_difference", "quaternion_integrate"]

FloatArray = NDArray[np.float64]


def quaternion_difference(q_from: FloatArray, q_to: FloatArray) -> tuple[float, float, float]:
    """Rotation vector (world frame) of ``R_to R_from'`` from the two quaternions."""
    a0, a1, a2, a3 = (float(c) for c in q_from)
    b0, b1, b2, b3 = (float(c) for c in q_to)
    na = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2 + a3 * a3)
    nb = math.sqrt(b0 * b0 + b1 * b1 + b2 * b2 + b3 * b3)
    # q_to * conj(q_from), both normalised.
    w = (b0 * a0 + b1 * a1 + b2 * a2 + b3 * a3) / (na * nb)
    x = (-b0 * a1 + b1 * a0 - b2 * a3 + b3 * a2) / (na * nb)
    y = (-b0 * a2 + b1 * a3 + b2 * a0 - b3 * a1) / (na * nb)
    z = (-b0 * a3 - b1 * a2 + b2 * a1 + b3 * a0) / (na * nb)
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    s = math.sqrt(x * x + y * y + z * z)
    # angle = 2 atan2(s, w); the rotation vector is angle / s times (x, y, z).
    scale = 2.0 * math.atan2(s, w) / s if s > 1e-12 else 2.0 / w
    return scale * x, scale * y, scale * z


def quaternion_integrate(q: FloatArray, w: FloatArray) -> tuple[float, float, float, float]:
    """Quaternion (w >= 0, unit) of ``exp(w) R(q)``: ``q`` rotated by ``w`` in the world."""
    wx, wy, wz = (float(c) for c in w)
    angle = math.sqrt(wx * wx + wy * wy + wz * wz)
    c = math.cos(0.5 * angle)
    s = math.sin(0.5 * angle) / angle if angle > 1e-12 else 0.5
    e0, e1, e2, e3 = c, s * wx, s * wy, s * wz
    q0, q1, q2, q3 = (float(v) for v in q)
    n = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
    r0 = (e0 * q0 - e1 * q1 - e2 * q2 - e3 * q3) / n
    r1 = (e0 * q1 + e1 * q0 + e2 * q3 - e3 * q2) / n
    r2 = (e0 * q2 - e1 * q3 + e2 * q0 + e3 * q1) / n
    r3 = (e0 * q3 + e1 * q2 - e2 * q1 + e3 * q0) / n
    norm = math.sqrt(r0 * r0 + r1 * r1 + r2 * r2 + r3 * r3)
    sign = 1.0 if r0 >= 0.0 else -1.0
    return sign * r0 / norm, sign * r1 / norm, sign * r2 / norm, sign * r3 / norm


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
        dx[:3] = quaternion_difference(x_from[:4], x_to[:4])
        dx[3:nv] = x_to[4:nq] - x_from[4:nq]
        dx[nv:] = x_to[nq:] - x_from[nq:]
        return dx

    def integrate(self, x: FloatArray, dx: FloatArray) -> FloatArray:
        """The point ``x (+) dx``: rotate the pelvis by ``dx[:3]`` in the world frame."""
        nq, nv = self.nq, self.nv
        out = np.array(x, dtype=float)
        out[:4] = quaternion_integrate(x[:4], dx[:3])
        out[4:nq] += dx[3:nv]
        out[nq:] += dx[nv:]
        return out
