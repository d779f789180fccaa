"""One walking rollout: simulate the diagram, watch for falls, compute the metrics.

:func:`run_rollout` builds the walking diagram of a :class:`WalkConfig`,
simulates it from the standing pose, stops early on a fall (see
:class:`~rwalk_drake.sim.objective.FallConfig`) or a numerical failure (which counts
as a fall, with its reason recorded), and returns a :class:`Rollout` with the
logged arrays, the objective J and the metrics of ``metrics.json``.
"""

from __future__ import annotations

import dataclasses
import json
import math
import pathlib
import time
from collections.abc import Callable

import numpy as np
from pydrake.geometry import Meshcat
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import EventStatus

from rwalk_drake.common.errors import ConfigError
from rwalk_drake.common.json_safe import json_safe
from rwalk_drake.control.ilqg_controller import solve_time_statistics
from rwalk_drake.robot.humanoid import SIDES
from rwalk_drake.sim.diagram import (
    WalkConfig,
    WalkingDiagram,
    build_walking_diagram,
    set_model_error_parameters,
)
from rwalk_drake.sim.objective import objective, samples_in
from rwalk_drake.sim.plan_sampler import PLAN_SAMPLE_FIELDS
from rwalk_drake.sim.touchdowns import find_touchdowns

_PLAN = {name: i for i, name in enumerate(PLAN_SAMPLE_FIELDS)}

#: Documentation of the arrays of ``rollout.npz`` (units in brackets).
ROLLOUT_ARRAYS: dict[str, str] = {
    "time": "(n,) sample times [s]",
    "com_position": "(n, 3) measured CoM position, world [m]",
    "com_velocity": "(n, 3) measured CoM velocity, world [m/s]",
    "planned_com_position": "(n, 3) the plan's CoM position at the sample time [m]",
    "planned_com_velocity": "(n, 3) the plan's CoM velocity at the sample time [m/s]",
    "planned_zmp": "(n, 2) the plan's ZMP [m]",
    "pelvis_height": "(n,) pelvis origin height [m]",
    "torques": "(n, 21) joint torques, actuator order [N m]",
    "footstep_index": "(k,) index of each completed footstep (1, 2, ...)",
    "footstep_side": "(k,) 0 = left, 1 = right",
    "footstep_time": "(k,) planned touch-down time [s]",
    "planned_footsteps": "(k, 2) where the plan put the footstep at touch-down [m]",
    "realised_footsteps": "(k, 2) sole centre 0.05 s after touch-down [m]",
    "desired_velocity": "(2,) desired CoM velocity [m/s]",
    "q": "(n, 28) plant positions (pelvis quaternion w x y z, pelvis xyz, joints) [rad, m]",
    "v": "(n, 27) plant velocities (pelvis angular, linear in the world; joints) [rad/s, m/s]",
    "touchdown_time": "(m,) real touch-down times, from the sole corner heights [s]",
    "touchdown_side": "(m,) 0 = left, 1 = right",
    "touchdown_position": "(m, 2) sole centre at the real touch-down [m]",
    "touchdown_planned_time": "(m,) the matched planned touch-down (NaN if none) [s]",
    "touchdown_planned_position": "(m, 2) the matched planned footstep (NaN if none) [m]",
}

#: The keys of ``metrics.json`` that the tuning, the plots and the reports read.
METRICS_KEYS: tuple[str, ...] = (
    "cost", "fell", "sim_time_s", "wall_time_s", "distance_m", "steps",
    "com_height_final_m", "velocity_rmse_mps", "controller_step_ms_median",
    "qp_solve_ms_median", "steps_planned", "touchdown_lag_median_s", "touchdown_lag_max_s",
    "footstep_error_max_m",
)  # fmt: skip

#: Time after a planned touch-down at which the realised footstep is measured, s.
FOOTSTEP_SETTLE_TIME = 0.05


@dataclasses.dataclass
class Rollout:
    """The outcome of one rollout.

    Attributes:
        arrays: The logged arrays (see :data:`ROLLOUT_ARRAYS`).
        metrics: The figures of ``metrics.json``.
        fell: Whether it ended in a fall (or a numerical failure).
        fall_reason: Why, or "" if it did not fall.
        html: The replay written, if any.
    """

    arrays: dict[str, np.ndarray]
    metrics: dict[str, object]
    fell: bool
    fall_reason: str
    html: pathlib.Path | None = None

    @property
    def cost(self) -> float:
        """The objective J."""
        return float(self.metrics["cost"])

    def save(self, out: str | pathlib.Path) -> None:
        """Write ``out/metrics.json`` and ``out/rollout.npz``."""
        out = pathlib.Path(out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "metrics.json").write_text(
            json.dumps(json_safe(self.metrics), indent=2, allow_nan=False) + "\n"
        )
        np.savez(out / "rollout.npz", **self.arrays)


