"""Figures of one walking rollout (matplotlib, written to PNG).

:func:`plot_rollout` draws the planned against the realised CoM velocity with
the touch-downs marked, and a top view of the starting feet, the planned
footsteps and where the soles really landed.

Touch-downs: a rollout that records its own (``touchdown_time`` and
``touchdown_side`` in ``rollout.npz``, from the plant's sole contacts) is drawn
with those. Otherwise :func:`estimate_touchdowns` finds them in the logged
joint torques: a foot that lands takes the body's weight, and its hip roll
torque jumps from a few N m (swinging) to tens of N m (stance).
"""

from __future__ import annotations

import functools
import pathlib
from collections.abc import Mapping

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from rwalk_drake.robot.humanoid import SIDES, SOLE_SIZE

SIDE_COLOURS = ("C0", "C3")  # left, right
#: Actuator indices of the left and right hip roll joints (``left_hip_x``, ``right_hip_x``).
HIP_ROLL_ACTUATORS = (3, 9)
#: A hip roll torque above this fraction of its 90th percentile over the walk
#: means the leg carries the body.
LOAD_FRACTION = 0.4
#: A rise of one leg's load counts as its touch-down only if the other leg was
#: loaded within this time before (s): the first weight shift of the standing
#: start is not a touch-down.
STANCE_WINDOW = 0.15
#: A leg must stay loaded this long for its rise to count (s).
MIN_STANCE = 0.03
#: ... and have been unloaded (swinging) this long before it (s): a brief dip
#: of the load in stance is not a step.
MIN_SWING = 0.1


