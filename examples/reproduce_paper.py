"""Reproduces the paper's four cases and a model error: tune (beta, gamma), confirm, validate.

For each scenario (none, push, friction, push_friction and model_error) this
runs the Bayesian optimisation (``rwalk_drake.tuning.tuner.tune``: 30 calls
from (1000, 1000), 5 s walks, seed 0, each call scored on K =
``--disturbances`` (6) disturbances drawn from the scenario's ranges; K = 1 is
the paper's nominal disturbance), then validates three settings on the same
held-out randomised disturbances of the scenario
(``rwalk_drake.tuning.robustness.measure_robustness``: ``--trials`` (20) seeds
of the held-out stream of 1000, disjoint from the tuning's): the two corners
(1000, 1000) (``initial``, the paper's start) and (0, 0) (``zero``), and the
tuned weights (``tuned``).

The tuned weights are confirmed (``--confirm``, default 3): the 3 walking calls
of lowest surrogate mean and the walking call of lowest J are re-scored on
``--confirm-trials`` (8) fresh randomised disturbances, from a seed stream of
their own (never a tuning draw; independent of the held-out stream of the
validation's seed), and the one with the fewest falls, then the lowest mean J,
is validated as ``<scenario>-tuned`` (``rwalk_drake.tuning.confirmation``, run
as ``rwalk tune --resume --confirm`` does; the tuning's result.json then
recommends the confirmed call). ``--confirm 0`` validates the recommendation
as the tuned weights. ``--validate-others`` also validates the surrogate
rule's choice (the walking call of lowest surrogate mean) and the lowest J
seen where they are other calls (``<scenario>-recommended``,
``<scenario>-best-observed``: 20 walks each); the page shows any such
validation it finds. A validation already done for the same weights,
scenario, seed, duration and trials in another folder of OUT/validation is
reused.

The goal, in every disturbed case: the tuned weights fall no more often than
the better of the two corners and strictly less often than the worse one, with
a mean J below (1000, 1000)'s. The page computes it from the validations
("met" or "not met", with the numbers) and draws the trade-off: the held-out
fall rate against the mean J of the 25 settings of the case's fall-rate map at
strength 1 (``--fall-maps``, written by examples/fall_maps.py: its draws are
the first of the same held-out stream), the two corners and the tuned weights.

With K >= 2 the K disturbances are by default a Latin hypercube over the
scenario's ranges whose K values of each quantity are evenly spaced from one
end of its range to the other, with draw 0 at the joint worst corner (lowest
friction, strongest pushes: ``--draws corner``; docs/tuning.md; the tuner's
own default, ``stratified``, stops up to one band short of the ends).
``--split-case`` (default none: '') also tunes that case's four split
weights (beta_x, beta_y, gamma_x, gamma_y: the paper's future work) and
validates them on the same held-out disturbances as its 2-D tuning.
``--delta-case`` (default push, the case where pushes decide falls, where
``--scenarios`` has it; '': none) likewise tunes (beta, gamma, delta), delta
the pattern generator's weight on the footsteps' distance from the centre of
their reachable area (the paper's other future work; 0 in the 2-D tuning),
with the same calls, K, seed and confirmation, and validates the result on
the same held-out draws; the page compares it with the 2-D tuned weights,
paired by trial.

What it writes, in OUT (``--out``, default docs/reproduction: the repository's
run, behind docs/results.md):

    OUT/tuning/<scenario>/        one tuning: evaluations.jsonl (the journal), run.json,
                                  result.json, convergence.png, surrogate.png; where
                                  confirmed, confirmation.json and confirmation/call-N/
    OUT/tuning/<case>-4d/         the four-weight tuning of --split-case
    OUT/tuning/<case>-3d/         the three-weight tuning of --delta-case
    OUT/validation/<scenario>-<label>/   validation.json of each setting validated
                                  (label: initial, zero, tuned; recommended,
                                  best-observed; <case>-tuned4d, ... for four weights,
                                  <case>-tuned3d, ... for three)
    OUT/tradeoff.png              the trade-off, one panel per disturbed case

and beside each step a wall_time.json, the wall time of the run that did its
evaluations. Every step resumes what is there: a rerun on a finished folder
simulates nothing, as long as the walk and the step's scenario are the ones the
folder was made with (a tuning refuses others, naming the two SHA-256; other
scenarios of the experiment may change). Before it simulates, it prints an
estimate of the walks to run and their wall time, and a warning for each
tuning folder holding a journal of another K or design of the draws (which the
run would refuse to resume: move it away, or choose another --out). At the end it writes the
page (``--page``; default docs/results.md for OUT = docs/reproduction, else
OUT/results.md): the tables beside the paper's numbers, the goal, the K disturbances each
tuning met (with J at (1000, 1000) and at the tuned weights under each), links to the
figures in OUT, and the wall times; a step that has not run (or ran with other
settings) is shown as "not run yet". The page's text from the line
``HAND_WRITTEN`` on is written by hand and kept. ``--report-only`` writes the
page (and OUT/tradeoff.png) alone, from the data in OUT. An error (a refused
resume, a failed rollout) is one line on stderr and exit status 1; a bad option
(an unknown case, a --delta-case that randomises nothing or is not in
--scenarios) one line and exit status 2.

    python examples/reproduce_paper.py                  # the repository's run, resumed
    python examples/reproduce_paper.py --report-only --disturbances 4 \
        --split-case push_friction                      # docs/results.md as committed
    python examples/reproduce_paper.py --calls 3 --trials 1 --disturbances 1 --duration 1 \
        --out /tmp/r  # tiny
"""

import argparse
import dataclasses
import json
import math
import os
import pathlib
import sys
import time

from rwalk_drake.cli.options import OneLineParser
from rwalk_drake.common.errors import RwalkError
from rwalk_drake.experiment.evaluation import experiment_fingerprint
from rwalk_drake.experiment.scenarios import PAPER_SCENARIOS, load_experiment, packaged_scenarios
from rwalk_drake.plotting.fall_maps import plot_tradeoff
from rwalk_drake.tuning.robustness import DEFAULT_TRIALS, measure_robustness, paired_difference
from rwalk_drake.tuning.tuner import (
    CONFIRMATION_NAME,
    CONVERGENCE_NAME,
    DISTURBANCE_DRAWS,
    LOG_NAME,
    RESULT_NAME,
    RUN_NAME,
    SPLIT_DIMENSIONS,
    SURROGATE_NAME,
    TuningConfig,
    dimensions_for,
    tune,
)

PROG = "reproduce_paper.py"
#: The paper's reported optima and calls to settle (shared/paper/formulation.md).
PAPER = {
    "none": {"beta": 0.0, "gamma": 0.0, "settle": "about 25"},
    "push": {"beta": 400.11, "gamma": 1.71, "settle": "about 15"},
    "friction": {"beta": 27.09, "gamma": 51.64, "settle": "about 15"},
    "push_friction": {"beta": 778.5, "gamma": 188.0, "settle": "about 15"},
}
CASE = {
    "none": "(a)",
    "push": "(b)",
    "friction": "(c)",
    "push_friction": "(d)",
    "model_error": "(e)",
}
#: The cases run by default: the paper's four and the plant the controller does not know.
DEFAULT_SCENARIOS = (*PAPER_SCENARIOS, "model_error")
VALIDATION_SEED = 1000
PAIR = ("beta", "gamma")
#: The paper's pair with the pattern generator's step-margin weight (docs/tuning.md).
DELTA_DIMENSIONS = (*PAIR, "delta")
#: The two corners validated in every case, by label: every weight at this value.
CORNERS = {"initial": 1000.0, "zero": 0.0}
#: Validated with --validate-others, where they are other calls than the tuned one.
OTHER_LABELS = ("recommended", "best-observed")
#: How the page shows a step that has not run (or ran with other settings).
NOT_RUN = "not run yet"
#: Wall time per simulated second of one walk on one core, s: about 11 s of wall
#: time per 5 s walk with 2 workers on the default Drake controller.
WALL_PER_SIMULATED_SECOND = 4.4
TRADEOFF_NAME = "tradeoff.png"

