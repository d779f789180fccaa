"""A torque-limited planar 2-link arm reaching a target: a test problem for iLQG.

Closed-form rigid-body dynamics (two uniform rods, gravity along -y, joint
angles from the horizontal), semi-implicit Euler, explicit torque box, a small
control cost and a final cost on the hand's position and the joint velocities.
Far from the optimum the Gauss-Newton model of the final cost is poor, so the
line search often accepts short steps that change the cost little.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from rwalk_drake.ilqg import CostTerms, FunctionProblem

Array = NDArray[np.float64]

MASS = (1.0, 1.0)  # kg
LENGTH = (1.0, 1.0)  # m
GRAVITY = 9.81  # m/s^2
#: Hanging straight down, at rest: [q1, q2, dq1, dq2] (rad, rad/s).
HANGING = np.array([-np.pi / 2, 0.0, 0.0, 0.0])


def acceleration(q: Array, dq: Array, tau: Array) -> Array:
    """Joint accelerations (rad/s^2); the arguments may carry leading batch axes."""
    m1, m2 = MASS
    l1, l2 = LENGTH
    c1, c2 = 0.5 * l1, 0.5 * l2  # centres of mass
    i1, i2 = m1 * l1**2 / 12.0, m2 * l2**2 / 12.0
    cos2, sin2 = np.cos(q[..., 1]), np.sin(q[..., 1])
    m11 = m1 * c1**2 + m2 * (l1**2 + c2**2 + 2.0 * l1 * c2 * cos2) + i1 + i2
    m12 = m2 * (c2**2 + l1 * c2 * cos2) + i2
    m22 = m2 * c2**2 + i2
    h = m2 * l1 * c2 * sin2
    cos12 = np.cos(q[..., 0] + q[..., 1])
    b1 = (
        tau[..., 0]
        + h * (2.0 * dq[..., 0] * dq[..., 1] + dq[..., 1] ** 2)
        - (m1 * c1 + m2 * l1) * GRAVITY * np.cos(q[..., 0])
        - m2 * c2 * GRAVITY * cos12
    )
    b2 = tau[..., 1] - h * dq[..., 0] ** 2 - m2 * c2 * GRAVITY * cos12
    det = m11 * m22 - m12 * m12
    return np.stack([(m22 * b1 - m12 * b2) / det, (m11 * b2 - m12 * b1) / det], axis=-1)


def hand(q: Array) -> Array:
    """Hand position (m)."""
    l1, l2 = LENGTH
    return np.array(
        [
            l1 * np.cos(q[0]) + l2 * np.cos(q[0] + q[1]),
            l1 * np.sin(q[0]) + l2 * np.sin(q[0] + q[1]),
        ]
    )


def hand_jacobian(q: Array) -> Array:
    """d hand / d q, shape (2, 2)."""
    l1, l2 = LENGTH
    s1, c1 = np.sin(q[0]), np.cos(q[0])
    s12, c12 = np.sin(q[0] + q[1]), np.cos(q[0] + q[1])
    return np.array([[-l1 * s1 - l2 * s12, -l2 * s12], [l1 * c1 + l2 * c12, l2 * c12]])


def arm_problem(
    horizon: int = 40,
    dt: float = 0.05,
    torque_limit: float = 2.5,
    target: tuple[float, float] = (1.5, -0.5),
    control_weight: float = 1e-2,
    position_weight: float = 1000.0,
    velocity_weight: float = 100.0,
) -> FunctionProblem:
    """The reaching problem; holding the arm out takes about 15 N m at the shoulder.

    Jacobians are the problem's default central finite differences, as a new
    user would start.
    """

    def step_batch(x: Array, u: Array) -> Array:
        q, dq = x[..., :2], x[..., 2:]
        dq_next = dq + dt * acceleration(q, dq, u)
        return np.concatenate([q + dt * dq_next, dq_next], axis=-1)

    def step(x: Array, u: Array, k: int) -> Array:
        return step_batch(x, u)

    weights = [control_weight, control_weight]

    def running(x: Array, u: Array, k: int) -> CostTerms:
        return CostTerms.gauss_newton(u, np.zeros((2, 4)), np.eye(2), weights)

    def final(x: Array) -> CostTerms:
        residual = np.concatenate([hand(x[:2]) - np.asarray(target), x[2:]])
        jacobian = np.zeros((4, 4))
        jacobian[:2, :2] = hand_jacobian(x[:2])
        jacobian[2:, 2:] = np.eye(2)
        w = [position_weight, position_weight, velocity_weight, velocity_weight]
        return CostTerms.gauss_newton(residual, jacobian, None, w)

    return FunctionProblem(
        4, 2, horizon, dt, step, running, final,
        u_min=-torque_limit, u_max=torque_limit,
    )  # fmt: skip
