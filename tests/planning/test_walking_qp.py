"""The walking QP: a dense KKT reference, constraint satisfaction, the Khadiv trade-off."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from rwalk_drake.common.errors import ConfigError
from rwalk_drake.planning.config import PatternGeneratorConfig, reach_centre, reach_halfspaces
from rwalk_drake.planning.gait import Footstep, GaitSchedule
from rwalk_drake.planning.lipm import prediction_matrices
from rwalk_drake.planning.pattern_generator import PatternGenerator
from rwalk_drake.planning.walking_qp import WalkingQp

TOL = 2e-3  # constraint tolerance (m or RCoF) for OSQP at eps 1e-4


def _gait(c: PatternGeneratorConfig) -> GaitSchedule:
    return GaitSchedule(
        c.start_time,
        c.initial_double_support_duration,
        c.step_period,
        c.double_support_duration,
        c.first_swing_side,
    )


def _loose_config(delta: float | None = None) -> PatternGeneratorConfig:
    """Constraints so wide that none is active; the reach centre off the origin, at (0.2, 0.3) m."""
    c = PatternGeneratorConfig(alpha=1.0, beta=3.0, gamma=2.0, delta=delta)
    c.foot_length, c.foot_width, c.zmp_margin = 20.0, 20.0, 0.0
    c.friction_coefficient = 100.0
    c.reach_polygon = [[-8.8, -8.7], [9.2, -8.7], [9.2, 9.3], [-8.8, 9.3]]
    c.osqp.eps_abs = c.osqp.eps_rel = 1e-9
    c.osqp.max_iter = 100000
    return c.validated()


def _reference_qp(c, t_now, state, feet, gait, nf):
    """Plain reference: residuals sample by sample, then H = 2 M'WM, g = 2 M'W m.

    Variables (unscaled, footsteps relative to the last landed footstep):
    [jx (N), jy (N), fx (nf), fy (nf)]. Returns H, g, the equality rows
    (E, e) pinning the unused footsteps, and the footstep indices.
    """
    N, T = c.horizon_samples, c.sampling_period
    pm = prediction_matrices(T, N, c.com_height, c.gravity)
    n = 2 * N + 2 * nf
    k_fixed = max(k for k, f in feet.items() if f.touchdown_time <= t_now + 1e-9)
    origin = feet[k_fixed].xy
    s = state.copy()
    s[0] -= origin
    dec = [k_fixed + 1 + j for j in range(nf)]
    rows, offs, weights = [], [], []
    vref = np.array(c.desired_velocity[:2])
    for i in range(N):
        k = gait.constraint_footstep(t_now + (i + 1) * T)
        for a in range(2):
            jsl = slice(a * N, (a + 1) * N)
            # velocity
            r = np.zeros(n)
            r[jsl] = pm.P_vu[i]
            rows.append(r)
            offs.append(pm.P_vs[i] @ s[:, a] - vref[a])
            weights.append(c.alpha)
            # rcof
            r = np.zeros(n)
            r[jsl] = pm.P_au[i] / c.gravity
            rows.append(r)
            offs.append(pm.P_as[i] @ s[:, a] / c.gravity)
            weights.append(c.gamma)
            # zmp - zref
            r = np.zeros(n)
            r[jsl] = pm.P_zu[i]
            off = pm.P_zs[i] @ s[:, a]
            if k < 0:
                off -= 0.5 * (feet[-1].xy + feet[0].xy)[a] - origin[a]
            elif k <= k_fixed:
                off -= feet[k].xy[a] - origin[a]
            else:
                r[2 * N + a * nf + dec.index(k)] = -1.0
            rows.append(r)
            offs.append(off)
            weights.append(c.beta)
            # jerk
            r = np.zeros(n)
            r[a * N + i] = 1.0
            rows.append(r)
            offs.append(0.0)
            weights.append(c.jerk_weight)
    # footstep regulariser on successive differences, and the distance of each
    # used footstep from its predecessor's reach centre (mirrored for a right step)
    prev = np.zeros(2)
    used = [any(gait.constraint_footstep(t_now + (i + 1) * T) == k for i in range(N)) for k in dec]
    nominal = []
    centre = reach_centre(c.reach_polygon)
    for j, k in enumerate(dec):
        left = gait.footstep_side(k) == "left"
        lateral = c.foot_separation if left else -c.foot_separation
        d = vref * c.step_period + np.array([0.0, lateral])
        step_centre = centre * [1.0, 1.0 if left else -1.0]
        nominal.append((prev if j == 0 else nominal[-1]) + d)
        terms = [(d, c.footstep_weight)]
        if used[j]:
            terms.append((step_centre, c.delta or 0.0))
        for target, weight in terms:
            for a in range(2):
                r = np.zeros(n)
                r[2 * N + a * nf + j] = 1.0
                off = -target[a]
                if j == 0:
                    off -= prev[a]
                else:
                    r[2 * N + a * nf + j - 1] = -1.0
                rows.append(r)
                offs.append(off)
                weights.append(weight)
    M, m, W = np.array(rows), np.array(offs), np.array(weights)
    H = 2.0 * M.T @ (W[:, None] * M)
    g = 2.0 * M.T @ (W * m)
    E, e = [], []
    for j in range(nf):
        if not used[j]:
            for a in range(2):
                r = np.zeros(n)
                r[2 * N + a * nf + j] = 1.0
                E.append(r)
                e.append(nominal[j][a])
    return H, g, np.array(E).reshape(-1, n), np.array(e), origin, dec


@pytest.mark.parametrize("delta", [None, 40.0])
@pytest.mark.parametrize("t_now", [0.3, 0.8, 1.2, 2.0])
def test_unconstrained_solution_equals_dense_kkt(t_now, delta):
    c = _loose_config(delta)
    c.desired_velocity = [0.25, 0.05, 0.0]
    qp = WalkingQp(c)
    gait = _gait(c)
    feet = {
        -1: Footstep(-1, "left", (0.01, 0.1), 0.0, -math.inf, "initial"),
        0: Footstep(0, "right", (0.0, -0.09), 0.0, -math.inf, "initial"),
    }
    if t_now >= 1.6:
        feet[1] = Footstep(1, "left", (0.2, 0.11), 0.0, 1.6, "fixed")
    state = np.array([[0.05, -0.01], [0.2, 0.03], [0.1, -0.2]])
    H, g, E, e, origin, dec = _reference_qp(c, t_now, state, feet, gait, qp.num_footstep_variables)
    data = qp.build(t_now, state, feet, gait)
    np.testing.assert_allclose(data.H, H, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(data.g, g, rtol=1e-10, atol=1e-10)
    n, ne = len(g), len(e)
    K = np.block([[H, E.T], [E, np.zeros((ne, ne))]])
    x_ref = np.linalg.solve(K, np.concatenate([-g, e]))[:n]
    sol = qp.solve(t_now, state, feet, gait)
    assert sol.success, sol.status
    N, nf = c.horizon_samples, qp.num_footstep_variables
    jerk_err = np.max(np.abs(sol.jerks - np.column_stack([x_ref[:N], x_ref[N : 2 * N]])))
    assert jerk_err < 1e-4, f"jerk residual {jerk_err:.3e} m/s^3"
    for j, k in enumerate(dec):
        ref = origin + np.array([x_ref[2 * N + j], x_ref[2 * N + nf + j]])
        err = np.max(np.abs(sol.footsteps[k] - ref))
        assert err < 1e-6, f"footstep {k} residual {err:.3e} m"
    # and no inequality is active at the reference solution
    Ax = data.A @ x_ref
    finite = np.isfinite(data.ub) & (data.lb < data.ub)
    assert np.all(data.ub[finite] - Ax[finite] > 1e-3)


def walk(c: PatternGeneratorConfig, duration: float):
    """Open-loop walk: the list of plans, one per replanning."""
    pg = PatternGenerator(c, open_loop=True)
    ctx = pg.CreateDefaultContext()
    plan = pg.plan(ctx)
    plans = []
    for i in range(round(duration / c.sampling_period) + 1):
        t = c.start_time + i * c.sampling_period
        state = np.array(
            [plan.com_position(t)[:2], plan.com_velocity(t)[:2], plan.com_acceleration(t)[:2]]
        )
        plan, ok = pg.compute_plan(t, plan, state)
        assert ok, f"QP failed at t = {t:.2f} s"
        plans.append(plan)
    return plans


def _support_centre(plan, t):
    k = plan.gait.constraint_footstep(t)
    if k < 0:
        return None, None
    f = plan.footstep(k)
    return f.xy, f.yaw


@pytest.mark.parametrize(
    "weights", [(0.0, 0.0), (1.0, 1.0), (1000.0, 1000.0), (0.0, 1000.0), (1.0, 1.0, 1000.0)]
)
def test_every_plan_satisfies_its_constraints(weights):
    """(beta, gamma) or (beta, gamma, delta)."""
    delta = weights[2] if len(weights) > 2 else None
    c = PatternGeneratorConfig(beta=weights[0], gamma=weights[1], delta=delta).validated()
    normals, offsets = reach_halfspaces(c.reach_polygon)
    hx = 0.5 * c.foot_length - c.zmp_margin
    hy = 0.5 * c.foot_width - c.zmp_margin
    rcof_bound = c.friction_coefficient / math.sqrt(2.0)
    plans = walk(c, 10.0)
    for plan in plans:
        for t in plan.sample_times()[1:]:
            centre, yaw = _support_centre(plan, t)
            z = plan.zmp(t)[:2]
            if centre is not None:
                R = np.array([[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]])
                local = R.T @ (z - centre)
                assert abs(local[0]) <= hx + TOL and abs(local[1]) <= hy + TOL, (
                    f"ZMP {z} outside footstep at {centre} (t={t:.2f}, plan {plan.start_time:.2f})"
                )
            mu = plan.rcof(t)
            assert np.all(np.abs(mu) <= rcof_bound + TOL), f"RCoF {mu} at t={t:.2f}"
        steps = [f for f in plan.footsteps if f.source != "nominal"]
        for prev, f in itertools.pairwise(steps):
            rel = f.xy - prev.xy
            if f.side == "right":
                rel[1] = -rel[1]
            assert np.all(normals @ rel <= offsets + TOL), f"footstep {f.index} out of reach"
    # 10 s at 0.3 m/s: the walk advanced (large weights trade speed for margins:
    # with alpha = 1 and beta = gamma = 1000 the optimum barely moves forward).
    if max(weights) < 100.0:
        assert plans[-1].com_position(10.0)[0] > 2.0


def _executed(plans):
    """Per replanning: time, ZMP, RCoF and CoM velocity at the plan's start."""
    rows = []
    for p in plans:
        t = p.start_time
        rows.append((t, p.zmp(t)[:2], p.rcof(t), p.com_velocity(t)[:2], _support_centre(p, t)[0]))
    return rows


