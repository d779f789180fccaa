"""Settings of one tuning run: the searched weights, their bounds and the optimiser's options.

Load from YAML with :func:`load_tuning_config` (unknown keys are rejected),
or build a :class:`TuningConfig` and call its :meth:`~TuningConfig.validate`.
"""

# No `from __future__ import annotations`: these dataclasses load from YAML.

import dataclasses as dc
import os
from collections.abc import Sequence

from rwalk_drake.common.checks import in_range, integer_at_least, non_negative, positive
from rwalk_drake.common.errors import ConfigError
from rwalk_drake.common.weights import WEIGHTS
from rwalk_drake.experiment.scenarios import SCENARIOS  # noqa: F401  (re-exported)
from rwalk_drake.tuning.aggregates import AGGREGATES
from rwalk_drake.tuning.executors import DEFAULT_SCHEDULER_TIMEOUT, EXECUTORS

#: Weights the tuner may search: the paper's (beta, gamma), or its future work
#: with each split into sagittal (x) and lateral (y) parts.
WEIGHT_NAMES = WEIGHTS.searched
PAPER_DIMENSIONS = WEIGHTS.paper
SPLIT_DIMENSIONS = WEIGHTS.split

ACQ_FUNCS = ("gp_hedge", "EI", "PI", "LCB")
ACQ_OPTIMIZERS = ("lbfgs", "sampling")
#: How the initial points after the first are drawn (scikit-optimize's
#: ``initial_point_generator``): independently at random, or a low-discrepancy
#: design that spreads them over the space (Sobol, Halton, Hammersley, a Latin
#: hypercube).
INITIAL_DESIGNS = ("random", "sobol", "halton", "hammersly", "lhs")
#: Smoothness nu of the GP's Matern kernel (scikit-optimize's GP: 2.5): 0.5 is the
#: roughest (an exponential kernel), the values scikit-optimize has gradients for.
KERNEL_NUS = (0.5, 1.5, 2.5)
#: scikit-optimize's defaults: LCB's exploration constant and the Matern kernel's nu.
DEFAULT_ACQ_KAPPA = 1.96
DEFAULT_KERNEL_NU = 2.5
#: Coordinates of the surrogate: u = log10(1 + w) per weight, or u = w.
SEARCH_SPACES = ("log", "linear")
#: What the surrogate models: log(1 + J), min(J, cost_cap), log(1 + min(J, cost_cap)), or J.
COST_TRANSFORMS = ("log", "capped", "log_capped", "raw")
#: How the K >= 2 disturbances of a run are drawn: a Latin hypercube over the
#: scenario's ranges (one draw in each of K bands; or on the lattice that
#: includes both ends of each range, a whole-turn direction range spaced
#: evenly around the circle instead; or that lattice with draw 0 at the joint
#: worst corner), or independently.
DISTURBANCE_DRAWS = ("stratified", "ends", "corner", "independent")


