"""The Bayesian optimisation of the weights on cheap analytic objectives (no simulation)."""

from __future__ import annotations

import argparse
import dataclasses
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import tuning_objectives as objectives
from pydrake.common.yaml import yaml_load_typed

from rwalk_drake.cli import tuning as cli_tuning
from rwalk_drake.common.errors import ConfigError
from rwalk_drake.tuning import loop
from rwalk_drake.tuning import tuner as tuning
from rwalk_drake.tuning.executors import InlineExecutor
from rwalk_drake.tuning.tuner import (
    LOG_NAME,
    SPLIT_DIMENSIONS,
    TuningConfig,
    TuningError,
    TuningWarning,
    WeightDimension,
    calls_to_settle,
    dimensions_for,
    tune,
)

TESTS = Path(__file__).parent


def fast_config(**changes) -> TuningConfig:
    """Cheap acquisition settings (sampling, EI) for tests about bookkeeping, not search."""
    config = TuningConfig(acq_func="EI", acq_optimizer="sampling", initial_points=4)
    return dataclasses.replace(config, **changes)


def history_of(records):
    return [(r["call"], r["beta"], r["gamma"], r["cost"], r["fell"]) for r in records]


def read_lines(path: Path):
    return [json.loads(line) for line in path.read_text().splitlines()]


# ---------------------------------------------------------------------------
# Configuration


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"calls": 0}, r"calls must be an integer >= 1; got 0"),
        ({"workers": 0}, r"workers must be an integer >= 1; got 0"),
        ({"seed": -1}, r"seed must be"),
        ({"scenario": "ice"}, r"Scenario 'ice' not known. Valid names are: \['none'"),
        ({"executor": "ray"}, r"Executor 'ray' not known"),
        ({"executor": "dask"}, r"needs a scheduler address"),
        ({"scheduler": "tcp://x:1"}, r"only used with executor 'dask'"),
        ({"duration": -1.0}, r"duration must be a positive number"),
        ({"acq_func": "UCB"}, r"acq_func 'UCB' not known"),
        ({"dimensions": [WeightDimension("beta", 1000.0, 0.0)]}, r"'beta' are reversed"),
        ({"dimensions": [WeightDimension("beta", -1.0, 10.0)]}, r"must lie in \[0, 1000\]"),
        ({"dimensions": [WeightDimension("beta", 0.0, 2000.0)]}, r"must lie in \[0, 1000\]"),
        ({"dimensions": [WeightDimension("knee")]}, r"Weight 'knee' not known. Valid names"),
        ({"dimensions": dimensions_for(["beta", "beta"])}, r"'beta' appears twice"),
        ({"dimensions": dimensions_for(["beta", "beta_x"])}, r"cannot both be searched"),
        ({"dimensions": []}, r"at least one weight"),
    ],
)
def test_bad_config_is_named(changes, match):
    with pytest.raises(ConfigError, match=match):
        dataclasses.replace(TuningConfig(), **changes).validate()


def test_config_loads_from_yaml_with_split_dimensions():
    config = yaml_load_typed(
        schema=TuningConfig,
        data="calls: 12\nworkers: 2\ndimensions: [{name: beta_x}, {name: beta_y}, "
        "{name: gamma_x, high: 500}, {name: gamma_y}]\n",
    )
    config.validate()
    assert config.names == list(SPLIT_DIMENSIONS)
    assert config.initial_point == [1000.0, 1000.0, 500.0, 1000.0]
    assert TuningConfig().names == ["beta", "gamma"]
    assert TuningConfig().calls == 30


def test_scenarios_and_the_default_objective_are_the_walking_ones():
    from rwalk_drake.experiment import evaluation, scenarios

    assert scenarios.SCENARIOS == tuning.SCENARIOS
    assert tuning.default_objective() is evaluation.evaluate


def test_calls_to_settle():
    assert calls_to_settle([5.0]) == 1
    assert calls_to_settle([10.0, 5.0, 4.0, 3.9, 3.89]) == 4  # 3.9 -> 3.89 is < 1 %
    assert calls_to_settle([10.0, 9.0, 1.0, 2.0, 3.0]) == 3
    assert calls_to_settle([0.0, 0.0]) == 1


