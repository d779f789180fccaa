"""Real touchdowns: detection from sole heights, matching to the plan, and a
recorded walk checked against the plant's own contact results."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import EventStatus

from rwalk_drake.robot.humanoid import SIDES
from rwalk_drake.sim.diagram import WalkConfig, build_walking_diagram
from rwalk_drake.sim.touchdowns import (
    TouchdownConfig,
    detect_touchdowns,
    find_touchdowns,
    match_touchdowns,
)


def test_a_touchdown_is_the_first_contact_after_the_foot_was_in_the_air():
    times = np.arange(10) * 0.01
    # Left: on the ground, lifts, lands between samples 6 and 7 (height 0.01 -> -0.01:
    # crosses 0 half-way). Right: on the ground all along, skimming 2 mm up
    # (below the lift height: no touchdown).
    left = [-0.001, -0.001, 0.01, 0.03, 0.04, 0.03, 0.01, -0.01, -0.001, -0.001]
    right = [-0.001, 0.001, 0.002, 0.002, 0.001, -0.001, -0.001, -0.001, -0.001, -0.001]
    t, side, rows = detect_touchdowns(times, np.array([left, right]).T, TouchdownConfig())
    assert side.tolist() == [0]
    assert rows.tolist() == [7]
    assert t[0] == pytest.approx(0.065)


def test_a_foot_in_the_air_at_the_start_touches_down_once():
    times = np.arange(5) * 0.01
    heights = np.array([[0.05, 0.03, 0.01, -0.001, -0.001], [-0.001] * 5]).T
    t, side, _ = detect_touchdowns(times, heights, TouchdownConfig())
    assert side.tolist() == [0]
    assert 0.02 < t[0] <= 0.03


def test_matching_takes_the_nearest_planned_touchdown_of_the_same_foot_once():
    real_t = np.array([0.65, 1.27, 1.30, 2.5])
    real_side = np.array([1, 0, 0, 1])
    planned_t = np.array([0.6, 1.2, 1.8])
    planned_side = np.array([1, 0, 1])
    matched = match_touchdowns(real_t, real_side, planned_t, planned_side, window=0.3)
    # The second left touchdown (a hop) finds its planned one taken; the last
    # one is too late for the planned right touchdown at 1.8 s.
    assert matched.tolist() == [0, 1, -1, -1]


@pytest.mark.slow
def test_touchdowns_from_the_log_agree_with_the_plants_contact_results():
    walking = build_walking_diagram(WalkConfig(duration=2.6))
    plant, humanoid = walking.plant, walking.humanoid
    simulator = Simulator(walking.diagram)
    root = simulator.get_mutable_context()
    plant.SetPositions(plant.GetMyMutableContextFromRoot(root), humanoid.standing_positions())
    feet = {humanoid.foot_bodies[side].index(): j for j, side in enumerate(SIDES)}
    contact_log: list[tuple[float, bool, bool]] = []

    def record(context) -> EventStatus:
        results = plant.get_contact_results_output_port().Eval(plant.GetMyContextFromRoot(context))
        touching = [False, False]
        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            for body in (info.bodyA_index(), info.bodyB_index()):
                if body in feet:
                    touching[feet[body]] = True
        contact_log.append((context.get_time(), *touching))
        return EventStatus.Succeeded()

    simulator.set_monitor(record)
    simulator.Initialize()
    simulator.AdvanceTo(2.6)

    # Touchdowns the plant shows: a foot with no contact for at least 0.02 s
    # that touches again (the time of its first contact sample).
    log = np.array(contact_log)
    expected: list[tuple[float, int]] = []
    for j in range(2):
        touching = log[:, 1 + j] > 0.5
        airborne_since = None
        for t, on in zip(log[:, 0], touching, strict=True):
            if not on and airborne_since is None:
                airborne_since = t
            elif on and airborne_since is not None:
                if t - airborne_since >= 0.02 and airborne_since > 0.0:
                    expected.append((float(t), j))
                airborne_since = None
    expected.sort()
    assert len(expected) >= 2, "the walk should take steps"

    state_log = walking.state_log.FindLog(root)
    found = find_touchdowns(
        humanoid, state_log.sample_times(), state_log.data().T, np.zeros(0), np.zeros(0, int)
    )
    assert found.side.tolist() == [side for _, side in expected]
    np.testing.assert_allclose(found.time, [t for t, _ in expected], atol=0.012)
