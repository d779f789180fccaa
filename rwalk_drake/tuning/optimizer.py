"""The optimiser adapter: the only module that imports scikit-optimize.

:class:`WeightOptimizer` wraps a Gaussian-process ``skopt.Optimizer`` and
speaks the caller's units: it proposes weights and is told costs J, while the
surrogate works in

- the search space ``u = log10(1 + w)`` of each weight (``search_space:
  log``, the default; ``linear``: u = w). The optima of the walking cost lie
  at weights of 0-100 while the range is [0, 1000]: in the linear space 90% of
  the volume lies above 100, in the log space a third;
- a transform of J (``cost_transform``): ``log`` models log(1 + J), ``capped``
  models min(J, cost_cap), ``log_capped`` models log(1 + min(J, cost_cap)),
  ``raw`` models J. A fall costs 700-900 and a walk 5-50, so on raw J the
  walking basin is one flat valley to the surrogate; with the cap (100 by
  default) a fall is told as little more than the worst walk.

Why these defaults: on an analytic stand-in of the walking cost (a valley of
J = 5 at w = 5 in log10(1 + w), falls costing 800 far from it;
``examples/tuner_benchmark.py --evaluator valley``, docs/tuner_benchmark_valley.md)
the median best J after 30 calls over 3 seeds was 5.00 for log space and
log J, 5.11 with capped J, 6.58 with raw J, and 10.8 for the paper's linear
space and raw J. log(1 + J) needs no cap to choose; the benchmark on the
walk itself is ``examples/tuner_benchmark.py``.

The GP is scikit-optimize's default for ``base_estimator="GP"``: a Matern
kernel (smoothness nu 2.5, or ``kernel_nu``) times a constant, normalised
targets and a learnt white-noise term (``noise="gaussian"``), so repeated or
noisy costs do not force the surrogate through every point.

Once the search has converged, scikit-optimize's acquisition keeps proposing
points it has already evaluated; it then takes a random point instead and
warns each time ("The objective has been evaluated at point ... before,
using random point ..."). :meth:`WeightOptimizer.ask` keeps that warning to
itself and counts it (:attr:`WeightOptimizer.repeats`), so the tuning can say
it once in its own words; the points asked are the same.
"""

import dataclasses
import math
import warnings
from collections.abc import Callable, Sequence

import numpy as np

from rwalk_drake.tuning.config import DEFAULT_KERNEL_NU, TuningConfig

#: How scikit-optimize's warning about a point proposed again begins.
REPEATED_POINT = "The objective has been evaluated at point"
#: How scikit-optimize's warning that a Sobol design of other than 2^k points is
#: unbalanced begins. It is left out: the design's size is set in the
#: configuration, and each copy the constant liar makes of the optimiser draws
#: the design again (and discards it for the original's), so the warning would
#: repeat every batch.
SOBOL_BALANCE = "The balance properties of Sobol' points"


def to_search(config: TuningConfig, weights: Sequence[float]) -> list[float]:
    """Weights (one per dimension) in the surrogate's coordinates u."""
    if config.search_space == "linear":
        return [float(w) for w in weights]
    return [math.log10(1.0 + float(w)) for w in weights]


def from_search(config: TuningConfig, point: Sequence[float]) -> list[float]:
    """The surrogate's coordinates u back to weights, clipped to the bounds."""
    weights = [float(u) for u in point]
    if config.search_space == "log":
        weights = [10.0**u - 1.0 for u in weights]
    return [
        min(max(w, float(d.low)), float(d.high))
        for w, d in zip(weights, config.dimensions, strict=True)
    ]


def transform_cost(config: TuningConfig, cost: float) -> float:
    """The value the surrogate models for a cost J (see the module's docstring)."""
    if config.cost_transform == "log":
        return math.log1p(max(float(cost), 0.0))
    if config.cost_transform == "log_capped":
        return math.log1p(min(max(float(cost), 0.0), float(config.cost_cap)))
    if config.cost_transform == "capped":
        return min(float(cost), float(config.cost_cap))
    return float(cost)


def untransform_cost(config: TuningConfig, value: np.ndarray) -> np.ndarray:
    """The inverse of :func:`transform_cost` (for the surrogate's figure), in units of J
    (below the cap of "capped" and "log_capped")."""
    value = np.asarray(value, dtype=float)
    return np.expm1(value) if config.cost_transform in ("log", "log_capped") else value