class _FallMonitor:
    """Simulator monitor: notes the first fall and, if ``terminate``, stops there."""

    def __init__(self, walking: WalkingDiagram, terminate: bool = True) -> None:
        self._walking = walking
        self._terminate = terminate
        self._config = walking.config.fall
        self._next_check = 0.0
        humanoid = walking.humanoid
        plant = walking.plant
        self._foot_indices = {humanoid.foot_bodies[s].index() for s in SIDES}
        self._world_index = plant.world_body().index()
        self.reason = ""
        self.time = math.nan

    def __call__(self, root_context) -> EventStatus:
        t = root_context.get_time()
        if self.reason or t < self._next_check:
            return EventStatus.DidNothing()
        self._next_check = t + self._config.check_period
        reason = self.check(root_context)
        if reason:
            self.reason = reason
            self.time = t
            if self._terminate:
                return EventStatus.ReachedTermination(None, f"fall: {reason}")
        return EventStatus.DidNothing()

    def check(self, root_context) -> str:
        """The fall reason in this context, or ""."""
        walking = self._walking
        plant = walking.plant
        context = plant.GetMyContextFromRoot(root_context)
        x = plant.GetPositionsAndVelocities(context)
        if not np.all(np.isfinite(x)):
            return "nan_state"
        pelvis = plant.EvalBodyPoseInWorld(context, walking.humanoid.pelvis)
        if pelvis.translation()[2] < self._config.min_pelvis_height:
            return "pelvis_low"
        torso = plant.EvalBodyPoseInWorld(context, walking.humanoid.torso)
        tilt = math.acos(min(max(torso.rotation().matrix()[2, 2], -1.0), 1.0))
        if tilt > self._config.max_torso_tilt:
            return "torso_tilt"
        if self._config.non_foot_contact:
            results = plant.get_contact_results_output_port().Eval(context)
            for i in range(results.num_point_pair_contacts()):
                info = results.point_pair_contact_info(i)
                bodies = {info.bodyA_index(), info.bodyB_index()}
                if self._world_index in bodies:
                    other = (bodies - {self._world_index}).pop()
                    if other not in self._foot_indices:
                        return f"body_contact:{plant.get_body(other).name()}"
        return ""


def run_rollout(
    config: WalkConfig,
    *,
    html: str | pathlib.Path | None = None,
    stop_on_fall: bool = True,
    progress: Callable[[float, float], None] | None = None,
    progress_period: float = 1.0,
    meshcat: Meshcat | None = None,
    _checked: bool = False,
) -> Rollout:
    """Simulate one walk and score it.

    Args:
        config: The rollout (validated here).
        html: Write a Meshcat replay of the rollout to this file.
        stop_on_fall: End the simulation at a fall. If False it goes on to the
            end; the fall (its first time and reason) still counts, and J is
            the same either way.
        progress: Called as ``progress(sim_time, wall_time)`` every
            ``progress_period`` simulated seconds.
        progress_period: s.
        meshcat: Draw the rollout live in this Meshcat while simulating, then
            publish its recording there (replayable at real speed).
        _checked: Internal: the caller has validated ``config`` already (a
            factory that returns validated configurations).

    Raises:
        ConfigError, PlannerError: Bad configuration. A fall, a NaN state or a
            solver failure during the simulation is not an exception: it is a
            fall with its reason.
    """
    start = time.perf_counter()
    walking = build_walking_diagram(
        config, record=html is not None, meshcat=meshcat, _checked=_checked
    )
    simulator = Simulator(walking.diagram)
    root = simulator.get_mutable_context()
    plant = walking.plant
    plant.SetPositions(
        plant.GetMyMutableContextFromRoot(root), walking.humanoid.standing_positions()
    )
    set_model_error_parameters(walking, root)
    monitor = _FallMonitor(walking, terminate=stop_on_fall)
    simulator.set_monitor(monitor)
    if walking.recorder is not None:
        walking.recorder.start()

    fell, reason = False, ""
    try:
        simulator.Initialize()
        _fill_actuation_history(walking, root)
        t = 0.0
        while t < config.duration - 1e-9:
            t = min(t + progress_period, config.duration)
            status = simulator.AdvanceTo(t)
            if progress is not None:
                progress(root.get_time(), time.perf_counter() - start)
            if status.reason() == status.ReturnReason.kReachedTerminationCondition:
                fell, reason = True, monitor.reason
                break
    except ConfigError:
        raise
    except Exception as err:  # A solver or simulation failure is a fall, not a crash.
        fell = True
        message = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        reason = f"simulation_error: {message[:200]}"
    if not fell and monitor.reason:
        # A fall that the monitor noted without stopping (stop_on_fall=False).
        fell, reason = True, monitor.reason
    rollout = _score(walking, root, fell, reason, time.perf_counter() - start, monitor)
    if walking.recorder is not None:
        _draw_pushes(walking, root)
        walking.recorder.follow(rollout.arrays["time"], rollout.arrays["com_position"])
        if html is not None:
            rollout.html = walking.recorder.save(html)
        walking.recorder.publish()
    return rollout


