"""examples/reproduce_paper.py: the page from the committed reproduction, a small run on a
cheap evaluator, its goal and trade-off, its resume, estimate and errors."""

import argparse
import functools
import json
import re
import shutil
import sys

import pytest

import tests.support.tuning_evaluators as evaluators
from rwalk_drake.tuning.executors import InlineExecutor
from rwalk_drake.tuning.robustness import measure_robustness, paired_difference
from rwalk_drake.tuning.tuner import tune
from tests.support.examples import load_example
from tests.support.paths import ROOT

REPRODUCTION = ROOT / "docs" / "reproduction"
PAGE = ROOT / "docs" / "results.md"
#: The committed reproduction runs the script's default design (K = 6, the (0, 0)
#: corner, model_error, the three-weight push tuning), resumed over sittings.
COMMITTED_DESIGN: tuple[str, ...] = ()
#: The disturbed cases, in the trade-off's order.
DISTURBED = {"push": "(b)", "friction": "(c)", "push_friction": "(d)", "model_error": "(e)"}


def _reproduce_paper_module():
    return load_example("reproduce_paper")


def _main(module, monkeypatch, *argv: str) -> None:
    monkeypatch.setattr(sys, "argv", ["reproduce_paper.py", *argv])
    module.main()


class _Simulated(Exception):
    pass


def _no_simulation(*args, **kwargs):
    raise _Simulated


IMAGE = re.compile(r"^!\[[^]]*\]\(([^)]+)\)$")


def test_the_page_is_what_the_committed_reproduction_gives(tmp_path, monkeypatch):
    """--report-only rewrites docs/results.md from docs/reproduction alone, figures included;
    each disturbed case's goal is judged exactly when its three validations are there, and
    the trade-off shows the validated settings of each case."""
    module = _reproduce_paper_module()
    monkeypatch.setattr(module, "measure_robustness", _no_simulation)
    monkeypatch.setattr(module, "tune", _no_simulation)
    drawn = []  # the trade-off's panels, not written over the committed figure
    monkeypatch.setattr(module, "plot_tradeoff", lambda panels, path, **_: drawn.append(panels))
    page = tmp_path / "results.md"
    shutil.copy(PAGE, page)  # its hand-written part is kept
    _main(module, monkeypatch, "--report-only", "--page", str(page), *COMMITTED_DESIGN)
    written, committed = page.read_text().splitlines(), PAGE.read_text().splitlines()
    assert len(written) == len(committed)
    figures = 0
    for new, old in zip(written, committed, strict=True):
        if IMAGE.match(new):  # the same figure, linked from the other folder
            figures += 1
            target = (page.parent / IMAGE.match(new)[1]).resolve()
            assert target == (PAGE.parent / IMAGE.match(old)[1]).resolve()
            assert target.is_file() and target.is_relative_to(REPRODUCTION)
        else:
            assert new == old
    assert figures >= 1
    assert module.HAND_WRITTEN in written
    (panels,) = drawn
    assert [p["title"] for p in panels] == [f"{c} {s}" for s, c in DISTURBED.items()]
    text = "\n".join(written)
    goals = text.split("## The goal")[1].split("\n## ")[0].splitlines()
    for (scenario, case), panel in zip(DISTURBED.items(), panels, strict=True):
        shown = {p["label"] for p in panel["points"]}
        validated = {
            label
            for label in ("initial", "zero", "tuned")
            if (REPRODUCTION / "validation" / f"{scenario}-{label}" / "validation.json").is_file()
        }
        assert shown <= validated
        (goal,) = [line for line in goals if line.startswith(f"- {case} {scenario}:")]
        if shown == {"initial", "zero", "tuned"}:
            assert "**met**" in goal or "**not met**" in goal
        else:
            assert "not run yet (no validation of" in goal
    assert "## Three weights: the step-margin cost" in text


