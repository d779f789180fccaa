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
import json
import sys
import warnings
from collections.abc import Iterator
from pathlib import Path

from rwalk_drake.cli import options
from rwalk_drake.cli.viewer import keep_viewer, live_meshcat
from rwalk_drake.common.errors import ConfigError
from rwalk_drake.experiment.scenarios import ExperimentConfig
from rwalk_drake.experiment.yaml_loading import load_typed
from rwalk_drake.tuning.aggregates import tail_count
from rwalk_drake.tuning.disturbances import Disturbance
from rwalk_drake.tuning.executors import EXECUTORS
from rwalk_drake.tuning.robustness import DEFAULT_TRIALS
from rwalk_drake.tuning.service import RequestTemplate
from rwalk_drake.tuning.tuner import (
    AGGREGATES,
    COST_TRANSFORMS,
    DISTURBANCE_DRAWS,
    RUN_NAME,
    SEARCH_SPACES,
    WEIGHT_NAMES,
    TuningConfig,
    dimensions_for,
    tune,
)


def _names(text: str) -> list[str]:
    return [name.strip() for name in text.split(",") if name.strip()]


def _weight_list(text: str) -> dict[str, float]:
    weights = {}
    for part in text.split(","):
        name, sep, value = part.partition("=")
        if not sep or not name.strip():
            raise argparse.ArgumentTypeError(f"expected NAME=VALUE,..., got '{text}'")
        weights[name.strip()] = options.finite_float(value)
    return weights


@contextlib.contextmanager
def _warnings_as_lines(command: str) -> Iterator[None]:
    """Shows warnings as ``rwalk COMMAND: warning: ...`` lines on stderr."""

    def show(message, category, filename, lineno, file=None, line=None):
        print(f"rwalk {command}: warning: {message}", file=sys.stderr)

    with warnings.catch_warnings():
        warnings.simplefilter("always")
        warnings.showwarning = show
        yield


#: The defaults the options' help texts show (and ``validate`` uses).
DEFAULTS = TuningConfig()


def _add_common(parser: argparse.ArgumentParser, default_out: str) -> None:
    options.add_scenario_option(parser, None)
    parser.add_argument(
        "--seed", type=int, default=None, help=f"random seed (default: {DEFAULTS.seed})"
    )
    parser.add_argument(
        "--workers",
        type=int,
        default=None,
        help=f"evaluations at once (default: {DEFAULTS.workers})",
    )
    parser.add_argument(
        "--executor",
        choices=EXECUTORS,
        default=None,
        help="local processes, or a Dask cluster (needs --scheduler; default: "
        f"{DEFAULTS.executor})",
    )
    parser.add_argument(
        "--scheduler", default=None, help="Dask scheduler address, e.g. tcp://host:8786"
    )
    parser.add_argument(
        "--scheduler-timeout",
        type=options.finite_float,
        default=None,
        help=f"seconds to wait for the scheduler (default: {DEFAULTS.scheduler_timeout:g})",
    )
    parser.add_argument(
        "--duration",
        type=options.finite_float,
        default=None,
        help=f"simulated time per rollout, s (default: {DEFAULTS.duration:g})",
    )
    options.add_experiment_options(parser)
    parser.add_argument(
        "--out", default=default_out, help=f"output folder (default: {default_out})"
    )


def add_tune_arguments(parser: argparse.ArgumentParser) -> None:
    """Declares the options of ``rwalk tune`` on its sub-parser."""
    parser.add_argument(
        "--calls",
        type=int,
        default=None,
        help=f"number of evaluations (default: {DEFAULTS.calls})",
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
        f"{', '.join(WEIGHT_NAMES)} (default: {','.join(DEFAULTS.names)})",
    )
    parser.add_argument(
        "--tuning-config",
        default=None,
        metavar="FILE.yaml",
        help="a TuningConfig YAML (bounds, acquisition, ...); options given override it",
    )
    parser.add_argument(
        "--no-replay",
        action="store_true",
        help="do not write DIR/best_replay.html and DIR/recommended_replay.html",
    )
    parser.add_argument(
        "--meshcat",
        action="store_true",
        help="show the rollout of the lowest J seen live in Drake's Meshcat on localhost "
        "(URL printed)",
    )
    _add_disturbance_arguments(parser)
    _add_aggregate_arguments(parser)
    _add_confirmation_arguments(parser)
    _add_surrogate_arguments(parser)


