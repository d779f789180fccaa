"""A screen of the tuner's defaults on an emulator of J fitted to the robust benchmark's calls.

A run of the robust benchmark (``examples/tuner_benchmark.py``) costs about
12 min of walks per method, case and seed, and a changed default of the tuner
has to be rerun on every case and seed. This screen asks first which change
is worth that. For each case and benchmark seed (``--cases``, ``--from-seed``)
it fits an emulator of J(u), u = log10(1 + w), to every call any method of
the benchmark logged there (the journals under ``--work``; a call is the mean
J over the same K = 4 disturbances for every method), interpolated between
the calls (:class:`Emulator`). Then it runs, against the emulator, the tuner's own loop (its
:class:`WeightOptimizer`: the first call (1000, 1000), batches of 2 told in
call order) with each variant of its defaults (:data:`VARIANTS`), at
``--seeds`` of the tuner's seeds, beside the log-space random search and
Optuna's TPE of the benchmark on the same emulator and seeds.

An emulator is not the walk: between the calls it smooths a fall's cliff into
a slope, and its lowest J is the lowest J of the calls. A variant that wins here
is a candidate for the benchmark, not a result. The emulator's cross-validated
error (5 folds, in log(1 + J)) is in the output, with its lowest J on a
201 x 201 lattice in u beside the lowest J the walks found.

Writes OUT/defaults_screen.json (per case: the emulator's fit and, per method,
the best J after 10, 15 and 30 calls at every seed with the medians),
OUT/defaults_screen.md (the tables) and OUT/defaults_screen.png (the emulator's
J over u with the benchmark's calls, and the median best J so far against
calls, per case). Nothing walks: the screen takes a few minutes of CPU.

    python examples/tuner_defaults_screen.py                   # push_friction and friction, seed 0
    python examples/tuner_defaults_screen.py --seeds 4 --variants default,initial_10
"""

from __future__ import annotations

import argparse
import dataclasses
import pathlib
import sys
import time
import warnings
from collections.abc import Callable, Sequence

import numpy as np

from rwalk_drake.common.json_safe import write_json
from rwalk_drake.experiment.evaluation import EvaluationRequest
from rwalk_drake.tuning.config import TuningConfig
from rwalk_drake.tuning.optimizer import WeightOptimizer

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import tuner_benchmark as tb  # the benchmark's journals, peers and checkpoints

#: The tuner's variants: the TuningConfig fields each changes.
VARIANTS: dict[str, dict] = {
    "default": {},
    "initial_10": {"initial_points": 10},
    "sobol_6": {"initial_design": "sobol"},
    "sobol_10": {"initial_points": 10, "initial_design": "sobol"},
    "ei": {"acq_func": "EI"},
    "lcb": {"acq_func": "LCB"},
    "lcb_sobol_6": {"acq_func": "LCB", "initial_design": "sobol"},
    "capped": {"cost_transform": "capped"},
    "log_capped": {"cost_transform": "log_capped"},
    "lcb_log_capped": {"acq_func": "LCB", "cost_transform": "log_capped"},
    "lcb_kappa_1": {"acq_func": "LCB", "acq_kappa": 1.0},
    "lcb_kappa_0.5": {"acq_func": "LCB", "acq_kappa": 0.5},
    "nu_1.5": {"kernel_nu": 1.5},
    "nu_0.5": {"kernel_nu": 0.5},
}
#: The benchmark's peers run on the emulator beside the variants.
SCREEN_PEERS = ("random_log", "optuna_tpe_log")
#: The case name of the analytic stand-in (``--cases ...,valley``): no emulator, no journals.
STAND_IN = "valley"
#: Points per weight of the lattice in u on which the emulator's lowest J is sought.
LATTICE = 201


