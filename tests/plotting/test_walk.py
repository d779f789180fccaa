"""The rollout figure: touch-downs marked, starting feet drawn, legend as plotted, y cropped."""

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import to_rgba

from rwalk_drake.plotting.walk import (
    HIP_ROLL_ACTUATORS,
    SIDE_COLOURS,
    estimate_touchdowns,
    plot_rollout,
    rollout_figure,
    rollout_touchdowns,
)

FEET = ((0.0, 0.09), (0.0, -0.09))
DT = 0.01


def _arrays(duration=2.4):
    """A synthetic walk: the right foot supports first, then left lands at 0.97 s,
    right at 1.6 s, left at 2.2 s (hip roll torques of 35 N m in stance, 1 N m in swing)."""
    t = np.arange(0.0, duration, DT)
    torques = np.zeros((t.size, 21))
    left, right = HIP_ROLL_ACTUATORS
    torques[:, [left, right]] = 1.5  # Both feet down, weight shared: small roll torques.
    stance = [(0.40, 0.97, right), (0.97, 1.60, left), (1.60, 2.20, right), (2.20, 9.0, left)]
    for start, end, joint in stance:
        torques[(t >= start - 1e-9) & (t < end - 1e-9), joint] = -35.0 if joint == right else 35.0
    com = np.column_stack([0.3 * t, 0.03 * np.sin(3 * t), np.full(t.size, 0.8)])
    v = np.column_stack([np.full(t.size, 0.3), 0.09 * np.cos(3 * t), np.zeros(t.size)])
    return {
        "time": t, "com_position": com, "com_velocity": v, "planned_com_velocity": v.copy(),
        "torques": torques, "footstep_index": np.array([1, 2, 3]),
        "footstep_side": np.array([0, 1, 0]), "footstep_time": np.array([0.9, 1.5, 2.1]),
        "planned_footsteps": np.array([[0.25, 0.09], [0.45, -0.09], [0.65, 0.09]]),
        "realised_footsteps": np.array([[0.26, 0.08], [0.47, -0.08], [0.66, 0.08]]),
        "desired_velocity": np.array([0.3, 0.0]),
    }  # fmt: skip


def test_touchdowns_from_hip_torques_skip_the_first_weight_shift():
    times, sides = estimate_touchdowns(_arrays())
    np.testing.assert_allclose(times, [0.97, 1.60, 2.20], atol=DT / 2)
    assert list(sides) == [0, 1, 0]


def test_a_brief_dip_of_the_stance_load_is_not_a_touchdown():
    arrays = _arrays()
    t = arrays["time"]
    dip = (t >= 1.30) & (t < 1.35)  # The left leg in stance, 0.05 s of low load.
    arrays["torques"][dip, HIP_ROLL_ACTUATORS[0]] = 2.0
    times, sides = estimate_touchdowns(arrays)
    np.testing.assert_allclose(times, [0.97, 1.60, 2.20], atol=DT / 2)
    assert list(sides) == [0, 1, 0]


def test_recorded_touchdowns_win_over_the_estimate():
    arrays = _arrays()
    arrays["touchdown_time"] = np.array([1.0, 1.62])
    arrays["touchdown_side"] = np.array([0, 1])
    times, sides, how = rollout_touchdowns(arrays)
    assert list(times) == [1.0, 1.62] and list(sides) == [0, 1] and how == "contact"


def test_figure_marks_touchdowns_and_planned_ones():
    fig = rollout_figure(_arrays(), "none", initial_feet=FEET)
    ax = fig.axes[0]
    verticals = [
        line for line in ax.get_lines()
        if len(line.get_xdata()) == 2 and line.get_xdata()[0] == line.get_xdata()[1]
    ]  # fmt: skip
    assert sorted(round(float(line.get_xdata()[0]), 2) for line in verticals) == [0.97, 1.6, 2.2]
    for line in verticals:
        assert line.get_color() in SIDE_COLOURS
    (planned,) = [line for line in ax.get_lines() if line.get_label() == "planned touch-down"]
    np.testing.assert_allclose(planned.get_xdata(), [0.9, 1.5, 2.1])
    plt.close(fig)


def test_top_view_draws_starting_feet_crops_y_and_legend_matches_markers():
    fig = rollout_figure(_arrays(), "none", initial_feet=FEET)
    ax = fig.axes[1]
    filled = [p for p in ax.patches if p.get_fill() and p.get_width() > 0]
    centres = sorted(
        (p.get_x() + p.get_width() / 2, p.get_y() + p.get_height() / 2) for p in filled
    )
    np.testing.assert_allclose(centres, sorted(FEET), atol=1e-12)
    low, high = ax.get_ylim()
    assert -0.25 < low < -0.14 and 0.14 < high < 0.25  # The walk's width plus a sole.
    handles, labels = ax.get_legend_handles_labels()
    markers = {label: h for h, label in zip(handles, labels, strict=True)}
    for side, colour in zip(("left", "right"), SIDE_COLOURS, strict=True):
        handle = markers[f"realised {side}"]
        assert handle.get_marker() == "x"
        assert to_rgba(handle.get_color()) == to_rgba(colour)
        drawn = [
            line for line in ax.get_lines()
            if line.get_marker() == "x" and len(line.get_xdata()) == 1
            and to_rgba(line.get_color()) == to_rgba(colour)
        ]  # fmt: skip
        assert drawn  # The legend's colour is the one the crosses are drawn in.
    plt.close(fig)


def test_plot_rollout_writes_png(tmp_path):
    path = tmp_path / "rollout.png"
    plot_rollout(_arrays(), path, "none", initial_feet=FEET)
    assert path.stat().st_size > 1000


def test_recorded_touchdown_positions_are_the_realised_footsteps():
    arrays = _arrays()
    arrays["touchdown_time"] = np.array([1.0, 1.62])
    arrays["touchdown_side"] = np.array([0, 1])
    arrays["touchdown_position"] = np.array([[0.3, 0.1], [0.5, -0.1]])
    fig = rollout_figure(arrays, "none", initial_feet=FEET)
    ax = fig.axes[1]
    crosses = [
        (float(line.get_xdata()[0]), float(line.get_ydata()[0]))
        for line in ax.get_lines()
        if line.get_marker() == "x" and len(line.get_xdata()) == 1
    ]
    assert crosses == [(0.3, 0.1), (0.5, -0.1)]
    assert ax.get_title().endswith("at touch-down")
    plt.close(fig)
