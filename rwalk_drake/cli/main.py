"""The ``rwalk`` command line: a thin layer over the Python API.

Every sub-command checks its arguments up front and reports a bad input as one
line on stderr with a non-zero exit status, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys
import time
from collections.abc import Callable, Sequence

from rwalk_drake.cli import options
from rwalk_drake.cli.options import EXIT_BAD_INPUT, OneLineParser
from rwalk_drake.cli.viewer import (
    MESHCAT_HELP,
    keep_viewer,
    live_meshcat,
    quiet_meshcat_servers,
)
from rwalk_drake.common.errors import RwalkError
from rwalk_drake.common.runtime import configure_process


def _write_json(path: pathlib.Path, data: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=2) + "\n")


def _cmd_stand(args: argparse.Namespace) -> int:
    from rwalk_drake.robot.humanoid import PlantConfig
    from rwalk_drake.sim.standing import StandingConfig, simulate_standing

    config = StandingConfig(
        duration=args.duration,
        plant=PlantConfig(time_step=args.time_step, friction=args.friction),
    )
    config.validate()
    start = time.perf_counter()
    with options.output_folder(args.out) as out:
        print(f"rwalk stand: simulating {args.duration:g} s of standing under a joint PD ...")
        meshcat = live_meshcat(args)
        result = simulate_standing(
            config, html=out / "replay.html" if args.html else None, meshcat=meshcat
        )
    wall = time.perf_counter() - start
    metrics = {
        "sim_time_s": float(result.time[-1]),
        "wall_time_s": wall,
        "pelvis_height_start_m": float(result.pelvis_height[0]),
        "pelvis_height_final_m": float(result.pelvis_height[-1]),
        "pelvis_height_min_m": float(result.pelvis_height.min()),
    }
    _write_json(out / "metrics.json", metrics)
    print(f"rwalk stand: wrote {out / 'metrics.json'}")
    if result.html is not None:
        print(f"rwalk stand: wrote {result.html} (open it in a browser, works offline)")
    keep_viewer(args, meshcat)
    return 0


def _cmd_walk(args: argparse.Namespace) -> int:
    from rwalk_drake.experiment.scenarios import make_walk_config
    from rwalk_drake.plotting.walk import plot_rollout
    from rwalk_drake.sim.rollout import run_rollout

    experiment = options.experiment_from_args(args, options.weights_from_args(args))
    walk = experiment.walk
    pg = walk.pattern_generator
    config = make_walk_config(
        walk.scenario if args.scenario is None else args.scenario,
        pg.beta,
        pg.gamma,
        seed=walk.seed if args.seed is None else args.seed,
        duration=args.duration,
        randomised=args.randomised,
        base=walk,
        scenarios=experiment.scenarios,
    )
    pg = config.pattern_generator

    def progress(sim_time: float, wall_time: float) -> None:
        rate = sim_time / wall_time if wall_time > 0 else float("nan")
        left = (config.duration - sim_time) / rate if rate > 0 else float("nan")
        print(
            f"  t = {sim_time:5.1f} / {config.duration:g} s   wall {wall_time:6.1f} s   "
            f"(about {left:.0f} s left)",
            flush=True,
        )

    with options.output_folder(args.out) as out:
        print(
            f"rwalk walk: scenario {config.scenario}, beta {pg.beta:g}, gamma {pg.gamma:g}, "
            f"{config.duration:g} s at {pg.desired_velocity[0]:g} m/s, seed {config.seed}",
            flush=True,
        )
        meshcat = live_meshcat(args)
        rollout = run_rollout(
            config,
            html=out / "replay.html" if args.html else None,
            progress=progress,
            meshcat=meshcat,
        )
    rollout.save(out)
    plot_rollout(
        rollout.arrays,
        out / "rollout.png",
        title=f"{config.scenario}: beta {pg.beta:g}, gamma {pg.gamma:g}, J = {rollout.cost:.2f}",
    )
    m = rollout.metrics
    state = (
        f"FELL ({rollout.fall_reason}) at t = {m['sim_time_s']:.2f} s" if rollout.fell else "walked"
    )
    print(
        f"rwalk walk: {state}; J = {m['cost']:.3f}, distance {m['distance_m']:.2f} m, "
        f"{m['steps']} steps, velocity RMSE {m['velocity_rmse_mps']:.3f} m/s, "
        f"wall {m['wall_time_s']:.1f} s"
    )
    written = ["metrics.json", "rollout.npz", "rollout.png"] + (
        ["replay.html"] if args.html else []
    )
    print(f"rwalk walk: wrote {', '.join(str(out / name) for name in written)}")
    keep_viewer(args, meshcat)
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``rwalk`` with all its sub-commands."""
    parser = OneLineParser(
        prog="rwalk",
        description="Robust humanoid walking in Drake: LIPM pattern generator, iLQG, "
        "Bayesian optimisation of the planner weights.",
    )
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    _add_stand(commands)
    _add_walk(commands)
    _add_tune(commands)
    _add_validate(commands)
    return parser


