"""Reproduces the paper's four cases: tune (beta, gamma) per scenario, then validate.

For each scenario (none, push, friction, push_friction) this runs the Bayesian
optimisation (``rwalk_drake.tuning.tuner.tune``: 30 calls from (1000, 1000), 5 s
walks, seed 0, each call scored on K = ``--disturbances`` disturbances drawn from
the scenario's ranges; K = 1 is the paper's nominal disturbance), then measures
the initial weights (1000, 1000) and the tuned ones on the same held-out
randomised disturbances of the scenario
(``rwalk_drake.tuning.robustness.measure_robustness``: seeds of the held-out
stream of 1000, disjoint from the tuning's). Every evaluation is logged as it
finishes under OUT/tuning/<scenario>/ and OUT/validation/<scenario>-<initial|tuned>/
(and <scenario>-best-observed/ when the lowest J seen came from another call),
and a rerun resumes what is there.

The tuned weights are confirmed (``--confirm``, default 3): the 3 walking calls
of lowest surrogate mean and the walking call of lowest J are re-scored on
``--confirm-trials`` (8) fresh randomised disturbances, from a seed stream of
their own (never a tuning draw; independent of the held-out stream of the
validation's seed), and the one with the fewest
falls, then the lowest mean J, is validated as ``<scenario>-tuned``
(``rwalk_drake.tuning.confirmation``, run as ``rwalk tune --resume --confirm``
does: OUT/tuning/<scenario>/confirmation.json, and the tuning's result.json then
recommends the confirmed call). The surrogate rule's choice (the walking call of
lowest surrogate mean) and the
lowest J seen are validated beside it where they are other calls
(``<scenario>-recommended``, ``<scenario>-best-observed``). ``--confirm 0``
validates the recommendation as the tuned weights. A validation already done for
the same weights, scenario, seed, duration and trials in another folder of
OUT/validation is reused.

At the end it writes OUT/results.md (tables beside the paper's numbers) and the
convergence figures OUT/convergence_<scenario>.png; the text of
OUT/results_discussion.md, if present, is appended to results.md.

With K >= 2 the K disturbances are by default a Latin hypercube over the
scenario's ranges whose K values of each quantity are evenly spaced from one
end of its range to the other, with draw 0 at the joint worst corner (lowest
friction, strongest pushes: ``--draws corner``; docs/tuning.md; the tuner's
own default, ``stratified``, stops up to one band short of the ends). ``--split-case``
(default push_friction) also tunes that case's four split weights (beta_x,
beta_y, gamma_x, gamma_y: the paper's future work) under OUT/tuning/<case>-4d/
and validates them on the same held-out disturbances as its 2-D tuning
(OUT/validation/<case>-tuned4d/, and <case>-recommended4d/ and
<case>-best-observed4d/ where they are other calls), side by side in results.md.

    python examples/reproduce_paper.py --out docs             # the full run
    python examples/reproduce_paper.py --calls 3 --trials 1 --disturbances 1 --duration 1 \
        --out /tmp/r  # tiny
"""

import argparse
import dataclasses
import json
import os
import pathlib
import shutil
import time