def test_report_only_shows_the_steps_that_have_not_run(tmp_path, monkeypatch, capsys):
    module = _reproduce_paper_module()
    monkeypatch.setattr(module, "plot_tradeoff", lambda *args, **kwargs: None)
    out = tmp_path / "reproduction"
    shutil.copytree(REPRODUCTION / "tuning" / "none", out / "tuning" / "none")
    _main(module, monkeypatch, "--report-only", "--out", str(out), "--scenarios", "none,push")
    page = (out / "results.md").read_text()
    assert "| (a) none | 0, 0 | 0.0, 0.0 |" in page  # the tuning that ran
    assert "| (a) none | initial | 1000.0, 1000.0 | not run yet |" in page
    assert "| (b) push | 400.11, 1.71 | not run yet |" in page
    assert f"{out / 'tuning' / 'push' / 'result.json'} is missing" in page
    assert "- (b) push: not run yet (no validation of initial, zero, tuned)." in page
    assert "not run yet: push, none-initial" in capsys.readouterr().out
    # The same journal read as a tuning of other settings: not run yet either.
    _main(module, monkeypatch, "--report-only", "--out", str(out), "--scenarios", "none",
          "--calls", "20")  # fmt: skip
    assert "has calls = 30, not 20" in (out / "results.md").read_text()


def _summary(falls: int, cost: float, trials: int = 20) -> dict:
    return {"falls": falls, "trials": trials, "cost_mean": cost}


@pytest.mark.parametrize(
    ("initial", "zero", "tuned", "met", "missed"),
    [
        ((0, 56.0), (6, 150.0), (0, 9.0), True, []),
        ((2, 56.0), (6, 150.0), (2, 30.0), True, []),  # as often as the better corner
        ((2, 56.0), (6, 150.0), (3, 30.0), False, ["at most the better corner's, 0.10"]),
        ((0, 56.0), (0, 7.0), (0, 9.0), False, ["below the worse corner's, 0.00"]),
        ((0, 56.0), (6, 150.0), (0, 57.0), False, ["mean J below (1000, 1000)'s, 56.00"]),
        ((6, 200.0), (0, 8.0), (0, 9.0), True, []),  # (0, 0) the better corner
    ],
)
def test_the_goal_is_no_more_falls_than_the_better_corner_fewer_than_the_worse_lower_j(
    initial, zero, tuned, met, missed
):
    module = _reproduce_paper_module()
    verdict, said = module.goal_verdict(_summary(*initial), _summary(*zero), _summary(*tuned))
    assert verdict is met
    assert len(said) == len(missed)
    for words, expected in zip(said, missed, strict=True):
        assert expected in words


def _cheap(module, monkeypatch, counter: list) -> None:
    """The run's tunings and validations on :func:`evaluators.margin_trial`, in this
    process; ``counter`` gets one entry per validation simulated."""

    def measured(*args, **kwargs):
        counter.append(args[1])
        return measure_robustness(*args, evaluator=evaluators.margin_trial, progress=None,
                                  **kwargs)  # fmt: skip

    monkeypatch.setattr(module, "measure_robustness", measured)
    monkeypatch.setattr(
        module, "tune", functools.partial(tune, evaluator=evaluators.margin_trial,
                                          executor=InlineExecutor(), plots=False, progress=None)
    )  # fmt: skip


SMALL = (
    *("--scenarios", "none,push", "--calls", "3", "--trials", "4", "--disturbances", "2"),
    *("--confirm", "1", "--confirm-trials", "2", "--duration", "1", "--workers", "1"),
)


def _fall_maps(path, sha256: str) -> None:
    """A map of push at strength 1 on the validation's draws (two cells with 4 of the 8
    draws asked: a map being extended counts the draws all its cells have), whose walks
    ran on the walk and scenario of SHA-256 ``sha256``."""
    cells = [
        {"beta": b, "gamma": 0.0, "falls": f, "draws": 4, "fall_rate": f / 4,
         "fall_rate_ci95": [0.0, 1.0], "cost_mean": c}
        for b, f, c in ((0.0, 3, 455.0), (1000.0, 0, 55.0))
    ]  # fmt: skip
    maps = {
        "seed": 1000,
        "duration": 1.0,
        "draws": 8,
        "config": None,
        "overrides": [],
        "maps": {"push": {"1": {"draws": 4, "cells": cells, "experiment_sha256": sha256}}},
    }
    path.write_text(json.dumps(maps))


