"""TuningConfig.initial_design: how the tuner's initial points after the first are drawn."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest

import tests.support.tuning_evaluators as evaluators
from rwalk_drake.common.errors import ConfigError
from rwalk_drake.tuning.executors import InlineExecutor
from rwalk_drake.tuning.journal import run_fingerprint
from rwalk_drake.tuning.optimizer import WeightOptimizer
from rwalk_drake.tuning.tuner import INITIAL_DESIGNS, LOG_NAME, TuningConfig, tune

CONFIG = TuningConfig(acq_func="EI", acq_optimizer="sampling", initial_points=6, seed=3)


def initial_points(config: TuningConfig) -> list[list[float]]:
    """The run's initial points in w, asked two at a time as a run of 2 workers asks them."""
    optimizer = WeightOptimizer(config)
    points: list[list[float]] = []
    for batch in range(config.initial_points // 2):
        asked = optimizer.ask(batch, 2)
        optimizer.tell(asked, [math.fsum(p) for p in asked])
        points += asked
    return points


def test_the_default_design_is_random_and_an_unknown_one_names_the_choices():
    assert CONFIG.initial_design == "random"
    assert INITIAL_DESIGNS[0] == "random" and "sobol" in INITIAL_DESIGNS
    with pytest.raises(ConfigError, match=r"initial_design 'halton2' not known.*'sobol'"):
        dataclasses.replace(CONFIG, initial_design="halton2").validate()


@pytest.mark.parametrize("design", ["sobol", "lhs"])
def test_a_design_starts_at_the_upper_bounds_and_draws_other_points_inside_them(design):
    config = dataclasses.replace(CONFIG, initial_design=design)
    points = initial_points(config)
    random_points = initial_points(CONFIG)
    assert points[0] == random_points[0] == config.initial_point
    assert points[1:] != random_points[1:]
    for point in points:
        for w, dim in zip(point, config.dimensions, strict=True):
            assert dim.low <= w <= dim.high
    assert len({tuple(p) for p in points}) == len(points)
    assert initial_points(config) == points  # seeded: the same points again


def test_only_a_design_other_than_random_enters_the_fingerprint():
    """Runs made before the field existed drew at random: their fingerprints still match."""
    assert "initial_design" not in run_fingerprint(CONFIG, "e:v", "sha")
    sobol = dataclasses.replace(CONFIG, initial_design="sobol")
    assert run_fingerprint(sobol, "e:v", "sha")["initial_design"] == "sobol"


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("initial_design", "sobol", r"initial_design='random' \(this run: 'sobol'\)"),
        ("acq_kappa", 0.5, r"acq_kappa=1.96 \(this run: 0.5\)"),
        ("kernel_nu", 1.5, r"kernel_nu=2.5 \(this run: 1.5\)"),
    ],
)
def test_a_resume_with_another_design_is_refused_naming_the_field(
    tmp_path: Path, field, value, match
):
    """And so is one with another of the optimiser's fields that a run leaves out of
    its fingerprint at their default (``acq_kappa``, ``kernel_nu``)."""

    def run(config: TuningConfig, **kwargs):
        return tune(
            config,
            tmp_path,
            evaluators.disturbed_bowl,
            executor=InlineExecutor(),
            progress=None,
            plots=False,
            **kwargs,
        )

    run(dataclasses.replace(CONFIG, calls=2, initial_points=3))
    changed = dataclasses.replace(CONFIG, calls=3, initial_points=3, **{field: value})
    if field == "acq_kappa":
        changed = dataclasses.replace(changed, acq_func="LCB")  # EI ignores kappa
    with pytest.raises(ConfigError, match=match):
        run(changed, resume=True)
    assert len((tmp_path / LOG_NAME).read_text().splitlines()) == 2
    run(dataclasses.replace(CONFIG, calls=3, initial_points=3), resume=True)  # the default resumes
    assert len((tmp_path / LOG_NAME).read_text().splitlines()) == 3


@pytest.mark.parametrize("batch_size", [1, 2, 4])
def test_every_point_of_a_latin_hypercube_is_asked_whatever_the_batch_size(batch_size):
    """After the upper bounds, the 5 points of a 6-point run are a Latin hypercube of 5
    in u: one in each fifth of each weight's range."""
    config = dataclasses.replace(CONFIG, initial_design="lhs", workers=batch_size)
    optimizer = WeightOptimizer(config)
    points: list[list[float]] = []
    batch = 0
    while len(points) < config.initial_points:
        asked = optimizer.ask(batch, min(batch_size, config.initial_points - len(points)))
        optimizer.tell(asked, [math.fsum(p) for p in asked])
        points += asked
        batch += 1
    assert points[0] == config.initial_point
    top = math.log10(1001.0)
    for axis in range(2):
        fifths = sorted(int(math.log10(1.0 + p[axis]) / top * 5) for p in points[1:])
        assert fifths == [0, 1, 2, 3, 4]