def _fill_actuation_history(walking: WalkingDiagram, root) -> None:
    """A delayed actuation starts from the controller's first command, not from zero torque."""
    error = walking.actuation_error
    if error is not None and error.delay_steps > 0:
        command = walking.controller.get_actuation_output_port().Eval(
            walking.controller.GetMyContextFromRoot(root)
        )
        error.set_history(error.GetMyMutableContextFromRoot(root), command)


def _draw_pushes(walking: WalkingDiagram, root) -> None:
    """Arrows in the replay at each push's application point while it acts."""
    log = walking.state_log.FindLog(root)
    times, states = log.sample_times(), log.data().T
    if times.size == 0:
        return
    plant = walking.plant
    context = plant.CreateDefaultContext()

    def tracker(body, point: np.ndarray):
        def tip(t: float) -> np.ndarray:
            k = min(int(np.searchsorted(times, t)), times.size - 1)
            plant.SetPositionsAndVelocities(context, states[k])
            return plant.EvalBodyPoseInWorld(context, body).multiply(point)

        return tip

    for i, push in enumerate(walking.config.pushes):
        body = plant.GetBodyByName(push.body, walking.humanoid.model_instance)
        end = min(push.start + push.duration, float(times[-1]))
        if push.start > end:
            continue
        magnitude = float(np.linalg.norm(push.force))
        walking.recorder.add_arrow(
            f"push_{i}",
            push.start,
            end,
            tracker(body, np.asarray(push.point, dtype=float)),
            np.asarray(push.force),
            0.004 * magnitude,
        )


@dataclasses.dataclass
class _Logs:
    """The state, plan and torque logs, cut to a common length ``n``."""

    times: np.ndarray
    states: np.ndarray
    plans: np.ndarray
    torques: np.ndarray

    @property
    def n(self) -> int:
        """Number of samples."""
        return len(self.times)

    def sample_at(self, t: float) -> int:
        """Index of the first sample at or after ``t`` (the last one if none is)."""
        return min(int(np.searchsorted(self.times, t - 1e-9)), self.n - 1)


def _logs(walking: WalkingDiagram, root) -> _Logs:
    state_log = walking.state_log.FindLog(root)
    times = state_log.sample_times()
    states = state_log.data().T
    plans = walking.plan_log.FindLog(root).data().T
    torques = walking.torque_log.FindLog(root).data().T
    n = min(len(times), plans.shape[0], torques.shape[0])
    return _Logs(times[:n], states[:n], plans[:n], torques[:n])