def _peak_rcof(c):
    rows = _executed(walk(c, 8.0))
    return max(np.linalg.norm(r[2]) for r in rows)


def _mean_zmp_distance(c):
    rows = _executed(walk(c, 8.0))
    d = [np.linalg.norm(r[1] - r[4]) for r in rows if r[4] is not None and r[0] > 2.0]
    return float(np.mean(d))


def test_raising_gamma_lowers_peak_rcof():
    peaks = [
        _peak_rcof(PatternGeneratorConfig(beta=1.0, gamma=g).validated())
        for g in (0.0, 10.0, 100.0, 1000.0)
    ]
    assert all(b < a for a, b in itertools.pairwise(peaks)), peaks


def test_raising_beta_lowers_mean_zmp_distance():
    dists = [
        _mean_zmp_distance(PatternGeneratorConfig(beta=b, gamma=1.0).validated())
        for b in (0.0, 10.0, 100.0, 1000.0)
    ]
    assert all(b < a for a, b in itertools.pairwise(dists)), dists


def test_velocity_converges_without_robustness_terms():
    c = PatternGeneratorConfig(beta=0.0, gamma=0.0).validated()
    plans = walk(c, 10.0)
    # Mean forward velocity over the last two steps (one gait cycle).
    ts = np.arange(8.4, 10.0, 0.01)
    last = plans[-1]
    xs = [p.com_position(p.start_time)[0] for p in plans if p.start_time >= 8.4]
    vx = (xs[-1] - xs[0]) / (len(xs) - 1) / c.sampling_period
    assert abs(vx - 0.3) < 0.02, vx
    assert last is not None and len(ts) > 0


