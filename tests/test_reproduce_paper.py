"""examples/reproduce_paper.py: the page from the committed reproduction, and its resume."""

import argparse
import importlib.util
import json
import re
import shutil
import sys

import pytest

from tests.support.paths import ROOT

REPRODUCTION = ROOT / "docs" / "reproduction"
PAGE = ROOT / "docs" / "results.md"


def _reproduce_paper_module():
    path = ROOT / "examples" / "reproduce_paper.py"
    spec = importlib.util.spec_from_file_location("reproduce_paper_under_test", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _main(module, monkeypatch, *argv: str) -> None:
    monkeypatch.setattr(sys, "argv", ["reproduce_paper.py", *argv])
    module.main()


class _Simulated(Exception):
    pass


def _no_simulation(*args, **kwargs):
    raise _Simulated


IMAGE = re.compile(r"^!\[[^]]*\]\(([^)]+)\)$")


def test_the_page_is_what_the_committed_reproduction_gives(tmp_path, monkeypatch):
    """--report-only rewrites docs/results.md from docs/reproduction alone, figures included."""
    module = _reproduce_paper_module()
    monkeypatch.setattr(module, "measure_robustness", _no_simulation)
    monkeypatch.setattr(module, "tune", _no_simulation)
    page = tmp_path / "results.md"
    shutil.copy(PAGE, page)  # its hand-written part is kept
    _main(module, monkeypatch, "--report-only", "--page", str(page))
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
    assert figures == 9  # four convergences, four surrogates, the 4-D convergence
    assert module.HAND_WRITTEN in written


def test_report_only_names_the_first_step_that_has_not_run(tmp_path, monkeypatch, capsys):
    module = _reproduce_paper_module()
    out = tmp_path / "reproduction"
    shutil.copytree(REPRODUCTION / "tuning" / "none", out / "tuning" / "none")
    with pytest.raises(SystemExit) as exit_info:
        _main(module, monkeypatch, "--report-only", "--out", str(out), "--split-case", "")
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert "none-initial" in err and "validation has not run" in err
    assert not (out / "results.md").exists()
    with pytest.raises(SystemExit):  # the same journal read as a tuning of other settings
        _main(module, monkeypatch, "--report-only", "--out", str(out), "--calls", "20")
    assert "has calls = 30, not 20" in capsys.readouterr().err


def test_the_reproduction_reuses_a_validation_only_for_the_same_scenario_and_duration(
    tmp_path, monkeypatch
):
    """A label whose weights changed reuses trials of the same case, never another case's."""
    module = _reproduce_paper_module()
    weights = {"beta": 1000.0, "gamma": 1000.0}
    summary = {
        "trials": 20, "falls": 0, "fall_rate": 0.0, "fall_rate_ci95": [0.0, 0.16],
        "cost_mean": 56.0, "cost_mean_ci95": [51.0, 61.0], "cost_std": 12.0,
        "weights": {"alpha": 1.0, **weights}, "scenario": "push",
        "seed": module.VALIDATION_SEED, "duration": 5.0, "records": [],
    }  # fmt: skip
    folder = tmp_path / "validation" / "push-initial"
    folder.mkdir(parents=True)
    (folder / "validation.json").write_text(json.dumps(summary))
    (folder / "wall_time.json").write_text('{"wall_time_s": 60.0}\n')
    module._KNOWN_VALIDATIONS.clear()
    module._remember_validations(tmp_path / "validation")

    monkeypatch.setattr(module, "measure_robustness", _no_simulation)
    args = argparse.Namespace(trials=20, duration=5.0, workers=1)
    reused = module._validate(weights, "push", args, tmp_path / "validation" / "push-tuned")
    assert reused == summary
    assert (tmp_path / "validation" / "push-tuned" / "wall_time.json").is_file()
    with pytest.raises(_Simulated):  # another case: simulated, not copied
        module._validate(weights, "friction", args, tmp_path / "validation" / "friction-initial")
    other = argparse.Namespace(trials=20, duration=3.0, workers=1)
    with pytest.raises(_Simulated):  # another duration
        module._validate(weights, "push", other, tmp_path / "validation" / "push-short")
