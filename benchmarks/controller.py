"""Times the whole-body iLQG controller in closed loop and prints one JSON object.

The humanoid (SAP plant, dt 0.002 s) runs under :class:`IlqgController` for
``--duration`` seconds; every controller update (one periodic solve, every
0.01 s) is timed by the controller itself (its ``solver_statistics`` output).
The start-up solve (at initialisation, several iterations over all knots) is
excluded from every figure. Reported, per update:

* ``controller_step_ms_median`` / ``_p95`` / ``_max``: wall time of one update, ms;
* ``jacobians_per_update``: AutoDiff step Jacobians computed (mean; median, max);
* ``seconds_in_jacobians_per_update``: wall time spent on them, s (mean);
* the rest of the update (rollouts, cost, backward pass), ms (median);
* ``internal_model_step_ms``: one 0.01 s SAP step of the controller's internal
  model, timed after the run at the knots of its last nominal (median);
* ``update_floor_ms``: what an update of this scheme cannot avoid, the
  horizon's model steps of its one rollout plus its mean Jacobians
  (``horizon * internal_model_step_ms + jacobians_per_update *
  ms_per_jacobian``), and ``update_ms_above_floor_median``, the rest (cost,
  kinematics, backward pass, box QP, bookkeeping);

* ``update_split``: where the updates' wall time goes (``benchmarks/update_split.py``):
  the parts ``model_steps`` (the internal model's steps, in rollouts and line
  searches), ``backward_pass`` (with its box QPs), ``jacobians`` (the step
  Jacobians), ``cost_values``, ``quadratisation`` (the cost's derivatives) and
  ``rest``, each as ``shares`` (its time summed over the updates over their
  summed wall time; exclusive times, so they add up to 1) and ``ms_median``
  (per update, median; with ``total``, the median solve as the split timed
  it), with ``updates`` and ``wrapped_calls_per_update`` (the wrappers cost
  about a microsecond a call). ``--no-split`` runs without the wrappers
  (``update_split`` null);

plus ``backend`` and ``kernels`` (``--backend``, ``--kernels``:
``benchmarks/controller_options.py``) with ``internal_model``, the class of the
model that ran, the whole run's real-time factor and the machine.
``plant_step_ms`` is the time of one 0.002 s SAP step of the simulated plant
standing (``benchmarks/plant_step.py``), measured in the same run before and
after the simulation (mean of the two medians);
``controller_update_in_plant_steps`` and
``controller_update_p95_in_plant_steps`` are the median and the p95 update
divided by it, figures that compare across machines. The process pins itself
to one core (``os.sched_setaffinity``) and limits BLAS to one thread; on a
machine without ``sched_setaffinity`` run it as
``taskset -c 0 python benchmarks/controller.py``.

Cases (``--case``): ``standing`` holds the standing plan; ``walking`` runs the
whole walking diagram (the pattern generator's plan at 0.3 m/s; use
``--duration 5`` or more to include several steps).
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.metadata
import json
import os
import platform
import statistics
import time
from collections.abc import Callable

import numpy as np
import update_split
from controller_options import add_arguments, configured, recorded
from plant_step import plant_step_seconds
from pydrake.common.value import AbstractValue
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import Diagram, DiagramBuilder, EventStatus
from pydrake.systems.primitives import ConstantValueSource
from threadpoolctl import threadpool_limits

from rwalk_drake.control.ilqg_controller import (
    IlqgController,
    IlqgControllerConfig,
    SolverStatistics,
)
from rwalk_drake.robot.humanoid import Humanoid, PlantConfig, add_humanoid_plant
from rwalk_drake.sim.diagram import WalkConfig, build_walking_diagram

PLANT_DT = 0.002


def standing_case(config: IlqgControllerConfig) -> tuple[Diagram, object, Humanoid, IlqgController]:
    """The humanoid under the controller, tracking the standing plan."""
    builder = DiagramBuilder()
    parts = add_humanoid_plant(builder, PlantConfig(time_step=PLANT_DT))
    controller = builder.AddSystem(IlqgController(config))
    builder.Connect(parts.plant.get_state_output_port(), controller.get_state_input_port())
    builder.Connect(controller.get_actuation_output_port(), parts.plant.get_actuation_input_port())
    plan = builder.AddSystem(
        ConstantValueSource(AbstractValue.Make(controller.standing_reference()))
    )
    builder.Connect(plan.get_output_port(), controller.get_walking_plan_input_port())
    return builder.Build(), parts.plant, parts.humanoid, controller


def walking_case(config: IlqgControllerConfig) -> tuple[Diagram, object, Humanoid, IlqgController]:
    """The whole walking diagram (pattern generator + controller), 0.3 m/s."""
    walking = build_walking_diagram(
        WalkConfig(plant=PlantConfig(time_step=PLANT_DT), controller=config)
    )
    return walking.diagram, walking.plant, walking.humanoid, walking.controller


#: Case name -> function that builds (diagram, plant, humanoid, controller) from the
#: controller's configuration.
CASES: dict[
    str, Callable[[IlqgControllerConfig], tuple[Diagram, object, Humanoid, IlqgController]]
] = {
    "standing": standing_case,
    "walking": walking_case,
}


def run(case: str, duration: float, config: IlqgControllerConfig, split: bool) -> dict:
    """Simulates ``case`` for ``duration`` s under ``config``; the figures of one run.

    With ``split``, the updates are timed by part (:mod:`update_split`) while
    they run.
    """
    diagram, plant, humanoid, controller = CASES[case](config)
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant.SetPositions(plant.GetMyMutableContextFromRoot(context), humanoid.standing_positions())
    controller_context = controller.GetMyContextFromRoot(context)

    tic = time.perf_counter()
    simulator.Initialize()
    startup_s = time.perf_counter() - tic
    memory = controller.memory(controller_context)
    # Per update: Jacobians computed and seconds in them (deltas of the cache's
    # counters, read after every plant step; the memory changes once per update).
    last = {"solves": memory.solves, "computed": memory.cache.computed, "s": memory.cache.seconds}
    jacobians: list[int] = []
    jacobian_seconds: list[float] = []
    solve_seconds: list[float] = []
    statistics_port = controller.get_solver_statistics_output_port()

    def monitor(root_context) -> EventStatus:
        own_context = controller.GetMyContextFromRoot(root_context)
        m = controller.memory(own_context)
        if m.solves != last["solves"]:
            jacobians.append(m.cache.computed - last["computed"])
            jacobian_seconds.append(m.cache.seconds - last["s"])
            solve_seconds.append(
                float(SolverStatistics(statistics_port.Eval(own_context)).solve_seconds)
            )
            last.update(solves=m.solves, computed=m.cache.computed, s=m.cache.seconds)
        return EventStatus.Succeeded()

    simulator.set_monitor(monitor)
    timer = update_split.SplitTimer()
    wrapped = (
        update_split.install(timer, type(controller.model)) if split else contextlib.nullcontext()
    )
    try:
        with wrapped:
            tic = time.perf_counter()
            simulator.AdvanceTo(duration)
            run_s = time.perf_counter() - tic
    except update_split.SplitError as error:
        raise SystemExit(f"error: {error}") from None

    memory = controller.memory(controller_context)
    model_step_ms = internal_model_step_ms(controller, memory.policy)
    step_s = np.asarray(solve_seconds)
    if step_s.size == 0:
        raise SystemExit(f"no controller update in {duration} s: use a longer --duration")
    jac_s = np.asarray(jacobian_seconds)
    rest_ms = 1e3 * (step_s[: jac_s.size] - jac_s)
    q = plant.GetPositions(plant.GetMyContextFromRoot(context))
    horizon = int(np.shape(memory.policy.us)[0])
    floor_ms = horizon * model_step_ms + 1e3 * float(jac_s.mean())
    split_summary = None
    if split:
        try:
            update_split.check_seen(timer, sum(jacobians))
            split_summary = update_split.summary(timer.updates)
        except update_split.SplitError as error:
            raise SystemExit(f"error: {error}") from None
    return {
        "case": case,
        **recorded(config),
        "internal_model": type(controller.model).__name__,
        "duration_s": duration,
        "plant_time_step_s": PLANT_DT,
        "control_period_s": controller.control_period,
        "updates": int(step_s.size),
        "failures": memory.failures,
        "controller_step_ms_median": 1e3 * float(np.median(step_s)),
        "controller_step_ms_p95": 1e3 * float(np.percentile(step_s, 95)),
        "controller_step_ms_max": 1e3 * float(step_s.max()),
        "jacobians_per_update": statistics.fmean(jacobians),
        "jacobians_per_update_median": statistics.median(jacobians),
        "jacobians_per_update_max": max(jacobians),
        "seconds_in_jacobians_per_update": float(jac_s.mean()),
        "ms_per_jacobian": 1e3 * float(jac_s.sum()) / max(sum(jacobians), 1),
        "update_ms_outside_jacobians_median": float(np.median(rest_ms)),
        "internal_model_step_ms": model_step_ms,
        "update_floor_ms": floor_ms,
        "update_ms_above_floor_median": 1e3 * float(np.median(step_s)) - floor_ms,
        "update_split": split_summary,
        "startup_solve_s": startup_s,
        "real_time_factor": run_s / duration,
        "final_pelvis_height_m": float(q[6]),
    }


def internal_model_step_ms(controller: IlqgController, policy, repeats: int = 10) -> float:
    """Median wall time of one step of the controller's internal model, ms.

    Every knot ``(xs[k], us[k])`` of the last nominal is stepped ``repeats``
    times, with the contact mode of the model as the controller left it;
    a tiny perturbation of the state at every repeat keeps the plant's
    caches from answering.
    """
    model = controller.model
    times = []
    for k in range(np.shape(policy.us)[0]):
        for r in range(repeats):
            x = np.array(policy.xs[k], dtype=float)
            x[-1] += 1e-12 * (r + 1)
            tic = time.perf_counter()
            model.step(x, policy.us[k])
            times.append(time.perf_counter() - tic)
    return 1e3 * float(np.median(times))


def machine() -> dict:
    affinity = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None
    return {
        "cpu_count": os.cpu_count(),
        "affinity": affinity,
        "platform": platform.platform(),
        "machine": platform.machine(),
        "processor": platform.processor(),
        "python": platform.python_version(),
        **{name: _version(name) for name in ("drake", "mujoco", "numba")},
    }


def _version(distribution: str) -> str | None:
    """The installed version of ``distribution`` (None if it is not installed)."""
    try:
        return importlib.metadata.version(distribution)
    except importlib.metadata.PackageNotFoundError:
        return None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--case", choices=sorted(CASES), default="standing", help="what to run")
    parser.add_argument(
        "--duration",
        type=float,
        default=2.0,
        help="simulated time, s (> 0; 2 s: about 200 updates)",
    )
    add_arguments(parser)
    parser.add_argument("--no-split", action="store_true", help="do not time the updates by part")
    parser.add_argument(
        "--all-cores", action="store_true", help="do not pin the process to one core"
    )
    args = parser.parse_args()
    config = configured(IlqgControllerConfig(), args.backend, args.kernels)
    if not args.duration > 0.0:
        parser.error("--duration must be positive")
    if not args.all_cores and hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    with threadpool_limits(limits=1):
        before = plant_step_seconds()
        result = run(args.case, args.duration, config, split=not args.no_split)
        plant_step_s = 0.5 * (before + plant_step_seconds())
    result["plant_step_ms"] = 1e3 * plant_step_s
    result["controller_update_in_plant_steps"] = (
        result["controller_step_ms_median"] / result["plant_step_ms"]
    )
    result["controller_update_p95_in_plant_steps"] = (
        result["controller_step_ms_p95"] / result["plant_step_ms"]
    )
    print(json.dumps({**result, "machine": machine()}, indent=2))


if __name__ == "__main__":
    from rwalk_drake.common.runtime import configure_process

    configure_process()  # One BLAS thread, as the rwalk command line runs.
    main()
