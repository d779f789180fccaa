"""Closed-loop balance under the whole-body iLQG controller (the issue's tests).

One simulation serves both tests, to keep the wall time down (the controller
runs about 6x slower than real time on this machine): the robot stands
undisturbed for STAND_S = 5 s (the standing test looks only at that window),
then a lateral push of 5 N s on the torso (50 N for 0.1 s along +y, at the
torso frame's point 0.15 m up) starts at t = 5 s, and the run goes on for
RECOVER_S = 2 s (the push test looks at that window). Pushing after the
standing window, rather than in the middle of one 5 s run, keeps the 5 s of
undisturbed standing that the issue asks for; one 7 s run costs less than two
runs of 5 s and 2.5 s (the start-up solve and the first second of settling
are paid once).

The state is logged at every plant step (0.002 s), so a foot lift is seen
even if it lasts one step. "On the ground" means every corner of the sole is
below LIFT_THRESHOLD_M (the standing pose sinks them 1 mm into the ground).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantValueSource, VectorLogSink

from rwalk_drake.control.ilqg_controller import (
    IlqgController,
    SolverStatistics,
    solve_time_statistics,
)
from rwalk_drake.robot.humanoid import SIDES, PlantConfig, add_humanoid_plant
from rwalk_drake.sim.push_disturbance import Push, PushDisturbance

pytestmark = pytest.mark.slow

PLANT_DT = 0.002
STAND_S = 5.0
RECOVER_S = 2.0
PUSH = Push(body="torso", start=STAND_S, duration=0.1, force=[0.0, 50.0, 0.0])
LIFT_THRESHOLD_M = 0.002  # a corner above this is off the ground, m
PELVIS_HEIGHT_TOLERANCE_M = 0.02
PELVIS_LATERAL_TOLERANCE_M = 0.03


@dataclasses.dataclass
class ClosedLoop:
    time: np.ndarray  # (n,), s
    state: np.ndarray  # (n, 55)
    actuation: np.ndarray  # (m, 21), N m
    corner_heights: dict[str, np.ndarray]  # side -> (n, 4), m
    effort_limit: np.ndarray
    failures: int
    solves: int
    solve_ms: dict[str, float]

    @property
    def pelvis(self) -> np.ndarray:
        """Pelvis position (n, 3), m."""
        return self.state[:, 4:7]

    def window(self, t_from: float, t_to: float) -> np.ndarray:
        return (self.time >= t_from - 1e-9) & (self.time <= t_to + 1e-9)


@pytest.fixture(scope="module")
def closed_loop() -> ClosedLoop:
    return simulate()


def simulate() -> ClosedLoop:
    """Stand STAND_S, push, recover RECOVER_S; the logged run."""
    builder = DiagramBuilder()
    parts = add_humanoid_plant(builder, PlantConfig(time_step=PLANT_DT))
    plant, humanoid = parts.plant, parts.humanoid
    controller = builder.AddSystem(IlqgController())
    builder.Connect(plant.get_state_output_port(), controller.get_state_input_port())
    builder.Connect(controller.get_actuation_output_port(), plant.get_actuation_input_port())
    plan = builder.AddSystem(
        ConstantValueSource(AbstractValue.Make(controller.standing_reference()))
    )
    builder.Connect(plan.get_output_port(), controller.get_walking_plan_input_port())
    push = builder.AddSystem(PushDisturbance(plant, [PUSH]))
    builder.Connect(
        push.get_applied_spatial_force_output_port(),
        plant.get_applied_spatial_force_input_port(),
    )
    state_log = builder.AddSystem(VectorLogSink(plant.num_multibody_states(), PLANT_DT))
    builder.Connect(plant.get_state_output_port(), state_log.get_input_port())
    torque_log = builder.AddSystem(VectorLogSink(plant.num_actuators(), PLANT_DT))
    builder.Connect(controller.get_actuation_output_port(), torque_log.get_input_port())
    statistics_port = controller.get_solver_statistics_output_port()
    solver_log = builder.AddSystem(VectorLogSink(statistics_port.size(), controller.control_period))
    builder.Connect(statistics_port, solver_log.get_input_port())
    diagram = builder.Build()

    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant.SetPositions(plant.GetMyMutableContextFromRoot(context), humanoid.standing_positions())
    simulator.AdvanceTo(STAND_S + RECOVER_S)

    log = state_log.FindLog(context)
    state = log.data().T.copy()
    plant_context = plant.CreateDefaultContext()
    heights = {side: np.empty((state.shape[0], 4)) for side in SIDES}
    for i, x in enumerate(state):
        plant.SetPositions(plant_context, x[: plant.num_positions()])
        for side in SIDES:
            heights[side][i] = humanoid.sole_corners_in_world(plant_context, side)[:, 2]
    # Every logged solve, and the latest one (it may fall after the last publish).
    final = statistics_port.Eval(controller.GetMyContextFromRoot(context))
    statistics = np.vstack([solver_log.FindLog(context).data().T, final])
    latest = SolverStatistics(final)
    return ClosedLoop(
        time=log.sample_times().copy(),
        state=state,
        actuation=torque_log.FindLog(context).data().T.copy(),
        corner_heights=heights,
        effort_limit=humanoid.effort_limit.copy(),
        failures=int(latest.failures),
        solves=int(latest.solves),
        solve_ms=solve_time_statistics(statistics),
    )


def test_the_run_is_complete_and_the_controller_never_failed(closed_loop):
    run = closed_loop
    assert run.time[-1] == pytest.approx(STAND_S + RECOVER_S)
    assert np.all(np.isfinite(run.state))
    expected_solves = 1 + round((STAND_S + RECOVER_S) / 0.01)  # start-up + every 0.01 s
    assert abs(run.solves - expected_solves) <= 1, run.solves
    assert run.failures == 0
    assert np.all(np.abs(run.actuation) <= run.effort_limit + 1e-9)


def test_stands_five_seconds_with_the_pelvis_within_two_centimetres(closed_loop):
    run = closed_loop
    standing = run.window(0.0, STAND_S)
    assert run.time[standing][-1] >= STAND_S - 1e-9
    z = run.pelvis[standing, 2]
    drift = np.abs(z - z[0])
    i = int(drift.argmax())
    assert drift[i] < PELVIS_HEIGHT_TOLERANCE_M, (
        f"pelvis height moved {drift[i]:.4f} m from {z[0]:.4f} m at t = {run.time[i]:.3f} s"
    )
    # And it did not wander horizontally either, nor lift a foot.
    xy = run.pelvis[standing, :2]
    wander = np.linalg.norm(xy - xy[0], axis=1).max()
    assert wander < 0.02, f"pelvis wandered {wander:.4f} m horizontally while standing"
    for side in SIDES:
        top = run.corner_heights[side][standing].max()
        assert top < LIFT_THRESHOLD_M, f"{side} sole corner rose to {top:.4f} m while standing"


def test_recovers_from_a_lateral_push_of_five_newton_seconds(closed_loop):
    run = closed_loop
    assert PUSH.impulse == pytest.approx(5.0)
    before = run.window(PUSH.start - 0.1, PUSH.start)
    after_push = run.window(PUSH.start, STAND_S + RECOVER_S)
    settled = run.window(STAND_S + RECOVER_S - 0.5, STAND_S + RECOVER_S)
    z0 = run.pelvis[run.window(0.0, 0.0), 2][0]
    y_before = run.pelvis[before, 1].mean()
    y = run.pelvis[after_push, 1]

    # The push did move the robot (the test is not vacuous) ...
    peak = np.abs(y - y_before).max()
    assert peak > 0.002, f"the push moved the pelvis only {peak:.4f} m laterally"
    # ... no foot left the ground for more than a moment ...
    for side in SIDES:
        heights = run.corner_heights[side][after_push]
        top = heights.max()
        assert top < 0.01, f"{side} sole corner rose to {top:.4f} m after the push"
        off = (heights > LIFT_THRESHOLD_M).any(axis=1).sum() * PLANT_DT
        assert off < 0.1, f"{side} sole off the ground for {off:.3f} s after the push"
    # ... and the pelvis came back: height within 2 cm of the start, lateral
    # within 3 cm of where it stood before the push.
    dz = np.abs(run.pelvis[settled, 2] - z0).max()
    assert dz < PELVIS_HEIGHT_TOLERANCE_M, f"pelvis height {dz:.4f} m off after the push"
    dy = np.abs(run.pelvis[settled, 1] - y_before).max()
    assert dy < PELVIS_LATERAL_TOLERANCE_M, f"pelvis {dy:.4f} m to the side after the push"
    dz_all = np.abs(run.pelvis[after_push, 2] - z0).max()
    assert dz_all < PELVIS_HEIGHT_TOLERANCE_M, f"pelvis height {dz_all:.4f} m off during recovery"