def _add_disturbance_arguments(parser: argparse.ArgumentParser) -> None:
    """``--disturbances K`` and ``--draws``."""
    parser.add_argument(
        "--disturbances",
        type=int,
        default=None,
        metavar="K",
        help="score every weight setting on K disturbances drawn from the scenario's "
        "ranges, the same K for the whole run, J their mean or (--aggregate cvar) their "
        "CVaR (default: "
        f"{DEFAULTS.disturbances}; 1 is the nominal disturbance: the paper's setting)",
    )
    parser.add_argument(
        "--draws",
        choices=DISTURBANCE_DRAWS,
        default=None,
        help="how the K >= 2 disturbances are drawn: a Latin hypercube over the scenario's "
        "ranges (stratified: one draw in each of K bands of every range; ends: the same "
        "with the K values evenly spaced from one end of each range to the other, both "
        "included, and push directions evenly around the circle; corner: ends with draw "
        "0 at the lowest friction and the strongest pushes together) or independently "
        f"(default: {DEFAULTS.disturbance_draws})",
    )


def _add_aggregate_arguments(parser: argparse.ArgumentParser) -> None:
    """``--aggregate mean|cvar`` and ``--cvar-fraction F``."""
    parser.add_argument(
        "--aggregate",
        choices=AGGREGATES,
        default=None,
        help="what a call scores from the J of its K rollouts: their mean (the paper's "
        "objective) or their CVaR, the mean of the ceil(F*K) largest (the worst "
        f"rollouts; F below) (default: {DEFAULTS.aggregate})",
    )
    parser.add_argument(
        "--cvar-fraction",
        type=options.finite_float,
        default=None,
        metavar="F",
        help="the fraction F of --aggregate cvar, in (0, 1]: with K = 8 and 0.25 the mean "
        "of the worst 2 rollouts, with F*K not an integer the tail rounded up to whole "
        f"rollouts, 1 the mean (default: {DEFAULTS.cvar_fraction:g})",
    )


def _add_confirmation_arguments(parser: argparse.ArgumentParser) -> None:
    """``--confirm N`` and ``--confirm-trials T``."""
    parser.add_argument(
        "--confirm",
        type=int,
        default=None,
        metavar="N",
        help="after the last call, re-score the N walking calls of lowest surrogate mean "
        "and the walking call of lowest J on fresh randomised disturbances, and recommend "
        "the one with the fewest falls, then the lowest mean J (DIR/confirmation.json; "
        f"default: {DEFAULTS.confirm_candidates}, the call of lowest surrogate mean; a "
        "scenario that randomises nothing is not confirmed; --resume keeps the run's own)",
    )
    parser.add_argument(
        "--confirm-trials",
        type=int,
        default=None,
        metavar="T",
        help="fresh disturbances per confirmed candidate, one rollout each "
        f"(default: {DEFAULTS.confirm_trials})",
    )


def _add_surrogate_arguments(parser: argparse.ArgumentParser) -> None:
    """``--search-space`` and ``--cost-transform``."""
    parser.add_argument(
        "--search-space",
        choices=SEARCH_SPACES,
        default=None,
        help=f"the surrogate's coordinates: log10(1 + w) or w (default: {DEFAULTS.search_space})",
    )
    parser.add_argument(
        "--cost-transform",
        choices=COST_TRANSFORMS,
        default=None,
        help="what the surrogate models: log(1 + J), min(J, cap), log(1 + min(J, cap)) or J "
        f"(default: {DEFAULTS.cost_transform})",
    )


