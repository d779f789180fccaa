"""Validation of a weight setting on randomised trials (analytic trial objective)."""

from __future__ import annotations

import argparse
import json

import numpy as np
import pytest
import tuning_objectives as objectives

from rwalk_drake.cli import tuning as cli_tuning
from rwalk_drake.common.errors import ConfigError
from rwalk_drake.tuning import robustness as validation
from rwalk_drake.tuning.executors import InlineExecutor
from rwalk_drake.tuning.robustness import ValidationError, trial_seeds, validate


def test_trial_seeds_are_deterministic_and_extend():
    assert trial_seeds(3, 5) == trial_seeds(3, 5)
    assert trial_seeds(3, 8)[:5] == trial_seeds(3, 5)
    assert trial_seeds(4, 5) != trial_seeds(3, 5)
    assert len(set(trial_seeds(0, 50))) == 50


def test_summary_of_the_trials(tmp_path):
    weights = {"alpha": 1.0, "beta": 400.0, "gamma": 2.0}
    summary = validate(
        weights,
        "push",
        12,
        seed=3,
        objective=objectives.noisy_trial,
        executor=InlineExecutor(),
        out_dir=tmp_path,
        progress=None,
    )
    seeds = trial_seeds(3, 12)
    expected = [objectives.noisy_trial(weights, "push", None, s, None) for s in seeds]
    costs = np.array([e["cost"] for e in expected])
    falls = sum(e["fell"] for e in expected)
    assert summary["trials"] == 12
    assert summary["falls"] == falls
    assert summary["fall_rate"] == pytest.approx(falls / 12)
    assert summary["cost_mean"] == pytest.approx(costs.mean())
    assert summary["cost_std"] == pytest.approx(costs.std(ddof=1))
    assert [r["seed"] for r in summary["records"]] == seeds
    assert [r["seed_seen"] for r in summary["records"]] == seeds
    written = json.loads((tmp_path / "validation.json").read_text())
    for key in ("trials", "falls", "fall_rate", "cost_mean", "cost_std"):
        assert written[key] == summary[key]


def test_one_trial_has_zero_spread():
    summary = validate(
        {"beta": 1.0},
        "none",
        1,
        objective=objectives.noisy_trial,
        executor=InlineExecutor(),
        progress=None,
    )
    assert summary["cost_std"] == 0.0


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"trials": 0}, r"trials must be an integer >= 1; got 0"),
        ({"seed": -2}, r"seed must be an integer >= 0"),
        ({"workers": 0}, r"workers must be an integer >= 1"),
        ({"scenario": "ice"}, r"Scenario 'ice' not known"),
        ({"weights": {"beta": -1.0}}, r"weight beta must be a number in \[0, 1000\]"),
        ({"weights": {"beta": 2000.0}}, r"weight beta must be a number in \[0, 1000\]"),
        ({"weights": {"knee": 1.0}}, r"unknown weight .knee."),
    ],
)
def test_bad_input(kwargs, match):
    arguments = {"weights": {"beta": 1.0}, "scenario": "none", "trials": 2, **kwargs}
    with pytest.raises(ConfigError, match=match):
        validate(objective=objectives.noisy_trial, progress=None, **arguments)


def test_a_failing_trial_is_named():
    with pytest.raises(ValidationError, match=r"trial \d+ \(seed \d+\) failed: RuntimeError"):
        validate({"beta": 0.0}, "none", 2, objective=objectives.failing, progress=None)


def _validate_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="rwalk")
    commands = parser.add_subparsers(dest="command")
    cli_tuning.add_validate_arguments(commands.add_parser("validate"))
    return parser


def test_validate_command(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(validation, "default_validation_objective", lambda: objectives.noisy_trial)
    args = _validate_parser().parse_args(
        [
            "validate",
            "--beta",
            "400",
            "--gamma",
            "2",
            "--scenario",
            "push",
            "--trials",
            "4",
            "--seed",
            "1",
            "--out",
            str(tmp_path),
        ]
    )
    assert cli_tuning.run_validate_command(args) == 0
    written = json.loads((tmp_path / "validation.json").read_text())
    assert written["trials"] == 4
    assert written["weights"] == {"alpha": 1.0, "beta": 400.0, "gamma": 2.0}
    assert "falls" in capsys.readouterr().out
    with pytest.raises(ConfigError, match="give the weights"):
        cli_tuning.run_validate_command(_validate_parser().parse_args(["validate"]))
