"""Convergence and surrogate figures: written, log scales, falls apart, margins, titles."""

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.colors import LogNorm

from rwalk_drake.plotting.tuning import (
    convergence_figure,
    plot_convergence,
    plot_surrogate,
    surrogate_figure,
    tuning_title,
)
from tests.support.paths import ROOT

COSTS = [790.0, 45.0, 810.0, 12.0, 30.0, 5.1, 700.0, 8.0]
FELL = [True, False, True, False, False, False, True, False]


def _lines_with_marker(ax, marker):
    return [line for line in ax.get_lines() if line.get_marker() == marker]


def test_convergence_is_log_with_falls_marked_apart():
    fig = convergence_figure(COSTS, FELL, tuning_title("push", 0, 5.0, 1), initial_points=3)
    ax = fig.axes[0]
    assert ax.get_yscale() == "log"
    (falls,) = _lines_with_marker(ax, "x")
    assert list(falls.get_xdata()) == [1, 3, 7]
    (walked,) = _lines_with_marker(ax, "o")
    assert falls.get_color() != walked.get_color()
    # The end of the initial points: a vertical line between call 3 and call 4.
    assert any(list(line.get_xdata()) == [3.5, 3.5] for line in ax.get_lines())
    plt.close(fig)


def test_convergence_legend_is_off_the_points_and_title_names_the_run():
    fig = convergence_figure(COSTS, FELL, tuning_title("push", 3, 5.0, 4), initial_points=3)
    ax = fig.axes[0]
    assert ax.get_legend() is None and len(fig.legends) == 1
    fig.canvas.draw()
    legend_box = fig.legends[0].get_window_extent()
    assert not legend_box.overlaps(ax.get_window_extent())
    title = fig.get_suptitle()
    assert "'" not in title and '"' not in title
    for part in ("push", "seed 3", "5 s", "K = 4"):
        assert part in title
    plt.close(fig)


def test_plot_convergence_writes_png(tmp_path):
    path = plot_convergence(COSTS, FELL, tmp_path / "convergence.png", "none")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def _mean(points):
    points = np.atleast_2d(points)
    return 5.0 + 0.8 * points[:, 0] + 1e-4 * points[:, 1] ** 2  # 5 .. 905


def _surrogate(**kwargs):
    points = np.array([[1000.0, 1000.0], [0.0, 0.0], [500.0, 0.0], [1000.0, 300.0]])
    costs = np.array([905.0, 5.0, 400.0, 815.0])
    fell = [True, False, False, True]
    return surrogate_figure(
        _mean, ["beta", "gamma"], [(0.0, 1000.0), (0.0, 1000.0)], points, costs,
        np.array([0.0, 0.0]), fell=fell, **kwargs,
    )  # fmt: skip


def test_surrogate_has_log_colours_falls_apart_and_margins():
    fig = _surrogate(title="push")
    ax = fig.axes[0]
    (mesh,) = ax.collections[:1]
    assert isinstance(mesh.norm, LogNorm)
    assert mesh.norm.vmin == pytest.approx(5.0) and mesh.norm.vmax == pytest.approx(905.0)
    markers = {c.get_label(): c for c in ax.collections[1:]}
    assert len(markers["evaluated (fell)"].get_offsets()) == 2
    assert len(markers["evaluated (walked)"].get_offsets()) == 2
    # Points on the bounds (the best at (0, 0), the start at (1000, 1000)) are inside the frame.
    low, high = ax.get_xlim()
    assert low < 0.0 and high > 1000.0
    low, high = ax.get_ylim()
    assert low < 0.0 and high > 1000.0
    assert "ZMP" in ax.get_xlabel() and "RCoF" in ax.get_ylabel()
    assert "push" in fig.get_suptitle()
    assert ax.get_legend() is None and len(fig.legends) == 1
    plt.close(fig)


def test_surrogate_marks_the_lowest_j_seen_and_the_recommendation_apart():
    fig = _surrogate(recommended=np.array([500.0, 0.0]))
    ax = fig.axes[0]
    (star,) = _lines_with_marker(ax, "*")
    (diamond,) = _lines_with_marker(ax, "D")
    assert (star.get_xdata()[0], star.get_ydata()[0]) == (0.0, 0.0)
    assert (diamond.get_xdata()[0], diamond.get_ydata()[0]) == (500.0, 0.0)
    labels = [text.get_text() for text in fig.legends[0].get_texts()]
    assert "lowest J seen" in labels and "recommended" in labels
    plt.close(fig)
    fig = _surrogate()
    assert not _lines_with_marker(fig.axes[0], "D")
    plt.close(fig)


def test_surrogate_on_the_log_search_space_spreads_small_weights():
    fig = _surrogate(log_axes=True)
    ax = fig.axes[0]
    assert ax.get_xscale() == "function" and ax.get_yscale() == "function"
    # Ticks are weights; w = 10 sits a third of the way up (log10(11) / log10(1001)).
    assert [t.get_text() for t in ax.get_xticklabels()] == ["0", "1", "10", "100", "1000"]
    to_axes = ax.transAxes.inverted().transform
    x10 = to_axes(ax.transData.transform((10.0, 0.0)))[0]
    x0, x1000 = (to_axes(ax.transData.transform((w, 0.0)))[0] for w in (0.0, 1000.0))
    assert (x10 - x0) / (x1000 - x0) == pytest.approx(np.log10(11.0) / np.log10(1001.0), rel=1e-6)
    # The bounds stay inside the frame.
    low, high = ax.get_xlim()
    assert low < 0.0 and high > 1000.0
    (mesh,) = ax.collections[:1]
    assert isinstance(mesh.norm, LogNorm)
    plt.close(fig)


def test_plot_surrogate_writes_png_for_three_weights(tmp_path):
    rng = np.random.default_rng(0)
    points = rng.uniform(0, 1000, size=(6, 3))
    path = plot_surrogate(
        lambda p: 1.0 + np.atleast_2d(p).sum(axis=1), ["alpha", "beta", "gamma"],
        [(0.0, 1000.0)] * 3, points, points.sum(axis=1) + 1.0, points[0],
        tmp_path / "surrogate.png", fell=[False] * 5 + [True],
    )  # fmt: skip
    assert path.stat().st_size > 1000


def test_tuning_figures_example_redraws_a_logged_run(tmp_path):
    """examples/tuning_figures.py redraws a committed run's figures from its logs."""
    import shutil
    import subprocess
    import sys

    root = ROOT
    run = tmp_path / "push"
    shutil.copytree(root / "docs" / "reproduction" / "tuning" / "push", run)
    for name in ("convergence.png", "surrogate.png"):
        (run / name).unlink(missing_ok=True)
    done = subprocess.run(
        [sys.executable, str(root / "examples" / "tuning_figures.py"), str(run)],
        capture_output=True, text=True, timeout=300, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    for name in ("convergence.png", "surrogate.png"):
        assert (run / name).stat().st_size > 1000