class Emulator:
    """J(w) interpolated between the calls: inverse-distance weighting of log(1 + J) in u.

    At a call the emulator gives the call's J; between calls, the mean of
    log(1 + J) over the NEIGHBOURS nearest calls in u = log10(1 + w), weighted by
    1 / distance**POWER. It never leaves the range of the calls' J, so its lowest
    J is the walks' lowest, and a method reaches it only by calling near where
    the walks found it (a Gaussian process fitted to the same calls put its
    minimum, J < 0, far from every call, at beta = 1000).

    Args:
        points: the calls' weights (n, 2), in w.
        costs: their J (n,).
    """

    #: Calls that weigh into the emulator at a point.
    NEIGHBOURS = 8
    #: The power of the inverse distance in u.
    POWER = 3.0

    def __init__(self, points: np.ndarray, costs: np.ndarray) -> None:
        from scipy.spatial import cKDTree

        self._tree = cKDTree(self.u(points))
        self._values = np.log1p(np.asarray(costs, dtype=float))
        self._k = min(self.NEIGHBOURS, len(self._values))

    @staticmethod
    def u(points: np.ndarray) -> np.ndarray:
        """Weights (n, 2) to u = log10(1 + w)."""
        return np.log10(1.0 + np.asarray(points, dtype=float))

    def __call__(self, points: np.ndarray) -> np.ndarray:
        """J at weights (n, 2)."""
        distance, index = self._tree.query(self.u(np.atleast_2d(points)), k=self._k)
        distance, index = np.atleast_2d(distance), np.atleast_2d(index)
        at_call = distance[:, 0] < 1e-12
        weight = 1.0 / np.maximum(distance, 1e-12) ** self.POWER
        value = np.sum(weight * self._values[index], axis=1) / np.sum(weight, axis=1)
        value[at_call] = self._values[index[at_call, 0]]
        return np.expm1(value)

    @property
    def kernel(self) -> str:
        """How the emulator interpolates."""
        return f"inverse distance**{self.POWER:g} in u, {self._k} nearest calls, on log(1 + J)"


def benchmark_calls(args, case: str, seed: int) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Every distinct point the benchmark's methods called at ``seed``, its J and the methods."""
    seen: dict[tuple[float, float], float] = {}
    methods = []
    for method in (*tb.TUNER_VARIANTS, *tb.PEERS):
        records = tb._records(args, case, method, seed)
        if records:
            methods.append(method)
        for r in records:
            seen.setdefault((float(r["beta"]), float(r["gamma"])), float(r["cost"]))
    if len(seen) < 10:
        raise SystemExit(
            f"{case} seed {seed}: {len(seen)} benchmark calls under {args.work}; the "
            "emulator needs at least 10 (run examples/tuner_benchmark.py first)"
        )
    return np.array(list(seen)), np.array(list(seen.values())), methods


def cross_validated_error(points: np.ndarray, costs: np.ndarray, folds: int = 5) -> float:
    """The emulator's root-mean-square error in log(1 + J) over ``folds`` held-out folds."""
    order = np.random.default_rng(0).permutation(len(costs))
    errors = []
    for fold in np.array_split(order, folds):
        kept = np.setdiff1d(order, fold)
        emulator = Emulator(points[kept], costs[kept])
        errors += list(np.log1p(emulator(points[fold])) - np.log1p(costs[fold]))
    return float(np.sqrt(np.mean(np.square(errors))))


def lattice_lowest(emulator: Emulator, top: float = 1000.0) -> tuple[list[float], float]:
    """The lattice point in u (LATTICE per weight) where the emulator's J is lowest, in w."""
    axis = np.linspace(0.0, np.log10(1.0 + top), LATTICE)
    grid = np.array([(a, b) for a in axis for b in axis])
    weights = np.power(10.0, grid) - 1.0
    costs = emulator(weights)
    k = int(np.argmin(costs))
    return [float(w) for w in weights[k]], float(costs[k])


class TunerPoints:
    """The tuner's WeightOptimizer behind the peers' ask(size) / tell interface.

    Args:
        config: the variant's settings.
    """

    def __init__(self, config: TuningConfig) -> None:
        self._optimizer = WeightOptimizer(config)
        self._batch = 0

    def ask(self, size: int) -> list[list[float]]:
        """The next batch's ``size`` points, in w."""
        points = self._optimizer.ask(self._batch, size)
        self._batch += 1
        return points

    def tell(self, points: Sequence[Sequence[float]], costs: Sequence[float]) -> None:
        """Tells the batch's costs, in call order."""
        self._optimizer.tell(points, costs)


def run_method(
    method: str, config: TuningConfig, emulator: Callable[[np.ndarray], np.ndarray]
) -> list[float]:
    """J of each call of ``method`` (a variant or a peer) against the emulator, in call order."""
    if method in VARIANTS:
        variant = dataclasses.replace(config, **VARIANTS[method])
        variant.validate()
        proposer = TunerPoints(variant)
    else:
        proposer = tb.proposer(method, config)
    costs: list[float] = []
    while len(costs) < config.calls:
        points = proposer.ask(min(config.workers, config.calls - len(costs)))
        batch = [float(j) for j in emulator(np.array(points))]
        proposer.tell(points, batch)
        costs += batch
    return costs