def _standing_feet(c: PatternGeneratorConfig) -> dict[int, Footstep]:
    half = 0.5 * c.foot_separation
    return {
        -1: Footstep(-1, "left", (0.0, half), 0.0, -math.inf, "initial"),
        0: Footstep(0, "right", (0.0, -half), 0.0, -math.inf, "initial"),
    }


def test_split_weights_default_to_the_scalar_ones():
    scalar = PatternGeneratorConfig(beta=5.0, gamma=7.0)
    split = PatternGeneratorConfig(
        beta=1.0, gamma=1.0, beta_x=5.0, beta_y=5.0, gamma_x=7.0, gamma_y=7.0
    )
    assert scalar.axis_weights(0) == scalar.axis_weights(1) == (5.0, 7.0)
    assert split.axis_weights(0) == split.axis_weights(1) == (5.0, 7.0)
    state = np.zeros((3, 2))
    state[1, 0] = 0.2
    data = [WalkingQp(c).build(1.0, state, _standing_feet(c), _gait(c)) for c in (scalar, split)]
    np.testing.assert_allclose(data[0].H, data[1].H, rtol=0, atol=0)
    np.testing.assert_allclose(data[0].g, data[1].g, rtol=0, atol=0)


def test_lateral_beta_acts_on_the_lateral_zmp_only():
    base = PatternGeneratorConfig(beta=1.0, gamma=1.0)
    lateral = PatternGeneratorConfig(beta=1.0, gamma=1.0, beta_y=1000.0)
    state = np.zeros((3, 2))
    state[1] = [0.2, 0.1]
    feet_base = _standing_feet(base)
    a = WalkingQp(base).build(1.0, state, feet_base, _gait(base))
    b = WalkingQp(lateral).build(1.0, state, feet_base, _gait(lateral))
    N = base.horizon_samples
    np.testing.assert_allclose(a.H[:N, :N], b.H[:N, :N])  # sagittal jerks untouched
    assert np.trace(b.H[N : 2 * N, N : 2 * N]) > 10 * np.trace(a.H[N : 2 * N, N : 2 * N])
    with pytest.raises(ConfigError, match="beta_y"):
        PatternGeneratorConfig(beta_y=-1.0).validate()


