"""The humanoid's two files side by side: MuJoCo rollouts in Drake's coordinates,
and walking states recorded from the closed loop, for the model-agreement tests."""

from __future__ import annotations

import mujoco
import numpy as np

from rwalk_drake.robot.humanoid import Humanoid
from rwalk_drake.robot.mujoco_state_map import MujocoStateMap

#: Times (s) of the recorded walking states: double support, single support on
#: each foot, a touch-down (the walk of ``WalkConfig()``, first 1.5 s).
WALKING_TIMES = (0.4, 0.7, 1.0, 1.3)
#: Steps of the rollouts compared (0.2 s, the controller's horizon).
ROLLOUT_STEPS = 20


def state_map(model: mujoco.MjModel, humanoid: Humanoid) -> MujocoStateMap:
    """The map between the Drake plant of ``humanoid`` and the MuJoCo ``model``."""
    joints = humanoid.actuated_joints
    return MujocoStateMap(
        model,
        [j.name() for j in joints],
        np.array([j.position_start() for j in joints]),
        np.array([j.velocity_start() for j in joints]),
    )


def mujoco_rollout(
    model: mujoco.MjModel, smap: MujocoStateMap, x0: np.ndarray, torques: np.ndarray
) -> np.ndarray:
    """States (len(torques), nq + nv) in Drake's coordinates after each ``mj_step``."""
    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:] = smap.to_mujoco(x0)
    states = []
    for u in torques:
        data.ctrl[:] = u
        mujoco.mj_step(model, data)
        states.append(smap.from_mujoco(data.qpos, data.qvel))
    return np.array(states)


def record_walking() -> tuple[np.ndarray, np.ndarray]:
    """Closed-loop walking (Drake plant and controller) for 1.5 s, logged at 0.01 s.

    Returns:
        ``(states, torques)``: (151, 55) plant states, (151, 21) the controller's
        torques, N m, at t = 0, 0.01, ... s.
    """
    from rwalk_drake.sim.diagram import WalkConfig
    from rwalk_drake.sim.rollout import run_rollout

    rollout = run_rollout(WalkConfig(duration=max(WALKING_TIMES) + 0.2))
    assert not rollout.fell, rollout.fall_reason
    arrays = rollout.arrays
    return np.concatenate([arrays["q"], arrays["v"]], axis=1), arrays["torques"]