@pytest.mark.filterwarnings("ignore:scenario 'none' has no disturbance to randomise")
def test_a_small_run_validates_the_corners_and_the_tuned_weights_and_judges_the_goal(
    tmp_path, monkeypatch, capsys
):
    module = _reproduce_paper_module()
    validations: list[str] = []
    _cheap(module, monkeypatch, validations)
    drawn = []
    monkeypatch.setattr(module, "plot_tradeoff", lambda panels, path, **_: drawn.append(panels))
    out, maps = tmp_path / "r", tmp_path / "fall_maps.json"
    _fall_maps(maps, module._scenario_sha256("push"))
    two_d = (*SMALL, "--delta-case", "")
    _main(module, monkeypatch, *two_d, "--out", str(out), "--fall-maps", str(maps))
    said = capsys.readouterr().out
    # none: 3 calls of 1 walk, 3 settings of 1 trial; push: 3 calls of 2 walks, 2
    # candidates on 2 fresh draws, 3 settings of 4 trials.
    assert "28 walks of 1 s to run (at most): about 2 min of wall time with 1 worker" in said
    labels = sorted(p.name for p in (out / "validation").iterdir())
    assert labels == [f"{s}-{label}" for s in ("none", "push") for label in
                      ("initial", "tuned", "zero")]  # fmt: skip
    read = {p.name: json.loads((p / "validation.json").read_text())
            for p in (out / "validation").iterdir()}  # fmt: skip
    assert read["push-initial"]["falls"] == 0 and read["push-zero"]["falls"] > 0
    met, _ = module.goal_verdict(read["push-initial"], read["push-zero"], read["push-tuned"])
    page = (out / "results.md").read_text()
    verdict = re.search(r"^- \(b\) push: \*\*(met|not met)\*\*\. Tuned .*$", page, re.M)
    assert verdict[1] == ("met" if met else "not met")
    zero = read["push-zero"]
    assert f"(0, 0): {zero['falls']} / 4 fell ({zero['fall_rate']:.2f}" in verdict[0]
    assert "(a) none:" not in page.split("## The goal")[1].split("## The trade-off")[0]
    (panels,) = drawn
    (push,) = panels
    assert [c["beta"] for c in push["cells"]] == [0.0, 1000.0]
    assert push["map_note"] == "4 held-out draws each"
    assert [p["label"] for p in push["points"]] == ["initial", "zero", "tuned"]
    assert push["points"][1]["falls"] == zero["falls"]
    assert "- (b) push: the map's 2 settings at 4 held-out draws each; validated: " in page
    # Resumed on the finished folder: nothing is simulated again.
    count, logs = len(validations), sorted((out / "tuning").glob("*/*.jsonl"))
    lines = [p.read_text() for p in logs]
    _main(module, monkeypatch, *two_d, "--out", str(out), "--fall-maps", str(maps))
    assert "0 walks of 1 s to run" in capsys.readouterr().out
    assert len(validations) == count and [p.read_text() for p in logs] == lines
    # A map of the case at other ranges (recalibrated since) is not drawn beside them.
    _fall_maps(maps, "0" * 64)
    _main(module, monkeypatch, *two_d, "--out", str(out), "--fall-maps", str(maps))
    push = drawn[-1][0]
    assert push["cells"] == [] and push["map_note"] == (
        "map not shown: its walks and these validations ran on other configurations"
    )


def test_a_refused_resume_is_one_line_and_a_non_zero_exit(tmp_path, monkeypatch, capsys):
    module = _reproduce_paper_module()
    _cheap(module, monkeypatch, [])
    monkeypatch.setattr(module, "plot_tradeoff", lambda *args, **kwargs: None)
    out = tmp_path / "r"
    small = [*SMALL[:1], "push", *SMALL[2:]]
    _main(module, monkeypatch, *small, "--out", str(out))
    capsys.readouterr()
    with pytest.raises(SystemExit) as exit_info:  # the journal holds the corner draws
        _main(module, monkeypatch, *small, "--draws", "independent", "--out", str(out))
    assert exit_info.value.code == 1
    said, err = capsys.readouterr()
    warning = (
        f"warning: {out / 'tuning' / 'push'} holds a tuning with disturbances = 2, "
        "draws = corner: the run will refuse to resume it"
    )
    assert warning in said
    assert f"warning: {out / 'tuning' / 'push-3d'} holds a tuning with disturbances = 2" in said
    assert "validating" not in said  # refused before any walk
    assert err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith("reproduce_paper.py: error: ")
    assert "holds another run's evaluations (disturbance_draws='corner'" in err


