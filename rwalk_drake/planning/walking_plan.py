"""The walking plan: what the pattern generator hands to the controller.

A :class:`WalkingPlan` is immutable and can be evaluated at any absolute
simulation time ``t`` (s). Between QP samples the CoM is integrated exactly
with the held jerk, so position, velocity and acceleration are consistent;
before the plan's start the first sample's jerk is used, beyond its horizon
the jerk is zero (constant acceleration). The CoM height is constant (the
LIPM's), the ZMP lies on the ground (z = 0), the feet follow
:func:`rwalk_drake.planning.gait.swing_trajectory` between footsteps.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.math import SpatialVelocity

from rwalk_drake.common.errors import PlannerError
from rwalk_drake.planning.gait import Footstep, GaitSchedule, swing_trajectory
from rwalk_drake.planning.lipm import integrate
from rwalk_drake.robot.humanoid import SIDES


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


class WalkingPlan:
    """CoM, ZMP, RCoF and feet over the horizon of one replanning.

    Args:
        start_time: the replanning time t0 (s), the time of ``initial_state``.
        sampling_period: T (s), the jerk is held over ``[t0 + iT, t0 + (i+1)T)``.
        initial_state: (3, 2) LIPM state at t0, columns x and y: position (m),
            velocity (m/s), acceleration (m/s^2), world frame.
        jerks: (N, 2) CoM jerks (m/s^3).
        com_height: constant CoM height above the ground (m).
        gravity: g (m/s^2).
        footsteps: the footsteps the horizon needs, including the initial or
            last landed ones (see :class:`rwalk_drake.planning.gait.Footstep`).
        gait: the step timing.
        swing_apex_height: swing-foot apex (m).
        converged: True if the plan comes from a converged QP at ``start_time``;
            False for a standing plan or a previous plan kept after a failure.
        solve_ms: wall time of the QP update + solve that made it (ms), nan if none.
    """

    def __init__(
        self,
        start_time: float,
        sampling_period: float,
        initial_state: np.ndarray,
        jerks: np.ndarray,
        com_height: float,
        gravity: float,
        footsteps: Iterable[Footstep],
        gait: GaitSchedule,
        swing_apex_height: float,
        converged: bool,
        solve_ms: float = math.nan,
    ) -> None:
        jerks = np.asarray(jerks, dtype=float).reshape(-1, 2)
        initial_state = np.asarray(initial_state, dtype=float)
        if initial_state.shape != (3, 2):
            raise PlannerError(f"initial_state must be (3, 2); got {initial_state.shape}.")
        if not (np.all(np.isfinite(jerks)) and np.all(np.isfinite(initial_state))):
            raise PlannerError("a walking plan needs finite jerks and initial state.")
        self._t0 = float(start_time)
        self._T = float(sampling_period)
        self._jerks = _frozen(jerks)
        N = len(jerks)
        knots = np.empty((N + 1, 3, 2))
        knots[0] = initial_state
        for i in range(N):
            knots[i + 1] = integrate(knots[i], jerks[i], self._T)
        self._knots = _frozen(knots)
        self._h = float(com_height)
        self._g = float(gravity)
        self._footsteps = {f.index: f for f in footsteps}
        self._gait = gait
        self._apex = float(swing_apex_height)
        self._converged = bool(converged)
        self._solve_ms = float(solve_ms)

    # ----------------------------------------------------------- constructors
    @classmethod
    def standing(
        cls,
        com_xy: np.ndarray,
        left_foot_xy: np.ndarray,
        right_foot_xy: np.ndarray,
        com_height: float,
        gravity: float = 9.81,
        yaw: float = 0.0,
        start_time: float = 0.0,
        sampling_period: float = 0.1,
    ) -> WalkingPlan:
        """A plan that stands still forever: constant CoM, both feet down.

        Args:
            com_xy: (2,) CoM position on the ground plane (m).
            left_foot_xy: (2,) left sole centre (m).
            right_foot_xy: (2,) right sole centre (m).
            com_height: CoM height (m).
            gravity: g (m/s^2).
            yaw: both feet's heading (rad).
            start_time: t0 (s).
            sampling_period: T (s).
        """
        gait = GaitSchedule(start_time, math.inf, 1.0, 0.0, "left")
        state = np.zeros((3, 2))
        state[0] = np.asarray(com_xy, dtype=float)
        feet = [
            Footstep(-1, "left", tuple(map(float, left_foot_xy)), yaw, -math.inf, "initial"),
            Footstep(0, "right", tuple(map(float, right_foot_xy)), yaw, -math.inf, "initial"),
        ]
        return cls(
            start_time,
            sampling_period,
            state,
            np.zeros((1, 2)),
            com_height,
            gravity,
            feet,
            gait,
            0.0,
            converged=False,
        )

    # ------------------------------------------------------------- properties
    @property
    def start_time(self) -> float:
        """t0, the replanning time (s)."""
        return self._t0

    @property
    def end_time(self) -> float:
        """t0 + N T, the end of the QP's horizon (s)."""
        return self._t0 + len(self._jerks) * self._T

    @property
    def sampling_period(self) -> float:
        """T (s)."""
        return self._T

    @property
    def jerks(self) -> np.ndarray:
        """(N, 2) read-only CoM jerks (m/s^3)."""
        return self._jerks

    @property
    def com_height(self) -> float:
        """Constant CoM height (m)."""
        return self._h

    @property
    def gravity(self) -> float:
        """g (m/s^2)."""
        return self._g

    @property
    def gait(self) -> GaitSchedule:
        """The step timing."""
        return self._gait

    @property
    def footsteps(self) -> tuple[Footstep, ...]:
        """The plan's footsteps sorted by index, with their touch-down times."""
        return tuple(self._footsteps[k] for k in sorted(self._footsteps))

    @property
    def converged(self) -> bool:
        """True if a converged QP made this plan at its start time."""
        return self._converged

    @property
    def solve_ms(self) -> float:
        """QP update + solve wall time (ms), nan if none."""
        return self._solve_ms

    def footstep(self, k: int) -> Footstep:
        """Footstep k; PlannerError if the plan does not hold it."""
        try:
            return self._footsteps[k]
        except KeyError:
            raise PlannerError(
                f"footstep {k} is not in this plan; it holds {sorted(self._footsteps)}."
            ) from None

    def sample_times(self) -> np.ndarray:
        """(N + 1,) times of the QP samples t0 + iT (s)."""
        return self._t0 + self._T * np.arange(len(self._knots))

    # -------------------------------------------------------------------- CoM
    def _lipm_state(self, t: float) -> np.ndarray:
        """(3, 2) LIPM state at t."""
        N = len(self._jerks)
        i = math.floor((t - self._t0) / self._T + 1e-9)
        if i >= N:
            return integrate(self._knots[N], 0.0, t - (self._t0 + N * self._T))
        i = max(i, 0)
        return integrate(self._knots[i], self._jerks[i], t - (self._t0 + i * self._T))

    def com_position(self, t: float) -> np.ndarray:
        """(3,) CoM position (m): x, y from the LIPM, z = com_height."""
        s = self._lipm_state(t)
        return np.array([s[0, 0], s[0, 1], self._h])

    def com_velocity(self, t: float) -> np.ndarray:
        """(3,) CoM velocity (m/s), z = 0."""
        s = self._lipm_state(t)
        return np.array([s[1, 0], s[1, 1], 0.0])

    def com_acceleration(self, t: float) -> np.ndarray:
        """(3,) CoM acceleration (m/s^2), z = 0."""
        s = self._lipm_state(t)
        return np.array([s[2, 0], s[2, 1], 0.0])

    def zmp(self, t: float) -> np.ndarray:
        """(3,) ZMP on the ground (m): c - (h/g) c_ddot, z = 0."""
        s = self._lipm_state(t)
        z = s[0] - (self._h / self._g) * s[2]
        return np.array([z[0], z[1], 0.0])

    def rcof(self, t: float) -> np.ndarray:
        """(2,) required coefficient of friction per axis, c_ddot / g (its norm
        is f_xy / f_z under the LIPM)."""
        s = self._lipm_state(t)
        return s[2] / self._g

    # ------------------------------------------------------------------ feet
    def support(self, t: float) -> str:
        """'left', 'right' or 'double' at t."""
        return self._gait.support(t)

    def contact(self, side: str, t: float) -> bool:
        """Whether the ``side`` foot is on the ground at t."""
        _check_side(side)
        s = self._gait.support(t)
        return s == "double" or s == side

    def next_touchdown_time(self, t: float) -> float:
        """The first touch-down strictly after t (s); inf when standing."""
        return self._gait.next_touchdown_time(t)

    def _foot(self, side: str, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        _check_side(side)
        k_from, k_to, t_lift, t_land = self._gait.foot_footsteps(side, t)
        f_from = self.footstep(k_from)
        if k_from == k_to:
            p = np.array([*f_from.position, 0.0])
            return p, np.zeros(3), np.zeros(3), f_from.yaw
        f_to = self.footstep(k_to)
        p, v, a, s = swing_trajectory(f_from.xy, f_to.xy, t_lift, t_land, self._apex, t)
        return p, v, a, f_from.yaw + s * (f_to.yaw - f_from.yaw)

    def foot_position(self, side: str, t: float) -> np.ndarray:
        """(3,) sole centre of the ``side`` foot in the world (m); z = 0 on the ground."""
        return self._foot(side, t)[0]

    def foot_yaw(self, side: str, t: float) -> float:
        """Heading of the ``side`` foot (rad)."""
        return self._foot(side, t)[3]

    def foot_pose(self, side: str, t: float) -> RigidTransform:
        """Pose of the ``side`` sole frame (centre of the sole, z up) in the world."""
        p, _, _, yaw = self._foot(side, t)
        return RigidTransform(RotationMatrix.MakeZRotation(yaw), p)

    def foot_velocity(self, side: str, t: float) -> np.ndarray:
        """(3,) linear velocity of the sole centre (m/s)."""
        return self._foot(side, t)[1]

    def foot_acceleration(self, side: str, t: float) -> np.ndarray:
        """(3,) linear acceleration of the sole centre (m/s^2)."""
        return self._foot(side, t)[2]

    def foot_spatial_velocity(self, side: str, t: float) -> SpatialVelocity:
        """Spatial velocity of the sole frame in the world (yaws are fixed, so
        the angular part is zero)."""
        return SpatialVelocity(np.zeros(3), self.foot_velocity(side, t))

    # ------------------------------------------------------------- utilities
    def shifted(self, t: float) -> WalkingPlan:
        """The same trajectory re-anchored at t (what a failed replanning keeps).

        The CoM state at t comes from this plan; the jerks after t are this
        plan's, padded with zeros to the same length; footsteps and timing are
        unchanged. The result has ``converged`` False.
        """
        N = len(self._jerks)
        shift = max(0, round((t - self._t0) / self._T))
        jerks = np.zeros((N, 2))
        if shift < N:
            jerks[: N - shift] = self._jerks[shift:]
        state = self._lipm_state(t)
        return WalkingPlan(
            t,
            self._T,
            state,
            jerks,
            self._h,
            self._g,
            self._footsteps.values(),
            self._gait,
            self._apex,
            converged=False,
            solve_ms=math.nan,
        )

    def __repr__(self) -> str:
        return (
            f"WalkingPlan(t0={self._t0:.3f}, horizon={self.end_time - self._t0:.2f} s, "
            f"footsteps={sorted(self._footsteps)}, converged={self._converged})"
        )


def _check_side(side: str) -> None:
    if side not in SIDES:
        raise PlannerError(f"side {side!r} is not valid. Valid values are: {list(SIDES)}.")
