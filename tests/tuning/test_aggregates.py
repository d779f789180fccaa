"""A call's score: the mean of its K rollouts' J, or their CVaR; recomputed from the journal."""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
from pathlib import Path
from typing import ClassVar

import numpy as np
import pytest

import tests.support.tuning_evaluators as evaluators
from rwalk_drake.cli import tuning as cli_tuning
from rwalk_drake.common.errors import ConfigError
from rwalk_drake.tuning import loop
from rwalk_drake.tuning.aggregates import (
    aggregate_costs,
    cvar,
    record_score,
    rollout_costs,
    tail_count,
)
from rwalk_drake.tuning.confirmation import CONFIRMATION_NAME
from rwalk_drake.tuning.executors import InlineExecutor
from rwalk_drake.tuning.optimizer import WeightOptimizer
from rwalk_drake.tuning.tuner import LOG_NAME, RUN_NAME, TuningConfig, TuningWarning, tune


def fast_config(**changes) -> TuningConfig:
    """Cheap acquisition settings: these tests are about bookkeeping, not search."""
    config = TuningConfig(acq_func="EI", acq_optimizer="sampling", initial_points=3, seed=4)
    return dataclasses.replace(config, **changes)


def read_lines(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines()]


def run(config: TuningConfig, folder: Path, **kwargs):
    return tune(
        config,
        folder,
        evaluators.disturbed_bowl,
        executor=InlineExecutor(),
        progress=None,
        plots=False,
        **kwargs,
    )


# ---------------------------------------------------------------------------
# The CVaR against hand-computed values


def test_the_cvar_of_a_quarter_of_four_rollouts_is_the_worst_one():
    assert tail_count(4, 0.25) == 1
    assert cvar([3.0, 9.0, 1.0, 5.0], 0.25) == 9.0


def test_the_cvar_of_a_quarter_of_six_rollouts_is_the_mean_of_the_worst_two():
    # f K = 1.5 is not an integer: the tail is rounded up to 2 whole rollouts.
    assert tail_count(6, 0.25) == 2
    assert cvar([3.0, 9.0, 1.0, 5.0, 7.0, 2.0], 0.25) == (9.0 + 7.0) / 2


def test_a_fraction_of_one_is_the_mean_bit_for_bit():
    costs = [0.1, 0.7, 0.2, 1e-3, 3.3, 0.30000000000000004, 12.0, 5.5, 0.9]
    assert tail_count(len(costs), 1.0) == len(costs)
    assert cvar(costs, 1.0) == float(np.mean(costs))
    assert aggregate_costs(costs, "mean", 0.25) == float(np.mean(costs))


@pytest.mark.parametrize(
    ("k", "fraction", "m"),
    [
        (5, 0.5, 3),  # 2.5 -> 3
        (8, 0.25, 2),
        (30, 0.1, 3),  # 0.1 * 30 = 3.0000000000000004 in floating point: still 3
        (3, 0.01, 1),  # never fewer than one rollout
        (1, 0.25, 1),
        (7, 0.999, 7),
    ],
)
def test_the_tail_is_ceil_of_f_k_whole_rollouts(k, fraction, m):
    assert tail_count(k, fraction) == m


def test_the_cvar_of_five_rollouts_at_one_half_averages_the_worst_three():
    assert cvar([1.0, 2.0, 3.0, 4.0, 5.0], 0.5) == pytest.approx((5.0 + 4.0 + 3.0) / 3)
    assert cvar([4.0, 4.0, 1.0], 0.5) == 4.0  # a tie: either 4 is the worst two


@pytest.mark.parametrize("fraction", [0.0, -0.25, 1.5, math.nan])
def test_a_fraction_outside_zero_one_is_refused(fraction):
    with pytest.raises(ValueError, match=r"fraction must lie in \(0, 1\]"):
        cvar([1.0, 2.0], fraction)


def test_an_unknown_aggregate_is_refused():
    with pytest.raises(ValueError, match=r"aggregate 'median' not known. Valid names are"):
        aggregate_costs([1.0], "median", 0.25)


# ---------------------------------------------------------------------------
# The configuration


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"aggregate": "median"}, r"^aggregate 'median' not known. Valid names are: \['mean', "),
        ({"cvar_fraction": 0.0}, r"^cvar_fraction must be in \(0, 1\]; got 0.0.$"),
        ({"cvar_fraction": 1.5}, r"^cvar_fraction must be in \(0, 1\]; got 1.5.$"),
        ({"cvar_fraction": -0.1, "aggregate": "cvar"}, r"^cvar_fraction must be in \(0, 1\]"),
        ({"cvar_fraction": math.inf}, r"^cvar_fraction must be in \(0, 1\]"),
    ],
)
def test_bad_aggregate_settings_are_named(changes, match):
    with pytest.raises(ConfigError, match=match):
        dataclasses.replace(TuningConfig(), **changes).validate()


