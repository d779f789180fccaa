"""The push system: force only inside its window and on its body; the plant feels it."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from rwalk_drake.common.errors import ConfigError, ModelError
from rwalk_drake.robot.humanoid import PlantConfig, add_humanoid_plant
from rwalk_drake.sim.push_disturbance import Push, PushDisturbance


@pytest.fixture(scope="module")
def plant_parts():
    builder = DiagramBuilder()
    parts = add_humanoid_plant(builder, PlantConfig())
    return parts


def test_output_only_inside_the_window_and_on_the_named_body(plant_parts):
    plant = plant_parts.plant
    push = PushDisturbance(plant, [Push(body="torso", start=0.5, duration=0.1, force=[0, 50, 0])])
    assert push.get_applied_spatial_force_output_port().get_name() == "applied_spatial_force"
    context = push.CreateDefaultContext()
    torso = plant.GetBodyByName("torso").index()
    for t, active in ((0.0, False), (0.499, False), (0.5, True), (0.55, True), (0.6, False)):
        context.SetTime(t)
        forces = push.get_applied_spatial_force_output_port().Eval(context)
        assert len(forces) == (1 if active else 0), t
        if active:
            assert forces[0].body_index == torso
            np.testing.assert_allclose(forces[0].F_Bq_W.translational(), [0, 50, 0])
            np.testing.assert_allclose(forces[0].F_Bq_W.rotational(), [0, 0, 0])


def test_the_plant_receives_the_impulse():
    """In the air, the CoM's horizontal velocity changes by impulse / total mass."""
    builder = DiagramBuilder()
    parts = add_humanoid_plant(builder, PlantConfig(time_step=0.001))
    plant = parts.plant
    push = builder.AddSystem(
        PushDisturbance(plant, [Push(body="torso", start=0.05, duration=0.1, force=[20, 50, 0])])
    )
    builder.Connect(push.get_output_port(), plant.get_applied_spatial_force_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    root = simulator.get_mutable_context()
    context = plant.GetMyMutableContextFromRoot(root)
    q = parts.humanoid.standing_positions()
    q[6] += 2.0  # Two metres up: no contact during the 0.2 s.
    plant.SetPositions(context, q)
    simulator.AdvanceTo(0.2)
    v = plant.CalcCenterOfMassTranslationalVelocityInWorld(context)
    mass = parts.humanoid.total_mass
    np.testing.assert_allclose(v[:2], np.array([20.0, 50.0]) * 0.1 / mass, rtol=0.02)


def test_bad_push(plant_parts):
    with pytest.raises(ModelError, match=r"Push body 'head' not found\. Valid names are"):
        PushDisturbance(plant_parts.plant, [Push(body="head")])
    with pytest.raises(ConfigError, match="push duration must be a finite number > 0 s"):
        PushDisturbance(plant_parts.plant, [Push(duration=0.0)])
    with pytest.raises(ConfigError, match="push force must be 3 finite numbers"):
        PushDisturbance(plant_parts.plant, [Push(force=[1.0, float("nan"), 0.0])])
