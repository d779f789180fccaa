"""Box-constrained iLQG (Tassa, Mansard, Todorov, ICRA 2014) on an :class:`IlqgProblem`.

One iteration:

1. Derivatives along the nominal: :meth:`IlqgProblem.linearize` (or, in the
   first iteration, the ``linearization`` the caller passed, e.g. shifted
   from the previous MPC solve) and :meth:`IlqgProblem.quadratize`.
2. Backward pass (:mod:`rwalk_drake.ilqg.backward_pass`). When a box QP fails
   (``Quu`` not positive definite on the free set) the regularisation grows
   and the pass is retried; above ``regularisation_max`` the solve stops with
   status ``regularisation_cap``.
3. Convergence test (the stopping rule below).
4. Forward pass: closed-loop rollouts
   ``u = clip(u_bar + alpha k + K (x (-) x_bar))`` for each ``alpha`` of the
   line search; the first with ``actual / expected reduction >
   acceptance_ratio`` is accepted and the regularisation shrinks; if none is,
   it grows. A trial whose rollout produces NaN or inf is rejected.

Stopping rule: the solve is ``converged`` only when the backward pass at the
current nominal predicts that little is left to gain, while the
regularisation is below ``gradient_check_regularisation`` (a large one
shortens the step and so shrinks both measures artificially):

* the predicted reduction of the *full* step, ``expected_reduction(1)``, is
  at most ``cost_tolerance * |cost|``; or
* the gradient measure ``mean_k max_i |k_i| / (|u_i| + 1)`` of the box-QP
  step ``k`` (zero in the controls held at a bound) is below
  ``gradient_tolerance``.

One more case, at any regularisation: the line search found no step that
lowers the cost while the full step's predicted reduction is at most
``cost_tolerance * |cost|`` (at an optimum round-off defeats every step; far
from one a step predicted to gain that little would still gain it).

The cost change of an accepted step is never a convergence test: a step the
line search shortened (``alpha`` down to 1e-3) changes the cost little because
it is short, not because the nominal is optimal.

Regularisation schedule (Tassa, Erez, Todorov, IROS 2012, with a floor as in
Crocoddyl): with ``f = regularisation_growth``, after a failure
``d = max(d f, f); lambda = max(lambda d, lambda_min)``, after a success
``d = min(d / f, 1 / f); lambda = max(lambda d, lambda_min)``. It never
becomes 0; only ``regularisation_initial`` may be 0 (an exact Newton first
step).

The nominal trajectory is always finite: NaN from the dynamics in the first
rollout ends the solve with status ``nan_dynamics`` before any iteration, and
non-finite trial rollouts are never accepted.
"""

from __future__ import annotations

import dataclasses
import enum
import functools
import logging
import math
import time
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rwalk_drake.common.errors import SolverError
from rwalk_drake.ilqg.backward_pass import (
    BackwardPassResult,
    TrajectoryDerivatives,
    backward_pass,
)
from rwalk_drake.ilqg.policy import IlqgPolicy
from rwalk_drake.ilqg.problem import IlqgProblem, Linearization
from rwalk_drake.ilqg.settings import IlqgSettings

__all__ = ["IlqgResult", "IlqgStatus", "IterationDiagnostics", "solve"]

FloatArray = NDArray[np.float64]
_logger = logging.getLogger(__name__)


class IlqgStatus(enum.StrEnum):
    """Why a solve stopped.

    Attributes:
        CONVERGED: the full step's predicted reduction is small relative to
            the cost, or the gradient measure is small (both under a small
            regularisation); see the module docstring.
        MAX_ITERATIONS: ``max_iterations`` reached first.
        REGULARISATION_CAP: the regularisation exceeded
            ``regularisation_max`` (failed backward passes or line searches).
        NAN_DYNAMICS: the dynamics returned NaN or inf in the initial rollout.
        NAN_COST: the cost was NaN or inf in the initial rollout.
        NAN_DERIVATIVES: a Jacobian or cost derivative was NaN or inf.
    """

    CONVERGED = "converged"
    MAX_ITERATIONS = "max_iterations"
    REGULARISATION_CAP = "regularisation_cap"
    NAN_DYNAMICS = "nan_dynamics"
    NAN_COST = "nan_cost"
    NAN_DERIVATIVES = "nan_derivatives"