def tuning_config_from_args(args: argparse.Namespace) -> TuningConfig:
    """The TuningConfig of ``rwalk tune``'s arguments (not validated yet: the fixed
    weights may still change its ``alpha``)."""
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
        "disturbances": args.disturbances,
        "disturbance_draws": args.draws,
        "aggregate": args.aggregate,
        "cvar_fraction": args.cvar_fraction,
        "search_space": args.search_space,
        "cost_transform": args.cost_transform,
        "confirm_candidates": args.confirm,
        "confirm_trials": args.confirm_trials,
    }
    if args.resume and not args.tuning_config:
        # A resumed run keeps its confirmation unless the command line changes it.
        for name, value in _earlier_confirmation(Path(args.out)).items():
            if overrides[name] is None:
                overrides[name] = value
    config = dataclasses.replace(config, **{k: v for k, v in overrides.items() if v is not None})
    if args.cvar_fraction is not None and config.aggregate != "cvar":
        raise ConfigError(
            f"cvar_fraction is used only with aggregate 'cvar' (this run: "
            f"'{config.aggregate}'); add --aggregate cvar, or leave --cvar-fraction out."
        )
    if args.dimensions is not None:
        config.dimensions = dimensions_for(args.dimensions)
    return config


def _earlier_confirmation(out: Path) -> dict:
    """``confirm_candidates`` and ``confirm_trials`` of the run in ``out``'s run.json (or none)."""
    try:
        earlier = json.loads((out / RUN_NAME).read_text())["config"]
    except (OSError, ValueError, KeyError, TypeError):
        return {}  # no earlier run, or one that tune itself will judge
    if not isinstance(earlier, dict):
        return {}
    names = ("confirm_candidates", "confirm_trials")
    return {name: earlier[name] for name in names if name in earlier}


def _replay_writer(config: TuningConfig, experiment: ExperimentConfig, args: argparse.Namespace):
    """``replay(weights, path)``: one rollout of ``weights`` (nominal disturbance) to HTML.

    With ``--meshcat`` the first rollout recorded (the lowest J seen) is also
    drawn live in a Meshcat on loopback; the recommendation's is only recorded.
    """
    live = [bool(getattr(args, "meshcat", False))]

    template = RequestTemplate.of_tuning(config, experiment)
    nominal = Disturbance(int(config.seed), False)

    def replay(weights: dict[str, float], path: Path) -> None:
        from rwalk_drake.experiment.evaluation import evaluate

        shown = ", ".join(f"{name}={value:.4g}" for name, value in weights.items())
        print(f"rwalk tune: recording the rollout of {shown} to {path} ...")
        request = template.request(weights, nominal)
        meshcat = live_meshcat(args) if live[0] else None
        live[0] = False
        evaluate(request, html=path, meshcat=meshcat)
        keep_viewer(args, meshcat)

    return replay


def _experiment(args: argparse.Namespace, fixed: dict[str, float]) -> ExperimentConfig:
    """The experiment of ``--config`` and ``--set`` with the fixed weights, loaded and
    checked here, before anything runs; every evaluation request carries it."""
    experiment = options.experiment_from_args(args, fixed)
    if args.scenario is not None:
        experiment.scenario(args.scenario)
    return experiment


