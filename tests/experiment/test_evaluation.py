"""One evaluation: its request is checked once, where it arrives; the rollout checks its own."""

from __future__ import annotations

import collections
import dataclasses

import pytest

from rwalk_drake.common.errors import ConfigError
from rwalk_drake.experiment import evaluation
from rwalk_drake.experiment.evaluation import RECORDED_METRICS, EvaluationRequest, evaluate
from rwalk_drake.experiment.scenarios import make_walk_config
from rwalk_drake.sim.diagram import WalkConfig
from rwalk_drake.sim.rollout import run_rollout


class _Rollout:
    """What ``evaluate`` reads of a rollout."""

    def __init__(self) -> None:
        self.metrics = {name: 0.0 for name in RECORDED_METRICS}


def test_an_evaluation_checks_its_request_once_and_leaves_the_rollout_to_run_rollout(
    monkeypatch,
):
    checked: collections.Counter = collections.Counter()
    for cls, name in ((EvaluationRequest, "request"), (WalkConfig, "walk")):
        original = cls.validate

        def counting(self, _original=original, _name=name):
            checked[_name] += 1
            return _original(self)

        monkeypatch.setattr(cls, "validate", counting)
    simulated: list[WalkConfig] = []
    monkeypatch.setattr(
        evaluation, "run_rollout", lambda config, **kwargs: simulated.append(config) or _Rollout()
    )
    request = EvaluationRequest(
        {"alpha": 2.0, "beta": 3.0, "gamma": 4.0, "beta_x": 5.0},
        "push",
        duration=1.5,
        seed=7,
        randomised=True,
    )
    evaluate(request)
    # The walk is checked where the rollout starts (run_rollout, replaced here), not before.
    assert checked == {"request": 1}
    (config,) = simulated
    pg = config.pattern_generator
    assert (pg.alpha, pg.beta, pg.gamma, pg.beta_x) == (2.0, 3.0, 4.0, 5.0)
    assert (config.scenario, config.seed, config.duration) == ("push", 7, 1.5)
    # The same rollout as make_walk_config's, whose arguments enter there.
    direct = make_walk_config(
        "push",
        3.0,
        4.0,
        seed=7,
        duration=1.5,
        randomised=True,
        extra_weights={"alpha": 2.0, "beta_x": 5.0},
    )
    assert direct == config
    assert checked == {"request": 1}


def test_run_rollout_is_where_a_walk_configuration_is_checked():
    config = make_walk_config("none", 1.0, 1.0)
    with pytest.raises(ConfigError, match="log_period must be a finite number > 0"):
        run_rollout(dataclasses.replace(config, log_period=-1.0))


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"seed": -1}, r"seed must be an integer >= 0; got -1"),
        ({"seed": 1.0}, r"seed must be an integer >= 0; got 1.0"),
        ({"duration": 0.0}, r"duration must be a finite number > 0 s; got 0.0"),
        ({"scenario": "wind"}, r"unknown scenario 'wind'"),
        ({"weights": {"knee": 1.0}}, r"Weight 'knee' not known"),
    ],
)
def test_a_bad_request_is_named(changes, match):
    request = dataclasses.replace(EvaluationRequest({"beta": 1.0}), **changes)
    with pytest.raises(ConfigError, match=match):
        request.validate()
