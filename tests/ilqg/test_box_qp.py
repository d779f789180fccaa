"""Tests of the projected-Newton box QP against brute-force enumeration.

Every test runs both implementations (``BoxQpSettings.kernels``): the numpy
reference and the compiled one.
"""

from __future__ import annotations

import numpy as np
import pytest

from rwalk_drake.common.errors import SolverError
from rwalk_drake.ilqg import BoxQpSettings, BoxQpStatus, solve_box_qp
from tests.support.ilqg_reference import brute_force_box_qp


@pytest.fixture(params=["numpy", "numba"])
def kernels(request: pytest.FixtureRequest) -> str:
    return request.param


def random_problem(
    rng: np.random.Generator, n: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    a = rng.normal(size=(n, n))
    h = a @ a.T + 0.1 * np.eye(n)
    g = rng.normal(scale=3.0, size=n)
    lower = -rng.uniform(0.0, 1.5, size=n)
    upper = rng.uniform(0.0, 1.5, size=n)
    lower[rng.uniform(size=n) < 0.2] = -np.inf
    upper[rng.uniform(size=n) < 0.2] = np.inf
    return h, g, lower, upper


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5])
def test_matches_brute_force_enumeration(n: int, kernels: str) -> None:
    rng = np.random.default_rng(1234 + n)
    for trial in range(40):
        h, g, lower, upper = random_problem(rng, n)
        expected, expected_value = brute_force_box_qp(h, g, lower, upper)
        result = solve_box_qp(h, g, lower, upper, settings=BoxQpSettings(kernels=kernels))
        assert result.succeeded, (trial, result.status)
        error = np.max(np.abs(result.x - expected))
        assert error < 1e-6, f"trial {trial}: |x - x_ref| = {error:.3g}, status {result.status}"
        value = 0.5 * result.x @ h @ result.x + g @ result.x
        assert value == pytest.approx(expected_value, abs=1e-9)
        # Feasible exactly, not up to a tolerance.
        assert np.all(result.x >= lower) and np.all(result.x <= upper)
        # The factor describes the free block at the returned x.
        free = result.free
        if free.any():
            factor = result.cholesky_free
            np.testing.assert_allclose(factor @ factor.T, h[np.ix_(free, free)], atol=1e-10)
            assert np.allclose(factor, np.tril(factor))
        # Strictly interior variables are free; a clamped one sits on a bound.
        interior = (result.x > lower + 1e-9) & (result.x < upper - 1e-9)
        assert np.all(free[interior])
        assert np.all((result.x[~free] == lower[~free]) | (result.x[~free] == upper[~free]))


def test_warm_start_gives_the_same_solution_in_fewer_iterations(kernels: str) -> None:
    rng = np.random.default_rng(7)
    h, g, lower, upper = random_problem(rng, 5)
    cold = solve_box_qp(h, g, lower, upper, settings=BoxQpSettings(kernels=kernels))
    warm = solve_box_qp(h, g, lower, upper, x0=cold.x, settings=BoxQpSettings(kernels=kernels))
    np.testing.assert_allclose(warm.x, cold.x, atol=1e-9)
    assert warm.iterations <= cold.iterations
    np.testing.assert_array_equal(warm.free, cold.free)


def test_warm_start_outside_the_box_is_clipped(kernels: str) -> None:
    h = np.eye(2)
    result = solve_box_qp(
        h,
        np.array([0.0, 0.0]),
        [-1.0, -1.0],
        [1.0, 1.0],
        x0=[5.0, np.nan],
        settings=BoxQpSettings(kernels=kernels),
    )
    np.testing.assert_allclose(result.x, [0.0, 0.0], atol=1e-12)


def test_no_bounds_returns_the_newton_point(kernels: str) -> None:
    rng = np.random.default_rng(3)
    h, g, _, _ = random_problem(rng, 4)
    result = solve_box_qp(
        h, g, np.full(4, -np.inf), np.full(4, np.inf), settings=BoxQpSettings(kernels=kernels)
    )
    assert result.status is BoxQpStatus.NO_BOUNDS
    np.testing.assert_allclose(result.x, -np.linalg.solve(h, g), atol=1e-10)
    assert result.free.all()


