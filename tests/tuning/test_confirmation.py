"""Confirmation: a tuning's best walking calls re-scored on fresh disturbances, one chosen."""

from __future__ import annotations

import json
from dataclasses import replace

import pytest

from rwalk_drake.common.errors import ConfigError
from rwalk_drake.tuning.config import TuningConfig
from rwalk_drake.tuning.confirmation import (
    CONFIRMATION_NAME,
    RULE,
    choose,
    confirm,
    confirmation_candidates,
)
from rwalk_drake.tuning.executors import InlineExecutor
from rwalk_drake.tuning.recommendation import recommend
from rwalk_drake.tuning.robustness import measure_robustness
from rwalk_drake.tuning.seeds import (
    CONFIRMATION_STREAM,
    EXCLUDED_HELD_OUT_SEEDS,
    EXCLUDED_TUNING_SEEDS,
    _seeds_avoiding,
    confirmation_seeds,
    held_out_seeds,
    stream_seed,
    tuning_seeds,
)
from rwalk_drake.tuning.tuner import tune

CONFIG = TuningConfig(scenario="push_friction", seed=3, duration=1.0)


def _record(call: int, beta: float, gamma: float, cost: float, fell: bool = False) -> dict:
    return {"call": call, "beta": beta, "gamma": gamma, "cost": cost, "fell": fell}


def _records() -> list[dict]:
    """Two good regions: a steady one at beta = 1000 and a lucky low J at beta = 100."""
    return [
        _record(1, 1000.0, 1000.0, 50.0),
        _record(2, 0.0, 0.0, 700.0, fell=True),
        _record(3, 1000.0, 300.0, 40.0),
        _record(4, 1000.0, 200.0, 38.0),
        _record(5, 100.0, 60.0, 30.0),
        _record(6, 110.0, 62.0, 700.0, fell=True),
        _record(7, 500.0, 500.0, 45.0),
    ]


def fragile_at_low_beta(request):
    """Falls on every other fresh disturbance when beta < 500; else walks, J 40 + beta / 1000."""
    beta = request.weights["beta"]
    fell = beta < 500.0 and request.seed % 2 == 0
    cost = 700.0 if fell else 40.0 + beta / 1000.0 + (request.seed % 7) / 100.0
    return {"cost": cost, "fell": fell, "fall_reason": "pushed" if fell else ""}


def never_called(request):
    raise AssertionError("a finished candidate was evaluated again")


def test_held_out_seeds_are_those_of_the_committed_validations():
    """The validations in docs/ were drawn with these seeds; a refactor must keep them."""
    assert held_out_seeds(1000, 2) == [6201862061311674118, 2090348470507819661]


def test_a_seed_in_the_excluded_set_is_skipped():
    first, second = stream_seed(3, CONFIRMATION_STREAM, 0), stream_seed(3, CONFIRMATION_STREAM, 1)
    assert _seeds_avoiding(3, CONFIRMATION_STREAM, 1, set()) == [first]
    assert _seeds_avoiding(3, CONFIRMATION_STREAM, 1, {first}) == [second]


def test_confirmation_seeds_are_fresh_and_stable():
    seeds = confirmation_seeds(3, 8)
    assert seeds == confirmation_seeds(3, 8)
    assert confirmation_seeds(3, 12)[:8] == seeds  # more trials extend fewer
    assert len(set(seeds)) == 8
    assert not set(seeds) & set(tuning_seeds(3, EXCLUDED_TUNING_SEEDS))
    assert not set(seeds) & set(held_out_seeds(3, EXCLUDED_HELD_OUT_SEEDS))
    assert confirmation_seeds(4, 8) != seeds


def test_candidates_are_the_lowest_surrogate_means_and_the_lowest_j_among_the_walking():
    records = _records()
    by_mean = {1: 50.0, 3: 41.0, 4: 39.0, 5: 60.0, 7: 45.0}

    def mean(points):
        lookup = {(r["beta"], r["gamma"]): by_mean[r["call"]] for r in records if not r["fell"]}
        return [lookup[(p[0], p[1])] for p in points]

    chosen = confirmation_candidates(CONFIG, records, 2, mean)
    assert [r["call"] for r, _ in chosen] == [4, 3, 5]  # 5: the lowest J, added
    assert [m for _, m in chosen] == [39.0, 41.0, 60.0]
    assert all(not r["fell"] for r, _ in chosen)
    assert [r["call"] for r, _ in confirmation_candidates(CONFIG, records, 5, mean)] == [
        4, 3, 7, 1, 5
    ]  # fmt: skip


