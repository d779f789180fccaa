"""The humanoid model and its plant: sizes, masses, contact, standing pose, names."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder

from rwalk_drake.common.errors import ConfigError, ModelError
from rwalk_drake.robot.humanoid import SIDES, SOLE_CORNERS, PlantConfig, add_humanoid_plant


@pytest.fixture(scope="module")
def parts():
    builder = DiagramBuilder()
    parts = add_humanoid_plant(builder, PlantConfig(), use_sampled_output_ports=False)
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = parts.plant.GetMyMutableContextFromRoot(context)
    parts.plant.SetPositions(plant_context, parts.humanoid.standing_positions())
    return parts, plant_context


def test_dimensions(parts):
    (p, _) = parts
    assert p.plant.num_positions() == 28
    assert p.plant.num_velocities() == 27
    assert p.plant.num_actuators() == 21
    assert len(p.humanoid.actuated_joint_names) == 21


def test_mass_and_height_inside_documented_ranges(parts):
    (p, ctx) = parts
    h = p.humanoid
    assert 40.0 <= h.total_mass <= 60.0
    assert h.total_mass == pytest.approx(52.9, abs=0.05)  # models/README.md
    # Head: a sphere of radius 0.09 m centred 0.44 m above the torso frame.
    head_top = p.plant.EvalBodyPoseInWorld(ctx, h.torso).translation()[2] + 0.44 + 0.09
    assert 1.3 <= head_top <= 1.5
    assert 0.7 <= h.standing_com_height <= 0.85
    assert h.foot_separation == pytest.approx(0.18, abs=1e-9)


def test_sole_corners_where_readme_says(parts):
    (p, ctx) = parts
    h = p.humanoid
    for side, y_centre in (("left", 0.09), ("right", -0.09)):
        corners = h.sole_corners_in_world(ctx, side)
        expected = SOLE_CORNERS + [0.0, y_centre, -0.001]
        np.testing.assert_allclose(corners, expected, atol=1e-9, err_msg=side)


def test_sole_facts_are_the_models_contact_spheres():
    """SOLE_SIZE and SOLE_CORNERS are where the SDFormat file puts the contact spheres."""
    from pydrake.geometry import Sphere

    from rwalk_drake.robot.humanoid import SOLE_SIZE

    builder = DiagramBuilder()
    parts = add_humanoid_plant(builder, PlantConfig())
    inspector = parts.scene_graph.model_inspector()
    for side in SIDES:
        foot = parts.humanoid.foot_bodies[side]
        X_FS = parts.humanoid.sole_frames[side].GetFixedPoseInBodyFrame()
        bottoms = []
        for geometry in parts.plant.GetCollisionGeometriesForBody(foot):
            shape = inspector.GetShape(geometry)
            assert isinstance(shape, Sphere)
            centre_in_sole = X_FS.inverse().multiply(
                inspector.GetPoseInFrame(geometry).translation()
            )
            bottoms.append(centre_in_sole - [0.0, 0.0, shape.radius()])
        bottoms = np.array(sorted(map(tuple, bottoms)))
        np.testing.assert_allclose(bottoms, np.array(sorted(map(tuple, SOLE_CORNERS))), atol=1e-9)
        np.testing.assert_allclose(np.ptp(bottoms[:, :2], axis=0), SOLE_SIZE, atol=1e-9)


def test_standing_pose_has_eight_contacts_and_com_inside_support(parts):
    (p, ctx) = parts
    results = p.plant.get_contact_results_output_port().Eval(ctx)
    assert results.num_point_pair_contacts() == 8
    bodies = {
        p.plant.get_body(results.point_pair_contact_info(i).bodyB_index()).name() for i in range(8)
    } | {
        p.plant.get_body(results.point_pair_contact_info(i).bodyA_index()).name() for i in range(8)
    }
    assert {"left_foot", "right_foot"} <= bodies
    com = p.plant.CalcCenterOfMassPositionInWorld(ctx)
    corners = np.vstack([p.humanoid.sole_corners_in_world(ctx, s) for s in SIDES])
    assert corners[:, 0].min() < com[0] < corners[:, 0].max()
    assert corners[:, 1].min() < com[1] < corners[:, 1].max()


def test_joint_limits_and_torque_limits(parts):
    (p, _) = parts
    h = p.humanoid
    assert np.all(h.position_lower < h.position_upper)
    assert np.all(h.effort_limit > 0) and np.all(np.isfinite(h.effort_limit))
    q = h.standing_positions()
    angles = h.actuated_positions(q)
    assert np.all(angles >= h.position_lower) and np.all(angles <= h.position_upper)
    assert h.effort_limit[h.actuator_index("left_knee")] == 150.0


def test_names_resolve(parts):
    (p, _) = parts
    h = p.humanoid
    assert h.pelvis.name() == "pelvis"
    assert h.torso.name() == "torso"
    assert h.sole_frames["left"].name() == "left_sole"
    assert h.joint("right_ankle_x").name() == "right_ankle_x"


@pytest.mark.parametrize(
    ("call", "pattern"),
    [
        (lambda h: h.joint("knee"), r"Joint 'knee' not found\. Valid names are: \[.*left_knee"),
        (lambda h: h.frame("sole"), r"Frame 'sole' not found\. Valid names are: \[.*left_sole"),
        (lambda h: h.body("foot"), r"Body 'foot' not found\. Valid names are: \[.*left_foot"),
    ],
)
def test_unknown_names_list_valid_ones(parts, call, pattern):
    (p, _) = parts
    with pytest.raises(ModelError, match=pattern):
        call(p.humanoid)


@pytest.mark.parametrize(
    ("config", "pattern"),
    [
        (PlantConfig(time_step=0.0), r"plant\.time_step must be a finite number > 0 s"),
        (PlantConfig(time_step=-0.001), r"plant\.time_step must be a finite number > 0 s"),
        (PlantConfig(friction=-0.1), r"plant\.friction must be a finite number >= 0"),
        (PlantConfig(friction=math.nan), r"plant\.friction must be a finite number >= 0"),
        (
            PlantConfig(discrete_contact_approximation="tamsi"),
            r"'tamsi' is not valid\. Valid values are: \['sap', 'similar', 'lagged'\]",
        ),
    ],
)
def test_bad_plant_config(config, pattern):
    with pytest.raises(ConfigError, match=pattern):
        add_humanoid_plant(DiagramBuilder(), config)


def test_missing_model_file(tmp_path):
    with pytest.raises(ModelError, match="robot model file not found"):
        add_humanoid_plant(DiagramBuilder(), PlantConfig(model_file=str(tmp_path / "none.sdf")))


def test_invalid_model_file(tmp_path):
    path = tmp_path / "broken.sdf"
    path.write_text("<sdf version='1.9'><model name='x'><link name='a'></model>")
    with pytest.raises(ModelError, match="cannot load robot model"):
        add_humanoid_plant(DiagramBuilder(), PlantConfig(model_file=str(path)))


def test_unreadable_model_file(tmp_path):
    path = tmp_path / "folder.sdf"
    path.mkdir()
    with pytest.raises(ModelError, match="not found"):
        add_humanoid_plant(DiagramBuilder(), PlantConfig(model_file=str(path)))


def test_ground_friction_is_the_effective_coefficient():
    builder = DiagramBuilder()
    parts = add_humanoid_plant(builder, PlantConfig(friction=0.3))
    inspector = parts.scene_graph.model_inspector()
    foot = parts.humanoid.foot_bodies["left"]
    for geometry_id in parts.plant.GetCollisionGeometriesForBody(foot):
        friction = inspector.GetProximityProperties(geometry_id).GetProperty(
            "material", "coulomb_friction"
        )
        assert friction.static_friction() == pytest.approx(0.3)
        assert friction.dynamic_friction() == pytest.approx(0.3)
