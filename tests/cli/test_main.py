"""The rwalk command line: help on every command, one-line errors, files written."""

from __future__ import annotations

import dataclasses
import json
import logging
import pathlib
import re
import subprocess
import sys

import pytest

from rwalk_drake.cli.main import build_parser, main
from rwalk_drake.common.errors import RwalkError


def test_every_command_has_help(capsys):
    parser = build_parser()
    commands = parser._subparsers._group_actions[0].choices
    assert "stand" in commands
    for name in commands:
        with pytest.raises(SystemExit) as exit_info:
            main([name, "--help"])
        assert exit_info.value.code == 0
        assert "usage: rwalk" in capsys.readouterr().out


def test_stand_writes_metrics_and_replay(tmp_path):
    status = main(["stand", "--duration", "0.2", "--out", str(tmp_path), "--html"])
    assert status == 0
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["sim_time_s"] == pytest.approx(0.2)
    assert abs(metrics["pelvis_height_final_m"] - metrics["pelvis_height_start_m"]) < 0.02
    assert (tmp_path / "replay.html").stat().st_size > 100_000


def test_bad_value_is_one_line_and_nonzero(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "rwalk_drake.cli.main", "stand", "--time-step", "-1"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode != 0
    assert "Traceback" not in proc.stderr
    assert "expected a finite number > 0, got '-1'" in proc.stderr


def test_package_error_is_one_line_and_nonzero(tmp_path, monkeypatch, capsys):
    from rwalk_drake.common.errors import ModelError
    from rwalk_drake.sim import standing

    def fail(*args, **kwargs):
        raise ModelError("robot model file not found: 'x.sdf'")

    monkeypatch.setattr(standing, "simulate_standing", fail)
    status = main(["stand", "--out", str(tmp_path)])
    assert status == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["rwalk stand: error: robot model file not found: 'x.sdf'"]


def _run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "rwalk_drake.cli.main", *args],
        capture_output=True,
        text=True,
        check=False,
    )


@pytest.mark.parametrize(
    ("args", "pattern"),
    [
        (["walk", "--beta", "2000"], r"beta must be a number in \[0, 1000\]"),
        (["walk", "--gamma", "-3"], "expected a finite number >= 0"),
        (["walk", "--beta", "nan"], "expected a finite number >= 0"),
        (["walk", "--scenario", "wind"], r"unknown scenario 'wind'; valid scenarios: \['none'"),
        (["walk", "--duration", "0"], "expected a finite number > 0"),
    ],
)
def test_walk_bad_input_is_one_line(args, pattern):
    proc = _run_cli(*args, "--out", "/nonexistent/never-written")
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert re.search(pattern, lines[0]), lines[0]
    assert "Traceback" not in proc.stderr


def test_walk_yaml_with_unknown_key_is_named(tmp_path):
    config = tmp_path / "experiment.yaml"
    config.write_text("walk:\n  duratoin: 2.0\n")
    proc = _run_cli("walk", "--config", str(config), "--out", str(tmp_path / "out"))
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "duratoin" in lines[0], proc.stderr


@pytest.mark.parametrize(
    ("args", "pattern"),
    [
        (["tune", "--calls", "0"], "calls"),
        (["tune", "--workers", "0"], "workers"),
        (["tune", "--confirm", "-1"], "confirm_candidates must be an integer >= 0"),
        (["tune", "--confirm", "2", "--confirm-trials", "0"], "confirm_trials must be"),
        (["tune", "--aggregate", "cvar", "--cvar-fraction", "1.5"],
         r"cvar_fraction must be in \(0, 1\]; got 1.5"),
        (["tune", "--aggregate", "cvar", "--cvar-fraction", "0", "--disturbances", "4"],
         r"cvar_fraction must be in \(0, 1\]; got 0.0"),
        (["tune", "--aggregate", "median"], r"argument --aggregate: invalid choice: 'median'"),
        (["tune", "--cvar-fraction", "0.5"], r"cvar_fraction is used only with aggregate 'cvar'"),
        (["tune", "--executor", "dask", "--scheduler", "tcp://127.0.0.1:9",
          "--scheduler-timeout", "1"], "scheduler"),
        (["tune", "--executor", "dask", "--scheduler", "notanaddress"],
         "cannot reach the Dask scheduler at 'notanaddress'.*missing port number"),
        (["validate", "--beta", "2000", "--gamma", "1", "--scenario", "push"],
         r"\[0, 1000\]"),
        (["validate", "--beta", "1", "--gamma", "1", "--trials", "0"], "trials"),
    ],
)  # fmt: skip
def test_tune_and_validate_bad_input_is_one_line(tmp_path, args, pattern):
    proc = _run_cli(*args, "--out", str(tmp_path / "out"))
    assert proc.returncode == 2, proc.stdout + proc.stderr
    lines = [line for line in proc.stderr.strip().splitlines() if line]
    assert len(lines) == 1, proc.stderr
    assert re.search(pattern, lines[0]), lines[0]
    assert "Traceback" not in proc.stderr
    assert not (tmp_path / "out").exists()  # the failed command created it, and removed it


