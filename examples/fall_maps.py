"""Fall-rate maps: how often each (beta, gamma) falls on held-out disturbances, and its mean J.

For each disturbed case (``--cases``) and strength (``--strengths``: ``1``, the
case's own ranges, and ``stronger``: pushes 1.4 times as strong, friction 0.7
times as high, model errors 1.5 times as large; or ``between``: x1.2, x0.85
and x1.25, the calibration's try between the two; see
``rwalk_drake/experiment/stronger.py``), every setting of ``--grid`` squared
walks ``--draws`` randomised disturbances. The draws are those ``rwalk
validate --seed SEED`` holds out (the held-out stream of ``--seed``,
``rwalk_drake/tuning/seeds.py``) and the SAME for every setting of a case and
strength (common random numbers; also across strengths, where a stronger
draw is the draw scaled). A cell's walk is fully determined by (case,
strength, beta, gamma, draw) and the experiment (``--config``, ``--set``).

Every rollout is appended to OUT/fall_maps.jsonl as it finishes: a rerun
evaluates only the missing ones (a line cut by an interruption is evaluated
again; a record of another duration, seed or experiment is not reused).
Then OUT/fall_maps.json (per case, strength and cell: the fall rate with its
Wilson 95 % interval, the mean J, the draws; per map the SHA-256 of the walk and
the scenario its walks ran on), OUT/fall_maps.md (a table per
case and strength, and a line per case: is there a setting falling at most
10 % of the time and one falling at least 50 %) and the heat maps
OUT/fall_map_<case>_<strength>.png (fall rate; mean J on a log scale), with
the tuned point marked if ``--tuned`` or ``--tuned-from`` gives it. The
summaries cover the cases and strengths asked for; each map counts the first
n <= ``--draws`` draws that every one of its cells has logged (so a map still
being extended shows its complete draws), and a map with none is left out.
``--report-only`` walks nothing: it writes the summaries from the log.

    python examples/fall_maps.py --out docs/fall_maps --workers 2        # 1,600 walks of 5 s
    python examples/fall_maps.py --cases push --strengths 1 --draws 4    # a slice: 100 walks
    python examples/fall_maps.py --report-only                           # the pages from the log
    python examples/fall_maps.py --cases push --strengths 1 --draws 1 --grid 0,1000 \\
        --duration 1 --workers 1 --out /tmp/fall_maps                    # 4 walks of 1 s
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys
import time
from collections.abc import Callable, Sequence

from rwalk_drake.cli.options import OneLineParser
from rwalk_drake.common.errors import ConfigError, RwalkError
from rwalk_drake.common.json_safe import write_json
from rwalk_drake.experiment.evaluation import (
    EvaluationRequest,
    Evaluator,
    evaluate,
    experiment_fingerprint,
)
from rwalk_drake.experiment.scenarios import ExperimentConfig, ScenarioConfig, load_experiment
from rwalk_drake.experiment.stronger import BETWEEN, STRONGER, StrengthFactors, stronger
from rwalk_drake.plotting.fall_maps import plot_fall_map
from rwalk_drake.tuning.dispatch import cost_and_fall
from rwalk_drake.tuning.seeds import held_out_seeds
from rwalk_drake.tuning.service import EvaluationService
from rwalk_drake.tuning.statistics import wilson_ci95

DISTURBED_CASES = ("push", "friction", "push_friction", "model_error")
STRENGTHS = ("1", "stronger")
#: Every strength a map can have, by name: its factors (None: the case as it is).
STRENGTH_FACTORS: dict[str, StrengthFactors | None] = {
    "1": None,
    "between": BETWEEN,
    "stronger": STRONGER,
}
DEFAULT_GRID = "0,10,100,400,1000"
DEFAULT_DRAWS = 8
#: The seed whose held-out stream the draws come from: the reproduction's
#: validation seed (examples/reproduce_paper.py), so at strength 1 a cell's
#: draws are the first of the 20 trials a validation of its weights holds out.
DEFAULT_SEED = 1000
#: The calibration test (issue's item 4): a setting at most this fall rate ...
CALIBRATION_LOW = 0.10
#: ... and one at least this.
CALIBRATION_HIGH = 0.50
#: Wall time per simulated second of one walk on one core, s (the median cell
#: of docs/scenario_maps, 22.1 s for a 5 s walk, two at a time on 2 cores).
WALL_PER_SIMULATED_SECOND = 4.4
LOG_NAME = "fall_maps.jsonl"
SUMMARY_NAME = "fall_maps.json"
PAGE_NAME = "fall_maps.md"
PROG = "fall_maps.py"


def _parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog=PROG, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    add = parser.add_argument
    add("--cases", default=",".join(DISTURBED_CASES), help="comma-separated disturbed cases")
    add("--strengths", default=",".join(STRENGTHS), help="comma-separated: 1, between, stronger")
    add("--grid", default=DEFAULT_GRID, help="weights of beta and gamma, in [0, 1000]")
    add("--draws", type=int, default=DEFAULT_DRAWS, help="held-out draws per setting, >= 1")
    add("--seed", type=int, default=DEFAULT_SEED, help="seed of the held-out stream, >= 0")
    add("--duration", type=float, default=5.0, help="simulated time of each walk, s")
    add("--workers", type=int, default=2, help="local processes (1: in this process)")
    add("--executor", choices=("local", "dask"), default="local")
    add("--scheduler", default="", help="the Dask scheduler's address (with --executor dask)")
    add("--config", default=None, metavar="FILE.yaml", help="experiment configuration")
    add("--set", dest="overrides", action="append", default=[], metavar="YAML",
        help="YAML over --config (repeatable), e.g. "
        "'walk: {controller: {model: {backend: mujoco}}}'")  # fmt: skip
    add("--tuned", default="", metavar="CASE=BETA,GAMMA;...", help="tuned points to mark")
    add("--tuned-from", default="", metavar="DIR/<case>/result.json",
        help="a tuning's result.json per case (<case> replaced): marks its "
        "recommended weights")  # fmt: skip
    add("--out", type=pathlib.Path, default=pathlib.Path("docs/fall_maps"))
    add("--report-only", action="store_true",
        help="walk nothing: write the summaries from OUT's log")  # fmt: skip
    return parser


def _grid(text: str) -> list[float]:
    try:
        grid = [float(g) for g in text.split(",")]
    except ValueError:
        raise ConfigError(f"--grid must be comma-separated numbers; got '{text}'") from None
    if any(not 0.0 <= g <= 1000.0 for g in grid) or len(set(grid)) != len(grid):
        raise ConfigError(f"--grid values must be distinct and in [0, 1000]; got '{text}'")
    return grid


def _check(args: argparse.Namespace, experiment: ExperimentConfig) -> None:
    """Raise ConfigError (one line) for an argument out of range."""
    args.cases = [c for c in args.cases.split(",") if c]
    disturbed = [n for n, s in experiment.scenarios.items() if s.disturbs()]
    for case in args.cases:
        if case not in disturbed:
            raise ConfigError(f"unknown or undisturbed case '{case}'; valid cases: {disturbed}")
    args.strengths = [s for s in args.strengths.split(",") if s]
    for strength in args.strengths:
        if strength not in STRENGTH_FACTORS:
            raise ConfigError(f"unknown strength '{strength}'; valid: {list(STRENGTH_FACTORS)}")
    if not args.cases or not args.strengths:
        raise ConfigError("--cases and --strengths must name at least one each")
    args.grid = _grid(args.grid)
    for name, low in (("draws", 1), ("workers", 1), ("seed", 0)):
        if getattr(args, name) < low:
            raise ConfigError(f"--{name} must be >= {low}; got {getattr(args, name)}")
    if not args.duration > 0:
        raise ConfigError(f"--duration must be > 0 s; got {args.duration}")
    if args.executor == "dask" and not args.scheduler:
        raise ConfigError("--executor dask needs --scheduler ADDRESS")


def scenario_name(case: str, strength: str) -> str:
    """The name of a case at a strength in the experiment of its walks."""
    return case if strength == "1" else f"{case}_{strength}"


def map_experiment(experiment: ExperimentConfig, case: str, strength: str) -> ExperimentConfig:
    """The experiment of the walks of ``case`` at ``strength``: the walk and that one scenario."""
    scenario: ScenarioConfig = experiment.scenario(case)
    factors = STRENGTH_FACTORS[strength]
    if factors is not None:
        scenario = stronger(scenario, factors, experiment.walk.plant.time_step)
    return ExperimentConfig(
        walk=experiment.walk, scenarios={scenario_name(case, strength): scenario}
    )


def _key(record: dict) -> tuple:
    return (record["case"], record["strength"], record["beta"], record["gamma"], record["draw"])


def read_log(path: pathlib.Path, expected: Callable[[tuple], dict]) -> dict[tuple, dict]:
    """The logged rollouts that match what their cell asks now, by cell key.

    Args:
        path: The JSON-lines log.
        expected: The fields a record of a key must hold (seed, duration, experiment).
    """
    done: dict[tuple, dict] = {}
    if not path.is_file():
        return done
    for line in path.read_text().splitlines():
        try:
            record = json.loads(line)
            key = _key(record)
        except (json.JSONDecodeError, KeyError, TypeError):
            continue  # A line cut by an interruption: its cell is evaluated again.
        want = expected(key)
        if want and all(record.get(k) == v for k, v in want.items()):
            done[key] = record
    return done


def _estimate(walks: int, args: argparse.Namespace) -> str:
    parallel = args.workers if args.executor == "local" else 1
    hours = walks * args.duration * WALL_PER_SIMULATED_SECOND / parallel / 3600.0
    span = f"{hours:.1f} h" if hours >= 1.0 else f"{60.0 * hours:.0f} min"
    line = (
        f"{walks} walks of {args.duration:g} s to run: about {span} with {parallel} "
        f"{'worker' if parallel == 1 else 'workers'} at {WALL_PER_SIMULATED_SECOND:g} s of wall "
        "time per simulated second per core"
        + (" (a Dask cluster: divide by its cores)" if args.executor == "dask" else "")
    )
    return ("warning: " if hours >= 1.0 else "") + line


def _evaluate(
    todo: list[tuple], plan: dict, args: argparse.Namespace, evaluator: Evaluator, log: pathlib.Path
) -> dict[tuple, dict]:
    """Runs the ``todo`` cells, each logged as it finishes; returns their records by key."""
    requests = [
        EvaluationRequest(
            {"beta": b, "gamma": g},
            scenario_name(c, s),
            args.duration,
            seed=plan["seeds"][d],
            randomised=True,
            experiment=plan["experiments"][(c, s)],
        )
        for c, s, b, g, d in todo
    ]
    done: dict[tuple, dict] = {}
    if log.is_file() and log.stat().st_size and not log.read_bytes().endswith(b"\n"):
        with log.open("a") as out:  # End a line cut by an interruption, so the next is whole.
            out.write("\n")
    start = time.perf_counter()
    service = EvaluationService(
        evaluator, kind=args.executor, workers=args.workers, scheduler=args.scheduler
    )
    # One worker in this process runs a batch before it yields: submit one walk at a
    # time there, so that each is logged as it finishes.
    inline = args.executor == "local" and args.workers == 1
    batches = [[i] for i in range(len(todo))] if inline else [list(range(len(todo)))]
    finished_walks = (
        (batch[f.index], f) for batch in batches for f in service.run([requests[i] for i in batch])
    )
    with service, log.open("a") as out:
        for k, (index, finished) in enumerate(finished_walks, 1):
            if finished.error is not None:
                raise finished.error
            key = todo[index]
            cost, fell = cost_and_fall(finished.result, RwalkError)
            record = dict(zip(("case", "strength", "beta", "gamma", "draw"), key, strict=True))
            record.update(plan["expected"](key))
            record.update({**finished.result, "cost": cost, "fell": fell})
            out.write(json.dumps(record) + "\n")
            out.flush()
            done[key] = record
            elapsed = time.perf_counter() - start
            print(
                f"[{k}/{len(todo)}] {key[0]} (strength {key[1]}) beta {key[2]:g} gamma {key[3]:g} "
                f"draw {key[4]}  J = {cost:.4g}"
                f"{'  FELL ' + str(record.get('fall_reason', '')) if fell else ''}"
                f"   elapsed {elapsed:.0f} s, about {elapsed / k * (len(todo) - k):.0f} s left",
                flush=True,
            )
    return done


def cell_summary(records: Sequence[dict]) -> dict:
    """Fall rate (with its Wilson 95 % interval), mean J and the draws of one cell."""
    falls = sum(1 for r in records if r["fell"])
    n = len(records)
    return {
        "falls": falls,
        "draws": n,
        "fall_rate": falls / n,
        "fall_rate_ci95": list(wilson_ci95(falls, n)),
        "cost_mean": sum(float(r["cost"]) for r in records) / n,
        "seeds": [r["seed"] for r in sorted(records, key=lambda r: r["draw"])],
    }


def calibration(cells: Sequence[dict]) -> dict:
    """Whether some cell falls at most :data:`CALIBRATION_LOW` and some at least
    :data:`CALIBRATION_HIGH` of the time, with the lowest and highest cells."""
    low = min(cells, key=lambda c: (c["fall_rate"], c["cost_mean"]))
    high = max(cells, key=lambda c: c["fall_rate"])
    return {
        "calibrated": low["fall_rate"] <= CALIBRATION_LOW and high["fall_rate"] >= CALIBRATION_HIGH,
        "lowest": {k: low[k] for k in ("beta", "gamma", "fall_rate")},
        "highest": {k: high[k] for k in ("beta", "gamma", "fall_rate")},
    }


def calibration_line(case: str, by_strength: dict[str, dict]) -> str:
    """One line of the page: the calibration test of ``case`` at each strength."""

    def at(c: dict) -> str:
        return f"{100 * c['fall_rate']:.0f} % at ({c['beta']:g}, {c['gamma']:g})"

    parts = []
    for strength, result in by_strength.items():
        verdict = "yes" if result["calibrated"] else "no"
        parts.append(
            f"strength {strength}: **{verdict}** (lowest {at(result['lowest'])}, "
            f"highest {at(result['highest'])})"
        )
    return f"- **{case}**: " + "; ".join(parts)


def table(cells: Sequence[dict], grid: Sequence[float]) -> list[str]:
    """The Markdown table of one map: gamma down (largest first), beta across;
    each entry is falls/draws and the mean J."""
    cell = {(c["beta"], c["gamma"]): c for c in cells}
    lines = ["| gamma \\ beta | " + " | ".join(f"{b:g}" for b in grid) + " |"]
    lines.append("|---|" + "---|" * len(grid))
    for g in sorted(grid, reverse=True):
        entries = []
        for b in grid:
            c = cell.get((b, g))
            entries.append(
                "" if c is None else f"{c['falls']}/{c['draws']}, J {c['cost_mean']:.3g}"
            )
        lines.append(f"| {g:g} | " + " | ".join(entries) + " |")
    return lines


def _tuned(args: argparse.Namespace) -> dict[str, dict[str, float]]:
    """The tuned points by case, from ``--tuned`` then ``--tuned-from`` (which wins)."""
    tuned: dict[str, dict[str, float]] = {}
    for part in (p for p in args.tuned.split(";") if p.strip()):
        case, sep, values = part.partition("=")
        try:
            beta, gamma = (float(v) for v in values.split(","))
        except ValueError:
            sep = ""
        if not sep:
            raise ConfigError(f"--tuned must be CASE=BETA,GAMMA;...; got '{part}'")
        tuned[case.strip()] = {"beta": beta, "gamma": gamma}
    if args.tuned_from:
        if "<case>" not in args.tuned_from:
            raise ConfigError(f"--tuned-from must contain '<case>'; got '{args.tuned_from}'")
        for case in args.cases:
            path = pathlib.Path(args.tuned_from.replace("<case>", case))
            if path.is_file():
                weights = json.loads(path.read_text())["recommended_weights"]
                tuned[case] = {"beta": float(weights["beta"]), "gamma": float(weights["gamma"])}
    return tuned


def _plan(args: argparse.Namespace, experiment: ExperimentConfig) -> dict:
    """The draws' seeds, each (case, strength)'s experiment and what each record must hold."""
    seeds = held_out_seeds(args.seed, args.draws)
    experiments = {
        (c, s): map_experiment(experiment, c, s) for c in args.cases for s in args.strengths
    }
    fingerprints = {k: experiment_fingerprint(e) for k, e in experiments.items()}

    def expected(key: tuple) -> dict:
        case, strength, _, _, draw = key
        if (case, strength) not in experiments or not 0 <= draw < len(seeds):
            return {}
        return {
            "seed": seeds[draw],
            "duration": args.duration,
            "experiment_sha256": fingerprints[(case, strength)],
        }

    return {"seeds": seeds, "experiments": experiments, "expected": expected}


def complete_draws(done: dict[tuple, dict], case: str, strength: str, grid, draws: int) -> int:
    """The largest n <= ``draws`` such that every cell of the map has draws 0..n-1 logged."""
    n = 0
    while n < draws and all((case, strength, b, g, n) in done for g in grid for b in grid):
        n += 1
    return n


def _summaries(args: argparse.Namespace, done: dict[tuple, dict]) -> dict:
    """Per case and strength: its cells' summaries over its complete draws, and its calibration."""
    maps: dict = {}
    for case in args.cases:
        for strength in args.strengths:
            n = complete_draws(done, case, strength, args.grid, args.draws)
            if n == 0:
                continue
            cells = []
            for g in args.grid:
                for b in args.grid:
                    records = [done[(case, strength, b, g, d)] for d in range(n)]
                    cells.append({"beta": b, "gamma": g, **cell_summary(records)})
            maps.setdefault(case, {})[strength] = {
                "draws": n,
                "cells": cells,
                "calibration": calibration(cells),
            }
    return maps