#: The repository, and its reproduction, page and fall-rate maps.
REPOSITORY = pathlib.Path(__file__).resolve().parents[1]
REPOSITORY_OUT = REPOSITORY / "docs" / "reproduction"
REPOSITORY_PAGE = REPOSITORY / "docs" / "results.md"
REPOSITORY_FALL_MAPS = REPOSITORY / "docs" / "fall_maps" / "fall_maps.json"

#: The line from which the page is written by hand (kept when the page is rewritten).
HAND_WRITTEN = (
    "<!-- Written by hand from here on: examples/reproduce_paper.py keeps this part "
    "when it rewrites the tables above. -->"
)


class Unfinished(Exception):
    """A step of the reproduction has not run in OUT, or ran with other settings."""


@dataclasses.dataclass(frozen=True)
class Extra:
    """An extra tuning of one case on other weights than (beta, gamma): the same calls,
    K, seed and confirmation as the case's 2-D tuning, into OUT/tuning/<case>-<suffix>,
    its settings validated as OUT/validation/<case>-<label><suffix> on the same
    held-out draws, and compared with the 2-D tuned weights there, paired by trial.

    Args:
        option: the option naming the case (its ``args`` attribute; '' turns it off).
        suffix: the folders' suffix, e.g. "4d".
        names: the searched weights, each in [0, 1000].
        label: how the page names the setting, e.g. "4-D".
        words: the tuning in words, e.g. "four-weight".
        heading: the page's section heading.
        meaning: what the weights are, in the section's first sentence.
    """

    option: str
    suffix: str
    names: tuple[str, ...]
    label: str
    words: str
    heading: str
    meaning: str

    def folder(self, out: pathlib.Path, scenario: str) -> pathlib.Path:
        """The tuning's folder in ``out``."""
        return out / "tuning" / f"{scenario}-{self.suffix}"


#: The extra tunings, in the order they run and the page shows them.
EXTRAS = (
    Extra(
        option="split_case",
        suffix="4d",
        names=SPLIT_DIMENSIONS,
        label="4-D",
        words="four-weight",
        heading="Four weights: the paper's future work",
        meaning="the ZMP and RCoF weights split into sagittal x and lateral y",
    ),
    Extra(
        option="delta_case",
        suffix="3d",
        names=DELTA_DIMENSIONS,
        label="3-D",
        words="three-weight",
        heading="Three weights: the step-margin cost",
        meaning="delta: the pattern generator's weight on each footstep's squared distance "
        "from the centre of the area it may land in, the paper's other future work; the "
        "2-D tuning and (1000, 1000) leave it at 0",
    ),
)
#: The case --delta-case names by default (where --scenarios has it): pushes decide its falls.
DEFAULT_DELTA_CASE = "push"


def _extras(args) -> list[tuple[Extra, str]]:
    """The extra tunings this run asks for, with their cases."""
    return [(e, getattr(args, e.option)) for e in EXTRAS if getattr(args, e.option)]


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
TRADEOFF_CAPTION = [
    "Held-out fall rate against mean J (log scale; a fall's J carries its penalty), one",
    "panel per disturbed case: grey dots are the 25 settings (beta, gamma) of the case's",
    "fall-rate map at its own ranges (docs/fall_maps/; those that fell and the lowest J",
    "labelled beta,gamma; their draws are the first of the validation's held-out stream),",
    "the square (1000, 1000), the diamond (0, 0) and the star the tuned weights, each on",
    "the validation's trials with its Wilson 95% interval as error bars. Robust and",
    "tracking well is the lower left.",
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


def _describe_model_errors(errors) -> str:
    """The model_error ranges in words (docs/scenarios.md has every field)."""

    def span(values, scale=1.0, unit=""):
        low, high = values[0] * scale, values[1] * scale
        return f"{low:g}{' to ' if low < 0 else '-'}{high:g}{unit}"

    return (
        f"a torso payload of {span(errors.payload_mass_range, unit=' kg')}, body masses "
        f"{span(errors.mass_scale_range, 100, ' %')} and inertias "
        f"{span(errors.inertia_scale_range, 100, ' %')} off, joint damping "
        f"{span(errors.joint_damping_range, unit=' N m s/rad')} and friction "
        f"{span(errors.coulomb_friction_range, unit=' N m')}, a torque delay of "
        f"{span(errors.actuation_delay_range, 1000, ' ms')}, torque noise "
        f"{span(errors.torque_noise_range, unit=' N m')}, measurement noise and bias "
        "(docs/scenarios.md), all unknown to the planner and the controller"
    )


def _run_scenario(scenario: str, out: pathlib.Path):
    """The scenario as its tuning in ``out`` ran it (its run.json's experiment), else today's."""
    path = out / "tuning" / scenario / "run.json"
    try:
        stored = json.loads(path.read_text())["experiment_yaml"]
        return load_experiment(None, [stored]).scenario(scenario)
    except (OSError, ValueError, KeyError, RwalkError):
        return packaged_scenarios()[scenario]


def _describe(scenario: str, out: pathlib.Path) -> str:
    """The randomised ranges of ``scenario`` as its run in ``out`` had them, in words."""
    text = _ranges(_run_scenario(scenario, out))
    today = _ranges(packaged_scenarios()[scenario])
    if text != today:
        text += f" (as run; the packaged case is now: {today})"
    return text


def _ranges(case) -> str:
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
    if case.model_error:
        parts.append(_describe_model_errors(case.model_errors))
    return "; ".join(parts) or "nothing to randomise"


def _has_disturbance(scenario: str) -> bool:
    """Whether the scenario randomises anything (else every rollout is the same)."""
    return packaged_scenarios()[scenario].disturbs()


def _confirmed(args, scenario: str) -> bool:
    """Whether the scenario's tunings are confirmed (nothing to confirm without a disturbance)."""
    return bool(args.confirm) and _has_disturbance(scenario)


def _trials(args, scenario: str) -> int:
    """Validation trials: a scenario with nothing to randomise gives one rollout in every trial."""
    return args.trials if _has_disturbance(scenario) else 1


def _disturbances(args, scenario: str) -> int:
    """K of the scenario's tuning: one where nothing is randomised (K identical rollouts
    would only cost time)."""
    return args.disturbances if _has_disturbance(scenario) else 1


# -- the run: tunings, confirmations and validations, each resuming what is in OUT


def _tuning_config(args, scenario: str, dimensions=None) -> TuningConfig:
    config = TuningConfig(
        scenario=scenario,
        calls=args.calls,
        seed=args.seed,
        workers=args.workers,
        duration=args.duration,
        disturbances=_disturbances(args, scenario),
        disturbance_draws=args.draws,
    )
    if dimensions is not None:
        config.dimensions = dimensions
    return config


def _tune(args, scenario: str, folder: pathlib.Path, dimensions=None) -> None:
    """Tunes ``scenario`` into ``folder``, and confirms it (resuming what is there).

    Keeps the wall time of the run that did the evaluations, of the tuning and
    of the confirmation apart.
    """
    config = _tuning_config(args, scenario, dimensions)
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


def _validation_key(scenario, seed, duration, trials, weights: dict, sha256) -> str:
    return json.dumps([scenario, seed, duration, trials, sorted(weights.items()), sha256])


def _scenario_sha256(scenario: str) -> str:
    """SHA-256 of what the walks of ``scenario`` depend on today: the walk and that scenario."""
    return experiment_fingerprint(load_experiment(None).of_scenario(scenario))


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
            summary.get("experiment_sha256"),
        )
        _KNOWN_VALIDATIONS.setdefault(key, (summary, files))


