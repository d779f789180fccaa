"""Benchmarks the tuner against its peers on the walking cost J: best J after 10, 20, 30 calls.

For each case (by default push and friction: 5 s walks under the scenario's
nominal disturbance, as in ``docs/scenario_maps/scenario_maps.jsonl``, whose 25-point grid
over {0, 10, 100, 400, 1000}^2 is the grid baseline) it runs, over
``--seeds`` seeds, every method on (beta, gamma) in [0, 1000]^2:

- ``tuner``: ``rwalk_drake.tuning.tuner.tune`` on its defaults (log10(1 + w)
  space, log(1 + J) surrogate);
- ``tuner_linear_raw``: the same on the paper's linear space and raw J (the
  tuner as it was);
- ``random``: uniform random points in [0, 1000]^2;
- ``optuna``: Optuna's default sampler (TPE, seeded), if Optuna is installed
  (``pip install "rwalk-drake[bench]"``);
- ``grid``: the best of the 25-point map, read from ``docs/scenario_maps/scenario_maps.jsonl``.

``--methods`` also takes the tuner's other variants (``tuner_log_raw``,
``tuner_log_capped``, ``tuner_linear_log``), which separate the effect of the
search space from that of the cost transform.

Every method evaluates ``--workers`` points at once through the same local
process pool. A rollout is deterministic (the same request gives the same J
to the last bit), so the pool answers a request it has already run from
memory instead of simulating it again: the tuners' common first point
(1000, 1000), a point a tuner proposes twice, and every grid point of
``docs/scenario_maps/scenario_maps.jsonl`` (the same request as the map's). Such a record
carries ``"memo": true`` and a wall time of 0; it still counts as a call of
its method. Each finished evaluation is appended to a journal under
``--work DIR`` (default ``out/tuner_benchmark``; the tuner's own
``evaluations.jsonl`` for the tuner methods,
``DIR/<case>/<method>/seed<k>/evaluations.jsonl`` for the others), so a rerun
skips everything already done and continues where it stopped. At the end it
writes ``OUT/tuner_benchmark.md``, ``OUT/tuner_benchmark.json`` (case ->
method -> ``best_after``: call count -> best J of each seed; the grid's count
is "25") and ``OUT/tuner_benchmark.png`` (best J so far against calls).

``--evaluator valley`` replaces the walk by an analytic stand-in of its
shape (a valley of J = 5 at beta = gamma = 5 in log10(1 + w), falls costing
800 far from it), for checking the protocol in seconds; its files are named
``tuner_benchmark_valley.*``.

    python examples/tuner_benchmark.py                          # the full benchmark
    python examples/tuner_benchmark.py --calls 3 --seeds 1 --duration 0.5 \\
        --cases push --out /tmp/bench --work /tmp/bench/work     # a smoke test
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import json
import math
import pathlib
import time
from collections.abc import Callable

import numpy as np

from rwalk_drake.common.json_safe import write_json
from rwalk_drake.experiment.evaluation import EvaluationRequest, evaluate
from rwalk_drake.experiment.scenarios import SCENARIOS
from rwalk_drake.tuning.dispatch import run_evaluation
from rwalk_drake.tuning.executors import make_executor, stop_executor
from rwalk_drake.tuning.tuner import TuningConfig, tune

METHODS = ("tuner", "tuner_linear_raw", "random", "optuna")
#: Variants of the tuner that ``--methods`` also accepts: (search space, cost transform).
TUNER_VARIANTS = {
    "tuner": ("log", "log"),
    "tuner_linear_raw": ("linear", "raw"),
    "tuner_log_raw": ("log", "raw"),
    "tuner_log_capped": ("log", "capped"),
    "tuner_linear_log": ("linear", "log"),
}
CHECKPOINTS = (10, 20, 30)
ROOT = pathlib.Path(__file__).resolve().parents[1]
MAPS = ROOT / "docs" / "scenario_maps" / "scenario_maps.jsonl"
BOUNDS = (0.0, 1000.0)
NAMES = ("beta", "gamma")


def valley(request: EvaluationRequest) -> dict:
    """The analytic stand-in of J (see the module's docstring)."""
    distance = sum((math.log10(1.0 + request.weights[k]) - math.log10(6.0)) ** 2 for k in NAMES)
    fell = distance > 1.6**2
    cost = 800.0 if fell else 5.0 + 40.0 * distance
    return {"cost": cost, "fell": fell, "fall_reason": "tipped over" if fell else ""}


def _read_journal(path: pathlib.Path) -> list[dict]:
    """The complete lines of a journal (a line cut by an interruption is dropped)."""
    if not path.is_file():
        return []
    records = []
    for line in path.read_text().splitlines():
        try:
            records.append(json.loads(line))
        except ValueError:
            break
    return records


def _append(path: pathlib.Path, record: dict) -> None:
    with path.open("a", encoding="utf-8") as file:
        file.write(json.dumps(record, allow_nan=False) + "\n")
        file.flush()


def _line(call: int, point: dict[str, float], out: dict) -> dict:
    """A journal line: the call, the weights, J, the fall and the rollout's wall time."""
    wall = out.get("wall_time_s")
    return {
        "call": call,
        **point,
        "cost": float(out["cost"]),
        "fell": bool(out["fell"]),
        "wall_time_s": None if wall is None else float(wall),
    }


def _request(case: str, weights: dict[str, float], args) -> EvaluationRequest:
    return EvaluationRequest(
        weights={"alpha": 1.0, **weights}, scenario=case, duration=args.duration, seed=0
    )


def _memo_key(request: EvaluationRequest) -> tuple:
    """What decides an evaluation's outcome (the experiment is the packaged one throughout)."""
    weights = tuple(sorted((k, float(v)) for k, v in {"alpha": 1.0, **request.weights}.items()))
    return (
        request.scenario,
        request.duration,
        request.seed,
        request.randomised,
        request.stratum,
        weights,
    )


class MemoExecutor(cf.Executor):
    """An executor that answers an evaluation it has already run from memory.

    Args:
        pool: the executor that runs new evaluations.
        known: outcomes by :func:`_memo_key`, e.g. the maps' records.
    """

    def __init__(self, pool: cf.Executor, known: dict[tuple, dict]) -> None:
        self._pool = pool
        self._known = dict(known)
        self.hits = 0

    def submit(self, fn, evaluator, request, /):  # type: ignore[override]
        key = _memo_key(request)
        if key in self._known:
            self.hits += 1
            future: cf.Future = cf.Future()
            future.set_result({**self._known[key], "memo": True, "wall_time_s": 0.0})
            return future
        future = self._pool.submit(fn, evaluator, request)

        def remember(done: cf.Future) -> None:
            if not done.cancelled() and done.exception() is None:
                self._known.setdefault(key, done.result())

        future.add_done_callback(remember)
        return future


def _map_records(duration: float) -> dict[tuple, dict]:
    """The maps' outcomes at ``duration`` by :func:`_memo_key` (the default configuration)."""
    known = {}
    for r in _read_journal(MAPS):
        if r.get("duration") != duration or r.get("config") is not None:
            continue
        request = EvaluationRequest(
            {"beta": r["beta"], "gamma": r["gamma"]}, r["scenario"], duration, seed=0
        )
        known[_memo_key(request)] = {k: v for k, v in r.items() if k not in ("beta", "gamma")}
    return known


def _evaluate_batch(
    points: list[dict[str, float]], case: str, args, pool: cf.Executor, evaluator: Callable
) -> list[dict]:
    futures = [pool.submit(run_evaluation, evaluator, _request(case, p, args)) for p in points]
    return [f.result() for f in futures]


def _run_tuner(case, method, seed, args, pool, evaluator) -> list[float]:
    folder = args.work / case / method / f"seed{seed}"
    space, transform = TUNER_VARIANTS[method]
    config = TuningConfig(
        scenario=case,
        calls=args.calls,
        seed=seed,
        workers=args.workers,
        duration=args.duration,
        search_space=space,
        cost_transform=transform,
    )
    resume = (folder / "evaluations.jsonl").is_file()
    result = tune(
        config, folder, evaluator, resume=resume, executor=pool, progress=None, plots=False
    )
    return [float(r["cost"]) for r in result.history]


def _run_random(case, seed, args, pool, evaluator) -> list[float]:
    folder = args.work / case / "random" / f"seed{seed}"
    folder.mkdir(parents=True, exist_ok=True)
    journal = folder / "evaluations.jsonl"
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(7,)))
    points = [
        dict(zip(NAMES, rng.uniform(*BOUNDS, size=2), strict=True)) for _ in range(args.calls)
    ]
    done = _read_journal(journal)
    for i in range(len(done), args.calls, args.workers):
        batch = points[i : i + args.workers]
        for k, out in enumerate(_evaluate_batch(batch, case, args, pool, evaluator)):
            _append(journal, _line(i + k + 1, batch[k], out))
    return [float(r["cost"]) for r in _read_journal(journal)][: args.calls]


