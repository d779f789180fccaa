"""Reproduces the paper's four cases: tune (beta, gamma) per scenario, confirm, validate.

For each scenario (none, push, friction, push_friction) this runs the Bayesian
optimisation (``rwalk_drake.tuning.tuner.tune``: 30 calls from (1000, 1000), 5 s
walks, seed 0, each call scored on K = ``--disturbances`` disturbances drawn from
the scenario's ranges; K = 1 is the paper's nominal disturbance), then measures
the initial weights (1000, 1000) and the tuned ones on the same held-out
randomised disturbances of the scenario
(``rwalk_drake.tuning.robustness.measure_robustness``: seeds of the held-out
stream of 1000, disjoint from the tuning's).

The tuned weights are confirmed (``--confirm``, default 3): the 3 walking calls
of lowest surrogate mean and the walking call of lowest J are re-scored on
``--confirm-trials`` (8) fresh randomised disturbances, from a seed stream of
their own (never a tuning draw; independent of the held-out stream of the
validation's seed), and the one with the fewest falls, then the lowest mean J,
is validated as ``<scenario>-tuned`` (``rwalk_drake.tuning.confirmation``, run
as ``rwalk tune --resume --confirm`` does; the tuning's result.json then
recommends the confirmed call). The surrogate rule's choice (the walking call
of lowest surrogate mean) and the lowest J seen are validated beside it where
they are other calls (``<scenario>-recommended``, ``<scenario>-best-observed``).
``--confirm 0`` validates the recommendation as the tuned weights. A validation
already done for the same weights, scenario, seed, duration and trials in
another folder of OUT/validation is reused.

With K >= 2 the K disturbances are by default a Latin hypercube over the
scenario's ranges whose K values of each quantity are evenly spaced from one
end of its range to the other, with draw 0 at the joint worst corner (lowest
friction, strongest pushes: ``--draws corner``; docs/tuning.md; the tuner's
own default, ``stratified``, stops up to one band short of the ends).
``--split-case`` (default push_friction) also tunes that case's four split
weights (beta_x, beta_y, gamma_x, gamma_y: the paper's future work) and
validates them on the same held-out disturbances as its 2-D tuning.

What it writes, in OUT (``--out``, default docs/reproduction: the repository's
run, behind docs/results.md):

    OUT/tuning/<scenario>/        one tuning: evaluations.jsonl (the journal), run.json,
                                  result.json, convergence.png, surrogate.png; where
                                  confirmed, confirmation.json and confirmation/call-N/
    OUT/tuning/<case>-4d/         the four-weight tuning of --split-case
    OUT/validation/<scenario>-<label>/   validation.json of each setting validated
                                  (label: initial, tuned, recommended, best-observed;
                                  <case>-tuned4d, ... for the four weights)

and beside each step a wall_time.json, the wall time of the run that did its
evaluations. Every step resumes what is there: a rerun on a finished folder
simulates nothing, as long as the experiment configuration is the one the
folder was made with (a tuning refuses another, naming the two SHA-256).
At the end it writes the page (``--page``; default
docs/results.md for OUT = docs/reproduction, else OUT/results.md): the tables
beside the paper's numbers, links to the figures in OUT, and the wall times.
The page's text from the line ``HAND_WRITTEN`` on is written by hand and kept.
``--report-only`` writes the page alone, from the data in OUT, and fails
naming the first step that is missing or ran with other settings.

    python examples/reproduce_paper.py                  # the repository's run, resumed
    python examples/reproduce_paper.py --report-only    # docs/results.md from docs/reproduction
    python examples/reproduce_paper.py --calls 3 --trials 1 --disturbances 1 --duration 1 \
        --out /tmp/r  # tiny
"""

import argparse
import dataclasses
import json
import os
import pathlib
import time

from rwalk_drake.experiment.scenarios import PAPER_SCENARIOS, SCENARIOS, packaged_scenarios
from rwalk_drake.tuning.robustness import DEFAULT_TRIALS, measure_robustness, paired_difference
from rwalk_drake.tuning.tuner import (
    CONFIRMATION_NAME,
    CONVERGENCE_NAME,
    DISTURBANCE_DRAWS,
    LOG_NAME,
    RESULT_NAME,
    SPLIT_DIMENSIONS,
    SURROGATE_NAME,
    TuningConfig,
    dimensions_for,
    tune,
)

#: The paper's reported optima and calls to settle (shared/paper/formulation.md).
PAPER = {
    "none": {"beta": 0.0, "gamma": 0.0, "settle": "about 25"},
    "push": {"beta": 400.11, "gamma": 1.71, "settle": "about 15"},
    "friction": {"beta": 27.09, "gamma": 51.64, "settle": "about 15"},
    "push_friction": {"beta": 778.5, "gamma": 188.0, "settle": "about 15"},
}
CASE = {"none": "(a)", "push": "(b)", "friction": "(c)", "push_friction": "(d)"}
VALIDATION_SEED = 1000
PAIR = ("beta", "gamma")

