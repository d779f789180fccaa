"""The Bayesian optimisation of the weights on cheap analytic evaluators (no simulation)."""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import re
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
from pydrake.common.yaml import yaml_load_typed

import tests.support.tuning_evaluators as evaluators
from rwalk_drake.cli import tuning as cli_tuning
from rwalk_drake.common.errors import ConfigError
from rwalk_drake.experiment.evaluation import (
    experiment_fingerprint,
    experiment_yaml,
)
from rwalk_drake.experiment.latin_hypercube import LATTICE_VERSION, Stratum
from rwalk_drake.experiment.scenarios import ExperimentConfig, load_experiment
from rwalk_drake.tuning import loop
from rwalk_drake.tuning import tuner as tuning
from rwalk_drake.tuning.executors import InlineExecutor
from rwalk_drake.tuning.seeds import design_seed, tuning_seeds
from rwalk_drake.tuning.tuner import (
    LOG_NAME,
    RUN_NAME,
    SPLIT_DIMENSIONS,
    TuningConfig,
    TuningError,
    TuningWarning,
    WeightDimension,
    calls_to_settle,
    dimensions_for,
    disturbance_plan,
    tune,
)
from tests.support.killed_tuning import kill_when, start_tuning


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
        ({"executor": "ray"}, r"Executor 'ray' not known"),
        ({"executor": "dask"}, r"needs a scheduler address"),
        ({"scheduler": "tcp://x:1"}, r"only used with executor 'dask'"),
        ({"duration": -1.0}, r"duration must be a finite number > 0 s; got -1.0"),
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


def test_scenarios_and_the_default_evaluator_are_the_walking_ones():
    from rwalk_drake.experiment import evaluation, scenarios

    assert scenarios.SCENARIOS == tuning.SCENARIOS
    assert tuning.default_evaluator() is evaluation.evaluate


def test_calls_to_settle():
    assert calls_to_settle([5.0]) == 1
    assert calls_to_settle([10.0, 5.0, 4.0, 3.9, 3.89]) == 4  # 3.9 -> 3.89 is < 1 %
    assert calls_to_settle([10.0, 9.0, 1.0, 2.0, 3.0]) == 3
    assert calls_to_settle([0.0, 0.0]) == 1


# ---------------------------------------------------------------------------
# Search


def test_finds_the_bowl_minimum_in_20_calls(tmp_path):
    """The paper's tuner (linear space, raw J) on a bowl that is quadratic in w."""
    replays = []
    start = time.perf_counter()
    result = tune(
        TuningConfig(calls=20, workers=2, search_space="linear", cost_transform="raw"),
        tmp_path,
        evaluators.bowl,
        executor=InlineExecutor(),
        replay=lambda weights, path: replays.append((weights, path)),
        progress=None,
    )
    wall = time.perf_counter() - start
    minimum = np.array(list(evaluators.BOWL_MINIMUM.values()))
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
    assert lines[0]["scenario_seen"] == "none"  # the evaluator's own keys are kept
    summary = json.loads((tmp_path / "result.json").read_text())
    assert summary["best_beta"] == result.best_weights["beta"]
    assert summary["best_gamma"] == result.best_weights["gamma"]
    assert summary["best_cost"] == result.best_cost
    assert summary["calls"] == 20
    costs = [r["cost"] for r in sorted(lines, key=lambda r: r["call"])]
    assert summary["calls_to_settle"] == calls_to_settle(costs)
    assert (tmp_path / "convergence.png").stat().st_size > 10_000
    assert (tmp_path / "surrogate.png").stat().st_size > 10_000
    # The writer here writes no file, so the recommendation is replayed, not copied.
    assert replays == [
        ({"alpha": 1.0, **result.best_weights}, tmp_path / "best_replay.html"),
        ({"alpha": 1.0, **result.recommended.weights}, tmp_path / "recommended_replay.html"),
    ]


