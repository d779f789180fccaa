"""Stratified disturbance draws: K draws of a scenario form a Latin hypercube over its ranges."""

import dataclasses
import math

import numpy as np
import pytest

from rwalk_drake.common.errors import ConfigError
from rwalk_drake.experiment.evaluation import EvaluationRequest
from rwalk_drake.experiment.latin_hypercube import LatinHypercubeDraws, Stratum
from rwalk_drake.experiment.scenarios import (
    is_whole_turn,
    make_walk_config,
    packaged_scenarios,
)
from rwalk_drake.tuning.seeds import design_seed, tuning_seeds


def _design(
    scenario: str,
    count: int,
    seed: int = 0,
    include_ends: bool = False,
    worst_corner: bool = False,
):
    seeds = tuning_seeds(seed, count)
    design = design_seed(seed)
    return [
        make_walk_config(
            scenario,
            1.0,
            1.0,
            seed=s,
            randomised=True,
            stratum=Stratum(k, count, design, include_ends, worst_corner),
        )
        for k, s in enumerate(seeds)
    ]


def _magnitudes(config) -> list[float]:
    return [float(np.linalg.norm(push.force)) for push in config.pushes]


def _band(value: float, low: float, high: float, count: int) -> int:
    return min(int((value - low) / (high - low) * count), count - 1)


@pytest.mark.parametrize("count", [1, 4, 7])
def test_every_band_of_every_quantity_holds_one_draw(count):
    case = packaged_scenarios()["push_friction"]
    configs = _design("push_friction", count)
    frictions = [c.plant.friction for c in configs]
    assert sorted(_band(f, *case.friction_range, count) for f in frictions) == list(range(count))
    low, high = case.pushes.magnitude_range
    for index in range(len(case.pushes.times)):
        magnitudes = [float(np.linalg.norm(c.pushes[index].force)) for c in configs]
        assert sorted(_band(m, low, high, count) for m in magnitudes) == list(range(count))
        forces = [c.pushes[index].force for c in configs]
        directions = [math.atan2(f[1], f[0]) for f in forces]
        bands = sorted(_band(d, *case.pushes.direction_range, count) for d in directions)
        assert bands == list(range(count))


def test_the_worst_end_of_the_friction_range_is_always_met():
    """Independent draws miss the lowest quarter of the range for some seeds; the design never."""
    low, high = packaged_scenarios()["friction"].friction_range
    quarter = low + (high - low) / 4
    missed_independent = 0
    for seed in range(20):
        stratified = [c.plant.friction for c in _design("friction", 4, seed)]
        assert min(stratified) < quarter
        independent = [
            make_walk_config("friction", 1.0, 1.0, seed=s, randomised=True).plant.friction
            for s in tuning_seeds(seed, 4)
        ]
        missed_independent += min(independent) >= quarter
    assert missed_independent > 0


def test_same_design_same_draws_and_another_design_other_bands():
    a = [c.plant.friction for c in _design("friction", 5, seed=3)]
    assert a == [c.plant.friction for c in _design("friction", 5, seed=3)]
    b = [c.plant.friction for c in _design("friction", 5, seed=4)]
    assert a != b


def test_draws_are_inside_their_band():
    draws = LatinHypercubeDraws(Stratum(2, 4, 11), np.random.default_rng(5))
    for quantity in range(6):
        band = draws.band(quantity)
        value = draws.uniform(10.0, 20.0)
        assert 10.0 + 2.5 * band <= value <= 10.0 + 2.5 * (band + 1)


@pytest.mark.parametrize("count", [2, 4, 5])
def test_a_design_with_ends_meets_both_ends_of_every_range(count):
    case = packaged_scenarios()["push_friction"]
    configs = _design("push_friction", count, include_ends=True)
    low, high = case.friction_range
    lattice = np.linspace(low, high, count)
    np.testing.assert_allclose(sorted(c.plant.friction for c in configs), lattice, rtol=1e-12)
    low, high = case.pushes.magnitude_range
    for index in range(len(case.pushes.times)):
        magnitudes = sorted(float(np.linalg.norm(c.pushes[index].force)) for c in configs)
        np.testing.assert_allclose(magnitudes, np.linspace(low, high, count), rtol=1e-9)