def _score(
    walking: WalkingDiagram,
    root,
    fell: bool,
    reason: str,
    wall_time: float,
    monitor: _FallMonitor,
) -> Rollout:
    """The rollout's arrays and metrics from its logs."""
    config = walking.config
    logs = _logs(walking, root)
    com, com_velocity = _com_trajectory(walking, root, logs)
    # Velocity samples of J up to the stop (or the fall time if the monitor
    # did not stop the run).
    end_time = monitor.time if fell and math.isfinite(monitor.time) else root.get_time()
    parts, final_height = _objective_parts(walking, logs, com, com_velocity, fell, end_time)
    if parts["fell"] and not fell:  # A non-finite velocity sample the monitor missed.
        fell, reason = True, "nan_state"
    end = root.get_time()
    pelvis_z = walking.humanoid.pelvis.floating_positions_start() + 6  # [quaternion, xyz]
    nq = walking.plant.num_positions()
    arrays = {
        "time": logs.times,
        "com_position": com,
        "com_velocity": com_velocity,
        "planned_com_position": logs.plans[:, _PLAN["com_x"] : _PLAN["com_x"] + 3],
        "planned_com_velocity": logs.plans[:, _PLAN["com_vx"] : _PLAN["com_vx"] + 3],
        "planned_zmp": logs.plans[:, _PLAN["zmp_x"] : _PLAN["zmp_x"] + 2],
        "pelvis_height": logs.states[:, pelvis_z].copy() if logs.n else np.zeros(0),
        "torques": logs.torques,
        **_footstep_arrays(walking, logs, end),
        "desired_velocity": np.asarray(config.pattern_generator.desired_velocity[:2], dtype=float),
        "q": logs.states[:, :nq],
        "v": logs.states[:, nq:],
    }
    arrays = {name: arrays[name] for name in ROLLOUT_ARRAYS}  # In the documented order.
    gait = walking.pattern_generator.gait
    metrics = compute_metrics(arrays, gait.first_step_time + gait.step_period)
    metrics.update(
        cost=parts["cost"],
        cost_velocity_error=parts["velocity_error"],
        cost_unsimulated=parts["unsimulated_error"],
        cost_penalty=parts["penalty"],
        fell=bool(fell),
        fall_reason=reason,
        sim_time_s=float(end),
        wall_time_s=float(wall_time),
        com_height_final_m=final_height,
    )
    metrics.update(_solver_metrics(walking, root, logs.plans))
    metrics["scenario"] = config.scenario
    metrics["seed"] = int(config.seed)
    metrics["beta"] = float(config.pattern_generator.beta)
    metrics["gamma"] = float(config.pattern_generator.gamma)
    if config.pattern_generator.delta is not None:  # Absent when unset: older metrics stay.
        metrics["delta"] = float(config.pattern_generator.delta)
    return Rollout(arrays=arrays, metrics=metrics, fell=bool(fell), fall_reason=reason)


def _com_trajectory(walking: WalkingDiagram, root, logs: _Logs) -> tuple[np.ndarray, np.ndarray]:
    """CoM position and velocity (n, 3) of the logged states; NaN from a non-finite state on.

    The simulated robot's CoM: with inertial model errors, that of the plant's
    parameters in ``root``, not the model's.
    """
    plant = walking.plant
    context = plant.CreateDefaultContext()
    if walking.config.model_errors.changes_inertia():
        context.SetTimeStateAndParametersFrom(plant.GetMyContextFromRoot(root))
    com = np.zeros((logs.n, 3))
    com_velocity = np.zeros((logs.n, 3))
    for i in range(logs.n):
        if not np.all(np.isfinite(logs.states[i])):
            com[i:] = np.nan
            com_velocity[i:] = np.nan
            break
        plant.SetPositionsAndVelocities(context, logs.states[i])
        com[i] = plant.CalcCenterOfMassPositionInWorld(context)
        com_velocity[i] = plant.CalcCenterOfMassTranslationalVelocityInWorld(context)
    return com, com_velocity


def _objective_parts(
    walking: WalkingDiagram,
    logs: _Logs,
    com: np.ndarray,
    com_velocity: np.ndarray,
    fell: bool,
    end_time: float,
) -> tuple[dict, float]:
    """The terms of J (:func:`~rwalk_drake.sim.objective.objective`) and the final CoM height (m).

    The velocity samples are the log's at the objective's period, up to ``end_time`` (s).
    """
    config = walking.config
    desired = np.asarray(config.pattern_generator.desired_velocity[:2], dtype=float)
    sample_period = config.objective.sample_period
    total = samples_in(config.duration, sample_period)
    sample_times = sample_period * np.arange(1, total + 1)
    sample_times = sample_times[sample_times <= end_time + 1e-9]
    if logs.n:
        idx = np.clip(np.searchsorted(logs.times, sample_times - 1e-9), 0, logs.n - 1)
        v_samples = com_velocity[idx, :2]
    else:
        v_samples = np.zeros((0, 2))
    desired_height = config.objective.desired_height or walking.humanoid.standing_com_height
    final_height = float(com[-1, 2]) if logs.n else math.nan
    parts = objective(
        v_samples, desired, final_height, fell, total, config.objective, desired_height
    )
    return parts, final_height


