"""Fall-rate maps: the fall rate and the mean J of each (beta, gamma) cell, side by side.

One figure per case and strength, two panels over the same grid: the fall
rate of the cell's held-out draws (colour range 0-1, labelled "falls/draws")
and the mean J of those draws (log colour range over the map's cells, falls
included: J carries their penalty). A tuned point, if given, is marked on
both panels; its weights need not lie on the grid: its place between two grid
weights is linear in log10(1 + w), the spacing of the grid's ticks.

:func:`tradeoff_figure` draws the trade-off the weights make, one panel per
case: the held-out fall rate against the mean J (log scale) of every map cell,
and of the validated settings (the two corners and the tuned weights) with
their Wilson 95 % intervals as error bars.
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
from matplotlib.ticker import FormatStrFormatter, FuncFormatter, NullFormatter, NullLocator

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


#: Marker and colour of a validated setting by label, in the order they are drawn.
POINT_STYLE = {
    "initial": ("s", "tab:blue"),
    "zero": ("D", "tab:orange"),
    "tuned": ("*", "tab:green"),
}
#: Style of any other validated label.
OTHER_POINT_STYLE = ("o", "tab:purple")


def _weight(value: float) -> str:
    """A weight as a label: whole from 100 on, three significant digits below."""
    return f"{value:.0f}" if value >= 100 else f"{value:.3g}"


def _cells_to_label(cells: Sequence[Mapping]) -> list[Mapping]:
    """The map cells that get a beta,gamma label: those that fell, and the lowest J."""
    if not cells:
        return []
    lowest = min(cells, key=lambda c: c["cost_mean"])
    return [c for c in cells if c["fall_rate"] > 0 or c is lowest]


def _log_j_axis(ax) -> None:
    """Plain numbers on the log J axis; the minor ticks labelled within one decade."""
    plain = FuncFormatter(lambda v, _: f"{v:g}")
    ax.xaxis.set_major_formatter(plain)
    low, high = ax.get_xlim()
    ax.xaxis.set_minor_formatter(plain if high / low < 10.0 else NullFormatter())


def _tradeoff_panel(ax, panel: Mapping) -> None:
    """One case: its map cells (grey, those that fell labelled beta,gamma) and its
    validated points."""
    cells, points = panel.get("cells") or [], panel.get("points") or []
    for c in cells:
        ax.plot(c["cost_mean"], c["fall_rate"], "o", color="0.6", markersize=4, zorder=1)
    for c in _cells_to_label(cells):
        ax.annotate(
            f"{c['beta']:g},{c['gamma']:g}", (c["cost_mean"], c["fall_rate"]),
            xytext=(3, 3), textcoords="offset points", fontsize=6, color="0.35",
        )  # fmt: skip
    if cells:
        ax.plot([], [], "o", color="0.6", markersize=4, label=f"map cells ({panel['map_note']})")
    for p in points:
        marker, colour = POINT_STYLE.get(p["label"], OTHER_POINT_STYLE)
        rate = float(p["fall_rate"])
        low, high = (float(v) for v in p["fall_rate_ci95"])
        ax.errorbar(
            p["cost_mean"], rate, yerr=[[rate - low], [high - rate]], fmt=marker, color=colour,
            markersize=11 if marker == "*" else 7, markeredgecolor="black", capsize=3, zorder=3,
            label=f"{p['label']} ({_weight(p['beta'])}, {_weight(p['gamma'])}): "
            f"{p['falls']}/{p['trials']} fell",
        )  # fmt: skip
    if not cells:
        note = panel.get("map_note") or "no fall-rate map of this case yet"
        ax.text(0.5, 0.96, f"{note}: validated points only", transform=ax.transAxes,
                ha="center", va="top", fontsize=8, color="0.3")  # fmt: skip
    if not cells and not points:
        ax.text(0.5, 0.5, "not run yet", transform=ax.transAxes, ha="center", fontsize=10)
    else:
        ax.set_xscale("log")
        _log_j_axis(ax)
        ax.legend(loc="upper left", bbox_to_anchor=(0.0, 0.9), fontsize=7, frameon=False)
    ax.set_ylim(-0.05, 1.05)
    ax.set_xlabel("mean J of the held-out draws (log scale; falls carry their penalty)")
    ax.set_ylabel("held-out fall rate")
    ax.set_title(panel.get("title", ""), fontsize=9)
    ax.grid(True, which="major", alpha=0.3)


def tradeoff_figure(panels: Sequence[Mapping], title: str = "") -> Figure:
    """The fall rate against the mean J, one panel per case (two columns).

    Args:
        panels: One dict per case: ``title``; ``cells``, the map's cells
            (``beta``, ``gamma``, ``fall_rate``, ``cost_mean``; empty or None:
            no map); ``map_note``, what the cells are (e.g. "4 draws each"), or
            without cells why there are none; and ``points``, the validated
            settings (``label``, ``beta``, ``gamma``, ``falls``, ``trials``,
            ``fall_rate``, ``fall_rate_ci95`` as [low, high], ``cost_mean``, J).
        title: The figure's title.
    """
    if not panels:
        raise ValueError("tradeoff_figure needs at least one panel")
    columns = min(2, len(panels))
    rows = -(-len(panels) // columns)
    fig, axes = plt.subplots(
        rows, columns, figsize=(6.4 * columns, 4.6 * rows), layout="constrained", squeeze=False
    )
    for ax, panel in zip(axes.flat, panels, strict=False):
        _tradeoff_panel(ax, panel)
    for ax in list(axes.flat)[len(panels) :]:
        ax.set_visible(False)
    if title:
        fig.suptitle(title, fontsize=10)
    return fig


def plot_tradeoff(
    panels: Sequence[Mapping], path: str | pathlib.Path, title: str = ""
) -> pathlib.Path:
    """Write :func:`tradeoff_figure` of ``panels`` to ``path`` (PNG); returns the path."""
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig = tradeoff_figure(panels, title)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