#: The repository, and its reproduction and page.
REPOSITORY = pathlib.Path(__file__).resolve().parents[1]
REPOSITORY_OUT = REPOSITORY / "docs" / "reproduction"
REPOSITORY_PAGE = REPOSITORY / "docs" / "results.md"

#: The line from which the page is written by hand (kept when the page is rewritten).
HAND_WRITTEN = (
    "<!-- Written by hand from here on: examples/reproduce_paper.py keeps this part "
    "when it rewrites the tables above. -->"
)


class Unfinished(Exception):
    """A step of the reproduction has not run in OUT, or ran with other settings."""


CONVERGENCE_CAPTION = [
    "J of each call on a log scale, with the best so far; red crosses are rollouts that",
    "fell (their J includes the fall penalty, about 680 for a 5 s walk), blue dots walked.",
    "The dashed line ends the random initial points; after it the Gaussian process",
    "chooses.",
]
SURROGATE_CAPTION = [
    "The surrogate's mean J over (beta, gamma) at the end of the run, log colour",
    "scale; white dots walked, red crosses fell, the star is the lowest J seen and",
    "the diamond the recommended weights: the confirmed call, validated as the tuned",
    "weights, where the case was confirmed (else the call of lowest surrogate mean).",
]


#: How results.md names each design of the K draws (DISTURBANCE_DRAWS).
_DRAWS_PHRASE = {
    "stratified": " as a Latin hypercube (each range split into K bands, one draw per band)",
    "ends": " as a Latin hypercube with each quantity's K values evenly spaced over its "
    "range, both ends included (push directions: evenly around the circle)",
    "corner": " as a Latin hypercube with each quantity's K values evenly spaced over its "
    "range, both ends included (push directions: evenly around the circle), and draw 0 "
    "at the joint worst corner (lowest friction with the strongest pushes)",
    "independent": " independently",
}


def _record_time(folder: pathlib.Path, start: float, did_work: bool) -> None:
    """Keep the wall time of the run that did the work (a resumed run that
    evaluated nothing new leaves the earlier figure)."""
    if did_work:
        (folder / "wall_time.json").write_text(
            json.dumps({"wall_time_s": time.perf_counter() - start}) + "\n"
        )


def _recorded_time(folder: pathlib.Path) -> float:
    path = folder / "wall_time.json"
    return json.loads(path.read_text())["wall_time_s"] if path.is_file() else float("nan")


def _describe(scenario: str) -> str:
    case = packaged_scenarios()[scenario]
    parts = []
    if case.push:
        p = case.pushes
        parts.append(
            f"pushes at {', '.join(f'{t:g}' for t in p.times)} s +-{p.time_jitter:g} s, "
            f"{p.magnitude_range[0]:g}-{p.magnitude_range[1]:g} N for {p.duration:g} s, "
            "directions uniform"
        )
    if case.friction_drop:
        parts.append(f"friction {case.friction_range[0]:g}-{case.friction_range[1]:g}")
    return "; ".join(parts) or "nothing to randomise"


def _has_disturbance(scenario: str) -> bool:
    """Whether the scenario pushes or lowers the friction (else every rollout is the same)."""
    return packaged_scenarios()[scenario].disturbs()


def _confirmed(args, scenario: str) -> bool:
    """Whether the scenario's tunings are confirmed (nothing to confirm without a disturbance)."""
    return bool(args.confirm) and _has_disturbance(scenario)


def _trials(args, scenario: str) -> int:
    """Validation trials: a scenario with nothing to randomise gives one rollout in every trial."""
    return args.trials if _has_disturbance(scenario) else 1


# -- the run: tunings, confirmations and validations, each resuming what is in OUT


def _tune(args, scenario: str, folder: pathlib.Path, dimensions=None) -> None:
    """Tunes ``scenario`` into ``folder``, and confirms it (resuming what is there).

    Keeps the wall time of the run that did the evaluations, of the tuning and
    of the confirmation apart.
    """
    config = TuningConfig(
        scenario=scenario,
        calls=args.calls,
        seed=args.seed,
        workers=args.workers,
        duration=args.duration,
        # K identical rollouts would only cost time where nothing is randomised.
        disturbances=args.disturbances if _has_disturbance(scenario) else 1,
        disturbance_draws=args.draws,
    )
    if dimensions is not None:
        config.dimensions = dimensions
    log = folder / LOG_NAME
    before = len(log.read_text().splitlines()) if log.is_file() else 0
    t0 = time.perf_counter()
    tune(config, folder, resume=log.is_file())
    _record_time(folder, t0, did_work=len(log.read_text().splitlines()) > before)
    if not _confirmed(args, scenario):
        return
    print(
        f"== {CASE[scenario]} {scenario}: confirming {args.confirm} candidates on "
        f"{args.confirm_trials} fresh disturbances",
        flush=True,
    )
    t0 = time.perf_counter()
    # The finished run resumed with the confirmation: no call is simulated
    # again, and its result.json then recommends the confirmed call.
    confirming = dataclasses.replace(
        config, confirm_candidates=args.confirm, confirm_trials=args.confirm_trials
    )
    confirmed = tune(confirming, folder, resume=True)
    if confirmed.confirmation is None:  # _has_disturbance and tune disagree
        raise RuntimeError(f"scenario '{scenario}' was not confirmed")
    _record_time(folder / "confirmation", t0, did_work=confirmed.confirmation.evaluated > 0)