def _footstep_arrays(walking: WalkingDiagram, logs: _Logs, end: float) -> dict[str, np.ndarray]:
    """The planned footsteps, the realised ones and the real touch-downs matched to them.

    One pass over the plan's touch-downs up to ``end`` (s): those settled by
    then (:data:`FOOTSTEP_SETTLE_TIME`) are the completed footsteps
    (``footstep_*``, ``planned_footsteps``, ``realised_footsteps``); all of
    them are matched to the real touch-downs found in the plant states.
    """
    gait = walking.pattern_generator.gait
    planned_k = []
    k = 1
    while math.isfinite(gait.touchdown_time(k)) and gait.touchdown_time(k) <= end + 1e-9:
        planned_k.append(k)
        k += 1
    planned_time = np.array([gait.touchdown_time(k) for k in planned_k])
    planned_side = np.array(
        [0 if gait.footstep_side(k) == "left" else 1 for k in planned_k], dtype=np.int64
    )
    planned_position = np.full((len(planned_k), 2), np.nan)
    for j, side_index in enumerate(planned_side):
        column = _PLAN["left_x"] if side_index == 0 else _PLAN["right_x"]
        planned_position[j] = logs.plans[logs.sample_at(planned_time[j]), column : column + 2]
    # Touch-down times increase with k: the settled ones come first.
    completed = int(np.count_nonzero(planned_time + FOOTSTEP_SETTLE_TIME <= end + 1e-9))
    touchdowns = find_touchdowns(
        walking.humanoid, logs.times, logs.states, planned_time, planned_side
    )
    matched = touchdowns.planned_index >= 0
    touchdown_planned_time = np.full(touchdowns.time.shape, np.nan)
    touchdown_planned_time[matched] = planned_time[touchdowns.planned_index[matched]]
    touchdown_planned_position = np.full(touchdowns.position.shape, np.nan)
    touchdown_planned_position[matched] = planned_position[touchdowns.planned_index[matched]]
    return {
        "footstep_index": np.array(planned_k[:completed], dtype=int),
        "footstep_side": planned_side[:completed].astype(int),
        "footstep_time": planned_time[:completed],
        "planned_footsteps": planned_position[:completed],
        "realised_footsteps": _realised_footsteps(
            walking, logs, planned_time[:completed], planned_side[:completed]
        ),
        "touchdown_time": touchdowns.time,
        "touchdown_side": touchdowns.side,
        "touchdown_position": touchdowns.position,
        "touchdown_planned_time": touchdown_planned_time,
        "touchdown_planned_position": touchdown_planned_position,
    }


def _realised_footsteps(
    walking: WalkingDiagram, logs: _Logs, times: np.ndarray, sides: np.ndarray
) -> np.ndarray:
    """Sole centres (k, 2) :data:`FOOTSTEP_SETTLE_TIME` after each planned touch-down, m."""
    context = walking.plant.CreateDefaultContext()
    realised = np.zeros((len(times), 2))
    for j, side_index in enumerate(sides):
        state = logs.states[logs.sample_at(times[j] + FOOTSTEP_SETTLE_TIME)]
        if np.all(np.isfinite(state)):
            walking.plant.SetPositionsAndVelocities(context, state)
            realised[j] = walking.humanoid.sole_pose(context, SIDES[side_index]).translation()[:2]
        else:
            realised[j] = np.nan
    return realised


def _solver_metrics(walking: WalkingDiagram, root, plans: np.ndarray) -> dict[str, object]:
    """The controller's solve times and the pattern generator's QP figures."""
    metrics = solve_time_statistics(_solver_statistics(walking, root))
    qp_ms = _unique_replannings(plans)
    metrics["qp_solve_ms_median"] = float(np.median(qp_ms)) if qp_ms.size else math.nan
    pattern_generator = walking.pattern_generator
    context = pattern_generator.GetMyContextFromRoot(root)
    metrics["qp_failures"] = int(pattern_generator.failure_count(context))
    metrics["qp_replans"] = int(pattern_generator.replan_count(context))
    metrics["qp_fallbacks"] = int(pattern_generator.fallback_count(context))
    return metrics