def test_the_reproduction_reuses_a_validation_only_for_the_same_scenario_and_duration(
    tmp_path, monkeypatch
):
    """A label whose weights changed reuses trials of the same case, never another case's,
    nor those of the case as it was before a recalibration (another SHA-256)."""
    module = _reproduce_paper_module()
    weights = {"beta": 1000.0, "gamma": 1000.0}
    summary = {
        "trials": 20, "falls": 0, "fall_rate": 0.0, "fall_rate_ci95": [0.0, 0.16],
        "cost_mean": 56.0, "cost_mean_ci95": [51.0, 61.0], "cost_std": 12.0,
        "weights": {"alpha": 1.0, **weights}, "scenario": "push",
        "seed": module.VALIDATION_SEED, "duration": 5.0, "records": [],
        "experiment_sha256": module._scenario_sha256("push"),
    }  # fmt: skip
    folder = tmp_path / "validation" / "push-initial"
    folder.mkdir(parents=True)
    (folder / "validation.json").write_text(json.dumps(summary))
    (folder / "wall_time.json").write_text('{"wall_time_s": 60.0}\n')
    module._KNOWN_VALIDATIONS.clear()
    module._remember_validations(tmp_path / "validation")

    monkeypatch.setattr(module, "measure_robustness", _no_simulation)
    args = argparse.Namespace(trials=20, duration=5.0, workers=1, report_only=False)
    reused = module._validate(weights, "push", args, tmp_path / "validation" / "push-tuned")
    assert reused == summary
    assert (tmp_path / "validation" / "push-tuned" / "wall_time.json").is_file()
    with pytest.raises(_Simulated):  # another case: simulated, not copied
        module._validate(weights, "friction", args, tmp_path / "validation" / "friction-initial")
    other = argparse.Namespace(trials=20, duration=3.0, workers=1, report_only=False)
    with pytest.raises(_Simulated):  # another duration
        module._validate(weights, "push", other, tmp_path / "validation" / "push-short")
    stale = {**summary, "experiment_sha256": "0" * 64}  # the case before a recalibration
    (folder / "validation.json").write_text(json.dumps(stale))
    shutil.rmtree(tmp_path / "validation" / "push-tuned")
    module._KNOWN_VALIDATIONS.clear()
    module._remember_validations(tmp_path / "validation")
    with pytest.raises(_Simulated):  # neither read in place nor copied
        module._validate(weights, "push", args, folder)
    reported = argparse.Namespace(**{**vars(args), "report_only": True})
    assert module._validated(weights, "push", reported, folder) == stale  # the page shows it


THREE = ("beta", "gamma", "delta")


def _small_run(module, monkeypatch, out, *extra: str) -> list[str]:
    """The small run (K = 2, on :func:`evaluators.margin_trial`) into ``out``; returns
    the scenarios of the validations it simulated."""
    validations: list[str] = []
    _cheap(module, monkeypatch, validations)
    monkeypatch.setattr(module, "plot_tradeoff", lambda *args, **kwargs: None)
    _main(module, monkeypatch, *SMALL, "--out", str(out), *extra)
    return validations


@pytest.mark.filterwarnings("ignore:scenario 'none' has no disturbance to randomise")
def test_the_three_weight_tuning_searches_delta_and_validates_on_the_2d_draws(
    tmp_path, monkeypatch, capsys
):
    """--delta-case (default push) tunes (beta, gamma, delta) with the 2-D tuning's calls,
    K and confirmation, and validates its tuned weights on the 2-D tuning's held-out draws."""
    module = _reproduce_paper_module()
    out = tmp_path / "r"
    _small_run(module, monkeypatch, out)
    said = capsys.readouterr().out
    # The 28 walks of the 2-D run (test above), and push's 3-D tuning: 3 calls of 2 walks,
    # 2 candidates on 2 fresh draws, its tuned weights on 4 held-out trials.
    assert "42 walks of 1 s to run (at most)" in said
    folder = out / "tuning" / "push-3d"
    run = json.loads((folder / "run.json").read_text())
    assert run["fingerprint"]["dimensions"] == [[name, 0.0, 1000.0] for name in THREE]
    assert run["fingerprint"]["disturbances"] == 2 and run["config"]["calls"] == 3
    journal = [json.loads(line) for line in (folder / "evaluations.jsonl").read_text().splitlines()]
    assert len(journal) == 3 and all(0.0 <= r[n] <= 1000.0 for r in journal for n in THREE)
    assert {r["delta"] for r in journal} != {1000.0}  # delta searched, not only the start
    assert json.loads((folder / "result.json").read_text())["confirmation"]["trials"] == 2
    assert not (out / "tuning" / "none-3d").exists()
    read = {label: json.loads((out / "validation" / f"push-{label}" / "validation.json")
                              .read_text()) for label in ("tuned", "tuned3d")}  # fmt: skip
    assert set(read["tuned3d"]["weights"]) == {"alpha", *THREE}
    assert "delta" not in read["tuned"]["weights"]
    seeds = {label: [r["seed"] for r in v["records"]] for label, v in read.items()}
    assert len(seeds["tuned"]) == 4 and seeds["tuned3d"] == seeds["tuned"]
    page = (out / "results.md").read_text()
    assert "## Three weights: the step-margin cost" in page
    assert "--delta-case 'push'" in page
    # Resumed: nothing more to simulate, the 3-D steps included.
    assert _small_run(module, monkeypatch, out) == []
    assert "0 walks of 1 s to run" in capsys.readouterr().out


