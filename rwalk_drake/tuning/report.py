"""What a tuning run leaves behind: ``result.json`` and its figures.

``result.json`` holds ``best_<weight>`` for each searched weight,
``best_cost``, ``best_call``, ``best_fell``, ``best_weights`` (the lowest J
observed), ``recommended_weights``, ``recommended_call``,
``recommended_cost``, ``recommended_surrogate_cost``, ``recommended_fell`` and
``recommendation``
(the weights to use: :mod:`~rwalk_drake.tuning.recommendation`, or the
confirmed choice of :mod:`~rwalk_drake.tuning.confirmation` when the run was
confirmed), ``surrogate_recommended_call`` and
``surrogate_recommended_weights`` (the surrogate rule's choice, confirmed or
not), ``confirmation`` (None, or the candidates' calls, the trials and the
chosen call; the scores are in ``confirmation.json``), ``calls``,
``calls_to_settle``, ``falls`` and the run's settings (among them
``aggregate`` and ``cvar_fraction``, None for the mean: every J here, ``best_cost``
and ``recommended_cost`` too, is a call's score by that aggregate,
:mod:`~rwalk_drake.tuning.aggregates`); ``convergence.png`` is
the paper's Fig. 3 and ``surrogate.png`` the surrogate's mean over the weights.
With a replay writer, ``best_replay.html`` records the rollout of the lowest J
seen and ``recommended_replay.html`` that of the recommendation (a copy of the
first when both are the same call and the writer wrote it).
"""

import dataclasses as dc
import shutil
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from rwalk_drake.common.json_safe import write_json
from rwalk_drake.tuning.config import TuningConfig
from rwalk_drake.tuning.confirmation import CONFIRMATION_NAME, Confirmation
from rwalk_drake.tuning.confirmation import RULE as CONFIRMATION_RULE
from rwalk_drake.tuning.journal import RESULT_NAME
from rwalk_drake.tuning.optimizer import surrogate_mean
from rwalk_drake.tuning.recommendation import RULE, Recommendation, recommend
from rwalk_drake.tuning.service import WeightSetting

CONVERGENCE_NAME = "convergence.png"
SURROGATE_NAME = "surrogate.png"
REPLAY_NAME = "best_replay.html"
RECOMMENDED_REPLAY_NAME = "recommended_replay.html"

#: The relative improvement of the best cost below which the tuning counts as settled.
SETTLE_TOLERANCE = 0.01

Replay = Callable[[dict[str, float], Path], None]


@dc.dataclass
class TuningResult:
    """What :func:`tune` found.

    Args:
        best_weights: the searched weights of the lowest cost observed (name -> value).
        best_cost: the lowest cost J.
        best_call: the 1-based call that found it.
        calls: evaluations in the history.
        calls_to_settle: the first call after which the best cost improves by
            less than 1% to the end.
        history: the evaluation records in call order (as in evaluations.jsonl).
        out_dir: the output folder.
        recommended: the weights to use: the confirmed choice if the run was
            confirmed, else the call of lowest surrogate mean
            (:func:`~rwalk_drake.tuning.recommendation.recommend`).
        surrogate_recommended: the call of lowest surrogate mean, confirmed or not.
        confirmation: the confirmation's candidates and choice (None: not confirmed).
    """

    best_weights: dict[str, float]
    best_cost: float
    best_call: int
    calls: int
    calls_to_settle: int
    history: list[dict]
    out_dir: Path
    recommended: Recommendation
    surrogate_recommended: Recommendation | None = None
    confirmation: Confirmation | None = None


def _confirmed(
    config: TuningConfig, records: Sequence[dict], confirmation: Confirmation
) -> Recommendation:
    """The confirmed call as a Recommendation (its tuning J, surrogate mean and fall)."""
    record = next(r for r in records if int(r["call"]) == confirmation.call)
    score = next(c for c in confirmation.candidates if c["call"] == confirmation.call)
    return Recommendation(
        call=confirmation.call,
        weights=WeightSetting.of_record(config, record).searched,
        cost=float(record["cost"]),
        surrogate_cost=float(score["surrogate_cost"]),
        fell=bool(record["fell"]),
    )


def calls_to_settle(costs: Sequence[float], tolerance: float = SETTLE_TOLERANCE) -> int:
    """The first (1-based) call after which the best cost improves by less than ``tolerance``.

    That is the smallest i with ``best_i - best_N <= tolerance * |best_i|``,
    best_i being the running minimum after call i.
    """
    if len(costs) == 0:
        raise ValueError("calls_to_settle needs at least one cost")
    best = np.minimum.accumulate(np.asarray(costs, dtype=float))
    final = best[-1]
    for i, value in enumerate(best):
        if value - final <= tolerance * abs(value):
            return i + 1
    return len(costs)  # not reached: the last call always qualifies


