"""The state the controller and the planner read: the plant's with noise and a bias, a LeafSystem.

Ports:
    state (input): the plant's true state [q, v].
    estimated_state (output): the same with, on the joint angles and the
        pelvis orientation, a constant bias plus Gaussian noise (the
        orientation as a small rotation in the world frame, so the quaternion
        stays a unit one), and Gaussian noise on the joint velocities and the
        pelvis angular and linear velocity. The pelvis position is passed
        through exactly.

A stand-in for encoder offsets, an IMU's mounting error and sensor noise; the
fall check, the logs and J still read the true state. The noise is
:class:`~rwalk_drake.sim.seeded_noise.SeededNoise`, one sample per plant step.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RotationMatrix
from pydrake.systems.framework import BasicVector, Context, LeafSystem

from rwalk_drake.common.errors import ModelError
from rwalk_drake.robot.model_errors import MEASUREMENT_NOISE_STREAM
from rwalk_drake.sim.seeded_noise import SeededNoise, step_index


def _rotation_exp(w: np.ndarray) -> np.ndarray:
    """The rotation matrix of a rotation vector ``w``, rad."""
    angle = float(np.linalg.norm(w))
    if angle == 0.0:
        return np.eye(3)
    k = w / angle
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * (K @ K)


class StateMeasurement(LeafSystem):
    """Adds a bias and seeded Gaussian noise to a floating-base state.

    The state is [quaternion (4), pelvis position (3), joint angles (n),
    angular velocity (3, world), linear velocity (3, world), joint
    velocities (n)], Drake's layout for a plant whose first joint is the
    floating pelvis.

    Args:
        num_positions, num_velocities: nq = n + 7 and nv = n + 6.
        time_step: The plant's step, s (one noise sample per step).
        angle_noise: Standard deviation on the joint angles and the pelvis
            orientation (per axis), rad.
        velocity_noise: On the joint velocities and the angular velocity, rad/s.
        linear_velocity_noise: On the pelvis linear velocity, m/s.
        angle_bias: Constant bias of the pelvis orientation (3, first) and the
            joint angles (n), rad.
        seed: The rollout's seed (the noise).
    """

    def __init__(
        self,
        num_positions: int,
        num_velocities: int,
        time_step: float,
        angle_noise: float,
        velocity_noise: float,
        linear_velocity_noise: float,
        angle_bias: np.ndarray,
        seed: int,
    ) -> None:
        super().__init__()
        n = num_positions - 7
        if n < 0 or num_velocities != n + 6 or len(angle_bias) != n + 3:
            raise ModelError(
                f"StateMeasurement needs a floating base first: nq = n + 7, nv = n + 6 and "
                f"n + 3 angle biases; got nq {num_positions}, nv {num_velocities}, "
                f"{len(angle_bias)} biases."
            )
        self._nq = num_positions
        self._n = n
        self._time_step = float(time_step)
        self._bias = np.asarray(angle_bias, dtype=float).copy()
        # Tangent noise: [rotation 3, joint angles n, angular 3, linear 3, joint rates n].
        std = np.concatenate(
            [
                np.full(3 + n, angle_noise),
                np.full(3, velocity_noise),
                np.full(3, linear_velocity_noise),
                np.full(n, velocity_noise),
            ]
        )
        self._noise = SeededNoise(std, std.size, seed, MEASUREMENT_NOISE_STREAM)
        size = num_positions + num_velocities
        self._state_port = self.DeclareVectorInputPort("state", size)
        self._estimated_port = self.DeclareVectorOutputPort("estimated_state", size, self._calc)

    def get_state_input_port(self):
        """Input port ``state``: the true state."""
        return self._state_port

    def get_estimated_state_output_port(self):
        """Output port ``estimated_state``: what the controller and the planner read."""
        return self._estimated_port

    def measure(self, x: np.ndarray, k: int) -> np.ndarray:
        """The measured state of the true state ``x`` at plant step ``k``."""
        n, nq = self._n, self._nq
        noise = self._noise.sample(k)
        y = np.array(x, dtype=float)
        rotation = self._bias[:3] + noise[:3]
        R = RotationMatrix(Quaternion(y[:4] / np.linalg.norm(y[:4])))
        measured = RotationMatrix(_rotation_exp(rotation) @ R.matrix()).ToQuaternion()
        wxyz = measured.wxyz()
        y[:4] = wxyz if float(wxyz @ y[:4]) >= 0.0 else -wxyz  # The input's sign kept.
        y[7:nq] += self._bias[3:] + noise[3 : 3 + n]
        y[nq:] += noise[3 + n :]
        return y

    def _calc(self, context: Context, output: BasicVector) -> None:
        x = self._state_port.Eval(context)
        output.SetFromVector(self.measure(x, step_index(context.get_time(), self._time_step)))