def _hand_validation(weights: dict, costs: list[float], fell: list[bool], seeds) -> dict:
    """A validation summary of hand-made trials (its intervals made up, shown as given)."""
    falls = sum(fell)
    return {
        "trials": len(costs), "falls": falls, "fall_rate": falls / len(costs),
        "fall_rate_ci95": [0.01, 0.5], "cost_mean": sum(costs) / len(costs),
        "cost_mean_ci95": [1.0, 2.0], "cost_std": 3.0, "weights": {"alpha": 1.0, **weights},
        "scenario": "push", "seed": 1000, "duration": 1.0,
        "records": [{"trial": i, "seed": s, "cost": c, "fell": f}
                    for i, (s, c, f) in enumerate(zip(seeds, costs, fell, strict=True))],
    }  # fmt: skip


@pytest.mark.filterwarnings("ignore:scenario 'none' has no disturbance to randomise")
def test_the_three_weight_section_pairs_the_validations_trial_by_trial(
    tmp_path, monkeypatch, capsys
):
    """The page's 3-D section: both tuned settings' falls and mean J on the held-out draws,
    the paired difference of J with its interval, and who fell, from the validation files."""
    module = _reproduce_paper_module()
    out = tmp_path / "r"
    _small_run(module, monkeypatch, out)
    validation = out / "validation"
    weights = {
        label: {k: v for k, v in json.loads((validation / f"push-{label}" / "validation.json")
                                            .read_text())["weights"].items() if k != "alpha"}
        for label in ("tuned", "tuned3d")
    }  # fmt: skip
    seeds = [11, 12, 13, 14]
    two_d = _hand_validation(weights["tuned"], [10.0, 20.0, 30.0, 700.0],
                             [False, False, False, True], seeds)  # fmt: skip
    three_d = _hand_validation(weights["tuned3d"], [12.0, 18.0, 33.0, 40.0], [False] * 4, seeds)
    for label, summary in (("tuned", two_d), ("tuned3d", three_d)):
        (validation / f"push-{label}" / "validation.json").write_text(json.dumps(summary))
    _main(module, monkeypatch, *SMALL, "--out", str(out), "--report-only")
    page = (out / "results.md").read_text()
    section = page.split("## Three weights: the step-margin cost")[1].split("\n## ")[0]
    assert "Case (b) push tuned again over (beta, gamma, delta), each in [0, 1000]" in section
    w = weights["tuned3d"]
    values = f"beta {w['beta']:.1f}, gamma {w['gamma']:.1f}, delta {w['delta']:.1f}"
    assert f"| 3-D tuned | {values} |" in section
    assert "| 0 / 4 | 0.00 [0.01, 0.50] | 25.75 [1.00, 2.00] |" in section  # 3-D
    assert "| 1 / 4 | 0.25 [0.01, 0.50] | 190.00 [1.00, 2.00] |" in section  # 2-D
    paired = paired_difference(three_d["records"], two_d["records"], 1000)
    assert paired["cost_difference_mean"] == pytest.approx((2 - 2 + 3 - 660) / 4)
    low, high = paired["cost_difference_ci95"]
    assert low < -164.25 < high
    assert (
        "3-D minus 2-D tuned: mean J difference -164.25 (95% bootstrap interval "
        f"[{low:.2f}, {high:.2f}]); trials where only the 3-D weights fell: 0, only the 2-D "
        "ones: 1, both: 0."
    ) in section
    # Validated on other draws than the 2-D weights: no pairing, said so.
    other = _hand_validation(weights["tuned3d"], [12.0, 18.0, 33.0, 40.0], [False] * 4,
                             [11, 12, 13, 15])  # fmt: skip
    (validation / "push-tuned3d" / "validation.json").write_text(json.dumps(other))
    _main(module, monkeypatch, *SMALL, "--out", str(out), "--report-only")
    page = (out / "results.md").read_text()
    assert "Case (b) push: not run yet (the 3-D tuned weights of push were validated on " in page
    assert "push-3d" in capsys.readouterr().out.splitlines()[-1]  # listed as not run yet


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--delta-case", "walk"], "--delta-case: unknown case 'walk'"),
        (["--delta-case", "none"], "--delta-case 'none' randomises nothing"),
        (["--delta-case", "friction"], "--delta-case 'friction' must be one of --scenarios"),
    ],
)
def test_a_bad_delta_case_is_one_line_and_exit_status_2(monkeypatch, capsys, extra, message):
    module = _reproduce_paper_module()
    monkeypatch.setattr(module, "measure_robustness", _no_simulation)
    monkeypatch.setattr(module, "tune", _no_simulation)
    with pytest.raises(SystemExit) as exit_info:
        _main(module, monkeypatch, "--scenarios", "none,push", *extra)
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and err.startswith("reproduce_paper.py: error: ")
    assert message in err


