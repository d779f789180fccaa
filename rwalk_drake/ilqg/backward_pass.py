"""The backward pass of box-constrained iLQG (Tassa, Mansard, Todorov 2014).

At each knot k = N-1 .. 0, with the next knot's value function ``V'``
(gradient ``V'x``, Hessian ``V'xx``), the Gauss-Newton expansion of
``Q = l + V'(f)`` (no second derivatives of the dynamics) is::

    Qx  = lx  + fx' V'x          Qu  = lu  + fu' V'x
    Qxx = lxx + fx' V'xx fx      Quu = luu + fu' V'xx fu     Qux = lux + fu' V'xx fx

The regularisation ``lambda`` enters either on ``Quu`` (``"control"``:
``Quu + lambda I``) or on ``V'xx`` (``"state"``: ``V'xx + lambda I`` in both
``Quu`` and ``Qux``); the value-function update uses the unregularised terms.
The feedforward solves the box QP::

    k = argmin 0.5 du' Quu_reg du + Qu' du   s.t.  u_min - u <= du <= u_max - u

warm-started from the solution of the next knot (the previous solve's last
knot for k = N-1). The feedback is computed on the free dimensions only,
``K_free = -Quu_ff^-1 Qux_reg[free]``, with zero rows for the clamped ones.
Then::

    Vx  = Qx  + K' Quu k + K' Qu + Qux' k
    Vxx = Qxx + K' Quu K + K' Qux + Qux' K     (symmetrised)
    dV += [k' Qu, 0.5 k' Quu k]

so that a line-search step ``alpha`` is expected to reduce the cost by
``-(alpha dV[0] + alpha^2 dV[1])``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from rwalk_drake.common.checks import one_of
from rwalk_drake.common.errors import SolverError
from rwalk_drake.ilqg.box_qp import BoxQpResult, _initial_point, _solve_checked
from rwalk_drake.ilqg.problem import CostTerms, Linearization
from rwalk_drake.ilqg.settings import BoxQpSettings, RegularisationType

__all__ = ["BackwardPassResult", "TrajectoryDerivatives", "backward_pass"]

FloatArray = NDArray[np.float64]


def _stack(name: str, items: Sequence[object], shape: tuple[int, ...]) -> FloatArray:
    try:
        array = np.asarray(items, dtype=float)
    except (TypeError, ValueError) as error:
        raise SolverError(f"{name} cannot be stacked into shape {shape}: {error}") from None
    if array.shape != shape:
        raise SolverError(f"{name} has shape {array.shape}, expected {shape}")
    return array


@dataclasses.dataclass(frozen=True)
class TrajectoryDerivatives:
    """Everything the backward pass needs, stacked over the horizon.

    Attributes:
        fx: Dynamics Jacobian in the state, shape (N, nx, nx).
        fu: Dynamics Jacobian in the control, shape (N, nx, nu).
        lx: Cost gradients in the state, shape (N+1, nx) (last: final cost).
        lxx: Cost Hessians in the state, shape (N+1, nx, nx).
        lu: Cost gradients in the control, shape (N, nu).
        luu: Cost Hessians in the control, shape (N, nu, nu).
        lux: Cost cross derivatives, shape (N, nu, nx).
    """

    fx: FloatArray
    fu: FloatArray
    lx: FloatArray
    lxx: FloatArray
    lu: FloatArray
    luu: FloatArray
    lux: FloatArray

    @property
    def horizon(self) -> int:
        """Number of control knots N."""
        return int(self.fx.shape[0])

    def is_finite(self) -> bool:
        """True when no entry is NaN or infinite."""
        return all(
            bool(np.isfinite(a).all())
            for a in (self.fx, self.fu, self.lx, self.lxx, self.lu, self.luu, self.lux)
        )

    @classmethod
    def from_terms(
        cls,
        linearization: Linearization | tuple[object, object],
        running: Sequence[CostTerms],
        final: CostTerms,
        nx: int,
        nu: int,
    ) -> TrajectoryDerivatives:
        """Stack and check a linearisation and cost terms of ``N`` knots.

        Raises:
            SolverError: A shape does not match (nx, nu, N) or a running term
                lacks ``lu``, ``luu`` or ``lux``.
        """
        fx_items, fu_items = linearization
        n = len(running)
        for k, terms in enumerate(running):
            if terms.lu is None or terms.luu is None or terms.lux is None:
                raise SolverError(f"running cost at knot {k} lacks lu, luu or lux")
        return cls(
            fx=_stack("linearization fx", fx_items, (n, nx, nx)),  # type: ignore[arg-type]
            fu=_stack("linearization fu", fu_items, (n, nx, nu)),  # type: ignore[arg-type]
            lx=_stack("cost lx", [t.lx for t in running] + [final.lx], (n + 1, nx)),
            lxx=_stack("cost lxx", [t.lxx for t in running] + [final.lxx], (n + 1, nx, nx)),
            lu=_stack("cost lu", [t.lu for t in running], (n, nu)),
            luu=_stack("cost luu", [t.luu for t in running], (n, nu, nu)),
            lux=_stack("cost lux", [t.lux for t in running], (n, nu, nx)),
        )


@dataclasses.dataclass(frozen=True)
class BackwardPassResult:
    """Outcome of one backward pass.

    Attributes:
        success: False when a box QP failed (non-positive-definite or
            non-finite ``Quu``); the caller should raise the regularisation.
        failed_knot: Knot where it failed, else None.
        gains: Feedback gains ``K``, shape (N, nu, nx) (zero rows: clamped).
        feedforward: Open-loop increments ``k``, shape (N, nu).
        free: Mask of the controls left free by the box QP, shape (N, nu).
        vx: Value gradients, shape (N+1, nx).
        vxx: Value Hessians, shape (N+1, nx, nx).
        expected_terms: ``dV = (sum k' Qu, sum 0.5 k' Quu k)``.
        box_qp_iterations: Total projected-Newton iterations.
    """

    success: bool
    failed_knot: int | None
    gains: FloatArray
    feedforward: FloatArray
    free: NDArray[np.bool_]
    vx: FloatArray
    vxx: FloatArray
    expected_terms: tuple[float, float]
    box_qp_iterations: int

    def expected_reduction(self, alpha: float) -> float:
        """Cost reduction predicted for line-search step ``alpha``."""
        return -(alpha * self.expected_terms[0] + alpha**2 * self.expected_terms[1])


def backward_pass(
    derivatives: TrajectoryDerivatives,
    us: FloatArray,
    u_min: FloatArray,
    u_max: FloatArray,
    regularisation: float,
    regularisation_type: RegularisationType | str = RegularisationType.CONTROL,
    box_qp_settings: BoxQpSettings | None = None,
    feedforward_warm_start: FloatArray | None = None,
) -> BackwardPassResult:
    """Run the backward pass described in the module docstring.

    ``box_qp_settings.kernels`` chooses the implementation: ``"numba"`` (the
    compiled kernel of :mod:`rwalk_drake.ilqg.compiled_kernels`, compiled on
    first use) or ``"numpy"`` (the reference in this module). Both compute the
    same operations in the same order with the same BLAS and LAPACK routines.

    Args:
        derivatives: Dynamics and cost derivatives along the nominal.
        us: Nominal controls, shape (N, nu).
        u_min: Lower control bounds, shape (nu,).
        u_max: Upper control bounds, shape (nu,).
        regularisation: ``lambda`` >= 0.
        regularisation_type: ``"control"`` or ``"state"``.
        box_qp_settings: Settings of the per-knot box QP and the kernels'
            implementation.
        feedforward_warm_start: Previous ``k`` (N, nu); its last row warm
            starts the QP at knot N-1. Default zeros.

    Returns:
        A :class:`BackwardPassResult`; on failure the arrays are partial.

    Raises:
        SolverError: The bounds have the wrong shape, contain NaN or cross.
        ConfigError: ``box_qp_settings.kernels`` is neither of the two.
    """
    reg_type = RegularisationType(regularisation_type)
    box_qp_settings = box_qp_settings if box_qp_settings is not None else BoxQpSettings()
    nu = derivatives.lu.shape[1]
    u_min, u_max = _checked_bounds(u_min, u_max, nu)
    warm = (
        np.zeros(nu)
        if feedforward_warm_start is None
        else np.asarray(feedforward_warm_start, dtype=float)[derivatives.horizon - 1]
    )
    arguments = (derivatives, us, u_min, u_max, regularisation, reg_type, box_qp_settings, warm)
    if box_qp_settings.kernels == "numba":
        from rwalk_drake.ilqg.compiled_kernels import compiled_backward_pass

        return compiled_backward_pass(*arguments)
    one_of("BoxQpSettings.kernels", box_qp_settings.kernels, ["numba", "numpy"])
    return _reference_backward_pass(*arguments)


def _checked_bounds(u_min: FloatArray, u_max: FloatArray, nu: int) -> tuple[FloatArray, FloatArray]:
    """The bounds as flat float arrays; the box QPs' data are checked once here."""
    u_min = np.asarray(u_min, dtype=float).reshape(-1)
    u_max = np.asarray(u_max, dtype=float).reshape(-1)
    if u_min.shape != (nu,) or u_max.shape != (nu,):
        raise SolverError(
            f"control bounds have shapes {u_min.shape}, {u_max.shape}, expected ({nu},)"
        )
    if np.isnan(u_min).any() or np.isnan(u_max).any() or np.any(u_min > u_max):
        raise SolverError(f"control bounds are NaN or cross: u_min={u_min}, u_max={u_max}")
    return u_min, u_max