@dc.dataclass
class WeightDimension:
    """One searched weight of the pattern generator.

    Args:
        name: the weight's name as the evaluator knows it, one of WEIGHT_NAMES.
        low: lower bound (same unit as the weight), >= 0.
        high: upper bound, > low, <= 1000. The first evaluation is at the upper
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
        scenario: the disturbance scenario: a name among the experiment
            configuration's scenarios (the packaged SCENARIOS, or one a file adds),
            checked by :func:`~rwalk_drake.tuning.loop.tune`.
        calls: number of evaluations (weight settings scored), >= 1 (the paper: 30).
        seed: random state of the optimiser and of the disturbances, >= 0.
            With one disturbance every evaluation gets this seed and the
            scenario's nominal disturbance; with K the disturbance seeds are
            :func:`rwalk_drake.tuning.seeds.tuning_seeds` of it.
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
        alpha: the fixed CoM velocity weight handed to every evaluation ((m/s)^-2).
        dimensions: the searched weights and their bounds; the default is the
            paper's beta, gamma in [0, 1000].
        initial_points: evaluations before the surrogate is used, counting the
            first one at the upper bounds (the rest drawn by ``initial_design``), >= 1.
        initial_design: how the initial points after the first are drawn, one
            of INITIAL_DESIGNS: "random" (the default) draws them independently
            and uniformly in the search space; any other gives the upper bounds
            and ``initial_points - 1`` points of that design.
        acq_func: scikit-optimize's acquisition function, one of ACQ_FUNCS.
        acq_kappa: the exploration constant kappa of the lower confidence
            bound (mean - kappa * std in the surrogate's units), used by "LCB"
            and by the LCB of "gp_hedge", >= 0; scikit-optimize's 1.96 is the
            default. Smaller values explore less where the surrogate is
            unsure, such as the edges of the space.
        acq_optimizer: how the acquisition is minimised, one of ACQ_OPTIMIZERS.
        kernel_nu: the smoothness nu of the GP's Matern kernel, one of
            KERNEL_NUS; scikit-optimize's 2.5 is the default. A rougher kernel
            (1.5, 0.5) lets the modelled cost change faster between calls, as
            it does at the edge of the falls, and reverts to the mean faster
            away from them.
        search_space: the surrogate's coordinates, one of SEARCH_SPACES:
            "log" (u = log10(1 + w), the default) or "linear" (u = w, the
            paper's). Records and results are in w either way.
        cost_transform: what the surrogate models, one of COST_TRANSFORMS:
            "log" (log(1 + J), the default), "capped" (min(J, cost_cap)),
            "log_capped" (log(1 + min(J, cost_cap)): a call that fell, J of
            hundreds, is told about as much as the worst walk, so the
            surrogate sees a plateau at the falls instead of a cliff) or
            "raw" (J, the paper's).
        cost_cap: the cap of "capped" and "log_capped", in units of J, > 0.
        disturbances: K, the disturbances every weight setting is scored on,
            >= 1. 1: the scenario's nominal disturbance (the paper's setting);
            K >= 2: K disturbances drawn from the scenario's ranges with seeds
            fixed for the whole run (common random numbers), J their mean.
        disturbance_draws: how the K >= 2 disturbances are drawn, one of
            DISTURBANCE_DRAWS: "stratified" (the default: a Latin hypercube,
            :mod:`~rwalk_drake.experiment.latin_hypercube`, so that the K
            draws cover every band of each range of the scenario), "ends"
            (the same Latin hypercube with each quantity's K values evenly
            spaced over its range, both ends included, so that the draws meet
            its extremes, the worst included; a push direction over a whole
            turn gets K directions evenly around the circle), "corner" (the "ends" design
            with draw 0 at the joint worst corner: lowest friction and
            strongest pushes together) or "independent" (K independent
            uniform draws).
        aggregate: what a call scores, one of AGGREGATES
            (:mod:`~rwalk_drake.tuning.aggregates`): "mean" (the default, the
            paper's: the mean J of its K rollouts) or "cvar" (the mean of the
            ceil(cvar_fraction * K) largest J of its K rollouts, the tail
            rounded up to whole rollouts: K = 6 and 0.25 average the worst
            two). The score is the record's ``cost``: what the optimiser is
            told, what the surrogate models, and what ``best_cost`` and the
            recommendation rank.
        cvar_fraction: f of "cvar", in (0, 1] (0.25: the worst quarter; 1:
            the mean). Not used by "mean".
        confirm_candidates: after the last call, re-score this many walking
            calls of lowest surrogate mean, and the walking call of lowest J,
            on ``confirm_trials`` fresh randomised disturbances and recommend
            the one with the fewest falls, then the lowest mean J
            (:mod:`~rwalk_drake.tuning.confirmation`), >= 0. 0 (the default):
            no confirmation, the recommendation is the call of lowest
            surrogate mean. A scenario that randomises nothing is never
            confirmed (every trial would be the same rollout). Not part of
            the run's fingerprint: a finished run can be confirmed by resuming it.
        confirm_trials: fresh randomised disturbances per confirmed candidate,
            >= 1 (each costs one rollout of ``duration``).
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
    initial_design: str = "random"
    acq_func: str = "gp_hedge"
    acq_kappa: float = DEFAULT_ACQ_KAPPA
    acq_optimizer: str = "lbfgs"
    kernel_nu: float = DEFAULT_KERNEL_NU
    search_space: str = "log"
    cost_transform: str = "log"
    cost_cap: float = 100.0
    disturbances: int = 1
    disturbance_draws: str = "stratified"
    aggregate: str = "mean"
    cvar_fraction: float = 0.25
    confirm_candidates: int = 0
    confirm_trials: int = 8

    def validate(self) -> None:
        """Raises ConfigError naming the first field out of range."""
        if not (isinstance(self.scenario, str) and self.scenario):
            raise ConfigError(f"scenario must be a scenario's name; got {self.scenario!r}.")
        for name, minimum in (
            ("calls", 1),
            ("seed", 0),
            ("workers", 1),
            ("initial_points", 1),
            ("disturbances", 1),
            ("confirm_candidates", 0),
            ("confirm_trials", 1),
        ):
            integer_at_least(name, getattr(self, name), minimum)
        if self.executor not in EXECUTORS:
            raise ConfigError(
                f"Executor '{self.executor}' not known. Valid names are: {list(EXECUTORS)}"
            )
        if self.executor == "dask" and not self.scheduler:
            raise ConfigError("executor 'dask' needs a scheduler address (--scheduler).")
        if self.executor != "dask" and self.scheduler:
            raise ConfigError("a scheduler address is only used with executor 'dask'.")
        positive("scheduler_timeout", self.scheduler_timeout, "s")
        if self.duration is not None:
            positive("duration", self.duration, "s")
        positive("cost_cap", self.cost_cap)
        non_negative("acq_kappa", self.acq_kappa)
        if self.kernel_nu not in KERNEL_NUS:
            raise ConfigError(
                f"kernel_nu {self.kernel_nu!r} not known. Valid values are: {list(KERNEL_NUS)}"
            )
        WEIGHTS.check("alpha", self.alpha)
        if self.acq_func not in ACQ_FUNCS:
            raise ConfigError(
                f"acq_func '{self.acq_func}' not known. Valid names are: {list(ACQ_FUNCS)}"
            )
        if self.acq_kappa != DEFAULT_ACQ_KAPPA and self.acq_func not in ("LCB", "gp_hedge"):
            raise ConfigError(
                f"acq_kappa is used only by acq_func 'LCB' and 'gp_hedge'; "
                f"'{self.acq_func}' ignores it: leave it at {DEFAULT_ACQ_KAPPA}."
            )
        if self.acq_optimizer not in ACQ_OPTIMIZERS:
            raise ConfigError(
                f"acq_optimizer '{self.acq_optimizer}' not known. "
                f"Valid names are: {list(ACQ_OPTIMIZERS)}"
            )
        for name, value, choices in (
            ("initial_design", self.initial_design, INITIAL_DESIGNS),
            ("search_space", self.search_space, SEARCH_SPACES),
            ("cost_transform", self.cost_transform, COST_TRANSFORMS),
            ("disturbance_draws", self.disturbance_draws, DISTURBANCE_DRAWS),
            ("aggregate", self.aggregate, AGGREGATES),
        ):
            if value not in choices:
                raise ConfigError(f"{name} '{value}' not known. Valid names are: {list(choices)}")
        in_range("cvar_fraction", self.cvar_fraction, 0.0, 1.0, low_open=True)
        self._validate_dimensions()

    def _validate_dimensions(self) -> None:
        WEIGHTS.check_searched(dim.name for dim in self.dimensions)
        for dim in self.dimensions:
            WEIGHTS.check_bounds(dim.name, dim.low, dim.high)

    @property
    def names(self) -> list[str]:
        """The searched weights' names, in order."""
        return [dim.name for dim in self.dimensions]

    @property
    def initial_point(self) -> list[float]:
        """The first evaluated point: every weight at its upper bound."""
        return [float(dim.high) for dim in self.dimensions]


def load_tuning_config(path: str | os.PathLike) -> TuningConfig:
    """Reads a TuningConfig from YAML and validates it.

    Raises:
        ConfigError: the file is missing or malformed, has an unknown key or a
            value of the wrong type or out of range (one line naming it).
    """
    from rwalk_drake.experiment.yaml_loading import load_typed

    config = load_typed(TuningConfig, source=f"tuning config file '{path}'", filename=path)
    config.validate()
    return config
