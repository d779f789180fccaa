"""Projected-Newton solver of a box-constrained quadratic program.

Solves::

    minimise    0.5 x' H x + g' x
    subject to  lower <= x <= upper

with the algorithm of Tassa, Mansard and Todorov, "Control-limited differential
dynamic programming" (ICRA 2014), Algorithm 2, as in their ``boxQP.m``:

1. At the current iterate, a variable is *clamped* when it sits on a bound and
   the gradient pushes it outwards (``x == lower`` and ``grad > 0``, or
   ``x == upper`` and ``grad < 0``); the others are *free*.
2. A Newton step on the free variables, with the clamped ones held, gives a
   search direction; the Cholesky factor of ``H_ff`` is recomputed only when
   the free set changes.
3. An Armijo line search along the *projected* step ``clip(x + s * d)``.

Only the free block ``H_ff`` has to be positive definite. The iLQG backward
pass reuses the returned factor to compute feedback gains on the free
dimensions only.

Deviation from ``boxQP.m``: the termination tests are made after the free set
and the factor have been updated at the current iterate, so the returned
``free`` mask and ``cholesky_free`` always describe the returned ``x``.
"""

from __future__ import annotations

import dataclasses
import enum

import numpy as np
import scipy.linalg.lapack
from numpy.typing import ArrayLike, NDArray

from rwalk_drake.common.checks import one_of
from rwalk_drake.common.errors import SolverError
from rwalk_drake.ilqg.settings import BoxQpSettings

__all__ = ["BoxQpResult", "BoxQpStatus", "solve_box_qp"]


class BoxQpStatus(enum.Enum):
    """Why the box QP stopped. The codes are those of Tassa's ``boxQP.m``.

    Attributes:
        NON_FINITE_DATA: ``H`` or ``g`` contains NaN or inf (failure).
        HESSIAN_NOT_POSITIVE_DEFINITE: the Cholesky factorisation of the free
            block failed (failure).
        NO_DESCENT: the Newton direction is not a descent direction; with a
            positive definite ``H_ff`` this only happens when the free gradient
            is zero up to round-off, so the iterate is accepted.
        MAX_ITERATIONS: iteration limit reached.
        MAX_LINE_SEARCH: the Armijo line search went below ``min_step``.
        NO_BOUNDS: every bound is infinite; the Newton point is returned.
        SMALL_IMPROVEMENT: relative improvement below the tolerance.
        SMALL_GRADIENT: norm of the free gradient below the tolerance.
        ALL_CLAMPED: every variable is clamped (``H_ff`` is empty).
    """

    NON_FINITE_DATA = -2
    HESSIAN_NOT_POSITIVE_DEFINITE = -1
    NO_DESCENT = 0
    MAX_ITERATIONS = 1
    MAX_LINE_SEARCH = 2
    NO_BOUNDS = 3
    SMALL_IMPROVEMENT = 4
    SMALL_GRADIENT = 5
    ALL_CLAMPED = 6

    @property
    def succeeded(self) -> bool:
        """False only when no usable solution (or factor) exists."""
        return self.value >= 0


