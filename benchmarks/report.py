"""Writes docs/performance.md, one table, from the benchmarks' JSON.

Every benchmark of :data:`BENCHMARKS` prints one JSON object that holds
``plant_step_ms``, one 0.002 s SAP step of the simulated plant measured in the
same run (``benchmarks/plant_step.py``): each figure of the table stands beside
its ratio to that step, which compares across machines (a machine whose plant
step is twice as fast runs the benchmark about twice as fast). The controller
and rollout benchmarks run once per internal-model backend (``--backend``),
one row each, saved as ``<name>_<backend>.json`` (e.g.
``controller_walking_mujoco.json``, whose ``backend`` is checked); the speed
targets (:data:`TARGETS`: the walking update's median and p95, a 5 s walk, in
plant steps) stand beside their measured ratios, met or not.

    python benchmarks/report.py --run     # runs every benchmark (about an hour on
                                          # 2 cores), saves its JSON, writes the page
    python benchmarks/report.py           # the page from the saved JSON alone
    python benchmarks/report.py --run --quick --data /tmp/perf --page /tmp/perf.md
                                          # every benchmark at its smallest setting

``--run`` saves each benchmark's output as DATA/<name>.json (default
docs/performance/), with the command that produced it (``command``) and the
UTC time it finished (``measured``). Without ``--run`` a missing or malformed
file is an error that names the command producing it. The README's stated
times (between the lines ``<!-- timings -->`` and ``<!-- /timings -->``) are
rewritten from the same data with ``--readme README.md`` (``--run`` does it by
default for the repository's page).
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import json
import pathlib
import shlex
import subprocess
import sys
from collections.abc import Callable

REPOSITORY = pathlib.Path(__file__).resolve().parents[1]
DATA = REPOSITORY / "docs" / "performance"
PAGE = REPOSITORY / "docs" / "performance.md"
README = REPOSITORY / "README.md"
TIMINGS_BEGIN, TIMINGS_END = "<!-- timings -->", "<!-- /timings -->"


class ReportError(Exception):
    """A benchmark's JSON is missing or does not hold what its row needs."""


@dataclasses.dataclass(frozen=True)
class Target:
    """A speed target: a figure of the JSON at most ``limit`` plant steps.

    Args:
        label: what must hold, as the table says it (e.g. "median").
        ms: the figure in ms, from the JSON.
        limit: its most, in plant steps of the same run.
        applies: None if the target applies to this JSON, else why not (shown
            instead of met / not met).
    """

    label: str
    ms: Callable[[dict], float]
    limit: float
    applies: Callable[[dict], str | None] = lambda d: None

    def cell(self, result: dict, plant_step_ms: float) -> str:
        """``label <= limit: met (ratio)`` or ``not met``, or why it does not apply."""
        reason = self.applies(result)
        head = f"{self.label} ≤ {_steps(self.limit)}"
        if reason is not None:
            return f"{head}: {reason}"
        ratio = self.ms(result) / plant_step_ms
        return f"{head}: {'met' if ratio <= self.limit else 'not met'} ({_steps(ratio)})"


@dataclasses.dataclass(frozen=True)
class Row:
    """One line of the table, read from one benchmark's JSON.

    Args:
        what: what is timed.
        figure: the figure as the table shows it, from the JSON.
        ms: the figure in ms, the numerator of the plant-step ratio (None: the
            row has no ratio).
        targets: the speed targets shown beside it.
    """

    what: str
    figure: Callable[[dict], str]
    ms: Callable[[dict], float] | None
    targets: tuple[Target, ...] = ()


@dataclasses.dataclass(frozen=True)
class Benchmark:
    """A benchmark: its script and arguments, those of its smallest setting, its rows.

    ``backend``: the controller's internal-model backend it runs (passed as
    ``--backend``, checked against the JSON's ``backend``), None if it runs no
    controller.
    """

    name: str
    args: tuple[str, ...]
    quick: tuple[str, ...]
    rows: tuple[Row, ...]
    backend: str | None = None


def _ms(key: str) -> Callable[[dict], float]:
    return lambda d: float(d[key])


#: The internal-model backends the controller and rollout benchmarks run, one row each.
BACKENDS = ("drake", "mujoco")

#: The speed targets of the default backend, in plant steps of the same run:
#: the walking update's median and p95, and a 5 s walk.
TARGETS = {"update_median": 65.0, "update_p95": 130.0, "walk_5s": 50_000.0}
TARGET_WALK_S = 5.0


def _walk_applies(d: dict) -> str | None:
    duration = float(d["duration_s"])
    return None if duration == TARGET_WALK_S else f"for a 5 s walk (this one: {duration:g} s)"