# ---------------------------------------------------------------------------
# Search


def test_finds_the_bowl_minimum_in_20_calls(tmp_path):
    replays = []
    start = time.perf_counter()
    result = tune(
        TuningConfig(calls=20, workers=2),
        tmp_path,
        objectives.bowl,
        executor=InlineExecutor(),
        replay=lambda weights, path: replays.append((weights, path)),
        progress=None,
    )
    wall = time.perf_counter() - start
    minimum = np.array(list(objectives.BOWL_MINIMUM.values()))
    best = np.array([result.best_weights["beta"], result.best_weights["gamma"]])
    assert np.linalg.norm(best - minimum) < 60.0, (best, wall)
    assert result.best_cost < 4e-3
    assert result.calls == 20
    assert result.history[0]["beta"] == 1000.0 and result.history[0]["gamma"] == 1000.0
    assert result.history[0]["fell"] and result.history[0]["fall_reason"] == "far from the minimum"

    lines = read_lines(tmp_path / LOG_NAME)
    assert sorted(r["call"] for r in lines) == list(range(1, 21))
    for key in ("beta", "gamma", "alpha", "cost", "fell", "fall_reason", "wall_time_s"):
        assert key in lines[0]
    assert lines[0]["scenario_seen"] == "none"  # the objective's own keys are kept
    summary = json.loads((tmp_path / "result.json").read_text())
    assert summary["best_beta"] == result.best_weights["beta"]
    assert summary["best_gamma"] == result.best_weights["gamma"]
    assert summary["best_cost"] == result.best_cost
    assert summary["calls"] == 20
    costs = [r["cost"] for r in sorted(lines, key=lambda r: r["call"])]
    assert summary["calls_to_settle"] == calls_to_settle(costs)
    assert (tmp_path / "convergence.png").stat().st_size > 10_000
    assert (tmp_path / "surrogate.png").stat().st_size > 10_000
    assert replays == [({"alpha": 1.0, **result.best_weights}, tmp_path / "best_replay.html")]


def test_split_dimensions_start_at_the_upper_bounds(tmp_path):
    config = fast_config(calls=6, dimensions=dimensions_for(SPLIT_DIMENSIONS))
    result = tune(config, tmp_path, objectives.split_bowl, progress=None)
    first = result.history[0]
    assert [first[name] for name in SPLIT_DIMENSIONS] == [1000.0] * 4
    assert all(0.0 <= r[n] <= 1000.0 for r in result.history for n in SPLIT_DIMENSIONS)
    summary = json.loads((tmp_path / "result.json").read_text())
    assert set(summary["best_weights"]) == {"alpha", *SPLIT_DIMENSIONS}
    assert (tmp_path / "surrogate.png").exists()


def test_progress_lines(tmp_path):
    lines = []
    tune(fast_config(calls=3), tmp_path, objectives.bowl, progress=lines.append)
    assert lines[0].startswith("[1/3] call 1  beta= 1000.00  gamma= 1000.00  J=0.58 (fell)")
    assert "best=" in lines[1] and "elapsed" in lines[1] and "left ~" in lines[1]
    assert lines[-1].startswith("best J=")


# ---------------------------------------------------------------------------
# Determinism and resume


def test_same_seed_and_workers_give_the_same_history(tmp_path):
    config = fast_config(calls=10, workers=3, seed=7)
    a = tune(config, tmp_path / "a", objectives.bowl, executor=InlineExecutor(), progress=None)
    b = tune(config, tmp_path / "b", objectives.bowl, executor=InlineExecutor(), progress=None)
    assert history_of(a.history) == history_of(b.history)
    c = tune(dataclasses.replace(config, seed=8), tmp_path / "c", objectives.bowl, progress=None)
    assert history_of(c.history) != history_of(a.history)