def test_split_dimensions_start_at_the_upper_bounds(tmp_path):
    config = fast_config(calls=6, dimensions=dimensions_for(SPLIT_DIMENSIONS))
    result = tune(config, tmp_path, evaluators.split_bowl, progress=None)
    first = result.history[0]
    assert [first[name] for name in SPLIT_DIMENSIONS] == [1000.0] * 4
    assert all(0.0 <= r[n] <= 1000.0 for r in result.history for n in SPLIT_DIMENSIONS)
    summary = json.loads((tmp_path / "result.json").read_text())
    assert set(summary["best_weights"]) == {"alpha", *SPLIT_DIMENSIONS}
    assert (tmp_path / "surrogate.png").exists()


def test_progress_lines(tmp_path):
    """One line per call in completion order, which the workers decide: no order assumed."""
    lines = []
    tune(fast_config(calls=3), tmp_path, evaluators.bowl, progress=lines.append)
    calls, summary, recommended = lines[:-2], lines[-2], lines[-1]
    assert len(calls) == 3
    assert sorted(line[: line.index("]") + 1] for line in calls) == ["[1/3]", "[2/3]", "[3/3]"]
    first = [line for line in calls if " call 1  " in line]
    assert len(first) == 1, calls
    assert re.match(r"\[\d/3\] call 1  beta= 1000.00  gamma= 1000.00  J=0.58 \(fell\)", first[0])
    for line in calls:
        assert "best=" in line and "elapsed" in line and "left ~" in line, line
    assert summary.startswith("best J=")
    assert recommended.startswith("recommended (lowest surrogate mean J=")


# ---------------------------------------------------------------------------
# Determinism and resume


def test_same_seed_and_workers_give_the_same_history(tmp_path):
    config = fast_config(calls=10, workers=3, seed=7)
    a = tune(config, tmp_path / "a", evaluators.bowl, executor=InlineExecutor(), progress=None)
    b = tune(config, tmp_path / "b", evaluators.bowl, executor=InlineExecutor(), progress=None)
    assert history_of(a.history) == history_of(b.history)
    c = tune(dataclasses.replace(config, seed=8), tmp_path / "c", evaluators.bowl, progress=None)
    assert history_of(c.history) != history_of(a.history)


def test_resume_after_a_truncated_line_matches_an_uninterrupted_run(tmp_path):
    config = fast_config(calls=10, workers=2, seed=3)
    inline = InlineExecutor()
    reference = tune(
        config, tmp_path / "ref", evaluators.bowl, executor=inline, plots=False, progress=None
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
            config, run, evaluators.bowl, resume=True, executor=inline, plots=False, progress=None
        )

    lines = read_lines(run / LOG_NAME)
    assert lines[:k] == first_k
    assert len(lines) == 10
    assert sorted(r["call"] for r in lines) == list(range(1, 11))
    assert len({(r["beta"], r["gamma"]) for r in lines}) == 10
    assert history_of(resumed.history) == history_of(reference.history)


def test_resume_extends_a_finished_run(tmp_path):
    config = fast_config(calls=4, workers=2)
    tune(config, tmp_path, evaluators.bowl, plots=False, progress=None)
    longer = tune(
        dataclasses.replace(config, calls=7),
        tmp_path,
        evaluators.bowl,
        resume=True,
        plots=False,
        progress=None,
    )
    assert longer.calls == 7
    assert sorted(r["call"] for r in read_lines(tmp_path / LOG_NAME)) == list(range(1, 8))


def test_kill_then_resume(tmp_path):
    """SIGKILL a real tuning process mid-run; the resumed log has N distinct calls."""
    proc = start_tuning(
        tmp_path,
        "slow_bowl",
        {
            "calls": 12,
            "duration": 0.25,
            "acq_func": "EI",
            "acq_optimizer": "sampling",
            "initial_points": 4,
        },
    )
    log = tmp_path / LOG_NAME
    kill_when(
        proc,
        lambda: log.exists() and len(log.read_text().splitlines()) >= 3,
        300.0,
        "three logged evaluations",
    )
    before = read_lines(log)
    k = len(before)
    assert 3 <= k < 12
    config = TuningConfig(
        calls=12, duration=0.01, acq_func="EI", acq_optimizer="sampling", initial_points=4
    )
    with pytest.raises(ConfigError, match=r"duration=0.25"):  # another run's log
        tune(config, tmp_path, evaluators.slow_bowl, resume=True, progress=None)
    config.duration = 0.25
    resumed = tune(config, tmp_path, evaluators.slow_bowl, resume=True, progress=None, plots=False)
    after = read_lines(log)
    assert after[:k] == before
    assert sorted(r["call"] for r in after) == list(range(1, 13))
    assert resumed.calls == 12