def test_when_every_call_fell_all_calls_are_candidates():
    records = [_record(1, 1000.0, 1000.0, 800.0, True), _record(2, 10.0, 10.0, 700.0, True)]
    chosen = confirmation_candidates(CONFIG, records, 1, lambda p: [700.0, 800.0])
    # Call 1 by the surrogate, call 2 as the lowest J.
    assert [r["call"] for r, _ in chosen] == [1, 2]


def test_one_record_is_its_own_candidate():
    chosen = confirmation_candidates(CONFIG, [_record(1, 1000.0, 1000.0, 50.0)], 3)
    assert [(r["call"], m) for r, m in chosen] == [(1, 50.0)]


def test_the_choice_is_fewest_falls_then_lowest_mean_then_earliest_call():
    scores = [
        {"call": 5, "falls": 1, "cost_mean": 20.0},
        {"call": 4, "falls": 0, "cost_mean": 39.0},
        {"call": 3, "falls": 0, "cost_mean": 35.0},
        {"call": 2, "falls": 0, "cost_mean": 35.0},
    ]
    assert choose(scores) == 3
    with pytest.raises(ConfigError, match="nothing to choose"):
        choose([])


@pytest.mark.parametrize(
    "candidates, trials, match",
    [(0, 8, "candidates must be an integer >= 1"), (2, 0, "trials must be an integer >= 1")],
)
def test_bad_arguments_are_named(tmp_path, candidates, trials, match):
    with pytest.raises(ConfigError, match=match):
        confirm(CONFIG, _records(), tmp_path, candidates=candidates, trials=trials)


def test_confirm_prefers_the_candidate_that_walks_the_fresh_disturbances(tmp_path):
    """The lucky low J at beta = 100 falls on fresh draws; a steady call is chosen."""
    records = _records()

    def confirm_records(evaluator):
        return confirm(
            CONFIG,
            records,
            tmp_path,
            candidates=2,
            trials=6,
            evaluator=evaluator,
            executor=InlineExecutor(),
            progress=None,
        )

    confirmation = confirm_records(fragile_at_low_beta)
    calls = [c["call"] for c in confirmation.candidates]
    assert 5 in calls  # the lowest J seen is always a candidate
    fragile = next(c for c in confirmation.candidates if c["call"] == 5)
    assert fragile["falls"] > 0
    assert confirmation.call != 5
    chosen = next(c for c in confirmation.candidates if c["call"] == confirmation.call)
    assert chosen["falls"] == 0
    assert confirmation.weights == chosen["weights"]
    assert confirmation.weights["beta"] == 1000.0 and confirmation.weights["alpha"] == 1.0
    written = json.loads((tmp_path / CONFIRMATION_NAME).read_text())
    assert written["chosen_call"] == confirmation.call
    assert written["rule"] == RULE
    assert written["seeds"] == confirmation_seeds(CONFIG.seed, 6)
    for c in confirmation.candidates:
        trials = json.loads(
            (tmp_path / "confirmation" / f"call-{c['call']}" / "validation.json").read_text()
        )["records"]
        assert [t["seed"] for t in trials] == written["seeds"]

    assert confirmation.evaluated == len(confirmation.candidates)

    # A rerun reuses every finished candidate: nothing is evaluated again.
    again = confirm_records(never_called)
    assert again.evaluated == 0
    assert (again.call, again.weights, again.candidates) == (
        confirmation.call, confirmation.weights, confirmation.candidates
    )  # fmt: skip


@pytest.mark.parametrize("change", ["trials", "scenario", "duration", "removed"])
def test_a_rerun_redoes_the_candidates_whose_trials_do_not_match(tmp_path, change):
    records = _records()
    kwargs = dict(candidates=1, evaluator=fragile_at_low_beta, executor=InlineExecutor())
    first = confirm(CONFIG, records, tmp_path, trials=4, progress=None, **kwargs)
    config, trials = CONFIG, 4
    if change == "trials":
        trials = 5
    elif change == "scenario":
        config = TuningConfig(scenario="push", seed=3, duration=1.0)
    elif change == "duration":
        config = TuningConfig(scenario="push_friction", seed=3, duration=2.0)
    else:
        (tmp_path / "confirmation" / f"call-{first.call}" / "validation.json").unlink()
    again = confirm(config, records, tmp_path, trials=trials, progress=None, **kwargs)
    assert again.evaluated == len(again.candidates) == len(first.candidates)


