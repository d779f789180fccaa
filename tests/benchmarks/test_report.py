"""benchmarks/report.py: docs/performance.md from a folder of the benchmarks' JSON."""

import importlib.util
import json
import re
import sys

import pytest

from tests.support.paths import ROOT


def _report_module():
    path = ROOT / "benchmarks" / "report.py"
    spec = importlib.util.spec_from_file_location("benchmark_report_under_test", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    return module


report = _report_module()

#: Small outputs of every benchmark, each with its own plant step.
FIXTURES = {
    "plant_step": {"plant_step_ms": 0.2},
    "qp": {
        "qp_solve_ms_median": 0.8, "qp_solve_ms_p95": 1.2, "replannings": 300,
        "plant_step_ms": 0.2,
    },
    "controller_standing": {
        "controller_step_ms_median": 20.0, "controller_step_ms_p95": 40.0,
        "jacobians_per_update": 0.5, "plant_step_ms": 0.25,
    },
    "controller_walking": {
        "controller_step_ms_median": 18.0, "controller_step_ms_p95": 30.0,
        "jacobians_per_update": 0.56, "update_floor_ms": 8.0, "plant_step_ms": 0.2,
    },
    "rollout": {"rollout_wall_s": 12.0, "duration_s": 5.0, "repeats": 3, "plant_step_ms": 0.2},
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


def test_the_page_has_one_row_per_figure_with_its_plant_step_ratio(tmp_path):
    data = _write(tmp_path / "perf")
    page = tmp_path / "performance.md"
    assert report.main(["--data", str(data), "--page", str(page)]) == 0
    rows = [line for line in page.read_text().splitlines() if line.startswith("| ")][1:]
    assert len(rows) == 8  # the commands' JSON gives two rows
    by_what = {r.split(" | ")[0][2:]: r.split(" | ") for r in rows}
    walking = by_what["one iLQG update, walking"]
    assert walking[1] == "`python benchmarks/controller_walking.py`"
    assert walking[3] == "90" and walking[4] == "0.200 ms"  # 18 ms / 0.2 ms
    assert by_what["one iLQG update, standing"][3] == "80"  # 20 / 0.25, its own step
    assert by_what["one walking rollout, whole diagram"][3] == "60,000"  # 12 s / 0.2 ms
    tests = next(r for w, r in by_what.items() if "test command" in w)
    assert tests[2].startswith("10.0 min") and tests[3] == "2,000,000"  # 600 s / 0.3 ms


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
        (lambda folder: (folder / "rollout.json").write_text("{no"), "rollout.json is not JSON"),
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