@dataclasses.dataclass(frozen=True, kw_only=True)
class IterationDiagnostics:
    """What one iteration did.

    Attributes:
        iteration: 1-based iteration number.
        cost: Cost of the nominal at the start of the iteration.
        new_cost: Cost at its end (equal to ``cost`` unless a step was accepted).
        regularisation: ``lambda`` of the backward pass that succeeded (or the
            value that exceeded the cap).
        backward_pass_failures: Failed backward passes (Cholesky) this
            iteration, each followed by a regularisation increase.
        seconds_linearize: Wall time in linearize + quadratize, s (0 when the
            nominal did not change since the last iteration).
        seconds_backward_pass: Wall time in backward passes, s.
        used_supplied_linearization: The caller's ``linearization`` was used
            instead of ``problem.linearize``.
        gradient_norm: ``mean_k max_i |k_i| / (|u_i| + 1)``; NaN if the
            backward pass failed.
        expected_reduction: Predicted reduction for the last step size tried
            (for the accepted one when ``accepted``); NaN if none was tried or
            the trial was not finite.
        actual_reduction: ``cost - trial cost`` for that step; NaN likewise.
        step_size: Accepted ``alpha``; 0 when no step was accepted.
        accepted: Whether a step was accepted.
        line_search_trials: Rollouts tried by the line search.
        nan_trials: Of these, the ones that produced NaN or inf.
        seconds_forward_pass: Wall time in line-search rollouts, s.
        predicted_reduction: Reduction predicted for the full step
            (``alpha = 1``) by the successful backward pass; NaN if none
            succeeded.
    """

    iteration: int
    cost: float
    new_cost: float
    regularisation: float
    backward_pass_failures: int
    seconds_linearize: float
    seconds_backward_pass: float
    used_supplied_linearization: bool
    gradient_norm: float = math.nan
    expected_reduction: float = math.nan
    actual_reduction: float = math.nan
    step_size: float = 0.0
    accepted: bool = False
    line_search_trials: int = 0
    nan_trials: int = 0
    seconds_forward_pass: float = 0.0
    predicted_reduction: float = math.nan


@dataclasses.dataclass(frozen=True)
class IlqgResult:
    """Outcome of :func:`solve`.

    Attributes:
        xs: Final nominal states, shape (N+1, n_point), finite, except after
            ``nan_dynamics`` in the initial rollout, where the states from the
            failing knot on repeat the last finite state.
        us: Final nominal controls, shape (N, nu), finite and within bounds.
        policy: Nominal plus the last backward pass's gains (zero gains if no
            backward pass succeeded).
        cost: Total cost of ``xs``, ``us`` (inf after a failed initial rollout).
        converged: ``status is IlqgStatus.CONVERGED``.
        status: Why the solve stopped.
        message: One human-readable line about the stop.
        iterations: Iterations run (one ``diagnostics`` entry each).
        diagnostics: One :class:`IterationDiagnostics` per iteration.
        linearize_calls: Calls to ``problem.linearize`` (the caller's
            ``linearization`` is not counted).
        seconds_linearize: Total wall time in linearize + quadratize, s.
        seconds_total: Total wall time of the solve, s.
        regularisation: Final ``lambda``; pass it as the next solve's
            ``regularisation_initial`` in MPC.
        linearization: Dynamics Jacobians of the last backward pass, about the
            nominal before its accepted step (None if none was computed).
    """

    xs: FloatArray
    us: FloatArray
    policy: IlqgPolicy
    cost: float
    converged: bool
    status: IlqgStatus
    message: str
    iterations: int
    diagnostics: list[IterationDiagnostics]
    linearize_calls: int
    seconds_linearize: float
    seconds_total: float
    regularisation: float
    linearization: Linearization | None


