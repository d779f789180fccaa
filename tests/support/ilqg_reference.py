"""Slow, plain reference implementations the iLQG tests compare against.

Written for clarity, not speed, and independently of ``rwalk_drake.ilqg``
(Crocoddyl keeps such a reference beside its tests): explicit loops, dense
``np.linalg.solve``, no box QP, no regularisation schedule.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


def riccati_lqr(
    a: Sequence[Array],
    b: Sequence[Array],
    q: Array,
    r: Array,
    s: Array,
    q_final: Array,
) -> tuple[Array, Array]:
    """Finite-horizon, time-varying discrete LQR by the Riccati recursion.

    Dynamics ``x[k+1] = A[k] x[k] + B[k] u[k]``; cost
    ``sum_k 0.5 x'Qx + 0.5 u'Ru + u'Sx + 0.5 x[N]' Qf x[N]``.

    Returns:
        ``(gains (N, nu, nx), value matrices P (N+1, nx, nx))`` with the
        optimal control ``u[k] = gains[k] x[k]`` and the optimal cost-to-go
        ``0.5 x' P[k] x``.
    """
    n = len(a)
    p = [None] * (n + 1)
    gains = [None] * n
    p[n] = q_final
    for k in reversed(range(n)):
        quu = r + b[k].T @ p[k + 1] @ b[k]
        qux = s + b[k].T @ p[k + 1] @ a[k]
        qxx = q + a[k].T @ p[k + 1] @ a[k]
        gains[k] = -np.linalg.solve(quu, qux)
        p[k] = qxx - qux.T @ np.linalg.solve(quu, qux)
        p[k] = 0.5 * (p[k] + p[k].T)
    return np.array(gains), np.array(p)


def condensed_lqr(
    a: Sequence[Array],
    b: Sequence[Array],
    q: Array,
    r: Array,
    s: Array,
    q_final: Array,
    x0: Array,
) -> tuple[Array, float]:
    """The same LQR solved as one dense QP over all stacked controls.

    Returns:
        ``(us (N, nu), optimal cost)``.
    """
    n, nx, nu = len(a), a[0].shape[0], b[0].shape[1]
    # x[k] = phi[k] x0 + gamma[k] U, U the stacked controls.
    phi = [np.eye(nx)]
    gamma = [np.zeros((nx, n * nu))]
    for k in range(n):
        phi.append(a[k] @ phi[k])
        g = a[k] @ gamma[k]
        g[:, k * nu : (k + 1) * nu] += b[k]
        gamma.append(g)
    hessian = np.zeros((n * nu, n * nu))
    linear = np.zeros(n * nu)
    constant = 0.0
    for k in range(n + 1):
        weight = q if k < n else q_final
        hessian += gamma[k].T @ weight @ gamma[k]
        linear += gamma[k].T @ weight @ phi[k] @ x0
        constant += 0.5 * x0 @ phi[k].T @ weight @ phi[k] @ x0
    for k in range(n):
        select = np.zeros((nu, n * nu))
        select[:, k * nu : (k + 1) * nu] = np.eye(nu)
        hessian += select.T @ r @ select
        cross = select.T @ s @ gamma[k]
        hessian += cross + cross.T
        linear += select.T @ s @ phi[k] @ x0
    stacked = -np.linalg.solve(hessian, linear)
    cost = 0.5 * stacked @ hessian @ stacked + linear @ stacked + constant
    return stacked.reshape(n, nu), float(cost)


def brute_force_box_qp(h: Array, g: Array, lower: Array, upper: Array) -> tuple[Array, float]:
    """Exact minimiser of ``0.5 x'Hx + g'x`` on a box, H positive definite.

    Enumerates every assignment of each variable to its lower bound, its upper
    bound or free (3^n), solves for the free ones, and keeps the best feasible
    point: the optimum's own assignment is among them.
    """
    n = g.shape[0]
    best_x, best_value = None, np.inf
    for choice in itertools.product(("lower", "upper", "free"), repeat=n):
        x = np.zeros(n)
        fixed = np.array([c != "free" for c in choice])
        ok = True
        for i, c in enumerate(choice):
            bound = lower[i] if c == "lower" else upper[i] if c == "upper" else 0.0
            if not np.isfinite(bound):
                ok = False
            x[i] = bound
        if not ok:
            continue
        free = ~fixed
        if free.any():
            x[free] = np.linalg.solve(
                h[np.ix_(free, free)], -(g[free] + h[np.ix_(free, fixed)] @ x[fixed])
            )
        if np.any(x < lower - 1e-12) or np.any(x > upper + 1e-12):
            continue
        value = 0.5 * x @ h @ x + g @ x
        if value < best_value:
            best_x, best_value = x, value
    assert best_x is not None
    return best_x, float(best_value)


def reference_backward_pass(
    fx: Array, fu: Array, lx: Array, lu: Array, lxx: Array, luu: Array, lux: Array
) -> tuple[Array, Array, Array, Array]:
    """Unconstrained, unregularised Gauss-Newton DDP backward pass.

    Shapes as in ``TrajectoryDerivatives``. Returns ``(K, k, Vx, Vxx)``.
    """
    n = fx.shape[0]
    nx, nu = fx.shape[1], fu.shape[2]
    gains = np.zeros((n, nu, nx))
    feedforward = np.zeros((n, nu))
    vx = np.zeros((n + 1, nx))
    vxx = np.zeros((n + 1, nx, nx))
    vx[n], vxx[n] = lx[n], lxx[n]
    for k in reversed(range(n)):
        qx = lx[k] + fx[k].T @ vx[k + 1]
        qu = lu[k] + fu[k].T @ vx[k + 1]
        qxx = lxx[k] + fx[k].T @ vxx[k + 1] @ fx[k]
        quu = luu[k] + fu[k].T @ vxx[k + 1] @ fu[k]
        qux = lux[k] + fu[k].T @ vxx[k + 1] @ fx[k]
        gains[k] = -np.linalg.solve(quu, qux)
        feedforward[k] = -np.linalg.solve(quu, qu)
        # With unconstrained optimal K, k these are the textbook forms.
        vx[k] = qx - qux.T @ np.linalg.solve(quu, qu)
        vxx[k] = qxx - qux.T @ np.linalg.solve(quu, qux)
        vxx[k] = 0.5 * (vxx[k] + vxx[k].T)
    return gains, feedforward, vx, vxx


def reference_ilqr(
    step: Callable[[Array, Array], Array],
    derivatives: Callable[[Array, Array], tuple[Array, Array]],
    running: Callable[[Array, Array], tuple[float, Array, Array, Array, Array, Array]],
    final: Callable[[Array], tuple[float, Array, Array]],
    x0: Array,
    us: Array,
    iterations: int,
) -> tuple[Array, Array, float]:
    """Plain unconstrained iLQR: rollout, backward pass, halving line search.

    ``running(x, u) -> (l, lx, lu, lxx, luu, lux)``; ``final(x) -> (l, lx, lxx)``.
    Returns the final ``(xs, us, cost)``.
    """

    def rollout(
        us_new: Array, xs_old: Array | None, gains: Array | None
    ) -> tuple[Array, Array, float]:
        xs_new = [x0]
        applied = []
        cost = 0.0
        for k in range(len(us_new)):
            u = us_new[k]
            if gains is not None and xs_old is not None:
                u = u + gains[k] @ (xs_new[k] - xs_old[k])
            applied.append(u)
            cost += running(xs_new[k], u)[0]
            xs_new.append(step(xs_new[k], u))
        cost += final(xs_new[-1])[0]
        return np.array(xs_new), np.array(applied), cost

    xs, us, cost = rollout(us, None, None)
    for _ in range(iterations):
        n = len(us)
        fx = np.array([derivatives(xs[k], us[k])[0] for k in range(n)])
        fu = np.array([derivatives(xs[k], us[k])[1] for k in range(n)])
        terms = [running(xs[k], us[k]) for k in range(n)]
        fin = final(xs[n])
        lx = np.array([t[1] for t in terms] + [fin[1]])
        lxx = np.array([t[3] for t in terms] + [fin[2]])
        lu = np.array([t[2] for t in terms])
        luu = np.array([t[4] for t in terms])
        lux = np.array([t[5] for t in terms])
        gains, feedforward, _, _ = reference_backward_pass(fx, fu, lx, lu, lxx, luu, lux)
        alpha = 1.0
        while alpha > 1e-8:
            xs_new, us_new, cost_new = rollout(us + alpha * feedforward, xs, gains)
            if cost_new < cost:
                xs, us, cost = xs_new, us_new, cost_new
                break
            alpha *= 0.5
        else:
            break
    return xs, us, cost
