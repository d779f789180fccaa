"""The plant-side model errors: inertia and damping in the simulated plant's context only."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.multibody.tree import RotationalInertia, SpatialInertia
from pydrake.systems.framework import DiagramBuilder

from rwalk_drake.common.errors import ConfigError
from rwalk_drake.robot.humanoid import PlantConfig, add_humanoid_plant
from rwalk_drake.robot.model_errors import (
    ModelErrors,
    actuated_joints,
    apply_model_errors,
    body_scales,
    delay_steps,
    perturbed_inertia,
    scaled_bodies,
)

ERRORS = ModelErrors(
    payload_mass=3.0,
    payload_offset=[-0.05, 0.02, 0.15],
    mass_scale_range=[-0.1, 0.1],
    inertia_scale_range=[-0.2, 0.0],
    torso_com_offset=[0.02, 0.0, -0.01],
    joint_damping=0.5,
)


@pytest.fixture(scope="module")
def parts():
    builder = DiagramBuilder()
    parts = add_humanoid_plant(builder, PlantConfig())
    builder.Build()
    return parts


def _inertias(plant, context, bodies):
    return {b.name(): b.CalcSpatialInertiaInBodyFrame(context).CopyToFullMatrix6() for b in bodies}


def test_no_error_is_no_change(parts):
    plant, instance = parts.plant, parts.humanoid.model_instance
    assert not ModelErrors().any()
    context = plant.CreateDefaultContext()
    bodies = scaled_bodies(plant, instance)
    before = _inertias(plant, context, bodies)
    apply_model_errors(plant, context, instance, ModelErrors(), seed=3)
    after = _inertias(plant, context, bodies)
    for name, matrix in before.items():
        np.testing.assert_array_equal(after[name], matrix)


def test_errors_change_the_context_and_not_the_plants_defaults(parts):
    plant, humanoid = parts.plant, parts.humanoid
    bodies = scaled_bodies(plant, humanoid.model_instance)
    context = plant.CreateDefaultContext()
    apply_model_errors(plant, context, humanoid.model_instance, ERRORS, seed=7)
    scales = body_scales(ERRORS, bodies, seed=7)
    for body in bodies:
        e_mass, e_inertia = scales[body.name()]
        assert -0.1 <= e_mass <= 0.1 and -0.2 <= e_inertia <= 0.0
        payload = ERRORS.payload_mass if body.name() == "torso" else 0.0
        assert body.get_mass(context) == pytest.approx(
            body.default_mass() * (1 + e_mass) + payload, rel=1e-12
        )
    nominal_mass = plant.CalcTotalMass(plant.CreateDefaultContext())
    assert nominal_mass == pytest.approx(humanoid.total_mass, rel=1e-12)
    assert plant.CalcTotalMass(context) != pytest.approx(nominal_mass, abs=1.0)
    for joint in actuated_joints(plant, humanoid.model_instance):
        assert joint.GetDampingVector(context)[0] == pytest.approx(
            joint.default_damping_vector()[0] + 0.5
        )
    # The per-body draws: the same seed gives the same numbers, another does not.
    assert body_scales(ERRORS, bodies, seed=7) == scales
    assert body_scales(ERRORS, bodies, seed=8) != scales


def test_a_one_value_range_scales_every_body_alike(parts):
    bodies = scaled_bodies(parts.plant, parts.humanoid.model_instance)
    scales = body_scales(ModelErrors(mass_scale_range=[0.05, 0.05]), bodies, seed=1)
    assert set(scales.values()) == {(0.05, 0.0)}


def test_perturbed_inertia_adds_the_payload_about_the_combined_centre():
    central = RotationalInertia(0.3, 0.25, 0.1, 0.01, 0.0, -0.02)
    nominal = SpatialInertia.MakeFromCentralInertia(15.0, [0.0, 0.0, 0.2], central)
    p = np.array([-0.05, 0.02, 0.15])
    result = perturbed_inertia(nominal, (0.1, -0.2), com_offset=np.array([0.02, 0.0, 0.0]),
                               payload=(3.0, p))  # fmt: skip
    body_com = np.array([0.02, 0.0, 0.2])
    assert result.get_mass() == pytest.approx(15.0 * 1.1 + 3.0)
    np.testing.assert_allclose(result.get_com(), (16.5 * body_com + 3.0 * p) / 19.5)

    # About the body origin: the scaled central inertia shifted, plus the point mass.
    def about_origin(m, c, I_c):
        return I_c + m * (c @ c * np.eye(3) - np.outer(c, c))

    expected = about_origin(16.5, body_com, 0.8 * central.CopyToFullMatrix3()) + about_origin(
        3.0, p, np.zeros((3, 3))
    )
    np.testing.assert_allclose(result.CalcRotationalInertia().CopyToFullMatrix3(), expected,
                               atol=1e-12)  # fmt: skip


@pytest.mark.parametrize(
    ("errors", "field"),
    [
        (ModelErrors(payload_mass=-1.0), "model_errors.payload_mass must be a finite number >= 0"),
        (ModelErrors(inertia_scale_range=[-1.0, 0.1]), "model_errors.inertia_scale_range"),
        (ModelErrors(mass_scale_range=[-1.5, 0.1]), "model_errors.mass_scale_range"),
        (ModelErrors(actuation_delay=0.003), "model_errors.actuation_delay must be a multiple"),
        (ModelErrors(coulomb_velocity=0.0), "model_errors.coulomb_velocity"),
        (ModelErrors(torque_noise=-0.1), "model_errors.torque_noise"),
    ],
)
def test_bad_errors_are_refused_naming_the_field(errors, field):
    with pytest.raises(ConfigError, match=field) as info:
        errors.validate(time_step=0.002)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("delay, steps", [(0.0, 0), (0.004, 2), (0.006, 3), (0.1, 50)])
def test_a_delay_of_whole_steps_is_accepted_as_its_step_count(delay, steps):
    ModelErrors(actuation_delay=delay).validate(time_step=0.002)  # raises if refused
    assert delay_steps("model_errors.actuation_delay", delay, 0.002) == steps
