"""Plans a walk open loop with the pattern generator and draws it.

Writes OUT/plan_top_view.png (footsteps as soles with their ZMP margins, CoM
and ZMP paths) and OUT/plan_time_series.png (CoM and ZMP, forward as x - v t,
within the support region: the stance sole less its margin in single support,
the hull of both soles in double support; the RCoF against the assumed
friction pyramid).

    python examples/plan.py --out docs
"""

import argparse
from pathlib import Path

import numpy as np

from rwalk_drake.planning.config import PatternGeneratorConfig
from rwalk_drake.planning.pattern_generator import PatternGenerator
from rwalk_drake.plotting.plan import PlanSamples, plot_plan


def sample_plan(config: PatternGeneratorConfig, steps: int, dt: float = 0.01) -> PlanSamples:
    """Replan every sampling period from the plan's own state (open loop) and sample it.

    Args:
        config: The pattern generator (validated).
        steps: Footsteps to plan, >= 1.
        dt: Sample period of the figures, s.
    """
    pg = PatternGenerator(config, open_loop=True)
    plan = pg.plan(pg.CreateDefaultContext())
    duration = config.initial_double_support_duration + (steps + 0.5) * config.step_period
    rows, footsteps, failures = [], {}, 0
    for i in range(round(duration / config.sampling_period) + 1):
        t = config.start_time + i * config.sampling_period
        state = np.array(
            [plan.com_position(t)[:2], plan.com_velocity(t)[:2], plan.com_acceleration(t)[:2]]
        )
        plan, ok = pg.compute_plan(t, plan, state)
        failures += not ok
        for f in plan.footsteps:
            if f.touchdown_time <= t + 1e-9 or f.index not in footsteps:
                footsteps[f.index] = f
        for tau in np.arange(t, t + config.sampling_period - 1e-9, dt):
            rows.append((tau, plan.com_position(tau)[:2], plan.zmp(tau), plan.rcof(tau)))
    end = config.start_time + duration
    return PlanSamples(
        time=np.array([r[0] for r in rows]),
        com=np.array([r[1] for r in rows]),
        zmp=np.array([r[2] for r in rows]),
        rcof=np.array([r[3] for r in rows]),
        footsteps={k: f for k, f in footsteps.items() if f.touchdown_time <= end},
        gait=pg.gait,
        foot_length=config.foot_length,
        foot_width=config.foot_width,
        zmp_margin=config.zmp_margin,
        friction=config.friction_coefficient,
        velocity=float(config.desired_velocity[0]),
        beta=config.beta,
        gamma=config.gamma,
        failures=failures,
    )


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--steps", type=int, default=10, help="footsteps to plan (>= 1)")
    parser.add_argument("--beta", type=float, default=1.0, help="ZMP weight (m^-2)")
    parser.add_argument("--gamma", type=float, default=1.0, help="RCoF weight")
    parser.add_argument("--vx", type=float, default=0.3, help="desired velocity (m/s)")
    parser.add_argument("--out", type=Path, default=Path("docs"), help="output folder")
    args = parser.parse_args()
    if args.steps < 1:
        parser.error("--steps must be >= 1")
    config = PatternGeneratorConfig(beta=args.beta, gamma=args.gamma)
    config.desired_velocity = [args.vx, 0.0, 0.0]
    config.validate()
    paths = plot_plan(sample_plan(config, args.steps), args.out)
    print(f"wrote {' and '.join(str(p) for p in paths)}")


if __name__ == "__main__":
    from rwalk_drake.common.runtime import configure_process

    configure_process()  # One BLAS thread, as the rwalk command line runs.
    main()