# ---------------------------------------------------------------------------
# Bad input and failures


def test_a_folder_with_a_log_needs_resume_and_the_same_run(tmp_path):
    config = fast_config(calls=2)
    tune(config, tmp_path, evaluators.bowl, plots=False, progress=None)
    with pytest.raises(ConfigError, match="already holds evaluations of this run; pass --resume"):
        tune(config, tmp_path, evaluators.bowl, plots=False, progress=None)
    other = dataclasses.replace(config, scenario="push")
    with pytest.raises(ConfigError, match=r"another run's evaluations \(scenario='none'"):
        tune(other, tmp_path, evaluators.bowl, plots=False, progress=None)
    with pytest.raises(ConfigError, match=r"another run's evaluations.*evaluator="):
        tune(config, tmp_path, evaluators.split_bowl, resume=True, progress=None)
    # A log without its run.json cannot be matched.
    (tmp_path / "run.json").unlink()
    with pytest.raises(ConfigError, match=r"without a readable run.json"):
        tune(config, tmp_path, evaluators.bowl, resume=True, progress=None)


def _with(experiment, **scenarios):
    """``experiment`` with ``scenarios`` added or replaced (the walk kept)."""
    return ExperimentConfig(walk=experiment.walk, scenarios={**experiment.scenarios, **scenarios})


def test_a_run_resumes_after_an_unrelated_scenario_is_added_not_after_its_own_changes(
    tmp_path,
):
    """The journal is tied to the walk and the run's scenario, not to the other scenarios."""
    experiment = load_experiment(None)
    config = fast_config(calls=2, scenario="push", disturbances=2)
    kwargs = {"executor": InlineExecutor(), "plots": False, "progress": None}
    tune(config, tmp_path, evaluators.disturbed_bowl, experiment=experiment, **kwargs)
    run = json.loads((tmp_path / RUN_NAME).read_text())
    own = experiment_fingerprint(experiment.of_scenario("push"))
    assert run["fingerprint"]["experiment_sha256"] == own
    recorded = yaml_load_typed(
        schema=ExperimentConfig,
        data=run["experiment_yaml"],
        defaults=ExperimentConfig(scenarios={}),
    )
    assert set(recorded.scenarios) == {"push"}
    grown = _with(
        experiment, gusty=dataclasses.replace(experiment.scenario("push"), friction_drop=True)
    )
    longer = dataclasses.replace(config, calls=3)
    result = tune(
        longer, tmp_path, evaluators.disturbed_bowl, experiment=grown, resume=True, **kwargs
    )
    assert [r["call"] for r in result.history] == [1, 2, 3]
    assert json.loads((tmp_path / RUN_NAME).read_text())["fingerprint"]["experiment_sha256"] == own
    pushes = dataclasses.replace(experiment.scenario("push").pushes, duration=0.2)
    own_changed = dataclasses.replace(experiment.scenario("push"), pushes=pushes)
    changed = {
        "its scenario": _with(grown, push=own_changed),
        "the walk": ExperimentConfig(
            walk=dataclasses.replace(experiment.walk, duration=3.0), scenarios=grown.scenarios
        ),
    }
    for what, other in changed.items():
        theirs = experiment_fingerprint(other.of_scenario("push"))
        assert theirs != own, what
        with pytest.raises(
            ConfigError, match=rf"experiment_sha256='{own}' \(this run: '{theirs}'\)"
        ):
            tune(
                longer, tmp_path, evaluators.disturbed_bowl, experiment=other, resume=True, **kwargs
            )


