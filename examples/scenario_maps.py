"""Maps the objective J over a grid of (beta, gamma) for each disturbance scenario.

Each grid point is one rollout of ``rwalk_drake.experiment.evaluation.evaluate`` (the
nominal disturbance of the scenario, seed 0), once per internal-model backend
of the controller (``--backends``, default both: ``drake``, the SAP model, and
``mujoco``). Results are appended to OUT/scenario_maps.jsonl as they finish
(each record names its backend and the SHA-256 of its walk and scenario), so an
interrupted run continues where it stopped, and a cell whose scenario or walk
has changed since is walked again; then OUT/scenario_map_<scenario>_<backend>.png
shows J as a heat map with the falls marked (all maps on one colour range), and OUT/scenario_maps.md
the two backends side by side with their fall counts.

    python examples/scenario_maps.py --out docs/scenario_maps --workers 2
    python examples/scenario_maps.py --grid 0,1000 --duration 1 --out /tmp/maps  # tiny
"""

import argparse
import json
import pathlib
import time

from rwalk_drake.common.errors import RwalkError
from rwalk_drake.experiment.evaluation import EvaluationRequest, evaluate, experiment_fingerprint
from rwalk_drake.experiment.scenarios import (
    PAPER_SCENARIOS,
    SCENARIOS,
    ExperimentConfig,
    load_experiment,
)
from rwalk_drake.plotting.scenario_maps import plot_scenario_maps, push_direction_words
from rwalk_drake.tuning.service import EvaluationService

DEFAULT_GRID = "0,10,100,400,1000"
BACKENDS = ("drake", "mujoco")
SEED = 0


def _key(record: dict) -> tuple:
    return (record["backend"], record["scenario"], record["beta"], record["gamma"])


def _fingerprint(config_file: str | None, backend: str, scenario: str) -> str:
    """SHA-256 of what a cell's walk depends on: the walk (on ``backend``) and its scenario."""
    return experiment_fingerprint(_experiment(config_file, backend).of_scenario(scenario))


def _read(path: pathlib.Path, duration: float, config: str | None) -> dict[tuple, dict]:
    """The logged cells of this duration and configuration whose walk and scenario are
    today's (their ``experiment_sha256``): a recalibrated scenario's cells walk again."""
    done = {}
    expected: dict[tuple, str | None] = {}
    if path.is_file():
        for line in path.read_text().splitlines():
            try:
                record = json.loads(line)
                which = (record["backend"], record["scenario"])
                if which not in expected:
                    expected[which] = _fingerprint(config, *which)
            except (json.JSONDecodeError, KeyError, RwalkError):
                continue  # A line cut by an interruption, or of a scenario gone: evaluated again.
            if (
                record.get("duration") == duration
                and record.get("config") == config
                and record.get("experiment_sha256") == expected[which]
            ):
                done[_key(record)] = record
    return done


def _experiment(config_file: str | None, backend: str) -> ExperimentConfig:
    """The experiment of ``config_file`` with the controller's internal model on ``backend``."""
    override = f"walk: {{controller: {{model: {{backend: {backend}}}}}}}"
    return load_experiment(config_file, [override])


def _describe(scenario: str, config_file: str | None) -> str:
    experiment = load_experiment(config_file)
    case = experiment.scenario(scenario)
    nominal = experiment.walk.nominal_friction
    parts = []
    if case.push:
        p = case.pushes
        parts.append(
            f"pushes of {p.magnitude:g} N for {p.duration:g} s ({p.magnitude * p.duration:g} N s) "
            f"{push_direction_words(p.direction)} on the {p.body} at "
            f"t = {', '.join(f'{t:g}' for t in p.times)} s"
        )
    if case.friction_drop:
        parts.append(f"ground friction {case.low_friction:g} (assumed {nominal:g})")
    return "; ".join(parts) or f"no disturbance, friction {nominal:g}"


def _evaluate(todo: list[tuple], args: argparse.Namespace, log: pathlib.Path, done: dict) -> None:
    """Evaluates ``todo``: (backend, scenario, beta, gamma) cells, each logged as it finishes."""
    experiments = {b: _experiment(args.config, b) for b in {cell[0] for cell in todo}}
    requests = [
        EvaluationRequest(
            {"beta": b, "gamma": g}, s, args.duration, seed=SEED, experiment=experiments[backend]
        )
        for backend, s, b, g in todo
    ]
    start = time.perf_counter()
    with EvaluationService(evaluate, workers=args.workers) as service:
        for k, finished in enumerate(service.run(requests), 1):
            if finished.error is not None:
                raise finished.error
            backend, s, b, g = todo[finished.index]
            record = {
                "backend": backend,
                "scenario": s,
                "beta": b,
                "gamma": g,
                "duration": args.duration,
                "config": args.config,
                "experiment_sha256": _fingerprint(args.config, backend, s),
                **finished.result,
            }
            with log.open("a") as f:
                f.write(json.dumps(record) + "\n")
            done[_key(record)] = record
            elapsed = time.perf_counter() - start
            print(
                f"[{k}/{len(todo)}] {backend:6s} {s:13s} beta {b:6g} gamma {g:6g}  "
                f"J = {record['cost']:8.2f}"
                f"{'  FELL ' + record['fall_reason'] if record['fell'] else ''}"
                f"   elapsed {elapsed:5.0f} s, about {elapsed / k * (len(todo) - k):5.0f} s left",
                flush=True,
            )


