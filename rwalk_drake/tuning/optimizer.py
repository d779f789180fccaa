"""The optimiser adapter: the only module that imports scikit-optimize.

:func:`make_optimizer` builds a Gaussian-process ``skopt.Optimizer`` over the
configured weights; :func:`propose` asks it for one batch (the upper bounds
first, as in the paper); :func:`surrogate_mean` turns its last fitted model
into a function of the weights.
"""

from collections.abc import Sequence

import numpy as np

from rwalk_drake.tuning.config import TuningConfig


def make_optimizer(config: TuningConfig, n_initial_points: int | None = None):
    from skopt import Optimizer
    from skopt.space import Real

    space = [Real(float(d.low), float(d.high), name=d.name) for d in config.dimensions]
    return Optimizer(
        space,
        base_estimator="GP",
        n_initial_points=config.initial_points if n_initial_points is None else n_initial_points,
        acq_func=config.acq_func,
        acq_optimizer=config.acq_optimizer,
        random_state=int(config.seed),
    )


def propose(optimizer, config: TuningConfig, batch: int, size: int) -> list[list[float]]:
    """The points of one batch: the upper bounds first, then ``ask(n_points=...)``."""
    points: list[list[float]] = []
    if batch == 0:
        points.append(config.initial_point)
        size -= 1
    if size > 0:
        points += [[float(v) for v in x] for x in optimizer.ask(n_points=size)]
    return points


def surrogate_mean(config: TuningConfig, history: Sequence[dict], optimizer=None):
    """A function mapping points (n, d) in weight units to the surrogate's mean cost (n,).

    Uses the optimiser's last fitted GP, or fits one on the history.
    """
    if optimizer is None or not optimizer.models:
        optimizer = make_optimizer(config, n_initial_points=1)
        optimizer.tell(
            [[float(r[name]) for name in config.names] for r in history],
            [float(r["cost"]) for r in history],
        )
    model = optimizer.models[-1]
    space = optimizer.space

    def mean(points: np.ndarray) -> np.ndarray:
        points = np.atleast_2d(np.asarray(points, dtype=float))
        return np.asarray(model.predict(space.transform(points.tolist())), dtype=float)

    return mean
