"""Figures of a tuning run (matplotlib, Agg backend: no display needed).

- :func:`plot_convergence`: the cost of every call and its running minimum
  (the paper's Fig. 3), on a log scale, falls marked, the end of the initial
  random points marked.
- :func:`plot_surrogate`: a heat map (log colour scale) of the surrogate's mean
  cost over two weights with the evaluated points, falls marked apart; with
  more than two weights, one panel per pair, the other weights held at the
  best point.

Each ``plot_*`` writes a PNG; the matching ``*_figure`` builds the figure
without writing it (for tests and notebooks).
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

GRID = 60

#: Axis labels of the known weights: what each one weighs in the walking QP.
WEIGHT_LABELS: dict[str, str] = {
    "alpha": "alpha (weight of the CoM velocity error)",
    "beta": "beta (weight of the ZMP error)",
    "gamma": "gamma (weight of the RCoF)",
    "delta": "delta (weight of a footstep's distance from its reach centre)",
}

#: Fraction of each weight's range added on both sides of the surrogate's axes,
#: so that points on the bounds are drawn whole.
AXIS_MARGIN = 0.04

FALL_STYLE = {"marker": "x", "color": "tab:red", "linestyle": "none"}


def tuning_title(
    scenario: str = "",
    seed: int | None = None,
    duration: float | None = None,
    disturbances: int | None = None,
) -> str:
    """The run's description for figure titles, e.g. ``push, seed 0, 5 s walks, K = 1``.

    Args:
        scenario: The disturbance case.
        seed: The run's seed.
        duration: Simulated time of each rollout, s.
        disturbances: K, the disturbances drawn per call (1: the nominal one).
    """
    parts = [scenario] if scenario else []
    if seed is not None:
        parts.append(f"seed {seed}")
    if duration is not None:
        parts.append(f"{duration:g} s walks")
    if disturbances is not None:
        parts.append(
            f"K = {disturbances} disturbance{'s' if disturbances != 1 else ''} per call"
            if disturbances > 1
            else "K = 1 (nominal disturbance)"
        )
    return ", ".join(parts)


def weight_label(name: str) -> str:
    """The axis label of a weight: what it weighs, when known."""
    return WEIGHT_LABELS.get(name, name)


def convergence_figure(
    costs: Sequence[float],
    fell: Sequence[bool],
    title: str = "",
    *,
    initial_points: int | None = None,
) -> Figure:
    """The figure of :func:`plot_convergence` (not written)."""
    costs = np.asarray(costs, dtype=float)
    fell = np.asarray(fell, dtype=bool)
    calls = np.arange(1, len(costs) + 1)
    fig, ax = plt.subplots(figsize=(6.4, 4.2), layout="constrained")
    ax.set_yscale("log")
    ax.plot(calls[~fell], costs[~fell], "o", color="tab:blue", ms=4, label="call (walked)")
    if fell.any():
        ax.plot(calls[fell], costs[fell], ms=7, mew=1.6, label="call (fell)", **FALL_STYLE)
    if len(costs):
        ax.step(calls, np.minimum.accumulate(costs), where="post", color="k", label="best so far")
    if initial_points is not None and 0 < initial_points < len(costs):
        ax.axvline(initial_points + 0.5, color="0.4", linestyle="--", linewidth=1.0)
        ax.annotate(
            "initial points | model-guided",
            xy=(initial_points + 0.5, 1.0),
            xycoords=("data", "axes fraction"),
            xytext=(0, 3),
            textcoords="offset points",
            ha="center",
            va="bottom",
            fontsize="small",
            color="0.3",
        )
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlim(0.5, max(len(costs), 1) + 0.5)
    ax.set_xlabel("call")
    ax.set_ylabel("cost J (log scale)")
    ax.grid(True, which="both", alpha=0.25)
    fig.suptitle(f"Convergence{': ' + title if title else ''}", fontsize="medium")
    fig.legend(loc="outside lower center", ncol=3, fontsize="small", frameon=False)
    return fig


def plot_convergence(
    costs: Sequence[float],
    fell: Sequence[bool],
    path: Path,
    title: str = "",
    *,
    initial_points: int | None = None,
) -> Path:
    """Cost J per call and the running minimum on a log scale; returns ``path``.

    Args:
        costs: J of each call, in call order.
        fell: Whether each call's rollout fell (drawn as red crosses).
        path: The PNG to write.
        title: After "Convergence: " (see :func:`tuning_title`).
        initial_points: Calls before the surrogate guides the search (the
            initial design); a dashed line marks where they end.
    """
    fig = convergence_figure(costs, fell, title, initial_points=initial_points)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return Path(path)


def surrogate_figure(
    mean: Callable[[np.ndarray], np.ndarray],
    names: Sequence[str],
    bounds: Sequence[tuple[float, float]],
    points: np.ndarray,
    costs: np.ndarray,
    best: np.ndarray,
    *,
    fell: Sequence[bool] | None = None,
    title: str = "",
    log_axes: bool = False,
    recommended: np.ndarray | None = None,
) -> Figure:
    """The figure of :func:`plot_surrogate` (not written)."""
    d = len(names)
    points = np.asarray(points, dtype=float).reshape(-1, d)
    costs = np.asarray(costs, dtype=float)
    best = np.asarray(best, dtype=float)
    fell = np.zeros(len(points), dtype=bool) if fell is None else np.asarray(fell, dtype=bool)
    if recommended is not None:
        recommended = np.asarray(recommended, dtype=float).reshape(d)
    if d == 1:
        return _surrogate_figure_1d(
            mean, names, bounds, points, costs, fell, title, log_axes, best, recommended
        )
    pairs = list(itertools.combinations(range(d), 2))
    columns = min(len(pairs), 3)
    rows = int(np.ceil(len(pairs) / columns))
    fig, axes = plt.subplots(
        rows, columns, figsize=(5.0 * columns, 4.4 * rows + 0.5), layout="constrained",
        squeeze=False,
    )  # fmt: skip
    surfaces = [_surrogate_slice(mean, bounds, best, i, j, log_axes) for i, j in pairs]
    norm = _log_norm([z for _, _, z in surfaces] + [costs])
    for ax, (i, j), (uu, vv, z) in zip(axes.flat, pairs, surfaces, strict=False):
        image = ax.pcolormesh(
            uu, vv, np.clip(z, norm.vmin, None), shading="auto", cmap="viridis", norm=norm
        )
        _mark_points(ax, points[:, [i, j]], fell, best[[i, j]], recommended, (i, j))
        _weight_axis(ax, "x", bounds[i], log_axes)
        _weight_axis(ax, "y", bounds[j], log_axes)
        ax.set_facecolor("0.92")
        ax.set_xlabel(weight_label(names[i]))
        ax.set_ylabel(weight_label(names[j]))
        if d > 2:
            others = ", ".join(f"{names[k]}={best[k]:.3g}" for k in range(d) if k not in (i, j))
            ax.set_title(others, fontsize="small")
    fig.colorbar(image, ax=axes, label="predicted J (log scale)")
    for ax in list(axes.flat)[len(pairs) :]:
        ax.axis("off")
    handles, labels = axes.flat[0].get_legend_handles_labels()
    fig.legend(
        handles, labels, loc="outside lower center", ncol=2 if columns == 1 else 4,
        fontsize="small", frameon=False,
    )  # fmt: skip
    heading = "Surrogate mean of the cost" + (" (slices at the lowest J seen)" if d > 2 else "")
    fig.suptitle(heading + (f"\n{title}" if title else ""), fontsize="medium")
    return fig


def _surrogate_slice(
    mean: Callable[[np.ndarray], np.ndarray],
    bounds: Sequence[tuple[float, float]],
    best: np.ndarray,
    i: int,
    j: int,
    log_axes: bool,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(u, v, J)`` grids of the surrogate mean over weights ``i``, ``j``; the rest at ``best``."""
    u = _axis_samples(bounds[i], GRID, log_axes)
    v = _axis_samples(bounds[j], GRID, log_axes)
    uu, vv = np.meshgrid(u, v)
    grid = np.tile(best, (uu.size, 1))
    grid[:, i] = uu.ravel()
    grid[:, j] = vv.ravel()
    return uu, vv, np.asarray(mean(grid), dtype=float).reshape(uu.shape)