def _validated(weights, scenario, args, out: pathlib.Path) -> dict | None:
    """The finished validation in ``out`` if it is of these weights, trials and duration.

    A run (not ``--report-only``) also asks that its walks were of today's walk
    and scenario (their SHA-256), so a validation of a recalibrated scenario
    is done again; the page shows what was recorded.
    """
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
        and (args.report_only or summary.get("experiment_sha256") == _scenario_sha256(scenario))
    )
    return summary if same else None


def _known(weights, scenario, args) -> tuple[dict, dict[str, str]] | None:
    """The same weights validated under another label, from :data:`_KNOWN_VALIDATIONS`."""
    key = _validation_key(
        scenario,
        VALIDATION_SEED,
        args.duration,
        _trials(args, scenario),
        {"alpha": 1.0, **weights},
        _scenario_sha256(scenario),
    )
    return _KNOWN_VALIDATIONS.get(key)


def _validate(weights, scenario, args, out: pathlib.Path) -> dict:
    """Validates ``weights`` into ``out``, or reads the validation already there.

    The wall time is recorded only by a run that did trials, so a resumed run
    keeps the figure of the one that did them.
    """
    summary = _validated(weights, scenario, args, out)
    if summary is not None:
        return summary
    known = _known(weights, scenario, args)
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
        _trials(args, scenario),
        seed=VALIDATION_SEED,
        workers=args.workers,
        duration=args.duration,
        out_dir=out,
    )
    _record_time(out, start, did_work=True)
    _KNOWN_VALIDATIONS.setdefault(
        _validation_key(
            scenario,
            VALIDATION_SEED,
            args.duration,
            summary["trials"],
            summary["weights"],
            summary.get("experiment_sha256"),
        ),
        (summary, {n: (out / n).read_text() for n in _VALIDATION_FILES if (out / n).is_file()}),
    )
    return summary


def _corners(names=PAIR) -> list[tuple[str, dict]]:
    """The two corners, by label: every weight at 1000 (``initial``), every one at 0 (``zero``)."""
    return [(label, dict.fromkeys(names, value)) for label, value in CORNERS.items()]


def _tuned_settings(tuning: dict, others: bool) -> list[tuple[str, dict]]:
    """The tuned weights, and with ``others`` the recommendation (the surrogate rule's
    call) and the lowest J seen where they are other calls than those before them."""
    settings = [("tuned", tuning["weights"](tuning["tuned"]))]
    if others:
        seen = {tuning["tuned"]}
        for label in OTHER_LABELS:
            call = _call_of(tuning, label)
            if call not in seen:
                settings.append((label, tuning["weights"](call)))
            seen.add(call)
    return settings


def _run(args, scenarios: list[str]) -> None:
    """Every step of the reproduction into ``args.out``, resuming what is there."""
    _remember_validations(args.out / "validation")
    print(_estimate(args, scenarios), flush=True)
    for folder, held in _other_tunings(args, scenarios):
        print(
            f"warning: {_shown(folder)} holds a tuning with {held}: the run will refuse to "
            "resume it; move it away or choose another --out",
            flush=True,
        )
    for scenario in scenarios:
        name = f"{CASE[scenario]} {scenario}"
        folder = args.out / "tuning" / scenario
        # The tuning first: a journal it refuses to resume stops the run before any walk.
        print(f"== {name}: tuning, {args.calls} calls", flush=True)
        _tune(args, scenario, folder)
        tuning = _tuning(args, scenario, folder, PAIR)
        for label, weights in _corners() + _tuned_settings(tuning, args.validate_others):
            print(f"== {name}: validating the {label} weights {_values(weights)}", flush=True)
            _validate(weights, scenario, args, args.out / "validation" / f"{scenario}-{label}")
    for extra, scenario in _extras(args):
        _run_extra(args, extra, scenario)


def _run_extra(args, extra: Extra, scenario: str) -> None:
    """The extra tuning of ``scenario``, and the validation of its settings on the held-out
    draws of the 2-D tuning's (the same seeds, trials and duration)."""
    name = f"{CASE[scenario]} {scenario}"
    folder = extra.folder(args.out, scenario)
    print(f"== {name}: tuning the {extra.words} weights {', '.join(extra.names)}", flush=True)
    _tune(args, scenario, folder, dimensions_for(extra.names))
    tuning = _tuning(args, scenario, folder, extra.names)
    for label, weights in _tuned_settings(tuning, args.validate_others):
        print(f"== {name}: validating the {extra.label} {label} weights {_values(weights)}")
        out = args.out / "validation" / f"{scenario}-{label}{extra.suffix}"
        _validate(weights, scenario, args, out)


def _values(weights: dict) -> str:
    return "(" + ", ".join(f"{v:g}" for v in weights.values()) + ")"


# -- the estimate: the walks a run would do, and their wall time


def _logged_calls(args, scenario: str, folder: pathlib.Path) -> int:
    """Calls in ``folder``'s journal that this run would resume (0: none, or another K)."""
    log, run = folder / LOG_NAME, folder / RUN_NAME
    if not log.is_file() or not run.is_file():
        return 0
    try:
        fingerprint = json.loads(run.read_text())["fingerprint"]
    except (ValueError, KeyError):
        return 0
    if fingerprint.get("disturbances") != _disturbances(args, scenario):
        return 0
    return sum(1 for line in log.read_text().splitlines() if line.strip())


def _other_tunings(args, scenarios: list[str]) -> list[tuple[pathlib.Path, str]]:
    """The tuning folders of this run whose journal was made with another K or design of
    the draws (which a resume refuses), with what they hold."""
    folders = [(s, args.out / "tuning" / s) for s in scenarios]
    folders += [(s, extra.folder(args.out, s)) for extra, s in _extras(args)]
    found = []
    for scenario, folder in folders:
        try:
            fingerprint = json.loads((folder / RUN_NAME).read_text())["fingerprint"]
        except (OSError, ValueError, KeyError):
            continue
        k = _disturbances(args, scenario)
        draws = args.draws if k > 1 else None
        held = (fingerprint.get("disturbances"), fingerprint.get("disturbance_draws"))
        if (folder / LOG_NAME).is_file() and held != (k, draws):
            found.append((folder, f"disturbances = {held[0]}, draws = {held[1]}"))
    return found


def _tuning_walks(args, scenario: str, folder: pathlib.Path, names) -> tuple[int, dict | None]:
    """The walks left of a tuning and its confirmation (at most), and the finished tuning."""
    try:
        return 0, _tuning(args, scenario, folder, names)
    except Unfinished:
        pass
    calls = max(0, args.calls - _logged_calls(args, scenario, folder))
    confirming = (args.confirm + 1) * args.confirm_trials if _confirmed(args, scenario) else 0
    return calls * _disturbances(args, scenario) + confirming, None


