"""The backward pass and its box QP compiled with numba (``@njit(cache=True)``).

These are the algorithms of :mod:`rwalk_drake.ilqg.backward_pass` and
:mod:`rwalk_drake.ilqg.box_qp`, which stay the reference: the same operations
in the same order. The Cholesky factorisations and solves call the LAPACK
routines that ``scipy.linalg.lapack`` wraps (``dpotrf``, ``dpotrs`` of
``scipy.linalg.cython_lapack``); the matrix products go through scipy's BLAS
(numpy's are its own OpenBLAS), and the sub-blocks are laid out as numpy's
fancy indexing lays them out (column-major), so that both call the same BLAS
routine on the same memory. Measured here, the results are equal bit for bit;
the tests assert 1e-9 on random and on recorded walking problems.

Both kernels are in this one module on purpose: numba's cache of a function
is invalidated when *its own* source file changes, not when a function it
calls changes in another file. With the box QP in another module an edit there
would leave a stale backward pass in the cache.

Compilation is lazy: nothing here is imported by ``import rwalk_drake``; the
backward pass and :func:`~rwalk_drake.ilqg.box_qp.solve_box_qp` import this
module on their first call with ``kernels="numba"``, and numba compiles each
kernel on its first call. Measured (CPU time, user + sys, of a script that
runs one backward pass, loaded machine): about 25 s with an empty cache,
0.8 s with a filled one against 0.4 s for the numpy kernels; so a process
pays about 0.4 s for numba's import and the cache's load.

The compile cache: numba's ``cache=True`` writes the compiled code to
``__pycache__`` beside this file when that folder is writable (an editable
install, a virtual environment owned by the user), so every process of one
install (tuning workers, a test run's processes) shares one cache. For a
read-only ``site-packages`` numba itself falls back to a per-user folder
(``$XDG_CACHE_HOME/numba`` or ``~/.cache/numba``, keyed by the path of this
file), shared by that user's processes. A ``NUMBA_CACHE_DIR`` set in the
environment overrides both (for CI, point it at a folder the CI keeps between
runs). Nothing here sets it. The entries are keyed by the source file's time
stamp and by the CPU, so a changed file or another machine recompiles instead
of loading stale code.
"""

from __future__ import annotations

import llvmlite.binding as _llvm
import numpy as np
from numba import njit, types
from numba.extending import get_cython_function_address
from numpy.typing import NDArray

from rwalk_drake.ilqg.backward_pass import BackwardPassResult, TrajectoryDerivatives
from rwalk_drake.ilqg.box_qp import BoxQpResult, BoxQpStatus
from rwalk_drake.ilqg.settings import BoxQpSettings, RegularisationType

__all__ = ["compiled_backward_pass", "compiled_box_qp"]

FloatArray = NDArray[np.float64]

# LAPACK by symbol name (not by a ctypes pointer, which numba cannot cache):
# the names are bound to scipy's routines in every process that imports this.
for _name in ("dpotrf", "dpotrs"):
    _llvm.add_symbol(
        f"rwalk_drake_{_name}",
        get_cython_function_address("scipy.linalg.cython_lapack", _name),
    )
_PTR = types.voidptr
_dpotrf = types.ExternalFunction("rwalk_drake_dpotrf", types.void(*([_PTR] * 5)))
_dpotrs = types.ExternalFunction("rwalk_drake_dpotrs", types.void(*([_PTR] * 8)))
_LOWER = ord("L")

# BoxQpStatus codes (numba freezes these globals into the compiled code).
_NON_FINITE_DATA = BoxQpStatus.NON_FINITE_DATA.value
_NOT_POSITIVE_DEFINITE = BoxQpStatus.HESSIAN_NOT_POSITIVE_DEFINITE.value
_NO_DESCENT = BoxQpStatus.NO_DESCENT.value
_MAX_ITERATIONS = BoxQpStatus.MAX_ITERATIONS.value
_MAX_LINE_SEARCH = BoxQpStatus.MAX_LINE_SEARCH.value
_NO_BOUNDS = BoxQpStatus.NO_BOUNDS.value
_SMALL_IMPROVEMENT = BoxQpStatus.SMALL_IMPROVEMENT.value
_SMALL_GRADIENT = BoxQpStatus.SMALL_GRADIENT.value
_ALL_CLAMPED = BoxQpStatus.ALL_CLAMPED.value


# ---------------------------------------------------------------- linear algebra