def best_after(costs: Sequence[float], calls: int) -> float:
    """The lowest J among the first ``calls`` calls."""
    return float(min(costs[:calls]))


def stand_in(points: np.ndarray) -> np.ndarray:
    """J of the benchmark's analytic stand-in (``tuner_benchmark.valley``, nominal) at (n, 2) w."""
    return np.array(
        [
            tb.valley(EvaluationRequest({"beta": float(b), "gamma": float(g)}))["cost"]
            for b, g in np.atleast_2d(points)
        ]
    )


def method_runs(
    args, case: str, emulator: Callable[[np.ndarray], np.ndarray]
) -> dict[str, list[list[float]]]:
    """Per method, J of each call against ``emulator`` at each of the tuner's seeds."""
    runs: dict[str, list[list[float]]] = {}
    for method in args.methods:
        started = time.perf_counter()
        runs[method] = []
        for seed in range(args.seeds):
            config = tb.method_config("push" if case == STAND_IN else case, seed, args)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                runs[method].append(run_method(method, config, emulator))
        medians = [_median_best(runs[method], n) for n in tb.CHECKPOINTS]
        print(
            f"{case} {method}: median best J after {tb.CHECKPOINTS} calls "
            f"{[round(m, 3) for m in medians]} ({time.perf_counter() - started:.0f} s)",
            flush=True,
        )
    return runs


def screen_case(args, case: str) -> dict:
    """The emulator of ``case`` (or the stand-in) and every method's runs against it."""
    if case == STAND_IN:
        return {
            "emulator": "the analytic stand-in tuner_benchmark.valley, nominal (J = 5 at w = 5)",
            "runs": method_runs(args, case, stand_in),
            "_emulator": stand_in,
            "_points": np.empty((0, 2)),
        }
    points, costs, methods = benchmark_calls(args, case, args.from_seed)
    emulator = Emulator(points, costs)
    lowest_point, lowest = lattice_lowest(emulator)
    print(
        f"{case}: emulator of {len(costs)} calls ({', '.join(methods)}), lowest J "
        f"{lowest:.3g} at {np.round(lowest_point, 1).tolist()}, walks' lowest {costs.min():.3g}",
        flush=True,
    )
    return {
        "from_seed": args.from_seed,
        "benchmark_methods": methods,
        "emulated_calls": len(costs),
        "walks_lowest_cost": float(costs.min()),
        "walks_lowest_point": [float(w) for w in points[int(np.argmin(costs))]],
        "emulator": emulator.kernel,
        "emulator_cv_rmse_log1p": cross_validated_error(points, costs),
        "emulator_lowest_point": lowest_point,
        "emulator_lowest_cost": lowest,
        "runs": method_runs(args, case, emulator),
        "_emulator": emulator,
        "_points": points,
    }


def _median_best(runs: list[list[float]], calls: int) -> float:
    return float(np.median([best_after(r, calls) for r in runs]))


def summary(case_result: dict) -> dict:
    """Per method: the best J after each checkpoint at every seed, and their medians."""
    table = {}
    for method, runs in case_result["runs"].items():
        table[method] = {
            f"best_after_{n}": [best_after(r, n) for r in runs] for n in tb.CHECKPOINTS
        } | {f"median_best_after_{n}": _median_best(runs, n) for n in tb.CHECKPOINTS}
    return table


def _emulator_line(result: dict) -> str:
    """What a case's emulator is, and how well it fits the walks' calls."""
    if "emulated_calls" not in result:
        return f"Emulator: {result['emulator']}."
    low, walks = result["emulator_lowest_point"], result["walks_lowest_point"]
    return (
        f"Emulator: {result['emulated_calls']} calls, cross-validated error "
        f"{result['emulator_cv_rmse_log1p']:.2f} in log(1 + J); its lowest J "
        f"{result['emulator_lowest_cost']:.3g} at (beta, gamma) = ({low[0]:.3g}, {low[1]:.3g}); "
        f"the walks' lowest {result['walks_lowest_cost']:.3g} at ({walks[0]:.3g}, {walks[1]:.3g})."
    )