#: The label of each part of the update split (``update_split`` in the controller's JSON).
SPLIT_PARTS = {
    "model_steps": "internal-model steps",
    "backward_pass": "backward pass",
    "jacobians": "Jacobians",
    "cost_values": "cost values",
    "quadratisation": "quadratisation",
    "rest": "rest",
}


def _split_figure(d: dict) -> str:
    split = d["update_split"]
    shares, ms = split["shares"], split["ms_median"]
    parts = ", ".join(
        f"{label} {100 * shares[key]:.0f}% ({ms[key]:.1f} ms)" for key, label in SPLIT_PARTS.items()
    )
    return f"{parts}; shares of {split['updates']} updates, ms per update (median)"


def _per_backend(
    name: str, args: tuple[str, ...], quick: tuple[str, ...], rows: tuple[Row, ...]
) -> tuple[Benchmark, ...]:
    """The benchmark once per backend of :data:`BACKENDS`, named ``<name>_<backend>``."""
    return tuple(
        Benchmark(
            f"{name}_{backend}",
            (*args, "--backend", backend),
            (*quick, "--backend", backend),
            rows,
            backend,
        )
        for backend in BACKENDS
    )


def _commands_rows() -> tuple[Row, ...]:
    def row(index: int, what: str) -> Row:
        return Row(
            what,
            lambda d: (
                f"{d['commands'][index]['wall_s'] / 60:.1f} min "
                f"(`{d['commands'][index]['command']}`)"
            ),
            lambda d: 1e3 * float(d["commands"][index]["wall_s"]),
        )

    return (
        row(0, "the README's main command, after the install: a default `rwalk tune`"),
        row(1, "the README's test command, after the install: the test suite"),
    )


#: The table's benchmarks, in its order.
BENCHMARKS = (
    Benchmark(
        "plant_step",
        ("benchmarks/plant_step.py",),
        ("benchmarks/plant_step.py", "--steps", "20"),
        (
            Row(
                "one 0.002 s SAP step of the simulated plant, standing",
                lambda d: f"{d['plant_step_ms']:.3f} ms",
                _ms("plant_step_ms"),
            ),
        ),
    ),
    Benchmark(
        "qp",
        ("benchmarks/qp.py",),
        ("benchmarks/qp.py", "--replannings", "5"),
        (
            Row(
                "the walking QP: coefficient update and solve, per replanning",
                lambda d: (
                    f"median {d['qp_solve_ms_median']:.2f} ms, "
                    f"p95 {d['qp_solve_ms_p95']:.2f} ms ({d['replannings']} replannings)"
                ),
                _ms("qp_solve_ms_median"),
            ),
        ),
    ),
    *_per_backend(
        "controller_standing",
        ("benchmarks/controller.py", "--case", "standing"),
        ("benchmarks/controller.py", "--case", "standing", "--duration", "0.05"),
        (
            Row(
                "one iLQG update, standing",
                lambda d: (
                    f"median {d['controller_step_ms_median']:.1f} ms, "
                    f"p95 {d['controller_step_ms_p95']:.1f} ms, "
                    f"{d['jacobians_per_update']:.2f} Jacobians per update"
                ),
                _ms("controller_step_ms_median"),
            ),
        ),
    ),
    *_per_backend(
        "controller_walking",
        ("benchmarks/controller.py", "--case", "walking", "--duration", "3"),
        ("benchmarks/controller.py", "--case", "walking", "--duration", "0.05"),
        (
            Row(
                "one iLQG update, walking",
                lambda d: (
                    f"median {d['controller_step_ms_median']:.1f} ms, "
                    f"p95 {d['controller_step_ms_p95']:.1f} ms, "
                    f"{d['jacobians_per_update']:.2f} Jacobians per update; the scheme's floor "
                    f"(`update_floor_ms`) {d['update_floor_ms']:.1f} ms"
                ),
                _ms("controller_step_ms_median"),
                (
                    Target("median", _ms("controller_step_ms_median"), TARGETS["update_median"]),
                    Target("p95", _ms("controller_step_ms_p95"), TARGETS["update_p95"]),
                ),
            ),
            Row("the walking update, split (`update_split`)", _split_figure, None),
        ),
    ),
    *_per_backend(
        "rollout",
        ("benchmarks/rollout.py", "--repeats", "3"),
        ("benchmarks/rollout.py", "--repeats", "1", "--duration", "0.05"),
        (
            Row(
                "one walking rollout, whole diagram",
                lambda d: (
                    f"{d['rollout_wall_s']:.1f} s of wall time for {d['duration_s']:g} s "
                    f"simulated (median of {d['repeats']})"
                ),
                lambda d: 1e3 * float(d["rollout_wall_s"]),
                (
                    Target(
                        "5 s walk",
                        lambda d: 1e3 * float(d["rollout_wall_s"]),
                        TARGETS["walk_5s"],
                        _walk_applies,
                    ),
                ),
            ),
        ),
    ),
    Benchmark(
        "ilqg_pendulum",
        ("benchmarks/ilqg_pendulum.py",),
        ("benchmarks/ilqg_pendulum.py", "--horizon", "10", "--repeats", "2"),
        (
            Row(
                "the generic iLQG solver: a backward pass at the humanoid's size "
                "(54 states, 21 torques, 20 knots), bounds active",
                lambda d: (
                    f"{d['backward_pass_nx54_nu21_n20_ms']['bounds_active']:.2f} ms "
                    f"(unbounded {d['backward_pass_nx54_nu21_n20_ms']['unbounded']:.2f} ms; "
                    f"pendulum swing-up {d['pendulum']['wall_s']:.2f} s)"
                ),
                lambda d: float(d["backward_pass_nx54_nu21_n20_ms"]["bounds_active"]),
            ),
        ),
    ),
    Benchmark(
        "commands",
        ("benchmarks/commands.py",),
        (
            "benchmarks/commands.py",
            "--tune-args",
            "--calls 2 --duration 0.2 --workers 1",
            "--pytest-args",
            "-q tests/common",
        ),
        _commands_rows(),
    ),
)


