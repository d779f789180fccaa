"""The Meshcat replay: one self-contained HTML file with a following camera, a ground,
a looping animation and push arrows; and the live viewer."""

import base64
import logging
import re

import msgpack
import numpy as np
import pytest
from pydrake.geometry import SceneGraph
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import VectorLogSink

from rwalk_drake.robot.humanoid import PlantConfig, add_humanoid_plant
from rwalk_drake.sim.replay import (
    CAMERA_TARGET_PATH,
    GROUND_PATH,
    ReplayRecorder,
    follow_script,
)

THREE_LOOP_REPEAT = 2201  # THREE.LoopRepeat
_COMMAND = re.compile(r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"\)')


def page_commands(html: str) -> list[dict]:
    """The Meshcat commands embedded in a static page (base64 msgpack)."""
    return [
        msgpack.unpackb(base64.b64decode(m.group(1)), raw=False, strict_map_key=False)
        for m in _COMMAND.finditer(html)
    ]


def animation_track(commands: list[dict], path: str, name: str = ".position") -> np.ndarray:
    """The keyframe values of one track of the page's animation, (frames, ...)."""
    for command in commands:
        if command["type"] != "set_animation":
            continue
        for animation in command["animations"]:
            if animation["path"] == path:
                for track in animation["clip"]["tracks"]:
                    if track["name"] == name:
                        return np.array([key["value"] for key in track["keys"]])
    raise AssertionError(f"no {name} track for {path} in the page's animation")


def _animation_options(commands: list[dict]) -> dict:
    return next(c["options"] for c in commands if c["type"] == "set_animation")


def _simulate_robot_thrown_forward(tmp_path, duration=0.4):
    """The humanoid, unactuated, dropped from 0.2 m with 1 m/s forward; its replay."""
    builder = DiagramBuilder()
    parts = add_humanoid_plant(builder, PlantConfig())
    plant = parts.plant
    recorder = ReplayRecorder(builder, parts.scene_graph)
    log = builder.AddSystem(VectorLogSink(plant.num_multibody_states(), 0.01))
    builder.Connect(plant.get_state_output_port(), log.get_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    q = parts.humanoid.standing_positions()
    q[6] += 0.2
    plant.SetPositions(context, q)
    v = np.zeros(plant.num_velocities())
    v[3] = 1.0  # Pelvis translational velocity along world x, m/s.
    plant.SetVelocities(context, v)
    recorder.start()
    simulator.AdvanceTo(duration)
    samples = log.FindLog(simulator.get_context())
    pelvis = samples.data().T[:, 4:7]
    recorder.follow(samples.sample_times(), pelvis)
    recorder.add_arrow("push_0", 0.1, 0.2, lambda t: np.array([0.0, 0.0, 1.0]), [0, 80, 0], 0.32)
    path = recorder.save(tmp_path / "replay.html")
    return recorder, path, pelvis


def test_camera_target_moves_with_the_robot(tmp_path):
    _, path, pelvis = _simulate_robot_thrown_forward(tmp_path)
    commands = page_commands(path.read_text())
    target = animation_track(commands, CAMERA_TARGET_PATH)
    travel = pelvis[-1, 0] - pelvis[0, 0]
    assert travel > 0.3  # The robot did move forward ...
    assert target[0, 0] == pytest.approx(pelvis[0, 0], abs=1e-6)
    # ... and the camera target followed it (smoothed, so with some lag).
    assert target[-1, 0] - target[0, 0] > 0.3 * travel
    assert target[-1, 0] <= pelvis[:, 0].max() + 1e-6
    assert np.all(np.diff(target[:, 0]) >= -1e-9)
    assert np.ptp(target[:, 1]) < 0.05  # No sideways drift for a straight push.


def test_page_has_ground_loop_arrows_follow_script_and_no_external_request(tmp_path):
    recorder, path, _ = _simulate_robot_thrown_forward(tmp_path)
    html = path.read_text()
    commands = page_commands(html)
    objects = {c["path"] for c in commands if c["type"] == "set_object"}
    assert f"{GROUND_PATH}/slab" in objects
    assert sum(path.startswith(f"{GROUND_PATH}/lines_") for path in objects) > 10
    assert "/disturbances/push_0/shaft" in objects
    assert "/disturbances/push_0/tip" in objects
    visible = animation_track(commands, "/disturbances/push_0", ".visible")
    assert visible.any() and not visible.all()  # Shown only while the push acts.
    options = _animation_options(commands)
    assert options["loopMode"] == THREE_LOOP_REPEAT
    assert options["repetitions"] > 1000
    assert follow_script() in html
    assert CAMERA_TARGET_PATH in follow_script()
    assert not re.search(r"<script[^>]*src\s*=\s*[\"']?https?://", html)
    assert not re.search(r"<link[^>]*href\s*=\s*[\"']?https?://", html)
    assert recorder.meshcat.web_url().startswith("http://localhost:")


def test_a_recording_only_meshcat_is_not_announced_a_live_one_is(caplog, monkeypatch):
    # Without the filter that the rwalk command line adds for the whole process
    # (an earlier test in this process may have added it).
    monkeypatch.setattr(logging.getLogger("drake"), "filters", [])
    caplog.set_level(logging.INFO, logger="drake")
    builder = DiagramBuilder()
    parts = add_humanoid_plant(builder, PlantConfig())
    ReplayRecorder(builder, parts.scene_graph)
    assert not [r for r in caplog.records if "Meshcat listening" in r.getMessage()]
    # Created after the quiet one: the filter did not outlive its creation.
    live_builder = DiagramBuilder()
    live = ReplayRecorder(live_builder, live_builder.AddSystem(SceneGraph()), live=True)
    announced = [r.getMessage() for r in caplog.records if "Meshcat listening" in r.getMessage()]
    assert announced == [f"Meshcat listening for connections at {live.meshcat.web_url()}"]


def test_live_recorder_draws_while_simulating():
    builder = DiagramBuilder()
    parts = add_humanoid_plant(builder, PlantConfig())
    recorder = ReplayRecorder(builder, parts.scene_graph, live=True)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    plant_context = parts.plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    parts.plant.SetPositions(plant_context, parts.humanoid.standing_positions())
    recorder.start()
    simulator.AdvanceTo(0.05)
    recorder.publish()
    recorder.publish()  # A second call does nothing.
    assert recorder.meshcat.HasPath("/drake/visualizer/humanoid/pelvis")
    assert recorder.meshcat.HasPath(GROUND_PATH)


def test_stand_meshcat_serves_a_live_viewer_on_loopback(tmp_path, capsys):
    from rwalk_drake.cli.main import main

    status = main(["stand", "--duration", "0.1", "--meshcat", "--out", str(tmp_path)])
    assert status == 0
    out = capsys.readouterr().out
    url = re.search(r"Meshcat at (http://\S+)", out)
    assert url, out
    assert re.match(r"http://(localhost|127\.0\.0\.1):\d+$", url.group(1))


@pytest.mark.slow
def test_walk_replay_follows_the_com(tmp_path):
    from rwalk_drake.experiment.scenarios import make_walk_config
    from rwalk_drake.sim.rollout import run_rollout

    config = make_walk_config("push", 1.0, 1.0, duration=0.4)
    rollout = run_rollout(config, html=tmp_path / "replay.html")
    commands = page_commands(rollout.html.read_text())
    target = animation_track(commands, CAMERA_TARGET_PATH)
    com = rollout.arrays["com_position"]
    assert target[0] == pytest.approx(com[0], abs=1e-6)
    assert len(target) == pytest.approx(32 * rollout.arrays["time"][-1], abs=2)
    assert np.ptp(target, axis=0).max() > 0.0  # It moves with the CoM.


def test_tune_meshcat_hands_a_live_viewer_to_the_best_rollout(tmp_path, monkeypatch, capsys):
    import argparse

    from rwalk_drake.cli import tuning as cli_tuning
    from rwalk_drake.experiment import evaluation
    from rwalk_drake.experiment.scenarios import ExperimentConfig
    from rwalk_drake.tuning.tuner import TuningConfig

    seen = {}

    def fake_evaluate(request, **kwargs):
        seen.update(kwargs, request=request)
        return {}

    monkeypatch.setattr(evaluation, "evaluate", fake_evaluate)
    args = argparse.Namespace(command="tune", meshcat=True)
    replay = cli_tuning._replay_writer(TuningConfig(), ExperimentConfig(), args)
    replay({"alpha": 1.0, "beta": 0.0, "gamma": 0.0}, tmp_path / "best_replay.html")
    assert seen["html"] == tmp_path / "best_replay.html"
    assert seen["meshcat"] is not None
    assert seen["request"].weights == {"alpha": 1.0, "beta": 0.0, "gamma": 0.0}
    assert seen["meshcat"].web_url() in capsys.readouterr().out
