"""Settings of one tuning run: the searched weights, their bounds and the optimiser's options.

Load from YAML with :func:`load_tuning_config` (unknown keys are rejected),
or build a :class:`TuningConfig` and call its :meth:`~TuningConfig.validate`.
"""

# No `from __future__ import annotations`: these dataclasses load from YAML.

import dataclasses as dc
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from rwalk_drake.common.errors import ConfigError
from rwalk_drake.planning.config import MAX_WEIGHT, WEIGHT_BOUND
from rwalk_drake.tuning.executors import DEFAULT_SCHEDULER_TIMEOUT, EXECUTORS

SCENARIOS = ("none", "push", "friction", "push_friction")

#: Weights the tuner may search: the paper's (beta, gamma), or its future work
#: with each split into sagittal (x) and lateral (y) parts.
WEIGHT_NAMES = ("beta", "gamma", "beta_x", "beta_y", "gamma_x", "gamma_y")
PAPER_DIMENSIONS = ("beta", "gamma")
SPLIT_DIMENSIONS = ("beta_x", "beta_y", "gamma_x", "gamma_y")

ACQ_FUNCS = ("gp_hedge", "EI", "PI", "LCB")
ACQ_OPTIMIZERS = ("lbfgs", "sampling")


@dc.dataclass
class WeightDimension:
    """One searched weight of the pattern generator.

    Args:
        name: the weight's name as the objective knows it, one of WEIGHT_NAMES.
        low: lower bound (same unit as the weight), >= 0.
        high: upper bound, > low, <= 1e6. The first evaluation is at the upper
            bound of every dimension (the paper: 1000).
    """

    name: str = "beta"
    low: float = 0.0
    high: float = 1000.0


def dimensions_for(names: Sequence[str], low: float = 0.0, high: float = 1000.0) -> list:
    """WeightDimensions over [low, high] for the given names (e.g. SPLIT_DIMENSIONS)."""
    return [WeightDimension(name=name, low=low, high=high) for name in names]


def _paper_dimensions() -> list[WeightDimension]:
    return dimensions_for(PAPER_DIMENSIONS)