@njit(cache=True)
def _factor(block: FloatArray) -> tuple[FloatArray, bool]:
    """Lower Cholesky factor of a column-major copy of ``block`` (upper part zeroed).

    As ``scipy.linalg.lapack.dpotrf(block, lower=1, clean=1)``; the flag is
    False when ``block`` is not positive definite.
    """
    n = block.shape[0]
    factor = np.empty((n, n)).T  # column-major
    factor[:, :] = block
    uplo = np.array([_LOWER], dtype=np.uint8)
    size = np.array([n], dtype=np.int32)
    info = np.zeros(1, dtype=np.int32)
    _dpotrf(uplo.ctypes, size.ctypes, factor.ctypes, size.ctypes, info.ctypes)
    for j in range(n):
        for i in range(j):
            factor[i, j] = 0.0
    return factor, info[0] == 0


@njit(cache=True)
def _solve_columns(factor: FloatArray, rhs: FloatArray, columns: int) -> FloatArray:
    """``(L L')^-1 rhs`` (``dpotrs``) for ``rhs`` (n, columns), column-major, in place."""
    n = factor.shape[0]
    uplo = np.array([_LOWER], dtype=np.uint8)
    size = np.array([n], dtype=np.int32)
    count = np.array([columns], dtype=np.int32)
    info = np.zeros(1, dtype=np.int32)
    _dpotrs(
        uplo.ctypes,
        size.ctypes,
        count.ctypes,
        factor.ctypes,
        size.ctypes,
        rhs.ctypes,
        size.ctypes,
        info.ctypes,
    )
    return rhs


@njit(cache=True)
def _cho_solve_vector(factor: FloatArray, rhs: FloatArray) -> FloatArray:
    """``(L L')^-1 rhs`` for a vector ``rhs``."""
    return _solve_columns(factor, rhs.copy(), 1)


@njit(cache=True)
def _cho_solve_matrix(factor: FloatArray, rhs: FloatArray) -> FloatArray:
    """``(L L')^-1 rhs`` for a matrix ``rhs`` (n, m); the result is column-major."""
    solution = np.empty((rhs.shape[1], rhs.shape[0])).T
    solution[:, :] = rhs
    return _solve_columns(factor, solution, rhs.shape[1])


@njit(cache=True)
def _submatrix(a: FloatArray, rows: NDArray[np.int64], cols: NDArray[np.int64]) -> FloatArray:
    """``a[rows][:, cols]``, column-major as numpy lays out that copy (which sets the BLAS path)."""
    out = np.empty((cols.shape[0], rows.shape[0])).T
    for i in range(rows.shape[0]):
        for j in range(cols.shape[0]):
            out[i, j] = a[rows[i], cols[j]]
    return out


@njit(cache=True)
def _rows(a: FloatArray, rows: NDArray[np.int64]) -> FloatArray:
    """``a[rows]`` (a row-major copy)."""
    out = np.empty((rows.shape[0], a.shape[1]))
    for i in range(rows.shape[0]):
        out[i, :] = a[rows[i], :]
    return out


# ---------------------------------------------------------------- box QP


@njit(cache=True)
def _objective(h: FloatArray, g: FloatArray, x: FloatArray) -> float:
    return np.dot(x, g) + np.dot(0.5 * x, np.dot(h, x))


@njit(cache=True)
def _free_set(
    h: FloatArray, g: FloatArray, lo: FloatArray, up: FloatArray, x: FloatArray
) -> tuple[FloatArray, NDArray[np.bool_]]:
    grad = g + np.dot(h, x)
    clamped = ((x == lo) & (grad > 0.0)) | ((x == up) & (grad < 0.0))
    return grad, ~clamped


@njit(cache=True)
def _same(a: NDArray[np.bool_], b: NDArray[np.bool_]) -> bool:
    for i in range(a.shape[0]):
        if a[i] != b[i]:
            return False
    return True


@njit(cache=True)
def _block_times(
    h: FloatArray, rows: NDArray[np.int64], cols: NDArray[np.int64], v: FloatArray
) -> FloatArray:
    """``h[rows][:, cols] @ v`` along numpy's BLAS path (one row: a dot product)."""
    if rows.shape[0] == 1:
        return np.array([np.dot(h[rows[0]][cols], v)])
    return np.dot(_submatrix(h, rows, cols), v)


@njit(cache=True)
def _newton_direction(
    h: FloatArray, g: FloatArray, x: FloatArray, factor: FloatArray, free: NDArray[np.bool_]
) -> FloatArray:
    """Newton step on the free variables with the clamped ones held (zero there)."""
    if free.all():
        return -_cho_solve_vector(factor, g) - x
    free_index = np.flatnonzero(free)
    clamped_index = np.flatnonzero(~free)
    grad_clamped = g[free_index] + _block_times(h, free_index, clamped_index, x[clamped_index])
    search = np.zeros(g.shape[0])
    search[free_index] = -_cho_solve_vector(factor, grad_clamped) - x[free_index]
    return search


