"""The optimal-control problem the iLQG solver works on.

A discrete-time system ``x[k+1] = f(x[k], u[k], k)`` over ``horizon`` knots with
cost ``sum_k l(x[k], u[k], k) + l_f(x[N])`` and box bounds on the controls.

States are *points* (arrays of any length, e.g. ``[q; v]`` with a unit
quaternion, length nq + nv); all derivatives are in the *tangent* space of
dimension ``nx`` (e.g. nv + nv). Two maps connect them, and must agree:

* ``difference(x_from, x_to) -> dx`` with ``x_to = integrate(x_from, dx)``;
* ``integrate(x, dx) -> x'``.

They come from the problem's :attr:`IlqgProblem.state_space` (default
:class:`~rwalk_drake.ilqg.state_space.VectorSpace`: ``x_to - x_from`` and
``x + dx``), which the returned policy keeps; a subclass may instead override
:meth:`IlqgProblem.difference` and :meth:`IlqgProblem.integrate`. The solver
only calls ``difference``; ``integrate`` is used by the default
finite-difference Jacobians.

Jacobians are the expensive part on a robot, so the solver asks for them for a
whole trajectory at once through :meth:`IlqgProblem.linearize`, which a
subclass can batch, parallelise or partly reuse (see
:meth:`Linearization.shifted`). Likewise :meth:`IlqgProblem.quadratize` for the
cost derivatives, and the value-only :meth:`IlqgProblem.running_cost_value`
used by the line search.
"""

from __future__ import annotations

import abc
import dataclasses
import math
from collections.abc import Callable, Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rwalk_drake.common.checks import integer_at_least, positive
from rwalk_drake.common.errors import ConfigError, SolverError
from rwalk_drake.ilqg.state_space import FunctionStateSpace, StateSpace, VectorSpace

__all__ = ["CostTerms", "FunctionProblem", "IlqgProblem", "Linearization"]

FloatArray = NDArray[np.float64]
_VECTOR_SPACE = VectorSpace()


@dataclasses.dataclass(frozen=True, kw_only=True)
class CostTerms:
    """A cost term's value and its derivatives, in tangent coordinates.

    All derivatives are with respect to a tangent perturbation ``dx`` of the
    state (``x (+) dx``) and a perturbation ``du`` of the control. Hessians are
    usually Gauss-Newton approximations (see :meth:`gauss_newton`). A final
    cost leaves ``lu``, ``luu`` and ``lux`` as ``None``.

    Attributes:
        value: Cost, in the problem's cost units.
        lx: Gradient in the state, shape (nx,).
        lxx: Hessian in the state, shape (nx, nx), symmetric.
        lu: Gradient in the control, shape (nu,).
        luu: Hessian in the control, shape (nu, nu), symmetric.
        lux: Cross derivative ``d2l / du dx``, shape (nu, nx).
    """

    value: float
    lx: FloatArray
    lxx: FloatArray
    lu: FloatArray | None = None
    luu: FloatArray | None = None
    lux: FloatArray | None = None

    @classmethod
    def gauss_newton(
        cls,
        residual: ArrayLike,
        r_x: ArrayLike,
        r_u: ArrayLike | None = None,
        weight: ArrayLike | None = None,
    ) -> CostTerms:
        """Terms of ``0.5 r' W r`` with the Gauss-Newton Hessian ``J' W J``.

        Args:
            residual: Residual ``r``, shape (m,).
            r_x: ``dr/dx`` in tangent coordinates, shape (m, nx).
            r_u: ``dr/du``, shape (m, nu); ``None`` for a final cost.
            weight: ``W``: shape (m,) for a diagonal, (m, m) for a full
                symmetric positive semi-definite matrix, ``None`` for identity.
        """
        r = np.asarray(residual, dtype=float).reshape(-1)
        jx = np.asarray(r_x, dtype=float).reshape(r.shape[0], -1)
        if weight is None:
            w = np.eye(r.shape[0])
        else:
            w = np.asarray(weight, dtype=float)
            w = np.diag(w) if w.ndim == 1 else w
        wr = w @ r
        wjx = w @ jx
        terms: dict[str, object] = {
            "value": 0.5 * float(r @ wr),
            "lx": jx.T @ wr,
            "lxx": jx.T @ wjx,
        }
        if r_u is not None:
            ju = np.asarray(r_u, dtype=float).reshape(r.shape[0], -1)
            terms.update(lu=ju.T @ wr, luu=ju.T @ w @ ju, lux=ju.T @ wjx)
        return cls(**terms)  # type: ignore[arg-type]