def test_the_delta_case_defaults_to_push_where_the_scenarios_have_it():
    module = _reproduce_paper_module()
    parser = module._parser()
    for scenarios, expected in (("none,push", "push"), ("none,friction", "")):
        args = module._checked(parser, parser.parse_args(["--scenarios", scenarios]))
        assert args.delta_case == expected
    args = module._checked(parser, parser.parse_args(["--delta-case", ""]))
    assert args.delta_case == "" and module._extras(args) == []


def test_the_draws_table_shows_each_draw_and_the_j_of_both_settings_under_it():
    module = _reproduce_paper_module()
    errors = {"payload_mass": 3.25, "actuation_delay": 0.004, "joint_damping": 0.5,
              "coulomb_friction": 0.75, "torque_noise": 1.0}  # fmt: skip

    def rollout(cost, fell, pushes, with_errors=False):
        disturbance = {"friction": 0.12, "pushes": pushes}
        if with_errors:
            disturbance["model_errors"] = errors
        return {"cost": cost, "fell": fell, "disturbance": disturbance}

    backward = {"start": 1.25, "duration": 0.1, "force": [-60.0, 0.0, 0.0]}
    left = {"start": 3.5, "duration": 0.1, "force": [0.0, 40.0, 0.0]}
    first = [rollout(50.0, False, [backward, left]), rollout(700.25, True, [left], True)]
    tuned = [rollout(30.0, False, [backward, left]), rollout(31.04, False, [left], True)]
    row = {"tuned": {"alpha": 1.0, "beta": 10.0, "gamma": 400.0},
           "initial_rollouts": first, "tuned_rollouts": tuned}  # fmt: skip
    cases = [{"scenario": "push_friction", "row": row}]
    args = argparse.Namespace(disturbances=2)
    lines = module._draws_lines(args, cases)
    assert "## The 2 disturbances of each tuning" in lines
    assert "(d) push_friction, tuned (10, 400):" in lines
    assert lines[-2] == (
        "| 0 | 0.12 | 1.25 s, 60 N, 180 deg | 3.50 s, 40 N, 90 deg | - | 50.0 | 30.0 |"
    )
    assert lines[-1] == (
        "| 1 | 0.12 | 3.50 s, 40 N, 90 deg | - | payload 3.25 kg, delay 4 ms, damping 0.50 "
        "N m s/rad, friction 0.75 N m, torque noise 1.00 N m | 700.2 (fell) | 31.0 |"
    )
    # K = 1 is the nominal disturbance: no table.
    assert module._draws_lines(argparse.Namespace(disturbances=1), cases) == []
