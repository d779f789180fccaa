"""Times one walking rollout end to end and prints one JSON object.

A 5 s walk (default) of the whole diagram at 0.3 m/s from the standing pose,
on one core (the process pins itself with ``os.sched_setaffinity``; elsewhere
run it as ``taskset -c 0 python benchmarks/rollout.py``), repeated ``--repeats``
times. Reports ``rollout_wall_s`` (median, and every run) and
``real_time_factor`` = wall time / simulated time (median), with the walk's
outcome so that a fast fall cannot pass for a fast walk, and ``plant_step_ms``,
one 0.002 s SAP step of the simulated plant standing, measured in the same run
before and after the rollouts (``benchmarks/plant_step.py``), with
``rollout_in_plant_steps`` = median rollout wall time / plant step, a figure
that compares across machines.

``--backend`` and ``--kernels`` choose the controller's internal model and iLQG
kernels (``benchmarks/controller_options.py``); the JSON's ``backend`` and
``kernels`` say what ran. ``cost_all`` and ``fell_all`` are J (the metrics'
``cost``, written exactly) and the fall of every repeat, and
``cost_identical`` whether every repeat gave the same J bit for bit, as it
must: the rollout is deterministic.
"""

import argparse
import dataclasses
import importlib.metadata
import json
import os
import platform
import statistics

from controller_options import add_arguments, configured, recorded
from plant_step import plant_step_seconds

from rwalk_drake.sim.diagram import WalkConfig
from rwalk_drake.sim.rollout import run_rollout

#: The outcome of each repeat, from its metrics.
OUTCOME_KEYS = (
    "fell", "cost", "distance_m", "steps", "steps_planned", "velocity_rmse_mps",
    "touchdown_lag_median_s", "touchdown_lag_max_s", "footstep_error_max_m",
    "controller_step_ms_median", "controller_step_ms_p95",
)  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--duration", type=float, default=5.0, help="simulated time, s")
    parser.add_argument("--repeats", type=int, default=3, help="rollouts to time (>= 1)")
    add_arguments(parser)
    parser.add_argument("--all-cores", action="store_true", help="do not pin to one core")
    args = parser.parse_args()
    if not args.duration > 0 or args.repeats < 1:
        parser.error("--duration must be > 0 and --repeats >= 1")
    base = WalkConfig(duration=args.duration)
    config = dataclasses.replace(
        base, controller=configured(base.controller, args.backend, args.kernels)
    )
    if not args.all_cores and hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    walls, outcomes = [], []
    plant_step_before = plant_step_seconds()
    for _ in range(args.repeats):
        rollout = run_rollout(config)
        m = rollout.metrics
        walls.append(float(m["wall_time_s"]))
        outcomes.append({key: m[key] for key in OUTCOME_KEYS})
    median = statistics.median(walls)
    plant_step_s = 0.5 * (plant_step_before + plant_step_seconds())
    costs = [float(o["cost"]) for o in outcomes]
    print(
        json.dumps(
            {
                **recorded(config.controller),
                "duration_s": args.duration,
                "repeats": args.repeats,
                "rollout_wall_s": median,
                "rollout_wall_s_all": walls,
                "real_time_factor": median / args.duration,
                "plant_step_ms": 1e3 * plant_step_s,
                "rollout_in_plant_steps": median / plant_step_s,
                "cost_all": costs,
                "fell_all": [bool(o["fell"]) for o in outcomes],
                "cost_identical": len({c.hex() for c in costs}) == 1,
                "outcomes": outcomes,
                "machine": {
                    "cpu_count": os.cpu_count(),
                    "platform": platform.platform(),
                    "python": platform.python_version(),
                    "drake": importlib.metadata.version("drake"),
                },
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    from rwalk_drake.common.runtime import configure_process

    configure_process()  # One BLAS thread, as the rwalk command line runs.
    main()