def test_a_run_json_of_the_whole_experiment_resumes_on_its_walk_and_scenario(tmp_path):
    """A run.json written when every scenario was fingerprinted: its YAML is narrowed again."""
    experiment = load_experiment(None)
    config = fast_config(calls=2)
    tune(config, tmp_path, evaluators.bowl, experiment=experiment, plots=False, progress=None)
    run = json.loads((tmp_path / RUN_NAME).read_text())
    # The whole experiment of the time: one scenario fewer than now.
    fewer = {k: v for k, v in experiment.scenarios.items() if k != "push"}
    smaller = ExperimentConfig(walk=experiment.walk, scenarios=fewer)
    run["fingerprint"]["experiment_sha256"] = experiment_fingerprint(smaller)
    run["experiment_yaml"] = experiment_yaml(smaller)
    (tmp_path / RUN_NAME).write_text(json.dumps(run))
    longer = dataclasses.replace(config, calls=3)
    result = tune(
        longer, tmp_path, evaluators.bowl, experiment=experiment, resume=True, progress=None
    )
    assert len(result.history) == 3
    # Its own scenario was another then.
    other_none = dataclasses.replace(experiment.scenario("push"), friction_drop=False)
    run["experiment_yaml"] = experiment_yaml(_with(smaller, none=other_none))
    (tmp_path / RUN_NAME).write_text(json.dumps(run))
    with pytest.raises(ConfigError, match=r"another run's evaluations \(experiment_sha256="):
        tune(longer, tmp_path, evaluators.bowl, experiment=experiment, resume=True, progress=None)


def test_a_corrupt_line_inside_the_log_is_an_error(tmp_path):
    config = fast_config(calls=3)
    tune(config, tmp_path, evaluators.bowl, plots=False, progress=None)
    lines = (tmp_path / LOG_NAME).read_text().splitlines()
    lines[1] = lines[1][:10]
    (tmp_path / LOG_NAME).write_text("\n".join(lines) + "\n")
    with pytest.raises(TuningError, match="line 2 is not an evaluation record"):
        tune(config, tmp_path, evaluators.bowl, resume=True, progress=None)


def test_a_failing_evaluator_keeps_what_finished(tmp_path):
    with pytest.raises(TuningError, match=r"evaluator failed at call 2.*simulation exploded"):
        tune(fast_config(calls=4), tmp_path, evaluators.failing, progress=None)
    lines = read_lines(tmp_path / LOG_NAME)
    assert [r["call"] for r in lines] == [1]


def test_a_resume_after_an_edit_of_run_json_is_refused_naming_the_field(tmp_path):
    config = fast_config(calls=2)
    tune(config, tmp_path, evaluators.bowl, plots=False, progress=None)
    path = tmp_path / RUN_NAME
    written = json.loads(path.read_text())
    for field, value in (("seed", 3), ("calls", 5), ("workers", 4)):
        edited = json.loads(json.dumps(written))
        edited["config"][field] = value
        path.write_text(json.dumps(edited))
        now = getattr(config, field)
        with pytest.raises(ConfigError, match=rf"was edited.*{field}={value} \(this run: {now}\)"):
            tune(config, tmp_path, evaluators.bowl, resume=True, plots=False, progress=None)
        assert json.loads(path.read_text())["config"][field] == value  # not written away
    # The same change given to the run itself: it goes on.
    edited = json.loads(json.dumps(written))
    edited["config"]["calls"] = 3
    path.write_text(json.dumps(edited))
    longer = dataclasses.replace(config, calls=3)
    result = tune(longer, tmp_path, evaluators.bowl, resume=True, plots=False, progress=None)
    assert result.calls == 3


def test_a_run_that_fails_before_its_first_evaluation_leaves_nothing_behind(tmp_path):
    out = tmp_path / "new" / "run"
    with pytest.raises(ConfigError, match="unknown scenario 'wind'"):
        tune(fast_config(scenario="wind"), out, evaluators.bowl, progress=None)
    assert not (tmp_path / "new").exists()
    with pytest.raises(TuningError, match="evaluator failed at call 1"):
        tune(fast_config(), out, _no_evaluation, executor=InlineExecutor(), progress=None)
    assert not (tmp_path / "new").exists()
    # A folder that was there before, with the user's files, is kept as it was.
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("mine")
    with pytest.raises(TuningError, match="evaluator failed at call 1"):
        tune(fast_config(), mine, _no_evaluation, executor=InlineExecutor(), progress=None)
    assert sorted(p.name for p in mine.iterdir()) == ["notes.txt"]