def command_line(args: tuple[str, ...]) -> str:
    """The benchmark's command as a reader types it, from the repository's root."""
    return shlex.join(("python", *args))


def run(benchmark: Benchmark, data: pathlib.Path, quick: bool) -> None:
    """Runs one benchmark from the repository's root and saves its JSON in ``data``."""
    args = benchmark.quick if quick else benchmark.args
    print(f"running {command_line(args)}", file=sys.stderr, flush=True)
    done = subprocess.run(
        [sys.executable, *args], cwd=REPOSITORY, capture_output=True, text=True, check=False
    )
    if done.returncode != 0:
        raise ReportError(f"`{command_line(args)}` failed:\n{done.stderr[-2000:]}")
    result = json.loads(done.stdout)
    result["command"] = command_line(args)
    result["measured"] = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
    data.mkdir(parents=True, exist_ok=True)
    (data / f"{benchmark.name}.json").write_text(json.dumps(result, indent=2) + "\n")


def load(benchmark: Benchmark, data: pathlib.Path) -> dict:
    """The benchmark's saved JSON; a missing or malformed file names the command to run."""
    path = data / f"{benchmark.name}.json"
    fix = (
        f"run `python benchmarks/report.py --run` (all of them), or "
        f'`{command_line(benchmark.args)}` and save its output with a "command" key as {path}'
    )
    try:
        result = json.loads(path.read_text())
    except FileNotFoundError:
        raise ReportError(f"{path} is missing: {fix}") from None
    except ValueError as error:
        raise ReportError(f"{path} is not JSON ({error}): {fix}") from None
    if not isinstance(result, dict):
        raise ReportError(f"{path} holds no JSON object: {fix}")
    return result


def _plant_step_ms(result: dict, path: pathlib.Path) -> float:
    value = result.get("plant_step_ms")
    if isinstance(value, bool) or not isinstance(value, int | float) or not value > 0:
        raise ReportError(f"{path}: plant_step_ms must be a positive number; got {value!r}")
    return float(value)


def _backend(benchmark: Benchmark, result: dict, path: pathlib.Path) -> str:
    """The table's backend cell: the JSON's backend (checked) and kernels; '' if none."""
    if benchmark.backend is None:
        return ""
    if result.get("backend") != benchmark.backend:
        raise ReportError(
            f"{path}: backend {result.get('backend')!r}, expected {benchmark.backend!r}: "
            f"run `{command_line(benchmark.args)}`"
        )
    kernels = result.get("kernels")
    return f"{benchmark.backend}, {kernels} kernels" if kernels else benchmark.backend


def table_rows(data: pathlib.Path) -> list[dict]:
    """Every row of the table: what, backend, command, figure, ratio, targets, plant step."""
    rows = []
    for benchmark in BENCHMARKS:
        result = load(benchmark, data)
        path = data / f"{benchmark.name}.json"
        if not isinstance(result.get("command"), str):
            raise ReportError(f'{path}: no "command" (the command that produced it)')
        step = _plant_step_ms(result, path)
        backend = _backend(benchmark, result, path)
        for row in benchmark.rows:
            try:
                figure = row.figure(result)
                ratio = None if row.ms is None else row.ms(result) / step
                targets = "; ".join(target.cell(result, step) for target in row.targets)
            except (KeyError, IndexError, TypeError, ValueError) as error:
                raise ReportError(f"{path}: no {error} for the row '{row.what}'") from None
            rows.append(
                {
                    "machine": _machine(result.get("machine")),
                    "what": row.what,
                    "backend": backend,
                    "command": result["command"],
                    "figure": figure,
                    "plant_steps": ratio,
                    "targets": targets,
                    "plant_step_ms": step,
                    "measured": result.get("measured", "?"),
                }
            )
    return rows