class _Regulariser:
    """Tassa's quadratic regularisation schedule, floored at ``regularisation_min``."""

    def __init__(self, settings: IlqgSettings) -> None:
        self.value = float(settings.regularisation_initial)
        self._delta = 1.0
        self._factor = float(settings.regularisation_growth)
        self._min = float(settings.regularisation_min)
        self._max = float(settings.regularisation_max)

    def increase(self) -> bool:
        """Grow lambda; False when it exceeds the cap (value is then left above it)."""
        self._delta = max(self._delta * self._factor, self._factor)
        self.value = max(self.value * self._delta, self._min)
        return self.value <= self._max

    def decrease(self) -> None:
        """Shrink lambda, never below the minimum."""
        self._delta = min(self._delta / self._factor, 1.0 / self._factor)
        self.value = max(self.value * self._delta, self._min)


@dataclasses.dataclass
class _Rollout:
    xs: FloatArray
    us: FloatArray
    cost: float
    failure: IlqgStatus | None = None
    failed_knot: int | None = None


def _rollout(
    problem: IlqgProblem,
    x0: FloatArray,
    us_nominal: FloatArray,
    xs_nominal: FloatArray | None = None,
    gains: FloatArray | None = None,
    feedforward: FloatArray | None = None,
    alpha: float = 0.0,
) -> _Rollout:
    """Simulate from ``x0``; with ``gains``, in closed loop about ``xs_nominal``."""
    n = problem.horizon
    xs = np.empty((n + 1, x0.shape[0]))
    us = np.empty((n, problem.nu))
    xs[0] = x0
    cost = 0.0
    for k in range(n):
        x = xs[k]
        u = us_nominal[k]
        if gains is not None and xs_nominal is not None:
            dx = problem.difference(xs_nominal[k], x)
            u = u + gains[k] @ dx
            if feedforward is not None and alpha != 0.0:
                u = u + alpha * feedforward[k]
        u = problem.clamp(u)
        us[k] = u
        if not np.isfinite(u).all():
            xs[k + 1 :] = x
            us[k:] = us_nominal[k:]
            return _Rollout(xs, us, math.inf, IlqgStatus.NAN_DYNAMICS, k)
        cost += problem.running_cost_value(x, u, k)
        x_next = np.asarray(problem.step(x, u, k), dtype=float)
        if x_next.shape != x0.shape:
            raise SolverError(
                f"problem.step returned shape {x_next.shape} at knot {k}, expected {x0.shape}"
            )
        if not np.isfinite(x_next).all():
            xs[k + 1 :] = x
            us[k + 1 :] = problem.clamp(us_nominal[k + 1 :])
            return _Rollout(xs, us, math.inf, IlqgStatus.NAN_DYNAMICS, k)
        xs[k + 1] = x_next
    cost += problem.final_cost_value(xs[n])
    if not math.isfinite(cost):
        return _Rollout(xs, us, math.inf, IlqgStatus.NAN_COST, None)
    return _Rollout(xs, us, float(cost))


def _evaluate(problem: IlqgProblem, xs: FloatArray, us: FloatArray) -> _Rollout:
    """The cost of a given nominal ``(xs, us)``, without simulating it."""
    if xs.ndim != 2 or xs.shape[0] != problem.horizon + 1 or not np.isfinite(xs).all():
        raise SolverError(
            f"warm-start policy states have shape {xs.shape} (expected "
            f"({problem.horizon + 1}, n)) or are not finite"
        )
    cost = sum(problem.running_cost_value(xs[k], us[k], k) for k in range(problem.horizon))
    cost += problem.final_cost_value(xs[problem.horizon])
    if not math.isfinite(cost):
        return _Rollout(xs.copy(), us.copy(), math.inf, IlqgStatus.NAN_COST, None)
    return _Rollout(xs.copy(), us.copy(), float(cost))


def _gradient_norm(feedforward: FloatArray, us: FloatArray) -> float:
    return float(np.mean(np.max(np.abs(feedforward) / (np.abs(us) + 1.0), axis=1)))