@pytest.mark.parametrize("draws", ["ends", "corner"])
@pytest.mark.parametrize("count", [2, 4, 5])
def test_a_lattice_design_gives_a_push_k_different_directions_around_the_circle(count, draws):
    """The direction range [-pi, pi] is a whole turn: its ends are one direction, used once."""
    case = packaged_scenarios()["push"]
    configs = _design("push", count, include_ends=True, worst_corner=draws == "corner")
    low, high = case.pushes.direction_range
    expected = low + (high - low) * np.arange(count) / count
    for index in range(len(case.pushes.times)):
        directions = sorted(
            math.atan2(c.pushes[index].force[1], c.pushes[index].force[0]) for c in configs
        )
        # atan2 maps the direction -pi to +pi: compare on the circle.
        wrapped = sorted((d - low) % (2 * math.pi) + low for d in directions)
        np.testing.assert_allclose(wrapped, expected, atol=1e-12)
        gaps = np.diff(wrapped + [wrapped[0] + 2 * math.pi])
        np.testing.assert_allclose(gaps, 2 * math.pi / count, atol=1e-12)


def test_a_range_that_is_not_a_whole_turn_keeps_both_ends():
    draws = [
        LatinHypercubeDraws(Stratum(k, 3, 7, include_ends=True), np.random.default_rng(k))
        for k in range(3)
    ]
    half_turn = sorted(d.uniform(0.0, math.pi, periodic=False) for d in draws)
    np.testing.assert_allclose(half_turn, [0.0, math.pi / 2, math.pi])
    draws = [
        LatinHypercubeDraws(Stratum(k, 3, 7, include_ends=True), np.random.default_rng(k))
        for k in range(3)
    ]
    whole_turn = sorted(d.uniform(0.0, 2 * math.pi, periodic=True) for d in draws)
    np.testing.assert_allclose(whole_turn, [0.0, 2 * math.pi / 3, 4 * math.pi / 3])


def test_only_a_whole_turn_is_periodic():
    assert is_whole_turn(-math.pi, math.pi)
    assert is_whole_turn(0.0, 2 * math.pi)
    assert is_whole_turn(-2 * math.pi, 0.0)
    assert is_whole_turn(-3.1416, 3.1416)  # what a YAML file can write
    assert not is_whole_turn(0.0, math.pi)
    assert not is_whole_turn(-math.pi, 1.5 * math.pi)
    assert not is_whole_turn(-3.14, 3.14)


@pytest.mark.parametrize(
    "direction_range, expected_degrees",
    [
        ([0.0, 2 * math.pi], [0.0, 120.0, 240.0]),  # a whole turn: around the circle
        ([-3.1416, 3.1416], [-180.0, -60.0, 60.0]),
        ([0.0, math.pi], [0.0, 90.0, 180.0]),  # half a turn: both ends
    ],
)
def test_the_push_schedule_spaces_directions_by_whether_its_range_is_a_whole_turn(
    direction_range, expected_degrees
):
    schedule = dataclasses.replace(
        packaged_scenarios()["push"].pushes, times=[1.0], direction_range=direction_range
    )
    directions = []
    for k in range(3):
        draws = LatinHypercubeDraws(Stratum(k, 3, 5, include_ends=True), np.random.default_rng(k))
        (push,) = schedule.pushes(draws)
        directions.append(math.degrees(math.atan2(push.force[1], push.force[0])))
    # Compare on the circle, from the range's low end.
    low = math.degrees(direction_range[0])
    wrapped = sorted((d - low) % 360.0 + low for d in directions)
    if not is_whole_turn(*direction_range):
        wrapped = sorted(directions)
    np.testing.assert_allclose(wrapped, expected_degrees, atol=1e-3)


def test_a_direction_range_wider_than_a_turn_is_an_error():
    schedule = dataclasses.replace(
        packaged_scenarios()["push"].pushes, direction_range=[-2 * math.pi, 2 * math.pi]
    )
    with pytest.raises(ConfigError, match="at most one turn"):
        schedule.validate()


def test_a_periodic_quantity_with_a_worst_end_is_an_error():
    draws = LatinHypercubeDraws(Stratum(0, 2, 0, include_ends=True), np.random.default_rng(0))
    with pytest.raises(ConfigError, match="periodic quantity has no worst end"):
        draws.uniform(-math.pi, math.pi, worst="low", periodic=True)


