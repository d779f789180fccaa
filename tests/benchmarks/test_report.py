"""benchmarks/report.py: docs/performance.md from a folder of the benchmarks' JSON."""

import json
import re

import pytest

from tests.benchmarks.scripts import load_script

report = load_script("report")


def _split(updates: int) -> dict:
    shares = {
        "model_steps": 0.3,
        "backward_pass": 0.2,
        "jacobians": 0.15,
        "cost_values": 0.13,
        "quadratisation": 0.11,
        "rest": 0.11,
    }
    ms = {key: 40.0 * share for key, share in shares.items()}
    return {"updates": updates, "shares": shares, "ms_median": {**ms, "total": 40.0}}


def _controller(backend: str, median: float, p95: float, step: float, **more) -> dict:
    return {
        "backend": backend,
        "kernels": "numba",
        "controller_step_ms_median": median,
        "controller_step_ms_p95": p95,
        "jacobians_per_update": 0.5,
        "plant_step_ms": step,
        **more,
    }


def _walking(backend: str, median: float, p95: float) -> dict:
    return _controller(backend, median, p95, 0.2, update_floor_ms=8.0, update_split=_split(299))


def _rollout(backend: str, wall_s: float, duration_s: float = 5.0) -> dict:
    return {
        "backend": backend,
        "kernels": "numba",
        "rollout_wall_s": wall_s,
        "duration_s": duration_s,
        "repeats": 3,
        "plant_step_ms": 0.2,
    }


#: Small outputs of every benchmark, each with its own plant step: the Drake backend
#: misses the update's p95 target and the walk's, MuJoCo meets all three.
FIXTURES = {
    "plant_step": {"plant_step_ms": 0.2},
    "qp": {
        "qp_solve_ms_median": 0.8, "qp_solve_ms_p95": 1.2, "replannings": 300,
        "plant_step_ms": 0.2,
    },
    "controller_standing_drake": _controller("drake", 20.0, 40.0, 0.25),
    "controller_standing_mujoco": _controller("mujoco", 10.0, 20.0, 0.25),
    "controller_walking_drake": _walking("drake", 12.0, 30.0),  # 60 and 150 plant steps
    "controller_walking_mujoco": _walking("mujoco", 8.0, 20.0),  # 40 and 100
    "rollout_drake": _rollout("drake", 12.0),  # 60,000 plant steps
    "rollout_mujoco": _rollout("mujoco", 8.0),  # 40,000
    "ilqg_pendulum": {
        "pendulum": {"wall_s": 0.5},
        "backward_pass_nx54_nu21_n20_ms": {"unbounded": 1.0, "bounds_active": 2.0},
        "plant_step_ms": 0.1,
    },
    "commands": {
        "commands": [
            {"command": "rwalk tune", "wall_s": 210.0},
            {"command": "python -m pytest -q", "wall_s": 600.0},
        ],
        "plant_step_ms": 0.3,
    },
}  # fmt: skip


def _write(folder, fixtures=FIXTURES):
    folder.mkdir(parents=True, exist_ok=True)
    for name, result in fixtures.items():
        command = f"python benchmarks/{name}.py"
        (folder / f"{name}.json").write_text(json.dumps({**result, "command": command}))
    return folder


def test_every_benchmark_has_a_fixture():
    assert [b.name for b in report.BENCHMARKS] == list(FIXTURES)


def _table(tmp_path, fixtures=FIXTURES):
    """The page's table rows, each split into its cells, keyed by (what, backend)."""
    data = _write(tmp_path / "perf", fixtures)
    page = tmp_path / "performance.md"
    assert report.main(["--data", str(data), "--page", str(page)]) == 0
    lines = [line for line in page.read_text().splitlines() if line.startswith("| ")]
    header, rows = lines[0], lines[1:]
    assert header.split(" | ")[1] == "backend" and "target (plant steps)" in header
    cells = [r[2:-2].split(" | ") for r in rows]
    return {(c[0], c[1]): c for c in cells}, len(rows)


def test_the_page_has_one_row_per_figure_with_its_plant_step_ratio(tmp_path):
    table, count = _table(tmp_path)
    # Two rows per controller-walking JSON (the update and its split), two from the commands.
    assert count == 13
    walking = table[("one iLQG update, walking", "drake, numba kernels")]
    assert walking[2] == "`python benchmarks/controller_walking_drake.py`"
    assert walking[4] == "60" and walking[6] == "0.200 ms"  # 12 ms / 0.2 ms
    assert table[("one iLQG update, standing", "drake, numba kernels")][4] == "80"  # 20 / 0.25
    assert table[("one iLQG update, standing", "mujoco, numba kernels")][4] == "40"
    assert table[("one walking rollout, whole diagram", "drake, numba kernels")][4] == "60,000"
    assert table[("one walking rollout, whole diagram", "mujoco, numba kernels")][4] == "40,000"
    tests = next(r for (w, _), r in table.items() if "test command" in w)
    assert tests[1] == "" and tests[3].startswith("10.0 min") and tests[4] == "2,000,000"


