"""Maps of the objective J over a grid of (beta, gamma), one per disturbance scenario.

The maps of all scenarios share one logarithmic colour range
(:func:`shared_cost_norm`), so a colour means the same J in every panel.
Walking cells are coloured by J and labelled with it; fallen cells are grey and
hatched, labelled "fell" with their J (the fall penalty dominates it).
"""

from __future__ import annotations

import math
import pathlib
import textwrap
from collections.abc import Mapping, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import LogNorm, Normalize, to_rgb
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle
from matplotlib.ticker import FormatStrFormatter, NullLocator

CMAP = "viridis"
FALL_FACE = "0.82"
FALL_HATCH = "///"
#: Characters per line of a map's subtitle.
SUBTITLE_WIDTH = 62


def push_direction_words(direction: float) -> str:
    """A push's horizontal direction in words: "lateral (+y)", "forward (+x)", ...

    Args:
        direction: Angle of the force from +x, rad.
    """
    degrees = math.degrees(direction) % 360.0
    named = {
        0.0: "forward (+x)",
        90.0: "lateral (+y)",
        180.0: "backward (-x)",
        270.0: "lateral (-y)",
    }
    for angle, words in named.items():
        if min(abs(degrees - angle), 360.0 - abs(degrees - angle)) < 0.5:
            return words
    return f"{degrees:.0f} deg from +x"


def shared_cost_norm(records: Sequence[Mapping]) -> LogNorm:
    """One log colour range over the walking cells of all maps.

    Args:
        records: Every map's evaluations (``cost``, ``fell``).
    """
    costs = np.array([float(r["cost"]) for r in records if not r["fell"]], dtype=float)
    costs = costs[np.isfinite(costs) & (costs > 0)]
    if costs.size == 0:
        return LogNorm(vmin=1.0, vmax=10.0)
    low, high = float(costs.min()), float(costs.max())
    if high <= low:
        low, high = low / 2.0, high * 2.0
    return LogNorm(vmin=low, vmax=high)


def cost_ticks(low: float, high: float) -> list[float]:
    """Ticks 1, 2, 5, 10, 20, ... between ``low`` and ``high`` (J, > 0), both ends included."""
    ticks = [low]
    for exponent in range(math.floor(math.log10(low)), math.ceil(math.log10(high)) + 1):
        for mantissa in (1.0, 2.0, 5.0):
            tick = mantissa * 10.0**exponent
            if low * 1.15 < tick < high / 1.15:
                ticks.append(tick)
    ticks.append(high)
    return [float(f"{t:.2g}") for t in ticks]


def text_colour(face: tuple[float, float, float]) -> str:
    """Black or white, whichever reads better on ``face`` (RGB in [0, 1])."""
    r, g, b = (c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4 for c in face[:3])
    luminance = 0.2126 * r + 0.7152 * g + 0.0722 * b
    return "black" if luminance > 0.18 else "white"