def _page(records: list[dict], scenarios: list[str], backends: list[str]) -> str:
    """The side-by-side table of the backends, with each scenario's fall count first."""
    cell = {_key(r): r for r in records}
    lines = [
        "| scenario | " + " | ".join(f"falls, {b} backend (of 25)" for b in backends) + " |",
        "|---|" + "---|" * len(backends),
    ]
    for s in scenarios:
        counts = [
            sum(r["fell"] for r in records if r["scenario"] == s and r["backend"] == b)
            for b in backends
        ]
        lines.append(f"| {s} | " + " | ".join(str(c) for c in counts) + " |")
    totals = [sum(r["fell"] for r in records if r["backend"] == b) for b in backends]
    lines.append("| all | " + " | ".join(str(t) for t in totals) + " |")
    lines += [
        "",
        "| scenario | beta | gamma | " + " | ".join(f"J {b} | fell {b}" for b in backends) + " |",
        "|---|---|---|" + "---|---|" * len(backends),
    ]
    for s in scenarios:
        points = sorted({(r["gamma"], r["beta"]) for r in records if r["scenario"] == s})
        for g, b in points:
            parts = []
            for backend in backends:
                r = cell.get((backend, s, b, g))
                parts.append(
                    "| |"
                    if r is None
                    else f"{r['cost']:.2f} | {r['fall_reason'] if r['fell'] else 'no'} |"
                )
            lines.append(f"| {s} | {b:g} | {g:g} | " + " ".join(parts))
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--scenarios", default=",".join(PAPER_SCENARIOS), help="comma-separated")
    parser.add_argument("--backends", default=",".join(BACKENDS), help="comma-separated")
    parser.add_argument("--grid", default=DEFAULT_GRID, help="weights for beta and gamma")
    parser.add_argument("--duration", type=float, default=5.0, help="simulated time, s")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--config", default=None, help="experiment YAML")
    parser.add_argument("--out", type=pathlib.Path, default=pathlib.Path("docs/scenario_maps"))
    args = parser.parse_args()
    scenarios = args.scenarios.split(",")
    for s in scenarios:
        if s not in SCENARIOS:
            parser.error(f"unknown scenario '{s}'; valid: {list(SCENARIOS)}")
    backends = args.backends.split(",")
    for b in backends:
        if b not in BACKENDS:
            parser.error(f"unknown backend '{b}'; valid: {list(BACKENDS)}")
    grid = [float(g) for g in args.grid.split(",")]
    if any(not 0 <= g <= 1000 for g in grid) or args.duration <= 0 or args.workers < 1:
        parser.error("grid values must be in [0, 1000], --duration > 0, --workers >= 1")
    args.out.mkdir(parents=True, exist_ok=True)
    log = args.out / "scenario_maps.jsonl"
    done = _read(log, args.duration, args.config)
    todo = [
        (k, s, b, g)
        for k in backends
        for s in scenarios
        for g in grid
        for b in grid
        if (k, s, b, g) not in done
    ]
    print(f"{len(done)} points logged, {len(todo)} to evaluate", flush=True)
    if todo:
        _evaluate(todo, args, log, done)
    records = [
        r
        for (k, sc, b, g), r in done.items()
        if k in backends and sc in scenarios and b in grid and g in grid
    ]
    descriptions = {s: _describe(s, args.config) for s in scenarios}
    for backend in backends:
        plot_scenario_maps(
            [r for r in records if r["backend"] == backend],
            grid,
            args.out,
            descriptions={s: f"{d} [{backend} backend]" for s, d in descriptions.items()},
            seeds=[SEED],
            suffix=f"_{backend}",
            norm_records=records,
        )
    (args.out / "scenario_maps.md").write_text(_page(records, scenarios, backends))
    print(f"wrote {args.out}/scenario_map_*.png and scenario_maps.md")


if __name__ == "__main__":
    from rwalk_drake.common.runtime import configure_process

    configure_process()  # One BLAS thread, as the rwalk command line runs.
    main()
