"""Settings of the box-constrained iLQG solver and of its box QP.

Both are plain dataclasses with documented defaults, so they can be loaded from
YAML with ``pydrake.common.yaml.yaml_load_typed``. That loader sets fields after
construction, so nothing is checked in ``__post_init__``: call
:meth:`IlqgSettings.validate` (the solver does it on entry).

The defaults follow the reference implementation of Tassa, Mansard and Todorov,
"Control-limited differential dynamic programming", ICRA 2014.
"""

import dataclasses
import enum
import itertools
import math
from typing import Any

import numpy as np

from rwalk_drake.common.checks import in_range, integer_at_least, one_of
from rwalk_drake.common.errors import ConfigError

__all__ = ["BoxQpSettings", "IlqgSettings", "RegularisationType", "default_line_search_alphas"]


def default_line_search_alphas() -> list[float]:
    """The line-search step sizes ``10**linspace(0, -3, 11)``, from 1 down to 1e-3."""
    return [float(a) for a in 10.0 ** np.linspace(0.0, -3.0, 11)]


class RegularisationType(enum.StrEnum):
    """Where the backward pass adds the regularisation ``lambda * I``.

    Attributes:
        CONTROL: on ``Quu`` (Tassa's ``regType = 1``). Shrinks the step
            towards gradient descent in the controls; does not change the
            feedback gains' dependence on the state metric.
        STATE: on the next knot's value Hessian ``V'xx`` (Tassa's
            ``regType = 2``, in the tangent coordinates of the state). Penalises
            deviation of the *state* from the nominal, which is invariant to
            the scaling of the controls; it changes ``Quu`` and ``Qux``.
    """

    CONTROL = "control"
    STATE = "state"


def _fail(owner: str, name: str, requirement: str, value: Any) -> ConfigError:
    return ConfigError(f"{owner}.{name} {requirement}; got {value!r}.")


@dataclasses.dataclass
class BoxQpSettings:
    """Settings of the projected-Newton box QP (Tassa's ``boxQP``).

    Args:
        max_iterations: Maximum number of projected-Newton iterations.
        min_gradient: Stop when the norm of the gradient restricted to the free
            variables falls below this (units of the QP's gradient).
        min_relative_improvement: Stop when an iteration improves the objective
            by less than this fraction of its magnitude.
        step_decrease: Factor in (0, 1) by which the Armijo line search shrinks
            the step.
        min_step: The Armijo line search gives up below this step size.
        armijo: Armijo sufficient-decrease fraction in (0, 1).
        kernels: Implementation of the box QP and of the backward pass that
            calls it: ``"numba"`` (compiled on first use, cached on disk) or
            ``"numpy"`` (the reference). Both run the same operations in the
            same order with the same BLAS and LAPACK routines.
    """

    max_iterations: int = 100
    min_gradient: float = 1e-8
    min_relative_improvement: float = 1e-8
    step_decrease: float = 0.6
    min_step: float = 1e-22
    armijo: float = 0.1
    kernels: str = "numba"

    def validate(self) -> None:
        """Raise :class:`ConfigError` naming the first field out of range."""
        owner = "BoxQpSettings"
        integer_at_least(f"{owner}.max_iterations", self.max_iterations, 1)
        in_range(f"{owner}.min_gradient", self.min_gradient, low=0.0)
        in_range(f"{owner}.min_relative_improvement", self.min_relative_improvement, low=0.0)
        in_range(
            f"{owner}.step_decrease",
            self.step_decrease,
            low=0.0,
            high=1.0,
            low_open=True,
            high_open=True,
        )
        in_range(f"{owner}.min_step", self.min_step, low=0.0, high=1.0, low_open=True)
        in_range(f"{owner}.armijo", self.armijo, low=0.0, high=1.0, low_open=True, high_open=True)
        one_of(f"{owner}.kernels", self.kernels, ["numba", "numpy"])