def _reference_backward_pass(
    d: TrajectoryDerivatives,
    us: FloatArray,
    u_min: FloatArray,
    u_max: FloatArray,
    regularisation: float,
    reg_type: RegularisationType,
    box_qp_settings: BoxQpSettings,
    warm: FloatArray,
) -> BackwardPassResult:
    """The numpy backward pass on checked bounds, warm-started at knot N-1 by ``warm``."""
    n = d.horizon
    nx = d.lx.shape[1]
    nu = d.lu.shape[1]
    gains = np.zeros((n, nu, nx))
    feedforward = np.zeros((n, nu))
    free_mask = np.zeros((n, nu), dtype=bool)
    vx = np.zeros((n + 1, nx))
    vxx = np.zeros((n + 1, nx, nx))
    vx[n] = d.lx[n]
    vxx[n] = d.lxx[n]
    dv0 = 0.0
    dv1 = 0.0
    qp_iterations = 0
    eye_u = regularisation * np.eye(nu)
    eye_x = regularisation * np.eye(nx)

    for k in range(n - 1, -1, -1):
        qx, qu, qxx, quu, qux, quu_reg, qux_reg = _q_terms(
            d, k, vx[k + 1], vxx[k + 1], reg_type, eye_u, eye_x
        )
        lower, upper = u_min - us[k], u_max - us[k]
        qp = _solve_checked(
            quu_reg, qu, lower, upper, _initial_point(lower, upper, warm), box_qp_settings
        )
        qp_iterations += qp.iterations
        if not qp.succeeded:
            return BackwardPassResult(
                False, k, gains, feedforward, free_mask, vx, vxx, (dv0, dv1), qp_iterations
            )
        k_k = qp.x
        quu_k = quu @ k_k
        dv0 += float(k_k @ qu)
        dv1 += 0.5 * float(k_k @ quu_k)
        vx[k], vxx[k] = _value_update(qp, gains[k], qx, qu, qxx, quu, qux, qux_reg, quu_k)
        feedforward[k] = k_k
        free_mask[k] = qp.free
        warm = k_k

    return BackwardPassResult(
        True, None, gains, feedforward, free_mask, vx, vxx, (dv0, dv1), qp_iterations
    )


