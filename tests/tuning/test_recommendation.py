"""The recommended weights: the evaluated point of lowest surrogate mean, not a lucky J."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import tests.support.tuning_evaluators as evaluators
from rwalk_drake.tuning.config import TuningConfig
from rwalk_drake.tuning.executors import InlineExecutor
from rwalk_drake.tuning.optimizer import surrogate_mean
from rwalk_drake.tuning.recommendation import RULE, recommend
from rwalk_drake.tuning.report import RECOMMENDED_REPLAY_NAME, REPLAY_NAME, finish
from rwalk_drake.tuning.tuner import tune


def _record(call: int, beta: float, gamma: float, cost: float, fell: bool = False) -> dict:
    return {"call": call, "beta": beta, "gamma": gamma, "cost": cost, "fell": fell}


def _bowl(beta: float, gamma: float) -> float:
    """A smooth J over log10(1 + w), lowest (20) at w = (100, 100)."""
    u = np.log10(1.0 + np.array([beta, gamma]))
    return 20.0 + 15.0 * float(np.sum((u - 2.0) ** 2))


def _noisy_history() -> list[dict]:
    """A bowl sampled on a lattice, plus a lucky call beside a fall, as in case (d)."""
    records = []
    for beta in (0.0, 10.0, 100.0, 1000.0):
        for gamma in (0.0, 10.0, 100.0, 1000.0):
            records.append(_record(len(records) + 1, beta, gamma, _bowl(beta, gamma)))
    # Near (530, 62): one call survived with the lowest J of the run, its
    # neighbours one unit away fell.
    records.append(_record(len(records) + 1, 530.8, 61.8, 15.0))
    records.append(_record(len(records) + 1, 531.6, 62.3, 800.0, fell=True))
    records.append(_record(len(records) + 1, 529.9, 61.2, 800.0, fell=True))
    return records


def test_a_lucky_call_beside_falls_is_not_recommended():
    config = TuningConfig(scenario="push_friction")
    records = _noisy_history()
    lucky = records[16]
    assert min(r["cost"] for r in records) == lucky["cost"]  # the best observed
    chosen = recommend(config, records)
    assert chosen.call != lucky["call"]
    assert chosen.weights == {"beta": 100.0, "gamma": 100.0}  # the bowl's bottom
    assert chosen.cost == _bowl(100.0, 100.0)
    # The surrogate, fitted with a noise term, averages the lucky call with its falls.
    lucky_mean = surrogate_mean(config, records)(np.array([[lucky["beta"], lucky["gamma"]]]))
    assert lucky_mean[0] > 2.0 * lucky["cost"]
    assert lucky_mean[0] > chosen.surrogate_cost
    assert chosen == recommend(config, records)  # the same journal, the same answer


def test_on_a_smooth_history_the_recommendation_is_the_best_observed():
    config = TuningConfig(scenario="none")
    records = _noisy_history()[:16]
    chosen = recommend(config, records)
    best = min(records, key=lambda r: r["cost"])
    assert chosen.call == best["call"]
    assert chosen.surrogate_cost == pytest.approx(best["cost"], rel=0.05)


def test_only_calls_without_a_fall_are_recommended_unless_all_fell():
    config = TuningConfig(scenario="push")
    records = [
        _record(1, 1000.0, 1000.0, 60.0),
        _record(2, 10.0, 10.0, 700.0, fell=True),
        _record(3, 12.0, 10.0, 702.0, fell=True),
        _record(4, 100.0, 400.0, 45.0),
    ]
    assert recommend(config, records).call == 4
    all_fell = [dict(r, fell=True, cost=700.0 + r["call"]) for r in records]
    chosen = recommend(config, all_fell)
    points = np.array([[r["beta"], r["gamma"]] for r in all_fell])
    means = surrogate_mean(config, all_fell)(points)
    assert chosen.call == all_fell[int(np.argmin(means))]["call"] and chosen.fell
    assert not recommend(config, records).fell
    one = recommend(config, records[:1])
    assert (one.call, one.cost, one.surrogate_cost, one.fell) == (1, 60.0, 60.0, False)
    fell_once = recommend(config, all_fell[:1])
    assert (fell_once.call, fell_once.fell) == (1, True)
    with pytest.raises(ValueError, match="at least one evaluation record"):
        recommend(config, [])


def test_tune_writes_and_prints_the_recommendation(tmp_path):
    config = TuningConfig(
        acq_func="EI", acq_optimizer="sampling", initial_points=4, calls=8, seed=3
    )
    lines: list[str] = []
    result = tune(
        config, tmp_path, evaluators.bowl, executor=InlineExecutor(), progress=lines.append
    )
    summary = json.loads((tmp_path / "result.json").read_text())
    expected = recommend(config, result.history)
    assert result.recommended == expected
    assert summary["recommended_call"] == expected.call
    assert summary["recommended_weights"] == {"alpha": 1.0, **expected.weights}
    assert summary["recommended_cost"] == expected.cost
    assert math.isclose(summary["recommended_surrogate_cost"], expected.surrogate_cost)
    assert summary["recommendation"] == RULE
    assert summary["recommended_fell"] is expected.fell
    assert any(line.startswith("recommended (lowest surrogate mean") for line in lines)


def _writing_replay(calls: list):
    def replay(weights: dict[str, float], path) -> None:
        calls.append(path.name)
        path.write_text(json.dumps(weights))

    return replay


@pytest.mark.parametrize("history", ["lucky", "smooth"])
def test_the_recommendation_has_its_own_replay(tmp_path, history):
    """best_replay.html records the lowest J seen, recommended_replay.html the recommendation."""
    config = TuningConfig(scenario="push_friction")
    if history == "lucky":
        records = _noisy_history()
    else:
        records = [r for r in _noisy_history() if r["beta"] < 500.0]
    for record in records:
        record["wall_time_s"] = 1.0
    calls: list[str] = []
    result = finish(config, tmp_path, records, _writing_replay(calls), plots=False)
    best = json.loads((tmp_path / REPLAY_NAME).read_text())
    recommended = json.loads((tmp_path / RECOMMENDED_REPLAY_NAME).read_text())
    assert best == {"alpha": 1.0, **result.best_weights}
    assert recommended == {"alpha": 1.0, **result.recommended.weights}
    if history == "lucky":
        assert result.recommended.call != result.best_call
        assert recommended != best
        assert calls == [REPLAY_NAME, RECOMMENDED_REPLAY_NAME]
    else:
        # The same call: its rollout is copied, not simulated twice.
        assert result.recommended.call == result.best_call
        assert calls == [REPLAY_NAME]