def test_resume_after_a_truncated_line_matches_an_uninterrupted_run(tmp_path):
    config = fast_config(calls=10, workers=2, seed=3)
    inline = InlineExecutor()
    reference = tune(
        config, tmp_path / "ref", objectives.bowl, executor=inline, plots=False, progress=None
    )
    # Interrupted after k = 5 evaluations, the 6th killed while being written
    # (in completion order: call 5 done, call 6 of the same batch in flight).
    run = tmp_path / "run"
    run.mkdir()
    (run / "run.json").write_text((tmp_path / "ref" / "run.json").read_text())
    log_lines = (tmp_path / "ref" / LOG_NAME).read_text().splitlines(keepends=True)
    k = 5
    (run / LOG_NAME).write_text("".join(log_lines[:k]) + log_lines[k][:25])
    first_k = [json.loads(line) for line in log_lines[:k]]

    with pytest.warns(TuningWarning, match="last line is incomplete"):
        resumed = tune(
            config, run, objectives.bowl, resume=True, executor=inline, plots=False, progress=None
        )

    lines = read_lines(run / LOG_NAME)
    assert lines[:k] == first_k
    assert len(lines) == 10
    assert sorted(r["call"] for r in lines) == list(range(1, 11))
    assert len({(r["beta"], r["gamma"]) for r in lines}) == 10
    assert history_of(resumed.history) == history_of(reference.history)


def test_resume_extends_a_finished_run(tmp_path):
    config = fast_config(calls=4, workers=2)
    tune(config, tmp_path, objectives.bowl, plots=False, progress=None)
    longer = tune(
        dataclasses.replace(config, calls=7),
        tmp_path,
        objectives.bowl,
        resume=True,
        plots=False,
        progress=None,
    )
    assert longer.calls == 7
    assert sorted(r["call"] for r in read_lines(tmp_path / LOG_NAME)) == list(range(1, 8))


def test_kill_then_resume(tmp_path):
    """SIGKILL a real tuning process mid-run; the resumed log has N distinct calls."""
    script = (
        "import sys, dataclasses; sys.path.insert(0, sys.argv[2]);"
        "import tuning_objectives as o; from rwalk_drake.tuning.tuner import TuningConfig, tune;"
        "tune(TuningConfig(calls=12, duration=0.25, acq_func='EI', acq_optimizer='sampling',"
        " initial_points=4), sys.argv[1], o.slow_bowl, progress=None, plots=False)"
    )
    proc = subprocess.Popen([sys.executable, "-c", script, str(tmp_path), str(TESTS)])
    log = tmp_path / LOG_NAME
    deadline = time.monotonic() + 60.0
    try:
        while time.monotonic() < deadline:
            if log.exists() and len(log.read_text().splitlines()) >= 3:
                break
            if proc.poll() is not None:
                pytest.fail(f"the tuning process ended early with status {proc.returncode}")
            time.sleep(0.05)
        else:
            pytest.fail("no evaluation logged within 60 s")
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    before = read_lines(log)
    k = len(before)
    assert 3 <= k < 12
    config = TuningConfig(
        calls=12, duration=0.01, acq_func="EI", acq_optimizer="sampling", initial_points=4
    )
    with pytest.raises(ConfigError, match=r"duration=0.25"):  # another run's log
        tune(config, tmp_path, objectives.slow_bowl, resume=True, progress=None)
    config.duration = 0.25
    resumed = tune(config, tmp_path, objectives.slow_bowl, resume=True, progress=None, plots=False)
    after = read_lines(log)
    assert after[:k] == before
    assert sorted(r["call"] for r in after) == list(range(1, 13))
    assert resumed.calls == 12


# ---------------------------------------------------------------------------
# Bad input and failures


def test_a_folder_with_a_log_needs_resume_and_the_same_run(tmp_path):
    config = fast_config(calls=2)
    tune(config, tmp_path, objectives.bowl, plots=False, progress=None)
    with pytest.raises(ConfigError, match="already holds evaluations of this run; pass --resume"):
        tune(config, tmp_path, objectives.bowl, plots=False, progress=None)
    other = dataclasses.replace(config, scenario="push")
    with pytest.raises(ConfigError, match=r"another run's evaluations \(scenario='none'"):
        tune(other, tmp_path, objectives.bowl, plots=False, progress=None)
    with pytest.raises(ConfigError, match=r"another run's evaluations.*objective="):
        tune(config, tmp_path, objectives.split_bowl, resume=True, progress=None)
    # A log without its run.json cannot be matched.
    (tmp_path / "run.json").unlink()
    with pytest.raises(ConfigError, match=r"without a readable run.json"):
        tune(config, tmp_path, objectives.bowl, resume=True, progress=None)