#: Every validation in OUT/validation when the run started, by scenario, seed,
#: duration, trials and weights: a label whose weights changed (another
#: confirmed choice) reuses the trials done under another label.
_KNOWN_VALIDATIONS: dict[str, tuple[dict, dict[str, str]]] = {}

#: The files of a validation folder that a reuse copies.
_VALIDATION_FILES = ("validation.json", "wall_time.json")


def _validation_key(scenario, seed, duration, trials, weights: dict) -> str:
    return json.dumps([scenario, seed, duration, trials, sorted(weights.items())])


def _remember_validations(folder: pathlib.Path) -> None:
    """Reads every validation under ``folder`` into :data:`_KNOWN_VALIDATIONS`."""
    for path in sorted(folder.glob("*/validation.json")):
        try:
            summary = json.loads(path.read_text())
        except ValueError:
            continue  # cut short by a kill: not reusable
        if "fall_rate_ci95" not in summary:
            continue
        files = {
            name: (path.parent / name).read_text()
            for name in _VALIDATION_FILES
            if (path.parent / name).is_file()
        }
        key = _validation_key(
            summary.get("scenario"),
            summary.get("seed"),
            summary.get("duration"),
            summary.get("trials"),
            summary.get("weights", {}),
        )
        _KNOWN_VALIDATIONS.setdefault(key, (summary, files))


def _validated(weights, scenario, args, out: pathlib.Path) -> dict | None:
    """The finished validation in ``out`` if it is of these weights, trials and duration."""
    path = out / "validation.json"
    if not path.is_file():
        return None
    try:
        summary = json.loads(path.read_text())
    except ValueError:
        return None  # cut short by a kill
    same = (
        "fall_rate_ci95" in summary
        and summary.get("trials") == _trials(args, scenario)
        and summary.get("duration") == args.duration
        and all(summary.get("weights", {}).get(k) == v for k, v in weights.items())
    )
    return summary if same else None


def _validate(weights, scenario, args, out: pathlib.Path) -> dict:
    """Validates ``weights`` into ``out``, or reads the validation already there.

    The wall time is recorded only by a run that did trials, so a resumed run
    keeps the figure of the one that did them.
    """
    summary = _validated(weights, scenario, args, out)
    if summary is not None:
        return summary
    trials = _trials(args, scenario)
    key = _validation_key(
        scenario, VALIDATION_SEED, args.duration, trials, {"alpha": 1.0, **weights}
    )
    known = _KNOWN_VALIDATIONS.get(key)
    if known is not None:
        # The same weights validated under another label: the same trials, reused.
        summary, files = known
        out.mkdir(parents=True, exist_ok=True)
        for name, text in files.items():
            partial = out / (name + ".part")
            partial.write_text(text)
            os.replace(partial, out / name)
        return summary
    start = time.perf_counter()
    summary = measure_robustness(
        {"alpha": 1.0, **weights},
        scenario,
        trials,
        seed=VALIDATION_SEED,
        workers=args.workers,
        duration=args.duration,
        out_dir=out,
    )
    _record_time(out, start, did_work=True)
    return summary


def _run(args, scenarios: list[str]) -> None:
    """Every step of the reproduction into ``args.out``, resuming what is there."""
    _remember_validations(args.out / "validation")
    for scenario in scenarios:
        folder = args.out / "tuning" / scenario
        print(f"== {CASE[scenario]} {scenario}: tuning, {args.calls} calls", flush=True)
        _tune(args, scenario, folder)
        for label, weights in _settings(args, scenario, _tuning(args, scenario, folder, PAIR)):
            print(f"== {CASE[scenario]} {scenario}: validating the {label} weights", flush=True)
            _validate(weights, scenario, args, args.out / "validation" / f"{scenario}-{label}")
    if args.split_case:
        scenario = args.split_case
        folder = args.out / "tuning" / f"{scenario}-4d"
        print(f"== {CASE[scenario]} {scenario}: tuning the four split weights", flush=True)
        _tune(args, scenario, folder, dimensions_for(SPLIT_DIMENSIONS))
        tuning = _tuning(args, scenario, folder, SPLIT_DIMENSIONS)
        for label, weights in _settings(args, scenario, tuning)[1:]:
            print(f"== {CASE[scenario]} {scenario}: validating the four {label} weights")
            _validate(weights, scenario, args, args.out / "validation" / f"{scenario}-{label}4d")


# -- the report: what the files in OUT hold


def _read_json(path: pathlib.Path, what: str):
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        raise Unfinished(f"{path} is missing: {what} has not run") from None
    except ValueError as error:
        raise Unfinished(f"{path} is not JSON ({error}): {what} was cut short") from None


