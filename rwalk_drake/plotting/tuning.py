"""Figures of a tuning run (matplotlib, Agg backend: no display needed).

- :func:`plot_convergence`: the cost of every call and its running minimum
  (the paper's Fig. 3).
- :func:`plot_surrogate`: a heat map of the surrogate's mean cost over two
  weights with the evaluated points; with more than two weights, one panel
  per pair, the other weights held at the best point.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.ticker import MaxNLocator

GRID = 60


def plot_convergence(
    costs: Sequence[float], fell: Sequence[bool], path: Path, title: str = ""
) -> Path:
    """Cost J per call (fallen rollouts as crosses) and the running minimum; returns ``path``."""
    costs = np.asarray(costs, dtype=float)
    fell = np.asarray(fell, dtype=bool)
    calls = np.arange(1, len(costs) + 1)
    fig, ax = plt.subplots(figsize=(6.0, 3.8), layout="constrained")
    ax.plot(calls[~fell], costs[~fell], "o", color="tab:blue", ms=4, label="cost of the call")
    if fell.any():
        ax.plot(calls[fell], costs[fell], "x", color="tab:red", ms=6, label="call (fell)")
    ax.step(calls, np.minimum.accumulate(costs), where="post", color="k", label="best so far")
    if len(costs) and np.all(costs > 0) and costs.max() / costs.min() > 100:
        ax.set_yscale("log")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("call")
    ax.set_ylabel("cost J")
    ax.set_title(f"Convergence{': ' + title if title else ''}")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_surrogate(
    mean: Callable[[np.ndarray], np.ndarray],
    names: Sequence[str],
    bounds: Sequence[tuple[float, float]],
    points: np.ndarray,
    costs: np.ndarray,
    best: np.ndarray,
    path: Path,
) -> Path:
    """Heat map(s) of the surrogate's mean cost with the evaluated points; returns ``path``.

    Args:
        mean: maps points (n, d) in weight units to the predicted cost (n,).
        names: the d weights' names.
        bounds: (low, high) of each weight.
        points: evaluated points (m, d).
        costs: their costs (m,).
        best: the best point (d,); with d > 2 the slices pass through it.
        path: the PNG to write.
    """
    d = len(names)
    pairs = [(0, 1)] if d == 2 else list(itertools.combinations(range(d), 2))
    if d == 1:
        return _plot_surrogate_1d(mean, names, bounds, points, costs, path)
    columns = min(len(pairs), 3)
    rows = int(np.ceil(len(pairs) / columns))
    fig, axes = plt.subplots(
        rows, columns, figsize=(4.6 * columns, 3.9 * rows), layout="constrained", squeeze=False
    )
    for ax, (i, j) in zip(axes.flat, pairs, strict=False):
        u = np.linspace(*bounds[i], GRID)
        v = np.linspace(*bounds[j], GRID)
        uu, vv = np.meshgrid(u, v)
        grid = np.tile(np.asarray(best, dtype=float), (uu.size, 1))
        grid[:, i] = uu.ravel()
        grid[:, j] = vv.ravel()
        z = np.asarray(mean(grid)).reshape(uu.shape)
        image = ax.pcolormesh(uu, vv, z, shading="auto", cmap="viridis")
        fig.colorbar(image, ax=ax, label="predicted J")
        ax.scatter(points[:, i], points[:, j], c="w", edgecolors="k", s=18, label="evaluated")
        ax.plot(best[i], best[j], "*", color="tab:red", ms=14, mec="k", label="best")
        ax.set_xlabel(names[i])
        ax.set_ylabel(names[j])
        if d > 2:
            others = ", ".join(f"{names[k]}={best[k]:.3g}" for k in range(d) if k not in (i, j))
            ax.set_title(others, fontsize="small")
    for ax in list(axes.flat)[len(pairs) :]:
        ax.axis("off")
    axes.flat[0].legend(fontsize="small", loc="upper right")
    fig.suptitle("Surrogate mean of the cost" + (" (slices at the best point)" if d > 2 else ""))
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _plot_surrogate_1d(mean, names, bounds, points, costs, path: Path) -> Path:
    u = np.linspace(*bounds[0], 200)
    fig, ax = plt.subplots(figsize=(6.0, 3.8), layout="constrained")
    ax.plot(u, mean(u[:, None]), color="tab:blue", label="surrogate mean")
    ax.plot(points[:, 0], costs, "o", color="k", ms=4, label="evaluated")
    ax.set_xlabel(names[0])
    ax.set_ylabel("cost J")
    ax.legend(fontsize="small")
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