class Linearization(NamedTuple):
    """Jacobians of the dynamics along a trajectory, in tangent coordinates.

    ``difference(x_bar[k+1], x[k+1]) ~= fx[k] dx[k] + fu[k] du[k]``.

    Attributes:
        fx: Shape (N, nx, nx).
        fu: Shape (N, nx, nu).
    """

    fx: FloatArray
    fu: FloatArray

    def shifted(self, n_knots: int) -> Linearization:
        """Drop the first ``n_knots`` knots and repeat the last one.

        An approximate linearisation for a warm start shifted by ``n_knots``
        (see :meth:`IlqgPolicy.shifted`); a caller would normally recompute
        at least the repeated knots.
        """
        fx, fu = np.asarray(self.fx), np.asarray(self.fu)
        n = fx.shape[0]
        if not 0 <= n_knots < n:
            raise SolverError(f"cannot shift a linearisation of {n} knots by {n_knots}")
        index = np.minimum(np.arange(n_knots, n_knots + n), n - 1)
        return Linearization(fx[index].copy(), fu[index].copy())


def _bounds(value: ArrayLike | None, nu: int, default: float, name: str) -> FloatArray:
    if value is None:
        return np.full(nu, default)
    array = np.asarray(value, dtype=float)
    if array.ndim == 0:
        array = np.full(nu, float(array))
    if array.shape != (nu,):
        raise ConfigError(f"{name} has shape {array.shape}, expected ({nu},)")
    if np.isnan(array).any():
        raise ConfigError(f"{name} contains NaN: {array}")
    return array.copy()


