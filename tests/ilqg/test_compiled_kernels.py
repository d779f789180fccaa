"""The compiled kernels against the numpy reference (``BoxQpSettings.kernels``).

Both implementations run the same operations through the same BLAS and
LAPACK routines, so their results are asserted equal within 1e-9 (relative to
the size of the entries, absolute near zero) and their discrete outcomes
(status, failed knot, free sets, iteration and factorisation counts) exactly.
The problems: random ones of several sizes (free, loose and tight bounds,
singular and regularised, the failure paths) and backward passes recorded from
the whole-body controller on the humanoid.
"""

from __future__ import annotations

import dataclasses
import subprocess
import sys

import numpy as np
import pytest

from rwalk_drake.common.errors import ConfigError, SolverError
from rwalk_drake.ilqg import (
    BackwardPassResult,
    BoxQpResult,
    BoxQpSettings,
    BoxQpStatus,
    TrajectoryDerivatives,
    backward_pass,
    solve_box_qp,
)
from tests.support.recorded_backward_passes import (
    RecordedBackwardPass,
    record_standing_passes,
    record_walking_passes,
)

TOLERANCE = 1e-9
NUMPY = BoxQpSettings(kernels="numpy")
NUMBA = BoxQpSettings(kernels="numba")


def assert_close(actual: np.ndarray, expected: np.ndarray, what: str) -> None:
    actual, expected = np.asarray(actual), np.asarray(expected)
    assert actual.shape == expected.shape, what
    scale = max(1.0, float(np.max(np.abs(expected), initial=0.0)))
    error = float(np.max(np.abs(actual - expected), initial=0.0))
    assert error <= TOLERANCE * scale, (
        f"{what}: max |numba - numpy| = {error:.3g} (scale {scale:.3g})"
    )


def assert_same_qp(compiled: BoxQpResult, reference: BoxQpResult) -> None:
    assert compiled.status is reference.status
    assert (compiled.iterations, compiled.factorizations) == (
        reference.iterations,
        reference.factorizations,
    )
    np.testing.assert_array_equal(compiled.free, reference.free)
    assert_close(compiled.x, reference.x, "x")
    assert_close(compiled.cholesky_free, reference.cholesky_free, "cholesky_free")


def assert_same_pass(compiled: BackwardPassResult, reference: BackwardPassResult) -> None:
    assert (compiled.success, compiled.failed_knot) == (reference.success, reference.failed_knot)
    assert compiled.box_qp_iterations == reference.box_qp_iterations
    np.testing.assert_array_equal(compiled.free, reference.free)
    for name in ("gains", "feedforward", "vx", "vxx", "expected_terms"):
        assert_close(getattr(compiled, name), getattr(reference, name), name)


# -- box QP -------------------------------------------------------------------


