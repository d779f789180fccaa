"""rwalk_drake: robust humanoid walking with a LIPM pattern generator, iLQG and
Bayesian optimisation of the planner's weights, as a Drake systems diagram."""

from rwalk_drake.errors import ConfigError, ModelError, PlannerError, RwalkError, SolverError

__all__ = ["ConfigError", "ModelError", "PlannerError", "RwalkError", "SolverError"]
__version__ = "0.1.0"