class IlqgProblem(abc.ABC):
    """A discrete-time optimal-control problem for :func:`rwalk_drake.ilqg.solve`.

    Subclasses implement :meth:`step`, :meth:`running_cost` and
    :meth:`final_cost`, and usually :meth:`step_derivatives` or (better, for
    expensive models) :meth:`linearize`; the default Jacobians are central
    finite differences in the tangent space. Non-Euclidean states pass a
    ``state_space`` (preferred: the policy keeps it, and it should be small
    and picklable) or override :meth:`difference` and :meth:`integrate`.

    Attributes:
        nx: Dimension of the state's tangent space.
        nu: Number of controls.
        horizon: Number of control knots N (states x[0..N]).
        dt: Time between knots, s (used for the policy's knot times).
        u_min: Lower control bounds, shape (nu,), may be -inf.
        u_max: Upper control bounds, shape (nu,), may be +inf.
        finite_difference_step: Step of the default finite differences, in
            tangent / control units.
    """

    finite_difference_step: float = 1e-6

    def __init__(
        self,
        nx: int,
        nu: int,
        horizon: int,
        dt: float,
        u_min: ArrayLike | None = None,
        u_max: ArrayLike | None = None,
        *,
        state_space: StateSpace | None = None,
    ) -> None:
        """Store and check the dimensions and bounds.

        ``state_space`` gives :meth:`difference` and :meth:`integrate`;
        default :class:`~rwalk_drake.ilqg.state_space.VectorSpace`.

        Raises:
            ConfigError: A dimension is not a positive integer, ``dt`` is not
                positive, or the bounds have the wrong shape or cross.
        """
        self.nx = integer_at_least("problem nx", nx, 1)
        self.nu = integer_at_least("problem nu", nu, 1)
        self.horizon = integer_at_least("problem horizon", horizon, 1)
        self.dt = positive("problem dt", dt, "s")
        self._state_space: StateSpace | None = state_space
        self.u_min = _bounds(u_min, self.nu, -math.inf, "u_min")
        self.u_max = _bounds(u_max, self.nu, math.inf, "u_max")
        if np.any(self.u_min > self.u_max):
            bad = np.flatnonzero(self.u_min > self.u_max).tolist()
            raise ConfigError(
                f"u_min exceeds u_max at control indices {bad}: "
                f"u_min={self.u_min[bad]}, u_max={self.u_max[bad]}"
            )

    # -- dynamics -----------------------------------------------------------

    @abc.abstractmethod
    def step(self, x: FloatArray, u: FloatArray, k: int) -> FloatArray:
        """Return the next state ``f(x, u, k)`` (a point, like ``x``)."""

    def step_derivatives(
        self, x: FloatArray, u: FloatArray, k: int
    ) -> tuple[FloatArray, FloatArray]:
        """Return ``(fx (nx, nx), fu (nx, nu))`` of :meth:`step` at knot ``k``.

        Default: central finite differences in the tangent space, through
        :meth:`integrate` and :meth:`difference` (2 (nx + nu) + 1 steps).
        """
        h = self.finite_difference_step
        x_next = self.step(x, u, k)
        fx = np.empty((self.nx, self.nx))
        fu = np.empty((self.nx, self.nu))
        for j in range(self.nx):
            e = np.zeros(self.nx)
            e[j] = h
            plus = self.difference(x_next, self.step(self.integrate(x, e), u, k))
            minus = self.difference(x_next, self.step(self.integrate(x, -e), u, k))
            fx[:, j] = (plus - minus) / (2.0 * h)
        for j in range(self.nu):
            e = np.zeros(self.nu)
            e[j] = h
            plus = self.difference(x_next, self.step(x, u + e, k))
            minus = self.difference(x_next, self.step(x, u - e, k))
            fu[:, j] = (plus - minus) / (2.0 * h)
        return fx, fu

    def linearize(self, xs: FloatArray, us: FloatArray) -> Linearization:
        """Jacobians along a trajectory: ``xs`` (N+1, n_point), ``us`` (N, nu).

        Default: :meth:`step_derivatives` at every knot. Override to batch,
        parallelise or reuse Jacobians.
        """
        fx = np.empty((self.horizon, self.nx, self.nx))
        fu = np.empty((self.horizon, self.nx, self.nu))
        for k in range(self.horizon):
            fx[k], fu[k] = self.step_derivatives(xs[k], us[k], k)
        return Linearization(fx, fu)

    # -- cost ---------------------------------------------------------------

    @abc.abstractmethod
    def running_cost(self, x: FloatArray, u: FloatArray, k: int) -> CostTerms:
        """Cost of knot ``k`` < N with its derivatives (all fields set)."""

    @abc.abstractmethod
    def final_cost(self, x: FloatArray) -> CostTerms:
        """Cost of the final state x[N] with ``value``, ``lx``, ``lxx``."""

    def running_cost_value(self, x: FloatArray, u: FloatArray, k: int) -> float:
        """Value of the running cost only (the line search calls this).

        Default: ``running_cost(x, u, k).value``; override when derivatives
        are costly.
        """
        return float(self.running_cost(x, u, k).value)

    def final_cost_value(self, x: FloatArray) -> float:
        """Value of the final cost only. Default: ``final_cost(x).value``."""
        return float(self.final_cost(x).value)

    def quadratize(self, xs: FloatArray, us: FloatArray) -> tuple[Sequence[CostTerms], CostTerms]:
        """Cost derivatives along a trajectory: (N running terms, final terms).

        Default: :meth:`running_cost` at every knot and :meth:`final_cost`.
        """
        running = [self.running_cost(xs[k], us[k], k) for k in range(self.horizon)]
        return running, self.final_cost(xs[self.horizon])

    # -- geometry -----------------------------------------------------------

    @property
    def state_space(self) -> StateSpace:
        """The state space the returned policy evaluates its feedback in.

        The one given to the constructor; else, when a subclass overrides
        :meth:`difference` or :meth:`integrate`, one that calls those methods
        (it holds the problem: pass a ``state_space`` for a light policy);
        else :class:`~rwalk_drake.ilqg.state_space.VectorSpace`.
        """
        if self._state_space is not None:
            return self._state_space
        cls = type(self)
        if cls.difference is not IlqgProblem.difference or (
            cls.integrate is not IlqgProblem.integrate
        ):
            return FunctionStateSpace(self.difference, self.integrate)
        return VectorSpace()

    def difference(self, x_from: FloatArray, x_to: FloatArray) -> FloatArray:
        """Tangent vector ``dx`` (nx,) with ``x_to = integrate(x_from, dx)``."""
        if self._state_space is None:
            return _VECTOR_SPACE.difference(x_from, x_to)
        return np.asarray(self._state_space.difference(x_from, x_to), dtype=float)

    def integrate(self, x: FloatArray, dx: FloatArray) -> FloatArray:
        """The point reached from ``x`` along the tangent vector ``dx`` (nx,)."""
        if self._state_space is None:
            return _VECTOR_SPACE.integrate(x, dx)
        return np.asarray(self._state_space.integrate(x, dx), dtype=float)

    def clamp(self, u: ArrayLike) -> FloatArray:
        """``u`` clipped into ``[u_min, u_max]``."""
        return np.clip(np.asarray(u, dtype=float), self.u_min, self.u_max)