def _validation_walks(args, scenario: str, settings, suffix: str = "") -> int:
    walks = 0
    for label, weights in settings:
        out = args.out / "validation" / f"{scenario}-{label}{suffix}"
        done = _validated(weights, scenario, args, out) or _known(weights, scenario, args)
        walks += 0 if done else _trials(args, scenario)
    return walks


def _walks_to_run(args, scenarios: list[str]) -> int:
    """At most how many walks the run still has to do (each step's files read)."""
    others = len(OTHER_LABELS) if args.validate_others else 0
    cases = [(s, "", PAIR, _corners()) for s in scenarios]
    cases += [(s, extra.suffix, extra.names, []) for extra, s in _extras(args)]
    walks = 0
    for scenario, suffix, names, corners in cases:
        folder = args.out / "tuning" / (f"{scenario}-{suffix}" if suffix else scenario)
        tuning_walks, tuning = _tuning_walks(args, scenario, folder, names)
        walks += tuning_walks + _validation_walks(args, scenario, corners)
        if tuning is None:
            walks += (1 + others) * _trials(args, scenario)
        else:
            settings = _tuned_settings(tuning, args.validate_others)
            walks += _validation_walks(args, scenario, settings, suffix)
    return walks


def _estimate(args, scenarios: list[str]) -> str:
    """One line: the walks to run and about how long they take on ``args.workers``."""
    walks = _walks_to_run(args, scenarios)
    hours = walks * args.duration * WALL_PER_SIMULATED_SECOND / args.workers / 3600.0
    span = f"{hours:.1f} h" if hours >= 1.0 else f"{60.0 * hours:.0f} min"
    per_walk = args.duration * WALL_PER_SIMULATED_SECOND / args.workers
    return (
        f"{walks} walks of {args.duration:g} s to run (at most): about {span} of wall time "
        f"with {args.workers} worker{'' if args.workers == 1 else 's'}, at about "
        f"{per_walk:.0f} s per walk (2 workers on the default Drake controller: 11 s per 5 s "
        "walk)"
    )


# -- the report: what the files in OUT hold


def _read_json(path: pathlib.Path, what: str):
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        raise Unfinished(f"{_shown(path)} is missing: {what} has not run") from None
    except ValueError as error:
        raise Unfinished(f"{_shown(path)} is not JSON ({error}): {what} was cut short") from None


def _tuning(args, scenario: str, folder: pathlib.Path, names) -> dict:
    """What the finished tuning in ``folder`` found, read from its files.

    Returns the history (the journal's records), ``result`` (result.json), the
    tuned call (the confirmed one, or without a confirmation the surrogate
    rule's), the weights of a call (``weights(call)``) and the confirmation's
    candidates (None without one). Raises :class:`Unfinished` if the tuning has
    not run to its last call, was not confirmed as ``args`` asks, or ran with
    other settings.
    """
    what = f"the tuning of {scenario} in {_shown(folder)}"
    result = _read_json(folder / RESULT_NAME, what)
    disturbances = _disturbances(args, scenario)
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
            f"{_shown(out / 'validation.json')} is missing or not of the weights {weights}: "
            "the validation has not run"
        )
    return summary


def _entry(args, scenario: str, label: str, weights: dict | None, suffix: str = "") -> dict:
    """One setting of a case: its label, weights and validation (None: not run yet)."""
    out = args.out / "validation" / f"{scenario}-{label}{suffix}"
    summary = None if weights is None else _validated(weights, scenario, args, out)
    seconds = _recorded_time(out) if summary is not None else float("nan")
    return {"label": label, "weights": weights, "summary": summary, "seconds": seconds}


def _row(scenario: str, tuning: dict) -> dict:
    """The case's row of the table of tuned weights."""
    result, first, tuned = tuning["result"], tuning["history"][0], tuning["tuned"]
    return {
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
        # The K rollouts of the first call and of the tuned one, each with its disturbance.
        "initial_rollouts": first.get("disturbances", []),
        "tuned_rollouts": tuning["history"][tuned - 1].get("disturbances", []),
    }


def _time_validations(timings: dict, scenario: str, entries: list[dict]) -> None:
    """The wall times of the case's validations: the corners' and the tuned weights', the
    others' (``_others``)."""
    done = [e for e in entries if e["summary"] is not None]
    main = [e["seconds"] for e in done if e["label"] in (*CORNERS, "tuned")]
    others = [e["seconds"] for e in done if e["label"] not in (*CORNERS, "tuned")]
    if main:
        timings[f"validate_{scenario}"] = sum(main)
    if others:
        timings[f"validate_{scenario}_others"] = sum(others)


def _case(args, scenario: str, timings: dict) -> dict:
    """One case: its row of the tables (None: its tuning has not run, ``missing`` says
    why), its settings and their validations, and its steps' wall times."""
    entries = [_entry(args, scenario, label, weights) for label, weights in _corners()]
    case = {"scenario": scenario, "row": None, "missing": None, "validations": entries}
    folder = args.out / "tuning" / scenario
    try:
        tuning = _tuning(args, scenario, folder, PAIR)
    except Unfinished as error:
        entries.append(_entry(args, scenario, "tuned", None))
        case["missing"] = str(error)
        _time_validations(timings, scenario, entries)
        return case
    timings[f"tune_{scenario}"] = _recorded_time(folder)
    if tuning["confirmation"] is not None:
        timings[f"confirm_{scenario}"] = _recorded_time(folder / "confirmation")
    for label, weights in _tuned_settings(tuning, others=True):
        entry = _entry(args, scenario, label, weights)
        # The others are shown where they were validated (or asked for).
        if label == "tuned" or entry["summary"] is not None or args.validate_others:
            entries.append(entry)
    _time_validations(timings, scenario, entries)
    case["row"] = _row(scenario, tuning)
    return case


def _extra_case(args, extra: Extra, scenario: str, timings: dict) -> dict:
    """The extra tuning of ``scenario`` and its validations, as results.md shows them;
    raises :class:`Unfinished` where a step of it has not run."""
    folder = extra.folder(args.out, scenario)
    tuning = _tuning(args, scenario, folder, extra.names)
    validation = args.out / "validation"
    two_d = _read_json(validation / f"{scenario}-tuned" / "validation.json", "a validation")
    initial = _read_json(validation / f"{scenario}-initial" / "validation.json", "a validation")
    validated = {}
    for label, weights in _tuned_settings(tuning, others=True):
        out = validation / f"{scenario}-{label}{extra.suffix}"
        if label == "tuned" or _validated(weights, scenario, args, out) or args.validate_others:
            validated[label] = (weights, _validation(args, scenario, weights, out))
    timings[f"tune_{scenario}-{extra.suffix}"] = _recorded_time(folder)
    if tuning["confirmation"] is not None:
        timings[f"confirm_{scenario}-{extra.suffix}"] = _recorded_time(folder / "confirmation")
    timings[f"validate_{scenario}-{extra.suffix}"] = sum(
        _recorded_time(validation / f"{scenario}-{label}{extra.suffix}") for label in validated
    )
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
        "extra": extra,
        "scenario": scenario,
        "weights": weights,
        "tuned_cost": tuning["cost"](tuning["tuned"]),
        "tuned_call": tuning["tuned"],
        "settle": tuning["result"]["calls_to_settle"],
        "falls": sum(1 for r in tuning["history"] if r["fell"]),
        "summary": summary,
        "two_d": two_d,
        "initial": initial,
        "paired": _paired_with(summary, two_d, f"the {extra.label} tuned weights of {scenario}"),
        "others": others,
        "confirmation": tuning["confirmation"],
        "missing": None,
    }