def _tuning(args, scenario: str, folder: pathlib.Path, names) -> dict:
    """What the finished tuning in ``folder`` found, read from its files.

    Returns the history (the journal's records), ``result`` (result.json), the
    tuned call (the confirmed one, or without a confirmation the surrogate
    rule's), the weights of a call (``weights(call)``) and the confirmation's
    candidates (None without one). Raises :class:`Unfinished` if the tuning has
    not run to its last call, was not confirmed as ``args`` asks, or ran with
    other settings.
    """
    what = f"the tuning of {scenario} in {folder}"
    result = _read_json(folder / RESULT_NAME, what)
    disturbances = args.disturbances if _has_disturbance(scenario) else 1
    expected = {
        "calls": args.calls,
        "seed": args.seed,
        "duration": args.duration,
        "disturbances": disturbances,
        # One disturbance is the nominal one: there is nothing to draw.
        "disturbance_draws": args.draws if disturbances > 1 else None,
    }
    for key, value in expected.items():
        if result.get(key) != value:
            raise Unfinished(f"{what} has {key} = {result.get(key)!r}, not {value!r}")
    lines = (folder / LOG_NAME).read_text().splitlines() if (folder / LOG_NAME).is_file() else []
    # In call order (the journal is in the order the calls finished).
    history = sorted((json.loads(line) for line in lines if line.strip()), key=lambda r: r["call"])
    if len(history) != args.calls:
        raise Unfinished(f"{what} has {len(history)} of its {args.calls} calls")
    scores = None
    if _confirmed(args, scenario):
        confirmation = result.get("confirmation") or {}
        if confirmation.get("trials") != args.confirm_trials:
            raise Unfinished(f"{what} is not confirmed on {args.confirm_trials} trials")
        scores = _read_json(folder / CONFIRMATION_NAME, f"the confirmation of {what}")
        scores = scores["candidates"]
        tuned = result["recommended_call"]
    else:
        tuned = result["surrogate_recommended_call"]
    calls = {r["call"]: r for r in history}
    return {
        "history": history,
        "result": result,
        "tuned": tuned,
        "weights": lambda call: {k: calls[call][k] for k in names},
        "cost": lambda call: float(calls[call]["cost"]),
        "confirmation": scores,
    }


def _settings(args, scenario: str, tuning: dict) -> list[tuple[str, dict]]:
    """The settings to validate, by label: the initial, tuned, recommended and best-observed.

    The recommendation (the surrogate rule's call) and the lowest J seen are
    validated where they are other calls than the tuned one.
    """
    recommended = tuning["result"]["surrogate_recommended_call"]
    best = tuning["result"]["best_call"]
    names = list(tuning["weights"](tuning["tuned"]))
    settings = [
        ("initial", dict.fromkeys(names, 1000.0)),
        ("tuned", tuning["weights"](tuning["tuned"])),
    ]
    if recommended != tuning["tuned"]:
        settings.append(("recommended", tuning["weights"](recommended)))
    if best not in (tuning["tuned"], recommended):
        settings.append(("best-observed", tuning["weights"](best)))
    return settings


def _call_of(tuning: dict, label: str) -> int:
    result = tuning["result"]
    return {
        "tuned": tuning["tuned"],
        "recommended": result["surrogate_recommended_call"],
        "best-observed": result["best_call"],
    }[label]


def _validation(args, scenario: str, weights: dict, out: pathlib.Path) -> dict:
    summary = _validated(weights, scenario, args, out)
    if summary is None:
        raise Unfinished(
            f"{out / 'validation.json'} is missing or not of the weights {weights}: "
            "the validation has not run"
        )
    return summary


def _case(args, scenario: str, timings: dict) -> tuple[dict, list]:
    """One case's row of the tables, its validations, and its steps' wall times."""
    folder = args.out / "tuning" / scenario
    tuning = _tuning(args, scenario, folder, PAIR)
    result, first = tuning["result"], tuning["history"][0]
    tuned = tuning["tuned"]
    row = {
        "scenario": scenario,
        "best_cost": result["best_cost"],
        "best_call": result["best_call"],
        "tuned": tuning["weights"](tuned),
        "tuned_cost": tuning["cost"](tuned),
        "tuned_call": tuned,
        "confirmation": tuning["confirmation"],
        "settle": result["calls_to_settle"],
        "initial_cost": first["cost"],
        "initial_fell": first["fell"],
        "falls": sum(1 for r in tuning["history"] if r["fell"]),
    }
    timings[f"tune_{scenario}"] = _recorded_time(folder)
    if tuning["confirmation"] is not None:
        timings[f"confirm_{scenario}"] = _recorded_time(folder / "confirmation")
    validation_rows, seconds = [], {}
    for label, weights in _settings(args, scenario, tuning):
        out = args.out / "validation" / f"{scenario}-{label}"
        validation_rows.append(
            (scenario, label, weights, _validation(args, scenario, weights, out))
        )
        seconds[label] = _recorded_time(out)
    timings[f"validate_{scenario}"] = seconds["initial"] + seconds["tuned"]
    if len(seconds) > 2:  # the recommendation's and the lowest J's, where other calls
        timings[f"validate_{scenario}_others"] = (
            sum(seconds.values()) - timings[f"validate_{scenario}"]
        )
    return row, validation_rows


