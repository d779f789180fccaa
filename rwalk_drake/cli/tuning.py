"""The ``rwalk tune`` and ``rwalk validate`` sub-commands.

They are plugged into :mod:`rwalk_drake.cli.main`.

Each command is a pair: ``add_*_arguments(parser)`` declares the options on
its sub-parser and ``run_*_command(args) -> int`` runs it. Bad input raises a
:class:`~rwalk_drake.common.errors.RwalkError` subclass, which ``rwalk``'s ``main``
prints as one line.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import math
import sys
import warnings
from collections.abc import Iterator
from pathlib import Path

from rwalk_drake.cli import options
from rwalk_drake.cli.viewer import keep_viewer, live_meshcat
from rwalk_drake.common.errors import ConfigError
from rwalk_drake.experiment.yaml_loading import load_typed
from rwalk_drake.tuning.executors import DEFAULT_SCHEDULER_TIMEOUT, EXECUTORS
from rwalk_drake.tuning.tuner import (
    LOG_NAME,
    WEIGHT_NAMES,
    TuningConfig,
    dimensions_for,
    tune,
)


def _number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got '{text}'") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got '{text}'")
    return value


def _names(text: str) -> list[str]:
    return [name.strip() for name in text.split(",") if name.strip()]


@contextlib.contextmanager
def _warnings_as_lines(command: str) -> Iterator[None]:
    """Shows warnings as ``rwalk COMMAND: warning: ...`` lines on stderr."""

    def show(message, category, filename, lineno, file=None, line=None):
        print(f"rwalk {command}: warning: {message}", file=sys.stderr)

    with warnings.catch_warnings():
        warnings.simplefilter("always")
        warnings.showwarning = show
        yield


def _add_common(parser: argparse.ArgumentParser, default_out: str) -> None:
    options.add_scenario_option(parser, None)
    parser.add_argument("--seed", type=int, default=None, help="random seed (default: 0)")
    parser.add_argument(
        "--workers", type=int, default=None, help="evaluations at once (default: 2)"
    )
    parser.add_argument(
        "--executor",
        choices=EXECUTORS,
        default=None,
        help="local processes, or a Dask cluster (needs --scheduler; default: local)",
    )
    parser.add_argument(
        "--scheduler", default=None, help="Dask scheduler address, e.g. tcp://host:8786"
    )
    parser.add_argument(
        "--scheduler-timeout",
        type=_number,
        default=None,
        help=f"seconds to wait for the scheduler (default: {DEFAULT_SCHEDULER_TIMEOUT:g})",
    )
    parser.add_argument(
        "--duration",
        type=_number,
        default=None,
        help="simulated time per rollout, s (default: 5)",
    )
    options.add_experiment_options(parser)
    parser.add_argument(
        "--out", default=default_out, help=f"output folder (default: {default_out})"
    )


def add_tune_arguments(parser: argparse.ArgumentParser) -> None:
    """Declares the options of ``rwalk tune`` on its sub-parser."""
    parser.add_argument(
        "--calls", type=int, default=None, help="number of evaluations (default: 30)"
    )
    _add_common(parser, "out/tune")
    options.add_weight_options(parser, "fixed, for a weight not searched")
    parser.add_argument(
        "--resume", action="store_true", help="continue the run logged in DIR/evaluations.jsonl"
    )
    parser.add_argument(
        "--dimensions",
        type=_names,
        default=None,
        metavar="NAMES",
        help="comma-separated weights to search, from "
        f"{', '.join(WEIGHT_NAMES)} (default: beta,gamma)",
    )
    parser.add_argument(
        "--tuning-config",
        default=None,
        metavar="FILE.yaml",
        help="a TuningConfig YAML (bounds, acquisition, ...); options given override it",
    )
    parser.add_argument(
        "--no-replay", action="store_true", help="do not write DIR/best_replay.html"
    )
    parser.add_argument(
        "--meshcat",
        action="store_true",
        help="show the best weights' rollout live in Drake's Meshcat on localhost (URL printed)",
    )


def tuning_config_from_args(args: argparse.Namespace) -> TuningConfig:
    """The TuningConfig of ``rwalk tune``'s arguments (validated)."""
    config = TuningConfig()
    if args.tuning_config:
        # The typed loader turns malformed YAML and wrong types into one line.
        config = load_typed(
            TuningConfig,
            source=f"tuning config file '{args.tuning_config}'",
            filename=args.tuning_config,
        )
    overrides = {
        "scenario": args.scenario,
        "calls": args.calls,
        "seed": args.seed,
        "workers": args.workers,
        "executor": args.executor,
        "scheduler": args.scheduler,
        "scheduler_timeout": args.scheduler_timeout,
        "duration": args.duration,
        "config_file": args.config,
    }
    config = dataclasses.replace(config, **{k: v for k, v in overrides.items() if v is not None})
    if args.dimensions is not None:
        config.dimensions = dimensions_for(args.dimensions)
    config.validate()
    return config