def _q_terms(
    d: TrajectoryDerivatives,
    k: int,
    vx_next: FloatArray,
    vxx_next: FloatArray,
    reg_type: RegularisationType,
    eye_u: FloatArray,
    eye_x: FloatArray,
) -> tuple[FloatArray, ...]:
    """``Qx, Qu, Qxx, Quu, Qux`` at knot ``k`` and the regularised ``Quu`` (symmetric), ``Qux``."""
    fx, fu = d.fx[k], d.fu[k]
    qx = d.lx[k] + fx.T @ vx_next
    qu = d.lu[k] + fu.T @ vx_next
    vxx_fx = vxx_next @ fx
    vxx_fu = vxx_next @ fu
    qxx = d.lxx[k] + fx.T @ vxx_fx
    quu = d.luu[k] + fu.T @ vxx_fu
    qux = d.lux[k] + fu.T @ vxx_fx
    if reg_type is RegularisationType.CONTROL:
        quu_reg = quu + eye_u
        qux_reg = qux
    else:
        vxx_reg = vxx_next + eye_x
        quu_reg = d.luu[k] + fu.T @ vxx_reg @ fu
        qux_reg = d.lux[k] + fu.T @ vxx_reg @ fx
    quu_reg = 0.5 * (quu_reg + quu_reg.T)
    return qx, qu, qxx, quu, qux, quu_reg, qux_reg


def _value_update(
    qp: BoxQpResult,
    gain_out: FloatArray,
    qx: FloatArray,
    qu: FloatArray,
    qxx: FloatArray,
    quu: FloatArray,
    qux: FloatArray,
    qux_reg: FloatArray,
    quu_k: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """Write the gains into ``gain_out`` (nu, nx); return the value's ``Vx``, ``Vxx`` at the knot.

    The gains are zero in the clamped rows: the value update needs only the
    free ones. ``quu_k`` is ``Quu k``.
    """
    free = qp.free
    vx_k = qx + qux.T @ qp.x
    v = qxx
    if free.all():
        gain = -qp.solve_free(qux_reg)
        gain_out[:] = gain
        gain_t_qux = gain.T @ qux
        vx_k = vx_k + gain.T @ (quu_k + qu)
        v = qxx + gain.T @ quu @ gain + gain_t_qux + gain_t_qux.T
    elif free.any():
        gain_free = -qp.solve_free(qux_reg[free])
        gain_out[free] = gain_free
        gain_t_qux = gain_free.T @ qux[free]
        vx_k = vx_k + gain_free.T @ (quu_k[free] + qu[free])
        v = qxx + gain_free.T @ quu[free][:, free] @ gain_free + gain_t_qux + gain_t_qux.T
    return vx_k, 0.5 * (v + v.T)