def randomised_ranges(scenario: ScenarioConfig) -> str:
    """The ranges a randomised draw of ``scenario`` comes from, in words."""
    parts = []
    if scenario.push:
        low, high = scenario.pushes.magnitude_range
        parts.append(f"push magnitudes {low:.3g}-{high:.3g} N")
    if scenario.friction_drop:
        low, high = scenario.friction_range
        parts.append(f"friction {low:.3g}-{high:.3g}")
    if scenario.model_error:
        low, high = scenario.model_errors.payload_mass_range
        parts.append(f"model errors (payload {low:.3g}-{high:.3g} kg, ...)")
    return "randomised: " + ", ".join(parts)


def _strengths_sentence(strengths: list[str]) -> str:
    """What each strength other than 1 among ``strengths`` multiplies, as a sentence."""
    parts = []
    for name in [s for s in STRENGTH_FACTORS if s in strengths and s != "1"]:
        f = STRENGTH_FACTORS[name]
        parts.append(
            f"`{name}`: pushes x{f.push:g}, friction x{f.friction:g}, "
            f"model errors x{f.model_error:g}"
        )
    return f"Strength {'; '.join(parts)}." if parts else ""


def _draws(n: int) -> str:
    return f"{n} held-out draw{'' if n == 1 else 's'}"