from rwalk_drake.experiment.scenarios import SCENARIOS, packaged_scenarios
from rwalk_drake.tuning.robustness import DEFAULT_TRIALS, measure_robustness, paired_difference
from rwalk_drake.tuning.tuner import (
    DISTURBANCE_DRAWS,
    SPLIT_DIMENSIONS,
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


def _tune(args, scenario: str, folder: pathlib.Path, dimensions=None):
    """Tunes ``scenario`` into ``folder`` (resuming what is there); keeps the wall time."""
    t0 = time.perf_counter()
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
    log = folder / "evaluations.jsonl"
    before = len(log.read_text().splitlines()) if log.is_file() else 0
    result = tune(config, folder, resume=log.is_file())
    _record_time(folder, t0, did_work=len(log.read_text().splitlines()) > before)
    return config, result


def _settings(args, scenario: str, folder: pathlib.Path, config, result, names) -> tuple:
    """The weights to validate, by label, and the confirmation's scores (None without one).

    Returns ``(tuned, settings, scores)``: the tuned call (``weights``,
    ``cost``, ``call``), the list of (label, weights) to validate after the
    initial ones, and the confirmation's candidates.
    """
    recommended = result.surrogate_recommended
    tuned = {"weights": recommended.weights, "cost": recommended.cost, "call": recommended.call}
    scores = None
    if args.confirm and _has_disturbance(scenario):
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
        scores = confirmed.confirmation.candidates
        chosen = confirmed.recommended  # the confirmed call
        tuned = {"weights": chosen.weights, "cost": chosen.cost, "call": chosen.call}
    settings = [("tuned", {k: tuned["weights"][k] for k in names})]
    if recommended.call != tuned["call"]:
        settings.append(("recommended", {k: recommended.weights[k] for k in names}))
    if result.best_call not in (tuned["call"], recommended.call):
        settings.append(("best-observed", {k: result.best_weights[k] for k in names}))
    return tuned, settings, scores


def _has_disturbance(scenario: str) -> bool:
    """Whether the scenario pushes or lowers the friction (else every rollout is the same)."""
    return packaged_scenarios()[scenario].disturbs()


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


def _validate(weights, scenario, args, out: pathlib.Path) -> dict:
    """Validates ``weights`` into ``out``, or reads the validation already there.

    The wall time is recorded only by a run that did trials, so a resumed run
    keeps the figure of the one that did them.
    """
    # A scenario with nothing to randomise gives the same rollout in every trial.
    trials = args.trials if _has_disturbance(scenario) else 1
    summary_path = out / "validation.json"
    if summary_path.is_file():
        summary = json.loads(summary_path.read_text())
        same = (
            "fall_rate_ci95" in summary
            and summary.get("trials") == trials
            and summary.get("duration") == args.duration
            and all(summary.get("weights", {}).get(k) == v for k, v in weights.items())
        )
        if same:
            return summary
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


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--scenarios", default=",".join(SCENARIOS), help="comma-separated")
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
    parser.add_argument("--out", type=pathlib.Path, default=pathlib.Path("docs"))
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

    start = time.perf_counter()
    _remember_validations(args.out / "validation")
    rows, validation_rows, timings = [], [], {}
    for scenario in scenarios:
        folder = args.out / "tuning" / scenario
        print(f"== {CASE[scenario]} {scenario}: tuning, {args.calls} calls", flush=True)
        config, result = _tune(args, scenario, folder)
        first = result.history[0]
        best = result.best_weights
        tuned, extra, scores = _settings(args, scenario, folder, config, result, ("beta", "gamma"))
        # After the confirmation: its surrogate.png marks the confirmed call.
        shutil.copy(folder / "convergence.png", args.out / f"convergence_{scenario}.png")
        if (folder / "surrogate.png").is_file():
            shutil.copy(folder / "surrogate.png", args.out / f"surrogate_{scenario}.png")
        rows.append(
            {
                "scenario": scenario,
                "best": best,
                "best_cost": result.best_cost,
                "best_call": result.best_call,
                "tuned": tuned["weights"],
                "tuned_cost": tuned["cost"],
                "tuned_call": tuned["call"],
                "recommended_call": result.surrogate_recommended.call,
                "confirmation": scores,
                "settle": result.calls_to_settle,
                "initial_cost": first["cost"],
                "initial_fell": first["fell"],
                "falls": sum(1 for r in result.history if r["fell"]),
            }
        )
        timings[f"tune_{scenario}"] = _recorded_time(folder)
        if scores is not None:
            timings[f"confirm_{scenario}"] = _recorded_time(folder / "confirmation")
        settings = [("initial", {"beta": 1000.0, "gamma": 1000.0}), *extra]
        for label, weights in settings:
            print(f"== {CASE[scenario]} {scenario}: validating the {label} weights", flush=True)
            folder = args.out / "validation" / f"{scenario}-{label}"
            summary = _validate(weights, scenario, args, folder)
            validation_rows.append((scenario, label, weights, summary))
        seconds = {
            label: _recorded_time(args.out / "validation" / f"{scenario}-{label}")
            for label, _ in settings
        }
        timings[f"validate_{scenario}"] = seconds["initial"] + seconds["tuned"]
        if len(seconds) > 2:  # the recommendation's and the lowest J's, where other calls
            timings[f"validate_{scenario}_others"] = (
                sum(seconds.values()) - timings[f"validate_{scenario}"]
            )
    split = _split_case(args, timings) if args.split_case else None
    total = time.perf_counter() - start
    _write_results(args, rows, validation_rows, timings, total, split)
    print(f"wrote {args.out / 'results.md'} after {total / 60:.1f} min")


def _split_case(args, timings: dict) -> dict:
    """Tunes the split case's four weights and validates them; returns what results.md shows."""
    scenario = args.split_case
    folder = args.out / "tuning" / f"{scenario}-4d"
    print(f"== {CASE[scenario]} {scenario}: tuning the four split weights", flush=True)
    config, result = _tune(args, scenario, folder, dimensions_for(SPLIT_DIMENSIONS))
    shutil.copy(folder / "convergence.png", args.out / f"convergence_{scenario}-4d.png")
    timings[f"tune_{scenario}-4d"] = _recorded_time(folder)
    tuned, settings, scores = _settings(args, scenario, folder, config, result, SPLIT_DIMENSIONS)
    if scores is not None:
        timings[f"confirm_{scenario}-4d"] = _recorded_time(folder / "confirmation")
    timings[f"validate_{scenario}-4d"] = 0.0
    validated = {}
    for label, weights in settings:
        print(f"== {CASE[scenario]} {scenario}: validating the four {label} weights", flush=True)
        out = args.out / "validation" / f"{scenario}-{label}4d"
        validated[label] = _validate(weights, scenario, args, out)
        timings[f"validate_{scenario}-4d"] += _recorded_time(out)
    calls = {r["call"]: r for r in result.history}
    others = [
        {
            "label": label,
            "weights": weights,
            "cost": float(calls[call]["cost"]),
            "call": call,
            "summary": validated[label],
        }
        for (label, weights), call in zip(
            settings[1:],
            [result.surrogate_recommended.call if label == "recommended" else result.best_call
             for label, _ in settings[1:]],
            strict=True,
        )
    ]  # fmt: skip
    validation = args.out / "validation"
    two_d = json.loads((validation / f"{scenario}-tuned" / "validation.json").read_text())
    initial = json.loads((validation / f"{scenario}-initial" / "validation.json").read_text())
    summary = validated["tuned"]
    return {
        "scenario": scenario,
        "weights": tuned["weights"],
        "tuned_cost": tuned["cost"],
        "tuned_call": tuned["call"],
        "settle": result.calls_to_settle,
        "falls": sum(1 for r in result.history if r["fell"]),
        "summary": summary,
        "two_d": two_d,
        "initial": initial,
        "paired": paired_difference(summary["records"], two_d["records"], VALIDATION_SEED),
        "others": others,
        "confirmation": scores,
    }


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
        f"![{scenario} 4-D](convergence_{scenario}-4d.png)",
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


def _write_results(args, rows, validation_rows, timings, total, split=None) -> None:
    lines = [
        "# The paper's four cases, reproduced",
        "",
        "Written by `examples/reproduce_paper.py "
        f"--calls {args.calls} --trials {args.trials} --disturbances {args.disturbances} "
        f"--draws {args.draws} --confirm {args.confirm} --confirm-trials {args.confirm_trials} "
        f"--split-case '{args.split_case}' --duration {args.duration:g} "
        f"--workers {args.workers} --seed {args.seed}` on this project's 2-core "
        f"machine; the steps' wall times are at the end (this invocation took "
        f"{total / 60:.1f} min, resuming what was there).",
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
        lines.append(f"![{r['scenario']}](convergence_{r['scenario']}.png)")
    lines += ["", "## Surrogates", "", *SURROGATE_CAPTION, ""]
    for r in rows:
        lines.append(f"![{r['scenario']}](surrogate_{r['scenario']}.png)")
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
    discussion = args.out / "results_discussion.md"
    if discussion.is_file():  # The reading of these numbers, written by a person.
        lines += ["", discussion.read_text().rstrip()]
    (args.out / "results.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    from rwalk_drake.common.runtime import configure_process

    configure_process()  # One BLAS thread, as the rwalk command line runs.
    main()
