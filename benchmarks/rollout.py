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
"""

import argparse
import importlib.metadata
import json
import os
import platform
import statistics

from plant_step import plant_step_seconds

from rwalk_drake.sim.diagram import WalkConfig
from rwalk_drake.sim.rollout import run_rollout


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--duration", type=float, default=5.0, help="simulated time, s")
    parser.add_argument("--repeats", type=int, default=3, help="rollouts to time (>= 1)")
    parser.add_argument("--all-cores", action="store_true", help="do not pin to one core")
    args = parser.parse_args()
    if not args.duration > 0 or args.repeats < 1:
        parser.error("--duration must be > 0 and --repeats >= 1")
    if not args.all_cores and hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    walls, outcomes = [], []
    plant_step_before = plant_step_seconds()
    for _ in range(args.repeats):
        rollout = run_rollout(WalkConfig(duration=args.duration))
        m = rollout.metrics
        walls.append(float(m["wall_time_s"]))
        outcomes.append(
            {key: m[key] for key in (
                "fell", "cost", "distance_m", "steps", "steps_planned", "velocity_rmse_mps",
                "touchdown_lag_median_s", "touchdown_lag_max_s", "footstep_error_max_m",
                "controller_step_ms_median", "controller_step_ms_p95",
            )}
        )  # fmt: skip
    median = statistics.median(walls)
    plant_step_s = 0.5 * (plant_step_before + plant_step_seconds())
    print(
        json.dumps(
            {
                "duration_s": args.duration,
                "repeats": args.repeats,
                "rollout_wall_s": median,
                "rollout_wall_s_all": walls,
                "real_time_factor": median / args.duration,
                "plant_step_ms": 1e3 * plant_step_s,
                "rollout_in_plant_steps": median / plant_step_s,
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
