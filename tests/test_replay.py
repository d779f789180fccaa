"""The Meshcat replay: a recording in one self-contained HTML file, with push arrows."""

import re

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from rwalk_drake.robot.humanoid import PlantConfig, add_humanoid_plant
from rwalk_drake.sim.replay import ReplayRecorder


def test_arrow_is_in_the_scene_and_the_page_is_self_contained(tmp_path):
    builder = DiagramBuilder()
    parts = add_humanoid_plant(builder, PlantConfig())
    recorder = ReplayRecorder(builder, parts.scene_graph)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    plant_context = parts.plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    parts.plant.SetPositions(plant_context, parts.humanoid.standing_positions())
    recorder.start()
    simulator.AdvanceTo(0.3)
    recorder.add_arrow("push_0", 0.1, 0.2, lambda t: np.array([0.0, 0.0, 1.0]), [0, 80, 0], 0.32)
    path = recorder.save(tmp_path / "replay.html")
    assert recorder.meshcat.HasPath("/disturbances/push_0/shaft")
    assert recorder.meshcat.HasPath("/disturbances/push_0/tip")
    html = path.read_text()
    assert "embedded-json" in html
    assert not re.search(r"<script[^>]*src\s*=\s*[\"']?https?://", html)