def test_forced_failure_is_reported_not_raised():
    c = PatternGeneratorConfig().validated()
    c.osqp.max_iter = 1
    qp = WalkingQp(c)
    feet = {
        -1: Footstep(-1, "left", (0.0, 0.095), 0.0, -math.inf, "initial"),
        0: Footstep(0, "right", (0.0, -0.095), 0.0, -math.inf, "initial"),
    }
    sol = qp.solve(0.0, np.zeros((3, 2)), feet, _gait(c))
    assert not sol.success
    assert sol.jerks is None and sol.footsteps == {}
    assert "Iteration" in sol.status or "Limit" in sol.status, sol.status


# ---------------------------------------------------------------------------
# delta: the footsteps' distance from the centre of their reach polygon


def test_reach_centre_is_the_area_centroid():
    np.testing.assert_allclose(reach_centre([[0, 0], [3, 0], [0, 3]]), [1.0, 1.0])
    np.testing.assert_allclose(reach_centre([[-1, 2], [3, 2], [3, 4], [-1, 4]]), [1.0, 3.0])
    # The default hexagon: symmetric in x, its lower (wider) part pulls the
    # centroid below the middle of its lateral range 0.15-0.30 m.
    centre = reach_centre(PatternGeneratorConfig().reach_polygon)
    assert centre[0] == pytest.approx(0.0, abs=1e-15)
    assert 0.15 < centre[1] < 0.225


def _data_and_solution(c: PatternGeneratorConfig, t_now: float = 1.0):
    state = np.zeros((3, 2))
    state[1] = [0.3, 0.05]
    qp, feet = WalkingQp(c), _standing_feet(c)
    return qp.build(t_now, state, feet, _gait(c)), qp.solve(t_now, state, feet, _gait(c))


def test_delta_zero_leaves_the_qp_as_it_was():
    """delta unset (None) and delta = 0 give the same program and solution, bit for bit;
    delta > 0 changes only the footstep part of the cost."""
    data, solutions = {}, {}
    for delta in (None, 0.0, 5.0):
        data[delta], solutions[delta] = _data_and_solution(PatternGeneratorConfig(delta=delta))
    for field in ("H", "g", "A", "lb", "ub"):
        np.testing.assert_array_equal(getattr(data[None], field), getattr(data[0.0], field))
    np.testing.assert_array_equal(solutions[None].jerks, solutions[0.0].jerks)
    for k, xy in solutions[None].footsteps.items():
        np.testing.assert_array_equal(xy, solutions[0.0].footsteps[k])
    N = PatternGeneratorConfig().horizon_samples
    feet = slice(2 * N, None)
    dH, dg = data[5.0].H - data[0.0].H, data[5.0].g - data[0.0].g
    assert np.all(dH[:, : 2 * N] == 0.0) and np.all(dH[: 2 * N] == 0.0)
    assert np.all(dg[: 2 * N] == 0.0)
    assert np.abs(dH[feet, feet]).max() > 1.0  # 2 delta per used footstep on the diagonal
    for field in ("A", "lb", "ub"):
        np.testing.assert_array_equal(getattr(data[5.0], field), getattr(data[0.0], field))


