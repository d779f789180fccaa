"""End to end on the real objective: the tuning, the validation and the examples, tiny."""

import json
import subprocess
import sys

import pytest

from rwalk_drake.experiment.evaluation import EvaluationRequest, evaluate
from rwalk_drake.sim.rollout import METRICS_KEYS
from rwalk_drake.tuning.tuner import TuningConfig, tune
from tests.support.paths import ROOT


@pytest.mark.slow
def test_three_calls_of_a_short_walk(tmp_path):
    config = TuningConfig(scenario="none", calls=3, seed=0, workers=1, duration=0.4)
    result = tune(config, tmp_path, progress=None)
    lines = (tmp_path / "evaluations.jsonl").read_text().splitlines()
    records = [json.loads(line) for line in lines if line.strip().startswith("{")]
    records = [r for r in records if "cost" in r]
    assert len(records) == 3
    assert records[0]["beta"] == 1000.0 and records[0]["gamma"] == 1000.0
    assert len({(r["beta"], r["gamma"]) for r in records}) == 3
    for r in records:
        assert r["cost"] > 0 and r["wall_time_s"] > 0 and not r["fell"]
    summary = json.loads((tmp_path / "result.json").read_text())
    assert summary["calls"] == 3
    assert summary["best_cost"] == pytest.approx(min(r["cost"] for r in records))
    assert result.best_cost == pytest.approx(summary["best_cost"])
    assert (tmp_path / "convergence.png").stat().st_size > 1000


@pytest.mark.slow
def test_same_seed_same_disturbance_same_cost():
    weights = {"beta": 1.0, "gamma": 1.0}
    a = evaluate(EvaluationRequest(weights, "push_friction", 0.6, seed=5, randomised=True))
    b = evaluate(EvaluationRequest(weights, "push_friction", 0.6, seed=5, randomised=True))
    c = evaluate(EvaluationRequest(weights, "push_friction", 0.6, seed=6, randomised=True))
    assert a["cost"] == b["cost"]
    assert a["disturbance"] == b["disturbance"]
    assert a["disturbance"] != c["disturbance"]


@pytest.mark.slow
def test_walk_command_writes_its_files(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "rwalk_drake.cli.main", "walk", "--duration", "0.5",
         "--out", str(tmp_path), "--html"],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    for key in METRICS_KEYS:
        assert key in metrics  # fmt: skip
    assert metrics["sim_time_s"] == pytest.approx(0.5)
    for name in ("rollout.npz", "rollout.png", "replay.html"):
        assert (tmp_path / name).stat().st_size > 1000, name
    assert "t =" in proc.stdout  # progress


def test_plan_example_runs_small(tmp_path):
    proc = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "plan.py"), "--steps", "2", "--out",
         str(tmp_path)],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "plan_top_view.png").stat().st_size > 1000
    assert (tmp_path / "plan_time_series.png").stat().st_size > 1000