def test_the_default_is_the_mean_of_a_quarter():
    config = TuningConfig()
    assert (config.aggregate, config.cvar_fraction) == ("mean", 0.25)
    dataclasses.replace(config, aggregate="cvar", cvar_fraction=1.0).validate()


# ---------------------------------------------------------------------------
# The journal: either aggregate recomputed from a record


def test_a_mean_runs_journal_recomputes_both_aggregates(tmp_path):
    config = fast_config(calls=4, disturbances=4)
    run(config, tmp_path)
    lines = read_lines(tmp_path / LOG_NAME)
    assert len(lines) == 4
    for record in lines:
        entries = [e["cost"] for e in record["disturbances"]]
        assert len(set(entries)) == 4  # the disturbances differ: the tail is a choice
        assert rollout_costs(record) == entries
        assert record_score(record, "mean") == record["cost"]  # bit for bit
        assert record_score(record, "cvar", 0.25) == max(entries)  # K = 4: the worst one
        assert record_score(record, "cvar", 0.5) == pytest.approx(np.mean(sorted(entries)[2:]))
        assert "cost_mean" not in record  # a mean run's lines are as they were
    fingerprint = json.loads((tmp_path / RUN_NAME).read_text())["fingerprint"]
    assert "aggregate" not in fingerprint and "cvar_fraction" not in fingerprint
    summary = json.loads((tmp_path / "result.json").read_text())
    assert (summary["aggregate"], summary["cvar_fraction"]) == ("mean", None)


class RecordingOptimizer(WeightOptimizer):
    """The run's optimiser, keeping every cost it is told (in units of J)."""

    told: ClassVar[list[float]] = []
    instances: ClassVar[list[WeightOptimizer]] = []

    def __init__(self, config, n_initial_points=None) -> None:
        super().__init__(config, n_initial_points)
        RecordingOptimizer.instances.append(self)

    def tell(self, weights, costs) -> None:
        RecordingOptimizer.told.extend(float(c) for c in costs)
        super().tell(weights, costs)


@pytest.fixture
def recording(monkeypatch):
    RecordingOptimizer.told = []
    RecordingOptimizer.instances = []
    monkeypatch.setattr(loop, "WeightOptimizer", RecordingOptimizer)
    return RecordingOptimizer


def test_a_cvar_run_tells_the_optimiser_the_cvar(tmp_path, recording):
    config = fast_config(calls=5, workers=2, disturbances=6, aggregate="cvar")
    result = run(config, tmp_path)
    lines = read_lines(tmp_path / LOG_NAME)
    assert [r["call"] for r in lines] == [1, 2, 3, 4, 5]
    for record in lines:
        entries = [e["cost"] for e in record["disturbances"]]
        worst_two = sorted(entries)[-2:]  # K = 6, f = 0.25: ceil(1.5) = 2 rollouts
        assert record["cost"] == pytest.approx(np.mean(worst_two), rel=1e-15)
        assert record["cost"] == record_score(record, "cvar", 0.25)
        assert record["cost_mean"] == record_score(record, "mean")
        assert record["cost"] > record["cost_mean"]
    # What the optimiser was told, call by call, is the recomputed CVaR ...
    assert recording.told == [record_score(r, "cvar", 0.25) for r in lines]
    # ... and what its surrogate models is log(1 + CVaR) (the default transform).
    surrogate = recording.instances[0]._optimizer
    assert surrogate.yi == pytest.approx([math.log1p(r["cost"]) for r in lines], rel=1e-15)
    assert result.best_cost == min(r["cost"] for r in lines)
    fingerprint = json.loads((tmp_path / RUN_NAME).read_text())["fingerprint"]
    assert (fingerprint["aggregate"], fingerprint["cvar_fraction"]) == ("cvar", 0.25)
    summary = json.loads((tmp_path / "result.json").read_text())
    assert (summary["aggregate"], summary["cvar_fraction"]) == ("cvar", 0.25)
    assert summary["recommended_cost"] == next(
        r["cost"] for r in lines if r["call"] == summary["recommended_call"]
    )


def test_a_resumed_cvar_run_tells_the_logged_cvar_again(tmp_path, recording):
    config = fast_config(calls=3, workers=1, disturbances=4, aggregate="cvar", cvar_fraction=0.5)
    run(config, tmp_path)
    first = read_lines(tmp_path / LOG_NAME)
    recording.told = []
    run(dataclasses.replace(config, calls=4), tmp_path, resume=True)
    lines = read_lines(tmp_path / LOG_NAME)
    assert lines[:3] == first and len(lines) == 4
    assert recording.told == [record_score(r, "cvar", 0.5) for r in lines]