def _run_optuna(case, seed, args, pool, evaluator) -> list[float] | None:
    try:
        import optuna
    except ImportError:
        return None
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    folder = args.work / case / "optuna" / f"seed{seed}"
    folder.mkdir(parents=True, exist_ok=True)
    journal = folder / "evaluations.jsonl"
    done = _read_journal(journal)
    study = optuna.create_study(direction="minimize", sampler=optuna.samplers.TPESampler(seed=seed))
    space = {name: optuna.distributions.FloatDistribution(*BOUNDS) for name in NAMES}
    call = 0
    while call < args.calls:
        size = min(args.workers, args.calls - call)
        trials = [study.ask(space) for _ in range(size)]
        points = [{name: float(t.params[name]) for name in NAMES} for t in trials]
        logged = done[call : call + size]
        for point, record in zip(points, logged, strict=False):
            if any(not math.isclose(point[n], record[n], rel_tol=1e-12) for n in NAMES):
                raise SystemExit(
                    f"{journal}: call {record['call']} is not the point Optuna proposes now "
                    "(another Optuna version?); remove the folder to start it again."
                )
        if len(logged) == size:  # replay: the seeded sampler proposes the logged points again
            costs = [float(r["cost"]) for r in logged]
        else:
            outs = _evaluate_batch(points[len(logged) :], case, args, pool, evaluator)
            for k, out in enumerate(outs, start=len(logged)):
                _append(journal, _line(call + k + 1, points[k], out))
            costs = [float(r["cost"]) for r in logged] + [float(o["cost"]) for o in outs]
        for trial, cost in zip(trials, costs, strict=True):
            study.tell(trial, cost)
        call += size
    return [float(r["cost"]) for r in _read_journal(journal)][: args.calls]