def _paired_with(summary: dict, other: dict, what: str) -> dict:
    """The paired difference of two validations of a case (``summary`` minus ``other``);
    :class:`Unfinished` unless both ran on the same held-out draws, in the same order."""
    seeds = [[r.get("seed") for r in s["records"]] for s in (summary, other)]
    if seeds[0] != seeds[1]:
        raise Unfinished(f"{what} were validated on other draws than the 2-D ones")
    return paired_difference(summary["records"], other["records"], VALIDATION_SEED)


def _report(args, scenarios: list[str]) -> None:
    """Writes the page (and the trade-off figure) from the data in ``args.out``."""
    timings: dict[str, float] = {}
    cases = [_case(args, scenario, timings) for scenario in scenarios]
    extras = []
    for extra, scenario in _extras(args):
        try:
            extras.append(_extra_case(args, extra, scenario, timings))
        except Unfinished as error:
            extras.append({"extra": extra, "scenario": scenario, "missing": str(error)})
    tradeoff = _tradeoff_lines(args, cases)
    _write_results(args, cases, timings, extras, tradeoff)
    missing = [c["scenario"] for c in cases if c["row"] is None]
    missing += [
        f"{c['scenario']}-{e['label']}"
        for c in cases
        for e in c["validations"]
        if e["summary"] is None
    ]
    missing += [f"{e['scenario']}-{e['extra'].suffix}" for e in extras if e["missing"]]
    if missing:
        print(f"{NOT_RUN}: {', '.join(missing)}", flush=True)


# -- the goal and the trade-off


def goal_verdict(initial: dict, zero: dict, tuned: dict) -> tuple[bool, list[str]]:
    """Whether the tuned weights buy the robustness the corners span, and what they miss.

    The goal: ``tuned`` falls no more often than the better of the two corners
    (``initial``, (1000, 1000), and ``zero``, (0, 0)), strictly less often than
    the worse one, with a mean J below ``initial``'s. Each argument is a
    validation summary (``falls``, ``trials``, ``cost_mean``) on the same
    held-out draws.

    Returns:
        Whether it is met, and the conditions missed, in words.
    """
    rate = {k: s["falls"] / s["trials"] for k, s in (("i", initial), ("z", zero), ("t", tuned))}
    better, worse = min(rate["i"], rate["z"]), max(rate["i"], rate["z"])
    checks = [
        (rate["t"] <= better, f"a fall rate of at most the better corner's, {better:.2f}"),
        (rate["t"] < worse, f"a fall rate below the worse corner's, {worse:.2f}"),
        (
            tuned["cost_mean"] < initial["cost_mean"],
            f"a mean J below (1000, 1000)'s, {initial['cost_mean']:.2f}",
        ),
    ]
    missed = [text for ok, text in checks if not ok]
    return not missed, missed


def _falls(summary: dict) -> str:
    return (
        f"{summary['falls']} / {summary['trials']} fell ({summary['fall_rate']:.2f} "
        f"[{summary['fall_rate_ci95'][0]:.2f}, {summary['fall_rate_ci95'][1]:.2f}]), "
        f"mean J {summary['cost_mean']:.2f}"
    )


def _goal_line(case: dict) -> str:
    """The case's verdict, computed from its validations, with the numbers."""
    scenario = case["scenario"]
    by = {e["label"]: e for e in case["validations"] if e["summary"] is not None}
    name = f"- {CASE[scenario]} {scenario}:"
    missing = [label for label in (*CORNERS, "tuned") if label not in by]
    if missing:
        return f"{name} {NOT_RUN} (no validation of {', '.join(missing)})."
    s = {label: by[label]["summary"] for label in (*CORNERS, "tuned")}
    met, missed = goal_verdict(s["initial"], s["zero"], s["tuned"])
    line = (
        f"{name} **{'met' if met else 'not met'}**. Tuned {_values(by['tuned']['weights'])}: "
        f"{_falls(s['tuned'])}; (1000, 1000): {_falls(s['initial'])}; (0, 0): "
        f"{_falls(s['zero'])}."
    )
    return line + (f" Missed: {'; '.join(missed)}." if missed else "")


def _read_fall_maps(args) -> tuple[dict | None, str]:
    """The fall-rate maps of ``--fall-maps`` if they are of the validation's draws, and
    else why not."""
    shown = _shown(args.fall_maps)
    try:
        maps = json.loads(args.fall_maps.read_text())
    except (OSError, ValueError):
        return None, f"no fall-rate maps ({shown} missing or unreadable)"
    if maps.get("seed") != VALIDATION_SEED or maps.get("duration") != args.duration:
        return None, f"the fall-rate maps in {shown} are of other draws or another duration"
    if maps.get("config") is not None or maps.get("overrides"):
        return None, f"the fall-rate maps in {shown} ran on another configuration"
    return maps, ""


def _map_cells(
    maps: dict | None, why: str, scenario: str, points: list[dict]
) -> tuple[list[dict], str]:
    """The cells of ``scenario``'s map at strength 1, and what they are (or why there are none).

    A map whose walks ran on another walk or scenario than a validated point's
    (their SHA-256: the case recalibrated between them) is not shown beside them.
    """
    if maps is None:
        return [], why
    at_one = ((maps.get("maps") or {}).get(scenario) or {}).get("1") or {}
    cells = at_one.get("cells") or []
    if not cells:
        return [], "no fall-rate map of this case yet"
    if any(p.get("experiment_sha256") != at_one.get("experiment_sha256") for p in points):
        return [], "map not shown: its walks and these validations ran on other configurations"
    # The map's own count (the draws all its cells have), else the file's.
    draws = at_one.get("draws", maps.get("draws"))
    return cells, f"{draws} held-out draw{'' if draws == 1 else 's'} each"


def _tradeoff_lines(args, cases: list[dict]) -> list[str]:
    """Writes OUT/tradeoff.png (one panel per disturbed case); the page's lines on it."""
    disturbed = [c for c in cases if _has_disturbance(c["scenario"])]
    if not disturbed:
        return []
    maps, why = _read_fall_maps(args)
    panels, lines = [], []
    for case in disturbed:
        scenario = case["scenario"]
        points = [
            {"label": e["label"], **e["weights"], **e["summary"]}
            for e in case["validations"]
            if e["summary"] is not None and e["label"] in (*CORNERS, "tuned")
        ]
        cells, note = _map_cells(maps, why, scenario, points)
        panels.append(
            {"title": f"{CASE[scenario]} {scenario}", "cells": cells, "map_note": note}
            | {"points": points}
        )
        order = [*CORNERS, "tuned"]
        shown = [label for label in order if label in {p["label"] for p in points}]
        absent = [label for label in order if label not in shown]
        parts = [f"the map's {len(cells)} settings at {note}" if cells else note]
        parts += [f"validated: {', '.join(shown)}"] if shown else []
        parts += [f"{NOT_RUN}: {', '.join(absent)}"] if absent else []
        lines.append(f"- {CASE[scenario]} {scenario}: {'; '.join(parts)}.")
    plot_tradeoff(panels, args.out / TRADEOFF_NAME, title="Held-out fall rate against mean J")
    return [*lines, "", f"![trade-off]({_link(args, args.out / TRADEOFF_NAME)})"]


