"""rwalk_drake: robust humanoid walking with a LIPM pattern generator, iLQG and
Bayesian optimisation of the planner's weights, as a Drake systems diagram.

Importing the package has no process-wide effect; the ``rwalk`` command line and
the tuning's worker processes limit BLAS to one thread and quiet one Drake
warning (:func:`rwalk_drake.common.runtime.configure_process`).
"""

from rwalk_drake.common.errors import ConfigError, ModelError, PlannerError, RwalkError, SolverError

__all__ = ["ConfigError", "ModelError", "PlannerError", "RwalkError", "SolverError"]
__version__ = "0.1.0"