def _split_case(args, timings: dict) -> dict:
    """The split case's four-weight tuning and validations, as results.md shows them."""
    scenario = args.split_case
    folder = args.out / "tuning" / f"{scenario}-4d"
    tuning = _tuning(args, scenario, folder, SPLIT_DIMENSIONS)
    timings[f"tune_{scenario}-4d"] = _recorded_time(folder)
    if tuning["confirmation"] is not None:
        timings[f"confirm_{scenario}-4d"] = _recorded_time(folder / "confirmation")
    timings[f"validate_{scenario}-4d"] = 0.0
    validated = {}
    for label, weights in _settings(args, scenario, tuning)[1:]:
        out = args.out / "validation" / f"{scenario}-{label}4d"
        validated[label] = (weights, _validation(args, scenario, weights, out))
        timings[f"validate_{scenario}-4d"] += _recorded_time(out)
    validation = args.out / "validation"
    two_d = _read_json(validation / f"{scenario}-tuned" / "validation.json", "a validation")
    initial = _read_json(validation / f"{scenario}-initial" / "validation.json", "a validation")
    weights, summary = validated["tuned"]
    others = [
        {
            "label": label,
            "weights": w,
            "cost": tuning["cost"](_call_of(tuning, label)),
            "call": _call_of(tuning, label),
            "summary": s,
        }
        for label, (w, s) in validated.items()
        if label != "tuned"
    ]
    return {
        "scenario": scenario,
        "weights": weights,
        "tuned_cost": tuning["cost"](tuning["tuned"]),
        "tuned_call": tuning["tuned"],
        "settle": tuning["result"]["calls_to_settle"],
        "falls": sum(1 for r in tuning["history"] if r["fell"]),
        "summary": summary,
        "two_d": two_d,
        "initial": initial,
        "paired": paired_difference(summary["records"], two_d["records"], VALIDATION_SEED),
        "others": others,
        "confirmation": tuning["confirmation"],
    }


def _report(args, scenarios: list[str]) -> None:
    """Writes the page from the data in ``args.out``; raises :class:`Unfinished`."""
    rows, validation_rows, timings = [], [], {}
    for scenario in scenarios:
        row, validations = _case(args, scenario, timings)
        rows.append(row)
        validation_rows += validations
    split = _split_case(args, timings) if args.split_case else None
    _write_results(args, rows, validation_rows, timings, split)


# -- the page


def _split_lines(args, rows, split: dict) -> list[str]:
    """The section of results.md on the four-weight tuning of the split case."""
    scenario = split["scenario"]
    two_d = next(r for r in rows if r["scenario"] == scenario)
    w = split["weights"]
    paired = split["paired"]
    lines = [
        "",
        "## Four weights: the paper's future work",
        "",
        f"Case {CASE[scenario]} {scenario} tuned again over (beta_x, beta_y, gamma_x, gamma_y), "
        "each in [0, 1000] (the ZMP and RCoF weights split into sagittal x and lateral y), "
        f"with the same {args.calls} calls, disturbances and seed as its 2-D tuning, and "
        "validated on the same held-out disturbances.",
        "",
        "| weights | tuned values | J there (call) | calls to settle | falls among "
        "the calls | falls / trials | fall rate (95%) | mean J (95%) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    settings = (
        ("(1000, 1000)", "beta = gamma = 1000", None, None, None, split["initial"]),
        (
            "2-D tuned",
            f"beta {two_d['tuned']['beta']:.1f}, gamma {two_d['tuned']['gamma']:.1f}",
            f"{two_d['tuned_cost']:.2f} ({two_d['tuned_call']})",
            two_d["settle"],
            two_d["falls"],
            split["two_d"],
        ),
        (
            "4-D tuned",
            f"beta_x {w['beta_x']:.1f}, beta_y {w['beta_y']:.1f}, gamma_x {w['gamma_x']:.1f}, "
            f"gamma_y {w['gamma_y']:.1f}",
            f"{split['tuned_cost']:.2f} ({split['tuned_call']})",
            split["settle"],
            split["falls"],
            split["summary"],
        ),
    )
    for b in split["others"]:
        w = b["weights"]
        settings += (
            (
                f"4-D {b['label'].replace('-', ' ')}",
                f"beta_x {w['beta_x']:.1f}, beta_y {w['beta_y']:.1f}, "
                f"gamma_x {w['gamma_x']:.1f}, gamma_y {w['gamma_y']:.1f}",
                f"{b['cost']:.2f} ({b['call']})",
                None,
                None,
                b["summary"],
            ),
        )
    for label, values, best, settle, falls, s in settings:
        lines.append(
            f"| {label} | {values} | {best or '-'} | {'-' if settle is None else settle} | "
            f"{'-' if falls is None else f'{falls} of {args.calls}'} | "
            f"{s['falls']} / {s['trials']} | {s['fall_rate']:.2f} "
            f"[{s['fall_rate_ci95'][0]:.2f}, {s['fall_rate_ci95'][1]:.2f}] | "
            f"{s['cost_mean']:.2f} [{s['cost_mean_ci95'][0]:.2f}, {s['cost_mean_ci95'][1]:.2f}] |"
        )
    lines += [
        "",
        "Paired on the same held-out disturbances, 4-D minus 2-D tuned: mean J difference "
        f"{paired['cost_difference_mean']:.2f} (95% bootstrap interval "
        f"[{paired['cost_difference_ci95'][0]:.2f}, {paired['cost_difference_ci95'][1]:.2f}]); "
        f"trials where only the 4-D weights fell: {paired['falls_only_these']}, only the 2-D "
        f"ones: {paired['falls_only_other']}, both: {paired['falls_both']}.",
        "",
        f"![{scenario} 4-D]({_figure(args, f'{scenario}-4d', CONVERGENCE_NAME)})",
    ]
    return lines


