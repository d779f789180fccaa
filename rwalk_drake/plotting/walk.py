"""Figures of one walking rollout (matplotlib, written to PNG)."""

from __future__ import annotations

import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Rectangle

from rwalk_drake.robot.humanoid import SOLE_SIZE


def plot_rollout(arrays: dict[str, np.ndarray], path: str | pathlib.Path, title: str = "") -> None:
    """Planned against realised CoM velocity, and a top view of the footsteps.

    Args:
        arrays: A rollout's arrays (``rollout.npz``).
        path: The PNG to write.
        title: Figure title.
    """
    t = arrays["time"]
    v = arrays["com_velocity"]
    v_plan = arrays["planned_com_velocity"]
    fig, axes = plt.subplots(1, 2, figsize=(13, 4.8), gridspec_kw={"width_ratios": [1.2, 1]})
    ax = axes[0]
    for i, (name, colour) in enumerate((("x", "C0"), ("y", "C1"))):
        ax.plot(t, v[:, i], color=colour, label=f"realised $\\dot c_{name}$")
        ax.plot(t, v_plan[:, i], color=colour, linestyle="--", label=f"planned $\\dot c_{name}$")
    desired = arrays["desired_velocity"]
    ax.axhline(desired[0], color="k", linewidth=0.8, linestyle=":", label="desired $\\dot c_x$")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("CoM velocity [m/s]")
    ax.legend(loc="upper right", fontsize=8, ncol=2)
    ax.grid(alpha=0.3)

    ax = axes[1]
    com = arrays["com_position"]
    ax.plot(com[:, 0], com[:, 1], color="C2", label="CoM")
    planned = arrays["planned_footsteps"]
    realised = arrays["realised_footsteps"]
    sides = arrays["footstep_side"]
    length, width = SOLE_SIZE
    for j in range(planned.shape[0]):
        colour = "C0" if sides[j] == 0 else "C3"
        x, y = planned[j]
        ax.add_patch(
            Rectangle(
                (x - length / 2, y - width / 2), length, width,
                fill=False, edgecolor=colour, linestyle="--", linewidth=1.0,
            )
        )  # fmt: skip
        ax.plot(*realised[j], marker="x", color=colour, markersize=6)
    ax.plot([], [], color="C0", linestyle="--", label="planned left")
    ax.plot([], [], color="C3", linestyle="--", label="planned right")
    ax.plot([], [], color="k", marker="x", linestyle="none", label="realised (sole centre)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