@dataclasses.dataclass
class IlqgSettings:
    """Settings of the box-constrained iLQG solver.

    Args:
        max_iterations: Maximum number of iLQG iterations (backward pass plus
            line search). For MPC, one or a few iterations per control period.
        regularisation_initial: Regularisation ``lambda`` of the first
            backward pass (dimensionless multiple of the identity added to
            ``Quu`` or ``V'xx``, see ``regularisation_type``). For MPC, pass
            the previous solve's ``IlqgResult.regularisation`` here. Zero makes
            the first iteration an exact (Riccati) Newton step; the schedule
            never returns to zero.
        regularisation_min: Floor of the schedule (> 0): a shrinking
            regularisation stops here, a growing one starts from at least this.
        regularisation_max: The solve gives up (status ``regularisation_cap``)
            when the regularisation would exceed this.
        regularisation_growth: Base factor ``f`` (> 1) of Tassa's quadratic
            schedule: after a failure ``d = max(d f, f); lambda = max(lambda
            d, regularisation_min)``, after a success ``d = min(d / f, 1 / f);
            lambda = max(lambda d, regularisation_min)``, starting from
            ``d = 1``.
        regularisation_type: ``"control"`` (on ``Quu``) or ``"state"`` (on
            ``V'xx``); see :class:`RegularisationType`.
        line_search_alphas: Step sizes tried by the forward pass, strictly
            decreasing, in (0, 1].
        acceptance_ratio: A step is accepted when actual / expected cost
            reduction exceeds this, in [0, 1). With 0 (Tassa's default) any
            step that lowers the cost is accepted.
        cost_tolerance: Converged when the reduction that the backward pass
            predicts for the *full* step (``alpha = 1``) is at most this
            fraction of the cost's magnitude (dimensionless), while the
            regularisation is below ``gradient_check_regularisation``. The
            cost change of an accepted, possibly shortened, step is not a
            convergence test. 0 turns this test off.
        gradient_tolerance: Converged when the gradient measure
            ``mean_k max_i |k_i| / (|u_i| + 1)`` (dimensionless) of the box-QP
            step ``k`` (zero in the controls held at their bounds) falls below
            this while the regularisation is below
            ``gradient_check_regularisation``. 0 turns this test off.
        gradient_check_regularisation: Both convergence tests apply only when
            the regularisation is below this, because a large regularisation
            shortens ``k`` and its predicted reduction artificially. Set it
            above ``regularisation_min``, or the solve cannot converge.
        regularisation_decrease_step: An accepted step shrinks the
            regularisation only when its ``alpha`` is at least this, in
            [0, 1]. 0 (Tassa's rule): every accepted step does.
        regularisation_increase_step: An accepted step with ``alpha`` below
            this grows the regularisation (Crocoddyl's ``th_stepinc``), in
            [0, 1]. 0 (the default): never. With 0.5 and 0.01 (Crocoddyl's
            values) the torque-limited arms of the tests fail far fewer line
            searches (65 -> 1 on one of them), but may end in another local
            minimum, better or worse.
        box_qp: Settings of the per-knot box QP.
        warm_start_rollout: With an :class:`IlqgPolicy` warm start, roll it
            out from ``x0`` to get the first nominal (True). False takes the
            policy's own states and controls as the first nominal, one rollout
            fewer per solve (a real-time iteration scheme): the nominal then
            starts at the policy's ``xs[0]``, not at ``x0``, the first backward
            pass's feedback closes that gap, and the first line search accepts
            the first trial that costs less than the nominal, whatever the
            predicted reduction (the prediction does not see the gap).
    """

    max_iterations: int = 100
    regularisation_initial: float = 1.0
    regularisation_min: float = 1e-6
    regularisation_max: float = 1e10
    regularisation_growth: float = 1.6
    regularisation_type: str = RegularisationType.CONTROL.value
    line_search_alphas: list[float] = dataclasses.field(default_factory=default_line_search_alphas)
    acceptance_ratio: float = 0.0
    cost_tolerance: float = 1e-7
    gradient_tolerance: float = 1e-4
    gradient_check_regularisation: float = 1e-5
    regularisation_decrease_step: float = 0.0
    regularisation_increase_step: float = 0.0
    box_qp: BoxQpSettings = dataclasses.field(default_factory=BoxQpSettings)
    warm_start_rollout: bool = True

    def validate(self) -> None:
        """Raise :class:`ConfigError` naming the first field out of range."""
        owner = "IlqgSettings"
        integer_at_least(f"{owner}.max_iterations", self.max_iterations, 1)
        in_range(f"{owner}.regularisation_min", self.regularisation_min, low=0.0, low_open=True)
        in_range(f"{owner}.regularisation_max", self.regularisation_max, low=0.0, low_open=True)
        if self.regularisation_max <= self.regularisation_min:
            raise ConfigError(
                f"{owner}.regularisation_max ({self.regularisation_max!r}) must exceed "
                f"regularisation_min ({self.regularisation_min!r})"
            )
        in_range(
            f"{owner}.regularisation_initial",
            self.regularisation_initial,
            low=0.0,
            high=float(self.regularisation_max),
        )
        in_range(
            f"{owner}.regularisation_growth", self.regularisation_growth, low=1.0, low_open=True
        )
        one_of(
            f"{owner}.regularisation_type",
            self.regularisation_type,
            [t.value for t in RegularisationType],
        )
        alphas = self.line_search_alphas
        try:
            values = [float(a) for a in alphas]
        except (TypeError, ValueError):
            raise _fail(owner, "line_search_alphas", "must be a list of numbers", alphas) from None
        if not values:
            raise _fail(owner, "line_search_alphas", "must not be empty", alphas)
        if not all(math.isfinite(a) and 0.0 < a <= 1.0 for a in values):
            raise _fail(owner, "line_search_alphas", "must all lie in (0, 1]", alphas)
        if any(b >= a for a, b in itertools.pairwise(values)):
            raise _fail(owner, "line_search_alphas", "must be strictly decreasing", alphas)
        in_range(
            f"{owner}.acceptance_ratio", self.acceptance_ratio, low=0.0, high=1.0, high_open=True
        )
        in_range(f"{owner}.cost_tolerance", self.cost_tolerance, low=0.0)
        in_range(f"{owner}.gradient_tolerance", self.gradient_tolerance, low=0.0)
        in_range(
            f"{owner}.gradient_check_regularisation", self.gradient_check_regularisation, low=0.0
        )
        in_range(
            f"{owner}.regularisation_decrease_step",
            self.regularisation_decrease_step,
            low=0.0,
            high=1.0,
        )
        in_range(
            f"{owner}.regularisation_increase_step",
            self.regularisation_increase_step,
            low=0.0,
            high=1.0,
        )
        if self.regularisation_increase_step > self.regularisation_decrease_step:
            raise ConfigError(
                f"{owner}.regularisation_increase_step ({self.regularisation_increase_step!r}) "
                f"must not exceed regularisation_decrease_step "
                f"({self.regularisation_decrease_step!r})"
            )
        if not isinstance(self.warm_start_rollout, bool):
            raise _fail(
                owner, "warm_start_rollout", "must be true or false", self.warm_start_rollout
            )
        if not isinstance(self.box_qp, BoxQpSettings):
            raise _fail(owner, "box_qp", "must be a BoxQpSettings", self.box_qp)
        self.box_qp.validate()
