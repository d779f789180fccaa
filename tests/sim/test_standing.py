"""The standing closed loop under a joint PD, and its offline replay."""

from __future__ import annotations

import re

import pytest

from rwalk_drake.common.errors import ConfigError
from rwalk_drake.sim.standing import StandingConfig, simulate_standing


def test_pd_holds_the_standing_pose_for_two_seconds():
    result = simulate_standing(StandingConfig(duration=2.0))
    assert result.time[-1] == pytest.approx(2.0)
    start = result.pelvis_height[0]
    drift = abs(result.pelvis_height - start).max()
    assert drift < 0.02, f"pelvis moved {drift:.4f} m from {start:.4f} m"


def test_replay_html_holds_the_animation_and_no_external_script(tmp_path):
    path = tmp_path / "replay.html"
    result = simulate_standing(StandingConfig(duration=0.3), html=path)
    assert result.html == path
    html = path.read_text()
    assert "embedded-json" in html  # The scene and its animation, base64-encoded.
    assert len(html) > 100_000
    assert not re.search(r"<script[^>]*src\s*=\s*[\"']?https?://", html)
    assert not re.search(r"<link[^>]*href\s*=\s*[\"']?https?://", html)


def test_bad_standing_config():
    with pytest.raises(ConfigError, match="duration must be a finite number > 0 s"):
        simulate_standing(StandingConfig(duration=0.0))
