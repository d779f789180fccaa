"""Fall-rate maps: two panels, the fall rate on 0-1, the mean J on a log range, the tuned point."""

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.colors import LogNorm

from rwalk_drake.plotting.fall_maps import (
    fall_map_figure,
    grid_position,
    plot_fall_map,
    plot_tradeoff,
    tradeoff_figure,
)

GRID = [0.0, 100.0, 1000.0]


def _cells():
    cells = []
    for i, gamma in enumerate(GRID):
        for j, beta in enumerate(GRID):
            falls = 2 * i + j  # 0..6 of 8
            cells.append(
                {"beta": beta, "gamma": gamma, "falls": falls, "draws": 8,
                 "fall_rate": falls / 8, "cost_mean": 5.0 * 10.0 ** (0.5 * (i + j))}
            )  # fmt: skip
    return cells


def _image(ax):
    (image,) = ax.get_images()
    return image


def test_two_panels_fall_rate_on_0_1_and_mean_j_on_a_log_range():
    cells = _cells()
    fig = fall_map_figure(cells, GRID, title="push, strength 1", tuned={"beta": 100, "gamma": 0})
    rate_ax, cost_ax = (ax for ax in fig.axes if ax.get_images())
    rate, cost = _image(rate_ax), _image(cost_ax)
    assert (rate.norm.vmin, rate.norm.vmax) == (0.0, 1.0)
    assert not isinstance(rate.norm, LogNorm)
    assert rate.get_array()[2, 1] == pytest.approx(5 / 8)  # row gamma = 1000, column beta = 100
    assert isinstance(cost.norm, LogNorm)
    assert cost.norm.vmin == pytest.approx(5.0) and cost.norm.vmax == pytest.approx(500.0)
    assert cost.get_array()[1, 2] == pytest.approx(5.0 * 10.0**1.5)
    labels = [t.get_text() for t in rate_ax.texts]
    assert "5/8" in labels and len(labels) == 9
    for ax in (rate_ax, cost_ax):
        (star,) = ax.get_lines()
        assert (star.get_xdata()[0], star.get_ydata()[0]) == (1.0, 0.0)
        assert "tuned (100, 0)" in [t.get_text() for t in ax.get_legend().get_texts()]
    assert fig._suptitle.get_text().startswith("push, strength 1")
    plt.close(fig)


def test_missing_cells_are_masked_and_no_tuned_point_no_mark():
    cells = [c for c in _cells() if not (c["beta"] == 0.0 and c["gamma"] == 0.0)]
    fig = fall_map_figure(cells, GRID)
    rate_ax = next(ax for ax in fig.axes if ax.get_images())
    assert np.ma.count_masked(_image(rate_ax).get_array()) == 1
    assert not rate_ax.get_lines()
    plt.close(fig)


def test_a_tuned_weight_between_grid_weights_sits_between_them_in_log_1_plus_w():
    assert grid_position(100.0, GRID) == 1.0
    assert grid_position(0.0, GRID) == 0.0
    assert grid_position(5000.0, GRID) == 2.0  # clipped to the grid
    position = grid_position(9.0, GRID)  # log10(10) = 1, halfway to log10(101) ~ 2
    assert position == pytest.approx(1.0 / np.log10(101.0))


def test_plot_fall_map_writes_a_png(tmp_path):
    path = plot_fall_map(_cells(), GRID, tmp_path / "fall_map_push_1.png", title="push")
    image = plt.imread(path)
    assert image.shape[1] > image.shape[0] > 300  # two panels side by side


def _point(label, beta, gamma, falls, cost):
    return {"label": label, "beta": beta, "gamma": gamma, "falls": falls, "trials": 20,
            "fall_rate": falls / 20, "fall_rate_ci95": [max(0.0, falls / 20 - 0.1),
            min(1.0, falls / 20 + 0.2)], "cost_mean": cost}  # fmt: skip


def test_the_trade_off_puts_cells_and_validated_points_at_mean_j_and_fall_rate():
    points = [_point("initial", 1000, 1000, 0, 56.0), _point("zero", 0, 0, 6, 150.0),
              _point("tuned", 3.1, 0.4, 1, 9.0)]  # fmt: skip
    cells = _cells()
    for c in cells[1:3]:  # (100, 0) and (1000, 0) walk: not labelled
        c.update(falls=0, fall_rate=0.0)
    panels = [
        {"title": "(b) push", "cells": cells, "map_note": "8 draws each", "points": points},
        {"title": "(c) friction", "cells": [], "map_note": "", "points": points[:1]},
        {"title": "(e) model_error", "cells": None, "points": []},
    ]
    fig = tradeoff_figure(panels)
    push, friction, model_error, spare = fig.axes
    assert push.get_xscale() == "log" and not spare.get_visible()
    grey = [line for line in push.get_lines() if line.get_marker() == "o"]
    assert len([g for g in grey if len(g.get_xdata())]) == 9  # one per cell
    cell = next(g for g in grey if len(g.get_xdata()) and g.get_xdata()[0] == 5.0 * 10.0**1.5)
    assert cell.get_ydata()[0] == pytest.approx(4 / 8)  # gamma 100, beta 1000: 2 * 1 + 2 falls
    labelled = [t.get_text() for t in push.texts]
    assert "1000,100" in labelled and "0,0" in labelled  # a cell that fell, the lowest J
    assert "100,0" not in labelled
    tuned = next(c for c in push.containers if "tuned" in c.get_label())
    line, _, (bars,) = tuned
    assert (line.get_xdata()[0], line.get_ydata()[0]) == (9.0, 0.05)
    (segment,) = bars.get_segments()
    assert segment[:, 1] == pytest.approx([0.0, 0.25])  # the interval as error bars
    labels = [t.get_text() for t in push.get_legend().get_texts()]
    assert "zero (0, 0): 6/20 fell" in labels and "map cells (8 draws each)" in labels
    assert "initial (1000, 1000): 0/20 fell" in labels and "tuned (3.1, 0.4): 1/20 fell" in labels
    assert len(friction.containers) == 1
    assert not [line for line in friction.get_lines() if line.get_color() == "0.6"]  # no cells
    assert any("no fall-rate map of this case yet" in t.get_text() for t in friction.texts)
    assert "not run yet" in [t.get_text() for t in model_error.texts]
    plt.close(fig)


def test_plot_tradeoff_writes_a_png_and_needs_a_panel(tmp_path):
    panel = {"title": "push", "cells": _cells(), "map_note": "8 draws", "points": []}
    path = plot_tradeoff([panel], tmp_path / "sub" / "tradeoff.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(ValueError, match="at least one panel"):
        tradeoff_figure([])