@dataclasses.dataclass(frozen=True)
class BoxQpResult:
    """Solution of a box QP.

    Attributes:
        x: Solution, shape (n,), within the bounds exactly (or the initial
            point when ``status`` is a failure).
        free: Boolean mask, shape (n,), of the variables that are not clamped
            at ``x``.
        cholesky_free: Lower-triangular Cholesky factor ``L`` of the free block,
            ``H[free][:, free] = L L'``, shape (n_free, n_free). Empty (0, 0)
            when everything is clamped or on failure.
        status: Why the solver stopped.
        iterations: Projected-Newton iterations performed.
        factorizations: Cholesky factorisations performed.
    """

    x: NDArray[np.float64]
    free: NDArray[np.bool_]
    cholesky_free: NDArray[np.float64]
    status: BoxQpStatus
    iterations: int
    factorizations: int

    @property
    def succeeded(self) -> bool:
        """Shorthand for ``status.succeeded``."""
        return self.status.succeeded

    def solve_free(self, rhs: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return ``H_ff^-1 rhs`` for ``rhs`` of shape (n_free,) or (n_free, m)."""
        return _cho_solve(self.cholesky_free, np.asarray(rhs, dtype=float))


def _vector(value: ArrayLike, n: int, name: str) -> NDArray[np.float64]:
    array = np.asarray(value, dtype=float)
    if array.shape == (n,):
        return array
    if array.ndim == 0:
        return np.full(n, float(array))
    raise SolverError(f"box QP {name} has shape {array.shape}, expected ({n},)")


def _objective(h: NDArray[np.float64], g: NDArray[np.float64], x: NDArray[np.float64]) -> float:
    return float(x @ g + 0.5 * x @ (h @ x))


def _cholesky(matrix: NDArray[np.float64]) -> NDArray[np.float64] | None:
    """Lower Cholesky factor, or None when ``matrix`` is not positive definite."""
    # LAPACK directly: the scipy.linalg wrappers cost more than the
    # factorisation itself at the sizes of a per-knot QP.
    factor, info = scipy.linalg.lapack.dpotrf(matrix, lower=1, clean=1)
    return np.asarray(factor) if info == 0 else None


def _cho_solve(factor: NDArray[np.float64], rhs: NDArray[np.float64]) -> NDArray[np.float64]:
    """``(L L')^-1 rhs`` for the lower factor ``L``."""
    solution, info = scipy.linalg.lapack.dpotrs(factor, rhs, lower=1)
    if info != 0:  # pragma: no cover (only on invalid arguments)
        raise SolverError(f"LAPACK dpotrs failed with info={info}")
    return np.asarray(solution)


def _initial_point(
    lower: NDArray[np.float64], upper: NDArray[np.float64], x0: ArrayLike | None
) -> NDArray[np.float64]:
    n = lower.shape[0]
    if x0 is not None:
        x = np.array(x0, dtype=float).reshape(-1)
        if x.shape != (n,):
            raise SolverError(f"box QP warm start has shape {x.shape}, expected ({n},)")
        x[~np.isfinite(x)] = 0.0
        return np.clip(x, lower, upper)
    # Tassa: the midpoint of the finite bounds, the finite bound when only one
    # is finite, zero when neither is.
    lo_ok, up_ok = np.isfinite(lower), np.isfinite(upper)
    x = np.zeros(n)
    both = lo_ok & up_ok
    x[both] = 0.5 * (lower[both] + upper[both])
    x[lo_ok & ~up_ok] = lower[lo_ok & ~up_ok]
    x[up_ok & ~lo_ok] = upper[up_ok & ~lo_ok]
    return x


def solve_box_qp(
    hessian: ArrayLike,
    gradient: ArrayLike,
    lower: ArrayLike,
    upper: ArrayLike,
    x0: ArrayLike | None = None,
    settings: BoxQpSettings | None = None,
) -> BoxQpResult:
    """Minimise ``0.5 x' H x + g' x`` subject to ``lower <= x <= upper``.

    Args:
        hessian: Symmetric matrix ``H``, shape (n, n). Only the block of the
            free variables needs to be positive definite.
        gradient: Linear term ``g``, shape (n,).
        lower: Lower bounds, shape (n,); ``-inf`` for none.
        upper: Upper bounds, shape (n,); ``+inf`` for none.
        x0: Warm start, shape (n,); clipped into the box (non-finite entries
            are replaced by 0). Default: Tassa's midpoint rule.
        settings: Solver settings; defaults to ``BoxQpSettings()``. Its
            ``kernels`` chooses the compiled solver (``"numba"``, compiled on
            first use) or this module's numpy reference (``"numpy"``).

    Returns:
        A :class:`BoxQpResult`. Failure (non-positive-definite free block,
        non-finite data) is reported in ``status``, not raised.

    Raises:
        SolverError: Inconsistent shapes, NaN bounds or ``lower > upper``.
        ConfigError: ``settings.kernels`` is neither ``"numba"`` nor ``"numpy"``.
    """
    settings = settings if settings is not None else BoxQpSettings()
    h = np.asarray(hessian, dtype=float)
    g = np.asarray(gradient, dtype=float).reshape(-1)
    n = g.shape[0]
    lo = _vector(lower, n, "lower bound")
    up = _vector(upper, n, "upper bound")
    if h.shape != (n, n):
        raise SolverError(f"box QP Hessian has shape {h.shape}, expected ({n}, {n})")
    if np.isnan(lo).any() or np.isnan(up).any():
        raise SolverError(f"box QP bounds contain NaN: lower={lo}, upper={up}")
    if np.any(lo > up):
        bad = np.flatnonzero(lo > up)
        raise SolverError(
            f"box QP lower bound exceeds upper bound at indices {bad.tolist()}: "
            f"lower={lo[bad]}, upper={up[bad]}"
        )

    if settings.kernels == "numba":
        from rwalk_drake.ilqg.compiled_kernels import compiled_box_qp

        return compiled_box_qp(h, g, lo, up, _initial_point(lo, up, x0), settings)
    one_of("BoxQpSettings.kernels", settings.kernels, ["numba", "numpy"])
    return _solve_checked(h, g, lo, up, _initial_point(lo, up, x0), settings)


def _clip(x: NDArray[np.float64], lo: NDArray[np.float64], up: NDArray[np.float64]):
    # np.minimum(np.maximum()) is np.clip's result at a fraction of its overhead.
    return np.minimum(np.maximum(x, lo), up)


def _solve_checked(
    h: NDArray[np.float64],
    g: NDArray[np.float64],
    lo: NDArray[np.float64],
    up: NDArray[np.float64],
    x: NDArray[np.float64],
    settings: BoxQpSettings,
) -> BoxQpResult:
    """:func:`solve_box_qp` on checked data from the start point ``x`` (in the box).

    The iLQG backward pass calls this directly: it checks its bounds once per
    pass, not once per knot. This is the numpy reference; ``settings.kernels``
    is not looked at here.
    """
    trivial = _trivial_result(h, g, lo, up, x)
    if trivial is not None:
        return trivial
    return _projected_newton(h, g, lo, up, x, settings)


def _trivial_result(
    h: NDArray[np.float64],
    g: NDArray[np.float64],
    lo: NDArray[np.float64],
    up: NDArray[np.float64],
    x: NDArray[np.float64],
) -> BoxQpResult | None:
    """The result without iterating (non-finite data, no variable, no bound), else None."""
    n = g.shape[0]
    empty = np.zeros((0, 0))
    if not (np.isfinite(h).all() and np.isfinite(g).all()):
        return BoxQpResult(x, np.ones(n, bool), empty, BoxQpStatus.NON_FINITE_DATA, 0, 0)
    if n == 0:
        return BoxQpResult(x, np.ones(0, bool), empty, BoxQpStatus.SMALL_GRADIENT, 0, 0)
    if not (np.isfinite(lo).any() or np.isfinite(up).any()):
        factor = _cholesky(h)
        if factor is None:
            return BoxQpResult(
                x, np.ones(n, bool), empty, BoxQpStatus.HESSIAN_NOT_POSITIVE_DEFINITE, 0, 1
            )
        x = -_cho_solve(factor, g)
        return BoxQpResult(x, np.ones(n, bool), factor, BoxQpStatus.NO_BOUNDS, 0, 1)
    return None


def _free_set(
    h: NDArray[np.float64],
    g: NDArray[np.float64],
    lo: NDArray[np.float64],
    up: NDArray[np.float64],
    x: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Gradient at ``x`` and the mask of the variables that are not clamped there."""
    grad = g + h @ x
    clamped = ((x == lo) & (grad > 0.0)) | ((x == up) & (grad < 0.0))
    return grad, ~clamped


def _newton_direction(
    h: NDArray[np.float64],
    g: NDArray[np.float64],
    x: NDArray[np.float64],
    factor: NDArray[np.float64],
    free: NDArray[np.bool_],
    all_free: bool,
) -> NDArray[np.float64]:
    """Newton step on the free variables with the clamped ones held (zero there)."""
    if all_free:
        return -_cho_solve(factor, g) - x
    clamped = ~free
    grad_clamped = g[free] + h[free][:, clamped] @ x[clamped]
    search = np.zeros(g.shape[0])
    search[free] = -_cho_solve(factor, grad_clamped) - x[free]
    return search


def _armijo_search(
    h: NDArray[np.float64],
    g: NDArray[np.float64],
    lo: NDArray[np.float64],
    up: NDArray[np.float64],
    x: NDArray[np.float64],
    search: NDArray[np.float64],
    value: float,
    slope: float,
    settings: BoxQpSettings,
) -> tuple[NDArray[np.float64], float] | None:
    """Armijo line search on the projected step: the accepted point and its value, or None."""
    armijo, step_decrease, min_step = settings.armijo, settings.step_decrease, settings.min_step
    step = 1.0
    candidate = _clip(x + step * search, lo, up)
    candidate_value = _objective(h, g, candidate)
    while (candidate_value - value) / (step * slope) < armijo:
        step *= step_decrease
        if step < min_step:
            return None
        candidate = _clip(x + step * search, lo, up)
        candidate_value = _objective(h, g, candidate)
    return candidate, candidate_value


def _projected_newton(
    h: NDArray[np.float64],
    g: NDArray[np.float64],
    lo: NDArray[np.float64],
    up: NDArray[np.float64],
    x: NDArray[np.float64],
    settings: BoxQpSettings,
) -> BoxQpResult:
    """The projected-Newton iterations of the module docstring from ``x``."""
    n = g.shape[0]
    empty = np.zeros((0, 0))
    value = _objective(h, g, x)
    old_value: float | None = None
    factor: NDArray[np.float64] = empty
    factored_free: NDArray[np.bool_] | None = None
    factorizations = 0
    status = BoxQpStatus.MAX_ITERATIONS
    free = np.ones(n, bool)
    iterations = 0
    min_gradient_squared = settings.min_gradient**2
    min_relative_improvement = settings.min_relative_improvement

    for iteration in range(1, settings.max_iterations + 1):
        iterations = iteration
        grad, free = _free_set(h, g, lo, up, x)
        all_free = free.all()
        if not all_free and not free.any():
            status, factor = BoxQpStatus.ALL_CLAMPED, empty
            break
        if factored_free is None or not np.array_equal(free, factored_free):
            new_factor = _cholesky(h if all_free else h[free][:, free])
            factorizations += 1
            if new_factor is None:
                status, factor = BoxQpStatus.HESSIAN_NOT_POSITIVE_DEFINITE, empty
                break
            factor, factored_free = new_factor, free
        if old_value is not None and old_value - value < (
            min_relative_improvement * abs(old_value)
        ):
            status = BoxQpStatus.SMALL_IMPROVEMENT
            break
        grad_free = grad if all_free else grad[free]
        if grad_free @ grad_free < min_gradient_squared:
            status = BoxQpStatus.SMALL_GRADIENT
            break
        search = _newton_direction(h, g, x, factor, free, all_free)
        slope = float(search @ grad)
        if slope >= 0.0:
            status = BoxQpStatus.NO_DESCENT
            break
        accepted = _armijo_search(h, g, lo, up, x, search, value, slope, settings)
        if accepted is None:
            status = BoxQpStatus.MAX_LINE_SEARCH
            break
        old_value, (x, value) = value, accepted
    else:
        # Out of iterations after a step: make the free set and factor describe x.
        _, free = _free_set(h, g, lo, up, x)
        if not free.any():
            factor = empty
        elif factored_free is None or not np.array_equal(free, factored_free):
            new_factor = _cholesky(h[free][:, free])
            factorizations += 1
            if new_factor is None:
                status, factor = BoxQpStatus.HESSIAN_NOT_POSITIVE_DEFINITE, empty
            else:
                factor = new_factor

    return BoxQpResult(x, free, factor, status, iterations, factorizations)