def estimate_touchdowns(arrays: Mapping[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Touch-downs (times in s, sides 0 = left / 1 = right) estimated from the hip roll torques.

    A leg is loaded while the magnitude of its hip roll torque exceeds
    :data:`LOAD_FRACTION` of the walk's 90th percentile (both legs pooled); a
    touch-down is the start of a loaded interval of one leg, at least
    :data:`MIN_STANCE` long, after at least :data:`MIN_SWING` unloaded, while
    the other leg was loaded within :data:`STANCE_WINDOW` before.

    Args:
        arrays: A rollout's arrays with ``time`` (n,) and ``torques`` (n, 21).
    """
    t = np.asarray(arrays["time"], dtype=float)
    torques = np.asarray(arrays["torques"], dtype=float)
    if t.size < 2 or torques.ndim != 2 or torques.shape[1] <= max(HIP_ROLL_ACTUATORS):
        return np.zeros(0), np.zeros(0, dtype=int)
    load = np.abs(torques[:, HIP_ROLL_ACTUATORS])
    load = np.where(np.isfinite(load), load, 0.0)
    threshold = LOAD_FRACTION * float(np.percentile(load, 90))
    if threshold <= 0.0:
        return np.zeros(0), np.zeros(0, dtype=int)
    loaded = load > threshold
    events = []
    for side in (0, 1):
        other = loaded[:, 1 - side]
        rises = np.flatnonzero(loaded[1:, side] & ~loaded[:-1, side]) + 1
        for i in rises:
            stays = t[i:][~loaded[i:, side]]
            end = stays[0] if stays.size else t[-1]
            if end - t[i] < MIN_STANCE:
                continue
            swing = (t >= t[i] - MIN_SWING) & (t < t[i])
            if loaded[swing, side].any() or t[i] - t[0] < MIN_SWING:
                continue
            before = (t >= t[i] - STANCE_WINDOW) & (t <= t[i])
            if other[before].any():
                events.append((t[i], side))
    events.sort()
    return (
        np.array([e[0] for e in events], dtype=float),
        np.array([e[1] for e in events], dtype=int),
    )


def rollout_touchdowns(arrays: Mapping[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray, str]:
    """The touch-downs to draw: the rollout's own if it recorded them, else estimated.

    Returns:
        ``(times, sides, how)``: times in s, sides 0 = left / 1 = right, and
        ``"contact"`` or ``"from hip torques"`` (estimated).
    """
    if "touchdown_time" in arrays and "touchdown_side" in arrays:
        return (
            np.asarray(arrays["touchdown_time"], dtype=float),
            np.asarray(arrays["touchdown_side"], dtype=int),
            "contact",
        )
    times, sides = estimate_touchdowns(arrays)
    return times, sides, "from hip torques"


@functools.cache
def standing_feet_xy() -> tuple[tuple[float, float], tuple[float, float]]:
    """Sole centres (x, y) of the left and right foot in the standing pose (m)."""
    from pydrake.systems.framework import DiagramBuilder

    from rwalk_drake.robot.humanoid import PlantConfig, add_humanoid_plant

    parts = add_humanoid_plant(DiagramBuilder(), PlantConfig())
    context = parts.plant.CreateDefaultContext()
    parts.plant.SetPositions(context, parts.humanoid.standing_positions())
    left, right = (
        tuple(float(v) for v in parts.humanoid.sole_pose(context, s).translation()[:2])
        for s in SIDES
    )
    return left, right


def _sole(ax, xy, colour: str, **style) -> None:
    length, width = SOLE_SIZE
    ax.add_patch(
        Rectangle((xy[0] - length / 2, xy[1] - width / 2), length, width, edgecolor=colour, **style)
    )


def rollout_figure(
    arrays: Mapping[str, np.ndarray],
    title: str = "",
    *,
    initial_feet: tuple[tuple[float, float], tuple[float, float]] | None = None,
) -> Figure:
    """The figure of :func:`plot_rollout` (not written)."""
    com = arrays["com_position"]
    planned = np.asarray(arrays["planned_footsteps"]).reshape(-1, 2)
    realised = np.asarray(arrays["realised_footsteps"]).reshape(-1, 2)
    sides = np.asarray(arrays["footstep_side"], dtype=int)
    feet = standing_feet_xy() if initial_feet is None else initial_feet
    if "touchdown_position" in arrays and "touchdown_side" in arrays:
        # Where the soles landed at the real touch-downs (the rollout's own).
        realised = np.asarray(arrays["touchdown_position"], dtype=float).reshape(-1, 2)
        realised_sides = np.asarray(arrays["touchdown_side"], dtype=int)
        realised_when = "at touch-down"
    else:
        realised_sides = sides
        realised_when = "0.05 s after the planned touch-down"

    points = np.vstack([com[:, :2], planned, realised, np.asarray(feet)])
    points = points[np.all(np.isfinite(points), axis=1)]
    length, width = SOLE_SIZE
    x_lim = (points[:, 0].min() - length, points[:, 0].max() + length)
    y_lim = (points[:, 1].min() - width, points[:, 1].max() + width)
    top_height = max(1.6, 12.0 * (y_lim[1] - y_lim[0]) / (x_lim[1] - x_lim[0]))
    fig, axes = plt.subplots(
        2, 1, figsize=(12, 4.6 + top_height + 0.9), layout="constrained",
        gridspec_kw={"height_ratios": [4.6, top_height]},
    )  # fmt: skip

    _velocity_panel(axes[0], arrays)
    ax = axes[1]
    _top_view(ax, com, feet, planned, sides, realised, realised_sides)
    ax.set_title(f"Top view; realised: the sole centre {realised_when}", fontsize=9)
    ax.set_xlim(*x_lim)
    ax.set_ylim(*y_lim)
    if title:
        fig.suptitle(title)
    return fig


def _velocity_panel(ax, arrays: Mapping[str, np.ndarray]) -> None:
    """Realised and planned CoM velocity against time, with the touch-downs."""
    t = arrays["time"]
    v = arrays["com_velocity"]
    v_plan = arrays["planned_com_velocity"]
    for i, (name, colour) in enumerate((("x", "C2"), ("y", "C1"))):
        ax.plot(t, v[:, i], color=colour, label=f"realised $\\dot c_{name}$")
        ax.plot(t, v_plan[:, i], color=colour, linestyle="--", label=f"planned $\\dot c_{name}$")
    desired = arrays["desired_velocity"]
    ax.axhline(desired[0], color="k", linewidth=0.8, linestyle=":", label="desired $\\dot c_x$")
    times, td_sides, how = rollout_touchdowns(arrays)
    for side in (0, 1):
        for k, td in enumerate(times[td_sides == side]):
            ax.axvline(
                td, color=SIDE_COLOURS[side], linewidth=0.9, alpha=0.7,
                label=f"{SIDES[side]} touch-down ({how})" if k == 0 else None,
            )  # fmt: skip
    planned_times = np.asarray(arrays["footstep_time"], dtype=float)
    ax.plot(
        planned_times, np.full(planned_times.shape, 0.0), linestyle="none", marker="^",
        color="0.35", markersize=6, transform=ax.get_xaxis_transform(), clip_on=False,
        label="planned touch-down",
    )  # fmt: skip
    ax.set_xlim(t[0], t[-1])
    ax.set_xlabel("time [s]")
    ax.set_ylabel("CoM velocity [m/s]")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    ax.grid(alpha=0.3)


def _top_view(
    ax,
    com: np.ndarray,
    feet,
    planned: np.ndarray,
    sides: np.ndarray,
    realised: np.ndarray,
    realised_sides: np.ndarray,
) -> None:
    """The CoM path, the initial feet, the planned soles and the realised footsteps (m)."""
    ax.plot(com[:, 0], com[:, 1], color="C2", label="CoM")
    for side in (0, 1):
        colour = SIDE_COLOURS[side]
        _sole(ax, feet[side], colour, facecolor=colour, fill=True, alpha=0.25, linewidth=1.2)
    for j in range(planned.shape[0]):
        _sole(ax, planned[j], SIDE_COLOURS[sides[j]], fill=False, linestyle="--", linewidth=1.0)
    for xy, side in zip(realised, realised_sides, strict=True):
        ax.plot(*xy, marker="x", color=SIDE_COLOURS[side], markersize=7, linestyle="none")
    for side in (0, 1):
        colour = SIDE_COLOURS[side]
        name = SIDES[side]
        ax.add_patch(
            Rectangle((0, 0), 0, 0, facecolor=colour, alpha=0.25, edgecolor=colour,
                      label=f"{name} foot at the start")
        )  # fmt: skip
        ax.plot([], [], color=colour, linestyle="--", label=f"planned {name}")
        ax.plot([], [], color=colour, marker="x", linestyle="none", label=f"realised {name}")
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    ax.grid(alpha=0.3)


def plot_rollout(
    arrays: dict[str, np.ndarray],
    path: str | pathlib.Path,
    title: str = "",
    *,
    initial_feet: tuple[tuple[float, float], tuple[float, float]] | None = None,
) -> None:
    """Planned against realised CoM velocity with touch-downs, and a top view of the footsteps.

    Args:
        arrays: A rollout's arrays (``rollout.npz``).
        path: The PNG to write.
        title: Figure title.
        initial_feet: Sole centres (x, y) of the left and right foot at the
            start, m; the standing pose's if None.
    """
    fig = rollout_figure(arrays, title, initial_feet=initial_feet)
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