def _paired_lines(validation_rows) -> list[str]:
    """Each case's tuned (and best-observed) weights against (1000, 1000), paired by trial."""
    lines = [
        "",
        "Paired on the same held-out disturbances, against (1000, 1000) "
        "(a negative difference: lower J than the initial weights):",
        "",
        "| case | weights | mean J difference (95%) | trials where only these fell | "
        "only (1000, 1000) fell | both fell |",
        "|---|---|---|---|---|---|",
    ]
    initial = {scenario: s for scenario, label, _, s in validation_rows if label == "initial"}
    for scenario, label, _, s in validation_rows:
        if label == "initial" or s["trials"] < 2:
            continue
        paired = paired_difference(s["records"], initial[scenario]["records"], VALIDATION_SEED)
        low, high = paired["cost_difference_ci95"]
        lines.append(
            f"| {CASE[scenario]} {scenario} | {label} | "
            f"{paired['cost_difference_mean']:.2f} [{low:.2f}, {high:.2f}] | "
            f"{paired['falls_only_these']} | {paired['falls_only_other']} | "
            f"{paired['falls_both']} |"
        )
    return lines


def _confirmation_lines(args, rows, split) -> list[str]:
    """The candidates of every confirmed tuning and their scores on the fresh disturbances."""
    tables = [(r["scenario"], "", r["confirmation"]) for r in rows if r["confirmation"]]
    if split is not None and split["confirmation"]:
        tables.append((split["scenario"], " 4-D", split["confirmation"]))
    if not tables:
        return []
    lines = [
        "",
        "## Confirmation on fresh disturbances",
        "",
        f"Each candidate on the same {args.confirm_trials} randomised disturbances of the "
        "confirmation stream of the run's seed (never one the tuning met; a stream "
        "independent of the validation's; `rwalk_drake/tuning/confirmation.py`). The chosen "
        "one is validated as the tuned weights.",
        "",
        "| case | call | weights | J in the tuning | surrogate mean J | falls / trials "
        "| mean J (95%) | chosen |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for scenario, suffix, scores in tables:
        chosen = next(
            r["tuned_call"] for r in rows if r["scenario"] == scenario
        ) if not suffix else split["tuned_call"]  # fmt: skip
        for c in scores:
            values = ", ".join(f"{v:.1f}" for k, v in c["weights"].items() if k != "alpha")
            low, high = c["cost_mean_ci95"]
            lines.append(
                f"| {CASE[scenario]} {scenario}{suffix} | {c['call']} | {values} | "
                f"{c['cost']:.2f} | {c['surrogate_cost']:.2f} | {c['falls']} / {c['trials']} | "
                f"{c['cost_mean']:.2f} [{low:.2f}, {high:.2f}] | "
                f"{'yes' if c['call'] == chosen else ''} |"
            )
    return lines


def _shown(path: pathlib.Path) -> str:
    """``path`` as the page names it: from the repository's root where it is inside."""
    resolved = path.resolve()
    return (
        str(resolved.relative_to(REPOSITORY)) if resolved.is_relative_to(REPOSITORY) else str(path)
    )


def _page(args) -> pathlib.Path:
    """The page: ``--page``, else docs/results.md for the repository's run, else OUT/results.md."""
    if args.page is not None:
        return args.page
    return REPOSITORY_PAGE if args.out.resolve() == REPOSITORY_OUT else args.out / "results.md"


def _figure(args, folder: str, name: str) -> str:
    """The link from the page to a tuning's figure in OUT."""
    return os.path.relpath(args.out / "tuning" / folder / name, _page(args).resolve().parent)


def _hand_written(page: pathlib.Path) -> list[str]:
    """The page's part written by hand: from the line :data:`HAND_WRITTEN` on (or none)."""
    if not page.is_file():
        return []
    text = page.read_text()
    start = text.find(HAND_WRITTEN)
    return [] if start < 0 else ["", text[start:].rstrip()]


def _write_results(args, rows, validation_rows, timings, split=None) -> None:
    out = _shown(args.out)
    command = (
        "python examples/reproduce_paper.py "
        f"--calls {args.calls} --trials {args.trials} --disturbances {args.disturbances} "
        f"--draws {args.draws} --confirm {args.confirm} --confirm-trials {args.confirm_trials} "
        f"--split-case '{args.split_case}' --duration {args.duration:g} "
        f"--workers {args.workers} --seed {args.seed} --out {out}"
    )
    lines = [
        "# The paper's four cases, reproduced",
        "",
        f"The run behind this page: `{command}` on this project's 2-core machine. Its "
        f"journals, confirmations, validations and figures are in `{out}/`; the same "
        "command with `--report-only` writes this page again from them without a "
        "simulation (without it, the command resumes them while the experiment "
        "configuration is the one they were made with, whose SHA-256 each `run.json` "
        "holds). The steps' wall times are at the end.",
        "",
        f"Each tuning call is the mean over {args.disturbances} full-body rollout(s) of a "
        f"{args.duration:g} s walk at 0.3 m/s under "
        + (
            "the scenario's nominal disturbance"
            if args.disturbances == 1
            else f"{args.disturbances} disturbances drawn from the scenario's ranges"
            + (_DRAWS_PHRASE[args.draws])
            + ", the same for every call (case (a), which randomises nothing, is tuned on "
            "its one rollout and validated by one trial)"
        )
        + " (docs/scenarios.md); J is the paper's objective "
        "(sum of squared CoM velocity errors every 0.01 s, plus 1000 times the height "
        "penalty; a fall charges every remaining sample the error of standing still and "
        "the largest penalty).",
        "",
        "## Tuned weights beside the paper's",
        "",
        (
            f"The tuned weights are confirmed on {args.confirm_trials} fresh disturbances: of "
            f"the {args.confirm} walking calls of lowest surrogate mean J and the walking call "
            "of lowest J, the one with the fewest falls, then the lowest mean J there (the "
            "confirmation section below; case (a), which randomises nothing, takes the "
            "tuner's recommendation). The tuner's recommendation (the walking call of lowest "
            "surrogate mean, docs/tuning.md) and the lowest J seen (the paper's running "
            "minimum) are validated as well where they are other calls (`recommended`, "
            "`best-observed`)."
            if args.confirm
            else "The tuned weights are the tuner's recommendation: of the calls without a "
            "fall, the one where the surrogate's mean J is lowest (docs/tuning.md). The "
            "lowest J seen is the paper's running minimum; where it came from another call, "
            "that call's weights are validated as well (`best-observed`)."
        ),
        "",
        "| case | paper beta, gamma | tuned beta, gamma | paper: calls to settle | "
        "calls to settle | J at (1000, 1000) | J at the tuned weights (call) | lowest J seen "
        "(call) | falls among the calls |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        p = PAPER[r["scenario"]]
        t = r["tuned"]
        lines.append(
            f"| {CASE[r['scenario']]} {r['scenario']} | {p['beta']:g}, {p['gamma']:g} | "
            f"{t['beta']:.1f}, {t['gamma']:.1f} | {p['settle']} | {r['settle']} | "
            f"{r['initial_cost']:.2f}{' (fell)' if r['initial_fell'] else ''} | "
            f"{r['tuned_cost']:.2f} ({r['tuned_call']}) | "
            f"{r['best_cost']:.2f} ({r['best_call']}) | {r['falls']} of {args.calls} |"
        )
    lines += [
        "",
        "## Validation on held-out randomised disturbances",
        "",
        f"{args.trials} trials per setting, the same disturbances for both settings, drawn "
        f"with seeds of the held-out stream of {VALIDATION_SEED} (disjoint from the "
        "tuning's disturbance seeds). Ranges:",
        "",
        *[f"- {CASE[s]} {s}: {_describe(s)}" for s in dict.fromkeys(r[0] for r in validation_rows)],
        "",
        "| case | weights | beta, gamma | falls / trials | fall rate (95%) | mean J (95%) "
        "| std J |",
        "|---|---|---|---|---|---|---|",
    ]
    for scenario, label, w, s in validation_rows:
        lines.append(
            f"| {CASE[scenario]} {scenario} | {label} | {w['beta']:.1f}, {w['gamma']:.1f} | "
            f"{s['falls']} / {s['trials']} | {s['fall_rate']:.2f} "
            f"[{s['fall_rate_ci95'][0]:.2f}, {s['fall_rate_ci95'][1]:.2f}] | "
            f"{s['cost_mean']:.2f} [{s['cost_mean_ci95'][0]:.2f}, "
            f"{s['cost_mean_ci95'][1]:.2f}] | {s['cost_std']:.2f} |"
        )
    lines += _paired_lines(validation_rows)
    lines += _confirmation_lines(args, rows, split)
    if split is not None:
        lines += _split_lines(args, rows, split)
    lines += ["", "## Convergence", "", *CONVERGENCE_CAPTION, ""]
    for r in rows:
        lines.append(f"![{r['scenario']}]({_figure(args, r['scenario'], CONVERGENCE_NAME)})")
    lines += ["", "## Surrogates", "", *SURROGATE_CAPTION, ""]
    for r in rows:
        lines.append(f"![{r['scenario']}]({_figure(args, r['scenario'], SURROGATE_NAME)})")
    lines += [
        "",
        "## Wall time",
        "",
        "Of the run that did each step's evaluations (2 workers on this 2-core machine).",
        "",
        "| step | minutes |",
        "|---|---|",
    ]
    lines += [f"| {name} | {seconds / 60:.1f} |" for name, seconds in timings.items()]
    four = sum(v for k, v in timings.items() if not k.endswith("-4d"))
    others = sum(v for k, v in timings.items() if k.endswith("_others"))
    confirmations = sum(
        v for k, v in timings.items() if k.startswith("confirm_") and not k.endswith("-4d")
    )
    split_time = sum(v for k, v in timings.items() if k.endswith("-4d"))
    lines += [
        "",
        f"The four cases' tunings and validations: {four / 60:.1f} min of wall time"
        + (f"; the four-weight tuning, validated: {split_time / 60:.1f} min" if split else "")
        + ".",
        f"Of the four cases' time, the confirmations took {confirmations / 60:.1f} min and the "
        f"validations of the recommendation and the lowest J seen (`_others`) "
        f"{others / 60:.1f} min; the tunings with the validations of the initial and the "
        f"tuned weights alone: {(four - confirmations - others) / 60:.1f} min.",
    ]
    page = _page(args)
    lines += _hand_written(page)
    page.write_text("\n".join(lines) + "\n")
    print(f"wrote {page}", flush=True)


def main() -> None:
    """Parses the options, runs what is not finished in OUT, and writes the page."""
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--scenarios", default=",".join(PAPER_SCENARIOS), help="comma-separated")
    parser.add_argument("--calls", type=int, default=30, help="tuning calls per scenario")
    parser.add_argument(
        "--trials", type=int, default=DEFAULT_TRIALS, help="validation trials per setting"
    )
    parser.add_argument(
        "--disturbances", type=int, default=4, help="disturbances per tuning call (K)"
    )
    parser.add_argument(
        "--draws",
        choices=DISTURBANCE_DRAWS,
        default="corner",
        help="how the K disturbances are drawn (default: corner, a Latin hypercube over the "
        "ranges with each quantity's K values evenly spaced from one end to the other, push "
        "directions evenly around the circle, and draw 0 at the lowest friction with the "
        "strongest pushes)",
    )
    parser.add_argument(
        "--split-case",
        default="push_friction",
        help="also tune this case's four split weights and validate them ('' skips)",
    )
    parser.add_argument(
        "--confirm",
        type=int,
        default=3,
        help="walking calls of lowest surrogate mean to confirm on fresh disturbances, with "
        "the lowest J seen (0: validate the tuner's recommendation as the tuned weights)",
    )
    parser.add_argument(
        "--confirm-trials", type=int, default=8, help="fresh disturbances per candidate"
    )
    parser.add_argument("--duration", type=float, default=5.0, help="simulated time, s")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--out",
        type=pathlib.Path,
        default=REPOSITORY_OUT,
        help="the reproduction's folder (default: docs/reproduction, the repository's run)",
    )
    parser.add_argument(
        "--page",
        type=pathlib.Path,
        default=None,
        help="the page to write (default: docs/results.md for docs/reproduction, else "
        "OUT/results.md)",
    )
    parser.add_argument(
        "--report-only",
        action="store_true",
        help="write the page from the data in OUT, simulating nothing; fails naming the first "
        "step that has not run",
    )
    args = parser.parse_args()
    scenarios = args.scenarios.split(",")
    for s in scenarios:
        if s not in SCENARIOS:
            parser.error(f"unknown scenario '{s}'; valid: {list(SCENARIOS)}")
    if min(args.calls, args.trials, args.workers, args.disturbances) < 1 or args.duration <= 0:
        parser.error("--calls, --trials, --workers, --disturbances must be >= 1 and --duration > 0")
    if args.confirm < 0 or args.confirm_trials < 1:
        parser.error("--confirm must be >= 0 and --confirm-trials >= 1")
    if args.split_case and args.split_case not in scenarios:
        parser.error(f"--split-case '{args.split_case}' must be one of --scenarios {scenarios}")

    try:
        if not args.report_only:
            _run(args, scenarios)
        _report(args, scenarios)
    except Unfinished as error:
        parser.exit(2, f"error: {error} (run without --report-only to do it)\n")


if __name__ == "__main__":
    from rwalk_drake.common.runtime import configure_process

    configure_process()  # One BLAS thread, as the rwalk command line runs.
    main()