def _add_stand(commands: argparse._SubParsersAction) -> None:
    from rwalk_drake.sim.standing import StandingConfig

    defaults = StandingConfig()
    stand = commands.add_parser(
        "stand",
        help="simulate the humanoid standing under a joint PD",
        description="Simulate the humanoid holding its standing pose under Drake's "
        "actuator PD; write DIR/metrics.json and, with --html, DIR/replay.html.",
    )
    stand.add_argument(
        "--duration",
        type=options.positive_float,
        default=defaults.duration,
        help=f"simulated time, s (default: {defaults.duration:g})",
    )
    stand.add_argument(
        "--time-step",
        type=options.positive_float,
        default=defaults.plant.time_step,
        help=f"plant step, s (default: {defaults.plant.time_step:g})",
    )
    stand.add_argument(
        "--friction",
        type=options.non_negative_float,
        default=defaults.plant.friction,
        help=f"ground friction coefficient (default: {defaults.plant.friction:g})",
    )
    stand.add_argument("--out", default="out/stand", help="output folder (default: out/stand)")
    stand.add_argument("--html", action="store_true", help="write DIR/replay.html")
    stand.add_argument("--meshcat", action="store_true", help=MESHCAT_HELP)
    stand.set_defaults(run=_cmd_stand)


def _add_walk(commands: argparse._SubParsersAction) -> None:
    from rwalk_drake.sim.diagram import WalkConfig

    defaults = WalkConfig()
    walk = commands.add_parser(
        "walk",
        help="simulate one walking rollout and score it",
        description="Simulate one walk (pattern generator + iLQG + plant) under a "
        "disturbance scenario; write DIR/metrics.json, DIR/rollout.npz, DIR/rollout.png "
        "and, with --html, DIR/replay.html.",
    )
    options.add_scenario_option(walk, None)
    options.add_weight_options(
        walk, f"default: the configuration's, {defaults.pattern_generator.beta:g}"
    )
    walk.add_argument(
        "--duration",
        type=options.positive_float,
        help=f"simulated time, s (default: the configuration's, {defaults.duration:g})",
    )
    walk.add_argument("--seed", type=options.non_negative_int, help="seed of the rollout")
    walk.add_argument(
        "--randomised",
        action="store_true",
        help="draw the disturbance from the scenario's ranges with the seed",
    )
    options.add_experiment_options(walk)
    walk.add_argument("--out", default="out/walk", help="output folder (default: out/walk)")
    walk.add_argument("--html", action="store_true", help="write DIR/replay.html")
    walk.add_argument("--meshcat", action="store_true", help=MESHCAT_HELP)
    walk.set_defaults(run=_cmd_walk)


def _add_tune(commands: argparse._SubParsersAction) -> None:
    from rwalk_drake.cli import tuning as cli_tuning

    defaults = cli_tuning.DEFAULTS
    names = " and ".join(defaults.names)
    bounds = ", ".join(f"{d.high:g}" for d in defaults.dimensions)
    low, high = defaults.dimensions[0].low, defaults.dimensions[0].high
    tune = commands.add_parser(
        "tune",
        help="Bayesian optimisation of the pattern generator's weights",
        description=f"Tune {names} in [{low:g}, {high:g}] (alpha = {defaults.alpha:g}) with "
        "a Gaussian-process surrogate against full-body rollouts of a scenario, starting at "
        f"({bounds}). Writes DIR/evaluations.jsonl as it goes (--resume continues it), then "
        "DIR/result.json, DIR/convergence.png, DIR/surrogate.png, DIR/best_replay.html "
        "and DIR/recommended_replay.html (and, with --confirm, DIR/confirmation.json).",
    )
    cli_tuning.add_tune_arguments(tune)
    tune.set_defaults(run=cli_tuning.run_tune_command)


def _add_validate(commands: argparse._SubParsersAction) -> None:
    from rwalk_drake.cli import tuning as cli_tuning
    from rwalk_drake.tuning.robustness import DEFAULT_TRIALS

    validate = commands.add_parser(
        "validate",
        help="robustness of given weights on randomised disturbances",
        description=f"Run N rollouts (default {DEFAULT_TRIALS}) of a scenario with "
        "disturbances drawn from its ranges (seeded, held out from the tuning's seeds) and "
        "write DIR/validation.json (trials, falls, fall_rate with its Wilson 95% interval "
        "fall_rate_ci95, cost_mean with its bootstrap 95% interval cost_mean_ci95, "
        "cost_std; with --compare, the second setting on the same disturbances and the "
        "paired difference).",
    )
    cli_tuning.add_validate_arguments(validate)
    validate.set_defaults(run=cli_tuning.run_validate_command)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``rwalk`` console script; returns the exit status."""
    configure_process()
    quiet_meshcat_servers()
    parser = build_parser()
    args = parser.parse_args(argv)
    run: Callable[[argparse.Namespace], int] = args.run
    try:
        return run(args)
    except RwalkError as err:
        print(f"rwalk {args.command}: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as err:  # An output folder that cannot be written, a full disk.
        print(f"rwalk {args.command}: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print(f"rwalk {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