def _weights_text(weights: dict) -> str:
    """``weights`` as the page's tables name them: "beta 400.1, gamma 1.7"."""
    return ", ".join(f"{name} {value:.1f}" for name, value in weights.items())


def _extra_settings(two_d: dict, section: dict) -> list[tuple]:
    """The rows of an extra tuning's table: (1000, 1000), the 2-D and the extra tuned
    weights, and the extra tuning's other validated settings."""
    label = section["extra"].label
    settings = [
        ("(1000, 1000)", "beta = gamma = 1000", None, None, None, section["initial"]),
        (
            "2-D tuned",
            _weights_text(two_d["tuned"]),
            f"{two_d['tuned_cost']:.2f} ({two_d['tuned_call']})",
            two_d["settle"],
            two_d["falls"],
            section["two_d"],
        ),
        (
            f"{label} tuned",
            _weights_text(section["weights"]),
            f"{section['tuned_cost']:.2f} ({section['tuned_call']})",
            section["settle"],
            section["falls"],
            section["summary"],
        ),
    ]
    for b in section["others"]:
        settings.append(
            (
                f"{label} {b['label'].replace('-', ' ')}",
                _weights_text(b["weights"]),
                f"{b['cost']:.2f} ({b['call']})",
                None,
                None,
                b["summary"],
            )
        )
    return settings


