"""Robustness of a weight setting on held-out randomised trials (analytic trial evaluator)."""

from __future__ import annotations

import argparse
import json
import math

import numpy as np
import pytest

import tests.support.tuning_evaluators as evaluators
from rwalk_drake.cli import tuning as cli_tuning
from rwalk_drake.common.errors import ConfigError
from rwalk_drake.experiment.evaluation import EvaluationRequest
from rwalk_drake.tuning import robustness
from rwalk_drake.tuning.executors import InlineExecutor
from rwalk_drake.tuning.robustness import RobustnessError, measure_robustness
from rwalk_drake.tuning.seeds import held_out_seeds, tuning_seeds
from rwalk_drake.tuning.statistics import bootstrap_mean_ci95, wilson_ci95


def test_held_out_seeds_are_deterministic_extend_and_miss_the_tuning_ones():
    assert held_out_seeds(3, 5) == held_out_seeds(3, 5)
    assert held_out_seeds(3, 8)[:5] == held_out_seeds(3, 5)
    assert held_out_seeds(4, 5) != held_out_seeds(3, 5)
    assert len(set(held_out_seeds(0, 200))) == 200
    assert tuning_seeds(0, 8) == tuning_seeds(0, 8)
    for seed in (0, 1, 1000):
        assert not set(held_out_seeds(seed, 200)) & set(tuning_seeds(seed, 64))
    assert all(0 <= s < 2**63 for s in held_out_seeds(0, 50) + tuning_seeds(0, 50))


def test_wilson_interval_against_hand_computed_values():
    # 2 of 10: p = 0.2, z^2 = 3.841459: centre (0.2 + 0.192073) / 1.384146 = 0.283260,
    # half 1.959964 / 1.384146 * sqrt(0.016 + 0.009604) = 0.226577 (tables: 0.0567-0.5098).
    low, high = wilson_ci95(2, 10)
    assert low == pytest.approx(0.056682, abs=1e-5)
    assert high == pytest.approx(0.509837, abs=1e-5)
    # 0 of 20: [0, z^2 / (n + z^2)] = [0, 3.841459 / 23.841459].
    assert wilson_ci95(0, 20) == pytest.approx((0.0, 0.161125), abs=1e-6)
    assert wilson_ci95(20, 20) == pytest.approx((0.838875, 1.0), abs=1e-6)
    # Fall rates 0.2 and 0.6: of 5 trials the intervals overlap widely, of 20 barely.
    assert wilson_ci95(1, 5)[1] - wilson_ci95(3, 5)[0] > 0.39
    assert wilson_ci95(4, 20) == pytest.approx((0.080658, 0.416017), abs=1e-5)
    assert wilson_ci95(12, 20) == pytest.approx((0.386582, 0.781193), abs=1e-5)
    with pytest.raises(ValueError):
        wilson_ci95(3, 2)


def test_bootstrap_interval_against_hand_computed_values():
    # Two values {0, 1}: a resample's mean is k/2 with k ~ Binomial(2, 1/2), so
    # P(0) = 1/4, P(1/2) = 1/2, P(1) = 1/4: the 2.5% and 97.5% quantiles are 0 and 1.
    low, high = bootstrap_mean_ci95([0.0, 1.0], np.random.default_rng(0))
    assert (low, high) == (0.0, 1.0)
    # Constant values: the interval is that value.
    assert bootstrap_mean_ci95([3.0] * 7, np.random.default_rng(1)) == (3.0, 3.0)
    assert bootstrap_mean_ci95([2.5], np.random.default_rng(1)) == (2.5, 2.5)
    # Many values: the percentile interval approaches mean -+ 1.96 sd / sqrt(n).
    x = np.random.default_rng(5).normal(10.0, 2.0, size=400)
    low, high = bootstrap_mean_ci95(x, np.random.default_rng(2))
    half = 1.96 * x.std(ddof=1) / math.sqrt(x.size)
    assert low == pytest.approx(x.mean() - half, abs=0.03)
    assert high == pytest.approx(x.mean() + half, abs=0.03)
    # Seeded: the same generator seed, the same interval.
    a = bootstrap_mean_ci95(x[:20], np.random.default_rng(9))
    assert a == bootstrap_mean_ci95(x[:20], np.random.default_rng(9))


def test_summary_of_the_trials(tmp_path):
    weights = {"alpha": 1.0, "beta": 400.0, "gamma": 2.0}
    summary = measure_robustness(
        weights,
        "push",
        12,
        seed=3,
        evaluator=evaluators.noisy_trial,
        executor=InlineExecutor(),
        out_dir=tmp_path,
        progress=None,
    )
    seeds = held_out_seeds(3, 12)
    expected = [
        evaluators.noisy_trial(EvaluationRequest(weights, "push", seed=s, randomised=True))
        for s in seeds
    ]
    costs = np.array([e["cost"] for e in expected])
    falls = sum(e["fell"] for e in expected)
    assert summary["trials"] == 12
    assert summary["falls"] == falls
    assert summary["fall_rate"] == pytest.approx(falls / 12)
    assert summary["fall_rate_ci95"] == pytest.approx(list(wilson_ci95(falls, 12)))
    assert summary["cost_mean"] == pytest.approx(costs.mean())
    low, high = summary["cost_mean_ci95"]
    assert low < costs.mean() < high
    assert summary["cost_std"] == pytest.approx(costs.std(ddof=1))
    assert [r["seed"] for r in summary["records"]] == seeds
    assert [r["seed_seen"] for r in summary["records"]] == seeds
    assert all(r["randomised_seen"] for r in summary["records"])
    written = json.loads((tmp_path / "validation.json").read_text())
    for key in ("trials", "falls", "fall_rate", "fall_rate_ci95", "cost_mean", "cost_std"):
        assert written[key] == summary[key]
    assert written["cost_mean_ci95"] == summary["cost_mean_ci95"]


