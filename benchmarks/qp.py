"""Times the walking QP: coefficient update plus OsqpSolver solve per replanning.

Walks open loop (each replanning starts from the previous plan's prediction)
at the configured desired velocity and prints one JSON object with the median
and 95th percentile over the replannings, in ms, and ``plant_step_ms``, one
0.002 s SAP step of the simulated plant measured in the same run
(``benchmarks/plant_step.py``).
"""

import argparse
import json
import os
import platform

import numpy as np
from plant_step import plant_step_seconds

from rwalk_drake.planning.config import PatternGeneratorConfig
from rwalk_drake.planning.pattern_generator import PatternGenerator


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--replannings", type=int, default=300, help="number of QPs (>= 1)")
    parser.add_argument("--beta", type=float, default=1.0)
    parser.add_argument("--gamma", type=float, default=1.0)
    parser.add_argument("--vx", type=float, default=0.3, help="desired forward velocity (m/s)")
    args = parser.parse_args()
    if args.replannings < 1:
        parser.error("--replannings must be >= 1")
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})  # one core
    c = PatternGeneratorConfig(beta=args.beta, gamma=args.gamma)
    c.desired_velocity = [args.vx, 0.0, 0.0]
    c.validate()
    pg = PatternGenerator(c, open_loop=True)
    plan = pg.plan(pg.CreateDefaultContext())
    times, failures = [], 0
    plant_step_before = plant_step_seconds()
    for i in range(args.replannings):
        t = c.start_time + i * c.sampling_period
        state = np.array(
            [plan.com_position(t)[:2], plan.com_velocity(t)[:2], plan.com_acceleration(t)[:2]]
        )
        plan, ok = pg.compute_plan(t, plan, state)
        failures += not ok
        if ok:
            times.append(plan.solve_ms)
    times = np.array(times)
    plant_step_s = 0.5 * (plant_step_before + plant_step_seconds())
    print(
        json.dumps(
            {
                "qp_solve_ms_median": round(float(np.median(times)), 4),
                "qp_solve_ms_p95": round(float(np.percentile(times, 95)), 4),
                "qp_solve_ms_max": round(float(np.max(times)), 4),
                "replannings": args.replannings,
                "failures": failures,
                "num_variables": pg.qp.num_variables,
                "num_constraints": pg.qp.num_constraints,
                "beta": args.beta,
                "gamma": args.gamma,
                "desired_velocity_mps": args.vx,
                "plant_step_ms": 1e3 * plant_step_s,
                "machine": platform.machine(),
            }
        )
    )


if __name__ == "__main__":
    from rwalk_drake.common.runtime import configure_process

    configure_process()  # One BLAS thread, as the rwalk command line runs.
    main()