def _solver_statistics(walking: WalkingDiagram, root) -> np.ndarray:
    """The logged ``solver_statistics`` rows, with the value at the end appended.

    A run that stops between two log samples (a fall) would otherwise miss
    its last solve; duplicates are merged by :func:`solve_time_statistics`.
    """
    controller = walking.controller
    final = np.asarray(
        controller.get_solver_statistics_output_port().Eval(controller.GetMyContextFromRoot(root))
    )
    if walking.solver_log is None:
        return final.reshape(1, -1)
    logged = walking.solver_log.FindLog(root).data().T
    return np.vstack([logged, final.reshape(1, -1)])


def _unique_replannings(plans: np.ndarray) -> np.ndarray:
    """QP solve times (ms) of the distinct converged plans in the plan log."""
    if plans.shape[0] == 0:
        return np.zeros(0)
    start = plans[:, _PLAN["plan_start_time"]]
    solve_ms = plans[:, _PLAN["qp_solve_ms"]]
    converged = plans[:, _PLAN["plan_converged"]] > 0.5
    _, first = np.unique(start, return_index=True)
    keep = [i for i in first if converged[i] and np.isfinite(solve_ms[i])]
    return solve_ms[keep]


def compute_metrics(arrays: dict[str, np.ndarray], first_step_end: float) -> dict[str, object]:
    """The walking metrics of ``metrics.json`` that come from the logged arrays.

    Args:
        arrays: As written to ``rollout.npz``.
        first_step_end: Time of the first touch-down, s; the velocity RMSE
            counts samples after it.

    Returns:
        ``distance_m`` (forward CoM travel), ``steps`` (real touch-downs, from
        the plant's sole contacts), ``steps_planned`` (planned touch-downs
        completed), ``velocity_rmse_mps`` (horizontal CoM velocity against the
        desired one, after the first step), ``pelvis_height_min_m`` /
        ``_max_m``, ``touchdown_lag_median_s`` (real minus planned touch-down
        time, median; positive is late), ``touchdown_lag_max_s`` (largest
        absolute lag), ``touchdown_unmatched`` (real touch-downs with no
        planned one near), ``footstep_error_max_m`` / ``_mean_m`` (sole
        centre at the real touch-down against the planned footstep).
    """
    t = arrays["time"]
    com = arrays["com_position"]
    v = arrays["com_velocity"]
    desired = arrays["desired_velocity"]
    finite = np.all(np.isfinite(com), axis=1) if com.size else np.zeros(0, dtype=bool)
    if finite.any():
        last = int(np.flatnonzero(finite)[-1])
        distance = float(com[last, 0] - com[0, 0])
    else:
        distance = math.nan
    after = (t > first_step_end) & finite
    if after.any():
        rmse = float(np.sqrt(np.mean(np.sum((v[after, :2] - desired) ** 2, axis=1))))
    else:
        rmse = math.nan
    matched = np.isfinite(arrays["touchdown_planned_time"])
    lags = (arrays["touchdown_time"] - arrays["touchdown_planned_time"])[matched]
    errors = np.linalg.norm(
        (arrays["touchdown_position"] - arrays["touchdown_planned_position"])[matched], axis=1
    )
    pelvis = arrays["pelvis_height"]
    return {
        "distance_m": distance,
        "steps": int(arrays["touchdown_time"].shape[0]),
        "steps_planned": int(arrays["footstep_index"].shape[0]),
        "velocity_rmse_mps": rmse,
        "pelvis_height_min_m": float(np.nanmin(pelvis)) if pelvis.size else math.nan,
        "pelvis_height_max_m": float(np.nanmax(pelvis)) if pelvis.size else math.nan,
        "touchdown_lag_median_s": float(np.median(lags)) if lags.size else math.nan,
        "touchdown_lag_max_s": float(np.max(np.abs(lags))) if lags.size else math.nan,
        "touchdown_unmatched": int(np.count_nonzero(~matched)),
        "footstep_error_max_m": float(np.nanmax(errors)) if errors.size else math.nan,
        "footstep_error_mean_m": float(np.nanmean(errors)) if errors.size else math.nan,
    }


__all__ = [
    "FOOTSTEP_SETTLE_TIME",
    "METRICS_KEYS",
    "ROLLOUT_ARRAYS",
    "Rollout",
    "compute_metrics",
    "run_rollout",
]
