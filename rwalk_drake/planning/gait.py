"""The gait: step timing, support phases and swing-foot trajectories.

Timing (all times absolute simulation times, s)::

    start_time                      t_0 = start_time + initial_double_support
    |-- initial double support --|-- step 0 --|-- step 1 --| ...
                                 t_k = t_0 + k * step_period

Footstep ``k >= 1`` touches down at ``t_k``; footstep 0 is the initial stance
foot and footstep -1 the initial position of the first swing foot. During step
``k`` footstep ``k`` supports. After each touch-down both feet stay on the
ground for ``double_support`` seconds (a *kinematic* double support: the swing
foot of step ``k`` lifts off at ``t_k + double_support`` and lands at
``t_{k+1}``). The ZMP constraint of the QP switches from footstep ``k - 1`` to
footstep ``k`` at ``t_k + double_support``, i.e. the ZMP crosses over while
both feet are on the ground; before ``t_0 + double_support`` it may use both
initial feet.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: Tolerance on times (s) so that sample times that are multiples of T land
#: in the right phase despite rounding.
TIME_EPS = 1.0e-7


def other_side(side: str) -> str:
    """'left' <-> 'right'."""
    return "right" if side == "left" else "left"


@dataclass(frozen=True)
class Footstep:
    """One footstep of the plan.

    Args:
        index: k in the gait's numbering (-1, 0: the initial feet).
        side: "left" or "right".
        position: (x, y) of the sole centre on the ground, world frame (m).
        yaw: the foot's heading (rad), fixed in advance.
        touchdown_time: when the foot lands there (s); -inf for the initial feet.
        source: "initial", "fixed" (landed before the replanning), "qp" (a
            decision variable of the last QP) or "nominal" (beyond the QP's
            horizon, extrapolated at the desired velocity).
    """

    index: int
    side: str
    position: tuple[float, float]
    yaw: float
    touchdown_time: float
    source: str

    @property
    def xy(self) -> np.ndarray:
        """Position as a (2,) array (m)."""
        return np.array(self.position)


@dataclass(frozen=True)
class GaitSchedule:
    """When each step happens and which foot supports.

    Args:
        start_time: start of the initial double support (s).
        initial_double_support: its duration (s); ``math.inf`` for standing.
        step_period: touch-down to touch-down (s).
        double_support: both feet on the ground after each touch-down (s).
        first_swing_side: the foot that lifts first.
    """

    start_time: float
    initial_double_support: float
    step_period: float
    double_support: float
    first_swing_side: str

    @property
    def first_step_time(self) -> float:
        """t_0, the start of step 0 (s)."""
        return self.start_time + self.initial_double_support

    def step_start(self, k: int) -> float:
        """t_k (s); also the touch-down time of footstep k >= 1."""
        return self.first_step_time + k * self.step_period

    def touchdown_time(self, k: int) -> float:
        """Touch-down time of footstep k (s); -inf for the initial feet k <= 0."""
        return -math.inf if k <= 0 else self.step_start(k)

    def footstep_side(self, k: int) -> str:
        """The foot of footstep k (footstep 0 is the first stance foot)."""
        stance0 = other_side(self.first_swing_side)
        return stance0 if k % 2 == 0 else self.first_swing_side

    def step_index(self, t: float) -> int:
        """The step in progress at t; -1 during the initial double support."""
        if not math.isfinite(self.first_step_time) or t < self.first_step_time - TIME_EPS:
            return -1
        return math.floor((t - self.first_step_time) / self.step_period + TIME_EPS)

    def constraint_footstep(self, t: float) -> int:
        """The footstep whose sole bounds the ZMP at t; -1: both initial feet."""
        t_switch = self.first_step_time + self.double_support
        if not math.isfinite(t_switch) or t < t_switch - TIME_EPS:
            return -1
        return math.floor((t - t_switch) / self.step_period + TIME_EPS)

    def support(self, t: float) -> str:
        """'left', 'right' or 'double' at t."""
        k = self.step_index(t)
        if k < 0 or t < self.step_start(k) + self.double_support - TIME_EPS:
            return "double"
        return self.footstep_side(k)

    def swing_interval(self, k: int) -> tuple[float, float]:
        """Lift-off and touch-down times of the swing foot of step k >= 0 (s)."""
        return self.step_start(k) + self.double_support, self.step_start(k + 1)

    def next_touchdown_time(self, t: float) -> float:
        """The first touch-down strictly after t (s); inf when standing."""
        if not math.isfinite(self.first_step_time):
            return math.inf
        k = self.step_index(t)
        return self.step_start(max(k + 1, 1))

    def foot_footsteps(self, side: str, t: float) -> tuple[int, int, float, float]:
        """Where the ``side`` foot is at t, as footstep indices.

        Returns:
            ``(k_from, k_to, t_lift, t_land)``: the foot rests on footstep
            ``k_from`` when ``k_from == k_to``, otherwise it swings from
            footstep ``k_from`` (lift-off ``t_lift``) to ``k_to`` (touch-down
            ``t_land``).
        """
        k = self.step_index(t)
        if k < 0:
            k_rest = 0 if side == self.footstep_side(0) else -1
            return k_rest, k_rest, math.nan, math.nan
        if self.footstep_side(k) == side:  # stance foot of step k
            return k, k, math.nan, math.nan
        # Swing foot of step k: rests on footstep k-1 until lift-off, then
        # moves to footstep k+1.
        t_lift, t_land = self.swing_interval(k)
        if t < t_lift:
            return k - 1, k - 1, math.nan, math.nan
        return k - 1, k + 1, t_lift, t_land


def swing_trajectory(
    p_from: np.ndarray,
    p_to: np.ndarray,
    t_lift: float,
    t_land: float,
    apex_height: float,
    t: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Swing-foot position, velocity, acceleration and phase at t.

    Horizontal: minimum-jerk quintic ``s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5``
    (zero velocity and acceleration at lift-off and touch-down). Vertical:
    ``z = 64 h tau^3 (1 - tau)^3`` (apex h at mid-swing, zero velocity and
    acceleration at both ends).

    Args:
        p_from: (2,) lift-off position (m).
        p_to: (2,) touch-down position (m).
        t_lift: lift-off time (s).
        t_land: touch-down time (s), > t_lift.
        apex_height: h (m).
        t: time (s); clamped to [t_lift, t_land].

    Returns:
        ``(position (3,), velocity (3,), acceleration (3,), s)`` in m, m/s,
        m/s^2, with ``s`` in [0, 1] the horizontal interpolation factor.
    """
    D = t_land - t_lift
    tau = min(max((t - t_lift) / D, 0.0), 1.0)
    s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau * tau)
    ds = 30.0 * tau * tau * (1.0 - tau) ** 2 / D
    dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / (D * D)
    q = tau * (1.0 - tau)
    z = 64.0 * apex_height * q**3
    dz = 64.0 * apex_height * 3.0 * q * q * (1.0 - 2.0 * tau) / D
    ddz = 64.0 * apex_height * (6.0 * q * (1.0 - 2.0 * tau) ** 2 - 6.0 * q * q) / (D * D)
    delta = np.asarray(p_to, dtype=float) - np.asarray(p_from, dtype=float)
    position = np.array([*(np.asarray(p_from) + s * delta), z])
    velocity = np.array([*(ds * delta), dz])
    acceleration = np.array([*(dds * delta), ddz])
    return position, velocity, acceleration, s