def test_twenty_trials_by_default():
    summary = measure_robustness(
        {"beta": 1.0},
        "push",
        evaluator=evaluators.noisy_trial,
        executor=InlineExecutor(),
        progress=None,
    )
    assert summary["trials"] == 20


def test_the_comparison_meets_identical_disturbances():
    these = {"alpha": 1.0, "beta": 400.0}
    other = {"alpha": 1.0, "beta": 100.0}
    summary = measure_robustness(
        these,
        "push_friction",
        9,
        seed=2,
        evaluator=evaluators.noisy_trial,
        against=other,
        executor=InlineExecutor(),
        progress=None,
    )
    comparison = summary["comparison"]
    a, b = summary["records"], comparison["records"]
    assert [r["seed_seen"] for r in a] == [r["seed_seen"] for r in b] == held_out_seeds(2, 9)
    assert comparison["weights"] == other
    differences = [x["cost"] - y["cost"] for x, y in zip(a, b, strict=True)]
    # noisy_trial's cost is beta / 1000 plus a function of the seed: paired, the
    # seed's part cancels and every difference is exactly 0.3.
    assert differences == pytest.approx([0.3] * 9)
    paired = comparison["paired"]
    assert paired["cost_difference_mean"] == pytest.approx(0.3)
    assert paired["cost_difference_ci95"] == pytest.approx([0.3, 0.3])
    assert paired["falls_only_these"] == paired["falls_only_other"] == 0
    assert paired["falls_both"] == summary["falls"] == comparison["falls"]
    # Unpaired, the intervals of the two means are far wider than the difference.
    assert summary["cost_mean_ci95"][1] - summary["cost_mean_ci95"][0] > 0.3


def test_one_trial_has_zero_spread():
    with pytest.warns(UserWarning, match="no disturbance to randomise"):
        summary = measure_robustness(
            {"beta": 1.0},
            "none",
            1,
            evaluator=evaluators.noisy_trial,
            executor=InlineExecutor(),
            progress=None,
        )
    assert summary["cost_std"] == 0.0
    assert summary["cost_mean_ci95"] == [summary["cost_mean"]] * 2


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"trials": 0}, r"trials must be an integer >= 1; got 0"),
        ({"seed": -2}, r"seed must be an integer >= 0"),
        ({"workers": 0}, r"workers must be an integer >= 1"),
        ({"scenario": "ice"}, r"unknown scenario 'ice'; valid scenarios: \['none'"),
        ({"weights": {"beta": -1.0}}, r"weight beta must be a number in \[0, 1000\]"),
        ({"weights": {"beta": 2000.0}}, r"weight beta must be a number in \[0, 1000\]"),
        ({"weights": {"knee": 1.0}}, r"Weight 'knee' not known. Valid names are"),
        ({"against": {"gamma": 1e4}}, r"weight gamma must be a number in \[0, 1000\]"),
    ],
)
def test_bad_input(kwargs, match):
    arguments = {"weights": {"beta": 1.0}, "scenario": "push", "trials": 2, **kwargs}
    with pytest.raises(ConfigError, match=match):
        measure_robustness(evaluator=evaluators.noisy_trial, progress=None, **arguments)


def test_a_failing_trial_is_named():
    with pytest.raises(RobustnessError, match=r"trial \d+ \(seed \d+\) failed: RuntimeError"):
        measure_robustness({"beta": 0.0}, "push", 2, evaluator=evaluators.failing, progress=None)


def _validate_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="rwalk")
    commands = parser.add_subparsers(dest="command")
    cli_tuning.add_validate_arguments(commands.add_parser("validate"))
    return parser


def test_validate_command(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(robustness, "default_evaluator", lambda: evaluators.noisy_trial)
    argv = ["validate", "--beta", "400", "--gamma", "2", "--scenario", "push", "--trials", "4"]
    args = _validate_parser().parse_args([*argv, "--seed", "1", "--out", str(tmp_path)])
    assert cli_tuning.run_validate_command(args) == 0
    written = json.loads((tmp_path / "validation.json").read_text())
    assert written["trials"] == 4
    assert written["weights"] == {"alpha": 1.0, "beta": 400.0, "gamma": 2.0}
    assert "comparison" not in written
    out = capsys.readouterr().out
    assert "falls (rate" in out and "95% [" in out
    with pytest.raises(ConfigError, match="give the weights"):
        cli_tuning.run_validate_command(_validate_parser().parse_args(["validate"]))

    compare = tmp_path / "compare"
    args = _validate_parser().parse_args(
        [*argv, "--compare", "beta=1000,gamma=1000", "--out", str(compare)]
    )
    assert cli_tuning.run_validate_command(args) == 0
    written = json.loads((compare / "validation.json").read_text())
    assert written["comparison"]["weights"] == {"alpha": 1.0, "beta": 1000.0, "gamma": 1000.0}
    assert written["comparison"]["paired"]["cost_difference_mean"] == pytest.approx(-0.6)
    assert "paired difference of J" in capsys.readouterr().out
