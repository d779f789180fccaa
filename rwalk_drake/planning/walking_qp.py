"""The LIPM walking QP (Herdt 2010 / Khadiv 2017) on Drake's MathematicalProgram.

The program is built once with the matrix API (one quadratic cost, one linear
constraint on one vector of scaled variables), its coefficients are updated at
each replanning, and it is solved with Drake's OsqpSolver. Every result is
checked: :meth:`WalkingQp.solve` returns a :class:`QpSolution` whose
``success`` is False for anything but a converged solution, and then carries
no iterate.

Decision variables (unscaled, SI)::

    x = [jerk_x (N), jerk_y (N), foot_x (n_f), foot_y (n_f)]

The footstep coordinates are relative to the origin ``o``, the last footstep
that has landed; the scaled variables the solver sees are ``x~ = S^-1 x`` with
``S = diag(g/(h T) * 1_2N, 1_2nf)`` (a unit of scaled jerk moves the ZMP by
about 1 m within one sample). The formulation is in docs/pattern_generator.md.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from pydrake.solvers import MathematicalProgram, OsqpSolver, SolverOptions

from rwalk_drake.common.errors import PlannerError, SolverError
from rwalk_drake.planning.config import PatternGeneratorConfig, reach_centre, reach_halfspaces
from rwalk_drake.planning.gait import Footstep, GaitSchedule
from rwalk_drake.planning.lipm import PredictionMatrices, prediction_matrices


@dataclass(frozen=True)
class QpData:
    """The QP of one replanning in unscaled SI variables (for tests and debugging).

    ``min 0.5 x'Hx + g'x  s.t.  lb <= A x <= ub``, with ``x`` as in the module
    docstring (footsteps relative to ``origin``).

    Args:
        H: (n, n) Hessian.
        g: (n,) gradient at 0.
        A: (m, n) constraint matrix.
        lb: (m,) lower bounds (-inf where absent).
        ub: (m,) upper bounds (inf where absent).
        origin: (2,) world position the footstep variables are relative to (m).
        footstep_indices: gait index of each footstep variable.
        footstep_used: whether each footstep variable enters the horizon
            (unused ones are pinned to their nominal place).
        footstep_nominal: (n_f, 2) nominal world place of each footstep
            variable (m): predecessor + step at the desired velocity.
    """

    H: np.ndarray
    g: np.ndarray
    A: np.ndarray
    lb: np.ndarray
    ub: np.ndarray
    origin: np.ndarray
    footstep_indices: tuple[int, ...]
    footstep_used: tuple[bool, ...]
    footstep_nominal: np.ndarray


@dataclass(frozen=True)
class QpSolution:
    """The outcome of one solve.

    Args:
        success: the solver reported a converged solution and it is finite.
        status: the solver's result code as text (e.g. "kSolutionFound").
        jerks: (N, 2) CoM jerks over the horizon (m/s^3); None on failure.
        footsteps: world (x, y) of each decision footstep by gait index,
            including unused (pinned) ones (m); empty on failure.
        footstep_used: gait index -> whether that footstep enters the horizon.
        iterations: OSQP iterations (-1 if unknown).
        solve_ms: wall time of the coefficient update plus the solve (ms).
    """

    success: bool
    status: str
    jerks: np.ndarray | None
    footsteps: dict[int, np.ndarray]
    footstep_used: dict[int, bool]
    iterations: int
    solve_ms: float


def _rot(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s], [s, c]])


class _Landed:
    """The landed footsteps of one replanning, relative to the origin (the last landed one)."""

    def __init__(self, footsteps: Mapping[int, Footstep], k_fixed: int, origin: np.ndarray) -> None:
        self._footsteps = footsteps
        self.k_fixed = k_fixed
        self.origin = origin

    def __call__(self, k: int) -> Footstep:
        """Footstep ``k``; PlannerError if it has not landed."""
        if k not in self._footsteps:
            raise PlannerError(f"footstep {k} is needed but not in the landed footsteps.")
        return self._footsteps[k]

    def xy(self, k: int) -> np.ndarray:
        """Footstep ``k``'s place relative to the origin, m."""
        return self(k).xy - self.origin


