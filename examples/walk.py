"""Simulates one walk of the humanoid and writes its metrics, arrays, plot and replay.

The pattern generator (LIPM QP, replanned every 0.1 s from the measured CoM)
and the whole-body iLQG controller (torques every 0.01 s) walk the 27-DoF
humanoid in a Drake MultibodyPlant. Writes OUT/metrics.json, OUT/rollout.npz,
OUT/rollout.png and, with --html, OUT/replay.html (opens offline).

    python examples/walk.py --duration 10 --html
    python examples/walk.py --scenario push --beta 400 --gamma 2
"""

import argparse
import json
import pathlib

from rwalk_drake.common.errors import RwalkError
from rwalk_drake.experiment.scenarios import SCENARIOS, make_walk_config
from rwalk_drake.plotting.walk import plot_rollout
from rwalk_drake.sim.rollout import run_rollout


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--scenario", choices=SCENARIOS, default="none")
    parser.add_argument("--beta", type=float, default=1.0, help="ZMP weight, in [0, 1000]")
    parser.add_argument("--gamma", type=float, default=1.0, help="RCoF weight, in [0, 1000]")
    parser.add_argument("--duration", type=float, default=10.0, help="simulated time, s")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=pathlib.Path, default=pathlib.Path("out/walk_example"))
    parser.add_argument("--html", action="store_true", help="write OUT/replay.html")
    args = parser.parse_args()
    if args.duration <= 0:
        parser.error("--duration must be > 0")

    try:
        config = make_walk_config(
            args.scenario, args.beta, args.gamma, seed=args.seed, duration=args.duration
        )
    except RwalkError as err:
        parser.error(str(err))
    rollout = run_rollout(
        config,
        html=args.out / "replay.html" if args.html else None,
        progress=lambda t, wall: print(f"t = {t:4.1f} s  (wall {wall:5.1f} s)", flush=True),
    )
    rollout.save(args.out)
    plot_rollout(rollout.arrays, args.out / "rollout.png", title=f"{args.scenario}")
    print(json.dumps(rollout.metrics, indent=2))


if __name__ == "__main__":
    from rwalk_drake.common.runtime import configure_process

    configure_process()  # One BLAS thread, as the rwalk command line runs.
    main()