def _reach_centre_distances(c: PatternGeneratorConfig, duration: float) -> list[float]:
    """Distance (m) of every footstep decision of an open-loop walk from the centre
    of the reach polygon of its predecessor."""
    centre = reach_centre(c.reach_polygon)
    distances = []
    for plan in walk(c, duration):
        by_index = {f.index: f for f in plan.footsteps}
        for f in plan.footsteps:
            if f.source == "qp" and f.index - 1 in by_index:
                rel = f.xy - by_index[f.index - 1].xy
                if f.side == "right":
                    rel[1] = -rel[1]
                distances.append(float(np.linalg.norm(rel - centre)))
    return distances


@pytest.mark.parametrize("velocity", [[0.3, 0.0, 0.0], [0.2, 0.05, 0.0]])
def test_large_delta_moves_the_footsteps_toward_the_reach_centre(velocity):
    """At 0.3 m/s the steps are 0.24 m long (the polygon ends at 0.25 m) and as
    narrow as allowed; sideways, the left steps are wide. delta pulls each
    footstep decision toward the centre, the more the larger delta."""
    distances = {
        delta: _reach_centre_distances(
            PatternGeneratorConfig(delta=delta, desired_velocity=velocity).validated(), 8.0
        )
        for delta in (0.0, 10.0, 100.0, 1000.0)
    }
    assert len({len(d) for d in distances.values()}) == 1 and len(distances[0.0]) > 50
    means = [float(np.mean(d)) for d in distances.values()]
    assert all(b < a for a, b in itertools.pairwise(means)), means
    assert means[0] > 0.1  # off-centre without delta
    # Every decision at delta = 1000 is nearer its centre than any at delta = 0.
    assert max(distances[1000.0]) < min(distances[0.0])
    assert means[-1] < 0.1 * means[0], means


@pytest.mark.parametrize("value", [-1.0, 1000.5, math.inf, math.nan, True])
def test_delta_out_of_range_is_a_one_line_error(value):
    with pytest.raises(ConfigError) as error:
        PatternGeneratorConfig(delta=value).validate()
    message = str(error.value)
    assert message.startswith("delta must be ") and "[0, 1000]" in message, message
    assert "\n" not in message
    PatternGeneratorConfig(delta=1000.0).validate()  # the bound itself is allowed


def test_the_reach_centre_turns_with_the_feet():
    """On feet turned by 0.5 rad, a large delta puts each used footstep decision near
    its predecessor plus the mirrored centroid turned by the same yaw (at 0.7 s, just
    before the first lift-off, the first step is planned)."""
    c = PatternGeneratorConfig(delta=1000.0, desired_velocity=[0.1, 0.0, 0.0]).validated()
    yaw = 0.5
    R = np.array([[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]])
    half = 0.5 * c.foot_separation
    feet = {
        -1: Footstep(-1, "left", tuple(R @ [0.0, half]), yaw, -math.inf, "initial"),
        0: Footstep(0, "right", tuple(R @ [0.0, -half]), yaw, -math.inf, "initial"),
    }
    gait = _gait(c)
    sol = WalkingQp(c).solve(0.7, np.zeros((3, 2)), feet, gait)
    assert sol.success, sol.status
    centre = reach_centre(c.reach_polygon)
    placed = {k: f.xy for k, f in feet.items()} | sol.footsteps
    used = [k for k, u in sol.footstep_used.items() if u]
    assert used
    for k in used:
        mirrored = centre * [1.0, 1.0 if gait.footstep_side(k) == "left" else -1.0]
        miss = np.linalg.norm(placed[k] - placed[k - 1] - R @ mirrored)
        unturned = np.linalg.norm(placed[k] - placed[k - 1] - mirrored)
        assert miss < 0.02 < 0.08 < unturned, (k, miss, unturned)