def _write(args: argparse.Namespace, plan: dict, maps: dict, tuned: dict) -> None:
    """OUT/fall_maps.json, OUT/fall_maps.md and the heat maps."""
    factors = {
        name: {"push": f.push, "friction": f.friction, "model_error": f.model_error}
        for name, f in STRENGTH_FACTORS.items()
        if f is not None
    }
    for case, by_strength in maps.items():  # What each map's walks depended on.
        for strength, m in by_strength.items():
            m["experiment_sha256"] = experiment_fingerprint(plan["experiments"][(case, strength)])
    write_json(
        args.out / SUMMARY_NAME,
        {
            "grid": args.grid, "draws": args.draws, "seed": args.seed, "seeds": plan["seeds"],
            "duration": args.duration, "config": args.config, "overrides": args.overrides,
            "stronger_factors": factors["stronger"], "strength_factors": factors,
            "tuned": tuned, "maps": maps,
        },
    )  # fmt: skip
    page = [
        "# Fall-rate maps",
        "",
        "Each cell: its falls among the map's held-out draws (randomised; the first seeds of "
        f"the held-out stream of {args.seed}, the same for every cell) and their mean J, "
        f"{args.duration:g} s "
        " ".join(filter(None, ("walks.", _strengths_sentence(args.strengths)))),
        "",
        f"Calibration: a setting falling at most {100 * CALIBRATION_LOW:.0f} % of the time and "
        f"one at least {100 * CALIBRATION_HIGH:.0f} %?",
        "",
    ]
    page += [
        calibration_line(c, {s: m["calibration"] for s, m in by.items()}) for c, by in maps.items()
    ]
    for case, by_strength in maps.items():
        for strength, m in by_strength.items():
            name = f"fall_map_{case}_{strength}.png"
            scenario = plan["experiments"][(case, strength)].scenarios[
                scenario_name(case, strength)
            ]
            plot_fall_map(
                m["cells"],
                args.grid,
                args.out / name,
                title=f"{case}, strength {strength}: {_draws(m['draws'])} per cell",
                description=f"{scenario.description}; {randomised_ranges(scenario)}",
                tuned=tuned.get(case),
            )
            heading = f"## {case}, strength {strength} ({_draws(m['draws'])} per cell)"
            page += ["", heading, "", *table(m["cells"], args.grid)]
            page += ["", f"![{case}, strength {strength}]({name})"]
    (args.out / PAGE_NAME).write_text("\n".join(page) + "\n")


