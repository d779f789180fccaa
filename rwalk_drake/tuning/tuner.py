"""Bayesian optimisation of the pattern generator's weights (paper section 3).

The public names of the tuning in one place; the work is split by role:

- :mod:`rwalk_drake.tuning.config`: :class:`TuningConfig` and its YAML loader,
- :mod:`rwalk_drake.tuning.journal`: ``run.json``, ``evaluations.jsonl`` (resume),
- :mod:`rwalk_drake.tuning.dispatch`: evaluation requests run on a worker,
- :mod:`rwalk_drake.tuning.service`: the evaluation service (the executor's life
  cycle), a call's weights and the requests of a run,
- :mod:`rwalk_drake.tuning.disturbances`: the K disturbances of every call,
- :mod:`rwalk_drake.tuning.aggregates`: a call's score from its K rollouts
  (the mean, or the CVaR),
- :mod:`rwalk_drake.tuning.seeds`: the disturbance seeds of tuning and trials,
- :mod:`rwalk_drake.tuning.optimizer`: the scikit-optimize adapter,
- :mod:`rwalk_drake.tuning.loop`: :func:`tune`,
- :mod:`rwalk_drake.tuning.report`: ``result.json`` and the figures,
- :mod:`rwalk_drake.tuning.recommendation`: the weights to use,
- :mod:`rwalk_drake.tuning.confirmation`: :func:`confirm`, the best calls re-scored
  on fresh disturbances.
"""

from rwalk_drake.experiment.evaluation import EvaluationRequest, Evaluator
from rwalk_drake.tuning.aggregates import AGGREGATES, aggregate_costs, cvar, record_score
from rwalk_drake.tuning.config import (
    ACQ_FUNCS,
    ACQ_OPTIMIZERS,
    COST_TRANSFORMS,
    DISTURBANCE_DRAWS,
    INITIAL_DESIGNS,
    KERNEL_NUS,
    PAPER_DIMENSIONS,
    SCENARIOS,
    SEARCH_SPACES,
    SPLIT_DIMENSIONS,
    WEIGHT_NAMES,
    TuningConfig,
    WeightDimension,
    dimensions_for,
    load_tuning_config,
)
from rwalk_drake.tuning.confirmation import CONFIRMATION_NAME, Confirmation, confirm
from rwalk_drake.tuning.dispatch import default_evaluator, run_evaluation
from rwalk_drake.tuning.disturbances import Disturbance, disturbance_plan
from rwalk_drake.tuning.errors import TuningError, TuningWarning
from rwalk_drake.tuning.journal import LOG_NAME, RESULT_NAME, RUN_NAME, read_log
from rwalk_drake.tuning.loop import tune
from rwalk_drake.tuning.recommendation import Recommendation, recommend
from rwalk_drake.tuning.report import (
    CONVERGENCE_NAME,
    RECOMMENDED_REPLAY_NAME,
    REPLAY_NAME,
    SURROGATE_NAME,
    TuningResult,
    calls_to_settle,
)
from rwalk_drake.tuning.service import EvaluationService, RequestTemplate, WeightSetting

__all__ = [
    "ACQ_FUNCS",
    "ACQ_OPTIMIZERS",
    "AGGREGATES",
    "CONFIRMATION_NAME",
    "CONVERGENCE_NAME",
    "COST_TRANSFORMS",
    "DISTURBANCE_DRAWS",
    "INITIAL_DESIGNS",
    "KERNEL_NUS",
    "LOG_NAME",
    "PAPER_DIMENSIONS",
    "RECOMMENDED_REPLAY_NAME",
    "REPLAY_NAME",
    "RESULT_NAME",
    "RUN_NAME",
    "SCENARIOS",
    "SEARCH_SPACES",
    "SPLIT_DIMENSIONS",
    "SURROGATE_NAME",
    "WEIGHT_NAMES",
    "Confirmation",
    "Disturbance",
    "EvaluationRequest",
    "EvaluationService",
    "Evaluator",
    "Recommendation",
    "RequestTemplate",
    "TuningConfig",
    "TuningError",
    "TuningResult",
    "TuningWarning",
    "WeightDimension",
    "WeightSetting",
    "aggregate_costs",
    "calls_to_settle",
    "confirm",
    "cvar",
    "default_evaluator",
    "dimensions_for",
    "disturbance_plan",
    "load_tuning_config",
    "read_log",
    "recommend",
    "record_score",
    "run_evaluation",
    "tune",
]