def _initial_controls(
    problem: IlqgProblem, us_init: ArrayLike | IlqgPolicy
) -> tuple[FloatArray, IlqgPolicy | None]:
    n, nu = problem.horizon, problem.nu
    if isinstance(us_init, IlqgPolicy):
        if us_init.horizon != n or np.shape(us_init.us)[1] != nu:
            raise SolverError(
                f"initial policy has {us_init.horizon} knots of {np.shape(us_init.us)[1]} "
                f"controls, the problem {n} knots of {nu}"
            )
        if np.shape(us_init.gains)[2] != problem.nx:
            raise SolverError(
                f"initial policy gains have {np.shape(us_init.gains)[2]} state columns, "
                f"the problem's tangent dimension is {problem.nx}"
            )
        us = np.asarray(us_init.us, dtype=float)
        policy: IlqgPolicy | None = us_init
    else:
        us = np.array(us_init, dtype=float)
        if us.shape != (n, nu):
            raise SolverError(f"us_init has shape {us.shape}, expected ({n}, {nu})")
        policy = None
    if not np.isfinite(us).all():
        raise SolverError("us_init contains NaN or inf")
    return problem.clamp(us), policy


def solve(
    problem: IlqgProblem,
    x0: ArrayLike,
    us_init: ArrayLike | IlqgPolicy,
    settings: IlqgSettings | None = None,
    linearization: Linearization | tuple[ArrayLike, ArrayLike] | None = None,
    *,
    t0: float = 0.0,
    _checked: bool = False,
) -> IlqgResult:
    """Minimise the problem's cost from ``x0`` with box-constrained iLQG.

    Args:
        problem: The system, cost and control bounds.
        x0: Initial state (a point), shape (n_point,).
        us_init: Initial controls, shape (N, nu) (clipped into the bounds and
            rolled out open loop), or an :class:`IlqgPolicy` (e.g.
            ``previous.policy.shifted(1)``), rolled out in closed loop
            ``clip(u_bar + K (x (-) x_bar))``, which keeps a warm start near
            its nominal on unstable systems; its feedforward warm-starts the
            box QP.
        settings: Solver settings (validated here); default ``IlqgSettings()``.
        linearization: Jacobians ``(fx (N, nx, nx), fu (N, nx, nu))`` to use
            instead of ``problem.linearize`` in the first iteration, e.g. the
            previous solve's, shifted. They need not be exact (the line search
            guards the step); later iterations call ``problem.linearize``.
        t0: Time of knot 0, s (for the returned policy).
        _checked: Internal: the caller has validated ``settings`` already (a
            controller that solves at every control step with the settings of
            its validated configuration).

    Returns:
        An :class:`IlqgResult`. Non-convergence, NaN dynamics and the
        regularisation cap are reported in ``status``, not raised.

    Raises:
        ConfigError: Invalid settings.
        SolverError: Inconsistent shapes of ``x0``, ``us_init``,
            ``linearization`` or of what the problem returns.
    """
    start = time.perf_counter()
    settings = settings if settings is not None else IlqgSettings()
    if not _checked:
        settings.validate()
    x0 = _initial_state(problem, x0)
    us_nominal, init_policy = _initial_controls(problem, us_init)
    # A nominal that does not start at x0 (warm start taken as it is).
    gap = init_policy is not None and not settings.warm_start_rollout
    if gap:
        rollout = _evaluate(problem, np.asarray(init_policy.xs, dtype=float), us_nominal)
        feedforward_warm = np.asarray(init_policy.feedforward, dtype=float)
    elif init_policy is not None:
        rollout = _rollout(
            problem, x0, us_nominal, np.asarray(init_policy.xs, dtype=float), init_policy.gains
        )
        feedforward_warm: FloatArray | None = np.asarray(init_policy.feedforward, dtype=float)
    else:
        rollout = _rollout(problem, x0, us_nominal)
        feedforward_warm = None

    run = _Solve(problem, settings, x0, rollout, feedforward_warm, gap)
    if rollout.failure is not None:
        where = f" at knot {rollout.failed_knot}" if rollout.failed_knot is not None else ""
        return run.result(rollout.failure, f"initial rollout is not finite{where}", t0, start)
    status, message = IlqgStatus.MAX_ITERATIONS, f"{settings.max_iterations} iterations reached"
    for iteration in range(1, settings.max_iterations + 1):
        stop = run.iterate(iteration, linearization if iteration == 1 else None)
        if stop is not None:
            status, message = stop
            break
    return run.result(status, message, t0, start)


