"""Rendering: the titles report the angles themselves, and a human window without a display
says so instead of silently doing nothing."""

from __future__ import annotations

import numpy as np
import pytest

from auv_env.render import AttitudeRenderer


def test_titles_report_the_attitude_with_its_own_sign():
    renderer = AttitudeRenderer("rgb_array", 10)
    attitude = np.deg2rad([3.0, -4.0, 25.0])
    frame = renderer.draw(attitude, np.zeros(3), [], np.zeros(4), 1.0)
    titles = [ax.get_title() for ax in renderer.axes[:3]]
    assert titles[0] == "pitch (side): -4.0 deg"
    assert titles[1] == "yaw (top): +25.0 deg"  # drawn mirrored (NED heading), titled as is
    assert titles[2] == "roll (rear): +3.0 deg"
    assert frame.ndim == 3 and frame.shape[2] == 3
    renderer.close()


def test_human_mode_without_a_display_warns(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr("sys.platform", "linux")
    import matplotlib

    monkeypatch.setattr(matplotlib, "use", lambda *a, **k: None)
    with pytest.warns(UserWarning, match="without a display"):
        renderer = AttitudeRenderer("human", 10)
    renderer.close()