def random_qp(
    rng: np.random.Generator, n: int, bounds: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    a = rng.normal(size=(n, n))
    h = a @ a.T + 0.1 * np.eye(n)
    g = rng.normal(scale=3.0, size=n)
    if bounds == "none":
        return h, g, np.full(n, -np.inf), np.full(n, np.inf)
    width = {"tight": 0.2, "loose": 1.5}[bounds]
    lower = -rng.uniform(0.0, width, size=n)
    upper = rng.uniform(0.0, width, size=n)
    lower[rng.uniform(size=n) < 0.2] = -np.inf
    upper[rng.uniform(size=n) < 0.2] = np.inf
    return h, g, lower, upper


@pytest.mark.parametrize("bounds", ["none", "loose", "tight"])
@pytest.mark.parametrize("n", [1, 2, 3, 5, 8, 21])
def test_box_qp_equals_the_reference_on_random_problems(n: int, bounds: str) -> None:
    rng = np.random.default_rng(100 * n + len(bounds))
    statuses = set()
    for trial in range(25):
        h, g, lower, upper = random_qp(rng, n, bounds)
        x0 = None if trial % 2 else rng.normal(size=n)
        reference = solve_box_qp(h, g, lower, upper, x0, NUMPY)
        compiled = solve_box_qp(h, g, lower, upper, x0, NUMBA)
        assert_same_qp(compiled, reference)
        statuses.add(reference.status)
    if bounds == "none":
        assert statuses == {BoxQpStatus.NO_BOUNDS}
    else:
        assert statuses - {BoxQpStatus.NO_BOUNDS}  # the projected-Newton iterations ran


def test_box_qp_equals_the_reference_at_the_iteration_limit_and_when_all_clamped() -> None:
    rng = np.random.default_rng(5)
    h, g, lower, upper = random_qp(rng, 8, "tight")
    for settings in (dataclasses.replace(NUMPY, max_iterations=1), NUMPY):
        compiled = solve_box_qp(
            h, g, lower, upper, None, dataclasses.replace(settings, kernels="numba")
        )
        assert_same_qp(compiled, solve_box_qp(h, g, lower, upper, None, settings))
    h = np.array([[2.0, 0.5], [0.5, 1.0]])
    g = np.array([-10.0, -10.0])
    compiled = solve_box_qp(h, g, [-1.0, -1.0], [1.0, 1.0], None, NUMBA)
    assert compiled.status is BoxQpStatus.ALL_CLAMPED
    assert_same_qp(compiled, solve_box_qp(h, g, [-1.0, -1.0], [1.0, 1.0], None, NUMPY))


@pytest.mark.parametrize(
    "h, g, lower, upper, x0, status",
    [
        # An indefinite free block, with and without bounds.
        ([[1.0, 0.0], [0.0, -1.0]], [0.1, 0.0], [-1.0, -1.0], [1.0, 1.0], None, "not_pd"),
        ([[1.0, 2.0], [2.0, 1.0]], [0.1, 0.0], [-np.inf] * 2, [np.inf] * 2, None, "not_pd"),
        # Singular.
        ([[1.0, 1.0], [1.0, 1.0]], [1.0, 0.0], [-1.0, -1.0], [1.0, 1.0], None, "not_pd"),
        # Negative curvature only along a clamped direction: a solution.
        ([[1.0, 0.0], [0.0, -1.0]], [0.5, -1.0], [-1.0, -1.0], [1.0, 1.0], [0.0, 1.0], "ok"),
        ([[np.nan, 0.0], [0.0, 1.0]], [0.0, 0.0], [-1.0, -1.0], [1.0, 1.0], None, "non_finite"),
        ([[1.0, 0.0], [0.0, 1.0]], [np.inf, 0.0], [-1.0, -1.0], [1.0, 1.0], None, "non_finite"),
    ],
)
def test_box_qp_failures_equal_the_reference(h, g, lower, upper, x0, status) -> None:
    h, g = np.array(h), np.array(g)
    reference = solve_box_qp(h, g, lower, upper, x0, NUMPY)
    compiled = solve_box_qp(h, g, lower, upper, x0, NUMBA)
    expected = {
        "not_pd": BoxQpStatus.HESSIAN_NOT_POSITIVE_DEFINITE,
        "non_finite": BoxQpStatus.NON_FINITE_DATA,
    }.get(status)
    assert reference.succeeded is (expected is None)
    if expected is not None:
        assert reference.status is expected
    assert_same_qp(compiled, reference)


def test_box_qp_of_no_variable_equals_the_reference() -> None:
    empty = np.zeros(0)
    compiled = solve_box_qp(np.zeros((0, 0)), empty, empty, empty, None, NUMBA)
    assert_same_qp(compiled, solve_box_qp(np.zeros((0, 0)), empty, empty, empty, None, NUMPY))


@pytest.mark.parametrize("settings", [NUMPY, NUMBA], ids=["numpy", "numba"])
def test_box_qp_bad_input_raises_the_same_error(settings: BoxQpSettings) -> None:
    with pytest.raises(SolverError, match="lower bound exceeds upper bound at indices \\[1\\]"):
        solve_box_qp(np.eye(2), np.zeros(2), [0.0, 1.0], [1.0, 0.0], settings=settings)
    with pytest.raises(SolverError, match="bounds contain NaN"):
        solve_box_qp(np.eye(2), np.zeros(2), [0.0, np.nan], [1.0, 1.0], settings=settings)


# -- backward pass ------------------------------------------------------------


def random_derivatives(
    rng: np.random.Generator, n: int, nx: int, nu: int, control_cost: float = 0.01
) -> TrajectoryDerivatives:
    a = rng.normal(size=(n + 1, nx, nx))
    b = rng.normal(size=(n, nu, nu))
    return TrajectoryDerivatives(
        fx=np.eye(nx) + 0.1 * rng.normal(size=(n, nx, nx)),
        fu=0.1 * rng.normal(size=(n, nx, nu)),
        lx=rng.normal(size=(n + 1, nx)),
        lxx=0.1 * a @ a.transpose(0, 2, 1),
        lu=rng.normal(size=(n, nu)),
        luu=0.1 * b @ b.transpose(0, 2, 1) + control_cost * np.eye(nu),
        lux=0.05 * rng.normal(size=(n, nu, nx)),
    )


@pytest.mark.parametrize("regularisation_type", ["control", "state"])
@pytest.mark.parametrize("bound", [np.inf, 1.0, 0.1])
@pytest.mark.parametrize("n, nx, nu", [(20, 54, 21), (6, 8, 3), (3, 4, 1)])
def test_backward_pass_equals_the_reference_on_random_problems(
    n: int, nx: int, nu: int, bound: float, regularisation_type: str
) -> None:
    rng = np.random.default_rng(n * nx * nu + int(10 * min(bound, 9.0)))
    clamped = 0
    for regularisation, warm in ((0.0, False), (1e-3, True), (1.0, True)):
        d = random_derivatives(rng, n, nx, nu)
        us = 0.3 * rng.normal(size=(n, nu))
        warm_start = rng.normal(size=(n, nu)) if warm else None
        arguments = (d, us, -np.full(nu, bound), np.full(nu, bound), regularisation)
        reference = backward_pass(*arguments, regularisation_type, NUMPY, warm_start)
        compiled = backward_pass(*arguments, regularisation_type, NUMBA, warm_start)
        assert reference.success
        assert_same_pass(compiled, reference)
        clamped += int((~reference.free).sum())
    if bound == np.inf:
        assert clamped == 0
    if bound == 0.1:
        assert clamped > 0  # the tight bounds hold some controls


def test_backward_pass_failure_equals_the_reference() -> None:
    # Negative-definite control costs: Quu is not positive definite without
    # enough regularisation, and the pass stops at the last knot.
    rng = np.random.default_rng(3)
    d = random_derivatives(rng, 5, 6, 3, control_cost=-5.0)
    us = np.zeros((5, 3))
    for bound in (np.inf, 1.0):
        for regularisation, success in ((0.0, False), (1e3, True)):
            arguments = (d, us, -np.full(3, bound), np.full(3, bound), regularisation)
            reference = backward_pass(*arguments, "control", NUMPY)
            assert reference.success is success
            assert reference.failed_knot == (None if success else 4)
            assert_same_pass(backward_pass(*arguments, "control", NUMBA), reference)
    # A non-finite Quu at knot 2 of a well-posed problem.
    d = random_derivatives(rng, 5, 6, 3)
    luu = d.luu.copy()
    luu[2, 0, 0] = np.nan
    d = dataclasses.replace(d, luu=luu)
    arguments = (d, us, -np.ones(3), np.ones(3), 1e3)
    reference = backward_pass(*arguments, "state", NUMPY)
    assert (reference.success, reference.failed_knot) == (False, 2)
    assert_same_pass(backward_pass(*arguments, "state", NUMBA), reference)


@pytest.mark.parametrize("settings", [NUMPY, NUMBA], ids=["numpy", "numba"])
def test_backward_pass_bad_bounds_raise_the_same_error(settings: BoxQpSettings) -> None:
    d = random_derivatives(np.random.default_rng(0), 2, 3, 2)
    with pytest.raises(SolverError, match="control bounds are NaN or cross"):
        backward_pass(d, np.zeros((2, 2)), np.ones(2), np.zeros(2), 0.0, "control", settings)
    with pytest.raises(SolverError, match="control bounds have shapes"):
        backward_pass(d, np.zeros((2, 2)), np.zeros(3), np.ones(3), 0.0, "control", settings)


# -- recorded from the controller ---------------------------------------------


def assert_recorded_passes_equal(passes: list[RecordedBackwardPass]) -> None:
    for i, recorded in enumerate(passes):
        reference = recorded.run("numpy")
        compiled = recorded.run("numba")
        try:
            assert_same_pass(compiled, reference)
        except AssertionError as error:
            raise AssertionError(f"recorded pass {i}: {error}") from None


@pytest.fixture(scope="module")
def standing_passes() -> list[RecordedBackwardPass]:
    return record_standing_passes(updates=2)


def test_recorded_standing_passes_equal_the_reference(standing_passes) -> None:
    # The start-up solve (several iterations) and two periodic updates.
    assert len(standing_passes) >= 4
    d = standing_passes[0].derivatives
    assert (d.horizon, d.lx.shape[1], d.lu.shape[1]) == (20, 54, 21)
    # The controller runs the compiled kernels by default.
    assert {p.box_qp_settings.kernels for p in standing_passes} == {"numba"}
    assert_recorded_passes_equal(standing_passes)


@pytest.mark.slow
def test_recorded_walking_passes_equal_the_reference() -> None:
    passes = record_walking_passes(duration=1.0)
    assert len(passes) >= 100
    assert_recorded_passes_equal(passes)


# -- settings and start-up ----------------------------------------------------


def test_unknown_kernels_are_rejected_with_the_valid_choices() -> None:
    with pytest.raises(ConfigError, match=r"kernels 'cuda' is not valid.*\['numba', 'numpy'\]"):
        BoxQpSettings(kernels="cuda").validate()
    assert BoxQpSettings().kernels == "numba"
    unknown = BoxQpSettings(kernels="cuda")  # not validated: the entry points check it
    with pytest.raises(ConfigError, match="kernels 'cuda' is not valid"):
        solve_box_qp(np.eye(2), np.zeros(2), -np.ones(2), np.ones(2), settings=unknown)
    d = random_derivatives(np.random.default_rng(0), 2, 3, 2)
    with pytest.raises(ConfigError, match="kernels 'cuda' is not valid"):
        backward_pass(d, np.zeros((2, 2)), -np.ones(2), np.ones(2), 0.0, "control", unknown)


def test_importing_the_package_does_not_import_numba() -> None:
    code = (
        "import sys, rwalk_drake, rwalk_drake.ilqg, rwalk_drake.control.ilqg_controller; "
        "print('numba' in sys.modules, 'rwalk_drake.ilqg.compiled_kernels' in sys.modules)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout
    assert out.split() == ["False", "False"]


def test_a_new_process_loads_the_compiled_kernels_from_the_cache() -> None:
    solve_box_qp(np.eye(2), np.ones(2), -np.ones(2), np.ones(2), settings=NUMBA)  # fills it
    code = (
        "import numpy as np; from rwalk_drake.ilqg import BoxQpSettings, solve_box_qp; "
        "from rwalk_drake.ilqg.compiled_kernels import _box_qp; "
        "solve_box_qp(np.eye(2), np.ones(2), -np.ones(2), np.ones(2), "
        "settings=BoxQpSettings(kernels='numba')); "
        "print(sum(_box_qp.stats.cache_hits.values()), sum(_box_qp.stats.cache_misses.values()))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout
    hits, misses = (int(v) for v in out.split())
    assert (hits, misses) == (1, 0)