def finish(
    config: TuningConfig,
    out: Path,
    records: list[dict],
    replay: Replay | None,
    plots: bool,
    confirmation: Confirmation | None = None,
) -> TuningResult:
    """Writes ``result.json`` (and the figures and replays) of a finished run; returns it.

    Args:
        config: the run's settings.
        out: the run's folder DIR.
        records: every evaluation record, in call order.
        replay: the replay writer, or None for no HTML.
        plots: write convergence.png and surrogate.png.
        confirmation: the run's confirmation, whose choice becomes the
            recommendation (None: the surrogate rule's).
    """
    costs = [float(r["cost"]) for r in records]
    best = records[int(np.argmin(costs))]
    # One GP fitted afresh on the whole journal: the recommendation and the
    # figure see the same surrogate, resumed run or not.
    mean = surrogate_mean(config, records) if plots or len(records) > 1 else None
    by_surrogate = recommend(config, records, mean)
    recommended = (
        by_surrogate if confirmation is None else _confirmed(config, records, confirmation)
    )
    result = TuningResult(
        best_weights=WeightSetting.of_record(config, best).searched,
        best_cost=float(best["cost"]),
        best_call=int(best["call"]),
        calls=len(records),
        calls_to_settle=calls_to_settle(costs),
        history=records,
        out_dir=out,
        recommended=recommended,
        surrogate_recommended=by_surrogate,
        confirmation=confirmation,
    )
    write_json(out / RESULT_NAME, _summary(config, result))
    if confirmation is None:
        # A confirmation of an earlier finish of this folder is not this result's.
        (out / CONFIRMATION_NAME).unlink(missing_ok=True)
    if plots:
        _plot(config, result, mean)
    if replay is not None:
        _replay(config, result, replay)
    return result


def _setting(config: TuningConfig, searched: dict[str, float]) -> WeightSetting:
    return WeightSetting.of_record(config, searched)


def _summary(config: TuningConfig, result: TuningResult) -> dict:
    """The content of ``result.json`` (see the module's docstring)."""
    records = result.history
    best = next(r for r in records if int(r["call"]) == result.best_call)
    recommended = result.recommended
    by_surrogate = result.surrogate_recommended or recommended
    confirmation = result.confirmation
    summary: dict = {f"best_{name}": value for name, value in result.best_weights.items()}
    summary.update(
        {
            "best_cost": result.best_cost,
            "best_call": result.best_call,
            "best_fell": bool(best["fell"]),
            "best_weights": _setting(config, result.best_weights).weights(),
            "recommended_weights": _setting(config, recommended.weights).weights(),
            "recommended_call": recommended.call,
            "recommended_cost": recommended.cost,
            "recommended_surrogate_cost": recommended.surrogate_cost,
            "recommended_fell": recommended.fell,
            "recommendation": RULE if confirmation is None else CONFIRMATION_RULE,
            "surrogate_recommended_call": by_surrogate.call,
            "surrogate_recommended_weights": _setting(config, by_surrogate.weights).weights(),
            "confirmation": None
            if confirmation is None
            else {
                "candidates": [int(c["call"]) for c in confirmation.candidates],
                "trials": int(confirmation.candidates[0]["trials"]),
                "chosen_call": confirmation.call,
            },
            "calls": len(records),
            "calls_to_settle": result.calls_to_settle,
            "falls": sum(1 for r in records if r["fell"]),
            "scenario": config.scenario,
            "seed": int(config.seed),
            "duration": None if config.duration is None else float(config.duration),
            "workers": int(config.workers),
            "disturbances": int(config.disturbances),
            # How the K disturbances were drawn (None: the one nominal disturbance).
            "disturbance_draws": config.disturbance_draws if config.disturbances > 1 else None,
            # What a call's J is: the mean of its K rollouts, or their CVaR at this fraction.
            "aggregate": config.aggregate,
            "cvar_fraction": float(config.cvar_fraction) if config.aggregate == "cvar" else None,
            "search_space": config.search_space,
            "cost_transform": config.cost_transform,
            "evaluation_wall_time_s": float(np.nansum([r["wall_time_s"] for r in records])),
        }
    )
    return summary


def _plot(
    config: TuningConfig, result: TuningResult, mean: Callable[[np.ndarray], np.ndarray] | None
) -> None:
    """convergence.png (the paper's Fig. 3) and surrogate.png (the surrogate's mean)."""
    from rwalk_drake.plotting import tuning as plots_tuning

    records = result.history
    costs = [float(r["cost"]) for r in records]
    fell = [bool(r["fell"]) for r in records]
    title = plots_tuning.tuning_title(
        config.scenario, int(config.seed), config.duration, int(config.disturbances)
    )
    if config.aggregate == "cvar":  # J is the CVaR of the K rollouts, not their mean
        title += f", J = CVaR {config.cvar_fraction:g}"
    plots_tuning.plot_convergence(
        costs,
        fell,
        result.out_dir / CONVERGENCE_NAME,
        title=title,
        initial_points=int(config.initial_points),
    )
    plots_tuning.plot_surrogate(
        mean,
        names=config.names,
        bounds=[(d.low, d.high) for d in config.dimensions],
        points=np.array([WeightSetting.of_record(config, r).point for r in records]),
        costs=np.array(costs),
        best=np.array(_setting(config, result.best_weights).point),
        path=result.out_dir / SURROGATE_NAME,
        fell=fell,
        title=title,
        log_axes=config.search_space == "log",
        recommended=np.array(_setting(config, result.recommended.weights).point),
    )


def _replay(config: TuningConfig, result: TuningResult, replay: Replay) -> None:
    """best_replay.html, and recommended_replay.html (a copy when it is the same call)."""
    out = result.out_dir
    # A file left by an earlier finish of this folder must not pass for this one's.
    for name in (REPLAY_NAME, RECOMMENDED_REPLAY_NAME):
        (out / name).unlink(missing_ok=True)
    replay(_setting(config, result.best_weights).weights(), out / REPLAY_NAME)
    if result.recommended.call == result.best_call and (out / REPLAY_NAME).is_file():
        shutil.copyfile(out / REPLAY_NAME, out / RECOMMENDED_REPLAY_NAME)
    else:
        replay(
            _setting(config, result.recommended.weights).weights(), out / RECOMMENDED_REPLAY_NAME
        )