def _replay_writer(config: TuningConfig, args: argparse.Namespace):
    """``replay(weights, path)``: one rollout of the best weights recorded to HTML.

    With ``--meshcat`` the rollout is also drawn live in a Meshcat on loopback.
    """

    def replay(weights: dict[str, float], path: Path) -> None:
        from rwalk_drake.experiment.evaluation import evaluate

        print(f"rwalk tune: recording the best weights' rollout to {path} ...")
        meshcat = live_meshcat(args)
        evaluate(
            weights, config.scenario, config.duration, config.seed, config.config_file,
            html=path, meshcat=meshcat,
        )  # fmt: skip
        keep_viewer(args, meshcat)

    return replay


def _experiment_file(args: argparse.Namespace, out: Path, fixed: dict[str, float]) -> str | None:
    """The experiment file the evaluations read: ``--config`` as given, or, when
    ``--set`` or fixed weights change it, the merged configuration written to
    ``out/experiment.yaml``. Loads and checks it first (before anything runs)."""
    experiment = options.experiment_from_args(args, fixed)
    if args.scenario is not None:
        experiment.scenario(args.scenario)
    if not (args.overrides or fixed):
        return args.config
    log = out / LOG_NAME
    has_run = log.exists() and log.stat().st_size > 0
    return str(options.write_experiment(experiment, out, replace=not has_run))


def _fixed_weights(args: argparse.Namespace, config: TuningConfig) -> dict[str, float]:
    """The weights given on the command line for ``tune``: alpha sets the
    objective's fixed alpha, the others are fixed in the pattern generator; a
    searched weight cannot be fixed."""
    weights = options.weights_from_args(args)
    if "alpha" in weights:
        config.alpha = weights.pop("alpha")
    searched = [name for name in weights if name in config.names]
    if searched:
        raise ConfigError(
            f"weight {searched[0]} is searched (dimensions {config.names}); "
            "--beta/--gamma/--weight fix only the weights that are not searched"
        )
    return weights


def run_tune_command(args: argparse.Namespace) -> int:
    """Runs ``rwalk tune``; returns the exit status."""
    config = tuning_config_from_args(args)
    fixed = _fixed_weights(args, config)
    config.validate()
    out = options.writable_folder(args.out)
    config.config_file = _experiment_file(args, out, fixed)
    names = ", ".join(config.names)
    print(
        f"rwalk tune: {config.calls} calls over ({names}) on scenario '{config.scenario}', "
        f"{config.workers} at once ({config.executor}), seed {config.seed}, into {out}"
    )
    with _warnings_as_lines("tune"):
        result = tune(
            config,
            out,
            resume=args.resume,
            replay=None if args.no_replay else _replay_writer(config, args),
        )
    print(
        f"rwalk tune: best J={result.best_cost:.4g}; wrote {out / 'result.json'}, "
        "convergence.png, surrogate.png"
    )
    return 0


def add_validate_arguments(parser: argparse.ArgumentParser) -> None:
    """Declares the options of ``rwalk validate`` on its sub-parser."""
    options.add_weight_options(parser, "the weights to validate")
    parser.add_argument(
        "--trials", type=int, default=10, help="randomised disturbances (default: 10)"
    )
    _add_common(parser, "out/validate")


def run_validate_command(args: argparse.Namespace) -> int:
    """Runs ``rwalk validate``; returns the exit status."""
    from rwalk_drake.tuning.robustness import VALIDATION_NAME, validate

    weights = options.weights_from_args(args)
    if not weights:
        raise ConfigError("give the weights to validate: --beta and --gamma (or --weight).")
    scenario = args.scenario or "none"
    executor = args.executor or "local"
    if executor == "dask" and not args.scheduler:
        raise ConfigError("--executor dask needs --scheduler ADDRESS.")
    out = options.writable_folder(args.out)
    config_file = _experiment_file(args, out, {})
    print(
        f"rwalk validate: {args.trials} randomised trials of {weights} on scenario "
        f"'{scenario}' into {out}"
    )
    summary = validate(
        {"alpha": 1.0, **weights},
        scenario,
        args.trials,
        seed=0 if args.seed is None else args.seed,
        workers=2 if args.workers is None else args.workers,
        executor=executor,
        scheduler=args.scheduler or "",
        scheduler_timeout=args.scheduler_timeout or DEFAULT_SCHEDULER_TIMEOUT,
        duration=5.0 if args.duration is None else args.duration,
        config_file=config_file,
        out_dir=out,
    )
    print(
        f"rwalk validate: {summary['falls']}/{summary['trials']} falls "
        f"(rate {summary['fall_rate']:.2f}), J = {summary['cost_mean']:.4g} "
        f"+- {summary['cost_std']:.4g}; wrote {out / VALIDATION_NAME}"
    )
    return 0