@pytest.mark.parametrize(
    "seeds, match",
    [
        ([1, 2], "one seed per trial"),
        ([1, 2, True], "an integer >= 0"),
        ([1, 2, 3.5], "an integer"),
    ],
)
def test_measure_robustness_checks_its_seeds(seeds, match):
    with pytest.raises(ConfigError, match=match):
        measure_robustness(
            {"alpha": 1.0, "beta": 1.0, "gamma": 1.0},
            "push",
            3,
            evaluator=fragile_at_low_beta,
            executor=InlineExecutor(),
            progress=None,
            seeds=seeds,
        )


# -- the confirmation inside ``tune``: ``TuningConfig.confirm_candidates``, ``rwalk tune --confirm``

#: Rollouts simulated by :func:`lucky_on_the_tuning_draws` (in this process: InlineExecutor).
ROLLOUTS: list[int] = []


def lucky_on_the_tuning_draws(request):
    """J grows with beta; below beta = 500 every draw but the tuning's own falls."""
    ROLLOUTS.append(request.seed)
    beta, gamma = request.weights["beta"], request.weights["gamma"]
    fresh = request.seed not in tuning_seeds(TUNE_CONFIG.seed, TUNE_CONFIG.disturbances)
    fell = beta < 500.0 and fresh
    cost = 700.0 if fell else 30.0 + beta / 100.0 + gamma / 1000.0
    return {"cost": cost, "fell": fell, "fall_reason": "pushed" if fell else ""}


TUNE_CONFIG = TuningConfig(
    scenario="push",
    calls=6,
    seed=3,
    duration=1.0,
    disturbances=2,
    acq_func="EI",
    acq_optimizer="sampling",
    initial_points=4,
)


def _writing_replay(paths: list):
    def replay(weights: dict[str, float], path) -> None:
        paths.append((path.name, weights))
        path.write_text(json.dumps(weights))

    return replay


def _tune(config: TuningConfig, folder, **kwargs):
    """``tune`` on :func:`lucky_on_the_tuning_draws`, in this process, without figures."""
    return tune(
        config, folder, lucky_on_the_tuning_draws, executor=InlineExecutor(), plots=False, **kwargs
    )


def test_tune_recommends_the_confirmed_call_not_the_lucky_one(tmp_path):
    config = replace(TUNE_CONFIG, confirm_candidates=TUNE_CONFIG.calls, confirm_trials=3)
    lines: list[str] = []
    replays: list = []
    result = _tune(config, tmp_path, progress=lines.append, replay=_writing_replay(replays))
    assert not any(r["fell"] for r in result.history)  # the tuning never saw a fall
    by_surrogate = result.surrogate_recommended
    assert by_surrogate == recommend(config, result.history)
    assert by_surrogate.weights["beta"] < 500.0  # the lucky region: it falls on fresh draws
    confirmation = result.confirmation
    assert confirmation is not None and confirmation.evaluated == len(confirmation.candidates)
    assert result.recommended.call == confirmation.call != by_surrogate.call
    assert result.recommended.weights["beta"] >= 500.0
    chosen = next(c for c in confirmation.candidates if c["call"] == confirmation.call)
    assert chosen["falls"] == 0
    assert all(c["falls"] == 3 for c in confirmation.candidates if c["weights"]["beta"] < 500.0)

    summary = json.loads((tmp_path / "result.json").read_text())
    assert summary["recommended_call"] == confirmation.call
    assert summary["recommended_weights"] == {"alpha": 1.0, **result.recommended.weights}
    assert summary["recommendation"] == RULE
    assert summary["surrogate_recommended_call"] == by_surrogate.call
    assert summary["confirmation"] == {
        "candidates": [c["call"] for c in confirmation.candidates],
        "trials": 3,
        "chosen_call": confirmation.call,
    }
    assert summary["recommended_cost"] == chosen["cost"]
    assert summary["recommended_surrogate_cost"] == chosen["surrogate_cost"]
    assert summary["recommended_fell"] is False
    assert summary["surrogate_recommended_weights"] == {"alpha": 1.0, **by_surrogate.weights}
    assert json.loads((tmp_path / CONFIRMATION_NAME).read_text())["chosen_call"] == chosen["call"]
    # The recommended replay follows the confirmed call.
    recorded = dict(replays)
    assert recorded["recommended_replay.html"] == {"alpha": 1.0, **result.recommended.weights}
    assert any(line.startswith("recommended (confirmed on 3 fresh") for line in lines)


