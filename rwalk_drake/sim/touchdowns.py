"""Real touchdowns of the feet, detected from the logged plant state.

A sole touches the ground when its lowest corner (the contact points of the
foot, :data:`~rwalk_drake.robot.humanoid.SOLE_CORNERS`) is below
``contact_height``, and leaves it when that corner rises above
``lift_height`` (a hysteresis, so that a foot skimming the ground does not
count twice). A touchdown is the first sample in contact after the foot was
in the air; its time is interpolated linearly between that sample and the
one before, where the lowest corner crosses ``contact_height``. The feet on
the ground at the first sample do not count.

Each real touchdown is matched to the planned one of the same foot nearest in
time (within ``match_window``, each planned touchdown used once); the lag is
``real - planned`` (positive: late), the footstep error the distance between
the planned footstep and the sole centre at the real touchdown.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numpy.typing import NDArray

from rwalk_drake.robot.humanoid import SIDES, Humanoid

FloatArray = NDArray[np.float64]


@dataclasses.dataclass(frozen=True)
class TouchdownConfig:
    """Thresholds of the touchdown detection.

    Args:
        contact_height: A sole whose lowest corner is below this height
            touches the ground, m (the corners are the plant's contact points;
            standing, they sit 1 mm below the ground).
        lift_height: A touching sole is in the air again once its lowest
            corner is above this height, m (>= contact_height).
        match_window: A real touchdown is matched to a planned one of the same
            foot at most this far away in time, s.
    """

    contact_height: float = 0.0
    lift_height: float = 0.003
    match_window: float = 0.3


@dataclasses.dataclass(frozen=True)
class Touchdowns:
    """The real touchdowns of a walk, in time order.

    Attributes:
        time: Touchdown times (m,), s.
        side: 0 = left, 1 = right (m,).
        position: Sole centre in the world at the first sample in contact (m, 2), m.
        planned_index: Index into the planned touchdowns of the match, -1 if none (m,).
    """

    time: FloatArray
    side: NDArray[np.int64]
    position: FloatArray
    planned_index: NDArray[np.int64]


def lowest_corner_heights(humanoid: Humanoid, states: FloatArray) -> FloatArray:
    """Height of the lowest sole corner of each foot (n, 2) (left, right), m.

    Rows whose state is not finite are NaN.
    """
    plant = humanoid.plant
    context = plant.CreateDefaultContext()
    heights = np.full((states.shape[0], len(SIDES)), np.nan)
    for i, x in enumerate(states):
        if not np.all(np.isfinite(x)):
            continue
        plant.SetPositionsAndVelocities(context, x)
        for j, side in enumerate(SIDES):
            heights[i, j] = humanoid.sole_corners_in_world(context, side)[:, 2].min()
    return heights


def sole_centres(humanoid: Humanoid, states: FloatArray, rows: list[int], sides: list[int]):
    """Sole centres (len(rows), 2) of foot ``sides[i]`` at ``states[rows[i]]``, m."""
    plant = humanoid.plant
    context = plant.CreateDefaultContext()
    out = np.full((len(rows), 2), np.nan)
    for i, (row, side) in enumerate(zip(rows, sides, strict=True)):
        if np.all(np.isfinite(states[row])):
            plant.SetPositionsAndVelocities(context, states[row])
            out[i] = humanoid.sole_pose(context, SIDES[side]).translation()[:2]
    return out


def detect_touchdowns(
    times: FloatArray, heights: FloatArray, config: TouchdownConfig | None = None
) -> tuple[FloatArray, NDArray[np.int64], NDArray[np.int64]]:
    """Touchdowns in lowest-corner heights sampled at ``times``.

    Args:
        times: Sample times (n,), s.
        heights: Lowest-corner height of each foot (n, 2), m (NaN ends the search).
        config: Thresholds; :class:`TouchdownConfig` defaults.

    Returns:
        ``(time, side, row)`` of each touchdown in time order: the interpolated
        time (s), the foot (0 left, 1 right) and the first sample in contact.
    """
    config = config or TouchdownConfig()
    found: list[tuple[float, int, int]] = []
    for side in range(heights.shape[1]):
        h = heights[:, side]
        if h.size == 0 or not math.isfinite(h[0]):
            continue
        touching = bool(h[0] < config.contact_height)
        for i in range(1, h.size):
            if not math.isfinite(h[i]):
                break
            if touching:
                touching = not h[i] > config.lift_height
            elif h[i] < config.contact_height:
                touching = True
                drop = h[i - 1] - h[i]
                s = (h[i - 1] - config.contact_height) / drop if drop > 0 else 1.0
                t = times[i - 1] + min(max(s, 0.0), 1.0) * (times[i] - times[i - 1])
                found.append((float(t), side, i))
    found.sort()
    return (
        np.array([f[0] for f in found], dtype=float),
        np.array([f[1] for f in found], dtype=np.int64),
        np.array([f[2] for f in found], dtype=np.int64),
    )


def match_touchdowns(
    real_times: FloatArray,
    real_sides: NDArray[np.int64],
    planned_times: FloatArray,
    planned_sides: NDArray[np.int64],
    window: float,
) -> NDArray[np.int64]:
    """For each real touchdown, the nearest unused planned one of the same foot
    within ``window`` s (its index), or -1."""
    used: set[int] = set()
    out = np.full(real_times.shape[0], -1, dtype=np.int64)
    for i, (t, side) in enumerate(zip(real_times, real_sides, strict=True)):
        best, best_gap = -1, window
        for j, (tp, sp) in enumerate(zip(planned_times, planned_sides, strict=True)):
            gap = abs(t - tp)
            if sp == side and j not in used and gap <= best_gap:
                best, best_gap = j, gap
        if best >= 0:
            used.add(best)
            out[i] = best
    return out


def find_touchdowns(
    humanoid: Humanoid,
    times: FloatArray,
    states: FloatArray,
    planned_times: FloatArray,
    planned_sides: NDArray[np.int64],
    config: TouchdownConfig | None = None,
) -> Touchdowns:
    """The real touchdowns in a logged walk, matched to the planned ones.

    Args:
        humanoid: The robot (its plant does the kinematics).
        times: Log sample times (n,), s.
        states: Logged plant states (n, nq + nv).
        planned_times: Planned touchdown times (k,), s.
        planned_sides: Their feet (k,), 0 left, 1 right.
        config: Thresholds; :class:`TouchdownConfig` defaults.
    """
    config = config or TouchdownConfig()
    heights = lowest_corner_heights(humanoid, states)
    t, side, rows = detect_touchdowns(times, heights, config)
    position = sole_centres(humanoid, states, rows.tolist(), side.tolist())
    planned = match_touchdowns(t, side, planned_times, planned_sides, config.match_window)
    return Touchdowns(t, side, position.reshape(-1, 2), planned)
