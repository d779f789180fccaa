"""A warm start taken as the nominal (``IlqgSettings.warm_start_rollout = False``).

On a linear-quadratic problem the backward pass about any trajectory of the
system gives the exact optimal affine policy, so one iteration about the
previous solution, started from a different ``x0`` (a gap at knot 0), must
land on the optimum from that ``x0`` with one rollout (the line-search trial),
when that optimum costs less than the previous solution; otherwise the trial
is rejected and the previous nominal is kept.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from rwalk_drake.common.errors import ConfigError, SolverError
from rwalk_drake.ilqg import CostTerms, FunctionProblem, IlqgSettings, solve

NX, NU, HORIZON = 4, 2, 12
#: Exact Newton steps: lambda starts at 0 and its floor (never 0) is far below
#: what the comparisons resolve, so the final gains are the exact LQR gains.
TIGHT = IlqgSettings(max_iterations=50, regularisation_initial=0.0, regularisation_min=1e-14)


def lq_problem(seed: int = 3) -> tuple[FunctionProblem, dict[str, int]]:
    """A random stable-ish LQ problem; ``calls["step"]`` counts dynamics steps."""
    rng = np.random.default_rng(seed)
    a = np.eye(NX) + 0.1 * rng.normal(size=(NX, NX))
    b = 0.3 * rng.normal(size=(NX, NU))
    m = rng.normal(size=(NX, NX))
    q = m @ m.T + np.eye(NX)
    r = np.diag(rng.uniform(0.5, 2.0, size=NU))
    target = rng.normal(size=NX)
    calls = {"step": 0}
    lq_problem.target = target

    def step(x, u, k):
        calls["step"] += 1
        return a @ x + b @ u

    def running(x, u, k):
        e = x - target
        return CostTerms(
            value=0.5 * e @ q @ e + 0.5 * u @ r @ u,
            lx=q @ e,
            lxx=q,
            lu=r @ u,
            luu=r,
            lux=np.zeros((NU, NX)),
        )

    def final(x):
        e = x - target
        return CostTerms(value=2.5 * e @ e, lx=5.0 * e, lxx=5.0 * np.eye(NX))

    problem = FunctionProblem(
        NX, NU, HORIZON, 0.01, step, running, final, step_derivatives=lambda x, u, k: (a, b)
    )
    return problem, calls


def test_one_iteration_about_the_previous_solution_reaches_the_optimum_with_one_rollout():
    problem, calls = lq_problem()
    tight = TIGHT
    previous = solve(problem, np.ones(NX), np.zeros((HORIZON, NU)), tight)
    x0 = 0.5 * (previous.xs[0] + lq_problem.target)  # nearer the target: a gap at knot 0
    reference = solve(problem, x0, np.zeros((HORIZON, NU)), tight)
    assert reference.cost < previous.cost, "the premise: a better start"

    one_iteration = IlqgSettings(
        max_iterations=1, regularisation_initial=0.0, line_search_alphas=[1.0],
        regularisation_min=1e-14,
    )  # fmt: skip
    calls["step"] = 0
    taken = solve(
        problem,
        x0,
        previous.policy,
        dataclasses.replace(one_iteration, warm_start_rollout=False),
    )
    assert calls["step"] == HORIZON, "one rollout: the line-search trial only"
    np.testing.assert_allclose(taken.xs[0], x0)
    np.testing.assert_allclose(taken.us, reference.us, atol=1e-8)
    assert taken.cost == pytest.approx(reference.cost, rel=1e-10)

    # Rolled out first (the default), the same optimum, from one more rollout.
    calls["step"] = 0
    rolled = solve(problem, x0, previous.policy, one_iteration)
    assert calls["step"] >= HORIZON
    np.testing.assert_allclose(rolled.us, reference.us, atol=1e-8)


def test_a_trial_that_costs_more_than_the_warm_start_is_rejected():
    problem, _ = lq_problem()
    tight = TIGHT
    previous = solve(problem, np.ones(NX), np.zeros((HORIZON, NU)), tight)
    x0 = np.array([0.5, -1.0, 2.0, 0.3])
    reference = solve(problem, x0, np.zeros((HORIZON, NU)), tight)
    assert reference.cost > previous.cost, "the premise: a worse start"
    settings = IlqgSettings(
        max_iterations=1,
        regularisation_initial=0.0,
        line_search_alphas=[1.0],
        warm_start_rollout=False,
        regularisation_min=1e-14,
    )
    result = solve(problem, x0, previous.policy, settings)
    assert not result.diagnostics[0].accepted
    np.testing.assert_allclose(result.xs, previous.xs, atol=1e-12)
    # The gains are the new backward pass's: the exact LQR gains.
    np.testing.assert_allclose(result.policy.gains, reference.policy.gains, atol=1e-8)


def test_warm_start_rollout_must_be_a_bool():
    with pytest.raises(ConfigError, match="warm_start_rollout must be true or false"):
        IlqgSettings(warm_start_rollout="no").validate()


def test_a_warm_start_with_non_finite_states_is_refused():
    problem, _ = lq_problem()
    previous = solve(problem, np.ones(NX), np.zeros((HORIZON, NU)), IlqgSettings())
    broken = dataclasses.replace(
        previous.policy, xs=np.full_like(np.asarray(previous.policy.xs), np.nan)
    )
    with pytest.raises(SolverError, match="not finite"):
        solve(problem, np.ones(NX), broken, IlqgSettings(warm_start_rollout=False))
