"""Tests of the box-constrained iLQG solver, its policy and its settings."""

from __future__ import annotations

import dataclasses
import pickle

import numpy as np
import pytest

from rwalk_drake.common.errors import ConfigError, SolverError
from rwalk_drake.ilqg import (
    BoxQpSettings,
    CostTerms,
    FunctionProblem,
    FunctionStateSpace,
    IlqgPolicy,
    IlqgResult,
    IlqgSettings,
    IlqgStatus,
    Linearization,
    TrajectoryDerivatives,
    VectorSpace,
    backward_pass,
    solve,
)
from tests.support.ilqg_reference import (
    condensed_lqr,
    reference_backward_pass,
    reference_ilqr,
    riccati_lqr,
)

# -- problems -----------------------------------------------------------------


@dataclasses.dataclass
class LinearQuadratic:
    """A random time-varying LQ problem with a state-control cross term."""

    a: list[np.ndarray]
    b: list[np.ndarray]
    q: np.ndarray
    r: np.ndarray
    s: np.ndarray
    q_final: np.ndarray

    @classmethod
    def random(cls, seed: int, nx: int = 4, nu: int = 2, horizon: int = 15) -> LinearQuadratic:
        rng = np.random.default_rng(seed)
        a = [np.eye(nx) + 0.1 * rng.normal(size=(nx, nx)) for _ in range(horizon)]
        b = [0.3 * rng.normal(size=(nx, nu)) for _ in range(horizon)]
        m = rng.normal(size=(nx, nx))
        q = m @ m.T + np.eye(nx)
        r = np.diag(rng.uniform(0.5, 2.0, size=nu))
        s = 0.1 * rng.normal(size=(nu, nx))
        q_final = 5.0 * np.eye(nx)
        return cls(a, b, q, r, s, q_final)

    def problem(self, u_min: float | None = None, u_max: float | None = None) -> FunctionProblem:
        nx, nu = self.b[0].shape

        def running(x: np.ndarray, u: np.ndarray, k: int) -> CostTerms:
            return CostTerms(
                value=0.5 * x @ self.q @ x + 0.5 * u @ self.r @ u + u @ self.s @ x,
                lx=self.q @ x + self.s.T @ u,
                lxx=self.q,
                lu=self.r @ u + self.s @ x,
                luu=self.r,
                lux=self.s,
            )

        def final(x: np.ndarray) -> CostTerms:
            return CostTerms(
                value=0.5 * x @ self.q_final @ x, lx=self.q_final @ x, lxx=self.q_final
            )

        return FunctionProblem(
            nx,
            nu,
            len(self.a),
            0.01,
            lambda x, u, k: self.a[k] @ x + self.b[k] @ u,
            running,
            final,
            step_derivatives=lambda x, u, k: (self.a[k], self.b[k]),
            u_min=u_min,
            u_max=u_max,
        )


G = 9.81


