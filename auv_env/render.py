"""Rendering: side view (pitch), top view (heading) and rear view (roll) with the commands."""

from __future__ import annotations

import os
import sys
import warnings

import numpy as np

__all__ = ["AttitudeRenderer"]


class AttitudeRenderer:
    """Draws the vehicle attitude against the commands with matplotlib (Agg for rgb_array)."""

    def __init__(self, mode: str, fps: int) -> None:
        import matplotlib

        if mode == "rgb_array":
            matplotlib.use("Agg", force=False)
        elif _no_display():
            warnings.warn(
                "render_mode='human' without a display (DISPLAY and WAYLAND_DISPLAY are unset): "
                "no window will open; use render_mode='rgb_array' to get frames",
                stacklevel=3,
            )
        import matplotlib.pyplot as plt

        self._plt = plt
        self.mode, self.fps = mode, fps
        self.fig, self.axes = plt.subplots(
            1, 4, figsize=(12, 3), dpi=60, gridspec_kw={"width_ratios": [1, 1, 1, 2]}
        )
        if mode == "human":
            plt.ion()

    def draw(self, attitude, command, history, fins, time_s):
        ax_pitch, ax_yaw, ax_roll, ax_hist = self.axes
        for ax in self.axes:
            ax.cla()
        hull = np.array([[-1.0, 1.0], [0.0, 0.0]])
        # (axes, angle shown in the title, drawing rotation, command rotation, title): the top
        # view looks down on a heading measured clockwise (NED), so it draws -yaw, while the
        # title reports the yaw angle itself
        views = (
            (ax_pitch, attitude[1], attitude[1], command[1], "pitch (side)"),
            (ax_yaw, attitude[2], -attitude[2], -command[2], "yaw (top)"),
            (ax_roll, attitude[0], attitude[0], command[0], "roll (rear)"),
        )
        for ax, shown, angle, cmd, title in views:
            rot = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
            pts = rot @ hull
            ax.plot(pts[0], pts[1], lw=6, color="tab:blue", solid_capstyle="round")
            rc = np.array([[np.cos(cmd), -np.sin(cmd)], [np.sin(cmd), np.cos(cmd)]]) @ hull
            ax.plot(rc[0], rc[1], "--", color="tab:red")
            ax.set_xlim(-1.2, 1.2)
            ax.set_ylim(-1.2, 1.2)
            ax.set_aspect("equal")
            ax.set_xticks([])
            ax.set_yticks([])
            ax.set_title(f"{title}: {np.rad2deg(shown):+.1f} deg", fontsize=9)
        if history:
            h = np.asarray(history)
            ax_hist.plot(h[:, 0], np.rad2deg(h[:, 2]), color="tab:blue", label="pitch")
            ax_hist.plot(h[:, 0], np.rad2deg(h[:, 5]), "--", color="tab:blue")
            ax_hist.plot(h[:, 0], np.rad2deg(h[:, 3]), color="tab:green", label="yaw")
            ax_hist.plot(h[:, 0], np.rad2deg(h[:, 6]), "--", color="tab:green")
            ax_hist.legend(loc="upper left", fontsize=7)
        ax_hist.set_title(f"t = {time_s:.1f} s, fins {np.round(fins, 2)}", fontsize=9)
        ax_hist.set_xlabel("time (s)", fontsize=8)
        self.fig.tight_layout()
        self.fig.canvas.draw()
        if self.mode == "human":
            self._plt.pause(1.0 / self.fps)
            return None
        buffer = np.asarray(self.fig.canvas.buffer_rgba())
        return buffer[:, :, :3].copy()

    def close(self) -> None:
        self._plt.close(self.fig)


def _no_display() -> bool:
    """True on Linux without an X or Wayland display (a human window cannot open)."""
    return sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    )
