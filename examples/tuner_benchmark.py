"""Benchmarks the tuner against its peers on the robust walking cost J, on equal terms.

For each case (by default :data:`ROBUST_CASES`: ``push_friction`` and
``friction``) it runs, over ``--seeds`` seeds, every method on (beta, gamma)
in [0, 1000]^2, each call scored exactly as ``rwalk tune --disturbances K``
scores one (``--disturbances``, default 4): the K rollouts of 5 s under the
K disturbances of :func:`rwalk_drake.tuning.disturbances.disturbance_plan`
(a Latin hypercube over the scenario's ranges, seeds
:func:`rwalk_drake.tuning.seeds.tuning_seeds` of the seed), the call's J
their mean (:func:`rwalk_drake.tuning.aggregates.aggregate_costs`), a fall if
any of them fell. Every method at seed s meets the same K disturbances
(common random numbers); ``--disturbances 1`` is the scenario's nominal
disturbance, the paper's objective. The methods:

- ``tuner``: ``rwalk_drake.tuning.tuner.tune`` on its defaults (the GP
  surrogate of log(1 + J) in u = log10(1 + w), u per weight);
- ``random_log``: uniform random points in u;
- ``optuna_tpe_log``: Optuna's TPE sampler (seeded) directly on u, each u in
  [0, log10(1001)] (the same search as ``log=True`` on 1 + w over [1, 1001]);
- ``optuna_gp_log``: Optuna's ``GPSampler`` (seeded, on its defaults: 10
  random startup trials, then a Gaussian process with log expected improvement)
  on u: the model-based third peer, the closest to the tuner. It needs torch,
  which the ``gp`` extra pins to the CPU build of this machine's wheel
  (``torch==2.13.0``: a 192 MB wheel, 745 MB installed; elsewhere install it
  from PyTorch's CPU index, since PyPI's Linux torch pulls gigabytes of CUDA
  libraries);
- ``optuna_cmaes_log``: Optuna's ``CmaEsSampler`` (seeded, with the small
  ``cmaes`` package) on u: a model-free evolution strategy, not run by default
  (``--methods`` takes it);
- ``random`` and ``optuna``: the same two on the linear w, as a default
  user gets them;
- ``grid``: the 25 points {0, 10, 100, 400, 1000}^2, scored on the same
  objective (its own evaluations, per seed).

Optuna's samplers need ``pip install "rwalk-drake[bench]"`` (and the GP's
torch ``"rwalk-drake[bench,gp]"``); a method whose package is missing is
skipped, with a line saying so. ``--methods`` also takes the tuner's other
variants (``tuner_linear_raw``, the paper's linear space and raw J;
``tuner_log_raw``, ``tuner_log_capped``, ``tuner_linear_log``), which separate
the effect of the search space from that of the cost transform, and
``tuner_lcb``, the tuner with the LCB acquisition instead of gp_hedge, and
the other candidate defaults of ``examples/tuner_defaults_screen.py``
(:data:`TUNER_VARIANTS`): ``tuner_lcb_sobol``, LCB after a Sobol initial
design (``initial_design: sobol``); ``tuner_lcb_kappa_1``, LCB with its
exploration constant at 1 (``acq_kappa``; 1.96 by default);
``tuner_cap_falls`` and ``tuner_lcb_cap_falls``, a fall told to the surrogate
as little more than the worst walk (``cost_transform: log_capped``); and
``tuner_nu_1.5`` and ``tuner_nu_0.5``, a rougher Matern kernel
(``kernel_nu``; 2.5 by default).

Every method's first call is (1000, 1000), where the paper begins (Optuna's:
``study.enqueue_trial``), and every method evaluates ``--workers`` calls at
once (the K rollouts of each) through the same local process pool. A rollout
is deterministic, so the pool answers a request it has already run in this
sitting from memory (the common first point, a point proposed twice): such a
rollout carries ``"memo": true`` and a wall time of 0, and the call still
counts as a call of its method. Each finished call is appended to
``DIR/<case>/<method>/seed<k>/evaluations.jsonl`` under ``--work DIR``
(default ``docs/tuner_benchmark``; the tuner methods' folders are tuning runs
of their own), in the tuner's format (the peers' lines add the walks'
``duration``, s), so a rerun skips everything already
done; a seeded method replays its logged calls and proposes the same points
as an uninterrupted run.

At the end it writes ``OUT/tuner_benchmark.md``, ``OUT/tuner_benchmark.json``
(case -> ``best_reference``: the lowest J any method found at each seed, and
``methods`` -> method -> ``best_after``: call count -> best J of each seed,
``calls_to_within_5pct`` of each seed (null: never), ``fell_share``, ``calls``;
``tuner_misses``: the seeds at which the tuner ended more than 5 % above that
lowest J, with what its surrogate, refitted on its calls, gives at the point
that reached it, :func:`tuner_misses`) and ``OUT/tuner_benchmark.png`` (best J so
far against calls, one panel per case). The page states this sitting's wall time
and the time of one plant step (``benchmarks/plant_step.py``) measured at its
start. Before starting, it prints how many walks the sitting has left and their
wall time at about :data:`WALK_WALL_S` s per 5 s walk on each of the 2 workers.
The tables count the complete runs only, every method of a case on the same seeds (0 .. n-1, n the
fewest complete seeds in a row of the methods shown);
``--report-only`` walks nothing and writes the page from the runs complete so
far, saying it is partial and which runs are missing (``missing_runs`` in the
JSON), so a benchmark that spans several sittings can be read as it goes.

``--evaluator valley`` replaces the walk by an analytic stand-in of its
shape (a valley of J = 5 at beta = gamma = 5 in log10(1 + w), falls costing
800 far from it; a randomised disturbance shifts the valley by a seeded
amount, so K matters), for checking the protocol in seconds; its files are
named ``tuner_benchmark_valley.*``, its journals default to
``out/tuner_benchmark_valley``.

The full benchmark is the defaults, one command (resumable: run it again after a
stop): 2 cases x 3 seeds x (6 methods x 30 calls + the grid's 25, less the common
first point counted once) x K = 4 = 4,776 walks of 5 s, about 14.6 h of wall time
at 22 s per walk on each of 2 workers (the sitting prints its own estimate first);
``--methods tuner,random_log,optuna_tpe_log,optuna_gp_log,grid`` (the issue's
peers in the tuner's space) is 3,384 walks, about 10.3 h.

    python examples/tuner_benchmark.py                          # the full benchmark
    python examples/tuner_benchmark.py --report-only            # the page from the runs so far
    python examples/tuner_benchmark.py --calls 3 --seeds 1 --duration 0.5 --disturbances 2 \\
        --cases push --out /tmp/bench --work /tmp/bench/work     # a smoke test
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import dataclasses
import importlib.util
import itertools
import math
import os
import pathlib
import time
from collections.abc import Callable, Iterable, Iterator, Sequence

import numpy as np

from rwalk_drake.common.json_safe import write_json
from rwalk_drake.experiment.evaluation import EvaluationRequest, evaluate
from rwalk_drake.experiment.scenarios import SCENARIOS, load_experiment
from rwalk_drake.tuning.config import TuningConfig
from rwalk_drake.tuning.disturbances import Disturbance, disturbance_plan
from rwalk_drake.tuning.errors import TuningError
from rwalk_drake.tuning.executors import make_executor, stop_executor
from rwalk_drake.tuning.journal import LOG_NAME, append_record, call_record, outcome, read_log
from rwalk_drake.tuning.optimizer import from_search, surrogate_at, to_search
from rwalk_drake.tuning.service import EvaluationService, RequestTemplate, WeightSetting
from rwalk_drake.tuning.tuner import tune

#: The methods run by default (``grid`` last: it has no budget of calls).
METHODS = (
    "tuner",
    "random_log",
    "optuna_tpe_log",
    "optuna_gp_log",
    "random",
    "optuna",
    "grid",
)
#: Variants of the tuner that ``--methods`` also accepts: the TuningConfig fields each
#: sets ({}: ``rwalk tune``'s defaults). ``tuner_lcb`` and ``tuner_lcb_sobol`` are the
#: candidates of the defaults screen (``examples/tuner_defaults_screen.py``).
TUNER_VARIANTS: dict[str, dict[str, object]] = {
    "tuner": {},
    "tuner_linear_raw": {"search_space": "linear", "cost_transform": "raw"},
    "tuner_log_raw": {"cost_transform": "raw"},
    "tuner_log_capped": {"cost_transform": "capped"},
    "tuner_linear_log": {"search_space": "linear"},
    "tuner_lcb": {"acq_func": "LCB"},
    "tuner_lcb_sobol": {"acq_func": "LCB", "initial_design": "sobol"},
    # log(1 + min(J, 100)): a call that fell is told as little more than the worst walk.
    "tuner_cap_falls": {"cost_transform": "log_capped"},
    "tuner_lcb_cap_falls": {"acq_func": "LCB", "cost_transform": "log_capped"},
    # LCB exploring less where the surrogate is unsure (scikit-optimize's kappa: 1.96).
    "tuner_lcb_kappa_1": {"acq_func": "LCB", "acq_kappa": 1.0},
    # A rougher Matern kernel than scikit-optimize's nu = 2.5.
    "tuner_nu_1.5": {"kernel_nu": 1.5},
    "tuner_nu_0.5": {"kernel_nu": 0.5},
}
#: The other methods: (search space, how they propose).
PEERS = {
    "random_log": ("log", "random"),
    "optuna_tpe_log": ("log", "tpe"),
    "optuna_gp_log": ("log", "gp"),
    "optuna_cmaes_log": ("log", "cmaes"),
    "random": ("linear", "random"),
    "optuna": ("linear", "tpe"),
    "grid": ("linear", "grid"),
}
#: The default cases: push with low friction (the issue's), and the case in which the
#: weights decide falls most on the fall-rate maps at the cases' own ranges
#: (docs/fall_maps/fall_maps.md, 8 draws): friction, with 12 of 25 settings that never
#: fell and 9 that fell at least half the time (push_friction: 11 and 9; model_error: 2
#: and 1; push: 10 and 0).
ROBUST_CASES = ("push_friction", "friction")
#: The best J after this many calls is in the table (and after the last call).
CHECKPOINTS = (10, 15, 30)
#: "Within 5 %": best J <= (1 + WITHIN) times the lowest J any method found at the seed.
WITHIN = 0.05
#: The chance of beating the tuner's best below which its surrogate, refitted on its
#: calls, is said to rule a point out: one sigma's tail, Phi(-1).
ONE_SIGMA_TAIL = 0.1587
#: scikit-optimize's default kappa of its LCB acquisition (one of gp_hedge's three):
#: the point is rated at the surrogate's mean less LCB_KAPPA standard deviations.
LCB_KAPPA = 1.96
#: The searched weights, the keys every journal line has.
NAMES = ("beta", "gamma")
#: The 25-point grid, per weight; the grid's first call is (1000, 1000).
GRID = (1000.0, 400.0, 100.0, 10.0, 0.0)
GRID_CALLS = len(GRID) ** 2
#: Wall time of one 5 s walk on one worker while two run at once (the default Drake
#: controller on this 2-core machine: about 11 s of wall time per walk with 2 workers,
#: measured over the fall-rate maps' walks that did not fall), s: the sitting's estimate.
WALK_WALL_S = 22.0
#: Plant steps timed at the start of a sitting (``benchmarks/plant_step.py``).
PLANT_STEPS = 300
#: Seed streams of the random searches' draws (``SeedSequence(seed, spawn_key=(stream,))``).
RANDOM_STREAMS = {"random": 7, "random_log": 8}
ROOT = pathlib.Path(__file__).resolve().parents[1]


def valley(request: EvaluationRequest) -> dict:
    """The analytic stand-in of J (see the module's docstring).

    A randomised request shifts the valley's centre in u = log10(1 + w) by a
    draw of ``request.seed``, uniform in [-0.25, 0.25] per weight, so that a
    call's mean over K disturbances depends on them.
    """
    shift = [0.0, 0.0]
    if request.randomised:
        shift = list(np.random.default_rng(request.seed).uniform(-0.25, 0.25, size=2))
    distance = sum(
        (math.log10(1.0 + request.weights[k]) - math.log10(6.0) - s) ** 2
        for k, s in zip(("beta", "gamma"), shift, strict=True)
    )
    fell = distance > 1.6**2
    cost = 800.0 if fell else 5.0 + 40.0 * distance
    return {"cost": cost, "fell": fell, "fall_reason": "tipped over" if fell else ""}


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
        known: outcomes by :func:`_memo_key` known before the sitting.
    """

    def __init__(self, pool: cf.Executor, known: dict[tuple, dict] | None = None) -> None:
        self._pool = pool
        self._known = dict(known or {})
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


def method_config(case: str, seed: int, args, **fields: object) -> TuningConfig:
    """The :class:`TuningConfig` of one method's run: its case, seed, calls, workers,
    duration and K from ``args``, the other ``fields`` (search_space, cost_transform,
    acq_func, initial_design, ...) given, ``rwalk tune``'s defaults otherwise."""
    config = TuningConfig(
        scenario=case,
        calls=args.calls,
        seed=seed,
        workers=args.workers,
        duration=args.duration,
        disturbances=args.disturbances,
    )
    config = dataclasses.replace(config, **fields)
    config.validate()
    return config


def _search_bounds(config: TuningConfig) -> list[tuple[float, float]]:
    """Each weight's bounds in the config's search coordinates u."""
    return [tuple(to_search(config, [d.low, d.high])) for d in config.dimensions]  # type: ignore[misc]


class FixedPoints:
    """Points drawn before the run (random search, the grid), handed out in order.

    Args:
        config: the run's settings (its search space maps u to w).
        searched: the points in u, the first one the upper bounds.

    Attributes:
        asked: the points asked so far, in u (each maps to its w by ``from_search``).
    """

    def __init__(self, config: TuningConfig, searched: list[list[float]]) -> None:
        self._config = config
        self._searched = searched
        self.asked: list[list[float]] = []

    def ask(self, size: int) -> list[list[float]]:
        """The next ``size`` points, in w."""
        batch = self._searched[len(self.asked) : len(self.asked) + size]
        self.asked += batch
        return [from_search(self._config, u) for u in batch]

    def tell(self, points: Sequence[Sequence[float]], costs: Sequence[float]) -> None:
        """Nothing: the points do not depend on the costs."""
        del points, costs


class OptunaPoints:
    """An Optuna study over u (the config's search space), its first trial the upper bounds.

    Args:
        config: the run's settings.
        sampler: the study's seeded sampler.

    Attributes:
        asked: the points asked so far, in u (each maps to its w by ``from_search``).
    """

    def __init__(self, config: TuningConfig, sampler) -> None:
        import optuna

        optuna.logging.set_verbosity(optuna.logging.WARNING)
        self._config = config
        self._study = optuna.create_study(direction="minimize", sampler=sampler)
        bounds = _search_bounds(config)
        self._space = {
            name: optuna.distributions.FloatDistribution(low, high)
            for name, (low, high) in zip(config.names, bounds, strict=True)
        }
        self._study.enqueue_trial(
            {n: high for n, (_, high) in zip(config.names, bounds, strict=True)}
        )
        self._trials: list = []
        self.asked: list[list[float]] = []

    def ask(self, size: int) -> list[list[float]]:
        """The next ``size`` trials' points, in w."""
        self._trials = [self._study.ask(self._space) for _ in range(size)]
        batch = [[float(t.params[n]) for n in self._config.names] for t in self._trials]
        self.asked += batch
        return [from_search(self._config, u) for u in batch]

    def tell(self, points: Sequence[Sequence[float]], costs: Sequence[float]) -> None:
        """Tells the batch's trials their costs, in call order."""
        del points
        for trial, cost in zip(self._trials, costs, strict=True):
            self._study.tell(trial, float(cost))


#: The package each optional peer's sampler needs (beside Optuna for all of them).
NEEDS: dict[str, tuple[str, ...]] = {"optuna_gp_log": ("torch",), "optuna_cmaes_log": ("cmaes",)}


def installed(method: str) -> bool:
    """Whether ``method``'s packages are installed (a tuner variant needs none)."""
    if method in TUNER_VARIANTS or PEERS[method][1] in ("random", "grid"):
        return True
    needs = ("optuna", *NEEDS.get(method, ()))
    return all(importlib.util.find_spec(name) is not None for name in needs)


def proposer(method: str, config: TuningConfig) -> FixedPoints | OptunaPoints:
    """What proposes the calls of peer ``method`` (one of PEERS) at ``config.seed``.

    Raises:
        ImportError: Optuna (or, for the GP, torch; for CMA-ES, ``cmaes``) is not installed.
    """
    kind = PEERS[method][1]
    bounds = _search_bounds(config)
    top = [high for _, high in bounds]
    if kind == "grid":
        return FixedPoints(config, [[b, g] for b in GRID for g in GRID])
    if kind == "random":
        state = np.random.SeedSequence(config.seed, spawn_key=(RANDOM_STREAMS[method],))
        rng = np.random.default_rng(state)
        draws = [[float(rng.uniform(lo, hi)) for lo, hi in bounds] for _ in range(config.calls)]
        return FixedPoints(config, [top, *draws[1:]])
    import optuna

    if kind == "tpe":
        return OptunaPoints(config, optuna.samplers.TPESampler(seed=config.seed))
    if kind == "gp":
        import torch  # noqa: F401  (GPSampler imports it only when it first fits)

        return OptunaPoints(config, optuna.samplers.GPSampler(seed=config.seed))
    import cmaes  # noqa: F401  (CmaEsSampler imports it only when it first samples)

    sampler = optuna.samplers.CmaEsSampler(seed=config.seed, warn_independent_sampling=False)
    return OptunaPoints(config, sampler)


def _folder(args, case: str, method: str, seed: int) -> pathlib.Path:
    return args.work / case / method / f"seed{seed}"


def _run_tuner(case, method, seed, args, pool, evaluator) -> list[dict]:
    """The records of a tuner variant's run (resumed if its folder holds one)."""
    folder = _folder(args, case, method, seed)
    config = method_config(case, seed, args, **TUNER_VARIANTS[method])
    resume = (folder / LOG_NAME).is_file()
    result = tune(
        config,
        folder,
        evaluator,
        experiment=args.experiment,
        resume=resume,
        executor=pool,
        progress=lambda line: print(f"{case} {method} seed {seed}: {line}", flush=True),
        plots=False,
    )
    return result.history


def run_peer(case, method, seed, args, pool, evaluator) -> list[dict] | None:
    """The records of peer ``method``'s run at ``seed``, resumed from its journal.

    Batch by batch of ``args.workers`` calls: ask the proposer, check the
    logged calls of the batch against its points, score the others (K rollouts
    each, journaled as each call finishes), tell it the batch's costs in call
    order. None: the method's package is not installed.
    """
    config = method_config(case, seed, args, search_space=PEERS[method][0])
    try:
        points = proposer(method, config)
    except ImportError:
        return None
    journal = _folder(args, case, method, seed) / LOG_NAME
    journal.parent.mkdir(parents=True, exist_ok=True)
    plan = disturbance_plan(config)
    logged = {int(r["call"]): r for r in read_log(journal, config.names)}
    _check_logged(journal, logged, plan, config.duration)
    template = RequestTemplate.of_tuning(config, args.experiment)
    calls = _budget(args, method)
    records: dict[int, dict] = {}
    started = time.perf_counter()
    with EvaluationService(evaluator, pool) as service:
        for batch, first in enumerate(range(1, calls + 1, args.workers)):
            numbers = list(range(first, min(first + args.workers, calls + 1)))
            asked = dict(zip(numbers, points.ask(len(numbers)), strict=True))
            _check_replay(journal, asked, logged, len(numbers))
            records.update({n: logged[n] for n in numbers if n in logged})
            pending = [n for n in numbers if n not in logged]
            for record in _score(config, template, plan, service, asked, pending, batch):
                append_record(journal, record)
                records[int(record["call"])] = record
                _say_call(f"{case} {method} seed {seed}", record, records, calls, started)
            points.tell([asked[n] for n in numbers], [records[n]["cost"] for n in numbers])
    return [records[n] for n in sorted(records)]


def _say_call(run: str, record: dict, records: dict, calls: int, started: float) -> None:
    """One progress line for a peer's call just journaled: its point, J, the best so far.

    Args:
        started: When the run's sitting began, s (``time.perf_counter()``).
    """
    best = min(float(r["cost"]) for r in records.values())
    fell = "  FELL" if record["fell"] else ""
    print(
        f"{run}: [{len(records):2d}/{calls}] call {record['call']}  beta={record['beta']:8.2f}  "
        f"gamma={record['gamma']:8.2f}  J={record['cost']:.4g}{fell}  best={best:.4g}  "
        f"elapsed {time.perf_counter() - started:.0f} s",
        flush=True,
    )


def _check_logged(journal: pathlib.Path, logged: dict, plan: list[Disturbance], duration) -> None:
    """SystemExit if a logged call was scored on other disturbances than ``plan``, or on
    walks of another duration."""
    expected = [d.seed for d in plan] if len(plan) > 1 else []
    for number, record in logged.items():
        seeds = [int(e["seed"]) for e in record.get("disturbances", [])]
        if seeds != expected or record.get("duration") != duration:
            raise SystemExit(
                f"{journal}: call {number} was scored on other disturbances or another "
                f"duration than --disturbances {len(plan)} --duration {duration:g} give at "
                "this seed; give another --work, or remove the folder to start it again."
            )


def _check_replay(journal: pathlib.Path, asked: dict, logged: dict, size: int) -> None:
    """SystemExit if a logged call of the batch is not the point proposed now."""
    for number, point in asked.items():
        record = logged.get(number)
        if record is None:
            continue
        same = all(
            math.isclose(float(record[n]), w, rel_tol=1e-12, abs_tol=1e-9)
            for n, w in zip(("beta", "gamma"), point, strict=True)
        )
        if not same or int(record["batch_size"]) != size:
            raise SystemExit(
                f"{journal}: call {number} is not the point the method proposes now "
                "(another --workers, or another Optuna version?); remove the folder "
                "to start it again."
            )


def _score(config, template, plan, service, asked, pending, batch) -> Iterator[dict]:
    """The records of the ``pending`` calls, each as soon as its K rollouts are in;
    TuningError for a failed rollout once the batch's other calls are in."""
    requests, owners = [], []
    for number in pending:
        setting = WeightSetting.of_point(config, asked[number])
        for k, disturbance in enumerate(plan):
            requests.append(template.request(setting, disturbance))
            owners.append((number, k))
    outcomes: dict[int, dict[int, dict]] = {n: {} for n in pending}
    failure: TuningError | None = None
    for done in service.run(requests):
        number, k = owners[done.index]
        if done.error is not None:
            failure = failure or TuningError(
                f"the evaluator failed at call {number} {asked[number]}: {done.error}"
            )
            continue
        outcomes[number][k] = outcome(done.result, plan[k].seed)
        if len(outcomes[number]) == len(plan):
            searched = WeightSetting.of_point(config, asked[number]).searched
            ordered = [outcomes[number][i] for i in range(len(plan))]
            record = call_record(config, number, batch, len(asked), searched, ordered)
            yield {**record, "duration": config.duration}
    if failure is not None:
        raise failure


def best_after(costs: Sequence[float], calls: int) -> float:
    """The lowest J among the first ``calls`` calls (all of them if there are fewer)."""
    return float(min(costs[:calls]))


def calls_to_within(costs: Sequence[float], reference: float, within: float = WITHIN):
    """The first call after which the best J is within ``within`` of ``reference``
    (best <= (1 + within) * reference), 1-based; None if it never is."""
    best = math.inf
    for number, cost in enumerate(costs, start=1):
        best = min(best, float(cost))
        if best <= (1.0 + within) * reference:
            return number
    return None


def summarise(runs: dict[str, list[list[dict]]], calls: int) -> dict:
    """A case's table from each method's records per seed (``cost``, ``fell``).

    ``best_reference``: at each seed, the lowest J any method found (the
    objective differs between seeds, which draw other disturbances). Per
    method: ``best_after`` (each checkpoint of :func:`checkpoints`; the grid:
    after its 25 calls), ``calls_to_within_5pct`` per seed (not for the grid,
    whose order is arbitrary), ``fell_share`` (of all its calls, every seed)
    and ``calls`` per seed.
    """
    seeds = max(len(per_seed) for per_seed in runs.values())
    reference = [
        min(min(float(r["cost"]) for r in ps[s]) for ps in runs.values() if s < len(ps))
        for s in range(seeds)
    ]
    methods = {}
    for method, per_seed in runs.items():
        costs = [[float(r["cost"]) for r in records] for records in per_seed]
        counts = [GRID_CALLS] if method == "grid" else checkpoints(calls)
        fell = sum(bool(r["fell"]) for records in per_seed for r in records)
        entry = {
            "best_after": {str(n): [best_after(c, n) for c in costs] for n in counts},
            "fell_share": fell / sum(len(c) for c in costs),
            "calls": [len(c) for c in costs],
        }
        if method != "grid":
            entry["calls_to_within_5pct"] = [
                calls_to_within(c, reference[s]) for s, c in enumerate(costs)
            ]
        methods[method] = entry
    return {"best_reference": reference, "methods": methods}


def checkpoints(calls: int) -> list[int]:
    """The call counts of the table: CHECKPOINTS up to ``calls``, and ``calls``."""
    return sorted({c for c in CHECKPOINTS if c <= calls} | {calls})


def read_runs(args, methods: Sequence[str]) -> dict[str, dict[str, list[list[dict]]]]:
    """case -> method -> the records of each seed: the runs :func:`sort_runs` counts."""
    return sort_runs(args, methods)[0]


def sort_runs(
    args, methods: Sequence[str], skipped: Iterable[str] = ()
) -> tuple[dict[str, dict[str, list[list[dict]]]], list[str]]:
    """The runs the page counts, and the others, from the journals under ``args.work``
    (each read once, without changing it: a sitting may be writing it).

    A case counts, for every method with at least one complete run (every call of its
    budget logged), the seeds 0 .. n-1, n the fewest complete seeds in a row from 0 among
    those methods: so that every method in a case's table stands on the same seeds (the
    same disturbances) and each seed's reference is the best of all of them.

    Args:
        skipped: Methods whose package is not installed (said so, not as unfinished).

    Returns:
        (case -> method -> the records of each counted seed; the runs not counted, each
        ``case method seed k (n of N calls)``, ``... (complete; held back ...)`` or
        ``case method: not installed``).
    """
    skipped = set(skipped)
    runs: dict = {}
    missing: list[str] = []
    for case in args.cases:
        logged = {
            m: [_records(args, case, m, seed) for seed in range(args.seeds)]
            for m in methods
            if m not in skipped
        }
        prefix = {m: _complete_prefix(per_seed, _budget(args, m)) for m, per_seed in logged.items()}
        common = min((k for k in prefix.values() if k > 0), default=0)
        for method in methods:
            if method in skipped:
                missing.append(f"{case} {method}: not installed")
                continue
            if prefix[method] > 0:
                runs.setdefault(case, {})[method] = logged[method][:common]
            budget = _budget(args, method)
            for seed, records in enumerate(logged[method]):
                if len(records) < budget:
                    missing.append(
                        f"{case} {method} seed {seed} ({len(records)} of {budget} calls)"
                    )
                elif seed >= common:
                    missing.append(
                        f"{case} {method} seed {seed} (complete; held back until every method "
                        f"in the table has seed {seed})"
                    )
    return runs, missing


def _complete_prefix(per_seed: list[list[dict]], budget: int) -> int:
    """How many seeds from 0 on have a complete run, in a row."""
    n = 0
    while n < len(per_seed) and len(per_seed[n]) >= budget:
        n += 1
    return n


def _budget(args, method: str) -> int:
    return GRID_CALLS if method == "grid" else args.calls


def _records(args, case: str, method: str, seed: int) -> list[dict]:
    """The logged calls of one run within its budget, in call order, read without
    changing the journal (a line still being written is left out).

    Raises:
        SystemExit: A line before the last is not a record (not JSON, or without a
            call, its batch, cost, fall or weights), a call appears twice, or a call
            was scored on another number of disturbances or on walks of another
            duration than ``args`` gives.
    """
    journal = _folder(args, case, method, seed) / LOG_NAME
    if not journal.is_file():
        return []
    try:
        records = read_log(journal, NAMES, repair=False)
    except TuningError as err:
        raise SystemExit(str(err)) from None
    expected = args.disturbances if args.disturbances > 1 else 0
    for record in records:
        other_k = len(record.get("disturbances") or []) != expected
        if other_k or record.get("duration", args.duration) != args.duration:
            raise SystemExit(
                f"{journal}: call {record['call']} was scored on other disturbances or another "
                f"duration than --disturbances {args.disturbances} --duration "
                f"{args.duration:g}; give the options it ran with, or another --work."
            )
    budget = _budget(args, method)
    return sorted((r for r in records if r["call"] <= budget), key=lambda r: r["call"])


def _logged_calls(journal: pathlib.Path) -> int:
    """The complete lines of a journal (without reading them as records)."""
    if not journal.is_file():
        return 0
    return journal.read_bytes().count(b"\n")


def estimate(args, methods: Sequence[str]) -> tuple[int, float]:
    """(rollouts, wall time in s) the sitting is expected to take: K rollouts per call not
    yet logged, the common first point (1000, 1000) once per case and seed, each rollout
    ``WALK_WALL_S * duration / 5`` s of one of ``workers`` workers."""
    calls = 0
    for case in args.cases:
        for seed in range(args.seeds):
            firsts = 0
            for method in methods:
                budget = _budget(args, method)
                logged = _logged_calls(_folder(args, case, method, seed) / LOG_NAME)
                calls += max(budget - logged, 0)
                firsts += logged == 0
            calls -= max(firsts - 1, 0)
    rollouts = calls * args.disturbances
    return rollouts, rollouts * WALK_WALL_S * (args.duration / 5.0) / args.workers


def plant_step_ms(steps: int = PLANT_STEPS) -> float:
    """One 0.002 s plant step, ms: ``benchmarks/plant_step.py``'s median of ``steps``."""
    path = ROOT / "benchmarks" / "plant_step.py"
    spec = importlib.util.spec_from_file_location("plant_step", path)
    module = importlib.util.module_from_spec(spec)  # type: ignore[arg-type]
    spec.loader.exec_module(module)  # type: ignore[union-attr]
    return 1e3 * module.plant_step_seconds(steps)


def _title(case: str, args) -> str:
    return f"valley (analytic stand-in, as {case})" if args.evaluator == "valley" else case


def _spread(values: Sequence[float | None], digits: str = ".3g") -> str:
    """``median [min, max]`` of the values; None counts as never (infinite)."""
    x = [math.inf if v is None else float(v) for v in values]

    def show(v: float) -> str:
        return "never" if math.isinf(v) else format(v, digits)

    return f"{show(float(np.median(x)))} [{show(min(x))}, {show(max(x))}]"


def _command(args) -> str:
    """The invocation that writes the page, every option that shapes it named."""
    line = (
        f"python examples/tuner_benchmark.py --cases {','.join(args.cases)} "
        f"--calls {args.calls} --seeds {args.seeds} --duration {args.duration:g} "
        f"--disturbances {args.disturbances} --workers {args.workers}"
    )
    if args.methods != list(METHODS):
        line += f" --methods {','.join(args.methods)}"
    return line + (" --evaluator valley" if args.evaluator == "valley" else "")


def _header(args, wall: float | None, step_ms: float) -> list[str]:
    sitting, when = (
        ("This page was written from the journals (`--report-only`)", "as the page was written")
        if wall is None
        else (
            f"This sitting took {wall / 60:.1f} min of wall time (resuming what was logged)",
            "at its start",
        )
    )
    what = (
        "the analytic stand-in `valley` (not the walk)"
        if args.evaluator == "valley"
        else f"{args.duration:g} s walks"
    )
    scored = (
        "the scenario's nominal disturbance"
        if args.disturbances == 1
        else f"the mean J of {args.disturbances} disturbances drawn as `rwalk tune "
        f"--disturbances {args.disturbances}` draws them, the same for every method at a seed"
    )
    return [
        "# The tuner against its peers",
        "",
        f"Written by `{_command(args)}` on {what}, every call scored on {scored}; "
        f"{args.workers} rollouts at once. {sitting}; one plant step "
        f"(`benchmarks/plant_step.py`, median of {PLANT_STEPS}) took {step_ms:.3f} ms {when}. "
        "Best J after n calls: the median over the seeds, [min, max] in brackets; "
        f"calls to within 5 %: the calls until the best J is within {100 * WITHIN:g} % of "
        "the lowest J any method found at that seed "
        "(median [min, max]); fell: the share of calls that fell (any of their rollouts).",
        "",
    ]


def _table(case: str, summary: dict, args) -> list[str]:
    counts = checkpoints(args.calls)
    header = " | ".join(f"after {c}" for c in counts)
    lines = [f"## {_title(case, args)}", "", f"| method | {header} | calls to within 5 % | fell |"]
    lines.append("|---|" + "---|" * (len(counts) + 2))
    for method, entry in summary["methods"].items():
        share = f"{100 * entry['fell_share']:.0f} %"
        if method == "grid":
            cells = ["—"] * (len(counts) - 1) + [
                f"{_spread(entry['best_after'][str(GRID_CALLS)])} (all {GRID_CALLS})"
            ]
            lines.append(
                f"| grid ({GRID_CALLS} points) | " + " | ".join(cells) + f" | — | {share} |"
            )
            continue
        cells = [_spread(entry["best_after"][str(c)]) for c in counts]
        within = _spread(entry["calls_to_within_5pct"], ".0f")
        lines.append(f"| {method} | " + " | ".join(cells) + f" | {within} | {share} |")
    return [*lines, "", *_verdicts(summary["methods"], args.calls), ""]


def _verdicts(methods: dict, calls: int) -> list[str]:
    """Whether the tuner's median best J after 15 and after the last call is below
    every other method's (the grid: its best of 25); none without the tuner or a peer."""
    if "tuner" not in methods or len(methods) < 2:
        return []
    lines = []
    for count in sorted({c for c in (15, calls) if c <= calls}):
        tuner = float(np.median(methods["tuner"]["best_after"][str(count)]))
        verdicts = []
        for peer, entry in methods.items():
            if peer == "tuner":
                continue
            key = str(GRID_CALLS) if peer == "grid" else str(count)
            other = float(np.median(entry["best_after"][key]))
            if tuner < other:
                verdicts.append(f"below {peer} ({other:.3g})")
            else:
                verdicts.append(
                    f"NOT below {peer} ({other:.3g}; {100 * (tuner / other - 1):.0f} % above)"
                )
        lines.append(
            f"After {count} calls the tuner's median best J, {tuner:.3g}, is "
            + ", ".join(verdicts) + "."
        )  # fmt: skip
    return lines


def tuner_misses(case: str, runs: dict[str, list[list[dict]]], args) -> list[dict]:
    """Per seed at which the tuner's best J is more than 5 % (:data:`WITHIN`) above the
    lowest any method found: that point (``point``, found ``by`` a method at
    ``cost``), the tuner's best (``tuner_point``, ``tuner_cost``), and what the
    tuner's surrogate, refitted after the run on all its calls, gives at the point:
    ``surrogate_cost`` and its one-sigma band ``surrogate_band`` (J),
    ``chance_below`` (its probability that J there beats the tuner's best),
    ``lcb_cost`` (J at its mean less :data:`LCB_KAPPA` standard deviations, what its
    LCB acquisition rates the point) and where on a 41 x 41 lattice in u that LCB is
    lowest (``lcb_lowest_point``, ``lcb_lowest_cost``: where its exploration would
    go next), the kernel's ``length_scales`` (u), and the distance of the tuner's
    nearest call, in u (``nearest_call_u``) and in length scales
    (``nearest_call_scales``).

    ``ruled_out``: the chance is below :data:`ONE_SIGMA_TAIL`, so by the end of its
    run the surrogate judged the point unlikely to beat its best (what its calls
    and length scales made of the region); otherwise it left the point open and its
    calls never came near it. The refit is not the acquisition the run acted on,
    batch by batch; it says what the run had learnt at its end.
    """
    if "tuner" not in runs:
        return []
    misses = []
    for seed, tuner in enumerate(runs["tuner"]):
        candidates = [(r, m) for m, per_seed in runs.items() if seed < len(per_seed)
                      for r in per_seed[seed]]  # fmt: skip
        best, by = min(candidates, key=lambda pair: float(pair[0]["cost"]))
        own = min(tuner, key=lambda r: float(r["cost"]))
        if float(own["cost"]) <= (1.0 + WITHIN) * float(best["cost"]):
            continue
        config = method_config(case, seed, args, **TUNER_VARIANTS["tuner"])
        point = [float(best[name]) for name in config.names]
        lattice = list(
            itertools.product(*(np.linspace(lo, hi, 41) for lo, hi in _search_bounds(config)))
        )
        lattice_w = [from_search(config, u) for u in lattice]
        at = surrogate_at(config, tuner, [point, *lattice_w])
        lowest = 1 + int(np.argmin(at.at_sigmas(-LCB_KAPPA)[1:]))
        chance = float(at.chance_below(float(own["cost"]))[0])
        scales = np.array([at.length_scales[name] for name in config.names])
        offsets = np.array(
            [np.subtract(to_search(config, [r[n] for n in config.names]), to_search(config, point))
             for r in tuner]
        )  # fmt: skip
        misses.append(
            {
                "seed": seed,
                "by": by,
                "point": point,
                "cost": float(best["cost"]),
                "tuner_point": [float(own[name]) for name in config.names],
                "tuner_cost": float(own["cost"]),
                "surrogate_cost": float(at.mean[0]),
                "surrogate_band": [float(at.low[0]), float(at.high[0])],
                "chance_below": chance,
                "ruled_out": chance < ONE_SIGMA_TAIL,
                "lcb_cost": float(at.at_sigmas(-LCB_KAPPA)[0]),
                "lcb_lowest_point": lattice_w[lowest - 1],
                "lcb_lowest_cost": float(at.at_sigmas(-LCB_KAPPA)[lowest]),
                "length_scales": at.length_scales,
                "nearest_call_u": float(np.linalg.norm(offsets, axis=1).min()),
                "nearest_call_scales": float(np.linalg.norm(offsets / scales, axis=1).min()),
            }
        )
    return misses


def _miss_lines(misses: Sequence[dict]) -> list[str]:
    """The page's account of :func:`tuner_misses`."""
    if not misses:
        return []
    lines = [
        "Where the tuner missed: its surrogate, refitted after the run on all its calls, "
        "read at the lowest-J point any method found at that seed (not the acquisition "
        "the run acted on, batch by batch, but what it had learnt by its end):",
        "",
    ]
    for miss in misses:
        point, own, lowest = (
            ", ".join(f"{w:.3g}" for w in miss[key])
            for key in ("point", "tuner_point", "lcb_lowest_point")
        )
        low, high = miss["surrogate_band"]
        scales = ", ".join(f"{n} {u:.2f}" for n, u in miss["length_scales"].items())
        chance = f"{100 * miss['chance_below']:.0f} %"
        why = (
            f"it had ruled the point out ({chance} < {100 * ONE_SIGMA_TAIL:.0f} %)"
            if miss["ruled_out"]
            else f"it had left the point open ({chance}), and the tuner's calls never came near it"
        )
        lcb = "below" if miss["lcb_cost"] < miss["tuner_cost"] else "not below"
        lines.append(
            f"- seed {miss['seed']}: {miss['by']} found J {miss['cost']:.3g} at ({point}); the "
            f"tuner's best was {miss['tuner_cost']:.3g}, at ({own}). The refitted surrogate "
            f"gives J {miss['surrogate_cost']:.3g} at ({point}) (one sigma: {low:.3g} to "
            f"{high:.3g}) and a chance of {chance} of beating {miss['tuner_cost']:.3g} there: "
            f"{why}. Its LCB (mean less {LCB_KAPPA:g} sigma) rates the point J "
            f"{miss['lcb_cost']:.3g}, {lcb} the tuner's best, and is lowest at ({lowest}) "
            f"(J {miss['lcb_lowest_cost']:.3g}). The tuner's nearest call was "
            f"{miss['nearest_call_u']:.2f} away in u, {miss['nearest_call_scales']:.1f} length "
            f"scales (in u: {scales})."
        )
    return [*lines, ""]


def write_page(
    args, runs: dict, suffix: str, wall: float | None, step_ms: float, missing: Sequence[str] = ()
) -> None:
    """``OUT/tuner_benchmark{suffix}.md``, ``.json`` and ``.png`` from the complete runs.

    Args:
        wall: The sitting's wall time, s (None: the page is written from the
            journals alone, ``--report-only``).
        missing: The runs not complete yet (:func:`sort_runs`): the page
            then says it is partial and names them.
    """
    data = {case: summarise(methods, args.calls) for case, methods in runs.items()}
    for case, methods in runs.items():
        data[case]["tuner_misses"] = tuner_misses(case, methods, args)
    write_json(
        args.out / f"tuner_benchmark{suffix}.json",
        {**data, "missing_runs": list(missing)} if missing else data,
    )
    _plot(args, runs, args.out / f"tuner_benchmark{suffix}.png")
    lines = _header(args, wall, step_ms)
    if missing:
        lines += [
            f"**Partial.** {len(missing)} run(s) are not counted yet; the tables count only "
            "the complete runs, every method of a case on the same seeds (0 .. n-1, n the "
            "fewest complete seeds in a row of the methods shown). Not counted: "
            + "; ".join(missing) + ". Run the command above again to go on.",
            "",
        ]  # fmt: skip
    for case, summary in data.items():
        lines += _table(case, summary, args) + _miss_lines(summary["tuner_misses"])
    if args.evaluator == "walk":
        lines += [_reading_line(args.out), ""]
    lines.append(f"![best J so far against calls](tuner_benchmark{suffix}.png)")
    (args.out / f"tuner_benchmark{suffix}.md").write_text("\n".join(lines) + "\n")


#: Where the project reads these figures: which of the tuner's defaults they point to.
READING = ROOT / "docs" / "tuning.md"
READING_SECTION = "on-the-robust-objective-the-goal-is-not-met"


def _reading_line(out: pathlib.Path) -> str:
    """The link from a page written in ``out`` to the reading of its figures."""
    link = pathlib.Path(os.path.relpath(READING, out.resolve())).as_posix()
    return (
        "What these figures point to among the tuner's defaults (the acquisition, its "
        "exploration constant, the initial points, the treatment of falls), and the "
        f"variants screened and walked: [docs/tuning.md]({link}#{READING_SECTION})."
    )


def _plot(args, runs: dict, path: pathlib.Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cases = list(runs)
    fig, axes = plt.subplots(
        1, len(cases), figsize=(5.5 * len(cases), 4.2), layout="constrained", squeeze=False
    )
    for ax, case in zip(axes[0], cases, strict=True):
        for method, per_seed in runs[case].items():
            costs = [[float(r["cost"]) for r in records] for records in per_seed]
            if method == "grid":
                best = float(np.median([min(c) for c in costs]))
                ax.axhline(best, color="k", ls="--", lw=1, label=f"grid ({GRID_CALLS} points)")
                continue
            length = min(len(c) for c in costs)
            best = np.minimum.accumulate(np.array([c[:length] for c in costs]), axis=1)
            calls = np.arange(1, length + 1)
            (line,) = ax.plot(calls, np.median(best, axis=0), label=method)
            ax.fill_between(calls, best.min(axis=0), best.max(axis=0), alpha=0.12,
                            color=line.get_color())  # fmt: skip
        ax.set_yscale("log")
        ax.set_xlabel("call")
        ax.set_ylabel("best J so far (median, range over seeds)")
        ax.set_title(_title(case, args))
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small")
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _parse(argv: Sequence[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--cases", default=",".join(ROBUST_CASES), help="comma-separated")
    parser.add_argument("--methods", default=",".join(METHODS), help="comma-separated")
    parser.add_argument("--calls", type=int, default=30, help="calls per run (the grid: 25)")
    parser.add_argument("--seeds", type=int, default=3, help="seeds of every method")
    parser.add_argument("--duration", type=float, default=5.0, help="simulated time, s")
    parser.add_argument("--disturbances", type=int, default=4, help="K rollouts per call")
    parser.add_argument("--workers", type=int, default=2, help="rollouts at once")
    parser.add_argument("--evaluator", choices=("walk", "valley"), default="walk")
    parser.add_argument(
        "--report-only",
        action="store_true",
        help="walk nothing: write the page from the complete runs logged so far",
    )
    parser.add_argument("--out", type=pathlib.Path, default=ROOT / "docs")
    parser.add_argument(
        "--work",
        type=pathlib.Path,
        default=None,
        help="journals (default: docs/tuner_benchmark; the valley: out/tuner_benchmark_valley)",
    )
    args = parser.parse_args(argv)
    args.cases = args.cases.split(",")
    args.methods = args.methods.split(",")
    for case in args.cases:
        if case not in SCENARIOS:
            parser.error(f"unknown case '{case}'; valid: {list(SCENARIOS)}")
    for method in args.methods:
        if method not in TUNER_VARIANTS and method not in PEERS:
            parser.error(f"unknown method '{method}'; valid: {[*TUNER_VARIANTS, *PEERS]}")
    if min(args.calls, args.seeds, args.workers, args.disturbances) < 1 or not args.duration > 0:
        parser.error("--calls, --seeds, --workers, --disturbances must be >= 1, --duration > 0")
    if args.work is None:
        valley_work = pathlib.Path("out") / "tuner_benchmark_valley"
        args.work = valley_work if args.evaluator == "valley" else ROOT / "docs" / "tuner_benchmark"
    return args


def run_all(args, pool: cf.Executor, evaluator: Callable) -> set[str]:
    """Every method on every case, seed by seed (so that an interrupted benchmark has
    whole seeds of every method to report); returns the methods skipped, their package
    not installed."""
    skipped: set[str] = set()
    for seed in range(args.seeds):
        for case in args.cases:
            for method in args.methods:
                t0 = time.perf_counter()
                if method in TUNER_VARIANTS:
                    records = _run_tuner(case, method, seed, args, pool, evaluator)
                else:
                    records = run_peer(case, method, seed, args, pool, evaluator)
                if records is None:
                    if method not in skipped:
                        print(f"{method}: its package is not installed; skipped", flush=True)
                        skipped.add(method)
                    continue
                print(
                    f"{case} {method} seed {seed}: best J {min(r['cost'] for r in records):.4g} "
                    f"({time.perf_counter() - t0:.0f} s)",
                    flush=True,
                )
    return skipped


def main(argv: Sequence[str] | None = None) -> None:
    args = _parse(argv)
    suffix = "_valley" if args.evaluator == "valley" else ""
    evaluator = valley if args.evaluator == "valley" else evaluate
    args.experiment = load_experiment(None)
    args.out.mkdir(parents=True, exist_ok=True)
    if args.report_only:
        skipped = [m for m in args.methods if not installed(m)]
        runs, missing = sort_runs(args, args.methods, skipped)
        if not runs:
            raise SystemExit(f"tuner_benchmark.py: no complete run under {args.work} yet")
        write_page(args, runs, suffix, None, plant_step_ms(), missing)
        print(f"wrote {args.out / f'tuner_benchmark{suffix}.md'} ({len(missing)} runs missing)")
        return
    rollouts, seconds = estimate(args, args.methods)
    line = (
        f"this sitting: about {rollouts} rollouts ({args.disturbances} per call not yet "
        "logged, the common first point once per case and seed)"
    )
    if args.evaluator == "walk":
        line += (
            f": {args.duration:g} s walks, about {seconds / 3600:.1f} h of wall time at "
            f"{WALK_WALL_S * args.duration / 5.0:.3g} s per walk on each of {args.workers} workers"
        )
    print(line, flush=True)
    start = time.perf_counter()
    step_ms = plant_step_ms()
    processes = make_executor("local", args.workers)
    pool = MemoExecutor(processes)
    try:
        skipped = run_all(args, pool, evaluator)
    except BaseException:
        stop_executor(processes)
        raise
    processes.shutdown(wait=True)
    print(f"{pool.hits} rollouts answered from memory", flush=True)
    runs, missing = sort_runs(args, args.methods, skipped)
    write_page(args, runs, suffix, time.perf_counter() - start, step_ms, missing)
    print(f"wrote {args.out / f'tuner_benchmark{suffix}.md'}", flush=True)


if __name__ == "__main__":
    main()