def pendulum(
    horizon: int = 100,
    dt: float = 0.05,
    u_max: float | None = 3.0,
    target: float = np.pi,
    damping: float = 0.1,
    control_weight: float = 1e-2,
    final_weights: tuple[float, float] = (1000.0, 100.0),
    analytic: bool = True,
) -> FunctionProblem:
    """Unit pendulum (m = l = 1, angle 0 hanging down), semi-implicit Euler.

    Holding it up would take 9.81 N m, so with |u| <= 3 N m it must swing.
    """

    def step(x: np.ndarray, u: np.ndarray, k: int) -> np.ndarray:
        theta, omega = x
        omega_next = omega + dt * (u[0] - G * np.sin(theta) - damping * omega)
        return np.array([theta + dt * omega_next, omega_next])

    def derivatives(x: np.ndarray, u: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        theta = x[0]
        dw_dtheta = -dt * G * np.cos(theta)
        dw_domega = 1.0 - dt * damping
        fx = np.array([[1.0 + dt * dw_dtheta, dt * dw_domega], [dw_dtheta, dw_domega]])
        fu = np.array([[dt * dt], [dt]])
        return fx, fu

    def running(x: np.ndarray, u: np.ndarray, k: int) -> CostTerms:
        return CostTerms.gauss_newton(u, np.zeros((1, 2)), np.eye(1), [control_weight])

    def final(x: np.ndarray) -> CostTerms:
        return CostTerms.gauss_newton(x - [target, 0.0], np.eye(2), None, final_weights)

    bound = None if u_max is None else u_max
    return FunctionProblem(
        2,
        1,
        horizon,
        dt,
        step,
        running,
        final,
        step_derivatives=derivatives if analytic else None,
        u_min=None if bound is None else -bound,
        u_max=bound,
    )


# -- LQR: the first iteration is the Riccati solution ---------------------------


@pytest.mark.parametrize(
    ("bounds", "regularisation_type"),
    [(None, "control"), (1e3, "control"), (None, "state")],
    ids=["unbounded", "inactive-bounds", "state-regularisation"],
)
def test_first_iteration_on_lq_problem_is_the_riccati_solution(
    bounds: float | None, regularisation_type: str
) -> None:
    lq = LinearQuadratic.random(seed=5)
    problem = lq.problem(None if bounds is None else -bounds, bounds)
    rng = np.random.default_rng(6)
    x0 = rng.normal(size=4)
    us_init = rng.normal(size=(15, 2))
    settings = IlqgSettings(
        max_iterations=1, regularisation_initial=0.0, regularisation_type=regularisation_type
    )

    result = solve(problem, x0, us_init, settings)

    gains, value = riccati_lqr(lq.a, lq.b, lq.q, lq.r, lq.s, lq.q_final)
    us_opt, cost_opt = condensed_lqr(lq.a, lq.b, lq.q, lq.r, lq.s, lq.q_final, x0)
    gain_error = np.max(np.abs(result.policy.gains - gains))
    assert gain_error < 1e-8, f"max |K - K_lqr| = {gain_error:.3g}"
    np.testing.assert_allclose(result.us, us_opt, atol=1e-8)
    assert result.cost == pytest.approx(cost_opt, rel=1e-10)
    assert result.cost == pytest.approx(0.5 * x0 @ value[0] @ x0, rel=1e-10)
    assert result.diagnostics[0].step_size == 1.0
    # Newton step on a quadratic: the prediction is exact.
    d = result.diagnostics[0]
    assert d.actual_reduction == pytest.approx(d.expected_reduction, rel=1e-8)
    # The stop is reported as such, even after a convergence test that did not stop it.
    assert result.status is IlqgStatus.MAX_ITERATIONS
    assert result.message == "1 iterations reached"


def test_lq_problem_converges_after_one_step() -> None:
    lq = LinearQuadratic.random(seed=8)
    result = solve(lq.problem(), np.ones(4), np.zeros((15, 2)), IlqgSettings())
    assert result.converged, result.message
    assert result.status is IlqgStatus.CONVERGED
    _, cost_opt = condensed_lqr(lq.a, lq.b, lq.q, lq.r, lq.s, lq.q_final, np.ones(4))
    assert result.cost == pytest.approx(cost_opt, rel=1e-9)


def test_supplied_linearization_replaces_the_first_linearize_call() -> None:
    lq = LinearQuadratic.random(seed=9)
    base = lq.problem()

    def no_jacobians(x: np.ndarray, u: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        raise AssertionError("linearize must not be called when a linearization is supplied")

    problem = FunctionProblem(
        base.nx,
        base.nu,
        base.horizon,
        base.dt,
        base.step,
        base.running_cost,
        base.final_cost,
        step_derivatives=no_jacobians,
    )
    supplied = Linearization(np.array(lq.a), np.array(lq.b))
    settings = IlqgSettings(max_iterations=1, regularisation_initial=0.0)

    result = solve(problem, np.ones(4), np.zeros((15, 2)), settings, linearization=supplied)

    gains, _ = riccati_lqr(lq.a, lq.b, lq.q, lq.r, lq.s, lq.q_final)
    np.testing.assert_allclose(result.policy.gains, gains, atol=1e-8)
    assert result.linearize_calls == 0
    assert result.diagnostics[0].used_supplied_linearization
    with pytest.raises(SolverError, match="linearization fx has shape"):
        solve(problem, np.ones(4), np.zeros((15, 2)), settings, (supplied.fx[1:], supplied.fu))


# -- comparison with the plain reference DDP -----------------------------------


def test_backward_pass_matches_reference_on_a_nonlinear_trajectory() -> None:
    problem = pendulum(horizon=30, u_max=None)
    rng = np.random.default_rng(21)
    us = rng.normal(size=(30, 1))
    xs = [np.array([0.3, -0.2])]
    for k in range(30):
        xs.append(problem.step(xs[k], us[k], k))
    xs = np.array(xs)
    running, final = problem.quadratize(xs, us)
    derivatives = TrajectoryDerivatives.from_terms(problem.linearize(xs, us), running, final, 2, 1)

    fast = backward_pass(derivatives, us, problem.u_min, problem.u_max, regularisation=0.0)
    gains, feedforward, vx, vxx = reference_backward_pass(
        derivatives.fx,
        derivatives.fu,
        derivatives.lx,
        derivatives.lu,
        derivatives.lxx,
        derivatives.luu,
        derivatives.lux,
    )
    assert fast.success
    np.testing.assert_allclose(fast.gains, gains, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(fast.feedforward, feedforward, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(fast.vx, vx, rtol=1e-10, atol=1e-9)
    np.testing.assert_allclose(fast.vxx, vxx, rtol=1e-10, atol=1e-9)
    assert fast.free.all()


def test_solver_reaches_the_reference_ilqr_optimum_without_bounds() -> None:
    problem = pendulum(horizon=40, u_max=None, target=1.0, final_weights=(100.0, 10.0))
    x0 = np.zeros(2)
    us0 = np.zeros((40, 1))

    result = solve(problem, x0, us0, IlqgSettings(cost_tolerance=1e-12, gradient_tolerance=1e-9))

    def running(x: np.ndarray, u: np.ndarray):
        t = problem.running_cost(x, u, 0)
        return t.value, t.lx, t.lu, t.lxx, t.luu, t.lux

    def final(x: np.ndarray):
        t = problem.final_cost(x)
        return t.value, t.lx, t.lxx

    _, us_ref, cost_ref = reference_ilqr(
        lambda x, u: problem.step(x, u, 0),
        lambda x, u: problem.step_derivatives(x, u, 0),
        running,
        final,
        x0,
        us0,
        iterations=100,
    )
    assert result.converged, result.message
    assert result.cost == pytest.approx(cost_ref, rel=1e-8)
    np.testing.assert_allclose(result.us, us_ref, atol=1e-5)


# -- the torque-limited swing-up ------------------------------------------------


@pytest.fixture(scope="module")
def swing_up() -> tuple[FunctionProblem, IlqgResult]:
    """The swing-up from rest with zero initial controls (solved once per module)."""
    problem = pendulum()
    return problem, solve(
        problem, np.zeros(2), np.zeros((100, 1)), IlqgSettings(max_iterations=150)
    )


def test_torque_limited_pendulum_swing_up(swing_up: tuple[FunctionProblem, IlqgResult]) -> None:
    problem, result = swing_up

    assert result.converged, result.message
    # Within the bounds exactly, and the bounds matter.
    assert np.all(result.us >= -3.0) and np.all(result.us <= 3.0)
    assert np.sum(np.abs(result.us) == 3.0) >= 5
    # It reaches the top, swinging (it cannot be pushed straight up).
    assert abs(result.xs[-1, 0] - np.pi) < 0.1, result.xs[-1]
    assert np.min(result.xs[:, 0]) < -0.1
    # The cost falls at every accepted iteration, and the record is consistent.
    accepted = [d for d in result.diagnostics if d.accepted]
    assert len(accepted) >= 5
    for d in accepted:
        assert d.new_cost < d.cost, d
        assert d.expected_reduction > 0.0
        assert 0.0 < d.step_size <= 1.0
    for before, after in zip(result.diagnostics, result.diagnostics[1:], strict=False):
        assert after.cost == before.new_cost
    assert result.diagnostics[-1].new_cost == result.cost
    # One linearisation per nominal the backward pass saw.
    assert result.linearize_calls == len(accepted) + (0 if result.diagnostics[-1].accepted else 1)
    assert result.iterations == len(result.diagnostics)
    # The policy replays the nominal on the nominal.
    for k in (0, 37, 99):
        np.testing.assert_allclose(
            result.policy.action(result.xs[k], k * problem.dt), result.us[k], atol=1e-12
        )


def test_controls_stay_in_bounds_exactly_under_feedback() -> None:
    problem = pendulum(horizon=40, u_max=0.5, target=1.0)
    result = solve(problem, np.zeros(2), np.full((40, 1), 10.0), IlqgSettings(max_iterations=20))
    assert np.all(np.abs(result.us) <= 0.5)
    # Far from the nominal, the feedback saturates at the bounds, never beyond.
    for x in ([3.0, 5.0], [-3.0, -5.0]):
        assert np.all(np.abs(result.policy.action(np.array(x), 0.5)) <= 0.5)


def test_warm_start_from_a_shifted_policy(swing_up: tuple[FunctionProblem, IlqgResult]) -> None:
    problem, cold = swing_up
    assert cold.converged and cold.linearization is not None
    # The state one knot later, slightly perturbed, as an MPC would measure it.
    x1 = cold.xs[1] + np.array([1e-3, -1e-3])
    shifted = cold.policy.shifted(1)
    settings = IlqgSettings(max_iterations=1, regularisation_initial=cold.regularisation)

    # One iteration, no call to linearize: the shifted Jacobians are reused.
    warm = solve(
        problem, x1, shifted, settings, linearization=cold.linearization.shifted(1), t0=problem.dt
    )
    assert warm.linearize_calls == 0
    assert warm.diagnostics[0].used_supplied_linearization
    assert warm.diagnostics[0].accepted
    assert warm.policy.t0 == pytest.approx(problem.dt)
    assert abs(warm.xs[-1, 0] - np.pi) < 0.1
    # ... and it lands within 0.1 % of the fully converged cost.
    converged = solve(problem, x1, shifted, dataclasses.replace(settings, max_iterations=150))
    assert converged.converged, converged.message
    assert warm.cost == pytest.approx(converged.cost, rel=1e-3)
    # Far better than starting over from zero controls.
    assert warm.diagnostics[0].cost < 0.01 * cold.diagnostics[0].cost


# -- regularisation --------------------------------------------------------------


def concave_problem(u_bound: float) -> FunctionProblem:
    """x+ = x + u with a concave control cost: Quu = -2 + V'xx is indefinite."""

    def running(x: np.ndarray, u: np.ndarray, k: int) -> CostTerms:
        return CostTerms(
            value=0.5 * x @ x - u @ u,
            lx=x.copy(),
            lxx=np.eye(1),
            lu=-2.0 * u,
            luu=-2.0 * np.eye(1),
            lux=np.zeros((1, 1)),
        )

    def final(x: np.ndarray) -> CostTerms:
        return CostTerms(value=0.5 * x @ x, lx=x.copy(), lxx=np.eye(1))

    return FunctionProblem(
        1,
        1,
        10,
        0.1,
        lambda x, u, k: x + u,
        running,
        final,
        step_derivatives=lambda x, u, k: (np.eye(1), np.eye(1)),
        u_min=-u_bound,
        u_max=u_bound,
    )


def test_failed_cholesky_raises_the_regularisation() -> None:
    settings = IlqgSettings(max_iterations=5, regularisation_initial=0.0)
    result = solve(concave_problem(1.0), np.array([0.3]), np.zeros((10, 1)), settings)
    first = result.diagnostics[0]
    assert first.backward_pass_failures >= 1
    assert first.regularisation > 1.0  # Quu + lambda must become positive definite
    assert np.all(np.isfinite(result.us)) and np.all(np.abs(result.us) <= 1.0)


def test_regularisation_cap_is_reported() -> None:
    settings = IlqgSettings(regularisation_initial=0.0, regularisation_max=0.5)
    result = solve(concave_problem(1.0), np.array([0.3]), np.zeros((10, 1)), settings)
    assert result.status is IlqgStatus.REGULARISATION_CAP
    assert not result.converged
    assert "regularisation cap" in result.message
    assert np.all(np.isfinite(result.us))
    assert np.all(np.isfinite(result.policy.action(np.array([0.1]), 0.0)))


# -- NaN handling -----------------------------------------------------------------


def test_nan_dynamics_in_the_initial_rollout_end_the_solve() -> None:
    base = pendulum(horizon=20)

    def step(x: np.ndarray, u: np.ndarray, k: int) -> np.ndarray:
        return np.full(2, np.nan) if k == 5 else base.step(x, u, k)

    problem = FunctionProblem(
        2, 1, 20, base.dt, step, base.running_cost, base.final_cost, u_min=-3.0, u_max=3.0
    )
    result = solve(problem, np.zeros(2), np.full((20, 1), 0.5), IlqgSettings())
    assert result.status is IlqgStatus.NAN_DYNAMICS
    assert "knot 5" in result.message
    assert result.iterations == 0 and not result.converged
    assert np.all(np.isfinite(result.us)) and np.all(np.isfinite(result.xs))
    assert np.all(np.isfinite(result.policy.action(np.array([1.0, 1.0]), 0.3)))


def test_nan_trial_rollouts_are_rejected() -> None:
    base = pendulum(horizon=30, u_max=None, target=1.0)

    def step(x: np.ndarray, u: np.ndarray, k: int) -> np.ndarray:
        # Model valid only for |u| < 2: beyond, it returns NaN.
        return np.full(2, np.nan) if abs(u[0]) > 2.0 else base.step(x, u, k)

    problem = FunctionProblem(
        2,
        1,
        30,
        base.dt,
        step,
        base.running_cost,
        base.final_cost,
        step_derivatives=base.step_derivatives,
    )
    result = solve(problem, np.zeros(2), np.zeros((30, 1)), IlqgSettings(max_iterations=30))
    assert sum(d.nan_trials for d in result.diagnostics) >= 1
    assert np.all(np.isfinite(result.us)) and np.all(np.isfinite(result.xs))
    assert np.isfinite(result.cost) and result.cost < result.diagnostics[0].cost
    assert np.all(np.abs(result.us) <= 2.0)


def test_nan_derivatives_are_reported() -> None:
    base = pendulum(horizon=10)
    problem = FunctionProblem(
        2,
        1,
        10,
        base.dt,
        base.step,
        base.running_cost,
        base.final_cost,
        step_derivatives=lambda x, u, k: (np.full((2, 2), np.nan), np.zeros((2, 1))),
    )
    result = solve(problem, np.zeros(2), np.zeros((10, 1)))
    assert result.status is IlqgStatus.NAN_DERIVATIVES
    assert result.iterations == len(result.diagnostics) == 1
    assert np.all(np.isfinite(result.us))


# -- non-Euclidean state --------------------------------------------------------------


def rotate(x: np.ndarray, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([c * x[0] - s * x[1], s * x[0] + c * x[1]])


def circle_difference(x_from: np.ndarray, x_to: np.ndarray) -> np.ndarray:
    cross = x_from[0] * x_to[1] - x_from[1] * x_to[0]
    dot = x_from[0] * x_to[0] + x_from[1] * x_to[1]
    return np.array([np.arctan2(cross, dot)])


def circle_integrate(x: np.ndarray, dx: np.ndarray) -> np.ndarray:
    return rotate(x, dx[0])


def circle_problem(target_angle: float, with_geometry: bool = True) -> FunctionProblem:
    """A point on the unit circle stored as [cos, sin] (tangent dim 1), u = rate."""
    dt = 0.1
    target = np.array([np.cos(target_angle), np.sin(target_angle)])

    def running(x: np.ndarray, u: np.ndarray, k: int) -> CostTerms:
        return CostTerms.gauss_newton(u, np.zeros((1, 1)), np.eye(1), [0.1])

    def final(x: np.ndarray) -> CostTerms:
        # d(difference(target, x (+) dx)) / d dx = 1 on the circle.
        return CostTerms.gauss_newton(circle_difference(target, x), np.eye(1), None, [100.0])

    geometry = (
        {"difference": circle_difference, "integrate": circle_integrate} if with_geometry else {}
    )
    return FunctionProblem(
        1, 1, 20, dt, lambda x, u, k: rotate(x, dt * u[0]), running, final, **geometry
    )


def test_tangent_space_difference_is_used() -> None:
    start, target = 2.5, -2.8  # the short way crosses the angle +-pi
    problem = circle_problem(target)
    x0 = np.array([np.cos(start), np.sin(start)])
    result = solve(problem, x0, np.zeros((20, 1)), IlqgSettings())
    assert result.converged, result.message
    np.testing.assert_allclose(np.linalg.norm(result.xs, axis=1), 1.0, atol=1e-12)
    final_angle = np.arctan2(result.xs[-1, 1], result.xs[-1, 0])
    assert abs(final_angle - target) < 0.01
    assert np.all(result.us > 0.0)  # counter-clockwise, through pi
    # Finite-difference Jacobians in the tangent space: fx = 1, fu = dt.
    fx, fu = problem.step_derivatives(x0, np.array([0.3]), 0)
    np.testing.assert_allclose(fx, [[1.0]], atol=1e-8)
    np.testing.assert_allclose(fu, [[0.1]], atol=1e-8)
    # The policy measures state deviations with the same difference.
    x_ahead = rotate(result.xs[3], 0.01)
    expected = result.us[3] + result.policy.gains[3] @ [0.01]
    np.testing.assert_allclose(result.policy.action(x_ahead, 0.3), expected, atol=1e-12)


def test_vector_difference_on_a_manifold_state_is_rejected() -> None:
    problem = circle_problem(1.0, with_geometry=False)
    with pytest.raises(SolverError, match="difference returns shape \\(2,\\), expected"):
        solve(problem, np.array([1.0, 0.0]), np.zeros((20, 1)))


# -- derivatives helpers --------------------------------------------------------------


def test_finite_difference_jacobians_match_the_analytic_ones() -> None:
    analytic = pendulum(horizon=5)
    numeric = pendulum(horizon=5, analytic=False)
    rng = np.random.default_rng(3)
    for _ in range(5):
        x, u = rng.normal(size=2), rng.normal(size=1)
        fx_a, fu_a = analytic.step_derivatives(x, u, 0)
        fx_n, fu_n = numeric.step_derivatives(x, u, 0)
        assert np.max(np.abs(fx_a - fx_n)) < 1e-8, f"fx residual {np.max(np.abs(fx_a - fx_n))}"
        assert np.max(np.abs(fu_a - fu_n)) < 1e-8, f"fu residual {np.max(np.abs(fu_a - fu_n))}"


def test_gauss_newton_terms() -> None:
    rng = np.random.default_rng(4)
    r, jx, ju = rng.normal(size=3), rng.normal(size=(3, 4)), rng.normal(size=(3, 2))
    w = np.array([1.0, 2.0, 3.0])
    terms = CostTerms.gauss_newton(r, jx, ju, w)
    assert terms.value == pytest.approx(0.5 * np.sum(w * r * r))
    np.testing.assert_allclose(terms.lx, jx.T @ (w * r))
    np.testing.assert_allclose(terms.lu, ju.T @ (w * r))
    np.testing.assert_allclose(terms.lxx, jx.T @ np.diag(w) @ jx)
    np.testing.assert_allclose(terms.luu, ju.T @ np.diag(w) @ ju)
    np.testing.assert_allclose(terms.lux, ju.T @ np.diag(w) @ jx)
    final = CostTerms.gauss_newton(r, jx, None, np.diag(w))
    assert final.lu is None and final.value == pytest.approx(terms.value)


# -- policy ----------------------------------------------------------------------------


def test_policy_action_knots_and_shift() -> None:
    xs = np.arange(4.0).reshape(4, 1)  # N = 3 knots, nx = 1
    us = np.array([[1.0], [2.0], [3.0]])
    gains = np.array([[[10.0]], [[20.0]], [[30.0]]])
    policy = IlqgPolicy(
        xs=xs,
        us=us,
        gains=gains,
        feedforward=np.ones((3, 1)),
        t0=1.0,
        dt=0.1,
        u_min=np.array([-50.0]),
        u_max=np.array([50.0]),
    )
    np.testing.assert_allclose(policy.times, [1.0, 1.1, 1.2, 1.3])
    assert [policy.knot_index(t) for t in (0.0, 1.0, 1.0999, 1.1, 1.2, 1.25, 9.0)] == [
        0,
        0,
        0,
        1,
        2,
        2,
        2,
    ]
    # Halfway through knot 1 the reference is halfway between xs[1] and xs[2].
    np.testing.assert_allclose(policy.reference_state(1.15), [1.5])
    np.testing.assert_allclose(policy.action([1.5], 1.15), [2.0])
    np.testing.assert_allclose(policy.action([2.0], 1.15), [2.0 + 20.0 * 0.5])
    np.testing.assert_allclose(policy.action([10.0], 1.0), [50.0])  # clamped
    # A broken measurement gets the nominal, without feedback.
    np.testing.assert_array_equal(policy.action([np.nan], 1.15), [2.0])
    shifted = policy.shifted(1)
    np.testing.assert_allclose(shifted.us[:, 0], [2.0, 3.0, 3.0])
    np.testing.assert_allclose(shifted.gains[:, 0, 0], [20.0, 30.0, 30.0])
    np.testing.assert_allclose(shifted.xs[:, 0], [1.0, 2.0, 3.0, 3.0])
    np.testing.assert_allclose(shifted.feedforward[:, 0], [1.0, 1.0, 0.0])
    assert shifted.t0 == pytest.approx(1.1)
    with pytest.raises(SolverError, match="cannot shift"):
        policy.shifted(3)
    for bad in (-1, 1.0, True):
        with pytest.raises(ConfigError, match="n_knots must be an integer >= 0"):
            policy.shifted(bad)


def test_policy_interpolation_lands_on_the_knots_on_a_manifold() -> None:
    # States on the unit circle: the reference moves along the arc, not the chord.
    angles = np.array([0.0, 1.0, 2.5])
    xs = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    space = FunctionStateSpace(circle_difference, circle_integrate)
    policy = IlqgPolicy(
        xs=xs, us=np.array([[1.0], [2.0]]), gains=np.array([[[4.0]], [[5.0]]]),
        feedforward=np.zeros((2, 1)), t0=0.0, dt=0.1, u_min=np.array([-9.0]),
        u_max=np.array([9.0]), state_space=space,
    )  # fmt: skip
    for t, expected in ((0.0, xs[0]), (0.1, xs[1]), (0.2, xs[2]), (0.2 - 1e-12, xs[2])):
        np.testing.assert_allclose(policy.reference_state(t), expected, atol=1e-9)
    halfway = policy.reference_state(0.15)
    np.testing.assert_allclose(halfway, [np.cos(1.75), np.sin(1.75)], atol=1e-12)
    # The feedback is on the tangent difference from that reference.
    x = np.array([np.cos(1.85), np.sin(1.85)])
    np.testing.assert_allclose(policy.action(x, 0.15), [2.0 + 5.0 * 0.1], atol=1e-12)


def test_policy_pickles_with_its_state_space() -> None:
    problem = circle_problem(1.0)
    result = solve(problem, np.array([1.0, 0.0]), np.zeros((20, 1)), IlqgSettings())
    policy = result.policy
    assert isinstance(policy.state_space, FunctionStateSpace)
    copy = pickle.loads(pickle.dumps(policy))
    x = np.array([np.cos(0.3), np.sin(0.3)])
    np.testing.assert_array_equal(copy.action(x, 0.055), policy.action(x, 0.055))
    # A plain-vector problem gives a plain VectorSpace.
    vector = solve(pendulum(horizon=10), np.zeros(2), np.zeros((10, 1)), IlqgSettings())
    assert isinstance(vector.policy.state_space, VectorSpace)
    assert len(pickle.dumps(vector.policy)) < 10_000


# -- settings and input validation --------------------------------------------------------


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"max_iterations": 0}, "IlqgSettings.max_iterations must be an integer >= 1"),
        ({"max_iterations": 2.5}, "IlqgSettings.max_iterations"),
        ({"regularisation_min": -1.0}, "IlqgSettings.regularisation_min"),
        ({"regularisation_max": 1e-7}, "IlqgSettings.regularisation_max .* must exceed"),
        ({"regularisation_initial": -1.0}, "IlqgSettings.regularisation_initial"),
        ({"regularisation_growth": 1.0}, "IlqgSettings.regularisation_growth"),
        ({"regularisation_type": "both"}, "regularisation_type 'both'.*Valid values"),
        ({"line_search_alphas": []}, "IlqgSettings.line_search_alphas must not be empty"),
        ({"line_search_alphas": [0.5, 1.0]}, "line_search_alphas must be strictly decreasing"),
        ({"line_search_alphas": [2.0]}, "line_search_alphas must all lie in"),
        ({"acceptance_ratio": 1.0}, "IlqgSettings.acceptance_ratio"),
        ({"cost_tolerance": float("nan")}, "IlqgSettings.cost_tolerance"),
        ({"gradient_tolerance": -1e-3}, "IlqgSettings.gradient_tolerance"),
        ({"box_qp": BoxQpSettings(armijo=0.0)}, "BoxQpSettings.armijo"),
        ({"box_qp": BoxQpSettings(step_decrease=1.0)}, "BoxQpSettings.step_decrease"),
    ],
)
def test_bad_settings_raise_config_error_naming_the_field(changes: dict, match: str) -> None:
    settings = dataclasses.replace(IlqgSettings(), **changes)
    with pytest.raises(ConfigError, match=match):
        settings.validate()
    with pytest.raises(ConfigError, match=match):
        solve(pendulum(horizon=5), np.zeros(2), np.zeros((5, 1)), settings)


def test_default_settings_are_valid_and_load_from_yaml() -> None:
    from pydrake.common.yaml import yaml_load_typed

    IlqgSettings().validate()
    loaded = yaml_load_typed(
        schema=IlqgSettings,
        data="max_iterations: 3\nregularisation_type: state\nbox_qp: {armijo: 0.2}\n",
    )
    loaded.validate()
    assert loaded.max_iterations == 3 and loaded.box_qp.armijo == 0.2
    assert len(loaded.line_search_alphas) == 11


def test_inconsistent_inputs_raise_solver_error() -> None:
    problem = pendulum(horizon=5)
    with pytest.raises(SolverError, match="us_init has shape \\(4, 1\\), expected \\(5, 1\\)"):
        solve(problem, np.zeros(2), np.zeros((4, 1)))
    with pytest.raises(SolverError, match="x0 contains NaN"):
        solve(problem, [np.nan, 0.0], np.zeros((5, 1)))
    with pytest.raises(SolverError, match="us_init contains NaN"):
        solve(problem, np.zeros(2), np.full((5, 1), np.nan))


def test_problem_bounds_are_checked() -> None:
    base = pendulum(horizon=5)
    with pytest.raises(ConfigError, match="u_min exceeds u_max at control indices \\[0\\]"):
        FunctionProblem(
            2, 1, 5, 0.1, base.step, base.running_cost, base.final_cost, u_min=1.0, u_max=0.0
        )
    with pytest.raises(ConfigError, match="u_max has shape \\(2,\\), expected \\(1,\\)"):
        FunctionProblem(
            2, 1, 5, 0.1, base.step, base.running_cost, base.final_cost, u_max=[1.0, 2.0]
        )
    with pytest.raises(ConfigError, match="problem horizon must be an integer >= 1"):
        FunctionProblem(2, 1, 0, 0.1, base.step, base.running_cost, base.final_cost)
    with pytest.raises(ConfigError, match="problem dt must be a finite number > 0 s"):
        FunctionProblem(2, 1, 5, 0.0, base.step, base.running_cost, base.final_cost)


def test_same_input_same_history() -> None:
    problem = pendulum(horizon=40, target=2.0)
    runs = [solve(problem, np.zeros(2), np.zeros((40, 1))) for _ in range(2)]
    costs = [
        [(d.cost, d.new_cost, d.step_size, d.regularisation) for d in r.diagnostics] for r in runs
    ]
    assert costs[0] == costs[1]
    np.testing.assert_array_equal(runs[0].us, runs[1].us)
