"""The vectorised tracking cost equals the per-term reference on random states.

:class:`ReferenceWholeBodyCost` (tests/support/reference_tracking_cost.py) is the cost
as first written, one term and one knot at a time with Drake's angle-axis
logarithm; the vectorised :class:`WholeBodyCost` and the problem's batch
``quadratize`` must give the same values, gradients and Gauss-Newton Hessians.
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix

from rwalk_drake.control.internal_model import (
    MODEL_BACKENDS,
    WholeBodyModel,
    WholeBodyModelConfig,
    rotation_exp,
    rotation_log,
)
from rwalk_drake.control.model_backends import make_whole_body_model
from rwalk_drake.control.tracking_cost import (
    RESIDUAL_BLOCKS,
    RESIDUAL_ROWS,
    WholeBodyCost,
    WholeBodyCostConfig,
)
from rwalk_drake.control.whole_body_problem import (
    KnotValueMemo,
    LinearizationCache,
    RelinearizationConfig,
    WholeBodyProblem,
)
from rwalk_drake.ilqg import CostTerms
from tests.support.reference_tracking_cost import ReferenceWholeBodyCost
from tests.support.reference_tracking_cost import rotation_log as drake_rotation_log

HORIZON = 6
DT = 0.01


class SwingingReference:
    """A reference that moves: CoM drifting, right foot in swing from 0.02 s to
    0.05 s, feet turned by different yaws (so the torso heading is midway)."""

    def com_position(self, t: float) -> np.ndarray:
        return np.array([0.02 + 0.3 * t, 0.01 * math.sin(10 * t), 0.78])

    def com_velocity(self, t: float) -> np.ndarray:
        return np.array([0.3, 0.1 * math.cos(10 * t), 0.0])

    def foot_pose(self, side: str, t: float) -> RigidTransform:
        if side == "left":
            return RigidTransform(RotationMatrix.MakeZRotation(0.1), [0.0, 0.1, 0.0])
        lift = 0.05 * max(0.0, math.sin(math.pi * (t - 0.02) / 0.03)) if 0.02 < t < 0.05 else 0.0
        return RigidTransform(RotationMatrix.MakeZRotation(-0.2 + t), [0.1 * t, -0.1, lift])

    def contact(self, side: str, t: float) -> bool:
        return side == "left" or not (0.02 < t < 0.05)


@pytest.fixture(scope="module", params=MODEL_BACKENDS)
def model(request) -> WholeBodyModel:
    """The internal model of each backend: the cost and the problem see one interface."""
    return make_whole_body_model(WholeBodyModelConfig(backend=request.param))


@pytest.fixture(scope="module")
def costs(model):
    config = WholeBodyCostConfig()
    nominal = model.humanoid.actuated_positions(model.humanoid.standing_positions())
    return WholeBodyCost(model, config, nominal), ReferenceWholeBodyCost(model, config, nominal)


def random_states(model, n, seed):
    rng = np.random.default_rng(seed)
    x = np.concatenate([model.humanoid.standing_positions(), np.zeros(model.nv)])
    dx = [
        np.concatenate([0.2 * rng.standard_normal(model.nv), 0.5 * rng.standard_normal(model.nv)])
        for _ in range(n)
    ]
    us = 20.0 * rng.standard_normal((n, model.nu))
    return np.array([model.integrate(x, d) for d in dx]), us


def one_knot(cost: WholeBodyCost, x, u, reference, t: float) -> CostTerms:
    """The cost terms of one knot at ``t`` (a final one if ``u`` is None), by the
    public path the problem takes: targets, derivatives, control terms."""
    targets = cost.targets(reference, [t], [u is None])
    controls = np.zeros((0, 0)) if u is None else np.asarray(u, dtype=float)[None]
    values, lx, lxx = cost.derivatives(
        [cost.model.kinematics(x, jacobian=True)], x[None], controls, targets
    )
    if u is None:
        return CostTerms(value=float(values[0]), lx=lx[0], lxx=lxx[0])
    lu, luu, lux = cost.control_terms(np.asarray(u, dtype=float))
    return CostTerms(value=float(values[0]), lx=lx[0], lxx=lxx[0], lu=lu, luu=luu, lux=lux)


def one_knot_value(cost: WholeBodyCost, x, u, reference, t: float) -> float:
    """The value alone of one knot at ``t`` (final if ``u`` is None), as the line search has it."""
    targets = cost.targets(reference, [t], [u is None])
    return cost.value(cost.model.kinematics(x, jacobian=False), x, u, targets, 0)


def assert_terms_equal(new, old, label):
    scale = max(abs(old.value), 1.0)
    assert new.value == pytest.approx(old.value, rel=1e-12, abs=1e-12 * scale), label
    for name in ("lx", "lxx", "lu", "luu", "lux"):
        a, b = getattr(new, name), getattr(old, name)
        if b is None:
            assert a is None, f"{label}: {name}"
            continue
        tolerance = 1e-11 * max(np.abs(b).max(), 1.0)
        np.testing.assert_allclose(a, b, rtol=0, atol=tolerance, err_msg=f"{label}: {name}")


@pytest.mark.parametrize("t", [0.0, 0.03])
def test_one_knot_matches_the_per_term_reference(model, costs, t):
    new, old = costs
    reference = SwingingReference()
    xs, us = random_states(model, 4, seed=int(100 * t) + 3)
    for x, u in zip(xs, us, strict=True):
        assert_terms_equal(
            one_knot(new, x, u, reference, t), old.running(x, u, reference, t), f"running t={t}"
        )
        assert_terms_equal(
            one_knot(new, x, None, reference, t), old.final(x, reference, t), f"final t={t}"
        )
        assert one_knot_value(new, x, u, reference, t) == pytest.approx(
            old.running_value(x, u, reference, t), rel=1e-12
        )
        assert one_knot_value(new, x, None, reference, t) == pytest.approx(
            old.final_value(x, reference, t), rel=1e-12
        )


def test_batch_quadratize_matches_the_per_term_reference_at_every_knot(model, costs):
    new, old = costs
    reference = SwingingReference()
    problem = WholeBodyProblem(
        model, new, reference, 0.0, HORIZON, LinearizationCache(), RelinearizationConfig()
    )
    xs, us = random_states(model, HORIZON + 1, seed=7)
    us = us[:HORIZON]
    running, final = problem.quadratize(xs, us)
    assert len(running) == HORIZON
    swing_seen = False
    for k in range(HORIZON):
        t = k * DT
        swing_seen |= not reference.contact("right", t)
        assert_terms_equal(running[k], old.running(xs[k], us[k], reference, t), f"knot {k}")
        assert problem.running_cost_value(xs[k], us[k], k) == pytest.approx(
            old.running_value(xs[k], us[k], reference, t), rel=1e-12
        )
    assert swing_seen, "the horizon should contain a swing knot"
    assert_terms_equal(final, old.final(xs[HORIZON], reference, HORIZON * DT), "final")
    assert problem.final_cost_value(xs[HORIZON]) == pytest.approx(
        old.final_value(xs[HORIZON], reference, HORIZON * DT), rel=1e-12
    )


def test_contact_modes_allow_contact_at_either_end_of_a_step(model, costs):
    new, _ = costs
    reference = SwingingReference()
    problem = WholeBodyProblem(
        model, new, reference, 0.0, HORIZON, LinearizationCache(), RelinearizationConfig()
    )
    for k in range(HORIZON):
        t0, t1 = k * DT, (k + 1) * DT
        expected = tuple(
            reference.contact(side, t0) or reference.contact(side, t1) for side in ("left", "right")
        )
        assert problem.contact_mode(k) == expected


@pytest.mark.parametrize("angle", [0.0, 1e-9, 1e-5, 0.3, 2.0, math.pi - 1e-2, math.pi - 1e-6])
def test_batch_rotation_log_matches_drake_angle_axis(angle):
    rng = np.random.default_rng(int(angle * 1e3) + 11)
    axes = rng.standard_normal((5, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    R = np.array([rotation_exp(angle * a) for a in axes])
    logs = rotation_log(R)
    for i in range(5):
        np.testing.assert_allclose(logs[i], drake_rotation_log(R[i]), atol=1e-9)
        np.testing.assert_allclose(logs[i], angle * axes[i], atol=1e-9)


def test_remembered_reference_values_equal_fresh_ones_after_a_shift(costs):
    new, _ = costs
    reference = SwingingReference()
    times = [k * DT for k in range(HORIZON + 1)]
    final = [False] * HORIZON + [True]
    new.targets(reference, times, final, keys=list(range(HORIZON + 1)))
    shifted = [(k + 1) * DT for k in range(HORIZON + 1)]
    remembered = new.targets(reference, shifted, final, keys=list(range(1, HORIZON + 2)))
    fresh = new.targets(reference, shifted, final)
    for field in dataclasses.fields(fresh):
        np.testing.assert_allclose(
            getattr(remembered, field.name), getattr(fresh, field.name), rtol=1e-14, atol=1e-15
        )


# -- Jacobian library ---------------------------------------------------------


def standing_problem(model, costs, cache, t0=0.0, **relinearization):
    new, _ = costs
    reference = SwingingReference()
    return WholeBodyProblem(
        model,
        new,
        reference,
        t0,
        HORIZON,
        cache,
        RelinearizationConfig(**relinearization),
    )


def test_library_reuses_a_matching_entry_and_recomputes_a_far_knot(model, costs):
    cache = LinearizationCache()
    first = standing_problem(model, costs, cache)
    xs, us = random_states(model, HORIZON + 1, seed=5)
    us = us[:HORIZON] * 0.0
    first.force_full = True
    full = first.linearize(xs, us)
    assert cache.computed == HORIZON
    # The same nominal moved sideways by 1 m, one knot later: every knot but
    # the new last one finds an entry at distance 0 (the horizontal position
    # does not count); the last one (a state never linearised, far from the
    # library: random states) is computed.
    later = standing_problem(model, costs, cache, t0=DT, tolerance=0.3, every=1000)
    moved = xs.copy()
    moved[:, 4] += 1.0
    moved[:, 5] -= 1.0
    shifted_xs = np.vstack([moved[1:], moved[-1:]])
    shifted_us = np.vstack([us[1:], us[-1:]])
    lin = later.linearize(shifted_xs, shifted_us)
    assert cache.computed == HORIZON + 1, "one fresh Jacobian: the new last knot"
    for k in range(HORIZON - 1):
        np.testing.assert_array_equal(lin.fx[k], full.fx[k + 1])
        np.testing.assert_array_equal(lin.fu[k], full.fu[k + 1])
    # A knot far from every entry (a large velocity) is recomputed at once.
    far = shifted_xs.copy()
    far[2, model.nq :] += 5.0
    again = standing_problem(model, costs, cache, t0=DT, tolerance=0.3, every=1000)
    again.linearize(far, shifted_us)
    assert cache.computed == HORIZON + 2
    np.testing.assert_array_equal(cache.entries[1 + 2].x, far[2])


def test_relinearization_config_errors_name_the_field():
    with pytest.raises(ValueError, match=r"relinearization\.every must be an integer >= 1"):
        RelinearizationConfig(every=0).validate()
    with pytest.raises(ValueError, match=r"relinearization\.tolerance must be a finite number"):
        RelinearizationConfig(tolerance=-1.0).validate()


# -- remembered knot values -----------------------------------------------------


def test_remembered_knot_values_are_the_fresh_ones_on_the_shifted_nominal(model, costs):
    """The next problem's nominal is this one's, one knot later: its values come
    from memory for every knot but the new last one, equal to the bit."""
    new, _ = costs
    reference = SwingingReference()
    memo = KnotValueMemo()
    xs, us = random_states(model, HORIZON + 2, seed=3)
    first = WholeBodyProblem(
        model,
        new,
        reference,
        0.0,
        HORIZON,
        LinearizationCache(),
        RelinearizationConfig(),
        values=memo,
    )
    for k in range(HORIZON):
        first.running_cost_value(xs[k], us[k], k)
    first.final_cost_value(xs[HORIZON])
    assert memo.hits == 0
    plain = WholeBodyProblem(
        model, new, reference, DT, HORIZON, LinearizationCache(), RelinearizationConfig()
    )
    later = WholeBodyProblem(
        model,
        new,
        reference,
        DT,
        HORIZON,
        LinearizationCache(),
        RelinearizationConfig(),
        values=memo,
    )
    assert min(key[0] for key in memo.values) == 1, "knot 0 of the first problem is forgotten"
    for k in range(HORIZON):
        assert later.running_cost_value(xs[k + 1], us[k + 1], k) == plain.running_cost_value(
            xs[k + 1], us[k + 1], k
        )
    # Knot HORIZON - 1 of the later problem is the first one's final knot, a
    # different cost (final weights, no torque): not taken from memory.
    assert memo.hits == HORIZON - 1
    assert later.final_cost_value(xs[HORIZON + 1]) == plain.final_cost_value(xs[HORIZON + 1])
    # Another reference: nothing remembered applies.
    other = WholeBodyProblem(
        model,
        new,
        SwingingReference(),
        DT,
        HORIZON,
        LinearizationCache(),
        RelinearizationConfig(),
        values=memo,
    )
    assert memo.values == {}
    other.running_cost_value(xs[1], us[1], 0)
    assert memo.hits == HORIZON - 1


def test_kinematics_after_step_derivatives_are_those_of_the_asked_state(model):
    """step_derivatives writes the double plant's positions: the next kinematics
    query at the state set before must not take the plant's state as still set."""
    xs, us = random_states(model, 2, seed=8)
    before = model.kinematics(xs[0], jacobian=False)
    model.step_derivatives(xs[1], us[1])
    again = model.kinematics(xs[0], jacobian=False)
    np.testing.assert_array_equal(again.positions, before.positions)
    np.testing.assert_array_equal(again.com_position, before.com_position)


def test_residual_blocks_tile_the_residual_rows_in_order():
    rows = list(RESIDUAL_ROWS.values())
    assert [name for name, _ in RESIDUAL_BLOCKS] == list(RESIDUAL_ROWS)
    assert rows[0].start == 0
    assert all(a.stop == b.start for a, b in itertools.pairwise(rows))
    assert [r.stop - r.start for r in rows] == [size for _, size in RESIDUAL_BLOCKS]
    assert rows[-1].stop == 72