# -- bad input found as a new user would: one line, exit status 2, nothing simulated


class _Stop(RwalkError):
    """Raised by a stand-in for the simulation, to end a command once its inputs are seen."""


@pytest.fixture
def no_simulation(monkeypatch):
    """Every command's simulation replaced by a failure: a test that passes ran none."""
    from rwalk_drake.cli import tuning as cli_tuning
    from rwalk_drake.sim import rollout, standing
    from rwalk_drake.tuning import robustness

    def simulated(*args, **kwargs):
        raise AssertionError("a simulation started")

    monkeypatch.setattr(rollout, "run_rollout", simulated)
    monkeypatch.setattr(standing, "simulate_standing", simulated)
    monkeypatch.setattr(cli_tuning, "tune", simulated)
    monkeypatch.setattr(robustness, "measure_robustness", simulated)


def _main_fails_fast(argv: list[str], capsys) -> str:
    """Run ``main(argv)``, which must fail with exit status 2 and one line on stderr.

    With the ``no_simulation`` fixture, a simulation started would raise instead
    (no timing assertion: the machine may be loaded).
    """
    status = main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2
    assert len(err) == 1, err
    return err[0]


@pytest.mark.parametrize("command", ["walk", "tune", "validate"])
@pytest.mark.parametrize(
    ("text", "pattern"),
    [
        ("walk: [1,2\n", r"is not valid YAML: expected ',' or '\]'.* \(line 2, column 1\)$"),
        ('walk:\n  duration: "ten"\n', r"walk\.duration must be a number; got 'ten'$"),
    ],
    ids=["malformed", "wrong-type"],
)
def test_bad_yaml_file_is_one_line(tmp_path, capsys, no_simulation, command, text, pattern):
    config = tmp_path / "experiment.yaml"
    config.write_text(text)
    weights = ["--beta", "1"] if command == "validate" else []
    argv = [command, "--config", str(config), *weights, "--out", str(tmp_path / "out")]
    line = _main_fails_fast(argv, capsys)
    assert line.startswith(f"rwalk {command}: error: config file '{config}'"), line
    assert re.search(pattern, line), line


def test_bad_set_is_one_line(tmp_path, capsys, no_simulation):
    argv = ["walk", "--set", "walk: {duration: 3}", "--set", "walk: {seed: x}"]
    line = _main_fails_fast([*argv, "--out", str(tmp_path)], capsys)
    assert line == (
        "rwalk walk: error: --set 'walk: {seed: x}': walk.seed must be an integer; got 'x'"
    )


@pytest.mark.parametrize(
    "argv",
    [["stand"], ["walk"], ["tune", "--calls", "2"], ["validate", "--beta", "1", "--gamma", "1"]],
    ids=lambda argv: argv[0],
)
def test_unwritable_output_folder_fails_before_any_simulation(capsys, no_simulation, argv):
    line = _main_fails_fast([*argv, "--out", "/proc/rwalk-cannot-write-here"], capsys)
    assert line.startswith(
        f"rwalk {argv[0]}: error: output folder '/proc/rwalk-cannot-write-here' cannot be written"
    ), line


def test_unwritable_output_folder_through_the_console_script():
    proc = _run_cli("walk", "--duration", "5", "--out", "/proc/rwalk-cannot-write-here")
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        "rwalk walk: error: output folder '/proc/rwalk-cannot-write-here' cannot be written: "
        "No such file or directory"
    ]
    assert proc.stdout == ""  # Nothing started.


def test_malformed_yaml_through_the_console_script(tmp_path):
    config = tmp_path / "experiment.yaml"
    config.write_text("walk: [1,2\n")
    proc = _run_cli("walk", "--config", str(config), "--out", str(tmp_path / "out"))
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "is not valid YAML" in lines[0], proc.stderr
    assert not (tmp_path / "out").exists()


# -- layered configuration and the weight options


def _capture(monkeypatch, module, name: str) -> dict:
    seen: dict = {}

    def stand_in(*args, **kwargs):
        seen["args"], seen["kwargs"] = args, kwargs
        raise _Stop("stopped")

    monkeypatch.setattr(module, name, stand_in)
    return seen


