"""Times one step of the simulated plant (SAP, 0.002 s), the unit other benchmarks divide by.

The humanoid stands on its 8 sole corners (the standing pose, zero velocity,
zero torques); one step is ``EvalUniquePeriodicDiscreteUpdate`` after the
state is set again (so no cached result is reused). Reports the median over
``--steps`` steps in ms, on one core. Run alone it prints one JSON object;
``benchmarks/controller.py`` and ``benchmarks/rollout.py`` call
:func:`plant_step_seconds` in the same run to report their times in plant steps.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time

import numpy as np
from pydrake.systems.framework import DiagramBuilder

from rwalk_drake.robot.humanoid import PlantConfig, add_humanoid_plant

PLANT_DT = 0.002


def plant_step_seconds(steps: int = 300) -> float:
    """Median wall time of one 0.002 s SAP step of the standing humanoid, s."""
    builder = DiagramBuilder()
    parts = add_humanoid_plant(
        builder, PlantConfig(time_step=PLANT_DT), use_sampled_output_ports=False
    )
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant = parts.plant
    plant_context = plant.GetMyMutableContextFromRoot(context)
    x = np.concatenate([parts.humanoid.standing_positions(), np.zeros(plant.num_velocities())])
    plant.get_actuation_input_port().FixValue(plant_context, np.zeros(plant.num_actuators()))
    times = []
    for _ in range(steps):
        plant.SetPositionsAndVelocities(plant_context, x)
        tic = time.perf_counter()
        plant.EvalUniquePeriodicDiscreteUpdate(plant_context)
        times.append(time.perf_counter() - tic)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=300, help="steps to time (>= 1)")
    parser.add_argument("--all-cores", action="store_true", help="do not pin to one core")
    args = parser.parse_args()
    if args.steps < 1:
        parser.error("--steps must be >= 1")
    if not args.all_cores and hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    print(json.dumps({"plant_step_ms": 1e3 * plant_step_seconds(args.steps)}, indent=2))


if __name__ == "__main__":
    from rwalk_drake.common.runtime import configure_process

    configure_process()  # One BLAS thread, as the rwalk command line runs.
    main()