def test_repeated_points_are_said_once_in_the_tuners_words(tmp_path):
    """A search space so small that every point the surrogate proposes has been evaluated."""
    tiny = [WeightDimension("beta", 0.0, 1e-9), WeightDimension("gamma", 0.0, 1e-9)]
    config = fast_config(calls=6, workers=1, initial_points=2, dimensions=tiny)
    lines: list[str] = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        tune(
            config,
            tmp_path,
            evaluators.bowl,
            executor=InlineExecutor(),
            plots=False,
            progress=lines.append,
        )
    assert not [w for w in caught if "has been evaluated at point" in str(w.message)]
    said = [line for line in lines if "already evaluated" in line]
    assert len(said) == 1 and "(said once)" in said[0], lines
    assert len(read_lines(tmp_path / LOG_NAME)) == 6


# ---------------------------------------------------------------------------
# The command line


def _tune_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="rwalk")
    commands = parser.add_subparsers(dest="command")
    cli_tuning.add_tune_arguments(commands.add_parser("tune"))
    return parser


def test_tune_command(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(loop, "default_evaluator", lambda: evaluators.bowl)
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
    assert not (tmp_path / RUN_NAME).exists()


def _no_evaluation(request):
    raise AssertionError("an evaluation started")


def test_unreachable_scheduler_fails_before_any_evaluation(tmp_path, monkeypatch):
    """The run stops at the scheduler, within the timeout given, before any evaluation.

    The message names the timeout given (1 s, not the default); the elapsed time
    is not asserted, since the machine may be loaded.
    """
    monkeypatch.setattr(loop, "default_evaluator", lambda: _no_evaluation)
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
    with pytest.raises(
        ConfigError, match=r"cannot reach the Dask scheduler at 'tcp://127\.0\.0\.1:1' within 1 s"
    ):
        cli_tuning.run_tune_command(args)
    assert not (tmp_path / "evaluations.jsonl").exists()
    assert not (tmp_path / RUN_NAME).exists()  # nothing of the failed start is left


# ---------------------------------------------------------------------------
# The search space and the cost transform


def test_the_log_space_tuner_finds_a_valley_at_small_weights_in_20_calls(tmp_path):
    """The walking cost's shape: a minimum at w = 5 and falls at large weights."""
    results = {}
    for space, transform in (("log", "log"), ("linear", "raw")):
        config = TuningConfig(calls=20, seed=0, search_space=space, cost_transform=transform)
        results[space] = tune(
            config,
            tmp_path / space,
            evaluators.log_valley,
            executor=InlineExecutor(),
            plots=False,
            progress=None,
        )
    log = results["log"]
    assert log.history[0]["beta"] == log.history[0]["gamma"] == 1000.0  # as in the paper
    assert log.best_cost <= 1.1 * 5.0, log.best_weights
    for name in ("beta", "gamma"):
        assert 2.0 <= log.best_weights[name] <= 10.0, log.best_weights
    # The paper's linear space, kept as the comparison: far from the minimum after 20 calls.
    assert results["linear"].best_cost > 1.5 * log.best_cost
    assert all(0.0 <= r[n] <= 1000.0 for r in log.history for n in ("beta", "gamma"))


def test_the_surrogate_is_in_units_of_j(tmp_path):
    from rwalk_drake.tuning.optimizer import WeightOptimizer, surrogate_mean

    config = TuningConfig(cost_transform="log", initial_points=1)
    points = [[1000.0, 1000.0], [5.0, 5.0], [100.0, 3.0], [0.0, 50.0], [20.0, 20.0]]
    costs = [800.0, 5.0, 40.0, 30.0, 12.0]
    optimizer = WeightOptimizer(config, n_initial_points=1)
    optimizer.tell(points, costs)
    mean = optimizer.mean()
    assert mean(np.array(points)) == pytest.approx(costs, rel=0.05)
    records = [{"beta": p[0], "gamma": p[1], "cost": c} for p, c in zip(points, costs, strict=True)]
    assert surrogate_mean(config, records)(np.array(points)) == pytest.approx(costs, rel=0.05)


def test_log_capped_tells_a_fall_as_little_more_than_the_worst_walk():
    from rwalk_drake.tuning.optimizer import transform_cost, untransform_cost

    config = TuningConfig(cost_transform="log_capped", cost_cap=100.0)
    walk, worst_walk, fall = (transform_cost(config, c) for c in (20.0, 60.0, 800.0))
    assert walk == pytest.approx(math.log(21.0))
    assert fall == pytest.approx(math.log(101.0))  # the cap, not log(801)
    # The step from the worst walk to a fall is smaller than the walks' own spread
    # (under "log" it is more than twice that spread).
    assert fall - worst_walk < worst_walk - walk
    assert untransform_cost(config, np.array([walk])) == pytest.approx([20.0])


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"search_space": "sqrt"}, r"search_space 'sqrt' not known. Valid names are: \['log'"),
        ({"cost_transform": "rank"}, r"cost_transform 'rank' not known"),
        ({"cost_cap": 0.0}, r"cost_cap must be a finite number > 0; got 0.0"),
        ({"disturbances": 0}, r"disturbances must be an integer >= 1; got 0"),
        ({"disturbance_draws": "sobol"}, r"disturbance_draws 'sobol' not known. Valid names"),
    ],
)
def test_bad_search_settings_are_named(changes, match):
    with pytest.raises(ConfigError, match=match):
        dataclasses.replace(TuningConfig(), **changes).validate()


