"""Cheap analytic objectives for the tuning tests (module level, so they pickle).

Each has the signature of ``rwalk_drake.experiment.evaluation.evaluate``:
``(weights, scenario, duration, seed, config_file) -> dict``.
"""

from __future__ import annotations

import os
import time

#: The minimum of :func:`bowl`, in weight units.
BOWL_MINIMUM = {"beta": 300.0, "gamma": 700.0}


def bowl(weights, scenario, duration, seed, config_file):
    """A smooth quadratic bowl, minimum 0 at BOWL_MINIMUM; 'fell' far from it."""
    cost = sum(((weights[k] - v) / 1000.0) ** 2 for k, v in BOWL_MINIMUM.items())
    fell = cost > 0.5
    return {
        "cost": cost,
        "fell": fell,
        "fall_reason": "far from the minimum" if fell else "",
        "wall_time_s": 0.0,
        "scenario_seen": scenario,
    }


def split_bowl(weights, scenario, duration, seed, config_file):
    """A bowl over beta_x, beta_y, gamma_x, gamma_y (minimum at 200, 400, 600, 800)."""
    target = {"beta_x": 200.0, "beta_y": 400.0, "gamma_x": 600.0, "gamma_y": 800.0}
    cost = sum(((weights[k] - v) / 1000.0) ** 2 for k, v in target.items())
    return {"cost": cost, "fell": False, "fall_reason": "", "wall_time_s": 0.0}


def noisy_trial(weights, scenario, duration, seed, config_file):
    """A validation trial: the cost depends on the seed; falls when seed % 4 == 0."""
    fell = seed % 4 == 0
    cost = weights["beta"] / 1000.0 + (seed % 97) / 97.0 + (10.0 if fell else 0.0)
    return {"cost": cost, "fell": fell, "fall_reason": "seed" if fell else "", "seed_seen": seed}


def slow_bowl(weights, scenario, duration, seed, config_file):
    """:func:`bowl` taking ``duration`` seconds of wall time (for kill tests)."""
    time.sleep(duration)
    return bowl(weights, scenario, duration, seed, config_file)


def failing(weights, scenario, duration, seed, config_file):
    """Raises once beta drops below 999 (every call but the first)."""
    if weights["beta"] < 999.0:
        raise RuntimeError("simulation exploded")
    return bowl(weights, scenario, duration, seed, config_file)


def pid_objective(weights, scenario, duration, seed, config_file):
    """:func:`bowl` plus the id of the process that evaluated it."""
    result = bowl(weights, scenario, duration, seed, config_file)
    result["pid"] = os.getpid()
    return result
