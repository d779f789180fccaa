"""Figures of a walking plan: ZMP, CoM and RCoF against time, and a top view.

The support region drawn around the ZMP is what physically bounds it: in single
support the stance sole less the ZMP margin, in double support the convex hull
of both soles (each less the margin). :func:`support_band` gives its extent
along x and y at a time; the time series shades it as a band, with the double
support phases greyed behind. Forward quantities are drawn as x - v t (v the
desired forward velocity), so the band does not ride a 0-3 m ramp.
"""

from __future__ import annotations

import dataclasses
import math
import pathlib
from collections.abc import Mapping, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Polygon

from rwalk_drake.planning.gait import Footstep, GaitSchedule

SIDE_COLOURS = {"left": "tab:blue", "right": "tab:red"}
BAND_COLOUR = "tab:orange"


@dataclasses.dataclass
class PlanSamples:
    """A walking plan sampled in time, with what the figures need.

    Attributes:
        time: Sample times (n,), s.
        com: CoM position (n, 2), m.
        zmp: ZMP (n, 2), m.
        rcof: Required coefficient of friction (n, 2), dimensionless.
        footsteps: The landed footsteps by index (-1 and 0 are the initial feet).
        gait: The step timing.
        foot_length: Sole length, m.
        foot_width: Sole width, m.
        zmp_margin: How far inside the sole edge the ZMP must stay, m.
        friction: Friction coefficient the planner assumes.
        velocity: Desired forward velocity, m/s.
        beta: ZMP weight of the QP.
        gamma: RCoF weight of the QP.
        failures: QP failures while planning.
    """

    time: np.ndarray
    com: np.ndarray
    zmp: np.ndarray
    rcof: np.ndarray
    footsteps: Mapping[int, Footstep]
    gait: GaitSchedule
    foot_length: float
    foot_width: float
    zmp_margin: float
    friction: float
    velocity: float
    beta: float
    gamma: float
    failures: int = 0


def sole_corners(footstep: Footstep, length: float, width: float, margin: float = 0.0):
    """The four corners (4, 2) of ``footstep``'s sole shrunk by ``margin`` on every side, m."""
    hx, hy = 0.5 * length - margin, 0.5 * width - margin
    c, s = math.cos(footstep.yaw), math.sin(footstep.yaw)
    R = np.array([[c, -s], [s, c]])
    local = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
    return footstep.xy + local @ R.T


def feet_on_ground(gait: GaitSchedule, t: float) -> tuple[int, ...]:
    """The footsteps under the robot at ``t``: two in double support, one in single."""
    k = gait.step_index(t)
    if k < 0:
        return (-1, 0)
    if gait.support(t) == "double":
        return (k - 1, k)
    return (k,)


def support_band(samples: PlanSamples, t: float) -> tuple[np.ndarray, np.ndarray, bool]:
    """Extent of the support region at ``t`` along x and y.

    Returns:
        ``(low, high, double)``: the region's lower and upper bounds (2,) in m,
        and whether it is double support. The region is the stance sole less
        the margin, or in double support the hull of both soles less the margin.
    """
    feet = feet_on_ground(samples.gait, t)
    corners = np.vstack(
        [
            sole_corners(
                samples.footsteps[k], samples.foot_length, samples.foot_width, samples.zmp_margin
            )
            for k in feet
        ]
    )
    return corners.min(axis=0), corners.max(axis=0), len(feet) == 2


def _bands(samples: PlanSamples) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rows = [support_band(samples, float(t)) for t in samples.time]
    low = np.array([r[0] for r in rows])
    high = np.array([r[1] for r in rows])
    double = np.array([r[2] for r in rows])
    return low, high, double


def _spans(time: np.ndarray, mask: np.ndarray) -> list[tuple[float, float]]:
    """Intervals of ``time`` where ``mask`` holds."""
    spans, start = [], None
    for k, on in enumerate(mask):
        if on and start is None:
            start = time[k]
        if not on and start is not None:
            spans.append((start, time[k]))
            start = None
    if start is not None:
        spans.append((start, time[-1]))
    return spans


def _weights(samples: PlanSamples) -> str:
    return f"beta = {samples.beta:g}, gamma = {samples.gamma:g}"