# ---------------------------------------------------------------------------
# The robust objective: K disturbances per call


def test_every_call_meets_the_same_k_disturbances(tmp_path):
    config = fast_config(calls=6, workers=2, seed=4, disturbances=3)
    result = tune(
        config, tmp_path, evaluators.disturbed_bowl, executor=InlineExecutor(), progress=None
    )
    seeds = tuning_seeds(4, 3)
    design = design_seed(4)
    assert disturbance_plan(config) == [
        (s, True, Stratum(k, 3, design)) for k, s in enumerate(seeds)
    ]
    lines = read_lines(tmp_path / LOG_NAME)
    assert len(lines) == 6
    for record in lines:
        entries = record["disturbances"]
        assert [e["seed"] for e in entries] == seeds
        assert [e["seed_seen"] for e in entries] == seeds
        assert all(e["randomised_seen"] for e in entries)
        assert [e["stratum_seen"] for e in entries] == [[k, 3, design] for k in range(3)]
        assert record["cost"] == pytest.approx(np.mean([e["cost"] for e in entries]))
        assert record["falls"] == sum(e["fell"] for e in entries)
        assert record["fell"] == (record["falls"] > 0)
        for e in entries:
            assert {"cost", "fell", "fall_reason", "wall_time_s"} <= set(e)
    # The disturbances' own part of the cost is the same for every call: the
    # differences between calls are the weights' (common random numbers).
    offsets = np.mean([(s % 1000) / 1000.0 for s in seeds])
    for record in lines:
        assert record["cost"] == pytest.approx(
            evaluators.bowl_cost(record["beta"], record["gamma"]) + offsets
        )
    summary = json.loads((tmp_path / "result.json").read_text())
    assert summary["disturbances"] == 3
    assert summary["disturbance_draws"] == "stratified"
    assert result.best_cost == min(r["cost"] for r in lines)


def assert_resume_refuses(config, folder, draws: str) -> None:
    """Resuming ``config``'s run in ``folder`` with other draws is refused, naming its own."""
    other = dataclasses.replace(config, disturbance_draws=draws)
    with pytest.raises(ConfigError, match=f"disturbance_draws='{config.disturbance_draws}'"):
        tune(
            other,
            folder,
            evaluators.disturbed_bowl,
            resume=True,
            executor=InlineExecutor(),
            progress=None,
        )