def main(argv: Sequence[str] | None = None, evaluator: Evaluator | None = None) -> int:
    """Runs the maps; returns the exit status (2: bad input, one line on stderr).

    Args:
        argv: The arguments (default: the command line's).
        evaluator: ``evaluator(request) -> dict`` of one rollout (default:
            ``rwalk_drake.experiment.evaluation.evaluate``; tests pass a fake).
    """
    args = _parser().parse_args(argv)
    try:
        experiment = load_experiment(args.config, args.overrides)
        _check(args, experiment)
        tuned = _tuned(args)
        plan = _plan(args, experiment)
        args.out.mkdir(parents=True, exist_ok=True)
    except (RwalkError, OSError, KeyError, ValueError) as err:
        print(f"{PROG}: error: {err}", file=sys.stderr)
        return 2
    log = args.out / LOG_NAME
    done = read_log(log, plan["expected"])
    todo = [
        (c, s, b, g, d)
        for c in args.cases
        for s in args.strengths
        for g in args.grid
        for b in args.grid
        for d in range(args.draws)
        if (c, s, b, g, d) not in done
    ]
    total = len(args.cases) * len(args.strengths) * len(args.grid) ** 2 * args.draws
    print(f"{total - len(todo)} of {total} walks logged in {log}", flush=True)
    if todo and not args.report_only:
        print(_estimate(len(todo), args), flush=True)
        try:
            done.update(_evaluate(todo, plan, args, evaluator or evaluate, log))
        except ConfigError as err:  # An executor that cannot be built (a silent scheduler).
            print(f"{PROG}: error: {err}", file=sys.stderr)
            return 2
    maps = _summaries(args, done)
    if not maps:
        print(f"{PROG}: error: no map of the cases asked has a draw in every cell of {log}",
              file=sys.stderr)  # fmt: skip
        return 1
    _write(args, plan, maps, tuned)
    print(f"wrote {args.out / SUMMARY_NAME}, {args.out / PAGE_NAME} and the fall_map_*.png")
    return 0


if __name__ == "__main__":
    from rwalk_drake.common.runtime import configure_process

    configure_process()  # One BLAS thread, as the rwalk command line runs.
    sys.exit(main())
