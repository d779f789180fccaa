"""Plan figures: the support band (hull of both soles in double support), x - v t, titles."""

import matplotlib.pyplot as plt
import numpy as np
import pytest

from rwalk_drake.planning.gait import Footstep, GaitSchedule
from rwalk_drake.plotting.plan import (
    PlanSamples,
    feet_on_ground,
    plan_time_series_figure,
    plan_top_view_figure,
    plot_plan,
    support_band,
)

L, W, M = 0.2, 0.1, 0.01  # Sole length, width and ZMP margin, m.
STEP = 0.25  # Step length, m.


def _samples() -> PlanSamples:
    # Initial double support 0.5 s, then 0.6 s steps whose first 0.1 s is double support.
    gait = GaitSchedule(0.0, 0.5, 0.6, 0.1, "left")
    footsteps = {-1: Footstep(-1, "left", (0.0, 0.1), 0.0, -np.inf, "initial")}
    footsteps[0] = Footstep(0, "right", (0.0, -0.1), 0.0, -np.inf, "initial")
    for k in range(1, 5):
        side = gait.footstep_side(k)
        y = 0.1 if side == "left" else -0.1
        footsteps[k] = Footstep(k, side, (STEP * k, y), 0.0, gait.touchdown_time(k), "fixed")
    t = np.arange(0.0, 2.9, 0.01)
    com = np.column_stack([0.3 * t, 0.02 * np.sin(t)])
    return PlanSamples(
        time=t, com=com, zmp=com.copy(), rcof=np.zeros((t.size, 2)), footsteps=footsteps,
        gait=gait, foot_length=L, foot_width=W, zmp_margin=M, friction=1.0, velocity=0.3,
        beta=230.0, gamma=1.5,
    )  # fmt: skip


def test_support_band_is_the_sole_less_margin_in_single_support():
    samples = _samples()
    t = 0.5 + 0.6 + 0.3  # Mid single support of step 1 (footstep 1).
    assert feet_on_ground(samples.gait, t) == (1,)
    low, high, double = support_band(samples, t)
    assert not double
    np.testing.assert_allclose(high - low, [L - 2 * M, W - 2 * M])
    np.testing.assert_allclose(0.5 * (low + high), samples.footsteps[1].xy)


def test_support_band_is_the_hull_of_both_soles_in_double_support():
    samples = _samples()
    t = 0.5 + 0.6 + 0.05  # Just after footstep 1 touched down.
    assert feet_on_ground(samples.gait, t) == (0, 1)
    low, high, double = support_band(samples, t)
    assert double
    # Along x the hull spans from the back of footstep 0 to the front of footstep 1.
    assert high[0] - low[0] == pytest.approx(STEP + L - 2 * M)
    assert high[1] - low[1] == pytest.approx(0.2 + W - 2 * M)
    # The initial double support: both initial feet.
    low, high, double = support_band(samples, 0.2)
    assert double and high[1] - low[1] == pytest.approx(0.2 + W - 2 * M)


def test_time_series_draws_x_minus_vt_and_names_the_weights():
    samples = _samples()
    fig = plan_time_series_figure(samples)
    ax = fig.axes[0]
    (com,) = [line for line in ax.get_lines() if line.get_label() == "CoM"]
    np.testing.assert_allclose(com.get_ydata(), samples.com[:, 0] - 0.3 * samples.time, atol=1e-12)
    assert "0.3 t" in ax.get_ylabel()
    # The band is one shaded region per row, under the ZMP.
    assert any(c.get_label() == "support region (ZMP bound)" for c in ax.collections)
    title = fig.get_suptitle()
    assert "beta = 230" in title and "gamma = 1.5" in title
    plt.close(fig)


def test_top_view_is_cropped_to_the_feet_and_the_legend_is_off_the_axes():
    samples = _samples()
    fig = plan_top_view_figure(samples)
    ax = fig.axes[0]
    low, high = ax.get_xlim()
    assert -0.1 - 0.1 < low < -0.1 and STEP * 4 + 0.1 < high < STEP * 4 + 0.2
    low, high = ax.get_ylim()
    assert -0.15 - 0.1 < low < -0.15 and 0.15 < high < 0.15 + 0.1
    assert ax.get_legend() is None and len(fig.legends) == 1
    fig.canvas.draw()
    assert not fig.legends[0].get_window_extent().overlaps(ax.get_window_extent())
    assert "beta = 230" in ax.get_title()
    plt.close(fig)


def test_plot_plan_writes_both_pngs(tmp_path):
    paths = plot_plan(_samples(), tmp_path)
    assert [p.name for p in paths] == ["plan_top_view.png", "plan_time_series.png"]
    assert all(p.stat().st_size > 1000 for p in paths)
