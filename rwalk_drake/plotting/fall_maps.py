"""Fall-rate maps: the fall rate and the mean J of each (beta, gamma) cell, side by side.

One figure per case and strength, two panels over the same grid: the fall
rate of the cell's held-out draws (colour range 0-1, labelled "falls/draws")
and the mean J of those draws (log colour range over the map's cells, falls
included: J carries their penalty). A tuned point, if given, is marked on
both panels; its weights need not lie on the grid: its place between two grid
weights is linear in log10(1 + w), the spacing of the grid's ticks.
"""

from __future__ import annotations

import pathlib
import textwrap
from collections.abc import Mapping, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import LogNorm, Normalize, to_rgb
from matplotlib.figure import Figure
from matplotlib.ticker import FormatStrFormatter, NullLocator

from rwalk_drake.plotting.scenario_maps import CMAP, cost_ticks, text_colour

#: Colour map of the fall rate (0: white-ish, 1: dark red).
FALL_CMAP = "Reds"
#: Characters per line of the subtitle.
SUBTITLE_WIDTH = 100


def grid_position(weight: float, grid: Sequence[float]) -> float:
    """The place of ``weight`` on the grid's index axis (grid[k] is at k).

    Linear in log10(1 + w) between two grid weights; clipped to the grid's ends.
    """
    ticks = np.log10(1.0 + np.asarray(grid, dtype=float))
    return float(np.interp(np.log10(1.0 + float(weight)), ticks, np.arange(len(grid))))


def cost_norm(costs: Sequence[float]) -> LogNorm:
    """The log colour range of the finite, positive ``costs`` (J); 1-10 if there are none."""
    values = np.asarray(costs, dtype=float)
    values = values[np.isfinite(values) & (values > 0)]
    if values.size == 0:
        return LogNorm(vmin=1.0, vmax=10.0)
    low, high = float(values.min()), float(values.max())
    if high <= low:
        low, high = low / 2.0, high * 2.0
    return LogNorm(vmin=low, vmax=high)


def _arrays(cells: Sequence[Mapping], grid: list[float]) -> tuple[np.ndarray, ...]:
    """Fall rate, mean J, falls and draws by (gamma row, beta column); NaN where missing."""
    n = len(grid)
    rate, cost = np.full((n, n), np.nan), np.full((n, n), np.nan)
    falls, draws = np.zeros((n, n), dtype=int), np.zeros((n, n), dtype=int)
    for c in cells:
        i, j = grid.index(float(c["gamma"])), grid.index(float(c["beta"]))
        rate[i, j], cost[i, j] = float(c["fall_rate"]), float(c["cost_mean"])
        falls[i, j], draws[i, j] = int(c["falls"]), int(c["draws"])
    return rate, cost, falls, draws


def _panel(ax, values: np.ndarray, cmap_name: str, norm: Normalize, labels: np.ndarray) -> object:
    """One heat map on ``ax`` with a label in every cell that has a value."""
    cmap = plt.get_cmap(cmap_name)
    image = ax.imshow(
        np.ma.masked_invalid(values), origin="lower", cmap=cmap, norm=norm, aspect="equal"
    )
    n = values.shape[0]
    for i in range(n):
        for j in range(n):
            if np.isfinite(values[i, j]):
                colour = text_colour(to_rgb(cmap(norm(values[i, j]))))
                ax.text(j, i, labels[i, j], ha="center", va="center", fontsize=8, color=colour)
    return image


def fall_map_figure(
    cells: Sequence[Mapping],
    grid: Sequence[float],
    *,
    title: str = "",
    description: str = "",
    tuned: Mapping[str, float] | None = None,
) -> Figure:
    """The two panels of one case and strength.

    Args:
        cells: One dict per cell: ``beta``, ``gamma``, ``fall_rate`` (0-1),
            ``falls``, ``draws`` and ``cost_mean`` (J).
        grid: The weights of the grid (the same for beta and gamma).
        title: The first line of the title (the case and strength).
        description: The disturbance in words, wrapped under it.
        tuned: The tuned weights (``beta``, ``gamma``) to mark, or None.
    """
    grid = [float(g) for g in grid]
    rate, cost, falls, draws = _arrays(cells, grid)
    fig, (left, right) = plt.subplots(1, 2, figsize=(11.5, 5.4), layout="constrained")
    rate_labels = np.vectorize(lambda f, d: f"{f}/{d}")(falls, draws)
    image = _panel(left, rate, FALL_CMAP, Normalize(vmin=0.0, vmax=1.0), rate_labels)
    fig.colorbar(image, ax=left, label="fall rate of the held-out draws")
    norm = cost_norm(cost[np.isfinite(cost)])
    cost_labels = np.vectorize(lambda c: f"{c:.1f}" if c < 100 else f"{c:.0f}")(np.nan_to_num(cost))
    image = _panel(right, cost, CMAP, norm, cost_labels)
    bar = fig.colorbar(image, ax=right, label="mean J (log scale; falls carry their penalty)")
    bar.set_ticks(cost_ticks(norm.vmin, norm.vmax), labels=None)
    bar.ax.yaxis.set_major_formatter(FormatStrFormatter("%g"))
    bar.ax.yaxis.set_minor_locator(NullLocator())
    for ax, what in ((left, "fall rate"), (right, "mean J")):
        ax.set_xticks(range(len(grid)), [f"{g:g}" for g in grid])
        ax.set_yticks(range(len(grid)), [f"{g:g}" for g in grid])
        ax.set_xlabel("beta (weight of the ZMP error)")
        ax.set_ylabel("gamma (weight of the RCoF)")
        ax.set_title(what, fontsize=9)
        if tuned is not None:
            ax.plot(
                grid_position(tuned["beta"], grid),
                grid_position(tuned["gamma"], grid),
                marker="*", markersize=16, color="tab:cyan", markeredgecolor="black",
                linestyle="none",
                label=f"tuned ({tuned['beta']:.3g}, {tuned['gamma']:.3g})",
            )  # fmt: skip
            ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), fontsize=8, frameon=False)
    lines = [title] if title else []
    lines += textwrap.wrap(description, SUBTITLE_WIDTH) if description else []
    if lines:
        fig.suptitle("\n".join(lines), fontsize=9)
    return fig


def plot_fall_map(
    cells: Sequence[Mapping],
    grid: Sequence[float],
    path: str | pathlib.Path,
    **kwargs: object,
) -> pathlib.Path:
    """Write :func:`fall_map_figure` of ``cells`` to ``path`` (PNG); returns the path.

    Args:
        kwargs: ``title``, ``description`` and ``tuned`` of :func:`fall_map_figure`.
    """
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig = fall_map_figure(cells, grid, **kwargs)  # type: ignore[arg-type]
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