def test_walk_layers_config_then_set_then_sugar(tmp_path, monkeypatch, capsys):
    from rwalk_drake.sim import rollout

    seen = _capture(monkeypatch, rollout, "run_rollout")
    config = tmp_path / "experiment.yaml"
    config.write_text("walk:\n  duration: 7.0\n  seed: 3\n  pattern_generator: {beta: 9}\n")
    argv = ["walk", "--config", str(config), "--set", "walk: {duration: 3}"]
    argv += ["--set", "walk: {duration: 2, scenario: push}", "--gamma", "4"]
    argv += ["--weight", "beta_y=20", "--out", str(tmp_path / "out")]
    assert main(argv) == 2
    walk = seen["args"][0]
    assert (walk.duration, walk.seed, walk.scenario) == (2.0, 3, "push")
    pg = walk.pattern_generator
    assert (pg.beta, pg.gamma, pg.beta_y) == (9.0, 4.0, 20.0)
    assert len(walk.pushes) == 2
    assert main([*argv, "--duration", "1", "--beta", "5", "--scenario", "none"]) == 2
    walk = seen["args"][0]
    assert (walk.duration, walk.pattern_generator.beta, walk.pushes) == (1.0, 5.0, [])


def test_a_yaml_only_scenario_runs_from_the_command_line(tmp_path, capsys):
    config = tmp_path / "experiment.yaml"
    config.write_text(
        "scenarios:\n"
        "  gentle_push:\n"
        "    description: one small push early on\n"
        "    push: true\n"
        "    pushes: {times: [0.05], magnitude: 10.0, duration: 0.05}\n"
    )
    out = tmp_path / "out"
    argv = ["walk", "--config", str(config), "--scenario", "gentle_push", "--duration", "0.2"]
    assert main([*argv, "--out", str(out)]) == 0
    assert "scenario gentle_push" in capsys.readouterr().out
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["sim_time_s"] == pytest.approx(0.2)
    assert not metrics["fell"]


def test_tune_fixes_the_weights_it_does_not_search(tmp_path, monkeypatch, capsys):

    from rwalk_drake.cli import tuning as cli_tuning
    from rwalk_drake.experiment.scenarios import ExperimentConfig

    seen = _capture(monkeypatch, cli_tuning, "tune")
    out = tmp_path / "out"
    argv = ["tune", "--dimensions", "beta", "--gamma", "7", "--weight", "alpha=2"]
    assert main([*argv, "--set", "walk: {log_period: 0.02}", "--out", str(out)]) == 2
    config = seen["args"][0]
    assert config.names == ["beta"] and config.alpha == 2.0
    # The loaded configuration travels with every evaluation request.
    experiment = seen["kwargs"]["experiment"]
    assert isinstance(experiment, ExperimentConfig)
    assert experiment.walk.pattern_generator.gamma == 7.0
    assert experiment.walk.log_period == 0.02
    # A searched weight cannot also be fixed.
    capsys.readouterr()
    line = _main_fails_fast(["tune", "--beta", "3", "--out", str(out)], capsys)
    assert "weight beta is searched" in line


def test_tune_passes_the_confirmation_options_on(tmp_path, monkeypatch):
    from rwalk_drake.cli import tuning as cli_tuning

    seen = _capture(monkeypatch, cli_tuning, "tune")
    argv = ["tune", "--scenario", "push", "--confirm", "3", "--confirm-trials", "5"]
    assert main([*argv, "--out", str(tmp_path / "out")]) == 2
    config = seen["args"][0]
    assert (config.confirm_candidates, config.confirm_trials) == (3, 5)
    assert main(["tune", "--out", str(tmp_path / "out")]) == 2
    config = seen["args"][0]
    assert (config.confirm_candidates, config.confirm_trials) == (0, 8)  # off by default


def test_a_resumed_tune_keeps_its_confirmation_unless_told(tmp_path, monkeypatch):
    from rwalk_drake.cli import tuning as cli_tuning

    seen = _capture(monkeypatch, cli_tuning, "tune")
    out = tmp_path / "out"
    out.mkdir()
    (out / "run.json").write_text(
        json.dumps({"config": {"confirm_candidates": 2, "confirm_trials": 5}})
    )
    assert main(["tune", "--resume", "--out", str(out)]) == 2
    assert (seen["args"][0].confirm_candidates, seen["args"][0].confirm_trials) == (2, 5)
    assert main(["tune", "--resume", "--confirm", "0", "--out", str(out)]) == 2
    assert (seen["args"][0].confirm_candidates, seen["args"][0].confirm_trials) == (0, 5)
    assert main(["tune", "--out", str(out)]) == 2  # not resumed: the defaults
    assert (seen["args"][0].confirm_candidates, seen["args"][0].confirm_trials) == (0, 8)


def test_validate_takes_the_same_weight_options(tmp_path, monkeypatch):
    from rwalk_drake.tuning import robustness

    seen = _capture(monkeypatch, robustness, "measure_robustness")
    out = tmp_path / "out"
    argv = ["validate", "--beta", "3", "--weight", "gamma_x=5", "--trials", "2"]
    assert main([*argv, "--set", "walk: {log_period: 0.02}", "--out", str(out)]) == 2
    weights = seen["args"][0]
    assert weights == {"alpha": 1.0, "beta": 3.0, "gamma_x": 5.0}
    assert seen["kwargs"]["experiment"].walk.log_period == 0.02