def plan_time_series_figure(samples: PlanSamples) -> Figure:
    """CoM and ZMP (x - v t and y) within the support band, and the RCoF."""
    t = samples.time
    ramp = samples.velocity * t
    low, high, double = _bands(samples)
    fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True, layout="constrained")
    for a, name in enumerate("xy"):
        ax = axes[a]
        shift = ramp if a == 0 else 0.0
        ax.fill_between(
            t, low[:, a] - shift, high[:, a] - shift, color=BAND_COLOUR, alpha=0.35,
            linewidth=0, zorder=1, label="support region (ZMP bound)",
        )  # fmt: skip
        ax.plot(t, samples.com[:, a] - shift, "k-", label="CoM")
        ax.plot(t, samples.zmp[:, a] - shift, "g-", lw=1.2, label="ZMP")
        ax.set_ylabel(f"{name} - {samples.velocity:g} t (m)" if a == 0 else "y (m)")
    bound = samples.friction / math.sqrt(2.0)
    ax = axes[2]
    ax.plot(t, samples.rcof[:, 0], label="RCoF x")
    ax.plot(t, samples.rcof[:, 1], label="RCoF y")
    ax.plot(t, np.linalg.norm(samples.rcof, axis=1), "k-", lw=0.8, label="|RCoF|")
    for sign in (-1.0, 1.0):
        ax.axhline(
            sign * bound, color="r", ls=":", lw=1,
            label=f"friction pyramid, mu / sqrt 2 = {bound:.2f}" if sign > 0 else None,
        )  # fmt: skip
    ax.set_ylabel("RCoF (-)")
    ax.set_xlabel("time (s)")
    for ax in axes:
        for k, (start, end) in enumerate(_spans(t, double)):
            ax.axvspan(
                start,
                end,
                color="0.5",
                alpha=0.15,
                lw=0,
                zorder=0,
                label="double support" if k == 0 else None,
            )
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
        ax.grid(alpha=0.25)
    ax.set_xlim(t[0], t[-1])
    fig.suptitle(
        f"Walking plan at {samples.velocity:g} m/s ({_weights(samples)}): CoM, ZMP and RCoF"
        f" ({samples.failures} QP failures)",
        fontsize="medium",
    )
    return fig


def plan_top_view_figure(samples: PlanSamples) -> Figure:
    """The footsteps (soles and their margins), the CoM and ZMP paths, seen from above."""
    steps = [samples.footsteps[k] for k in sorted(samples.footsteps)]
    corners = np.vstack([sole_corners(f, samples.foot_length, samples.foot_width) for f in steps])
    pad = 0.06
    x_lim = (corners[:, 0].min() - pad, corners[:, 0].max() + pad)
    y_lim = (corners[:, 1].min() - pad, corners[:, 1].max() + pad)
    aspect = (y_lim[1] - y_lim[0]) / (x_lim[1] - x_lim[0])
    width = 10.0
    fig, ax = plt.subplots(figsize=(width, width * aspect + 1.4), layout="constrained")
    for f in steps:
        colour = SIDE_COLOURS[f.side]
        ax.add_patch(
            Polygon(
                sole_corners(f, samples.foot_length, samples.foot_width), closed=True,
                fill=False, edgecolor=colour, lw=1.5,
            )
        )  # fmt: skip
        ax.add_patch(
            Polygon(
                sole_corners(f, samples.foot_length, samples.foot_width, samples.zmp_margin),
                closed=True, fill=False, edgecolor=colour, lw=0.6, ls=":",
            )
        )  # fmt: skip
        ax.text(f.xy[0], f.xy[1], str(f.index), ha="center", va="center", fontsize=7)
    ax.plot(samples.com[:, 0], samples.com[:, 1], "k-", label="CoM")
    ax.plot(samples.zmp[:, 0], samples.zmp[:, 1], "g-", lw=1, label="ZMP")
    for side, colour in SIDE_COLOURS.items():
        ax.plot([], [], color=colour, lw=1.5, label=f"{side} sole (numbered)")
    ax.plot([], [], color="0.3", lw=0.6, ls=":", label="sole less the ZMP margin")
    ax.set_aspect("equal")
    ax.set_xlim(*x_lim)
    ax.set_ylim(*y_lim)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(
        f"Walking plan, {len(steps) - 2} steps at {samples.velocity:g} m/s ({_weights(samples)})",
        fontsize="medium",
    )
    fig.legend(loc="outside lower center", ncol=5, fontsize=8, frameon=False)
    return fig


def plot_plan(samples: PlanSamples, out_dir: str | pathlib.Path) -> Sequence[pathlib.Path]:
    """Write ``out_dir/plan_top_view.png`` and ``out_dir/plan_time_series.png``."""
    out_dir = pathlib.Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, fig in (
        ("plan_top_view.png", plan_top_view_figure(samples)),
        ("plan_time_series.png", plan_time_series_figure(samples)),
    ):
        path = out_dir / name
        fig.savefig(path, dpi=120, bbox_inches="tight", pad_inches=0.1)
        plt.close(fig)
        paths.append(path)
    return paths