def _design(config: TuningConfig):
    """scikit-optimize's ``initial_point_generator`` for ``config.initial_design``.

    "random" is scikit-optimize's own (the first point, the upper bounds, is
    then added to the random ones by :meth:`WeightOptimizer.ask`, as every run
    did before a design could be chosen). Any other design is one whose first
    point is the upper bounds, the rest drawn by that design: the upper bounds
    are then one of the design's points, and every other point of it is asked,
    whatever the batch size.
    """
    if config.initial_design == "random":
        return "random"
    from skopt.sampler import InitialPointGenerator
    from skopt.utils import cook_initial_point_generator

    class UpperBoundsFirst(InitialPointGenerator):
        def __init__(self) -> None:
            self.inner = cook_initial_point_generator(config.initial_design)
            self.upper = [float(u) for u in to_search(config, config.initial_point)]

        def generate(self, dimensions, n_samples, random_state=None):
            rest = []
            if n_samples > 1:
                rest = self.inner.generate(dimensions, n_samples - 1, random_state)
            return [list(self.upper), *(list(point) for point in rest)]

    return UpperBoundsFirst()


class WeightOptimizer:
    """Batches of weights to evaluate, from a GP surrogate of the (transformed) cost.

    Args:
        config: the run's settings (dimensions, search space, cost transform,
            acquisition, initial points and their design, seed).
        n_initial_points: evaluations before the surrogate is used
            (default: ``config.initial_points``).
    """

    def __init__(self, config: TuningConfig, n_initial_points: int | None = None) -> None:
        from skopt import Optimizer
        from skopt.space import Real

        self._config = config
        #: How many asked points scikit-optimize replaced by a random one
        #: because its acquisition proposed an evaluated point again.
        self.repeats = 0
        space = []
        for d in config.dimensions:
            low, high = to_search(config, [d.low, d.high])
            space.append(Real(low, high, name=d.name))
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=SOBOL_BALANCE)
            self._optimizer = Optimizer(
                space,
                base_estimator="GP",
                n_initial_points=(
                    config.initial_points if n_initial_points is None else n_initial_points
                ),
                initial_point_generator=_design(config),
                acq_func=config.acq_func,
                acq_func_kwargs={"kappa": float(config.acq_kappa)},
                acq_optimizer=config.acq_optimizer,
                random_state=int(config.seed),
            )
        if float(config.kernel_nu) != DEFAULT_KERNEL_NU:
            # scikit-optimize's GP is a constant times a Matern kernel (k2), nu 2.5;
            # set on the built estimator, the run's random draws stay those of the default.
            self._optimizer.base_estimator_.set_params(kernel__k2__nu=float(config.kernel_nu))

    def ask(self, batch: int, size: int) -> list[list[float]]:
        """The weights of batch ``batch`` (0-based): the upper bounds first, then
        ``ask(n_points=...)`` (constant liar)."""
        points: list[list[float]] = []
        random = self._config.initial_design == "random"
        if batch == 0 and random:
            points.append(self._config.initial_point)
            size -= 1
        if size > 0:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                asked = self._optimizer.ask(n_points=size)
            for warning in caught:
                if str(warning.message).startswith(REPEATED_POINT):
                    self.repeats += 1
                elif not str(warning.message).startswith(SOBOL_BALANCE):
                    warnings.warn_explicit(
                        warning.message, warning.category, warning.filename, warning.lineno
                    )
            points += [from_search(self._config, x) for x in asked]
        if batch == 0 and not random:
            # The design's first point is the upper bounds, in u: give them exactly in w.
            points[0] = self._config.initial_point
        return points

    def tell(self, weights: Sequence[Sequence[float]], costs: Sequence[float]) -> None:
        """Tells the surrogate the costs J of a batch of weights (in submission order)."""
        self._optimizer.tell(
            [to_search(self._config, w) for w in weights],
            [transform_cost(self._config, c) for c in costs],
        )

    def mean(self) -> Callable[[np.ndarray], np.ndarray] | None:
        """Points (n, d) in weight units to the surrogate's mean cost J (n,); None before a fit."""
        if not self._optimizer.models:
            return None
        model = self._optimizer.models[-1]
        space = self._optimizer.space
        config = self._config

        def mean(points: np.ndarray) -> np.ndarray:
            points = np.atleast_2d(np.asarray(points, dtype=float))
            u = [to_search(config, p) for p in points]
            return untransform_cost(config, model.predict(space.transform(u)))

        return mean


