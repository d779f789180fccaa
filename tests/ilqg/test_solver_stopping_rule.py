"""The solver's stopping rule and regularisation schedule on a torque-limited 2-link arm.

Far from the optimum of this reaching problem the line search often accepts
short steps that change the cost little; the solver must not take that for
convergence, and its final cost must match a tightly converged reference solve
of the same problem.
"""

from __future__ import annotations

import numpy as np
import pytest

from rwalk_drake.ilqg import IlqgResult, IlqgSettings, IlqgStatus, solve
from tests.support.ilqg_arm import HANGING, arm_problem

TIGHT = IlqgSettings(max_iterations=600, cost_tolerance=0.0, gradient_tolerance=0.0)


def failed_iterations(result: IlqgResult) -> int:
    return sum(not d.accepted for d in result.diagnostics)


def assert_converged_honestly(result: IlqgResult, settings: IlqgSettings) -> None:
    """CONVERGED only when the last backward pass says little is left to gain."""
    assert result.status is IlqgStatus.CONVERGED, result.message
    last = result.diagnostics[-1]
    assert (
        last.gradient_norm < settings.gradient_tolerance
        or last.predicted_reduction <= settings.cost_tolerance * abs(result.cost)
    ), last


@pytest.fixture(scope="module")
def reaching() -> tuple[IlqgResult, IlqgResult]:
    """The default solve and the tight reference of the 2.5 N m arm (40 knots of 0.05 s)."""
    problem = arm_problem()
    us = np.zeros((problem.horizon, 2))
    return solve(problem, HANGING, us, IlqgSettings(max_iterations=300)), solve(
        problem, HANGING, us, TIGHT
    )


def test_arm_solve_ends_at_the_reference_optimum(reaching) -> None:
    result, reference = reaching
    assert_converged_honestly(result, IlqgSettings())
    # The reference ran until no step lowered the cost at all.
    assert reference.diagnostics[-1].gradient_norm < 1e-6
    # Measured: 1.5e-8. The former rule, converging on the cost change of an
    # accepted step, stopped after a step of alpha = 1e-3 at 3.6 % above the
    # reference, with a gradient measure of 0.08 (800 times its tolerance).
    assert result.cost == pytest.approx(reference.cost, rel=1e-6)
    # Within the torque box exactly, and the box matters.
    assert np.all(np.abs(result.us) <= 2.5)
    assert np.sum(np.abs(result.us) == 2.5) >= 10


def test_a_small_cost_change_of_a_shortened_step_does_not_stop_the_solve() -> None:
    # A loose tolerance, so that short steps with a cost change below it occur
    # early: each of them would have ended the solve under the former rule.
    problem = arm_problem()
    settings = IlqgSettings(max_iterations=300, cost_tolerance=1e-3, gradient_tolerance=0.0)
    result = solve(problem, HANGING, np.zeros((problem.horizon, 2)), settings)
    assert_converged_honestly(result, settings)
    small = [
        d
        for d in result.diagnostics
        if d.accepted
        and d.step_size < 1.0
        and d.actual_reduction < settings.cost_tolerance * abs(d.cost)
        and d.predicted_reduction > settings.cost_tolerance * abs(d.cost)
    ]
    assert small, "expected a shortened step with a small cost change on this problem"
    assert result.iterations > small[0].iteration
    assert result.cost < small[0].new_cost


def test_regularisation_never_becomes_zero_and_fewer_line_searches_fail(reaching) -> None:
    # Measured failed iterations (no step accepted): 26 with the former
    # schedule (lambda dropped to exactly 0 after successes, then regrew from
    # its minimum), 8 now.
    assert failed_iterations(reaching[0]) <= 12
    for result in reaching:
        lams = [d.regularisation for d in result.diagnostics]
        assert min(lams) >= IlqgSettings().regularisation_min, min(lams)
        assert result.regularisation >= IlqgSettings().regularisation_min


def test_stopping_rule_settings_are_checked() -> None:
    from rwalk_drake.common.errors import ConfigError

    with pytest.raises(ConfigError, match="regularisation_increase_step"):
        IlqgSettings(regularisation_increase_step=0.6, regularisation_decrease_step=0.5).validate()
    with pytest.raises(ConfigError, match="regularisation_decrease_step"):
        IlqgSettings(regularisation_decrease_step=1.5).validate()


@pytest.mark.slow
def test_fewer_failed_iterations_on_a_harder_arm() -> None:
    # 2 N m, 150 knots of 0.02 s. Measured failed iterations (line searches
    # that found no step): 65 with the former schedule (lambda dropped to 0,
    # then restarted), 32 with the floor (the default), 1 with the
    # step-length rule, which however ends in another local minimum here
    # (cost 98.5 against 4.63).
    problem = arm_problem(horizon=150, dt=0.02, torque_limit=2.0, target=(1.2, 1.0))
    us = np.zeros((problem.horizon, 2))
    settings = IlqgSettings(max_iterations=400)
    result = solve(problem, HANGING, us, settings)
    assert_converged_honestly(result, settings)
    assert failed_iterations(result) <= 45
    assert min(d.regularisation for d in result.diagnostics) >= settings.regularisation_min
    step_rule = IlqgSettings(
        max_iterations=400, regularisation_decrease_step=0.5, regularisation_increase_step=0.01
    )
    other = solve(problem, HANGING, us, step_rule)
    assert_converged_honestly(other, step_rule)
    assert failed_iterations(other) <= 8