@njit(cache=True)
def _armijo_search(
    h: FloatArray,
    g: FloatArray,
    lo: FloatArray,
    up: FloatArray,
    x: FloatArray,
    search: FloatArray,
    value: float,
    slope: float,
    armijo: float,
    step_decrease: float,
    min_step: float,
) -> tuple[bool, FloatArray, float]:
    """Armijo line search on the projected step: (accepted, point, its value)."""
    step = 1.0
    candidate = np.minimum(np.maximum(x + step * search, lo), up)
    candidate_value = _objective(h, g, candidate)
    while (candidate_value - value) / (step * slope) < armijo:
        step *= step_decrease
        if step < min_step:
            return False, candidate, candidate_value
        candidate = np.minimum(np.maximum(x + step * search, lo), up)
        candidate_value = _objective(h, g, candidate)
    return True, candidate, candidate_value


@njit(cache=True)
def _projected_newton(
    h: FloatArray,
    g: FloatArray,
    lo: FloatArray,
    up: FloatArray,
    x: FloatArray,
    qp: tuple[int, float, float, float, float, float],
) -> tuple[FloatArray, NDArray[np.bool_], FloatArray, int, int, int]:
    """The projected-Newton iterations; ``qp`` holds the settings (see :func:`_qp_tuple`)."""
    max_iterations, min_gradient_squared, min_relative_improvement = qp[0], qp[1], qp[2]
    n = g.shape[0]
    empty = np.empty((0, 0)).T
    value = _objective(h, g, x)
    old_value = 0.0
    have_old_value = False
    factor = empty
    factored_free = np.ones(n, dtype=np.bool_)
    have_factor = False
    factorizations = 0
    status = _MAX_ITERATIONS
    free = np.ones(n, dtype=np.bool_)
    iterations = 0
    stopped = False
    for iteration in range(1, max_iterations + 1):
        iterations = iteration
        grad, free = _free_set(h, g, lo, up, x)
        all_free = free.all()
        stopped = True
        if not all_free and not free.any():
            status, factor = _ALL_CLAMPED, empty
            break
        if not have_factor or not _same(free, factored_free):
            free_index = np.flatnonzero(free)
            new_factor, ok = _factor(h if all_free else _submatrix(h, free_index, free_index))
            factorizations += 1
            if not ok:
                status, factor = _NOT_POSITIVE_DEFINITE, empty
                break
            factor, factored_free, have_factor = new_factor, free, True
        if have_old_value and old_value - value < min_relative_improvement * abs(old_value):
            status = _SMALL_IMPROVEMENT
            break
        grad_free = grad if all_free else grad[np.flatnonzero(free)]
        if np.dot(grad_free, grad_free) < min_gradient_squared:
            status = _SMALL_GRADIENT
            break
        search = _newton_direction(h, g, x, factor, free)
        slope = np.dot(search, grad)
        if slope >= 0.0:
            status = _NO_DESCENT
            break
        accepted, candidate, candidate_value = _armijo_search(
            h, g, lo, up, x, search, value, slope, qp[3], qp[4], qp[5]
        )
        if not accepted:
            status = _MAX_LINE_SEARCH
            break
        old_value, have_old_value, value, x = value, True, candidate_value, candidate
        stopped = False
    if not stopped:
        # Out of iterations after a step: make the free set and factor describe x.
        _, free = _free_set(h, g, lo, up, x)
        if not free.any():
            factor = empty
        elif not have_factor or not _same(free, factored_free):
            free_index = np.flatnonzero(free)
            new_factor, ok = _factor(_submatrix(h, free_index, free_index))
            factorizations += 1
            factor = new_factor if ok else empty
            if not ok:
                status = _NOT_POSITIVE_DEFINITE
    return x, free, factor, status, iterations, factorizations


@njit(cache=True)
def _box_qp(
    h: FloatArray,
    g: FloatArray,
    lo: FloatArray,
    up: FloatArray,
    x: FloatArray,
    qp: tuple[int, float, float, float, float, float],
) -> tuple[FloatArray, NDArray[np.bool_], FloatArray, int, int, int]:
    """``box_qp._solve_checked``: (x, free, factor, status code, iterations, factorisations)."""
    n = g.shape[0]
    free = np.ones(n, dtype=np.bool_)
    empty = np.empty((0, 0)).T
    if not (np.isfinite(h).all() and np.isfinite(g).all()):
        return x, free, empty, _NON_FINITE_DATA, 0, 0
    if n == 0:
        return x, free, empty, _SMALL_GRADIENT, 0, 0
    if not (np.isfinite(lo).any() or np.isfinite(up).any()):
        factor, ok = _factor(h)
        if not ok:
            return x, free, empty, _NOT_POSITIVE_DEFINITE, 0, 1
        return -_cho_solve_vector(factor, g), free, factor, _NO_BOUNDS, 0, 1
    return _projected_newton(h, g, lo, up, x, qp)


