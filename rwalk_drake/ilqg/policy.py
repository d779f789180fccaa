"""The time-varying affine feedback policy that an iLQG solve produces."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rwalk_drake.common.checks import integer_at_least
from rwalk_drake.common.errors import SolverError
from rwalk_drake.ilqg.state_space import StateSpace, VectorSpace

__all__ = ["IlqgPolicy"]

FloatArray = NDArray[np.float64]


@dataclasses.dataclass(frozen=True, eq=False)
class IlqgPolicy:
    """Nominal trajectory plus feedback gains: the control law that runs.

    At time ``t`` in knot ``i``'s interval ``[t0 + i dt, t0 + (i+1) dt)`` (the
    first knot before ``t0``, the last one after the horizon), with
    ``s = (t - t0) / dt - i`` clipped to [0, 1]::

        x_ref = integrate(xs[i], s * difference(xs[i], xs[i+1]))
        u     = clip(us[i] + gains[i] @ difference(x_ref, x), u_min, u_max)

    so the feedback acts on the deviation from where the nominal is at ``t``
    (on the manifold of the ``state_space``), not where it was at the knot. A
    non-finite state gets the nominal ``clip(us[i])`` (no feedback on a broken
    measurement), and so does a feedback that is not finite. (MuJoCo MPC's
    ``Policy::Action`` interpolates likewise.)

    After a solve, ``xs``/``us`` is the accepted trajectory and ``gains`` come
    from the last backward pass, computed about the trajectory before that
    pass's accepted step (they coincide at convergence).

    Attributes:
        xs: Nominal states (points), shape (N+1, n_point).
        us: Nominal controls, shape (N, nu), within the bounds.
        gains: Feedback gains ``K``, shape (N, nu, nx) (tangent coordinates);
            rows of controls clamped by the box QP are zero.
        feedforward: Last backward pass's open-loop increments ``k``, shape
            (N, nu) (warm starts the box QP of the next solve).
        t0: Time of knot 0, s.
        dt: Time between knots, s.
        u_min: Lower control bounds, shape (nu,).
        u_max: Upper control bounds, shape (nu,).
        state_space: ``difference`` and ``integrate`` of the states (tangent
            coordinates); a small value object, so the policy pickles and
            holds no problem or model.
    """

    xs: FloatArray
    us: FloatArray
    gains: FloatArray
    feedforward: FloatArray
    t0: float
    dt: float
    u_min: FloatArray
    u_max: FloatArray
    state_space: StateSpace = dataclasses.field(default_factory=VectorSpace)

    def __post_init__(self) -> None:
        n, nu = np.shape(self.us)
        if np.shape(self.xs)[0] != n + 1:
            raise SolverError(f"policy has {np.shape(self.xs)[0]} states for {n} controls")
        if np.shape(self.gains)[:2] != (n, nu) or np.ndim(self.gains) != 3:
            raise SolverError(
                f"policy gains have shape {np.shape(self.gains)}, expected ({n}, {nu}, nx)"
            )
        if np.shape(self.feedforward) != (n, nu):
            raise SolverError(
                f"policy feedforward has shape {np.shape(self.feedforward)}, expected ({n}, {nu})"
            )
        if np.shape(self.u_min) != (nu,) or np.shape(self.u_max) != (nu,):
            raise SolverError(f"policy bounds must have shape ({nu},)")
        if not (math.isfinite(self.dt) and self.dt > 0.0):
            raise SolverError(f"policy dt must be positive, got {self.dt!r}")

    @property
    def horizon(self) -> int:
        """Number of control knots N."""
        return int(np.shape(self.us)[0])

    @property
    def times(self) -> FloatArray:
        """Knot times ``t0 + k dt`` for k = 0..N, s, shape (N+1,)."""
        return self.t0 + self.dt * np.arange(self.horizon + 1)

    def knot_index(self, t: float) -> int:
        """Index of the knot that holds time ``t`` (s), clipped to [0, N-1]."""
        # A relative tolerance so that t = t0 + k dt lands on knot k despite rounding.
        position = (t - self.t0) / self.dt + 1e-9
        return int(min(max(math.floor(position), 0), self.horizon - 1))

    def reference_state(self, t: float) -> FloatArray:
        """The nominal state at time ``t`` (s), interpolated between knots on the manifold."""
        i = self.knot_index(t)
        s = min(max((t - self.t0) / self.dt - i, 0.0), 1.0)
        x_ref = np.asarray(self.xs[i], dtype=float)
        if s > 0.0:
            space = self.state_space
            x_ref = space.integrate(x_ref, s * space.difference(x_ref, self.xs[i + 1]))
        return x_ref

    def action(self, x: ArrayLike, t: float) -> FloatArray:
        """Control for state ``x`` (a point) at time ``t`` (s), shape (nu,) (see the class)."""
        i = self.knot_index(t)
        x = np.asarray(x, dtype=float)
        if not np.all(np.isfinite(x)):
            return np.clip(self.us[i], self.u_min, self.u_max)
        dx = self.state_space.difference(self.reference_state(t), x)
        u = self.us[i] + self.gains[i] @ dx
        if not np.all(np.isfinite(u)):
            u = self.us[i]
        return np.clip(u, self.u_min, self.u_max)

    def shifted(self, n_knots: int) -> IlqgPolicy:
        """The policy advanced by ``n_knots`` knots, for an MPC warm start.

        Drops the first ``n_knots`` knots; the controls, gains and states at
        the end are padded by repeating the last ones, the feedforward with
        zeros. ``t0`` advances by ``n_knots * dt``.

        Raises:
            ConfigError: ``n_knots`` is not an integer >= 0.
            SolverError: ``n_knots`` is not less than the horizon.
        """
        n = self.horizon
        n_knots = integer_at_least("n_knots", n_knots, 0)
        if n_knots >= n:
            raise SolverError(f"cannot shift a policy of {n} knots by {n_knots} knots")
        u_index = np.minimum(np.arange(n_knots, n_knots + n), n - 1)
        x_index = np.minimum(np.arange(n_knots, n_knots + n + 1), n)
        feedforward = np.zeros_like(self.feedforward)
        feedforward[: n - n_knots] = self.feedforward[n_knots:]
        return dataclasses.replace(
            self,
            xs=np.asarray(self.xs)[x_index].copy(),
            us=np.asarray(self.us)[u_index].copy(),
            gains=np.asarray(self.gains)[u_index].copy(),
            feedforward=feedforward,
            t0=self.t0 + n_knots * self.dt,
        )
