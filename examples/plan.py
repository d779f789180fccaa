"""Plans a walk open loop with the pattern generator and draws it.

Writes OUT/plan_top_view.png (footsteps as rectangles, CoM and ZMP paths) and
OUT/plan_time_series.png (CoM, ZMP against the support foot's limits, RCoF
against the assumed friction pyramid).
"""

import argparse
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Rectangle

from rwalk_drake.planning.config import PatternGeneratorConfig
from rwalk_drake.planning.pattern_generator import PatternGenerator


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=10, help="footsteps to plan (>= 1)")
    parser.add_argument("--beta", type=float, default=1.0, help="ZMP weight (m^-2)")
    parser.add_argument("--gamma", type=float, default=1.0, help="RCoF weight")
    parser.add_argument("--vx", type=float, default=0.3, help="desired velocity (m/s)")
    parser.add_argument("--out", type=Path, default=Path("docs"), help="output folder")
    args = parser.parse_args()
    if args.steps < 1:
        parser.error("--steps must be >= 1")
    c = PatternGeneratorConfig(beta=args.beta, gamma=args.gamma)
    c.desired_velocity = [args.vx, 0.0, 0.0]
    c.validate()
    args.out.mkdir(parents=True, exist_ok=True)

    pg = PatternGenerator(c, open_loop=True)
    plan = pg.plan(pg.CreateDefaultContext())
    duration = c.initial_double_support_duration + (args.steps + 0.5) * c.step_period
    dt = 0.01
    rows, footsteps, failures = [], {}, 0
    for i in range(round(duration / c.sampling_period) + 1):
        t = c.start_time + i * c.sampling_period
        state = np.array(
            [plan.com_position(t)[:2], plan.com_velocity(t)[:2], plan.com_acceleration(t)[:2]]
        )
        plan, ok = pg.compute_plan(t, plan, state)
        failures += not ok
        for f in plan.footsteps:
            if f.touchdown_time <= t + 1e-9 or f.index not in footsteps:
                footsteps[f.index] = f
        for tau in np.arange(t, t + c.sampling_period - 1e-9, dt):
            k = pg.gait.constraint_footstep(tau)
            centre = plan.footstep(k).xy if k >= 0 else None
            rows.append((tau, plan.com_position(tau), plan.zmp(tau), plan.rcof(tau), centre))
    footsteps = {k: f for k, f in footsteps.items() if f.touchdown_time <= duration}
    ts = np.array([r[0] for r in rows])
    com = np.array([r[1] for r in rows])
    zmp = np.array([r[2] for r in rows])
    mu = np.array([r[3] for r in rows])

    fig, ax = plt.subplots(figsize=(10, 3.5))
    for f in footsteps.values():
        colour = "tab:blue" if f.side == "left" else "tab:red"
        L, W = c.foot_length, c.foot_width
        corner = f.xy - np.array([L / 2, W / 2])
        ax.add_patch(
            Rectangle(corner, L, W, angle=math.degrees(f.yaw), fill=False, edgecolor=colour, lw=1.5)
        )
        m = c.zmp_margin
        ax.add_patch(
            Rectangle(
                corner + m, L - 2 * m, W - 2 * m, fill=False, edgecolor=colour, lw=0.5, ls=":"
            )
        )
        ax.text(f.xy[0], f.xy[1], str(f.index), ha="center", va="center", fontsize=7)
    ax.plot(com[:, 0], com[:, 1], "k-", label="CoM")
    ax.plot(zmp[:, 0], zmp[:, 1], "g-", lw=1, label="ZMP")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(
        f"Walking plan, {args.steps} steps at {args.vx} m/s "
        f"(beta={args.beta:g}, gamma={args.gamma:g})"
    )
    ax.legend(loc="upper left")
    ax.autoscale_view()
    fig.tight_layout()
    fig.savefig(args.out / "plan_top_view.png", dpi=120)
    plt.close(fig)

    fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    hx = c.foot_length / 2 - c.zmp_margin
    hy = c.foot_width / 2 - c.zmp_margin
    lo = np.array([(r[4] if r[4] is not None else [np.nan, np.nan]) for r in rows])
    for a, name in enumerate("xy"):
        ax = axes[a]
        ax.plot(ts, com[:, a], "k-", label=f"CoM {name}")
        ax.plot(ts, zmp[:, a], "g-", label=f"ZMP {name}")
        h = hx if a == 0 else hy
        ax.plot(ts, lo[:, a] - h, "r:", lw=1, label="support limits")
        ax.plot(ts, lo[:, a] + h, "r:", lw=1)
        ax.set_ylabel(f"{name} (m)")
        ax.legend(loc="upper left", fontsize=8)
    bound = c.friction_coefficient / math.sqrt(2.0)
    axes[2].plot(ts, mu[:, 0], label="RCoF x")
    axes[2].plot(ts, mu[:, 1], label="RCoF y")
    axes[2].plot(ts, np.linalg.norm(mu, axis=1), "k-", lw=0.8, label="|RCoF|")
    for b in (-bound, bound):
        axes[2].axhline(b, color="r", ls=":", lw=1)
    axes[2].set_ylabel("RCoF (-)")
    axes[2].set_xlabel("time (s)")
    axes[2].legend(loc="upper left", fontsize=8)
    axes[0].set_title(f"CoM, ZMP and RCoF ({failures} QP failures)")
    fig.tight_layout()
    fig.savefig(args.out / "plan_time_series.png", dpi=120)
    plt.close(fig)
    print(f"wrote {args.out / 'plan_top_view.png'} and {args.out / 'plan_time_series.png'}")


if __name__ == "__main__":
    from rwalk_drake.common.runtime import configure_process

    configure_process()  # One BLAS thread, as the rwalk command line runs.
    main()
