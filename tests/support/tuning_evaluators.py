"""Cheap analytic evaluators for the tuning tests (module level, so they pickle).

Each has the signature of ``rwalk_drake.experiment.evaluation.evaluate``:
``evaluator(request: EvaluationRequest) -> dict``.
"""

from __future__ import annotations

import math
import os
import time
from pathlib import Path

#: The minimum of :func:`bowl`, in weight units.
BOWL_MINIMUM = {"beta": 300.0, "gamma": 700.0}

#: The minimum of :func:`log_valley`, in weight units (both weights).
VALLEY_MINIMUM = 5.0

#: Where :func:`pid_slow_bowl` writes the pid of each worker it runs in.
PID_FOLDER_VARIABLE = "RWALK_TEST_PID_FOLDER"
#: Where :func:`slow_disturbed_bowl` leaves one file per finished rollout (if set).
ROLLOUT_FOLDER_VARIABLE = "RWALK_TEST_ROLLOUT_FOLDER"


def bowl_cost(beta: float, gamma: float) -> float:
    """The cost of :func:`bowl` at (beta, gamma)."""
    weights = {"beta": beta, "gamma": gamma}
    return sum(((weights[k] - v) / 1000.0) ** 2 for k, v in BOWL_MINIMUM.items())


def bowl(request):
    """A smooth quadratic bowl, minimum 0 at BOWL_MINIMUM; 'fell' far from it."""
    cost = bowl_cost(request.weights["beta"], request.weights["gamma"])
    fell = cost > 0.5
    return {
        "cost": cost,
        "fell": fell,
        "fall_reason": "far from the minimum" if fell else "",
        "wall_time_s": 0.0,
        "scenario_seen": request.scenario,
    }


def split_bowl(request):
    """A bowl over beta_x, beta_y, gamma_x, gamma_y (minimum at 200, 400, 600, 800)."""
    target = {"beta_x": 200.0, "beta_y": 400.0, "gamma_x": 600.0, "gamma_y": 800.0}
    cost = sum(((request.weights[k] - v) / 1000.0) ** 2 for k, v in target.items())
    return {"cost": cost, "fell": False, "fall_reason": "", "wall_time_s": 0.0}


def log_valley(request):
    """Like the walking cost: a valley with its minimum 5 at beta = gamma = VALLEY_MINIMUM,
    quadratic in log10(1 + w), and a fall (J = 800) farther than 1.6 decades from it
    (for instance beta = gamma above 80, or one weight above 240 with the other at 5)."""
    distance = sum(
        (math.log10(1.0 + request.weights[k]) - math.log10(1.0 + VALLEY_MINIMUM)) ** 2
        for k in ("beta", "gamma")
    )
    fell = distance > 1.6**2
    cost = 800.0 if fell else 5.0 + 40.0 * distance
    return {"cost": cost, "fell": fell, "fall_reason": "tipped over" if fell else ""}


def disturbed_bowl(request):
    """:func:`bowl` plus a cost that depends on the disturbance's seed; falls if seed % 3 == 0."""
    result = bowl(request)
    fell = request.seed % 3 == 0
    result.update(
        cost=result["cost"] + (request.seed % 1000) / 1000.0,
        fell=fell,
        fall_reason="pushed" if fell else "",
        seed_seen=request.seed,
        randomised_seen=request.randomised,
        stratum_seen=None
        if request.stratum is None
        else [request.stratum.index, request.stratum.count, request.stratum.design_seed],
    )
    return result


def noisy_trial(request):
    """A robustness trial: the cost depends on the seed; falls when seed % 4 == 0."""
    seed = request.seed
    fell = seed % 4 == 0
    cost = request.weights["beta"] / 1000.0 + (seed % 97) / 97.0 + (10.0 if fell else 0.0)
    return {
        "cost": cost,
        "fell": fell,
        "fall_reason": "seed" if fell else "",
        "seed_seen": seed,
        "randomised_seen": request.randomised,
    }


def margin_trial(request):
    """Weights that buy robustness at a price, like the walking margins: a disturbance
    of ``seed % 10 = d`` fells the robot when d >= 3 + 7 * beta / 1000 (beta = 1000
    never falls, beta = 0 falls on 7 in 10), and J = 5 + 50 * beta / 1000 + 10 *
    gamma / 1000, plus 600 for a fall; nothing randomised: the nominal d = 5."""
    d = request.seed % 10 if request.randomised else 5
    beta, gamma = request.weights["beta"], request.weights["gamma"]
    fell = d >= 3.0 + 7.0 * beta / 1000.0
    cost = 5.0 + 50.0 * beta / 1000.0 + 10.0 * gamma / 1000.0 + (600.0 if fell else 0.0)
    return {"cost": cost, "fell": fell, "fall_reason": "pushed over" if fell else ""}


def slow_bowl(request):
    """:func:`bowl` taking ``request.duration`` seconds of wall time (for kill tests)."""
    time.sleep(request.duration)
    return bowl(request)


def slow_disturbed_bowl(request):
    """:func:`disturbed_bowl` taking ``request.duration`` seconds of wall time; leaves a
    file in $RWALK_TEST_ROLLOUT_FOLDER (if set) when it is done."""
    time.sleep(request.duration)
    result = disturbed_bowl(request)
    folder = os.environ.get(ROLLOUT_FOLDER_VARIABLE)
    if folder:
        (Path(folder) / f"{os.getpid()}-{time.monotonic_ns()}").touch()
    return result


def pid_slow_bowl(request):
    """:func:`slow_bowl` that first writes its process id into $RWALK_TEST_PID_FOLDER."""
    folder = Path(os.environ[PID_FOLDER_VARIABLE])
    (folder / str(os.getpid())).touch()
    return slow_bowl(request)


def failing(request):
    """Raises once beta drops below 999 (every call but the first)."""
    if request.weights["beta"] < 999.0:
        raise RuntimeError("simulation exploded")
    return bowl(request)


def pid_bowl(request):
    """:func:`bowl` plus the id of the process that evaluated it."""
    result = bowl(request)
    result["pid"] = os.getpid()
    return result


def where_and_what(request):
    """:func:`bowl` plus the worker's pid and working folder, facts of the configuration,
    and whether the worker drops Drake's half-space warning as ``rwalk`` does."""
    import logging

    from rwalk_drake.common.runtime import DRAKE_LOGGER, DropHalfSpaceDeformableWarning
    from rwalk_drake.experiment.evaluation import experiment_fingerprint

    result = bowl(request)
    filters = logging.getLogger(DRAKE_LOGGER).filters
    result.update(
        quiet_drake=any(isinstance(f, DropHalfSpaceDeformableWarning) for f in filters),
        pid=os.getpid(),
        cwd=os.getcwd(),
        walk_duration=request.experiment.walk.duration,
        low_friction=request.experiment.scenarios[request.scenario].low_friction,
        experiment_sha256=experiment_fingerprint(request.experiment),
    )
    return result


def corner(request):
    """A cost that falls towards the lower bounds: its minimum, 0, at beta = gamma = 0
    (where a converged search keeps proposing the same point)."""
    cost = (request.weights["beta"] + request.weights["gamma"]) / 1000.0
    return {"cost": cost, "fell": False, "fall_reason": "", "wall_time_s": 0.0}