def _extra_lines(args, rows, section: dict) -> list[str]:
    """The section of results.md on an extra tuning of a case (:class:`Extra`)."""
    extra, scenario = section["extra"], section["scenario"]
    head = ["", f"## {extra.heading}", ""]
    if section["missing"]:
        return [*head, f"Case {CASE[scenario]} {scenario}: {NOT_RUN} ({section['missing']})."]
    two_d = next(r for r in rows if r["scenario"] == scenario)
    paired = section["paired"]
    lines = [
        *head,
        f"Case {CASE[scenario]} {scenario} tuned again over ({', '.join(extra.names)}), "
        f"each in [0, 1000] ({extra.meaning}), "
        f"with the same {args.calls} calls, disturbances and seed as its 2-D tuning, and "
        "validated on the same held-out disturbances.",
        "",
        "| weights | tuned values | J there (call) | calls to settle | falls among "
        "the calls | falls / trials | fall rate (95%) | mean J (95%) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for label, values, best, settle, falls, s in _extra_settings(two_d, section):
        lines.append(
            f"| {label} | {values} | {best or '-'} | {'-' if settle is None else settle} | "
            f"{'-' if falls is None else f'{falls} of {args.calls}'} | "
            f"{s['falls']} / {s['trials']} | {s['fall_rate']:.2f} "
            f"[{s['fall_rate_ci95'][0]:.2f}, {s['fall_rate_ci95'][1]:.2f}] | "
            f"{s['cost_mean']:.2f} [{s['cost_mean_ci95'][0]:.2f}, {s['cost_mean_ci95'][1]:.2f}] |"
        )
    low, high = paired["cost_difference_ci95"]
    lines += [
        "",
        f"Paired on the same held-out disturbances, {extra.label} minus 2-D tuned: mean J "
        f"difference {paired['cost_difference_mean']:.2f} (95% bootstrap interval "
        f"[{low:.2f}, {high:.2f}]); trials where only the {extra.label} weights fell: "
        f"{paired['falls_only_these']}, only the 2-D ones: {paired['falls_only_other']}, "
        f"both: {paired['falls_both']}.",
        "",
        f"![{scenario} {extra.label}]"
        f"({_figure(args, f'{scenario}-{extra.suffix}', CONVERGENCE_NAME)})",
    ]
    return lines


def _paired_lines(cases: list[dict]) -> list[str]:
    """Each case's settings against (1000, 1000), paired by trial."""
    lines = [
        "",
        "Paired on the same held-out disturbances, against (1000, 1000) "
        "(a negative difference: lower J than the initial weights):",
        "",
        "| case | weights | mean J difference (95%) | trials where only these fell | "
        "only (1000, 1000) fell | both fell |",
        "|---|---|---|---|---|---|",
    ]
    for case in cases:
        scenario = case["scenario"]
        done = {e["label"]: e["summary"] for e in case["validations"] if e["summary"] is not None}
        if "initial" not in done:
            continue
        for label, s in done.items():
            if label == "initial" or s["trials"] < 2:
                continue
            paired = paired_difference(s["records"], done["initial"]["records"], VALIDATION_SEED)
            low, high = paired["cost_difference_ci95"]
            lines.append(
                f"| {CASE[scenario]} {scenario} | {label} | "
                f"{paired['cost_difference_mean']:.2f} [{low:.2f}, {high:.2f}] | "
                f"{paired['falls_only_these']} | {paired['falls_only_other']} | "
                f"{paired['falls_both']} |"
            )
    return lines


def _confirmation_lines(args, rows, extras: list[dict]) -> list[str]:
    """The candidates of every confirmed tuning and their scores on the fresh disturbances."""
    tables = [
        (r["scenario"], "", r["confirmation"], r["tuned_call"]) for r in rows if r["confirmation"]
    ]
    tables += [
        (e["scenario"], f" {e['extra'].label}", e["confirmation"], e["tuned_call"])
        for e in extras
        if not e["missing"] and e["confirmation"]
    ]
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
    for scenario, suffix, scores, chosen in tables:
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


# -- the page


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


def _link(args, path: pathlib.Path) -> str:
    """The link from the page to a file in OUT."""
    return os.path.relpath(path, _page(args).resolve().parent)


def _figure(args, folder: str, name: str) -> str:
    """The link from the page to a tuning's figure in OUT."""
    return _link(args, args.out / "tuning" / folder / name)


def _hand_written(page: pathlib.Path) -> list[str]:
    """The page's part written by hand: from the line :data:`HAND_WRITTEN` on (or none)."""
    if not page.is_file():
        return []
    text = page.read_text()
    start = text.find(HAND_WRITTEN)
    return [] if start < 0 else ["", text[start:].rstrip()]


def _command(args) -> str:
    return (
        "python examples/reproduce_paper.py "
        f"--scenarios {','.join(args.scenarios)} "
        f"--calls {args.calls} --trials {args.trials} --disturbances {args.disturbances} "
        f"--draws {args.draws} --confirm {args.confirm} --confirm-trials {args.confirm_trials} "
        + ("--validate-others " if args.validate_others else "")
        + f"--split-case '{args.split_case}' --delta-case '{args.delta_case}' "
        f"--duration {args.duration:g} "
        f"--workers {args.workers} --seed {args.seed} --out {_shown(args.out)}"
    )


def _intro_lines(args) -> list[str]:
    out = _shown(args.out)
    return [
        "# The paper's four cases and a model error, reproduced",
        "",
        f"The run behind this page: `{_command(args)}` on this project's 2-core machine. Its "
        f"journals, confirmations, validations and figures are in `{out}/`; the same "
        "command with `--report-only` writes this page again from them without a "
        "simulation (without it, the command resumes them while the walk and each step's "
        "scenario are the ones they were made with, whose SHA-256 each `run.json` holds). "
        f'A step that has not run is shown as "{NOT_RUN}". The steps\' wall times are at '
        "the end.",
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
    ]


def _tuned_lines(args, cases: list[dict]) -> list[str]:
    """The table of the tuned weights beside the paper's."""
    lines = [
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
            "minimum) are shown as well where they were validated and are other calls "
            "(`recommended`, `best-observed`)."
            if args.confirm
            else "The tuned weights are the tuner's recommendation: of the calls without a "
            "fall, the one where the surrogate's mean J is lowest (docs/tuning.md)."
        ),
        "",
        "| case | paper beta, gamma | tuned beta, gamma | paper: calls to settle | "
        "calls to settle | J at (1000, 1000) | J at the tuned weights (call) | lowest J seen "
        "(call) | falls among the calls |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for case in cases:
        s, r = case["scenario"], case["row"]
        p = PAPER.get(s, {"beta": None, "gamma": None, "settle": "-"})
        paper = "-" if p["beta"] is None else f"{p['beta']:g}, {p['gamma']:g}"
        if r is None:
            lines.append(
                f"| {CASE[s]} {s} | {paper} | {NOT_RUN} | {p['settle']} | - | - | - | - | - |"
            )
            continue
        t = r["tuned"]
        lines.append(
            f"| {CASE[s]} {s} | {paper} | {t['beta']:.1f}, {t['gamma']:.1f} | {p['settle']} | "
            f"{r['settle']} | {r['initial_cost']:.2f}{' (fell)' if r['initial_fell'] else ''} | "
            f"{r['tuned_cost']:.2f} ({r['tuned_call']}) | "
            f"{r['best_cost']:.2f} ({r['best_call']}) | {r['falls']} of {args.calls} |"
        )
    missing = [c for c in cases if c["row"] is None]
    if missing:
        lines += ["", *[f"{CASE[c['scenario']]} {c['scenario']}: {c['missing']}." for c in missing]]
    return lines


def _validation_lines(args, cases: list[dict]) -> list[str]:
    """The table of every validated setting on the held-out disturbances."""
    lines = [
        "",
        "## Validation on held-out randomised disturbances",
        "",
        f"{args.trials} trials per setting, the same disturbances for every setting of a case, "
        f"drawn with seeds of the held-out stream of {VALIDATION_SEED} (disjoint from the "
        "tuning's disturbance seeds): the corners (1000, 1000) (`initial`, the paper's start) "
        "and (0, 0) (`zero`), and the tuned weights. Ranges:",
        "",
        *[
            f"- {CASE[c['scenario']]} {c['scenario']}: {_describe(c['scenario'], args.out)}"
            for c in cases
        ],
        "",
        "| case | weights | beta, gamma | falls / trials | fall rate (95%) | mean J (95%) "
        "| std J |",
        "|---|---|---|---|---|---|---|",
    ]
    for case in cases:
        name = f"{CASE[case['scenario']]} {case['scenario']}"
        for e in case["validations"]:
            w, s = e["weights"], e["summary"]
            values = "-" if w is None else f"{w['beta']:.1f}, {w['gamma']:.1f}"
            if s is None:
                lines.append(f"| {name} | {e['label']} | {values} | {NOT_RUN} | - | - | - |")
                continue
            lines.append(
                f"| {name} | {e['label']} | {values} | {s['falls']} / {s['trials']} | "
                f"{s['fall_rate']:.2f} [{s['fall_rate_ci95'][0]:.2f}, "
                f"{s['fall_rate_ci95'][1]:.2f}] | {s['cost_mean']:.2f} "
                f"[{s['cost_mean_ci95'][0]:.2f}, {s['cost_mean_ci95'][1]:.2f}] | "
                f"{s['cost_std']:.2f} |"
            )
    return lines


def _goal_lines(cases: list[dict], tradeoff: list[str]) -> list[str]:
    """The goal's verdict per disturbed case, and the trade-off figure."""
    disturbed = [c for c in cases if _has_disturbance(c["scenario"])]
    if not disturbed:
        return []
    return [
        "",
        "## The goal: the tuned weights buy the robustness the corners span",
        "",
        "In every disturbed case, on the same held-out draws, the tuned weights fall no more "
        "often than the better of the two corners (1000, 1000) and (0, 0), strictly less "
        "often than the worse one, with a mean J below (1000, 1000)'s. Computed from the "
        "validations above:",
        "",
        *[_goal_line(c) for c in disturbed],
        "",
        "## The trade-off",
        "",
        *TRADEOFF_CAPTION,
        "",
        *tradeoff,
    ]


def _push_words(push: dict) -> str:
    """A push as the draws table shows it: start, size and direction in the ground plane."""
    fx, fy = push["force"][0], push["force"][1]
    angle = math.degrees(math.atan2(fy, fx))
    return f"{push['start']:.2f} s, {math.hypot(fx, fy):.0f} N, {angle:.0f} deg"


def _model_error_words(errors: dict) -> str:
    """A draw's model errors in short (docs/scenarios.md has every field)."""
    return (
        f"payload {errors['payload_mass']:.2f} kg, delay {errors['actuation_delay'] * 1e3:.0f} "
        f"ms, damping {errors['joint_damping']:.2f} N m s/rad, friction "
        f"{errors['coulomb_friction']:.2f} N m, torque noise {errors['torque_noise']:.2f} N m"
    )


def _rollout_cost(rollout: dict) -> str:
    return f"{rollout['cost']:.1f}" + (" (fell)" if rollout["fell"] else "")


def _draws_lines(args, cases: list[dict]) -> list[str]:
    """The K disturbances each randomised tuning scored every call on, from its journal,
    with the J of (1000, 1000) and of the tuned weights under each."""
    tables = [
        c
        for c in cases
        if c["row"] is not None and args.disturbances > 1 and _has_disturbance(c["scenario"])
        # An evaluator that records no disturbance (a stand-in) has no table.
        and c["row"]["initial_rollouts"]
        and all("disturbance" in r for r in c["row"]["initial_rollouts"])
    ]  # fmt: skip
    if not tables:
        return []
    lines = [
        "",
        f"## The {args.disturbances} disturbances of each tuning",
        "",
        "Every call of a case's tuning met these, in this order (draw 0 is the joint worst "
        "corner under the corner design); J under each at (1000, 1000) and at the tuned "
        "weights, from the journal.",
    ]
    for case in tables:
        row = case["row"]
        first, tuned = row["initial_rollouts"], row["tuned_rollouts"]
        disturbances = [r["disturbance"] for r in first]
        pushes = max(len(d["pushes"]) for d in disturbances)
        errors = any("model_errors" in d for d in disturbances)
        head = ["draw", "friction"] + [f"push {k + 1}: start, size, direction" for k in
                                       range(pushes)]  # fmt: skip
        head += ["model errors"] if errors else []
        head += ["J at (1000, 1000)", "J at the tuned weights"]
        lines += [
            "",
            f"{CASE[case['scenario']]} {case['scenario']}, tuned "
            f"{_values({k: v for k, v in row['tuned'].items() if k != 'alpha'})}:",
            "",
            "| " + " | ".join(head) + " |",
            "|" + "---|" * len(head),
        ]
        for k, (a, t) in enumerate(zip(first, tuned, strict=True)):
            d = a["disturbance"]
            cells = [str(k), f"{d['friction']:g}"]
            cells += [_push_words(p) for p in d["pushes"]] + ["-"] * (pushes - len(d["pushes"]))
            if errors:
                cells.append(_model_error_words(d["model_errors"]) if "model_errors" in d else "-")
            cells += [_rollout_cost(a), _rollout_cost(t)]
            lines.append("| " + " | ".join(cells) + " |")
    return lines


def _tuning_figure_lines(args, cases: list[dict]) -> list[str]:
    lines = []
    for heading, caption, name in (
        ("Convergence", CONVERGENCE_CAPTION, CONVERGENCE_NAME),
        ("Surrogates", SURROGATE_CAPTION, SURROGATE_NAME),
    ):
        lines += ["", f"## {heading}", "", *caption, ""]
        for case in cases:
            s = case["scenario"]
            if case["row"] is None:
                lines.append(f"{CASE[s]} {s}: {NOT_RUN}.")
            else:
                lines.append(f"![{s}]({_figure(args, s, name)})")
    return lines


def _wall_time_lines(timings: dict, extras: list[dict]) -> list[str]:
    lines = [
        "",
        "## Wall time",
        "",
        "Of the run that did each step's evaluations (2 workers on this 2-core machine).",
        "",
        "| step | minutes |",
        "|---|---|",
    ]
    lines += [f"| {name} | {seconds / 60:.1f} |" for name, seconds in timings.items()]

    def total(keep) -> float:
        return sum(v for k, v in timings.items() if keep(k) and math.isfinite(v)) / 60

    extra_keys = tuple(f"-{extra.suffix}" for extra in EXTRAS)
    cases = total(lambda k: not k.endswith(extra_keys))
    others = total(lambda k: k.endswith("_others"))
    confirmations = total(lambda k: k.startswith("confirm_") and not k.endswith(extra_keys))
    extra_times = []
    for e in extras:
        key = f"-{e['extra'].suffix}"
        done = f"validated: {total(lambda k, key=key: k.endswith(key)):.1f} min"
        extra_times.append(f"; the {e['extra'].words} tuning, {NOT_RUN if e['missing'] else done}")
    return lines + [
        "",
        f"The cases' tunings and validations: {cases:.1f} min of wall time"
        + "".join(extra_times)
        + ".",
        f"Of the cases' time, the confirmations took {confirmations:.1f} min and the "
        f"validations of the recommendation and the lowest J seen (`_others`) "
        f"{others:.1f} min; the tunings with the validations of the corners and the "
        f"tuned weights alone: {cases - confirmations - others:.1f} min.",
    ]


def _write_results(args, cases, timings, extras: list[dict], tradeoff) -> None:
    rows = [c["row"] for c in cases if c["row"] is not None]
    tuned = {r["scenario"] for r in rows}
    extras = [
        e
        if e["missing"] or e["scenario"] in tuned
        else {**e, "missing": "its 2-D tuning has not run"}
        for e in extras
    ]
    lines = _intro_lines(args) + _tuned_lines(args, cases) + _validation_lines(args, cases)
    lines += _paired_lines(cases)
    lines += _goal_lines(cases, tradeoff)
    lines += _draws_lines(args, cases)
    lines += _confirmation_lines(args, rows, extras)
    for extra in extras:
        lines += _extra_lines(args, rows, extra)
    lines += _tuning_figure_lines(args, cases)
    lines += _wall_time_lines(timings, extras)
    page = _page(args)
    lines += _hand_written(page)
    page.write_text("\n".join(lines) + "\n")
    print(f"wrote {page}", flush=True)


def _parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog=PROG, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    add = parser.add_argument
    add("--scenarios", default=",".join(DEFAULT_SCENARIOS), help="comma-separated")
    add("--calls", type=int, default=30, help="tuning calls per scenario")
    add("--trials", type=int, default=DEFAULT_TRIALS, help="validation trials per setting")
    add("--disturbances", type=int, default=6, help="disturbances per tuning call (K)")
    add(
        "--draws",
        choices=DISTURBANCE_DRAWS,
        default="corner",
        help="how the K disturbances are drawn (default: corner, a Latin hypercube over the "
        "ranges with each quantity's K values evenly spaced from one end to the other, push "
        "directions evenly around the circle, and draw 0 at the lowest friction with the "
        "strongest pushes)",
    )
    add(
        "--split-case",
        default="",
        help="also tune this case's four split weights and validate them ('': none)",
    )
    add(
        "--delta-case",
        default=None,
        help="also tune (beta, gamma, delta) on this case and validate the result on the "
        f"held-out draws of its 2-D tuning (default: {DEFAULT_DELTA_CASE}, where --scenarios "
        "has it; '': none)",
    )
    add(
        "--confirm",
        type=int,
        default=3,
        help="walking calls of lowest surrogate mean to confirm on fresh disturbances, with "
        "the lowest J seen (0: validate the tuner's recommendation as the tuned weights)",
    )
    add("--confirm-trials", type=int, default=8, help="fresh disturbances per candidate")
    add(
        "--validate-others",
        action="store_true",
        help="also validate the recommendation and the lowest J seen where they are other "
        "calls (20 walks each)",
    )
    add("--duration", type=float, default=5.0, help="simulated time, s")
    add("--workers", type=int, default=2)
    add("--seed", type=int, default=0)
    add(
        "--out",
        type=pathlib.Path,
        default=REPOSITORY_OUT,
        help="the reproduction's folder (default: docs/reproduction, the repository's run)",
    )
    add(
        "--page",
        type=pathlib.Path,
        default=None,
        help="the page to write (default: docs/results.md for docs/reproduction, else "
        "OUT/results.md)",
    )
    add(
        "--fall-maps",
        type=pathlib.Path,
        default=REPOSITORY_FALL_MAPS,
        help="the fall-rate maps of examples/fall_maps.py (fall_maps.json) for the trade-off",
    )
    add(
        "--report-only",
        action="store_true",
        help="write the page from the data in OUT, simulating nothing; a step not run is "
        f"shown as '{NOT_RUN}'",
    )
    return parser


def _checked(parser: argparse.ArgumentParser, args: argparse.Namespace) -> argparse.Namespace:
    args.scenarios = [s for s in args.scenarios.split(",") if s]
    for s in args.scenarios:
        if s not in CASE:
            parser.error(f"unknown scenario '{s}'; valid: {list(CASE)}")
    if not args.scenarios:
        parser.error("--scenarios must name at least one case")
    if min(args.calls, args.trials, args.workers, args.disturbances) < 1 or args.duration <= 0:
        parser.error("--calls, --trials, --workers, --disturbances must be >= 1 and --duration > 0")
    if args.confirm < 0 or args.confirm_trials < 1:
        parser.error("--confirm must be >= 0 and --confirm-trials >= 1")
    if args.delta_case is None:
        args.delta_case = DEFAULT_DELTA_CASE if DEFAULT_DELTA_CASE in args.scenarios else ""
    for extra, case in _extras(args):
        option = "--" + extra.option.replace("_", "-")
        if case not in CASE:
            parser.error(f"{option}: unknown case '{case}'; valid: {list(CASE)}")
        if case not in args.scenarios:
            parser.error(f"{option} '{case}' must be one of --scenarios {args.scenarios}")
        if not _has_disturbance(case):
            parser.error(f"{option} '{case}' randomises nothing: no held-out draws to compare on")
    return args


def main() -> None:
    """Parses the options, runs what is not finished in OUT, and writes the page.

    An error of the run (a refused resume, a failed rollout: any RwalkError)
    is one line on stderr and exit status 1.
    """
    parser = _parser()
    args = _checked(parser, parser.parse_args())
    try:
        if not args.report_only:
            _run(args, args.scenarios)
        _report(args, args.scenarios)
    except (RwalkError, Unfinished) as error:
        message = " ".join(str(error).split())
        print(f"{PROG}: error: {message}", file=sys.stderr)
        sys.exit(1)


if __name__ == "__main__":
    from rwalk_drake.common.runtime import configure_process

    configure_process()  # One BLAS thread, as the rwalk command line runs.
    main()
