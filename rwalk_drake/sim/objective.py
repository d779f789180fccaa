"""The objective J of a weight setting, and what counts as a fall.

The paper scores a rollout by (shared/paper/formulation.md, section 3)::

    J = sum_i ||X_dot_real_i - X_dot_des||^2 + lambda * phi(h_N)
    phi(h_N) = max(|h_N - h_des| - threshold, 0)

with ``X_dot`` the horizontal CoM velocity sampled every ``sample_period``
over the rollout, and ``h_N`` the CoM height at its end.

A fall ends the rollout early. Its remaining samples are charged the error of
standing still, ``||0 - X_dot_des||^2`` each, and ``h_N`` is taken as 0 (the
robot on the ground), which gives the largest penalty possible. J is then a
function of the rollout up to the fall only: continuing to simulate a fallen
robot would not change it, so stopping early never makes J smaller.
"""

# No `from __future__ import annotations`: these dataclasses load from YAML.

import dataclasses
import math

import numpy as np

from rwalk_drake.common.checks import in_range, non_negative, positive


@dataclasses.dataclass
class FallConfig:
    """When a rollout counts as a fall (it then stops).

    Args:
        min_pelvis_height: The pelvis origin below this height, m (nominal 0.80).
        max_torso_tilt: The torso's z axis further than this from vertical, rad.
        non_foot_contact: A body other than a foot touching the ground is a fall.
        check_period: How often the fall monitor looks, s.
    """

    min_pelvis_height: float = 0.55
    max_torso_tilt: float = 0.8
    non_foot_contact: bool = True
    check_period: float = 0.01

    def validate(self) -> None:
        """Raise :class:`ConfigError` if a field is out of range."""
        positive("fall.min_pelvis_height", self.min_pelvis_height, "m")
        in_range(
            "fall.max_torso_tilt", self.max_torso_tilt, 0.0, math.pi, low_open=True, unit="rad"
        )
        positive("fall.check_period", self.check_period, "s")


@dataclasses.dataclass
class ObjectiveConfig:
    """The objective J.

    Args:
        falling_penalty: lambda, the weight of phi(h_N), (m/s)^2 per m.
        desired_height: h_des, m; 0 means the robot's standing CoM height.
        height_threshold: The dead band of phi, m.
        sample_period: Period of the velocity samples summed in J, s.
    """

    falling_penalty: float = 1000.0
    desired_height: float = 0.0
    height_threshold: float = 0.1
    sample_period: float = 0.01

    def validate(self) -> None:
        """Raise :class:`ConfigError` if a field is out of range."""
        non_negative("objective.falling_penalty", self.falling_penalty)
        non_negative("objective.desired_height", self.desired_height, "m")
        non_negative("objective.height_threshold", self.height_threshold, "m")
        positive("objective.sample_period", self.sample_period, "s")


def falling_penalty(final_height: float, desired_height: float, threshold: float) -> float:
    """phi(h_N) = max(|h_N - h_des| - threshold, 0), m."""
    return max(abs(final_height - desired_height) - threshold, 0.0)


def samples_in(duration: float, sample_period: float) -> int:
    """Number of velocity samples J sums over a rollout of ``duration`` s."""
    return math.floor(duration / sample_period + 1e-9)


def objective(
    com_velocity_xy: np.ndarray,
    desired_velocity_xy: np.ndarray,
    final_height: float,
    fell: bool,
    total_samples: int,
    config: ObjectiveConfig,
    desired_height: float,
) -> dict[str, float]:
    """J of one rollout, and its parts.

    Args:
        com_velocity_xy: Measured horizontal CoM velocity at the samples that
            were simulated, (n, 2), m/s; n <= total_samples.
        desired_velocity_xy: X_dot_des (2,), m/s.
        final_height: CoM height at the end of the rollout, m (ignored if fell).
        fell: Whether the rollout ended in a fall (or a numerical failure).
        total_samples: Samples of the full rollout duration.
        config: lambda and the threshold.
        desired_height: h_des, m (already resolved from the robot if needed).

    Returns:
        ``cost`` (J), ``velocity_error`` (the sum, simulated samples),
        ``unsimulated_error`` (the charge for samples not simulated),
        ``penalty`` (lambda * phi), ``fell`` (1.0 if the rollout counts as a
        fall, including a non-finite velocity sample, else 0.0).
    """
    v = np.asarray(com_velocity_xy, dtype=float).reshape(-1, 2)
    v_des = np.asarray(desired_velocity_xy, dtype=float).reshape(2)
    n = v.shape[0]
    if n > total_samples:
        v = v[:total_samples]
        n = total_samples
    velocity_error = float(np.sum((v - v_des) ** 2))
    if not np.isfinite(velocity_error):
        fell = True
        finite = np.all(np.isfinite(v), axis=1)
        n = int(np.argmin(finite)) if not finite.all() else n
        velocity_error = float(np.sum((v[:n] - v_des) ** 2))
    missing = total_samples - n
    unsimulated = missing * float(v_des @ v_des)
    # After a fall the robot is taken to lie on the ground.
    height = 0.0 if fell else final_height
    penalty = config.falling_penalty * falling_penalty(
        height, desired_height, config.height_threshold
    )
    return {
        "cost": velocity_error + unsimulated + penalty,
        "velocity_error": velocity_error,
        "unsimulated_error": unsimulated,
        "penalty": penalty,
        "fell": float(fell),
    }