def scenario_map_figure(
    records: Sequence[Mapping],
    scenario: str,
    grid: Sequence[float],
    *,
    norm: Normalize | None = None,
    description: str = "",
    seeds: Sequence[int] = (0,),
) -> Figure:
    """J over (beta, gamma) for one scenario.

    Args:
        records: This scenario's evaluations (``beta``, ``gamma``, ``cost``, ``fell``).
        scenario: Its name.
        grid: The weights of the grid (the same for beta and gamma).
        norm: The colour range (:func:`shared_cost_norm` of all maps); this
            map's own if None (then the title says so).
        description: The disturbance, wrapped into the subtitle.
        seeds: The seeds of each cell's rollouts.
    """
    grid = [float(g) for g in grid]
    n = len(grid)
    cost = np.full((n, n), np.nan)
    fell = np.zeros((n, n), dtype=bool)
    for r in records:
        i, j = grid.index(float(r["gamma"])), grid.index(float(r["beta"]))
        cost[i, j] = float(r["cost"])
        fell[i, j] = bool(r["fell"])
    own_norm = norm is None
    if own_norm:
        norm = shared_cost_norm(records)
    cmap = plt.get_cmap(CMAP)
    fig, ax = plt.subplots(figsize=(6.4, 5.6), layout="constrained")
    walking = np.ma.masked_where(fell | ~np.isfinite(cost), cost)
    image = ax.imshow(walking, origin="lower", cmap=cmap, norm=norm)
    bar = fig.colorbar(image, ax=ax, label="J of the walking cells (log scale)")
    bar.set_ticks(cost_ticks(norm.vmin, norm.vmax), labels=None)
    bar.ax.yaxis.set_major_formatter(FormatStrFormatter("%g"))
    bar.ax.yaxis.set_minor_locator(NullLocator())
    for i in range(n):
        for j in range(n):
            if not np.isfinite(cost[i, j]):
                continue
            if fell[i, j]:
                ax.add_patch(
                    Rectangle(
                        (j - 0.5, i - 0.5), 1.0, 1.0, facecolor=FALL_FACE, hatch=FALL_HATCH,
                        edgecolor="0.6", linewidth=0.0, label="_fell",
                    )
                )  # fmt: skip
                label, colour = f"fell\n{cost[i, j]:.0f}", "black"
            else:
                label = f"{cost[i, j]:.1f}" if cost[i, j] < 100 else f"{cost[i, j]:.0f}"
                colour = text_colour(to_rgb(cmap(norm(cost[i, j]))))
            ax.text(j, i, label, ha="center", va="center", fontsize=8, color=colour)
    ax.set_xticks(range(n), [f"{g:g}" for g in grid])
    ax.set_yticks(range(n), [f"{g:g}" for g in grid])
    ax.set_xlabel("beta (weight of the ZMP error)")
    ax.set_ylabel("gamma (weight of the RCoF)")
    seeds = list(seeds)
    per_cell = (
        f"1 rollout per cell (seed {seeds[0]})"
        if len(seeds) == 1
        else f"{len(seeds)} rollouts per cell (seeds {', '.join(map(str, seeds))}), mean J"
    )
    lines = [f"J over (beta, gamma): {scenario}"]
    lines += textwrap.wrap(description, SUBTITLE_WIDTH) if description else []
    lines.append(per_cell + ("; colour range of this map only" if own_norm else ""))
    ax.set_title("\n".join(lines), fontsize=8.5)
    ax.add_patch(
        Rectangle((0, 0), 0, 0, facecolor=FALL_FACE, hatch=FALL_HATCH, edgecolor="0.6",
                  label="fell (J includes the fall penalty)")
    )  # fmt: skip
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.1), fontsize=8, frameon=False)
    return fig


def scenario_map_figures(
    records: Sequence[Mapping],
    grid: Sequence[float],
    *,
    descriptions: Mapping[str, str] | None = None,
    seeds: Sequence[int] = (0,),
    norm_records: Sequence[Mapping] | None = None,
) -> dict[str, Figure]:
    """One :func:`scenario_map_figure` per scenario in ``records``, all on one colour range.

    Args:
        records: Evaluations with a ``scenario`` key.
        grid: The weights of the grid.
        descriptions: Each scenario's disturbance in words.
        seeds: The seeds of each cell's rollouts.
        norm_records: The evaluations whose J span the colour range (None:
            ``records``), e.g. those of several maps drawn to be compared.

    Returns:
        The figures by scenario, in the order the scenarios first appear.
    """
    norm = shared_cost_norm(records if norm_records is None else norm_records)
    scenarios = list(dict.fromkeys(r["scenario"] for r in records))
    return {
        scenario: scenario_map_figure(
            [r for r in records if r["scenario"] == scenario],
            scenario,
            grid,
            norm=norm,
            description=(descriptions or {}).get(scenario, ""),
            seeds=seeds,
        )
        for scenario in scenarios
    }


def plot_scenario_maps(
    records: Sequence[Mapping],
    grid: Sequence[float],
    out_dir: str | pathlib.Path,
    *,
    descriptions: Mapping[str, str] | None = None,
    seeds: Sequence[int] = (0,),
    suffix: str = "",
    norm_records: Sequence[Mapping] | None = None,
) -> list[pathlib.Path]:
    """Write ``out_dir/scenario_map_<scenario><suffix>.png`` of :func:`scenario_map_figures`.

    Args:
        suffix: Appended to each file's stem (e.g. "_mujoco").
        norm_records: See :func:`scenario_map_figures`.

    Returns:
        The paths written, in the order the scenarios first appear.
    """
    out_dir = pathlib.Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    figures = scenario_map_figures(
        records, grid, descriptions=descriptions, seeds=seeds, norm_records=norm_records
    )
    for scenario, fig in figures.items():
        path = out_dir / f"scenario_map_{scenario}{suffix}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths
