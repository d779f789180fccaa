"""The weights' names and ranges reach every path: the CLI, YAML, evaluation requests, the tuner.

delta (the footsteps' distance from the centre of their reach polygon) is the
newest weight; each path it takes from the user to the walking QP is checked.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math

import numpy as np
import pytest

from rwalk_drake.cli import tuning as cli_tuning
from rwalk_drake.cli.main import main
from rwalk_drake.common.errors import ConfigError, RwalkError
from rwalk_drake.common.weights import WEIGHTS
from rwalk_drake.experiment.evaluation import EvaluationRequest, experiment_yaml
from rwalk_drake.experiment.scenarios import load_experiment, make_walk_config
from rwalk_drake.planning.config import PatternGeneratorConfig
from rwalk_drake.planning.gait import Footstep, GaitSchedule
from rwalk_drake.planning.walking_qp import WalkingQp
from rwalk_drake.tuning import loop
from rwalk_drake.tuning.tuner import LOG_NAME, WeightDimension, dimensions_for

#: Where :func:`delta_bowl` has its minimum.
DELTA_BOWL_MINIMUM = {"beta": 300.0, "gamma": 700.0, "delta": 100.0}


def delta_bowl(request) -> dict:
    """A bowl over (beta, gamma, delta), minimum 0 at DELTA_BOWL_MINIMUM; reports the
    delta it was given."""
    weights = request.weights
    cost = sum(((weights[k] - v) / 1000.0) ** 2 for k, v in DELTA_BOWL_MINIMUM.items())
    return {"cost": cost, "fell": False, "fall_reason": "", "delta_seen": weights["delta"]}


def _assert_delta_in_the_qp(config: PatternGeneratorConfig, delta: float) -> None:
    """The footstep block of the QP's Hessian at t = 1 s from standing, less the same
    block at delta = 0, is ``2 delta D'WD`` per axis (D the successive differences of
    the footsteps, W the used ones)."""
    configs = [config, dataclasses.replace(config, delta=None)]
    blocks = []
    for c in configs:
        half = 0.5 * c.foot_separation
        feet = {
            -1: Footstep(-1, "left", (0.0, half), 0.0, -math.inf, "initial"),
            0: Footstep(0, "right", (0.0, -half), 0.0, -math.inf, "initial"),
        }
        gait = GaitSchedule(
            c.start_time,
            c.initial_double_support_duration,
            c.step_period,
            c.double_support_duration,
            c.first_swing_side,
        )
        data = WalkingQp(c).build(1.0, np.zeros((3, 2)), feet, gait)
        blocks.append(data.H[2 * c.horizon_samples :, 2 * c.horizon_samples :])
    nf = len(data.footstep_used)
    D = np.eye(nf) - np.eye(nf, k=-1)
    per_axis = 2.0 * delta * D.T @ np.diag(np.asarray(data.footstep_used, dtype=float)) @ D
    expected = np.kron(np.eye(2), per_axis)
    assert np.abs(expected).max() > 0.0
    np.testing.assert_allclose(blocks[0] - blocks[1], expected, rtol=1e-12, atol=1e-9)


def test_delta_is_a_weight_searched_like_beta_and_gamma():
    assert "delta" in WEIGHTS.names and "delta" in WEIGHTS.searched
    assert WEIGHTS.bound("delta") == 1000.0
    assert WEIGHTS.check("delta", 5) == 5.0
    assert WEIGHTS.check_searched(["beta", "gamma", "delta"]) == ["beta", "gamma", "delta"]


class _Stop(RwalkError):
    """Raised in place of the simulation, once the command's inputs are seen."""


def test_weight_option_reaches_the_walking_qp(tmp_path, monkeypatch):
    """``rwalk walk --weight delta=5``: the walk's pattern generator, and so its QP
    (the diagram's), carries delta = 5."""
    from rwalk_drake.sim import diagram, rollout

    seen = {}

    def stand_in(walk, *args, **kwargs):
        seen["walk"] = walk
        raise _Stop("stopped")

    monkeypatch.setattr(rollout, "run_rollout", stand_in)
    assert main(["walk", "--weight", "delta=5", "--out", str(tmp_path / "out")]) == 2
    walk = seen["walk"]
    assert walk.pattern_generator.delta == 5.0
    walking = diagram.build_walking_diagram(walk)
    qp_config = walking.pattern_generator.qp.config
    assert qp_config.delta == 5.0
    _assert_delta_in_the_qp(qp_config, 5.0)


def test_an_unset_delta_leaves_the_experiment_yaml_as_it_was():
    """delta unset is absent from the dumped configuration, so the fingerprints of
    tuning runs made before it existed still match; set, it is recorded."""
    assert "delta" not in experiment_yaml(load_experiment())
    assert "delta: 5.0" in experiment_yaml(load_experiment(weights={"delta": 5.0}))


def test_yaml_and_requests_set_delta():
    experiment = load_experiment(overrides=["walk: {pattern_generator: {delta: 7}}"])
    assert experiment.walk.pattern_generator.delta == 7.0
    request = EvaluationRequest({"beta": 1.0, "delta": 3.0}, experiment=experiment).validate()
    assert request.weights["delta"] == 3.0
    walk = make_walk_config("none", 1.0, 1.0, extra_weights={"delta": 3.0})
    assert walk.pattern_generator.delta == 3.0
    _assert_delta_in_the_qp(walk.pattern_generator, 3.0)


@pytest.mark.parametrize(
    ("attempt", "expected"),
    [
        (lambda: PatternGeneratorConfig(delta=1001.0).validate(), "delta must be in [0, 1000]"),
        (
            lambda: load_experiment(overrides=["walk: {pattern_generator: {delta: -2}}"]),
            "delta must be in [0, 1000]",
        ),
        (lambda: WEIGHTS.check("delta", 2000.0), "weight delta must be a number in [0, 1000]"),
        (
            lambda: EvaluationRequest({"delta": -1.0}).validate(),
            "weight delta must be a number in [0, 1000]",
        ),
        (
            lambda: WEIGHTS.check_bounds("delta", 0.0, 1500.0),
            "bounds of 'delta' must lie in [0, 1000]",
        ),
    ],
)
def test_delta_out_of_range_is_one_line_naming_it(attempt, expected):
    with pytest.raises(ConfigError) as error:
        attempt()
    assert str(error.value).startswith(expected), str(error.value)
    assert "\n" not in str(error.value)


def test_weight_option_out_of_range_fails_in_one_line(tmp_path, capsys):
    status = main(["walk", "--weight", "delta=1200", "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and len(err) == 1, err
    assert "weight delta must be a number in [0, 1000]" in err[0]
    assert not (tmp_path / "out").exists()


def test_tune_searches_beta_gamma_and_delta(tmp_path, monkeypatch, capsys):
    """``rwalk tune --dimensions beta,gamma,delta``: three searched weights, each
    evaluation given its delta, the first at the upper bounds."""
    monkeypatch.setattr(loop, "default_evaluator", lambda: delta_bowl)
    settings = tmp_path / "tuning.yaml"
    settings.write_text("acq_func: EI\nacq_optimizer: sampling\ninitial_points: 4\n")
    out = tmp_path / "out"
    argv = ["tune", "--dimensions", "beta,gamma,delta", "--calls", "8", "--workers", "1"]
    argv += ["--no-replay", "--tuning-config", str(settings), "--out", str(out)]
    assert main(argv) == 0
    lines = [json.loads(line) for line in (out / LOG_NAME).read_text().splitlines()]
    assert len(lines) == 8
    first = min(lines, key=lambda r: r["call"])
    assert [first[k] for k in ("beta", "gamma", "delta")] == [1000.0] * 3
    for record in lines:
        assert record["delta_seen"] == record["delta"]
        assert all(0.0 <= record[k] <= 1000.0 for k in ("beta", "gamma", "delta"))
    assert len({record["delta"] for record in lines}) == 8  # delta is searched
    summary = json.loads((out / "result.json").read_text())
    assert set(summary["best_weights"]) == {"alpha", "beta", "gamma", "delta"}
    best = min(lines, key=lambda r: r["cost"])
    assert best["cost"] < first["cost"]
    assert "delta=" in capsys.readouterr().out


def test_tune_config_names_delta_in_its_dimensions():
    dims = dimensions_for(["beta", "gamma", "delta"], high=500.0)
    assert [d.name for d in dims] == ["beta", "gamma", "delta"]
    assert WEIGHTS.check_bounds("delta", dims[2].low, dims[2].high) == (0.0, 500.0)
    parser = argparse.ArgumentParser(prog="rwalk")
    cli_tuning.add_tune_arguments(parser)
    args = parser.parse_args(["--dimensions", "delta", "--out", "x"])
    config = cli_tuning.tuning_config_from_args(args)
    config.validate()
    assert config.names == ["delta"] and config.initial_point == [1000.0]
    assert WeightDimension("delta").high == 1000.0