def test_independent_draws_have_no_stratum_and_are_part_of_the_fingerprint(tmp_path):
    config = fast_config(calls=2, seed=4, disturbances=3, disturbance_draws="independent")
    assert disturbance_plan(config) == [(s, True, None) for s in tuning_seeds(4, 3)]
    tune(config, tmp_path, evaluators.disturbed_bowl, executor=InlineExecutor(), progress=None)
    for record in read_lines(tmp_path / LOG_NAME):
        assert all(e["stratum_seen"] is None for e in record["disturbances"])
    assert_resume_refuses(config, tmp_path, "stratified")


def test_draws_with_ends_are_strata_on_the_lattice_and_part_of_the_fingerprint(tmp_path):
    config = fast_config(calls=2, seed=4, disturbances=3, disturbance_draws="ends")
    design = design_seed(4)
    assert disturbance_plan(config) == [
        (s, True, Stratum(k, 3, design, include_ends=True))
        for k, s in enumerate(tuning_seeds(4, 3))
    ]
    tune(config, tmp_path, evaluators.disturbed_bowl, executor=InlineExecutor(), progress=None)
    summary = json.loads((tmp_path / "result.json").read_text())
    assert summary["disturbance_draws"] == "ends"
    assert_resume_refuses(config, tmp_path, "stratified")


def test_corner_draws_are_ends_with_a_worst_corner_and_part_of_the_fingerprint(tmp_path):
    config = fast_config(calls=2, seed=4, disturbances=3, disturbance_draws="corner")
    design = design_seed(4)
    assert disturbance_plan(config) == [
        (s, True, Stratum(k, 3, design, include_ends=True, worst_corner=True))
        for k, s in enumerate(tuning_seeds(4, 3))
    ]
    tune(config, tmp_path, evaluators.disturbed_bowl, executor=InlineExecutor(), progress=None)
    summary = json.loads((tmp_path / "result.json").read_text())
    assert summary["disturbance_draws"] == "corner"
    assert_resume_refuses(config, tmp_path, "ends")


def test_a_lattice_run_drawn_before_the_periodic_directions_is_not_resumed(tmp_path):
    """Version 1 of the lattice repeated the direction range's ends: its runs differ."""
    config = fast_config(
        calls=2, seed=4, disturbances=2, disturbance_draws="corner", scenario="push"
    )
    tune(config, tmp_path, evaluators.disturbed_bowl, executor=InlineExecutor(), progress=None)
    run = json.loads((tmp_path / RUN_NAME).read_text())
    assert run["fingerprint"]["lattice_version"] == LATTICE_VERSION == 2
    del run["fingerprint"]["lattice_version"]
    (tmp_path / RUN_NAME).write_text(json.dumps(run))
    with pytest.raises(ConfigError, match="lattice_version=None"):
        tune(
            config,
            tmp_path,
            evaluators.disturbed_bowl,
            resume=True,
            executor=InlineExecutor(),
            progress=None,
        )


@pytest.mark.parametrize(
    "scenario, disturbances, draws, versioned",
    [
        ("push", 2, "ends", True),
        ("push_friction", 3, "corner", True),
        ("friction", 2, "corner", False),  # no push: no direction to draw
        ("none", 2, "ends", False),
        ("push", 2, "stratified", False),  # band jitter: unchanged by the lattice
        ("push", 2, "independent", False),
        ("push", 1, "corner", False),  # the nominal disturbance
    ],
)
def test_only_runs_that_draw_directions_on_the_lattice_carry_its_version(
    tmp_path, scenario, disturbances, draws, versioned
):
    """Runs whose draws the periodic lattice did not change still resume from older folders."""
    config = fast_config(
        calls=2, seed=4, disturbances=disturbances, disturbance_draws=draws, scenario=scenario
    )
    tune(config, tmp_path, evaluators.disturbed_bowl, executor=InlineExecutor(), progress=None)
    fingerprint = json.loads((tmp_path / RUN_NAME).read_text())["fingerprint"]
    assert ("lattice_version" in fingerprint) is versioned


def test_one_disturbance_is_the_nominal_one(tmp_path):
    config = fast_config(calls=2, seed=9)
    assert disturbance_plan(config) == [(9, False, None)]
    tune(config, tmp_path, evaluators.disturbed_bowl, progress=None, plots=False)
    for record in read_lines(tmp_path / LOG_NAME):
        assert record["seed_seen"] == 9 and record["randomised_seen"] is False
        assert "disturbances" not in record and record["falls"] == int(record["fell"])


