"""Linear inverted pendulum (LIPM) mathematics in plain numpy.

Per horizontal axis the state is ``s = [c, c_dot, c_ddot]`` (m, m/s, m/s^2) and
the input is the CoM jerk ``u`` (m/s^3), held constant over a sampling period
``T`` (s). The discrete dynamics are exact for that held jerk::

    s_{k+1} = A s_k + B u_k,
    A = [[1, T, T^2/2], [0, 1, T], [0, 0, 1]],   B = [T^3/6, T^2/2, T]

with the outputs

    ZMP   z  = c - (h/g) c_ddot             (m)
    RCoF  mu = c_ddot / g                   (dimensionless, f_xy / f_z)

where ``h`` is the constant CoM height above the ground (m) and ``g`` gravity
(m/s^2). Stacking ``N`` samples, every quantity at samples ``1..N`` is affine
in the stacked jerks: ``X = P_xs s_0 + P_xu U`` (Herdt et al. 2010).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rwalk_drake.common.checks import integer_at_least, positive


def discrete_dynamics(T: float) -> tuple[np.ndarray, np.ndarray]:
    """The exact discretisation of the triple integrator with jerk held over T.

    Args:
        T: sampling period (s), > 0.

    Returns:
        ``(A, B)``: A (3, 3) and B (3,), so that ``s_next = A @ s + B * u``.
    """
    positive("T", T, "s")
    A = np.array([[1.0, T, T * T / 2.0], [0.0, 1.0, T], [0.0, 0.0, 1.0]])
    B = np.array([T**3 / 6.0, T * T / 2.0, T])
    return A, B


def integrate(state: np.ndarray, jerk: np.ndarray | float, dt: np.ndarray | float) -> np.ndarray:
    """Integrates the LIPM state exactly over ``dt`` with a constant jerk.

    Works elementwise on stacked axes: ``state`` may be (3,) or (3, k) with
    ``jerk`` scalar or (k,).

    Args:
        state: ``[c, c_dot, c_ddot]`` (m, m/s, m/s^2), shape (3,) or (3, k).
        jerk: held CoM jerk (m/s^3).
        dt: duration (s); negative values integrate backwards exactly.

    Returns:
        The state after ``dt``, same shape as ``state``.
    """
    c, v, a = state[0], state[1], state[2]
    return np.array(
        [
            c + v * dt + a * dt * dt / 2.0 + jerk * dt**3 / 6.0,
            v + a * dt + jerk * dt * dt / 2.0,
            a + jerk * dt,
        ]
    )


def simulate(state0: np.ndarray, jerks: np.ndarray, T: float) -> np.ndarray:
    """Step-by-step integration of the discrete dynamics (the slow reference).

    Args:
        state0: initial ``[c, c_dot, c_ddot]`` (m, m/s, m/s^2).
        jerks: (N,) jerks held over each sample (m/s^3).
        T: sampling period (s).

    Returns:
        (N + 1, 3) states at samples 0..N.
    """
    A, B = discrete_dynamics(T)
    states = [np.asarray(state0, dtype=float)]
    for u in jerks:
        states.append(A @ states[-1] + B * u)
    return np.array(states)


@dataclass(frozen=True)
class PredictionMatrices:
    """Affine maps from ``(s_0, U)`` to the LIPM quantities at samples 1..N.

    Each quantity ``X`` (N,) over the horizon is ``P_xs @ s_0 + P_xu @ U`` with
    ``s_0`` (3,) the state now and ``U`` (N,) the jerks (m/s^3). Suffixes: ``p``
    position (m), ``v`` velocity (m/s), ``a`` acceleration (m/s^2), ``z`` ZMP
    (m), ``m`` RCoF (dimensionless). The ``*s`` matrices are (N, 3), the
    ``*u`` matrices (N, N) lower triangular.

    Args:
        T: sampling period (s).
        N: number of samples in the horizon.
        com_height: constant CoM height above the ground h (m).
        gravity: g (m/s^2).
    """

    T: float
    N: int
    com_height: float
    gravity: float
    P_ps: np.ndarray
    P_pu: np.ndarray
    P_vs: np.ndarray
    P_vu: np.ndarray
    P_as: np.ndarray
    P_au: np.ndarray
    P_zs: np.ndarray
    P_zu: np.ndarray
    P_ms: np.ndarray
    P_mu: np.ndarray


def prediction_matrices(T: float, N: int, com_height: float, gravity: float) -> PredictionMatrices:
    """Builds the prediction matrices of the LIPM over ``N`` samples.

    Args:
        T: sampling period (s), > 0.
        N: number of samples, >= 1.
        com_height: CoM height h (m), > 0.
        gravity: g (m/s^2), > 0.

    Returns:
        The :class:`PredictionMatrices`.

    Raises:
        ConfigError: a non-positive or non-finite argument.
    """
    positive("T", T, "s")
    positive("com_height", com_height, "m")
    positive("gravity", gravity, "m/s^2")
    N = integer_at_least("N", N, 1)
    A, B = discrete_dynamics(T)
    # Row i (sample i+1) of the state map is A^(i+1); column j of the input map
    # at row i is A^(i-j) B for j <= i.
    powers = [np.eye(3)]
    for _ in range(N):
        powers.append(A @ powers[-1])
    Ps = np.array([powers[i + 1] for i in range(N)])  # (N, 3, 3)
    Pu = np.zeros((N, 3, N))
    for i in range(N):
        for j in range(i + 1):
            Pu[i, :, j] = powers[i - j] @ B
    h_g = com_height / gravity
    P_ps, P_vs, P_as = Ps[:, 0, :], Ps[:, 1, :], Ps[:, 2, :]
    P_pu, P_vu, P_au = Pu[:, 0, :], Pu[:, 1, :], Pu[:, 2, :]
    return PredictionMatrices(
        T=float(T),
        N=N,
        com_height=float(com_height),
        gravity=float(gravity),
        P_ps=P_ps,
        P_pu=P_pu,
        P_vs=P_vs,
        P_vu=P_vu,
        P_as=P_as,
        P_au=P_au,
        P_zs=P_ps - h_g * P_as,
        P_zu=P_pu - h_g * P_au,
        P_ms=P_as / gravity,
        P_mu=P_au / gravity,
    )