def _machine(machine: object) -> str:
    """The benchmark's machine, as the page names it ('' if its JSON does not say)."""
    if not isinstance(machine, dict):
        return ""
    cores = f"{machine['cpu_count']} cores, " if "cpu_count" in machine else ""
    return f"{cores}{machine.get('platform', machine.get('machine', ''))}".strip(", ")


def _steps(ratio: float) -> str:
    return f"{ratio:.3g}" if ratio < 1000 else f"{ratio:,.0f}"


def page(rows: list[dict]) -> str:
    """docs/performance.md: the table, and how to regenerate it."""
    lines = [
        "# Performance",
        "",
        "Written by `python benchmarks/report.py` from the JSON in `docs/performance/`;",
        "`python benchmarks/report.py --run` runs every benchmark again (one at a time,",
        "on a machine with nothing else running) and rewrites this page and the README's",
        "stated times. Each figure stands beside its ratio to one 0.002 s SAP step of the",
        "simulated plant measured in the same run: multiply that ratio by your machine's",
        "plant step (`python benchmarks/plant_step.py`) to expect the figure there.",
        "The controller and the rollout run once per internal-model backend",
        "(`controller.model.backend`, the benchmarks' `--backend`). The targets, in plant",
        "steps of the same run, are those the default backend must meet: the walking update's",
        f"median at most {_steps(TARGETS['update_median'])} and its p95 at most "
        f"{_steps(TARGETS['update_p95'])}, a 5 s walk at most {_steps(TARGETS['walk_5s'])}.",
        "",
        "| what | backend | command | figure | in plant steps | target (plant steps) "
        "| plant step of the run | measured |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        ratio = "" if r["plant_steps"] is None else _steps(r["plant_steps"])
        lines.append(
            f"| {r['what']} | {r['backend']} | `{r['command']}` | {r['figure']} | {ratio} | "
            f"{r['targets']} | {r['plant_step_ms']:.3f} ms | {r['measured']} |"
        )
    machines = sorted({r["machine"] for r in rows if r["machine"]})
    if machines:
        lines += ["", f"Machine: {'; '.join(machines)}."]
    return "\n".join(lines) + "\n"


def timings(rows: list[dict]) -> str:
    """The README's sentence on the two commands' times, from the same rows."""
    tune, tests = rows[-2], rows[-1]
    return (
        f"On this project's 2-core machine (docs/performance.md, {tune['measured']}) the "
        f"main command took {tune['figure'].split(' (')[0]} after the install and the test "
        f"command {tests['figure'].split(' (')[0]}, with a plant step of "
        f"{tune['plant_step_ms']:.3f} ms in the same run. To scale them to another machine, "
        "time its plant step (`python benchmarks/plant_step.py`) and multiply: the main "
        f"command is {_steps(tune['plant_steps'])} plant steps, the test command "
        f"{_steps(tests['plant_steps'])}."
    )


def rewrite_readme(readme: pathlib.Path, text: str) -> None:
    """Replaces the lines between the README's timing markers with ``text``."""
    lines = readme.read_text().splitlines()
    try:
        begin, end = lines.index(TIMINGS_BEGIN), lines.index(TIMINGS_END)
    except ValueError:
        raise ReportError(f"{readme} has no {TIMINGS_BEGIN} ... {TIMINGS_END} lines") from None
    readme.write_text("\n".join([*lines[: begin + 1], text, *lines[end:]]) + "\n")


def main(argv: list[str] | None = None) -> int:
    """Parses the options, runs the benchmarks if asked, writes the page; returns the status."""
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--run", action="store_true", help="run every benchmark first")
    parser.add_argument("--quick", action="store_true", help="with --run: smallest settings")
    parser.add_argument("--data", type=pathlib.Path, default=DATA, help="the JSON folder")
    parser.add_argument("--page", type=pathlib.Path, default=PAGE, help="the page to write")
    parser.add_argument(
        "--readme",
        type=pathlib.Path,
        default=None,
        help="rewrite this README's stated times (default with --run on the repository's "
        "data: README.md)",
    )
    args = parser.parse_args(argv)
    if args.quick and not args.run:
        parser.error("--quick needs --run")
    readme = args.readme
    if readme is None and args.run and args.data.resolve() == DATA and not args.quick:
        readme = README
    try:
        if args.run:
            for benchmark in BENCHMARKS:
                run(benchmark, args.data, args.quick)
        rows = table_rows(args.data)
        args.page.write_text(page(rows))
        if readme is not None:
            rewrite_readme(readme, timings(rows))
    except ReportError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print(f"wrote {args.page}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