def test_a_design_with_ends_does_not_depend_on_the_draws_own_seeds():
    """The lattice replaces the jitter inside each band: other disturbance seeds, same draws."""
    design = design_seed(0)
    a = make_walk_config(
        "friction", 1.0, 1.0, seed=1, randomised=True, stratum=Stratum(1, 3, design, True)
    )
    b = make_walk_config(
        "friction", 1.0, 1.0, seed=2, randomised=True, stratum=Stratum(1, 3, design, True)
    )
    assert a.plant.friction == b.plant.friction
    one = LatinHypercubeDraws(Stratum(0, 1, 0, include_ends=True), np.random.default_rng(0))
    assert one.uniform(0.08, 0.15) == pytest.approx(0.115)


@pytest.mark.parametrize("count", [2, 4, 5])
def test_a_corner_design_puts_draw_0_at_the_lowest_friction_and_the_strongest_pushes(count):
    case = packaged_scenarios()["push_friction"]
    corner = _design("push_friction", count, include_ends=True, worst_corner=True)
    assert corner[0].plant.friction == pytest.approx(case.friction_range[0], rel=1e-12)
    np.testing.assert_allclose(_magnitudes(corner[0]), case.pushes.magnitude_range[1], rtol=1e-9)
    # Still a Latin hypercube on the lattice: every quantity meets each of its K values once.
    ends = _design("push_friction", count, include_ends=True)
    lattice = np.linspace(*case.friction_range, count)
    np.testing.assert_allclose(sorted(c.plant.friction for c in corner), lattice, rtol=1e-12)
    for index in range(len(case.pushes.times)):
        magnitudes = sorted(_magnitudes(c)[index] for c in corner)
        np.testing.assert_allclose(magnitudes, sorted(_magnitudes(c)[index] for c in ends))
    # The quantities without a worst end (start times, directions) keep the ends design's draws.
    for a, b in zip(corner, ends, strict=True):
        for push_a, push_b in zip(a.pushes, b.pushes, strict=True):
            assert push_a.start == push_b.start
            direction_a = math.atan2(push_a.force[1], push_a.force[0])
            assert direction_a == pytest.approx(math.atan2(push_b.force[1], push_b.force[0]))


def test_without_the_corner_the_worst_ends_rarely_meet():
    """The motivation: independent permutations pair the ends at random (K = 4: 1 in 16)."""
    case = packaged_scenarios()["push_friction"]
    strongest = case.pushes.magnitude_range[1]
    met = 0
    for seed in range(20):
        for config in _design("push_friction", 4, seed, include_ends=True):
            lowest = config.plant.friction == pytest.approx(case.friction_range[0])
            met += lowest and all(m == pytest.approx(strongest) for m in _magnitudes(config))
        corner = _design("push_friction", 4, seed, include_ends=True, worst_corner=True)[0]
        assert corner.plant.friction == pytest.approx(case.friction_range[0])
    assert met <= 5


@pytest.mark.parametrize("stratum", [Stratum(0, 3, 0, True, True), Stratum(0, 3, 0)])
def test_a_bad_worst_end_is_named_in_every_design(stratum):
    draws = LatinHypercubeDraws(stratum, np.random.default_rng(0))
    with pytest.raises(ConfigError, match=r"worst end .* \['low', 'high'\] or None; got 'top'"):
        draws.uniform(0.0, 1.0, worst="top")


@pytest.mark.parametrize(
    "stratum, match",
    [
        (Stratum(4, 4, 0), r"stratum index must be an integer in \[0, 3\]; got 4"),
        (Stratum(0, 0, 0), r"stratum count must be an integer >= 1; got 0"),
        (Stratum(0, 2, -1), r"stratum design_seed must be an integer >= 0; got -1"),
        (Stratum(0, 2, 0, 1), r"stratum include_ends must be a bool; got 1"),
        (Stratum(0, 2, 0, True, "yes"), r"stratum worst_corner must be a bool; got 'yes'"),
    ],
)
def test_a_bad_stratum_is_named(stratum, match):
    with pytest.raises(ConfigError, match=match):
        stratum.validate()


def test_a_stratum_needs_a_randomised_disturbance():
    with pytest.raises(ConfigError, match="a stratum needs a randomised disturbance"):
        EvaluationRequest({"beta": 1.0}, "friction", stratum=Stratum(0, 2, 0)).validate()
    with pytest.raises(ConfigError, match="a stratum needs a randomised disturbance"):
        make_walk_config("friction", 1.0, 1.0, stratum=Stratum(0, 2, 0))