def test_a_corrupt_line_inside_the_log_is_an_error(tmp_path):
    config = fast_config(calls=3)
    tune(config, tmp_path, objectives.bowl, plots=False, progress=None)
    lines = (tmp_path / LOG_NAME).read_text().splitlines()
    lines[1] = lines[1][:10]
    (tmp_path / LOG_NAME).write_text("\n".join(lines) + "\n")
    with pytest.raises(TuningError, match="line 2 is not an evaluation record"):
        tune(config, tmp_path, objectives.bowl, resume=True, progress=None)


def test_a_failing_objective_keeps_what_finished(tmp_path):
    with pytest.raises(TuningError, match=r"objective failed at call 2.*simulation exploded"):
        tune(fast_config(calls=4), tmp_path, objectives.failing, progress=None)
    lines = read_lines(tmp_path / LOG_NAME)
    assert [r["call"] for r in lines] == [1]


# ---------------------------------------------------------------------------
# The command line


def _tune_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="rwalk")
    commands = parser.add_subparsers(dest="command")
    cli_tuning.add_tune_arguments(commands.add_parser("tune"))
    return parser


def test_tune_command(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(loop, "default_objective", lambda: objectives.bowl)
    yaml = tmp_path / "tuning.yaml"
    yaml.write_text("acq_func: EI\nacq_optimizer: sampling\ninitial_points: 2\n")
    argv = [
        "tune",
        "--calls",
        "3",
        "--out",
        str(tmp_path / "out"),
        "--no-replay",
        "--tuning-config",
        str(yaml),
        "--scenario",
        "push",
        "--seed",
        "4",
    ]
    args = _tune_parser().parse_args(argv)
    assert cli_tuning.run_tune_command(args) == 0
    out = capsys.readouterr().out
    assert "[3/3] call 3" in out
    summary = json.loads((tmp_path / "out" / "result.json").read_text())
    assert summary["calls"] == 3 and summary["scenario"] == "push" and summary["seed"] == 4
    with pytest.raises(ConfigError, match="pass --resume"):
        cli_tuning.run_tune_command(_tune_parser().parse_args(argv))
    args = _tune_parser().parse_args([*argv[:2], "4", *argv[3:], "--resume"])
    assert cli_tuning.run_tune_command(args) == 0
    assert len(read_lines(tmp_path / "out" / LOG_NAME)) == 4


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["--calls", "0"], "calls must be an integer >= 1"),
        (["--workers", "0"], "workers must be an integer >= 1"),
        (["--dimensions", "beta,knee"], "Weight 'knee' not known"),
        (["--executor", "dask"], "needs a scheduler address"),
    ],
)
def test_tune_command_bad_input(tmp_path, argv, match):
    args = _tune_parser().parse_args(["tune", "--out", str(tmp_path), *argv])
    with pytest.raises(ConfigError, match=match):
        cli_tuning.run_tune_command(args)
    assert not (tmp_path / LOG_NAME).exists()


def test_unreachable_scheduler_fails_fast(tmp_path, monkeypatch):
    monkeypatch.setattr(loop, "default_objective", lambda: objectives.bowl)
    args = _tune_parser().parse_args(
        [
            "tune",
            "--out",
            str(tmp_path),
            "--executor",
            "dask",
            "--scheduler",
            "tcp://127.0.0.1:1",
            "--scheduler-timeout",
            "1",
        ]
    )
    start = time.perf_counter()
    with pytest.raises(
        ConfigError, match=r"cannot reach the Dask scheduler at 'tcp://127\.0\.0\.1:1'"
    ):
        cli_tuning.run_tune_command(args)
    assert time.perf_counter() - start < 5.0