def _mark_points(
    ax,
    points: np.ndarray,
    fell: np.ndarray,
    best: np.ndarray,
    recommended: np.ndarray | None,
    pair: tuple[int, int],
) -> None:
    """The evaluated points (walked, fell), the lowest J seen and the recommendation.

    ``points`` (n, 2) and ``best`` (2,) are in the plotted pair of weights;
    ``recommended`` is the full point, ``pair`` the plotted indices in it.
    """
    walked = ~fell
    ax.scatter(
        points[walked, 0], points[walked, 1], c="w", edgecolors="k", s=20,
        label="evaluated (walked)", clip_on=False, zorder=3,
    )  # fmt: skip
    if fell.any():
        ax.scatter(
            points[fell, 0], points[fell, 1], marker="x", c="tab:red", s=30,
            linewidths=1.5, label="evaluated (fell)", clip_on=False, zorder=3,
        )  # fmt: skip
    ax.plot(
        best[0], best[1], "*", color="gold", ms=16, mec="k", label="lowest J seen",
        clip_on=False, zorder=4,
    )  # fmt: skip
    if recommended is not None:
        ax.plot(
            recommended[pair[0]], recommended[pair[1]], "D", mfc="none", mec="tab:cyan",
            mew=2.0, ms=13, label="recommended", clip_on=False, zorder=5,
        )  # fmt: skip