def _fixed_weights(args: argparse.Namespace, config: TuningConfig) -> dict[str, float]:
    """The weights given on the command line for ``tune``: alpha sets the
    fixed alpha of every evaluation, the others are fixed in the pattern generator; a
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
    experiment = _experiment(args, fixed)
    with options.output_folder(args.out) as out:
        names = ", ".join(config.names)
        scored = (
            "the nominal disturbance each"
            if config.disturbances == 1
            else f"{config.disturbances} disturbances each"
        )
        if config.aggregate == "cvar":
            worst = tail_count(config.disturbances, config.cvar_fraction)
            scored += f", J the mean of the worst {worst} (CVaR {config.cvar_fraction:g})"
        print(
            f"rwalk tune: {config.calls} calls over ({names}) on scenario '{config.scenario}' "
            f"({scored}), {config.workers} at once ({config.executor}), seed "
            f"{config.seed}, into {out}"
        )
        with _warnings_as_lines("tune"):
            result = tune(
                config,
                out,
                experiment=experiment,
                resume=args.resume,
                replay=None if args.no_replay else _replay_writer(config, experiment, args),
            )
    chosen = result.recommended
    print(
        f"rwalk tune: best J={result.best_cost:.4g}; recommended weights (call "
        f"{chosen.call}{', confirmed' if result.confirmation else ''}): "
        + ", ".join(f"{k}={v:.2f}" for k, v in chosen.weights.items())
        + f"; wrote {out / 'result.json'}, convergence.png, surrogate.png"
        + (", confirmation.json" if result.confirmation else "")
        + ("" if args.no_replay else ", best_replay.html, recommended_replay.html")
    )
    return 0


def add_validate_arguments(parser: argparse.ArgumentParser) -> None:
    """Declares the options of ``rwalk validate`` on its sub-parser."""
    options.add_weight_options(parser, "the weights to validate")
    parser.add_argument(
        "--trials",
        type=int,
        default=DEFAULT_TRIALS,
        help=f"held-out randomised disturbances (default: {DEFAULT_TRIALS})",
    )
    parser.add_argument(
        "--compare",
        type=_weight_list,
        default=None,
        metavar="NAME=VALUE,...",
        help="also evaluate these weights (e.g. beta=1000,gamma=1000) on the same "
        "disturbances and report the paired difference",
    )
    _add_common(parser, "out/validate")


def run_validate_command(args: argparse.Namespace) -> int:
    """Runs ``rwalk validate``; returns the exit status."""
    from rwalk_drake.tuning.robustness import VALIDATION_NAME, measure_robustness

    weights = options.weights_from_args(args)
    if not weights:
        raise ConfigError("give the weights to validate: --beta and --gamma (or --weight).")
    scenario = args.scenario or DEFAULTS.scenario
    executor = args.executor or DEFAULTS.executor
    if executor == "dask" and not args.scheduler:
        raise ConfigError("--executor dask needs --scheduler ADDRESS.")
    experiment = _experiment(args, {})
    alpha = {"alpha": float(DEFAULTS.alpha)}
    against = None if args.compare is None else {**alpha, **args.compare}
    with options.output_folder(args.out) as out:
        print(
            f"rwalk validate: {args.trials} randomised trials of {weights} on scenario "
            f"'{scenario}' into {out}"
        )
        summary = measure_robustness(
            {**alpha, **weights},
            scenario,
            args.trials,
            against=against,
            seed=DEFAULTS.seed if args.seed is None else args.seed,
            workers=DEFAULTS.workers if args.workers is None else args.workers,
            executor=executor,
            scheduler=args.scheduler or "",
            scheduler_timeout=args.scheduler_timeout or DEFAULTS.scheduler_timeout,
            duration=DEFAULTS.duration if args.duration is None else args.duration,
            experiment=experiment,
            out_dir=out,
        )
    print(f"rwalk validate: {_describe(weights, summary)}")
    if against is not None:
        _print_comparison(args.compare, summary["comparison"])
    print(f"rwalk validate: wrote {out / VALIDATION_NAME}")
    return 0


def _print_comparison(weights: dict[str, float], other: dict) -> None:
    """The second setting's line and the paired difference's."""
    paired = other["paired"]
    low, high = paired["cost_difference_ci95"]
    print(f"rwalk validate: {_describe(weights, other)}")
    print(
        f"rwalk validate: paired difference of J (first minus second) "
        f"{paired['cost_difference_mean']:.4g} [{low:.4g}, {high:.4g}]; falls only with "
        f"the first {paired['falls_only_these']}, only with the second "
        f"{paired['falls_only_other']}, both {paired['falls_both']}"
    )


def _describe(weights: dict[str, float], summary: dict) -> str:
    shown = ", ".join(f"{k} {v:g}" for k, v in weights.items() if k != "alpha")
    rate_low, rate_high = summary["fall_rate_ci95"]
    cost_low, cost_high = summary["cost_mean_ci95"]
    return (
        f"{shown}: {summary['falls']}/{summary['trials']} falls (rate "
        f"{summary['fall_rate']:.2f}, 95% [{rate_low:.2f}, {rate_high:.2f}]), mean J "
        f"{summary['cost_mean']:.4g} (95% [{cost_low:.4g}, {cost_high:.4g}])"
    )