def _qp_tuple(settings: BoxQpSettings) -> tuple[int, float, float, float, float, float]:
    """The box QP settings as the kernels take them."""
    return (
        int(settings.max_iterations),
        float(settings.min_gradient**2),
        float(settings.min_relative_improvement),
        float(settings.armijo),
        float(settings.step_decrease),
        float(settings.min_step),
    )


def _c(array: object) -> FloatArray:
    return np.ascontiguousarray(array, dtype=np.float64)


def compiled_box_qp(
    h: FloatArray,
    g: FloatArray,
    lo: FloatArray,
    up: FloatArray,
    x: FloatArray,
    settings: BoxQpSettings,
) -> BoxQpResult:
    """``box_qp._solve_checked`` compiled: checked data, start point ``x`` in the box."""
    x, free, factor, status, iterations, factorizations = _box_qp(
        _c(h), _c(g), _c(lo), _c(up), _c(x), _qp_tuple(settings)
    )
    return BoxQpResult(x, free, factor, BoxQpStatus(status), iterations, factorizations)


# ---------------------------------------------------------------- backward pass


@njit(cache=True)
def _q_terms(
    k: int,
    fx: FloatArray,
    fu: FloatArray,
    lx: FloatArray,
    lxx: FloatArray,
    lu: FloatArray,
    luu: FloatArray,
    lux: FloatArray,
    vx_next: FloatArray,
    vxx_next: FloatArray,
    state_regularisation: bool,
    eye_u: FloatArray,
    eye_x: FloatArray,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """``Qx, Qu, Qxx, Quu, Qux`` at knot ``k`` and the regularised ``Quu`` (symmetric), ``Qux``."""
    fx_k, fu_k = fx[k], fu[k]
    qx = lx[k] + np.dot(fx_k.T, vx_next)
    qu = lu[k] + np.dot(fu_k.T, vx_next)
    vxx_fx = np.dot(vxx_next, fx_k)
    vxx_fu = np.dot(vxx_next, fu_k)
    qxx = lxx[k] + np.dot(fx_k.T, vxx_fx)
    quu = luu[k] + np.dot(fu_k.T, vxx_fu)
    qux = lux[k] + np.dot(fu_k.T, vxx_fx)
    if state_regularisation:
        fu_t_vxx_reg = np.dot(fu_k.T, vxx_next + eye_x)
        quu_reg = luu[k] + np.dot(fu_t_vxx_reg, fu_k)
        qux_reg = lux[k] + np.dot(fu_t_vxx_reg, fx_k)
    else:
        quu_reg = quu + eye_u
        qux_reg = qux
    quu_reg = 0.5 * (quu_reg + quu_reg.T)
    return qx, qu, qxx, quu, qux, quu_reg, qux_reg


@njit(cache=True)
def _value_update(
    x: FloatArray,
    free: NDArray[np.bool_],
    factor: FloatArray,
    gain_out: FloatArray,
    qx: FloatArray,
    qu: FloatArray,
    qxx: FloatArray,
    quu: FloatArray,
    qux: FloatArray,
    qux_reg: FloatArray,
    quu_k: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """Write the gains into ``gain_out``; return ``Vx``, ``Vxx`` (see ``backward_pass``)."""
    vx_k = qx + np.dot(qux.T, x)
    v = qxx
    if free.all():
        gain = -_cho_solve_matrix(factor, qux_reg)
        gain_out[:, :] = gain
        gain_t_qux = np.dot(gain.T, qux)
        vx_k = vx_k + np.dot(gain.T, quu_k + qu)
        v = qxx + np.dot(np.dot(gain.T, quu), gain) + gain_t_qux + gain_t_qux.T
    elif free.any():
        index = np.flatnonzero(free)
        gain_free = -_cho_solve_matrix(factor, _rows(qux_reg, index))
        for i in range(index.shape[0]):
            gain_out[index[i], :] = gain_free[i, :]
        gain_t_qux = np.dot(gain_free.T, _rows(qux, index))
        vx_k = vx_k + np.dot(gain_free.T, quu_k[index] + qu[index])
        quu_free = _submatrix(quu, index, index)
        v = qxx + np.dot(np.dot(gain_free.T, quu_free), gain_free) + gain_t_qux + gain_t_qux.T
    return vx_k, 0.5 * (v + v.T)


@njit(cache=True)
def _initial_point(lower: FloatArray, upper: FloatArray, warm: FloatArray) -> FloatArray:
    """``box_qp._initial_point`` with a warm start: non-finite entries to 0, clipped."""
    x = warm.copy()
    for i in range(x.shape[0]):
        if not np.isfinite(x[i]):
            x[i] = 0.0
    return np.minimum(np.maximum(x, lower), upper)


@njit(cache=True)
def _backward_pass(
    derivatives: tuple[
        FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray
    ],
    us: FloatArray,
    u_min: FloatArray,
    u_max: FloatArray,
    regularisation: float,
    state_regularisation: bool,
    warm: FloatArray,
    qp: tuple[int, float, float, float, float, float],
):
    """The backward pass of ``backward_pass``: the fields of a ``BackwardPassResult``."""
    fx, fu, lx, lxx, lu, luu, lux = derivatives
    n, nx, nu = fx.shape[0], lx.shape[1], lu.shape[1]
    gains = np.zeros((n, nu, nx))
    feedforward = np.zeros((n, nu))
    free_mask = np.zeros((n, nu), dtype=np.bool_)
    vx = np.zeros((n + 1, nx))
    vxx = np.zeros((n + 1, nx, nx))
    vx[n] = lx[n]
    vxx[n] = lxx[n]
    dv0 = 0.0
    dv1 = 0.0
    qp_iterations = 0
    eye_u = regularisation * np.eye(nu)
    eye_x = regularisation * np.eye(nx)
    for k in range(n - 1, -1, -1):
        qx, qu, qxx, quu, qux, quu_reg, qux_reg = _q_terms(
            k,
            fx,
            fu,
            lx,
            lxx,
            lu,
            luu,
            lux,
            vx[k + 1],
            vxx[k + 1],
            state_regularisation,
            eye_u,
            eye_x,
        )
        lower, upper = u_min - us[k], u_max - us[k]
        x, free, factor, status, iterations, _ = _box_qp(
            quu_reg, qu, lower, upper, _initial_point(lower, upper, warm), qp
        )
        qp_iterations += iterations
        if status < 0:
            return False, k, gains, feedforward, free_mask, vx, vxx, dv0, dv1, qp_iterations
        quu_k = np.dot(quu, x)
        dv0 += np.dot(x, qu)
        dv1 += 0.5 * np.dot(x, quu_k)
        vx[k], vxx[k] = _value_update(
            x, free, factor, gains[k], qx, qu, qxx, quu, qux, qux_reg, quu_k
        )
        feedforward[k] = x
        free_mask[k] = free
        warm = x
    return True, -1, gains, feedforward, free_mask, vx, vxx, dv0, dv1, qp_iterations


def compiled_backward_pass(
    derivatives: TrajectoryDerivatives,
    us: FloatArray,
    u_min: FloatArray,
    u_max: FloatArray,
    regularisation: float,
    regularisation_type: RegularisationType,
    box_qp_settings: BoxQpSettings,
    warm: FloatArray,
) -> BackwardPassResult:
    """``backward_pass._reference_backward_pass`` compiled.

    Args:
        derivatives: Dynamics and cost derivatives along the nominal.
        us: Nominal controls, shape (N, nu).
        u_min: Checked lower control bounds, shape (nu,).
        u_max: Checked upper control bounds, shape (nu,).
        regularisation: ``lambda`` >= 0.
        regularisation_type: Where ``lambda`` enters.
        box_qp_settings: Settings of the per-knot box QP.
        warm: Warm start of the box QP at knot N-1, shape (nu,).
    """
    d = derivatives
    arrays = tuple(_c(a) for a in (d.fx, d.fu, d.lx, d.lxx, d.lu, d.luu, d.lux))
    success, knot, gains, feedforward, free, vx, vxx, dv0, dv1, iterations = _backward_pass(
        arrays,
        _c(us),
        _c(u_min),
        _c(u_max),
        float(regularisation),
        regularisation_type is RegularisationType.STATE,
        _c(warm),
        _qp_tuple(box_qp_settings),
    )
    return BackwardPassResult(
        bool(success),
        None if success else int(knot),
        gains,
        feedforward,
        free,
        vx,
        vxx,
        (float(dv0), float(dv1)),
        int(iterations),
    )