#: The 25-point grid of docs/scenario_maps/scenario_maps.jsonl, per weight.
GRID = (0.0, 10.0, 100.0, 400.0, 1000.0)


def _grid(case: str, duration: float, analytic: bool) -> tuple[int, float] | None:
    """(points, best J) of the case's map at ``duration`` in docs/scenario_maps/scenario_maps.jsonl
    (the analytic stand-in: evaluated on the same grid here)."""
    if analytic:
        costs = [
            valley(EvaluationRequest({"beta": b, "gamma": g}))["cost"] for b in GRID for g in GRID
        ]
        return len(costs), float(min(costs))
    if not MAPS.is_file():
        return None
    costs = [
        r["cost"]
        for r in _read_journal(MAPS)
        if r["scenario"] == case
        and r["duration"] == duration
        and r.get("backend", "drake") == "drake"
    ]
    return (len(costs), float(min(costs))) if costs else None


def _title(case: str, args) -> str:
    return "valley (analytic stand-in)" if args.evaluator == "valley" else case


def _checkpoints(calls: int) -> list[int]:
    return sorted({c for c in CHECKPOINTS if c <= calls} | {calls})


def _write(args, curves: dict, grids: dict, suffix: str, wall: float) -> None:
    checkpoints = _checkpoints(args.calls)
    data: dict = {}
    for case, methods in curves.items():
        data[case] = {}
        for method, per_seed in methods.items():
            data[case][method] = {
                "best_after": {
                    str(c): [float(np.min(costs[:c])) for costs in per_seed] for c in checkpoints
                }
            }
        if grids.get(case):
            points, best = grids[case]
            data[case]["grid"] = {"best_after": {str(points): [best]}}
    write_json(args.out / f"tuner_benchmark{suffix}.json", data)
    _plot(args, curves, grids, args.out / f"tuner_benchmark{suffix}.png")

    what = (
        "the analytic stand-in `valley` (not the walk)"
        if args.evaluator == "valley"
        else f"{args.duration:g} s walks under the scenario's nominal disturbance"
    )
    lines = [
        "# The tuner against its peers",
        "",
        f"Written by `examples/tuner_benchmark.py --calls {args.calls} --seeds {args.seeds} "
        f"--duration {args.duration:g} --cases {','.join(args.cases)} --workers {args.workers}"
        f"{' --methods ' + ','.join(args.methods) if args.methods != list(METHODS) else ''}"
        f"{' --evaluator valley' if args.evaluator == 'valley' else ''}` on {what}; "
        f"{args.workers} evaluations at once; this invocation took {wall / 60:.1f} min "
        "(resuming what was logged). Best J after n calls: the median over the seeds, "
        "[min, max] in brackets.",
        "",
    ]
    for case, methods in data.items():
        header = " | ".join(f"after {c}" for c in checkpoints)
        lines += [f"## {_title(case, args)}", "", f"| method | {header} |"]
        lines.append("|---|" + "---|" * len(checkpoints))
        for method, entry in methods.items():
            if method == "grid":
                continue
            cells = []
            for c in checkpoints:
                values = entry["best_after"][str(c)]
                cells.append(f"{np.median(values):.3g} [{min(values):.3g}, {max(values):.3g}]")
            lines.append(f"| {method} | " + " | ".join(cells) + " |")
        if "grid" in methods:
            ((count, (best,)),) = methods["grid"]["best_after"].items()
            lines.append(
                f"| grid ({count} points) | best {best:.3g} |" + " |" * (len(checkpoints) - 1)
            )
        final = str(checkpoints[-1])
        if "tuner" in methods:
            tuner = float(np.median(methods["tuner"]["best_after"][final]))
            verdicts = []
            for peer in ("grid", "random", "optuna"):
                if peer not in methods:
                    continue
                values = list(methods[peer]["best_after"].values())[-1]
                reference = float(np.median(values))
                verdicts.append(
                    f"{'below' if tuner < reference else 'NOT below'} {peer} ({reference:.3g})"
                )
            lines += ["", f"After {final} calls the tuner's median best J, {tuner:.3g}, is "
                      + ", ".join(verdicts) + "."]  # fmt: skip
        lines.append("")
    lines.append(f"![best J so far against calls](tuner_benchmark{suffix}.png)")
    (args.out / f"tuner_benchmark{suffix}.md").write_text("\n".join(lines) + "\n")