def _initial_state(problem: IlqgProblem, x0: ArrayLike) -> FloatArray:
    """``x0`` as a finite float vector whose difference has the tangent dimension."""
    x0 = np.array(x0, dtype=float).reshape(-1)
    if not np.isfinite(x0).all():
        raise SolverError(f"x0 contains NaN or inf: {x0}")
    dx0 = np.asarray(problem.difference(x0, x0))
    if dx0.shape != (problem.nx,):
        raise SolverError(
            f"problem.difference returns shape {dx0.shape}, expected the tangent "
            f"dimension ({problem.nx},); override difference() for non-vector states"
        )
    return x0


@dataclasses.dataclass
class _LineSearch:
    """What the forward passes of one iteration found."""

    accepted: _Rollout | None
    alpha: float
    expected: float
    actual: float
    trials: int
    nan_trials: int
    seconds: float


class _Solve:
    """The iterate of one solve and its bookkeeping, advanced by :meth:`iterate`.

    One iteration is the sequence of MuJoCo MPC's iLQG planner: derivatives
    along the nominal (:meth:`_derivatives`), the regularised backward pass
    (:meth:`_backward_pass`), the convergence test (:meth:`_converged`), the
    line search (:meth:`_line_search`), then the update of the nominal or of
    the regularisation.
    """

    def __init__(
        self,
        problem: IlqgProblem,
        settings: IlqgSettings,
        x0: FloatArray,
        rollout: _Rollout,
        feedforward_warm: FloatArray | None,
        gap: bool,
    ) -> None:
        n, nx, nu = problem.horizon, problem.nx, problem.nu
        self.problem = problem
        self.settings = settings
        self.x0 = x0
        self.xs, self.us, self.cost = rollout.xs, rollout.us, rollout.cost
        self.gains = np.zeros((n, nu, nx))
        self.feedforward = (
            np.zeros((n, nu)) if feedforward_warm is None else feedforward_warm.copy()
        )
        self.feedforward_warm = feedforward_warm
        #: Across a gap (a warm start taken as it is) the backward pass's
        #: prediction is not about the nominal: no convergence test, and any
        #: decrease is accepted, until a step has closed it.
        self.gap = gap
        self.regulariser = _Regulariser(settings)
        self.diagnostics: list[IterationDiagnostics] = []
        self.linearize_calls = 0
        self.seconds_linearize = 0.0
        self.last_linearization: Linearization | None = None
        self.derivatives: TrajectoryDerivatives | None = None

    def result(self, status: IlqgStatus, message: str, t0: float, start: float) -> IlqgResult:
        """The :class:`IlqgResult` of the current iterate."""
        iterations = len(self.diagnostics)
        _logger.debug("iLQG stopped after %d iterations: %s", iterations, message)
        problem = self.problem
        policy = IlqgPolicy(
            xs=self.xs.copy(),
            us=self.us.copy(),
            gains=self.gains,
            feedforward=self.feedforward,
            t0=float(t0),
            dt=problem.dt,
            u_min=problem.u_min.copy(),
            u_max=problem.u_max.copy(),
            state_space=problem.state_space,
        )
        return IlqgResult(
            xs=self.xs,
            us=self.us,
            policy=policy,
            cost=self.cost,
            converged=status is IlqgStatus.CONVERGED,
            status=status,
            message=message,
            iterations=iterations,
            diagnostics=self.diagnostics,
            linearize_calls=self.linearize_calls,
            seconds_linearize=self.seconds_linearize,
            seconds_total=time.perf_counter() - start,
            regularisation=self.regulariser.value,
            linearization=self.last_linearization,
        )

    def iterate(
        self,
        iteration: int,
        linearization: Linearization | tuple[ArrayLike, ArrayLike] | None,
    ) -> tuple[IlqgStatus, str] | None:
        """One iteration; ``(status, message)`` if the solve stops here, else None.

        Args:
            iteration: 1-based iteration number.
            linearization: The caller's Jacobians, used instead of
                ``problem.linearize`` if the derivatives are due (first iteration).
        """
        seconds_lin, supplied = 0.0, False
        if self.derivatives is None:  # Only after the nominal changed.
            seconds_lin, supplied = self._derivatives(linearization)
            if not self.derivatives.is_finite():
                self.diagnostics.append(
                    IterationDiagnostics(
                        iteration=iteration,
                        cost=self.cost,
                        new_cost=self.cost,
                        regularisation=self.regulariser.value,
                        backward_pass_failures=0,
                        seconds_linearize=seconds_lin,
                        seconds_backward_pass=0.0,
                        used_supplied_linearization=supplied,
                    )
                )
                return IlqgStatus.NAN_DERIVATIVES, "derivatives contain NaN or inf"

        bp, failures, seconds_bw = self._backward_pass()
        record = functools.partial(
            IterationDiagnostics,
            iteration=iteration,
            cost=self.cost,
            backward_pass_failures=failures,
            seconds_linearize=seconds_lin,
            seconds_backward_pass=seconds_bw,
            used_supplied_linearization=supplied,
        )
        if not bp.success:
            self.diagnostics.append(
                record(new_cost=self.cost, regularisation=self.regulariser.value)
            )
            return IlqgStatus.REGULARISATION_CAP, (
                f"backward pass failed at knot {bp.failed_knot} (Quu not positive definite "
                f"or not finite) "
                f"up to the regularisation cap {self.settings.regularisation_max:g}"
            )
        lam = self.regulariser.value
        self.gains, self.feedforward = bp.gains, bp.feedforward
        self.feedforward_warm = self.feedforward

        gradient = _gradient_norm(self.feedforward, self.us)
        predicted = bp.expected_reduction(1.0)
        record = functools.partial(record, gradient_norm=gradient, predicted_reduction=predicted)
        message = self._converged(gradient, predicted, lam)
        if message:
            self.regulariser.decrease()
            self.diagnostics.append(record(new_cost=self.cost, regularisation=lam))
            return IlqgStatus.CONVERGED, message

        search = self._line_search(bp)
        record = functools.partial(
            record,
            regularisation=lam,
            expected_reduction=search.expected,
            actual_reduction=search.actual,
            line_search_trials=search.trials,
            nan_trials=search.nan_trials,
            seconds_forward_pass=search.seconds,
        )
        if search.accepted is not None:
            self._accept(search, record, iteration, lam)
            return None
        self.diagnostics.append(record(new_cost=self.cost))
        return self._line_search_failed(predicted, search)

    def _derivatives(
        self, linearization: Linearization | tuple[ArrayLike, ArrayLike] | None
    ) -> tuple[float, bool]:
        """Dynamics and cost derivatives along the nominal; (seconds, supplied)."""
        problem = self.problem
        tic = time.perf_counter()
        if linearization is not None:
            lin = Linearization(*linearization)
        else:
            lin = problem.linearize(self.xs, self.us)
            self.linearize_calls += 1
        running, final = problem.quadratize(self.xs, self.us)
        self.derivatives = TrajectoryDerivatives.from_terms(
            lin, running, final, problem.nx, problem.nu
        )
        self.last_linearization = Linearization(self.derivatives.fx, self.derivatives.fu)
        seconds = time.perf_counter() - tic
        self.seconds_linearize += seconds
        return seconds, linearization is not None

    def _backward_pass(self) -> tuple[BackwardPassResult, int, float]:
        """The backward pass, the regularisation grown after each failure.

        Returns:
            ``(result, failures, seconds)``; ``result.success`` is False when
            the regularisation exceeded its cap.
        """
        problem = self.problem
        tic = time.perf_counter()
        failures = 0
        while True:
            bp: BackwardPassResult = backward_pass(
                self.derivatives,
                self.us,
                problem.u_min,
                problem.u_max,
                self.regulariser.value,
                self.settings.regularisation_type,
                self.settings.box_qp,
                self.feedforward_warm,
            )
            if bp.success:
                break
            failures += 1
            if not self.regulariser.increase():
                break
        return bp, failures, time.perf_counter() - tic

    def _converged(self, gradient: float, predicted: float, lam: float) -> str:
        """The convergence message if the backward pass predicts little left to gain, else ""."""
        settings = self.settings
        if self.gap or lam >= settings.gradient_check_regularisation:
            return ""
        if gradient < settings.gradient_tolerance:
            return f"gradient measure {gradient:.3g} < {settings.gradient_tolerance:g}"
        if predicted <= settings.cost_tolerance * abs(self.cost):
            return (
                f"predicted reduction of the full step {predicted:.3g} <= "
                f"{settings.cost_tolerance:g} * |cost| ({abs(self.cost):.6g})"
            )
        return ""

    def _line_search(self, bp: BackwardPassResult) -> _LineSearch:
        """Closed-loop rollouts for each ``alpha``; the first acceptable one is kept."""
        settings = self.settings
        tic = time.perf_counter()
        accepted: _Rollout | None = None
        expected = actual = math.nan
        alpha = 0.0
        trials = nan_trials = 0
        for alpha in settings.line_search_alphas:
            trial = _rollout(
                self.problem, self.x0, self.us, self.xs, self.gains, self.feedforward, alpha
            )
            trials += 1
            if trial.failure is not None:
                nan_trials += 1
                expected = actual = math.nan
                continue
            actual = self.cost - trial.cost
            expected = bp.expected_reduction(alpha)
            ratio = actual / expected if expected > 0.0 else math.copysign(1.0, actual)
            # Across a gap the predicted reduction does not hold: any decrease will do.
            if actual > 0.0 and (self.gap or ratio > settings.acceptance_ratio):
                accepted = trial
                break
        seconds = time.perf_counter() - tic
        return _LineSearch(accepted, alpha, expected, actual, trials, nan_trials, seconds)

    def _accept(
        self,
        search: _LineSearch,
        record: Callable[..., IterationDiagnostics],
        iteration: int,
        lam: float,
    ) -> None:
        """Take the accepted step as the new nominal.

        No convergence test here: a short step changes the cost little
        because it is short; the next backward pass decides.
        """
        settings, alpha, accepted = self.settings, search.alpha, search.accepted
        if alpha >= settings.regularisation_decrease_step:
            self.regulariser.decrease()
        elif alpha < settings.regularisation_increase_step:
            self.regulariser.increase()
        self.diagnostics.append(record(new_cost=accepted.cost, step_size=alpha, accepted=True))
        self.xs, self.us, self.cost = accepted.xs, accepted.us, accepted.cost
        self.derivatives = None
        _logger.debug(
            "iLQG iteration %d: cost %.6g, alpha %.3g, lambda %.3g",
            iteration,
            self.cost,
            alpha,
            lam,
        )
        self.gap = False

    def _line_search_failed(
        self, predicted: float, search: _LineSearch
    ) -> tuple[IlqgStatus, str] | None:
        """After a failed line search: stop (converged or capped) or grow the regularisation."""
        settings = self.settings
        if not self.gap and predicted <= settings.cost_tolerance * abs(self.cost):
            # Not even the full step's (small) prediction is realised by any
            # step: nothing is left to gain, whatever the regularisation.
            return IlqgStatus.CONVERGED, (
                f"line search failed with a predicted reduction of the full step "
                f"{predicted:.3g} <= {settings.cost_tolerance:g} * |cost| ({abs(self.cost):.6g})"
            )
        if not self.regulariser.increase():
            return IlqgStatus.REGULARISATION_CAP, (
                f"line search failed ({search.nan_trials} of {search.trials} trials not finite) "
                f"up to the regularisation cap {settings.regularisation_max:g}"
            )
        return None