def plot_surrogate(
    mean: Callable[[np.ndarray], np.ndarray],
    names: Sequence[str],
    bounds: Sequence[tuple[float, float]],
    points: np.ndarray,
    costs: np.ndarray,
    best: np.ndarray,
    path: Path,
    *,
    fell: Sequence[bool] | None = None,
    title: str = "",
    log_axes: bool = False,
    recommended: np.ndarray | None = None,
) -> Path:
    """Heat map(s) of the surrogate's mean cost with the evaluated points; returns ``path``.

    Args:
        mean: maps points (n, d) in weight units to the predicted cost (n,).
        names: the d weights' names.
        bounds: (low, high) of each weight.
        points: evaluated points (m, d).
        costs: their costs (m,).
        best: the point of the lowest J seen (d,), a gold star; with d > 2
            the slices pass through it.
        path: the PNG to write.
        fell: whether each evaluated point fell (red crosses; white dots walked).
        title: the run (see :func:`tuning_title`), after the heading.
        log_axes: draw each weight on the tuner's log search space, u = log10(1 + w)
            (ticks still in w), so that the basin at small weights is visible.
        recommended: the tuner's recommendation (d,), the weights to use
            (:mod:`~rwalk_drake.tuning.recommendation`, or the confirmed call of
            :mod:`~rwalk_drake.tuning.confirmation`), a cyan diamond (with
            d > 2 drawn on the slices through ``best``); None draws none.
    """
    fig = surrogate_figure(
        mean, names, bounds, points, costs, best, fell=fell, title=title, log_axes=log_axes,
        recommended=recommended,
    )  # fmt: skip
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def _log_norm(values: Sequence[np.ndarray]) -> LogNorm:
    """A log colour norm spanning the positive finite values (a decade if only one)."""
    finite = np.concatenate([np.asarray(v, dtype=float).ravel() for v in values])
    finite = finite[np.isfinite(finite) & (finite > 0)]
    if finite.size == 0:
        return LogNorm(vmin=1e-3, vmax=1.0)
    low, high = float(finite.min()), float(finite.max())
    if high <= low:
        low, high = low / 10.0, high * 10.0
    return LogNorm(vmin=low, vmax=high)


def _log1p10(w: np.ndarray) -> np.ndarray:
    # Defined a little below w = 0 too, for the axis margin.
    return np.log10(1.0 + np.maximum(w, -0.999))


def _expm1_10(u: np.ndarray) -> np.ndarray:
    return 10.0 ** np.asarray(u) - 1.0


def _axis_samples(bounds: tuple[float, float], n: int, log_axes: bool) -> np.ndarray:
    """``n`` weights from ``low`` to ``high``, evenly spaced in w or in log10(1 + w)."""
    low, high = bounds
    if not log_axes:
        return np.linspace(low, high, n)
    return _expm1_10(np.linspace(_log1p10(low), _log1p10(high), n))


def _weight_axis(ax, which: str, bounds: tuple[float, float], log_axes: bool) -> None:
    """Limits with a margin, on a linear or a log10(1 + w) scale with ticks in w."""
    low, high = bounds
    set_lim = ax.set_xlim if which == "x" else ax.set_ylim
    if not log_axes:
        pad = AXIS_MARGIN * (high - low)
        set_lim(low - pad, high + pad)
        return
    set_scale = ax.set_xscale if which == "x" else ax.set_yscale
    set_scale("function", functions=(_log1p10, _expm1_10))
    u_low, u_high = float(_log1p10(low)), float(_log1p10(high))
    pad = AXIS_MARGIN * (u_high - u_low)
    set_lim(float(_expm1_10(u_low - pad)), float(_expm1_10(u_high + pad)))
    ticks = [w for w in (0.0, 1.0, 10.0, 100.0, 1000.0, 10000.0) if low <= w <= high]
    (ax.set_xticks if which == "x" else ax.set_yticks)(ticks, [f"{w:g}" for w in ticks])


def _surrogate_figure_1d(
    mean, names, bounds, points, costs, fell, title, log_axes, best, recommended
) -> Figure:
    u = _axis_samples(bounds[0], 200, log_axes)
    fig, ax = plt.subplots(figsize=(6.0, 4.0), layout="constrained")
    ax.set_yscale("log")
    ax.plot(u, mean(u[:, None]), color="tab:blue", label="surrogate mean")
    ax.plot(points[~fell, 0], costs[~fell], "o", color="k", ms=4, label="evaluated (walked)")
    if fell.any():
        ax.plot(points[fell, 0], costs[fell], ms=6, label="evaluated (fell)", **FALL_STYLE)
    ax.axvline(best[0], color="gold", lw=2.0, label="lowest J seen")
    if recommended is not None:
        ax.axvline(recommended[0], color="tab:cyan", lw=1.5, ls="--", label="recommended")
    _weight_axis(ax, "x", bounds[0], log_axes)
    ax.set_xlabel(weight_label(names[0]))
    ax.set_ylabel("cost J (log scale)")
    ax.set_title("Surrogate mean of the cost" + (f": {title}" if title else ""), fontsize="medium")
    fig.legend(loc="outside lower center", ncol=3, fontsize="small", frameon=False)
    return fig