def test_help_lists_the_packaged_scenarios(capsys):
    with pytest.raises(SystemExit):
        main(["walk", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    for name in ("none", "push", "friction", "push_friction"):
        assert f"{name}: " in text
    assert "--set YAML" in text and "--weight NAME=VALUE" in text


def test_bad_tuning_config_file_is_one_line(tmp_path, capsys, no_simulation):
    path = tmp_path / "tuning.yaml"
    path.write_text('calls: "ten"\n')
    line = _main_fails_fast(["tune", "--tuning-config", str(path), "--out", str(tmp_path)], capsys)
    assert (
        line
        == f"rwalk tune: error: tuning config file '{path}': calls must be an integer; got 'ten'"
    )


def test_an_unknown_aggregate_in_a_tuning_config_file_is_one_line(tmp_path, capsys, no_simulation):
    path = tmp_path / "tuning.yaml"
    path.write_text("aggregate: median\n")
    line = _main_fails_fast(["tune", "--tuning-config", str(path), "--out", str(tmp_path)], capsys)
    assert line.startswith("rwalk tune: error: aggregate 'median' not known. Valid names are"), line


def test_help_reads_its_defaults_from_the_config_classes(monkeypatch, capsys):
    from rwalk_drake.cli import tuning as cli_tuning

    changed = dataclasses.replace(
        cli_tuning.DEFAULTS,
        calls=17,
        workers=3,
        duration=2.5,
        disturbances=4,
        confirm_trials=6,
        aggregate="cvar",
        cvar_fraction=0.4,
    )
    monkeypatch.setattr(cli_tuning, "DEFAULTS", changed)
    with pytest.raises(SystemExit):
        main(["tune", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    for expected in (
        "number of evaluations (default: 17)",
        "evaluations at once (default: 3)",
        "simulated time per rollout, s (default: 2.5)",
        "J their mean or (--aggregate cvar) their CVaR (default: 4;",
        "one rollout each (default: 6)",
        "the worst rollouts; F below) (default: cvar)",
        "1 the mean (default: 0.4)",
    ):
        assert expected in text


def test_validate_runs_with_the_tunings_defaults(tmp_path, monkeypatch):
    from rwalk_drake.tuning import robustness
    from rwalk_drake.tuning.config import TuningConfig

    seen = _capture(monkeypatch, robustness, "measure_robustness")
    assert main(["validate", "--beta", "3", "--gamma", "4", "--out", str(tmp_path / "v")]) == 2
    defaults = TuningConfig()
    kwargs = seen["kwargs"]
    assert (kwargs["seed"], kwargs["workers"], kwargs["duration"]) == (
        defaults.seed,
        defaults.workers,
        defaults.duration,
    )
    assert not (tmp_path / "v").exists()  # the command failed (the stand-in raised)


def test_tune_records_its_replays_without_drakes_line_on_the_meshcat_server(
    tmp_path, monkeypatch, caplog
):
    """Drake serves the Meshcat of every recording and logs where; rwalk drops that line."""
    import tests.support.tuning_evaluators as evaluators
    from rwalk_drake.experiment import evaluation
    from rwalk_drake.sim.replay import create_meshcat
    from rwalk_drake.tuning import loop

    monkeypatch.setattr(loop, "default_evaluator", lambda: evaluators.bowl)
    recorded = []

    def record(request, *, html=None, meshcat=None):
        create_meshcat()  # what a recording without --meshcat makes
        pathlib.Path(html).write_text("<html></html>")
        recorded.append(pathlib.Path(html).name)
        return {}

    monkeypatch.setattr(evaluation, "evaluate", record)
    caplog.set_level(logging.INFO, logger="drake")
    argv = ["tune", "--calls", "2", "--workers", "1", "--out", str(tmp_path)]
    assert main(argv) == 0
    assert recorded and recorded[0] == "best_replay.html"
    assert not [r for r in caplog.records if "Meshcat listening" in r.getMessage()]


def test_a_scenario_description_with_a_percent_sign_keeps_help_working(monkeypatch, capsys):
    from rwalk_drake.cli import options

    cases = dict(options.packaged_scenarios())
    cases["model_error"] = dataclasses.replace(
        cases["model_error"], description="every body 5 % heavier"
    )
    monkeypatch.setattr(options, "packaged_scenarios", lambda: cases)
    with pytest.raises(SystemExit) as exit_info:
        main(["walk", "--help"])
    assert exit_info.value.code == 0
    assert "every body 5 % heavier" in " ".join(capsys.readouterr().out.split())