class WalkingQp:
    """The walking QP, built once and re-solved at each replanning.

    Args:
        config: the pattern generator's configuration (validated here).
        _checked: Internal: the caller has validated ``config`` already.
    """

    def __init__(self, config: PatternGeneratorConfig, *, _checked: bool = False) -> None:
        if not _checked:
            config.validate()
        self._config = config
        c = config
        self._N = N = int(c.horizon_samples)
        self._T = T = float(c.sampling_period)
        self._pm: PredictionMatrices = prediction_matrices(T, N, c.com_height, c.gravity)
        self._nf = nf = self._max_decision_footsteps()
        self._n = n = 2 * N + 2 * nf
        self._reach_normals, self._reach_offsets = reach_halfspaces(c.reach_polygon)
        self._reach_centre = reach_centre(c.reach_polygon)
        self._n_edges = len(self._reach_offsets)
        self._n_cone = 2 if c.friction_cone == "pyramid" else 4
        self._m = 2 * N + self._n_cone * N + nf * self._n_edges + 2 * nf
        jerk_scale = c.gravity / (c.com_height * T)
        self._scale = np.concatenate([np.full(2 * N, jerk_scale), np.ones(2 * nf)])
        self._precompute()

        self._prog = MathematicalProgram()
        self._x = self._prog.NewContinuousVariables(n, "x")
        self._cost = self._prog.AddQuadraticCost(np.eye(n), np.zeros(n), self._x, is_convex=True)
        self._constraint = self._prog.AddLinearConstraint(
            np.eye(self._m, n), np.full(self._m, -np.inf), np.full(self._m, np.inf), self._x
        )
        self._solver = OsqpSolver()
        if not self._solver.available():
            raise SolverError("Drake's OsqpSolver is not available in this build.")
        self._options = SolverOptions()
        sid = self._solver.solver_id()
        o = c.osqp
        self._options.SetOption(sid, "eps_abs", float(o.eps_abs))
        self._options.SetOption(sid, "eps_rel", float(o.eps_rel))
        self._options.SetOption(sid, "max_iter", int(o.max_iter))
        self._options.SetOption(sid, "polishing", int(bool(o.polishing)))
        self._options.SetOption(sid, "verbose", int(bool(o.verbose)))

    # ------------------------------------------------------------------ sizes
    @property
    def config(self) -> PatternGeneratorConfig:
        """The configuration the program was built with."""
        return self._config

    @property
    def prediction(self) -> PredictionMatrices:
        """The LIPM prediction matrices."""
        return self._pm

    @property
    def num_variables(self) -> int:
        """2N jerks + 2 n_f footstep coordinates."""
        return self._n

    @property
    def num_constraints(self) -> int:
        """Rows of the (two-sided) linear constraint."""
        return self._m

    @property
    def num_footstep_variables(self) -> int:
        """n_f, the most footsteps that can fall inside the horizon."""
        return self._nf

    @property
    def variable_scaling(self) -> np.ndarray:
        """S: unscaled x = S * scaled x (n,)."""
        return self._scale.copy()

    def _max_decision_footsteps(self) -> int:
        c = self._config
        gait = GaitSchedule(
            c.start_time,
            c.initial_double_support_duration,
            c.step_period,
            c.double_support_duration,
            c.first_swing_side,
        )
        best = 1
        n_scan = round((c.initial_double_support_duration + 3 * c.step_period) / self._T)
        for j in range(n_scan + 1):
            t = c.start_time + j * self._T
            landed = max(gait.step_index(t), 0)
            ks = {gait.constraint_footstep(t + i * self._T) for i in range(1, self._N + 1)}
            best = max(best, len([k for k in ks if k > landed]))
        return best

    def _precompute(self) -> None:
        c, pm, N, nf = self._config, self._pm, self._N, self._nf
        n = 2 * N + 2 * nf
        self._jx = slice(0, N)
        self._jy = slice(N, 2 * N)
        self._fx = slice(2 * N, 2 * N + nf)
        self._fy = slice(2 * N + nf, n)
        H = np.zeros((n, n))
        # Footstep regulariser on successive differences f_j - f_{j-1} - d_j.
        Dm = np.eye(nf) - np.eye(nf, k=-1)
        ff = c.footstep_weight * Dm.T @ Dm
        for axis, sj, sf in ((0, self._jx, self._fx), (1, self._jy, self._fy)):
            beta, gamma = c.axis_weights(axis)
            H[sj, sj] = (
                c.alpha * pm.P_vu.T @ pm.P_vu
                + gamma * pm.P_mu.T @ pm.P_mu
                + beta * pm.P_zu.T @ pm.P_zu
                + c.jerk_weight * np.eye(N)
            )
            H[sf, sf] = ff
        self._H_const = H
        self._Dm = Dm
        self._P_zu_T = pm.P_zu.T.copy()
        # Friction rows, in RCoF units (acceleration / g).
        mu = c.friction_coefficient
        if c.friction_cone == "pyramid":
            self._cone_dirs = np.eye(2)
            self._cone_bound = mu / math.sqrt(2.0)
        else:
            r = 1.0 / math.sqrt(2.0)
            self._cone_dirs = np.array([[1.0, 0.0], [0.0, 1.0], [r, r], [r, -r]])
            self._cone_bound = mu * math.cos(math.pi / 8.0)
        A_cone = np.zeros((self._n_cone * N, n))
        for r_i, (dx, dy) in enumerate(self._cone_dirs):
            rows = slice(r_i * N, (r_i + 1) * N)
            A_cone[rows, self._jx] = dx * pm.P_mu
            A_cone[rows, self._jy] = dy * pm.P_mu
        self._A_cone = A_cone

    # ------------------------------------------------------------ formulation
    def build(
        self,
        t_now: float,
        state: np.ndarray,
        footsteps: Mapping[int, Footstep],
        gait: GaitSchedule,
    ) -> QpData:
        """Assembles the QP of one replanning (unscaled, in numpy).

        Args:
            t_now: replanning time (s), the time of ``state``.
            state: (3, 2) LIPM state, columns x and y: position (m), velocity
                (m/s), acceleration (m/s^2), world frame.
            footsteps: the footsteps that have landed by ``t_now`` (fixed), by
                gait index; must contain -1, 0 and every landed one that the
                horizon needs.
            gait: the step timing.

        Returns:
            The :class:`QpData`.

        Raises:
            PlannerError: inconsistent footsteps or initial feet too far apart.
        """
        N, nf, T = self._N, self._nf, self._T
        state = np.asarray(state, dtype=float)
        if state.shape != (3, 2) or not np.all(np.isfinite(state)):
            raise PlannerError(f"state must be a finite (3, 2) array; got {state!r}.")
        k_fixed = max(k for k in footsteps if footsteps[k].touchdown_time <= t_now + 1e-7)
        origin = footsteps[k_fixed].xy
        s = state.copy()
        s[0, :] -= origin

        # Which footstep bounds the ZMP at each sample.
        sample_k = [gait.constraint_footstep(t_now + i * T) for i in range(1, N + 1)]
        dec = [k_fixed + 1 + j for j in range(nf)]
        used = [k in sample_k for k in dec]
        for k in sample_k:
            if k > dec[-1]:
                raise PlannerError(
                    f"footstep {k} falls in the horizon but only {nf} footstep variables exist."
                )
        known = _Landed(footsteps, k_fixed, origin)
        A = np.zeros((self._m, self._n))
        U, zref_known, zmp_lo, zmp_hi = self._zmp_rows(A, s, sample_k, known)
        cone_lo, cone_hi = self._friction_rows(A, s)
        nominal_rel, d_nom, reach_lo, reach_hi = self._reach_rows(A, dec, used, gait, known)
        pin_lo, pin_hi = self._pin_rows(A, used, nominal_rel)
        H, g = self._cost_terms(s, U, zref_known, d_nom, known.xy(k_fixed))
        if delta := self._config.reach_centre_weight():
            self._add_reach_centre_cost(H, g, delta, used, dec, gait, known)
        return QpData(
            H=H,
            g=g,
            A=A,
            lb=np.concatenate([zmp_lo, cone_lo, reach_lo, pin_lo]),
            ub=np.concatenate([zmp_hi, cone_hi, reach_hi, pin_hi]),
            origin=origin,
            footstep_indices=tuple(dec),
            footstep_used=tuple(used),
            footstep_nominal=nominal_rel + origin,
        )

    def _zmp_rows(
        self, A: np.ndarray, s: np.ndarray, sample_k: list[int], known: _Landed
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Fills the ZMP rows (the first 2N) of ``A``: the ZMP in its sole's rectangle.

        Args:
            A: the constraint matrix, filled in place.
            s: (3, 2) LIPM state relative to the origin.
            sample_k: the footstep that bounds the ZMP at each sample.
            known: the landed footsteps.

        Returns:
            ``(U, zref_known, lo, hi)``: the selection (N, n_f) of the decision
            footstep under each sample, the known part (N, 2) of the ZMP
            reference (m, relative to the origin) and the rows' bounds (2N,).
        """
        c, pm, N, nf = self._config, self._pm, self._N, self._nf
        origin = known.origin
        # Yaws are fixed in advance: a new footstep keeps its predecessor's yaw.
        yaw_fixed = known(known.k_fixed).yaw
        U = np.zeros((N, nf))  # ZMP reference selection on decision footsteps
        zref_known = np.zeros((N, 2))  # known part of Z_ref (relative to origin)
        lo = np.zeros((2 * N,))
        hi = np.zeros((2 * N,))
        hx_foot = 0.5 * c.foot_length - c.zmp_margin
        hy_foot = 0.5 * c.foot_width - c.zmp_margin
        zx0 = pm.P_zs @ s[:, 0]
        zy0 = pm.P_zs @ s[:, 1]
        for i, k in enumerate(sample_k):
            if k < 0:  # initial double support: rectangle inside the hull of both feet
                f_a, f_b = known(-1), known(0)
                yaw = 0.5 * (f_a.yaw + f_b.yaw)
                centre = 0.5 * (f_a.xy + f_b.xy) - origin
                d_local = _rot(yaw).T @ (f_a.xy - f_b.xy)
                hx = hx_foot - 0.5 * abs(d_local[0])
                hy = hy_foot + 0.5 * abs(d_local[1])
                if hx <= 0.0:
                    raise PlannerError(
                        "the initial feet are too far apart along their length "
                        f"({abs(d_local[0]):.3f} m) for a double-support ZMP region."
                    )
                zref_known[i] = centre
                j = None
            elif k <= known.k_fixed:
                f = known(k)
                yaw, centre, hx, hy, j = f.yaw, f.xy - origin, hx_foot, hy_foot, None
                zref_known[i] = centre
            else:
                j = k - known.k_fixed - 1
                yaw, centre, hx, hy = yaw_fixed, np.zeros(2), hx_foot, hy_foot
                U[i, j] = 1.0
            cy, sy = math.cos(yaw), math.sin(yaw)
            # local x row: [c, s] . (z - f); local y row: [-s, c] . (z - f)
            for r, (ax, ay), half in ((2 * i, (cy, sy), hx), (2 * i + 1, (-sy, cy), hy)):
                A[r, self._jx] = ax * pm.P_zu[i]
                A[r, self._jy] = ay * pm.P_zu[i]
                offset = ax * zx0[i] + ay * zy0[i]
                if j is None:
                    offset -= ax * centre[0] + ay * centre[1]
                else:
                    A[r, 2 * N + j] = -ax
                    A[r, 2 * N + nf + j] = -ay
                lo[r] = -half - offset
                hi[r] = half - offset
        return U, zref_known, lo, hi

    def _friction_rows(self, A: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Fills the friction-cone rows of ``A`` (after the ZMP rows); their bounds (RCoF)."""
        pm, N = self._pm, self._N
        row = 2 * N
        nc = self._n_cone * N
        A[row : row + nc] = self._A_cone
        mx = pm.P_ms @ s[:, 0]
        my = pm.P_ms @ s[:, 1]
        cone_lo = np.empty(nc)
        cone_hi = np.empty(nc)
        for r_i, (dx, dy) in enumerate(self._cone_dirs):
            off = dx * mx + dy * my
            cone_lo[r_i * N : (r_i + 1) * N] = -self._cone_bound - off
            cone_hi[r_i * N : (r_i + 1) * N] = self._cone_bound - off
        return cone_lo, cone_hi

    def _reach_rows(
        self,
        A: np.ndarray,
        dec: list[int],
        used: list[bool],
        gait: GaitSchedule,
        known: _Landed,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Fills the reach rows of ``A``: each used decision footstep in the reach
        polygon of its predecessor.

        Returns:
            ``(nominal_rel, d_nom, lo, hi)``: the nominal place (n_f, 2) of each
            decision footstep relative to the origin, its nominal displacement
            (n_f, 2) from its predecessor (m; for the footstep regulariser) and
            the rows' bounds.
        """
        c, N, nf = self._config, self._N, self._nf
        n_edges = self._n_edges
        row = 2 * N + self._n_cone * N
        yaw_fixed = known(known.k_fixed).yaw
        v_ref = np.asarray(c.desired_velocity[:2], dtype=float)
        reach_lo = np.full(nf * n_edges, -np.inf)
        reach_hi = np.full(nf * n_edges, np.inf)
        nominal_rel = np.zeros((nf, 2))  # nominal place of each decision footstep
        d_nom = np.zeros((nf, 2))  # nominal displacement from the predecessor
        prev_known = known.xy(known.k_fixed)
        for j, k in enumerate(dec):
            side = gait.footstep_side(k)
            mirror = np.diag([1.0, 1.0 if side == "left" else -1.0])
            R = _rot(yaw_fixed)
            lateral = c.foot_separation if side == "left" else -c.foot_separation
            d_nom[j] = R @ (R.T @ v_ref * c.step_period + np.array([0.0, lateral]))
            base = prev_known if j == 0 else nominal_rel[j - 1]
            nominal_rel[j] = base + d_nom[j]
            if not used[j]:
                continue
            G = self._reach_normals @ mirror @ R.T  # (edges, 2) on f_k - f_prev
            rows = slice(row + j * n_edges, row + (j + 1) * n_edges)
            A[rows, 2 * N + j] = G[:, 0]
            A[rows, 2 * N + nf + j] = G[:, 1]
            bound = self._reach_offsets.copy()
            if j == 0:
                bound += G @ prev_known
            else:
                A[rows, 2 * N + j - 1] = -G[:, 0]
                A[rows, 2 * N + nf + j - 1] = -G[:, 1]
            reach_hi[j * n_edges : (j + 1) * n_edges] = bound
        return nominal_rel, d_nom, reach_lo, reach_hi

    def _pin_rows(
        self, A: np.ndarray, used: list[bool], nominal_rel: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Fills the last 2 n_f rows of ``A``: unused footsteps sit at their nominal place."""
        N, nf = self._N, self._nf
        row = 2 * N + self._n_cone * N + nf * self._n_edges
        pin_lo = np.full(2 * nf, -np.inf)
        pin_hi = np.full(2 * nf, np.inf)
        for j in range(nf):
            A[row + j, 2 * N + j] = 1.0
            A[row + nf + j, 2 * N + nf + j] = 1.0
            if not used[j]:
                pin_lo[j] = pin_hi[j] = nominal_rel[j, 0]
                pin_lo[nf + j] = pin_hi[nf + j] = nominal_rel[j, 1]
        return pin_lo, pin_hi

    def _cost_terms(
        self,
        s: np.ndarray,
        U: np.ndarray,
        zref_known: np.ndarray,
        d_nom: np.ndarray,
        prev_known: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(H, g)`` of the cost ``sum_w ||M x + m||^2 = 0.5 x'(2 sum M'M)x + (2 sum M'm)'x``."""
        c, pm = self._config, self._pm
        v_ref = np.asarray(c.desired_velocity[:2], dtype=float)
        Hh = self._H_const.copy()
        for axis, sj, sf in ((0, self._jx, self._fx), (1, self._jy, self._fy)):
            beta = c.axis_weights(axis)[0]
            if beta > 0.0:
                cross = -beta * self._P_zu_T @ U
                Hh[sj, sf] += cross
                Hh[sf, sj] += cross.T
                Hh[sf, sf] += beta * U.T @ U
        g = np.zeros(self._n)
        for a, sj, sf in ((0, self._jx, self._fx), (1, self._jy, self._fy)):
            beta, gamma = c.axis_weights(a)
            v_off = pm.P_vs @ s[:, a] - v_ref[a]
            mu_off = pm.P_ms @ s[:, a]
            z_off = pm.P_zs @ s[:, a] - zref_known[:, a]
            g[sj] = (
                c.alpha * pm.P_vu.T @ v_off
                + gamma * pm.P_mu.T @ mu_off
                + beta * self._P_zu_T @ z_off
            )
            g[sf] = -beta * U.T @ z_off
            # footstep regulariser: Dm f - (known predecessor term + d_nom)
            f_off = -d_nom[:, a].copy()
            f_off[0] -= prev_known[a]
            g[sf] += c.footstep_weight * self._Dm.T @ f_off
        return 2.0 * Hh, 2.0 * g

    def _add_reach_centre_cost(
        self,
        H: np.ndarray,
        g: np.ndarray,
        delta: float,
        used: list[bool],
        dec: list[int],
        gait: GaitSchedule,
        known: _Landed,
    ) -> None:
        """Adds ``delta * sum_k ||f_k - f_{k-1} - R c_k||^2`` over the used decision
        footsteps to ``(H, g)`` (in place, in the ``0.5 x'Hx + g'x`` form).

        ``c_k`` is the reach polygon's centroid, mirrored for a right step, and
        ``R`` the fixed yaw: each footstep's squared distance (m^2) from the centre
        of the area its predecessor lets it land in. Unused footsteps are pinned
        and carry no term.
        """
        nf = self._nf
        R = _rot(known(known.k_fixed).yaw)
        centres = np.zeros((nf, 2))  # world-frame displacement of each reach centre
        for j, k in enumerate(dec):
            mirror = np.diag([1.0, 1.0 if gait.footstep_side(k) == "left" else -1.0])
            centres[j] = R @ mirror @ self._reach_centre
        W = np.diag(np.asarray(used, dtype=float))
        DtW = self._Dm.T @ W
        prev_known = known.xy(known.k_fixed)
        for a, sf in ((0, self._fx), (1, self._fy)):
            H[sf, sf] += 2.0 * delta * DtW @ self._Dm
            offset = -centres[:, a]
            offset[0] -= prev_known[a]
            g[sf] += 2.0 * delta * DtW @ offset

    # ------------------------------------------------------------------ solve
    def solve(
        self,
        t_now: float,
        state: np.ndarray,
        footsteps: Mapping[int, Footstep],
        gait: GaitSchedule,
        guess_jerks: np.ndarray | None = None,
        guess_footsteps: Mapping[int, np.ndarray] | None = None,
    ) -> QpSolution:
        """Updates the program's coefficients for this replanning and solves it.

        Args:
            t_now, state, footsteps, gait: as :meth:`build`.
            guess_jerks: optional (N, 2) warm start for the jerks (m/s^3),
                typically the previous plan's shifted by one sample.
            guess_footsteps: optional warm start for the decision footsteps,
                world (x, y) by gait index (m); missing ones start at nominal.

        Returns:
            A :class:`QpSolution`; ``success`` False (and no iterate) unless
            OSQP converged to a finite solution.
        """
        start = time.perf_counter()
        data = self.build(t_now, state, footsteps, gait)
        S = self._scale
        Q = data.H * np.outer(S, S)
        b = data.g * S
        self._cost.evaluator().UpdateCoefficients(Q, b, 0.0, True)
        self._constraint.evaluator().UpdateCoefficients(data.A * S, data.lb, data.ub)
        guess = self._initial_guess(data, guess_jerks, guess_footsteps)
        result = self._solver.Solve(self._prog, guess, self._options)
        elapsed_ms = 1e3 * (time.perf_counter() - start)
        try:
            iterations = int(result.get_solver_details().iter)
        except (AttributeError, RuntimeError):
            iterations = -1
        status = str(result.get_solution_result()).split(".")[-1]
        x_scaled = result.GetSolution(self._x) if result.is_success() else None
        if x_scaled is None or not np.all(np.isfinite(x_scaled)):
            return QpSolution(False, status, None, {}, {}, iterations, elapsed_ms)
        x = x_scaled * S
        N, nf = self._N, self._nf
        jerks = np.column_stack([x[:N], x[N : 2 * N]])
        feet = {
            k: data.origin + np.array([x[2 * N + j], x[2 * N + nf + j]])
            for j, k in enumerate(data.footstep_indices)
        }
        used = dict(zip(data.footstep_indices, data.footstep_used, strict=True))
        return QpSolution(True, status, jerks, feet, used, iterations, elapsed_ms)

    def _initial_guess(
        self,
        data: QpData,
        guess_jerks: np.ndarray | None,
        guess_footsteps: Mapping[int, np.ndarray] | None,
    ) -> np.ndarray:
        """The scaled warm start; NaN (OSQP's default start) where unknown."""
        N, nf = self._N, self._nf
        x = np.full(self._n, np.nan)
        if guess_jerks is not None:
            gj = np.asarray(guess_jerks, dtype=float).reshape(N, 2)
            x[:N], x[N : 2 * N] = gj[:, 0], gj[:, 1]
        guess_footsteps = guess_footsteps or {}
        for j, k in enumerate(data.footstep_indices):
            world = guess_footsteps.get(k, data.footstep_nominal[j])
            rel = np.asarray(world, dtype=float) - data.origin
            x[2 * N + j], x[2 * N + nf + j] = rel
        if np.any(np.isnan(x)):
            return np.full(self._n, np.nan)
        return x / self._scale