def test_kill_in_the_middle_of_a_call_then_resume(tmp_path):
    """SIGKILL while some of a call's K rollouts are done: resume redoes that call whole."""
    config = fast_config(calls=6, workers=2, seed=2, duration=0.3, disturbances=3)
    reference = tune(
        config,
        tmp_path / "ref",
        evaluators.slow_disturbed_bowl,
        executor=InlineExecutor(),
        plots=False,
        progress=None,
    )
    run = tmp_path / "run"
    rollouts = tmp_path / "rollouts"
    rollouts.mkdir()
    proc = start_tuning(
        run,
        "slow_disturbed_bowl",
        {
            "calls": 6,
            "workers": 2,
            "seed": 2,
            "duration": 0.3,
            "disturbances": 3,
            "acq_func": "EI",
            "acq_optimizer": "sampling",
            "initial_points": 4,
        },
        env={evaluators.ROLLOUT_FOLDER_VARIABLE: str(rollouts)},
    )
    log = run / LOG_NAME

    def logged() -> int:
        return len(log.read_text().splitlines()) if log.exists() else 0

    # Wait for a finished call and a rollout of a call that is not finished.
    kill_when(
        proc,
        lambda: logged() >= 1 and len(list(rollouts.iterdir())) > 3 * logged(),
        90.0,
        "a logged call with a rollout of the next",
    )
    before = read_lines(log)
    k = len(before)
    assert 1 <= k < 6
    assert len(list(rollouts.iterdir())) > 3 * k  # finished rollouts that no line holds
    assert all(len(r["disturbances"]) == 3 for r in before)
    resumed = tune(
        config,
        run,
        evaluators.slow_disturbed_bowl,
        resume=True,
        executor=InlineExecutor(),
        plots=False,
        progress=None,
    )
    after = read_lines(log)
    assert after[:k] == before
    assert sorted(r["call"] for r in after) == list(range(1, 7))
    assert history_of(resumed.history) == history_of(reference.history)


# ---------------------------------------------------------------------------
# The robust objective from the command line


def test_tune_command_with_disturbances(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(loop, "default_evaluator", lambda: evaluators.disturbed_bowl)
    argv = ["tune", "--calls", "2", "--disturbances", "2", "--search-space", "linear"]
    argv += ["--cost-transform", "capped", "--out", str(tmp_path), "--no-replay"]
    assert cli_tuning.run_tune_command(_tune_parser().parse_args(argv)) == 0
    assert "(2 disturbances each)" in capsys.readouterr().out
    run = json.loads((tmp_path / "run.json").read_text())
    assert run["fingerprint"]["disturbances"] == 2
    assert run["fingerprint"]["search_space"] == "linear"
    assert run["fingerprint"]["cost_transform"] == "capped"
    assert all(len(r["disturbances"]) == 2 for r in read_lines(tmp_path / LOG_NAME))


@pytest.mark.slow
def test_tune_command_on_the_real_objective_with_two_disturbances(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "rwalk_drake.cli.main", "tune", "--scenario", "push",
         "--disturbances", "2", "--calls", "3", "--duration", "1", "--out", str(tmp_path),
         "--no-replay"],
        capture_output=True, text=True, check=False, timeout=1200,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    lines = read_lines(tmp_path / LOG_NAME)
    assert len(lines) == 3
    seeds = tuning_seeds(0, 2)
    for record in lines:
        assert [e["seed"] for e in record["disturbances"]] == seeds
        assert record["cost"] == pytest.approx(np.mean([e["cost"] for e in record["disturbances"]]))
        assert record["cost"] > 0 and "falls" in record
    # Common random numbers: every call met the same two pushes.
    pushes = [[e["disturbance"] for e in r["disturbances"]] for r in lines]
    assert pushes[0] == pushes[1] == pushes[2]
    assert pushes[0][0] != pushes[0][1]
    summary = json.loads((tmp_path / "result.json").read_text())
    assert summary["calls"] == 3 and summary["disturbances"] == 2
