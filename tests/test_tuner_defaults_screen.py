"""examples/tuner_defaults_screen.py: its emulator, its tuner variants, its errors (no walk)."""

import dataclasses
import subprocess
import sys

import numpy as np
import pytest

from rwalk_drake.experiment.scenarios import load_experiment
from rwalk_drake.tuning.executors import InlineExecutor
from tests.support.examples import load_example
from tests.support.paths import ROOT

SCRIPT = ROOT / "examples" / "tuner_defaults_screen.py"


screen = load_example("tuner_defaults_screen")
tb = screen.tb


def _calls():
    rng = np.random.default_rng(4)
    points = np.power(10.0, rng.uniform(0.0, 3.0, size=(40, 2))) - 1.0
    costs = rng.uniform(8.0, 800.0, size=40)
    return points, costs


def test_the_emulator_gives_each_call_its_j_and_stays_in_the_range_of_the_calls_between_them():
    points, costs = _calls()
    emulator = screen.Emulator(points, costs)
    assert np.allclose(emulator(points), costs, rtol=1e-12)
    between = np.power(10.0, np.random.default_rng(5).uniform(0.0, 3.0, size=(500, 2))) - 1.0
    values = emulator(between)
    assert values.min() >= costs.min() - 1e-9
    assert values.max() <= costs.max() + 1e-9
    point, lowest = screen.lattice_lowest(emulator)
    # The lattice's lowest lies beside the best call, and is no lower than it.
    assert lowest >= costs.min() - 1e-9
    best = points[np.argmin(costs)]
    assert np.max(np.abs(screen.Emulator.u([point]) - screen.Emulator.u([best]))) < 0.1


@pytest.mark.parametrize("variant", ["default", "sobol_6"])
def test_a_variant_starts_at_the_upper_bounds_and_the_sobol_design_moves_the_initial_points(
    variant,
):
    args = screen._parse(["--calls", "30"])
    config = tb.method_config("push_friction", 2, args)
    points, costs = _calls()
    emulator = screen.Emulator(points, costs)
    proposer = screen.TunerPoints(dataclasses.replace(config, **screen.VARIANTS[variant]))
    first = proposer.ask(2)
    proposer.tell(first, list(emulator(np.array(first))))
    assert first[0] == [1000.0, 1000.0]
    # The default is the tuner itself: its second point is the WeightOptimizer's.
    tuner_second = screen.WeightOptimizer(config).ask(0, 2)[1]
    assert (first[1] == tuner_second) == (variant == "default")


def test_the_default_variant_on_an_emulator_of_a_tuner_run_retraces_that_run(tmp_path):
    """The tuner's run on the stand-in, emulated from its own calls, is the same run."""
    args = tb._parse(["--evaluator", "valley", "--work", str(tmp_path), "--calls", "10"])
    args.disturbances, args.experiment = 1, load_experiment(None)
    history = tb._run_tuner("push", "tuner", 0, args, tb.MemoExecutor(InlineExecutor()), tb.valley)
    points = np.array([[r["beta"], r["gamma"]] for r in history])
    costs = np.array([r["cost"] for r in history])
    config = tb.method_config("push", 0, args)
    emulated = screen.run_method("default", config, screen.Emulator(points, costs))
    assert emulated == pytest.approx(list(costs), rel=1e-9)


def test_an_unknown_variant_is_a_one_line_error_that_names_the_choices():
    done = subprocess.run(
        [sys.executable, str(SCRIPT), "--variants", "default,sobol"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode != 0
    assert "unknown variants ['sobol']" in done.stderr
    assert "sobol_6" in done.stderr


def test_the_stand_in_case_scores_the_methods_on_the_analytic_valley_and_no_journal(tmp_path):
    assert screen.stand_in(np.array([[5.0, 5.0], [1000.0, 0.0]])).tolist() == [5.0, 800.0]
    args = screen._parse(["--cases", "valley", "--seeds", "2", "--work", str(tmp_path)])
    args.methods = ["random_log"]
    result = screen.screen_case(args, "valley")
    runs = result["runs"]["random_log"]
    assert [len(r) for r in runs] == [30, 30]
    assert runs[0] != runs[1]  # the seeds draw other points
    assert all(min(r) >= 5.0 for r in runs)
    assert "J = 5" in screen._emulator_line(result)


def test_an_unknown_case_is_an_error_that_names_the_choices(capsys):
    with pytest.raises(SystemExit) as stopped:
        screen._parse(["--cases", "push_friction,vally"])
    assert stopped.value.code != 0
    message = capsys.readouterr().err
    assert "unknown cases" in message and "valley" in message and "friction" in message
