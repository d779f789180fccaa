"""Maps the objective J over a grid of (beta, gamma) for each disturbance scenario.

Each grid point is one rollout of ``rwalk_drake.experiment.evaluation.evaluate`` (the
nominal disturbance of the scenario, seed 0). Results are appended to
OUT/scenario_maps.jsonl as they finish, so an interrupted run continues where
it stopped; then OUT/scenario_map_<scenario>.png shows J as a heat map with
the falls marked, and OUT/scenario_maps.md a table of the values.

    python examples/scenario_maps.py --out docs --workers 2
    python examples/scenario_maps.py --grid 0,1000 --duration 1 --out /tmp/maps  # tiny
"""

import argparse
import concurrent.futures as cf
import json
import pathlib
import time

from rwalk_drake.experiment.evaluation import EvaluationRequest, evaluate
from rwalk_drake.experiment.scenarios import PAPER_SCENARIOS, SCENARIOS, load_experiment
from rwalk_drake.plotting.scenario_maps import plot_scenario_maps, push_direction_words
from rwalk_drake.tuning.executors import make_executor, stop_executor

DEFAULT_GRID = "0,10,100,400,1000"
SEED = 0


def _read(path: pathlib.Path, duration: float, config: str | None) -> dict[tuple, dict]:
    done = {}
    if path.is_file():
        for line in path.read_text().splitlines():
            try:
                record = json.loads(line)
            except json.JSONDecodeError:
                continue  # A line cut by an interruption: evaluated again.
            if record.get("duration") == duration and record.get("config") == config:
                done[(record["scenario"], record["beta"], record["gamma"])] = record
    return done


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


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--scenarios", default=",".join(PAPER_SCENARIOS), help="comma-separated")
    parser.add_argument("--grid", default=DEFAULT_GRID, help="weights for beta and gamma")
    parser.add_argument("--duration", type=float, default=5.0, help="simulated time, s")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--config", default=None, help="experiment YAML")
    parser.add_argument("--out", type=pathlib.Path, default=pathlib.Path("docs"))
    args = parser.parse_args()
    scenarios = args.scenarios.split(",")
    for s in scenarios:
        if s not in SCENARIOS:
            parser.error(f"unknown scenario '{s}'; valid: {list(SCENARIOS)}")
    grid = [float(g) for g in args.grid.split(",")]
    if any(not 0 <= g <= 1000 for g in grid) or args.duration <= 0 or args.workers < 1:
        parser.error("grid values must be in [0, 1000], --duration > 0, --workers >= 1")
    args.out.mkdir(parents=True, exist_ok=True)
    log = args.out / "scenario_maps.jsonl"
    done = _read(log, args.duration, args.config)
    todo = [(s, b, g) for s in scenarios for g in grid for b in grid if (s, b, g) not in done]
    print(f"{len(done)} points logged, {len(todo)} to evaluate", flush=True)
    start = time.perf_counter()
    experiment = load_experiment(args.config)
    executor = make_executor("local", args.workers)
    try:
        futures = {
            executor.submit(
                evaluate,
                EvaluationRequest(
                    {"beta": b, "gamma": g}, s, args.duration, seed=SEED, experiment=experiment
                ),
            ): (s, b, g)
            for s, b, g in todo
        }
        for k, future in enumerate(cf.as_completed(futures), 1):
            s, b, g = futures[future]
            record = {
                "scenario": s,
                "beta": b,
                "gamma": g,
                "duration": args.duration,
                **future.result(),
            }
            with log.open("a") as f:
                f.write(json.dumps(record) + "\n")
                f.flush()
            done[(s, b, g)] = record
            elapsed = time.perf_counter() - start
            print(
                f"[{k}/{len(todo)}] {s:13s} beta {b:6g} gamma {g:6g}  J = {record['cost']:8.2f}"
                f"{'  FELL ' + record['fall_reason'] if record['fell'] else ''}"
                f"   elapsed {elapsed:5.0f} s, about {elapsed / k * (len(todo) - k):5.0f} s left",
                flush=True,
            )
    except KeyboardInterrupt:
        stop_executor(executor)
        raise
    executor.shutdown()
    lines = ["| scenario | beta | gamma | J | fell |", "|---|---|---|---|---|"]
    records = [r for (sc, b, g), r in done.items() if sc in scenarios and b in grid and g in grid]
    plot_scenario_maps(
        records,
        grid,
        args.out,
        descriptions={s: _describe(s, args.config) for s in scenarios},
        seeds=[SEED],
    )
    for s in scenarios:
        mine = [r for r in records if r["scenario"] == s]
        for r in sorted(mine, key=lambda r: (r["gamma"], r["beta"])):
            lines.append(
                f"| {s} | {r['beta']:g} | {r['gamma']:g} | {r['cost']:.2f} | "
                f"{r['fall_reason'] if r['fell'] else 'no'} |"
            )
    (args.out / "scenario_maps.md").write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out}/scenario_map_*.png and scenario_maps.md")


if __name__ == "__main__":
    from rwalk_drake.common.runtime import configure_process

    configure_process()  # One BLAS thread, as the rwalk command line runs.
    main()