def _plot(args, curves: dict, grids: dict, path: pathlib.Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cases = list(curves)
    fig, axes = plt.subplots(
        1, len(cases), figsize=(5.0 * len(cases), 3.8), layout="constrained", squeeze=False
    )
    for ax, case in zip(axes[0], cases, strict=True):
        for method, per_seed in curves[case].items():
            best = np.minimum.accumulate(np.array(per_seed, dtype=float), axis=1)
            calls = np.arange(1, best.shape[1] + 1)
            (line,) = ax.plot(calls, np.median(best, axis=0), label=method)
            ax.fill_between(calls, best.min(axis=0), best.max(axis=0), alpha=0.15,
                            color=line.get_color())  # fmt: skip
        if grids.get(case):
            points, best = grids[case]
            ax.axhline(best, color="k", ls="--", lw=1, label=f"grid ({points} points)")
        ax.set_yscale("log")
        ax.set_xlabel("call")
        ax.set_ylabel("best J so far")
        ax.set_title(_title(case, args))
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small")
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--cases", default="push,friction", help="comma-separated scenarios")
    parser.add_argument("--methods", default=",".join(METHODS), help="comma-separated")
    parser.add_argument("--calls", type=int, default=30, help="evaluations per run")
    parser.add_argument("--seeds", type=int, default=3, help="seeds of every stochastic method")
    parser.add_argument("--duration", type=float, default=5.0, help="simulated time, s")
    parser.add_argument("--workers", type=int, default=2, help="evaluations at once")
    parser.add_argument("--evaluator", choices=("walk", "valley"), default="walk")
    parser.add_argument("--out", type=pathlib.Path, default=ROOT / "docs")
    parser.add_argument(
        "--work",
        type=pathlib.Path,
        default=None,
        help="journals (default: out/tuner_benchmark[_valley] under the current folder)",
    )
    args = parser.parse_args()
    args.cases = args.cases.split(",")
    methods = args.methods = args.methods.split(",")
    for case in args.cases:
        if case not in SCENARIOS:
            parser.error(f"unknown case '{case}'; valid: {list(SCENARIOS)}")
    for method in methods:
        if method not in METHODS and method not in TUNER_VARIANTS:
            valid = list(dict.fromkeys([*METHODS, *TUNER_VARIANTS]))
            parser.error(f"unknown method '{method}'; valid: {valid}")
    if min(args.calls, args.seeds, args.workers) < 1 or not args.duration > 0:
        parser.error("--calls, --seeds, --workers must be >= 1 and --duration > 0")
    suffix = "_valley" if args.evaluator == "valley" else ""
    evaluator = valley if args.evaluator == "valley" else evaluate
    args.work = args.work or pathlib.Path("out") / f"tuner_benchmark{suffix}"
    args.out.mkdir(parents=True, exist_ok=True)

    start = time.perf_counter()
    curves: dict = {}
    grids = {case: _grid(case, args.duration, args.evaluator == "valley") for case in args.cases}
    processes = make_executor("local", args.workers)
    known = _map_records(args.duration) if args.evaluator == "walk" else {}
    pool = MemoExecutor(processes, known)
    try:
        # Seed by seed, so that an interrupted benchmark has whole seeds of every
        # method to report (``--seeds`` fewer reads them from the journals).
        for seed in range(args.seeds):
            for case in args.cases:
                for method in methods:
                    t0 = time.perf_counter()
                    if method in TUNER_VARIANTS:
                        costs = _run_tuner(case, method, seed, args, pool, evaluator)
                    elif method == "random":
                        costs = _run_random(case, seed, args, pool, evaluator)
                    else:
                        costs = _run_optuna(case, seed, args, pool, evaluator)
                    if costs is None:
                        if seed == 0:
                            print(f"{case} {method}: Optuna is not installed; skipped", flush=True)
                        continue
                    curves.setdefault(case, {}).setdefault(method, []).append(costs)
                    print(
                        f"{case} {method} seed {seed}: best J {min(costs):.4g} "
                        f"({time.perf_counter() - t0:.0f} s)",
                        flush=True,
                    )
    except BaseException:
        stop_executor(processes)
        raise
    processes.shutdown(wait=True)
    print(f"{pool.hits} evaluations answered from memory", flush=True)
    _write(args, curves, grids, suffix, time.perf_counter() - start)
    print(f"wrote {args.out / f'tuner_benchmark{suffix}.md'}", flush=True)


if __name__ == "__main__":
    main()
