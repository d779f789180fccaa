"""The rwalk command line: help on every command, one-line errors, files written."""

from __future__ import annotations

import json
import re
import subprocess
import sys

import pytest

from rwalk_drake.cli.main import build_parser, main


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
    assert "expected a positive number" in proc.stderr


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
        (["walk", "--gamma", "-3"], "expected a number >= 0"),
        (["walk", "--beta", "nan"], "expected a number >= 0"),
        (["walk", "--scenario", "wind"], "invalid choice: 'wind'"),
        (["walk", "--duration", "0"], "expected a positive number"),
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
        (["tune", "--executor", "dask", "--scheduler", "tcp://127.0.0.1:9",
          "--scheduler-timeout", "1"], "scheduler"),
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