def page(results: dict, args) -> str:
    """The markdown tables of the screen."""
    lines = [
        "# The tuner's defaults on an emulator of J",
        "",
        f"Written by `examples/tuner_defaults_screen.py --from-seed {args.from_seed} "
        f"--seeds {args.seeds} --variants {','.join(m for m in args.methods if m in VARIANTS)}"
        f" --cases {','.join(args.cases)}`: each method against an emulator of the case's "
        "J (log(1 + J) interpolated by inverse distance between every call of the robust "
        f"benchmark at seed {args.from_seed}; `{STAND_IN}`: the benchmark's analytic stand-in "
        "itself), at the "
        f"tuner's seeds 0 .. {args.seeds - 1}. Not a walk: a candidate change for the "
        "benchmark, not a result. Median best J after n calls [min, max].",
    ]
    for case, result in results.items():
        lines += ["", f"## {case}", "", _emulator_line(result), ""]
        lines += [
            "| method | " + " | ".join(f"after {n}" for n in tb.CHECKPOINTS) + " |",
            "|---|" + "---|" * len(tb.CHECKPOINTS),
        ]
        for method, runs in result["runs"].items():
            cells = []
            for n in tb.CHECKPOINTS:
                bests = [best_after(r, n) for r in runs]
                cells.append(f"{np.median(bests):.3g} [{min(bests):.3g}, {max(bests):.3g}]")
            lines.append(f"| {method} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def plot(results: dict, path: pathlib.Path) -> None:
    """Per case: the emulator's J over u with the benchmark's calls, and the median best J."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(results), 2, figsize=(11, 4.2 * len(results)), squeeze=False)
    for (case, result), (left, right) in zip(results.items(), axes, strict=True):
        axis = np.linspace(0.0, 3.0, 121)
        grid = np.array([(b, g) for g in axis for b in axis])
        costs = result["_emulator"](np.power(10.0, grid) - 1.0).reshape(len(axis), len(axis))
        image = left.contourf(axis, axis, np.log10(costs), levels=20, cmap="viridis")
        fig.colorbar(image, ax=left, label="log10 J (emulator)")
        u = Emulator.u(result["_points"])
        left.scatter(u[:, 0], u[:, 1], s=8, c="white", edgecolors="k", linewidths=0.3)
        left.set(xlabel="log10(1 + beta)", ylabel="log10(1 + gamma)", title=f"{case}: emulator")
        for method, runs in result["runs"].items():
            so_far = np.minimum.accumulate(np.array(runs), axis=1)
            right.plot(np.arange(1, so_far.shape[1] + 1), np.median(so_far, axis=0), label=method)
        right.set(yscale="log", xlabel="calls", ylabel="median best J so far", title=case)
        right.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _parse(argv: Sequence[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--cases", default=",".join(tb.ROBUST_CASES))
    parser.add_argument("--from-seed", type=int, default=0, help="the benchmark seed emulated")
    parser.add_argument("--seeds", type=int, default=10, help="the tuner's seeds 0 .. n-1")
    parser.add_argument("--calls", type=int, default=30)
    parser.add_argument("--variants", default=",".join(VARIANTS))
    parser.add_argument("--work", type=pathlib.Path, default=tb.ROOT / "docs" / "tuner_benchmark")
    parser.add_argument("--out", type=pathlib.Path, default=tb.ROOT / "docs" / "tuner_benchmark")
    args = parser.parse_args(argv)
    unknown = [v for v in args.variants.split(",") if v not in VARIANTS]
    if unknown or args.seeds < 1 or args.calls < max(tb.CHECKPOINTS):
        parser.error(
            f"unknown variants {unknown} (choose from {', '.join(VARIANTS)})"
            if unknown
            else f"--seeds must be >= 1 and --calls >= {max(tb.CHECKPOINTS)}"
        )
    args.cases = args.cases.split(",")
    known = (*tb.SCENARIOS, STAND_IN)
    if any(case not in known for case in args.cases):
        parser.error(f"unknown cases in {args.cases} (choose from {', '.join(known)})")
    args.methods = [*args.variants.split(","), *SCREEN_PEERS]
    # What the benchmark's helpers read: its walks' duration and K, 2 workers.
    args.duration, args.disturbances, args.workers = 5.0, 4, 2
    return args


def main(argv: Sequence[str] | None = None) -> None:
    args = _parse(argv)
    results = {case: screen_case(args, case) for case in args.cases}
    args.out.mkdir(parents=True, exist_ok=True)
    public = {
        case: {k: v for k, v in r.items() if not k.startswith("_")} | {"summary": summary(r)}
        for case, r in results.items()
    }
    write_json(args.out / "defaults_screen.json", public)
    (args.out / "defaults_screen.md").write_text(page(results, args))
    plot(results, args.out / "defaults_screen.png")
    print(f"wrote {args.out / 'defaults_screen.md'}", flush=True)


if __name__ == "__main__":
    main()
