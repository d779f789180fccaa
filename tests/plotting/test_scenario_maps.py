"""Scenario maps: one shared colour range, falls apart, readable labels, words not angles."""

import math

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.colors import LogNorm
from matplotlib.image import AxesImage

from rwalk_drake.plotting.scenario_maps import (
    FALL_HATCH,
    cost_ticks,
    plot_scenario_maps,
    push_direction_words,
    scenario_map_figure,
    scenario_map_figures,
    shared_cost_norm,
    text_colour,
)

GRID = [0.0, 100.0, 1000.0]


def _records():
    rng = np.random.default_rng(1)
    records = []
    for k, scenario in enumerate(("none", "push")):
        for gamma in GRID:
            for beta in GRID:
                fell = scenario == "push" and beta == 1000.0
                cost = 700.0 + beta if fell else 5.0 * (k + 1) + rng.uniform(0, 30)
                records.append(
                    {"scenario": scenario, "beta": beta, "gamma": gamma, "cost": cost, "fell": fell}
                )
    return records


def _image(fig) -> AxesImage:
    (image,) = [im for im in fig.axes[0].get_images()]
    return image


def test_maps_share_one_log_colour_range_over_walking_cells():
    records = _records()
    figures = scenario_map_figures(records, GRID, descriptions={"push": "a push"})
    norms = [_image(fig).norm for fig in figures.values()]
    assert all(isinstance(n, LogNorm) for n in norms)
    walking = [r["cost"] for r in records if not r["fell"]]
    for norm in norms:
        assert (norm.vmin, norm.vmax) == (norms[0].vmin, norms[0].vmax)
        assert norm.vmin == pytest.approx(min(walking))
        assert norm.vmax == pytest.approx(max(walking))  # Falls are not on the scale.
    for fig in figures.values():
        plt.close(fig)


def test_falls_are_hatched_and_colour_ticks_are_in_j():
    records = [r for r in _records() if r["scenario"] == "push"]
    fig = scenario_map_figure(records, "push", GRID, norm=shared_cost_norm(records))
    ax = fig.axes[0]
    hatched = [p for p in ax.patches if p.get_hatch() == FALL_HATCH and p.get_width() > 0]
    assert len(hatched) == 3  # beta = 1000 at every gamma.
    assert np.ma.count_masked(_image(fig).get_array()) == 3
    bar = fig.axes[1]
    fig.canvas.draw()
    labels = [t.get_text() for t in bar.get_yticklabels()]
    assert labels and all(float(label) > 1.0 for label in labels)  # J itself, not log10 J.
    assert "1 rollout per cell (seed 0)" in ax.get_title()
    plt.close(fig)


def test_cell_labels_read_on_dark_and_light_cells():
    assert text_colour((0.27, 0.0, 0.33)) == "white"  # viridis' dark end
    assert text_colour((0.99, 0.91, 0.14)) == "black"  # viridis' light end


def test_push_direction_in_words():
    assert push_direction_words(math.pi / 2) == "lateral (+y)"
    assert push_direction_words(-math.pi / 2) == "lateral (-y)"
    assert push_direction_words(0.0) == "forward (+x)"
    assert push_direction_words(math.radians(30)) == "30 deg from +x"


def test_cost_ticks_span_the_range():
    assert cost_ticks(5.2, 73.0) == [5.2, 10.0, 20.0, 50.0, 73.0]


def test_plot_scenario_maps_writes_one_png_per_scenario(tmp_path):
    paths = plot_scenario_maps(_records(), GRID, tmp_path)
    assert [p.name for p in paths] == ["scenario_map_none.png", "scenario_map_push.png"]
    assert all(p.stat().st_size > 1000 for p in paths)