@dc.dataclass
class TuningConfig:
    """Settings of one tuning run. Call :meth:`validate` after loading from YAML.

    Args:
        scenario: the disturbance scenario, one of SCENARIOS.
        calls: number of evaluations of the objective, >= 1 (the paper: 30).
        seed: random state of the optimiser, and the seed handed to every
            evaluation (the tuning's rollouts use the nominal disturbance, so
            it only matters to a randomised objective), >= 0.
        workers: points evaluated at once (the batch size of ``ask``), >= 1;
            with the local executor also the number of processes. The default,
            2, fits the 2-core machines this project targets; it is a fixed
            number (not the core count) because the history depends on it.
        executor: "local" (processes on this machine) or "dask" (a cluster).
        scheduler: the Dask scheduler's address, e.g. "tcp://host:8786" (dask only).
        scheduler_timeout: seconds to wait for the Dask scheduler, > 0.
        duration: simulated walking time of each evaluation, s, > 0 (5 s by
            default: both pushes of the push scenarios and 1.5 s after the
            second; a 5 s rollout costs about 30-40 s of wall time here);
            None: the walking configuration's own (10 s).
        alpha: the fixed CoM velocity weight handed to the objective ((m/s)^-2).
        dimensions: the searched weights and their bounds; the default is the
            paper's beta, gamma in [0, 1000].
        initial_points: evaluations before the surrogate is used, counting the
            first one at the upper bounds (the rest are random), >= 1.
        acq_func: scikit-optimize's acquisition function, one of ACQ_FUNCS.
        acq_optimizer: how the acquisition is minimised, one of ACQ_OPTIMIZERS.
        config_file: a YAML file handed to the objective (the walking
            configuration), or None for its defaults.
    """

    scenario: str = "none"
    calls: int = 30
    seed: int = 0
    workers: int = 2
    executor: str = "local"
    scheduler: str = ""
    scheduler_timeout: float = DEFAULT_SCHEDULER_TIMEOUT
    duration: float | None = 5.0
    alpha: float = 1.0
    dimensions: list[WeightDimension] = dc.field(default_factory=_paper_dimensions)
    initial_points: int = 6
    acq_func: str = "gp_hedge"
    acq_optimizer: str = "lbfgs"
    config_file: str | None = None

    def validate(self) -> None:
        """Raises ConfigError naming the first field out of range."""
        if self.scenario not in SCENARIOS:
            raise ConfigError(
                f"Scenario '{self.scenario}' not known. Valid names are: {list(SCENARIOS)}"
            )
        _integer("calls", self.calls, 1)
        _integer("seed", self.seed, 0)
        _integer("workers", self.workers, 1)
        _integer("initial_points", self.initial_points, 1)
        if self.executor not in EXECUTORS:
            raise ConfigError(
                f"Executor '{self.executor}' not known. Valid names are: {list(EXECUTORS)}"
            )
        if self.executor == "dask" and not self.scheduler:
            raise ConfigError("executor 'dask' needs a scheduler address (--scheduler).")
        if self.executor != "dask" and self.scheduler:
            raise ConfigError("a scheduler address is only used with executor 'dask'.")
        for name in ("scheduler_timeout", "duration"):
            value = getattr(self, name)
            if name == "duration" and value is None:
                continue
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ConfigError(f"{name} must be a positive number; got {value!r}.")
        if not (math.isfinite(self.alpha) and 0.0 <= self.alpha <= MAX_WEIGHT):
            raise ConfigError(f"alpha must be in [0, {MAX_WEIGHT:g}]; got {self.alpha!r}.")
        if self.acq_func not in ACQ_FUNCS:
            raise ConfigError(
                f"acq_func '{self.acq_func}' not known. Valid names are: {list(ACQ_FUNCS)}"
            )
        if self.acq_optimizer not in ACQ_OPTIMIZERS:
            raise ConfigError(
                f"acq_optimizer '{self.acq_optimizer}' not known. "
                f"Valid names are: {list(ACQ_OPTIMIZERS)}"
            )
        self._validate_dimensions()

    def _validate_dimensions(self) -> None:
        if not self.dimensions:
            raise ConfigError("dimensions must name at least one weight.")
        names = [dim.name for dim in self.dimensions]
        for dim in self.dimensions:
            if dim.name not in WEIGHT_NAMES:
                raise ConfigError(
                    f"Weight '{dim.name}' not known. Valid names are: {list(WEIGHT_NAMES)}"
                )
            if names.count(dim.name) > 1:
                raise ConfigError(f"weight '{dim.name}' appears twice in dimensions.")
            for part in ("x", "y"):
                if dim.name in ("beta", "gamma") and f"{dim.name}_{part}" in names:
                    raise ConfigError(
                        f"weights '{dim.name}' and '{dim.name}_{part}' cannot both be "
                        "searched (the split weights replace the plain one)."
                    )
            if not (math.isfinite(dim.low) and math.isfinite(dim.high)):
                raise ConfigError(
                    f"bounds of '{dim.name}' must be finite; got {dim.low!r}, {dim.high!r}."
                )
            if dim.low >= dim.high:
                raise ConfigError(
                    f"bounds of '{dim.name}' are reversed or empty: low {dim.low:g} >= "
                    f"high {dim.high:g}."
                )
            if dim.low < 0.0 or dim.high > WEIGHT_BOUND:
                raise ConfigError(
                    f"bounds of '{dim.name}' must lie in [0, {WEIGHT_BOUND:g}]; got "
                    f"[{dim.low:g}, {dim.high:g}]."
                )

    @property
    def names(self) -> list[str]:
        """The searched weights' names, in order."""
        return [dim.name for dim in self.dimensions]

    @property
    def initial_point(self) -> list[float]:
        """The first evaluated point: every weight at its upper bound."""
        return [float(dim.high) for dim in self.dimensions]


def _integer(name: str, value: Any, minimum: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int | float) or int(value) != value:
        raise ConfigError(f"{name} must be an integer >= {minimum}; got {value!r}.")
    if value < minimum:
        raise ConfigError(f"{name} must be an integer >= {minimum}; got {value!r}.")


def load_tuning_config(path: str | os.PathLike) -> TuningConfig:
    """Reads a TuningConfig from YAML (unknown keys are rejected) and validates it."""
    from pydrake.common.yaml import yaml_load_typed

    try:
        text = Path(path).read_text()
    except OSError as err:
        raise ConfigError(f"cannot read the tuning configuration '{path}': {err}") from None
    try:
        config = yaml_load_typed(schema=TuningConfig, data=text)
    except RuntimeError as err:
        raise ConfigError(f"{path}: {err}") from None
    config.validate()
    return config