def test_cvar_of_one_disturbance_is_its_rollout_and_warns(tmp_path):
    config = fast_config(calls=2, aggregate="cvar")
    with pytest.warns(TuningWarning, match="one disturbance"):
        run(config, tmp_path)
    for record in read_lines(tmp_path / LOG_NAME):
        assert "disturbances" not in record
        assert record["cost"] == record["cost_mean"] == record_score(record, "mean")
        assert record["cost"] == record_score(record, "cvar", 0.25)


# ---------------------------------------------------------------------------
# Resuming with another aggregate is refused, naming the field


@pytest.mark.parametrize(
    ("first", "then", "match"),
    [
        ({}, {"aggregate": "cvar"}, r"aggregate='mean' \(this run: 'cvar'\)"),
        ({"aggregate": "cvar"}, {}, r"aggregate='cvar' \(this run: 'mean'\)"),
        (
            {"aggregate": "cvar"},
            {"aggregate": "cvar", "cvar_fraction": 0.5},
            r"cvar_fraction=0.25 \(this run: 0.5\)",
        ),
    ],
    ids=["mean-then-cvar", "cvar-then-mean", "another-fraction"],
)
def test_a_resume_with_another_aggregate_is_refused(tmp_path, first, then, match):
    config = fast_config(calls=2, disturbances=2, **first)
    run(config, tmp_path)
    other = dataclasses.replace(fast_config(calls=3, disturbances=2), **then)
    with pytest.raises(ConfigError, match=match):
        run(other, tmp_path, resume=True)
    assert len(read_lines(tmp_path / LOG_NAME)) == 2


def test_a_mean_run_ignores_the_fraction_on_resume(tmp_path):
    run(fast_config(calls=2, disturbances=2), tmp_path)
    run(fast_config(calls=3, disturbances=2, cvar_fraction=0.5), tmp_path, resume=True)
    assert len(read_lines(tmp_path / LOG_NAME)) == 3


# ---------------------------------------------------------------------------
# The confirmation of a CVaR run keeps its rule and reports the trials' CVaR


def test_a_cvar_runs_confirmation_adds_the_trials_cvar(tmp_path):
    config = fast_config(
        scenario="push",
        calls=3,
        disturbances=2,
        aggregate="cvar",
        confirm_candidates=1,
        confirm_trials=4,
    )
    run(config, tmp_path)
    confirmation = json.loads((tmp_path / CONFIRMATION_NAME).read_text())
    for score in confirmation["candidates"]:
        trials = json.loads(
            (tmp_path / "confirmation" / f"call-{score['call']}" / "validation.json").read_text()
        )
        costs = [r["cost"] for r in trials["records"]]
        assert score["cost_cvar"] == max(costs)  # 4 trials, a quarter: the worst one
        assert score["cost_mean"] == pytest.approx(np.mean(costs))
    chosen = min(confirmation["candidates"], key=lambda s: (s["falls"], s["cost_mean"]))
    assert confirmation["chosen_call"] == chosen["call"]


# ---------------------------------------------------------------------------
# The command line


def _tune_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="rwalk")
    cli_tuning.add_tune_arguments(parser.add_subparsers(dest="command").add_parser("tune"))
    return parser


def test_tune_command_with_cvar(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(loop, "default_evaluator", lambda: evaluators.disturbed_bowl)
    argv = ["tune", "--calls", "2", "--disturbances", "8", "--aggregate", "cvar"]
    argv += ["--cvar-fraction", "0.3", "--out", str(tmp_path), "--no-replay"]
    assert cli_tuning.run_tune_command(_tune_parser().parse_args(argv)) == 0
    out = capsys.readouterr().out
    assert "(8 disturbances each, J the mean of the worst 3 (CVaR 0.3))" in out
    assert "CVaR J=" in out
    run_json = json.loads((tmp_path / RUN_NAME).read_text())
    assert run_json["fingerprint"]["aggregate"] == "cvar"
    assert run_json["config"]["cvar_fraction"] == 0.3
    for record in read_lines(tmp_path / LOG_NAME):
        entries = [e["cost"] for e in record["disturbances"]]
        assert record["cost"] == pytest.approx(np.mean(sorted(entries)[-3:]), rel=1e-15)


def test_tune_command_defaults_to_the_mean(tmp_path):
    args = _tune_parser().parse_args(["tune", "--out", str(tmp_path), "--no-replay"])
    config = cli_tuning.tuning_config_from_args(args)
    assert (config.aggregate, config.cvar_fraction) == ("mean", 0.25)
