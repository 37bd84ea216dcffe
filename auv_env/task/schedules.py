"""Piecewise-constant schedules of attitude commands and buoyancy fractions."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["PiecewiseConstant", "wrap_angle"]


def wrap_angle(angle: np.ndarray | float) -> np.ndarray | float:
    """Wrap to [-pi, pi). A Python float is wrapped in floats, without NumPy's per-call cost
    (the same IEEE operations: NumPy's float remainder and Python's both take fmod and add the
    divisor when the signs differ)."""
    if type(angle) is float:
        return (angle + math.pi) % (2.0 * math.pi) - math.pi
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi


@dataclass(frozen=True)
class PiecewiseConstant:
    """Values that switch at given times: ``values[i]`` holds for ``times[i] <= t < times[i+1]``.

    :param times: strictly increasing switching times in s, the first one 0
    :param values: (len(times), k) values
    """

    times: np.ndarray
    values: np.ndarray

    def __post_init__(self) -> None:
        times = np.asarray(self.times, dtype=float).reshape(-1)
        values = np.asarray(self.values, dtype=float)
        if values.ndim == 1:
            values = values.reshape(-1, 1)
        if times.size == 0 or times[0] != 0.0:
            raise ValueError(f"schedule times must start at 0 s, got {times[:3]!r}")
        if np.any(np.diff(times) <= 0) or not np.all(np.isfinite(times)):
            raise ValueError(
                f"schedule times must be finite and strictly increasing, got {times!r}"
            )
        if values.shape[0] != times.size or not np.all(np.isfinite(values)):
            raise ValueError(
                f"schedule values must be finite with one row per time ({times.size}), "
                f"got shape {values.shape}"
            )
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "values", values)

    @classmethod
    def _of_valid(cls, times: np.ndarray, values: np.ndarray) -> PiecewiseConstant:
        """A schedule of arrays already in the checked form (``times`` float64 (k,), starting
        at 0 and strictly increasing, ``values`` float64 (k, width), all finite), without the
        checks: for the scenario generators, whose schedules are valid by construction (the
        checks cost about 10 us a schedule, and an episode start builds two)."""
        schedule = object.__new__(cls)
        object.__setattr__(schedule, "times", times)
        object.__setattr__(schedule, "values", values)
        return schedule

    def index_at(self, t: float) -> int:
        """Index of the segment active at time ``t``."""
        return int(np.searchsorted(self.times, t + 1e-9, side="right") - 1)

    def at(self, t: float) -> np.ndarray:
        """The value active at time ``t`` (a view; do not modify)."""
        return self.values[self.index_at(t)]

    @classmethod
    def from_rows(cls, rows: np.ndarray | list, width: int, name: str) -> PiecewiseConstant:
        """Build from rows ``[t, v_1, ..., v_width]``, as given in ``reset(options=...)``."""
        try:
            arr = np.asarray(rows, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(
                f"options[{name!r}] must be numeric rows [t, {width} value(s)], got {rows!r}"
            ) from None
        if arr.ndim != 2 or arr.shape[1] != width + 1:
            raise ValueError(
                f"options[{name!r}] must be rows [t, {width} value(s)] (shape (k, {width + 1})), "
                f"got shape {arr.shape}"
            )
        try:
            return cls(arr[:, 0], arr[:, 1:])
        except ValueError as exc:
            raise ValueError(f"options[{name!r}]: {exc}") from None