def test_the_targets_stand_beside_each_backends_ratios(tmp_path):
    table, _ = _table(tmp_path)
    drake = table[("one iLQG update, walking", "drake, numba kernels")][5]
    mujoco = table[("one iLQG update, walking", "mujoco, numba kernels")][5]
    assert drake == "median ≤ 65: met (60); p95 ≤ 130: not met (150)"
    assert mujoco == "median ≤ 65: met (40); p95 ≤ 130: met (100)"
    walk = "one walking rollout, whole diagram"
    assert table[(walk, "drake, numba kernels")][5] == "5 s walk ≤ 50,000: not met (60,000)"
    assert table[(walk, "mujoco, numba kernels")][5] == "5 s walk ≤ 50,000: met (40,000)"
    # Rows without a target leave the cell empty.
    assert table[("one iLQG update, standing", "drake, numba kernels")][5] == ""


def test_a_walk_of_another_length_is_not_judged_by_the_5_s_target(tmp_path):
    table, _ = _table(tmp_path, {**FIXTURES, "rollout_mujoco": _rollout("mujoco", 0.5, 0.05)})
    cell = table[("one walking rollout, whole diagram", "mujoco, numba kernels")][5]
    assert cell == "5 s walk ≤ 50,000: for a 5 s walk (this one: 0.05 s)"


def test_the_split_row_gives_each_parts_share_and_ms(tmp_path):
    table, _ = _table(tmp_path)
    split = table[("the walking update, split (`update_split`)", "mujoco, numba kernels")]
    assert split[3].startswith("internal-model steps 30% (12.0 ms), backward pass 20% (8.0 ms)")
    assert "rest 11% (4.4 ms); shares of 299 updates" in split[3]
    assert split[4] == ""  # no plant-step ratio of its own


def test_each_backend_benchmark_passes_its_backend():
    runs = {b.name: b for b in report.BENCHMARKS if b.backend is not None}
    assert sorted(runs) == sorted(k for k in FIXTURES if k.endswith(("_drake", "_mujoco")))
    for benchmark in runs.values():
        for args in (benchmark.args, benchmark.quick):
            assert args[-2:] == ("--backend", benchmark.backend)


def test_the_readme_times_come_from_the_commands_row(tmp_path):
    data = _write(tmp_path / "perf")
    readme = tmp_path / "README.md"
    readme.write_text("intro\n<!-- timings -->\nold\n<!-- /timings -->\nend\n")
    assert (
        report.main(
            ["--data", str(data), "--page", str(tmp_path / "p.md"), "--readme", str(readme)]
        )
        == 0
    )
    lines = readme.read_text().splitlines()
    assert lines[0] == "intro" and lines[-1] == "end" and "old" not in lines
    text = lines[2]
    assert "3.5 min" in text and "10.0 min" in text and "0.300 ms" in text
    assert "is 700,000 plant steps, the test command 2,000,000." in text


@pytest.mark.parametrize(
    "damage, match",
    [
        (lambda folder: (folder / "qp.json").unlink(), r"qp\.json is missing.*benchmarks/qp\.py"),
        (
            lambda folder: (folder / "rollout_drake.json").write_text("{no"),
            "rollout_drake.json is not JSON",
        ),
        (
            lambda folder: (folder / "plant_step.json").write_text('{"command": "x"}'),
            "plant_step_ms must be a positive number",
        ),
        (
            lambda folder: (folder / "qp.json").write_text(
                '{"command": "x", "plant_step_ms": 0.2, "qp_solve_ms_median": 1.0}'
            ),
            "qp_solve_ms_p95",
        ),
        (
            lambda folder: (folder / "rollout_mujoco.json").write_text(
                json.dumps({**_rollout("drake", 8.0), "command": "x"})
            ),
            r"rollout_mujoco\.json: backend 'drake', expected 'mujoco'",
        ),
        (
            lambda folder: (folder / "controller_walking_drake.json").write_text(
                json.dumps({**_controller("drake", 1.0, 2.0, 0.2, update_floor_ms=1.0),
                            "command": "x"})
            ),
            "no 'update_split' for the row 'the walking update, split",
        ),
    ],
)  # fmt: skip
def test_a_missing_or_malformed_json_is_a_clear_error(tmp_path, capsys, damage, match):
    data = _write(tmp_path / "perf")
    damage(data)
    page = tmp_path / "performance.md"
    assert report.main(["--data", str(data), "--page", str(page)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ")
    assert re.search(match, err), err
    assert not page.exists()
