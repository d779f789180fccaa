"""The objective of the Bayesian optimisation: one rollout of a weight setting.

:func:`evaluate` and :func:`evaluate_randomised` are module-level functions
(they pickle, so process pools and Dask workers can run them). Each builds the
walking diagram for the weights and the scenario, simulates it and returns a
JSON-friendly dict with at least ``cost`` (J), ``fell``, ``fall_reason`` and
``wall_time_s`` (a metric that is not defined, such as the velocity RMSE of a
rollout that ends before its first step, is None). A failed rollout is a fall
with its reason, never an exception; a bad argument is a
:class:`~rwalk_drake.common.errors.ConfigError`.
"""

from __future__ import annotations

import pathlib

from pydrake.geometry import Meshcat

from rwalk_drake.common.json_safe import json_safe
from rwalk_drake.experiment.scenarios import load_experiment, make_walk_config
from rwalk_drake.sim.rollout import run_rollout

#: Metrics copied from the rollout into an evaluation record.
RECORDED_METRICS = (
    "cost",
    "fell",
    "fall_reason",
    "wall_time_s",
    "sim_time_s",
    "distance_m",
    "steps",
    "velocity_rmse_mps",
    "cost_velocity_error",
    "cost_penalty",
    "qp_failures",
)


def _split_weights(
    weights: dict[str, float], base_beta: float, base_gamma: float
) -> tuple[float, float, dict[str, float]]:
    """(beta, gamma, other weights by field name); names not given keep the base's."""
    weights = dict(weights)
    beta = float(weights.pop("beta", base_beta))
    gamma = float(weights.pop("gamma", base_gamma))
    return beta, gamma, weights


def evaluate(
    weights: dict[str, float],
    scenario: str,
    duration: float,
    seed: int,
    config_file: str | None = None,
    *,
    randomised: bool = False,
    html: str | pathlib.Path | None = None,
    meshcat: Meshcat | None = None,
) -> dict[str, object]:
    """J of ``weights`` on ``scenario``: one rollout with the nominal disturbance.

    Args:
        weights: ``{"beta": ..., "gamma": ...}`` (alpha stays 1).
        scenario: One of ``none``, ``push``, ``friction``, ``push_friction``.
        duration: Simulated time, s.
        seed: Seed of the rollout (and of the disturbance if randomised).
        config_file: An experiment YAML (see :class:`ExperimentConfig`).
        randomised: Draw the disturbance from the scenario's ranges with ``seed``.
        html: Also write a replay of the rollout.
        meshcat: Also draw the rollout live in this Meshcat.
    """
    experiment = load_experiment(config_file)
    pg = experiment.walk.pattern_generator
    beta, gamma, extra = _split_weights(weights, pg.beta, pg.gamma)
    config = make_walk_config(
        scenario,
        beta,
        gamma,
        seed=seed,
        duration=duration,
        randomised=randomised,
        base=experiment.walk,
        scenarios=experiment.scenarios,
        extra_weights=extra,
    )
    rollout = run_rollout(config, html=html, meshcat=meshcat)
    record: dict[str, object] = {name: rollout.metrics[name] for name in RECORDED_METRICS}
    record["disturbance"] = {
        "friction": config.plant.friction,
        "pushes": [
            {"start": p.start, "duration": p.duration, "force": p.force} for p in config.pushes
        ],
    }
    return json_safe(record)


def evaluate_randomised(
    weights: dict[str, float],
    scenario: str,
    duration: float,
    seed: int,
    config_file: str | None = None,
) -> dict[str, object]:
    """:func:`evaluate` on a disturbance drawn from the scenario's ranges with ``seed``."""
    return evaluate(weights, scenario, duration, seed, config_file, randomised=True)
