"""Generic box-constrained iLQG (Tassa, Mansard, Todorov 2014) in numpy.

Usable on any discrete-time system with states on a manifold (tangent-space
derivatives). Typical use::

    from rwalk_drake.ilqg import FunctionProblem, IlqgSettings, solve

    result = solve(problem, x0, us_init, IlqgSettings(max_iterations=50))
    if not result.converged:
        ...  # result.status says why
    u = result.policy.action(x_measured, t)

As MPC, warm start from the previous solution shifted by the elapsed knots:
``solve(problem, x0, previous.policy.shifted(1), settings, linearization=...)``.
"""

from rwalk_drake.ilqg.backward_pass import BackwardPassResult, TrajectoryDerivatives, backward_pass
from rwalk_drake.ilqg.box_qp import BoxQpResult, BoxQpStatus, solve_box_qp
from rwalk_drake.ilqg.policy import IlqgPolicy
from rwalk_drake.ilqg.problem import CostTerms, FunctionProblem, IlqgProblem, Linearization
from rwalk_drake.ilqg.settings import (
    BoxQpSettings,
    IlqgSettings,
    RegularisationType,
    default_line_search_alphas,
)
from rwalk_drake.ilqg.solver import IlqgResult, IlqgStatus, IterationDiagnostics, solve
from rwalk_drake.ilqg.state_space import FunctionStateSpace, StateSpace, VectorSpace

__all__ = [
    "BackwardPassResult",
    "BoxQpResult",
    "BoxQpSettings",
    "BoxQpStatus",
    "CostTerms",
    "FunctionProblem",
    "FunctionStateSpace",
    "IlqgPolicy",
    "IlqgProblem",
    "IlqgResult",
    "IlqgSettings",
    "IlqgStatus",
    "IterationDiagnostics",
    "Linearization",
    "RegularisationType",
    "StateSpace",
    "TrajectoryDerivatives",
    "VectorSpace",
    "backward_pass",
    "default_line_search_alphas",
    "solve",
    "solve_box_qp",
]
