"""Bayesian optimisation of the pattern generator's weights (paper section 3).

The public names of the tuning in one place; the work is split by role:

- :mod:`rwalk_drake.tuning.config`: :class:`TuningConfig` and its YAML loader,
- :mod:`rwalk_drake.tuning.journal`: ``run.json``, ``evaluations.jsonl`` (resume),
- :mod:`rwalk_drake.tuning.optimizer`: the scikit-optimize adapter,
- :mod:`rwalk_drake.tuning.loop`: :func:`tune`,
- :mod:`rwalk_drake.tuning.report`: ``result.json`` and the figures.
"""

from rwalk_drake.tuning.config import (
    ACQ_FUNCS,
    ACQ_OPTIMIZERS,
    PAPER_DIMENSIONS,
    SCENARIOS,
    SPLIT_DIMENSIONS,
    WEIGHT_NAMES,
    TuningConfig,
    WeightDimension,
    dimensions_for,
    load_tuning_config,
)
from rwalk_drake.tuning.errors import TuningError, TuningWarning
from rwalk_drake.tuning.journal import LOG_NAME, RESULT_NAME, RUN_NAME, read_log
from rwalk_drake.tuning.loop import Objective, call_objective, default_objective, tune
from rwalk_drake.tuning.report import (
    CONVERGENCE_NAME,
    REPLAY_NAME,
    SURROGATE_NAME,
    TuningResult,
    calls_to_settle,
)

__all__ = [
    "ACQ_FUNCS",
    "ACQ_OPTIMIZERS",
    "CONVERGENCE_NAME",
    "LOG_NAME",
    "PAPER_DIMENSIONS",
    "REPLAY_NAME",
    "RESULT_NAME",
    "RUN_NAME",
    "SCENARIOS",
    "SPLIT_DIMENSIONS",
    "SURROGATE_NAME",
    "WEIGHT_NAMES",
    "Objective",
    "TuningConfig",
    "TuningError",
    "TuningResult",
    "TuningWarning",
    "WeightDimension",
    "call_objective",
    "calls_to_settle",
    "default_objective",
    "dimensions_for",
    "load_tuning_config",
    "read_log",
    "tune",
]