StepFunction = Callable[[FloatArray, FloatArray, int], FloatArray]
StepDerivativesFunction = Callable[[FloatArray, FloatArray, int], tuple[FloatArray, FloatArray]]
RunningCostFunction = Callable[[FloatArray, FloatArray, int], CostTerms]
FinalCostFunction = Callable[[FloatArray], CostTerms]
DifferenceFunction = Callable[[FloatArray, FloatArray], FloatArray]
IntegrateFunction = Callable[[FloatArray, FloatArray], FloatArray]


class FunctionProblem(IlqgProblem):
    """An :class:`IlqgProblem` built from plain callables, for small systems.

    Args:
        nx: Tangent dimension of the state.
        nu: Number of controls.
        horizon: Number of control knots N.
        dt: Time between knots, s.
        step: ``(x, u, k) -> x_next``.
        running_cost: ``(x, u, k) -> CostTerms``.
        final_cost: ``(x) -> CostTerms``.
        step_derivatives: ``(x, u, k) -> (fx, fu)``; default finite
            differences.
        difference: ``(x_from, x_to) -> dx``; default ``x_to - x_from``.
        integrate: ``(x, dx) -> x``; default ``x + dx``.
        state_space: Both maps as one object (instead of ``difference`` and
            ``integrate``).
        u_min: Lower control bounds (scalar or (nu,)); default -inf.
        u_max: Upper control bounds (scalar or (nu,)); default +inf.
    """

    def __init__(
        self,
        nx: int,
        nu: int,
        horizon: int,
        dt: float,
        step: StepFunction,
        running_cost: RunningCostFunction,
        final_cost: FinalCostFunction,
        *,
        step_derivatives: StepDerivativesFunction | None = None,
        difference: DifferenceFunction | None = None,
        integrate: IntegrateFunction | None = None,
        u_min: ArrayLike | None = None,
        u_max: ArrayLike | None = None,
        state_space: StateSpace | None = None,
    ) -> None:
        if state_space is not None and (difference is not None or integrate is not None):
            raise ConfigError("give either state_space or difference/integrate, not both")
        if state_space is None and (difference is not None or integrate is not None):
            state_space = FunctionStateSpace(difference, integrate)
        super().__init__(nx, nu, horizon, dt, u_min, u_max, state_space=state_space)
        self._step = step
        self._running_cost = running_cost
        self._final_cost = final_cost
        self._step_derivatives = step_derivatives

    def step(self, x: FloatArray, u: FloatArray, k: int) -> FloatArray:
        return np.asarray(self._step(x, u, k), dtype=float)

    def step_derivatives(
        self, x: FloatArray, u: FloatArray, k: int
    ) -> tuple[FloatArray, FloatArray]:
        if self._step_derivatives is None:
            return super().step_derivatives(x, u, k)
        fx, fu = self._step_derivatives(x, u, k)
        return np.asarray(fx, dtype=float), np.asarray(fu, dtype=float)

    def running_cost(self, x: FloatArray, u: FloatArray, k: int) -> CostTerms:
        return self._running_cost(x, u, k)

    def final_cost(self, x: FloatArray) -> CostTerms:
        return self._final_cost(x)