def test_all_clamped_needs_no_factor(kernels: str) -> None:
    # The unconstrained minimiser lies beyond the upper bounds in both variables.
    h = np.array([[2.0, 0.5], [0.5, 1.0]])
    g = np.array([-10.0, -10.0])
    result = solve_box_qp(h, g, [-1.0, -1.0], [1.0, 1.0], settings=BoxQpSettings(kernels=kernels))
    assert result.status is BoxQpStatus.ALL_CLAMPED
    np.testing.assert_array_equal(result.x, [1.0, 1.0])
    assert not result.free.any()
    assert result.cholesky_free.shape == (0, 0)


def test_indefinite_free_block_is_reported(kernels: str) -> None:
    h = np.array([[1.0, 0.0], [0.0, -1.0]])
    result = solve_box_qp(
        h,
        np.array([0.1, 0.0]),
        [-1.0, -1.0],
        [1.0, 1.0],
        x0=[0.0, 0.0],
        settings=BoxQpSettings(kernels=kernels),
    )
    assert result.status is BoxQpStatus.HESSIAN_NOT_POSITIVE_DEFINITE
    assert not result.succeeded


def test_indefinite_hessian_is_fine_when_its_direction_is_clamped(kernels: str) -> None:
    # Negative curvature only in x[1], which the gradient pushes onto its bound.
    h = np.array([[1.0, 0.0], [0.0, -1.0]])
    result = solve_box_qp(
        h,
        np.array([0.5, -1.0]),
        [-1.0, -1.0],
        [1.0, 1.0],
        x0=[0.0, 1.0],
        settings=BoxQpSettings(kernels=kernels),
    )
    assert result.succeeded
    np.testing.assert_allclose(result.x, [-0.5, 1.0], atol=1e-9)
    np.testing.assert_array_equal(result.free, [True, False])


def test_non_finite_data_is_reported(kernels: str) -> None:
    result = solve_box_qp(
        np.array([[np.nan]]),
        np.array([1.0]),
        [-1.0],
        [1.0],
        settings=BoxQpSettings(kernels=kernels),
    )
    assert result.status is BoxQpStatus.NON_FINITE_DATA
    assert not result.succeeded


def test_inconsistent_input_raises(kernels: str) -> None:
    with pytest.raises(SolverError, match="lower bound exceeds upper bound at indices \\[1\\]"):
        solve_box_qp(
            np.eye(2), np.zeros(2), [0.0, 1.0], [1.0, 0.0], settings=BoxQpSettings(kernels=kernels)
        )
    with pytest.raises(SolverError, match="Hessian has shape"):
        solve_box_qp(
            np.eye(3), np.zeros(2), [0.0, 0.0], [1.0, 1.0], settings=BoxQpSettings(kernels=kernels)
        )
    with pytest.raises(SolverError, match="warm start has shape"):
        solve_box_qp(
            np.eye(2),
            np.zeros(2),
            [0.0, 0.0],
            [1.0, 1.0],
            x0=[0.0],
            settings=BoxQpSettings(kernels=kernels),
        )


def test_iteration_limit_still_returns_a_consistent_free_set(kernels: str) -> None:
    rng = np.random.default_rng(11)
    h, g, lower, upper = random_problem(rng, 5)
    result = solve_box_qp(
        h, g, lower, upper, settings=BoxQpSettings(max_iterations=1, kernels=kernels)
    )
    assert result.succeeded
    grad = g + h @ result.x
    clamped = ((result.x == lower) & (grad > 0)) | ((result.x == upper) & (grad < 0))
    np.testing.assert_array_equal(result.free, ~clamped)
    if result.free.any():
        factor = result.cholesky_free
        np.testing.assert_allclose(factor @ factor.T, h[np.ix_(result.free, result.free)])