def test_a_finished_run_is_confirmed_when_resumed_and_a_rerun_simulates_nothing(tmp_path):
    plain = _tune(TUNE_CONFIG, tmp_path, progress=None)
    assert plain.confirmation is None and plain.recommended == plain.surrogate_recommended
    assert json.loads((tmp_path / "result.json").read_text())["confirmation"] is None

    # The confirmation is not part of the run's fingerprint: resuming confirms it.
    config = replace(TUNE_CONFIG, confirm_candidates=2, confirm_trials=2)
    ROLLOUTS.clear()
    confirmed = _tune(config, tmp_path, resume=True, progress=None)
    assert confirmed.history == plain.history  # no call evaluated again
    candidates = len(confirmed.confirmation.candidates)
    assert ROLLOUTS == confirmation_seeds(config.seed, 2) * candidates
    ROLLOUTS.clear()
    again = _tune(config, tmp_path, resume=True, progress=None)
    assert ROLLOUTS == [] and again.confirmation.evaluated == 0
    assert again.recommended == confirmed.recommended

    # Finished again without the confirmation: its confirmation.json is not left behind.
    unconfirmed = _tune(TUNE_CONFIG, tmp_path, resume=True, progress=None)
    assert unconfirmed.recommended == plain.recommended
    assert json.loads((tmp_path / "result.json").read_text())["confirmation"] is None
    assert not (tmp_path / CONFIRMATION_NAME).exists()


#: Whether :func:`failing_on_fresh_draws` fails (one function, so one run's fingerprint).
FAIL = [True]


def failing_on_fresh_draws(request):
    """:func:`lucky_on_the_tuning_draws`, except that it raises on a fresh draw while FAIL."""
    if FAIL[0] and request.seed in confirmation_seeds(TUNE_CONFIG.seed, 64):
        raise ValueError("the simulator broke")
    return lucky_on_the_tuning_draws(request)


def test_a_failed_confirmation_names_the_call_and_keeps_the_tuning(tmp_path):
    from rwalk_drake.tuning.robustness import RobustnessError

    config = replace(TUNE_CONFIG, confirm_candidates=2, confirm_trials=2)
    run = dict(executor=InlineExecutor(), plots=False, progress=None)
    FAIL[0] = True
    try:
        with pytest.raises(RobustnessError, match=r"^confirming call \d+: trial 0 .*the simulator"):
            tune(config, tmp_path, failing_on_fresh_draws, **run)
        # The tuning's result is written without the confirmation.
        summary = json.loads((tmp_path / "result.json").read_text())
        assert summary["calls"] == config.calls and summary["confirmation"] is None
        FAIL[0] = False
        ROLLOUTS.clear()
        resumed = tune(config, tmp_path, failing_on_fresh_draws, resume=True, **run)
    finally:
        FAIL[0] = True
    assert len(ROLLOUTS) == 2 * len(resumed.confirmation.candidates)  # trials only, no call
    assert json.loads((tmp_path / "result.json").read_text())["confirmation"] is not None


def test_a_scenario_that_randomises_nothing_is_not_confirmed(tmp_path):
    config = replace(TUNE_CONFIG, scenario="none", disturbances=1, confirm_candidates=3)
    lines: list[str] = []
    ROLLOUTS.clear()
    result = _tune(config, tmp_path, progress=lines.append)
    assert len(ROLLOUTS) == config.calls  # the tuning's rollouts only
    assert result.confirmation is None and result.recommended == result.surrogate_recommended
    assert not (tmp_path / CONFIRMATION_NAME).exists()
    assert any(line.startswith("no confirmation: scenario 'none'") for line in lines)


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("confirm_candidates", -1, "confirm_candidates must be an integer >= 0"),
        ("confirm_candidates", True, "confirm_candidates must be an integer"),
        ("confirm_trials", 0, "confirm_trials must be an integer >= 1"),
        ("confirm_trials", 2.5, "confirm_trials must be an integer"),
    ],
)
def test_bad_confirmation_settings_are_named(field, value, match):
    with pytest.raises(ConfigError, match=match):
        replace(TUNE_CONFIG, **{field: value}).validate()
