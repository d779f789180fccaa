"""rwalk_drake: robust humanoid walking with a LIPM pattern generator, iLQG and
Bayesian optimisation of the planner's weights, as a Drake systems diagram."""

import numpy
import scipy.linalg
from threadpoolctl import threadpool_limits

from rwalk_drake.common.errors import ConfigError, ModelError, PlannerError, RwalkError, SolverError

__all__ = ["ConfigError", "ModelError", "PlannerError", "RwalkError", "SolverError"]
__version__ = "0.1.0"

# The solvers here work on small matrices (tens of rows), where a multithreaded
# BLAS only adds synchronisation: on this project's 2-core target a threaded
# Cholesky solve measured 0.6-2.7 ms against 16 us single-threaded. Parallelism
# comes from processes (rollouts in the tuning), not from BLAS threads.
# numpy's and scipy's BLAS are loaded above, so the limit reaches both.
_BLAS_LIMITS = threadpool_limits(limits=1, user_api="blas")
del numpy, scipy