def _fitted(config: TuningConfig, history: Sequence[dict]) -> WeightOptimizer:
    """A WeightOptimizer whose GP is fitted afresh on the whole history."""
    optimizer = WeightOptimizer(config, n_initial_points=1)
    optimizer.tell(
        [[float(r[name]) for name in config.names] for r in history],
        [float(r["cost"]) for r in history],
    )
    return optimizer


def surrogate_mean(
    config: TuningConfig, history: Sequence[dict]
) -> Callable[[np.ndarray], np.ndarray]:
    """A function mapping points (n, d) in weight units to the surrogate's mean cost (n,).

    The GP is fitted afresh on the whole history with the run's settings and
    seed, so the same journal gives the same surrogate, resumed run or not.
    """
    return _fitted(config, history).mean()


@dataclasses.dataclass(frozen=True, eq=False)
class SurrogateAt:
    """What the surrogate of a history says at some points.

    Attributes:
        config: the settings it was fitted with (its cost transform reads ``mean``).
        mean: the GP's mean of the modelled cost mapped back to J, (n,): under
            the default log(1 + J), expm1 of the mean of log(1 + J), a median of
            J rather than its mean.
        low: J at the modelled cost's mean less one standard deviation, (n,);
            under log(1 + J) the band is a factor on 1 + J, not a difference.
        high: J at the modelled cost's mean plus one standard deviation, (n,).
        length_scales: the fitted kernel's length scale of each weight, in the
            surrogate's coordinates u (for the log space, decades of 1 + w).
        modelled_mean: the GP's mean of the modelled cost, (n,).
        modelled_std: the GP's standard deviation of the modelled cost, (n,).
    """

    config: TuningConfig
    mean: np.ndarray
    low: np.ndarray
    high: np.ndarray
    length_scales: dict[str, float]
    modelled_mean: np.ndarray
    modelled_std: np.ndarray

    def at_sigmas(self, sigmas: float) -> np.ndarray:
        """J at the modelled cost's mean plus ``sigmas`` standard deviations (n,):
        ``at_sigmas(-1.96)`` is scikit-optimize's LCB at its default kappa, in J."""
        return untransform_cost(self.config, self.modelled_mean + sigmas * self.modelled_std)

    def chance_below(self, cost: float) -> np.ndarray:
        """The surrogate's probability that J lies below ``cost`` at each point (n,):
        the probability of improvement on ``cost`` with no margin (scikit-optimize's
        PI with xi = 0). Where the standard deviation is 0, 1 if the mean is below
        ``cost``, else 0. Under ``capped``, a cost at or above the cap gives the
        chance of lying below the cap."""
        from scipy.special import ndtr

        target = transform_cost(self.config, cost)
        std = self.modelled_std
        z = (target - self.modelled_mean) / np.where(std > 0, std, 1.0)
        return np.where(std > 0, ndtr(z), (self.modelled_mean < target).astype(float))


def surrogate_at(
    config: TuningConfig, history: Sequence[dict], points: Sequence[Sequence[float]]
) -> SurrogateAt:
    """The surrogate fitted afresh on the whole history (as :func:`surrogate_mean`),
    read at ``points`` (n, d) in weight units: its mean, its one-sigma band, its
    length scales and (:meth:`SurrogateAt.chance_below`) its chance of beating a
    cost there, which tells a point the model ruled out from one it left open."""
    optimizer = _fitted(config, history)
    model = optimizer._optimizer.models[-1]
    space = optimizer._optimizer.space
    u = space.transform([to_search(config, p) for p in points])
    mean, std = model.predict(u, return_std=True)
    # scikit-optimize normalises each dimension of u to [0, 1] for its GP, so a
    # fitted length scale times the dimension's span in u is in units of u.
    params = model.kernel_.get_params()
    (key,) = [k for k in params if k.endswith("length_scale")]
    scales = np.broadcast_to(np.asarray(params[key], dtype=float), (len(config.names),))
    spans = [np.subtract(*to_search(config, [d.high, d.low])) for d in config.dimensions]
    return SurrogateAt(
        config=config,
        mean=untransform_cost(config, mean),
        low=untransform_cost(config, mean - std),
        high=untransform_cost(config, mean + std),
        length_scales={
            name: float(scale * span)
            for name, scale, span in zip(config.names, scales, spans, strict=True)
        },
        modelled_mean=np.asarray(mean, dtype=float),
        modelled_std=np.asarray(std, dtype=float),
    )
