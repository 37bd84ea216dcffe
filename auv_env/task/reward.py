"""Tracking reward with effort and smoothness terms (documented in the env docstring)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

__all__ = ["RewardWeights", "tracking_reward"]


@dataclass(frozen=True)
class RewardWeights:
    """Weights of r = sum_i w_i exp(-|e_i| / sigma) - effort * mean(a^2) - smoothness * mean(da^2)."""

    roll: float = 0.2
    pitch: float = 0.4
    yaw: float = 0.4
    sigma_rad: float = 0.1
    effort: float = 0.05
    smoothness: float = 0.1

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(
                    f"reward_weights[{f.name!r}] must be a finite number >= 0, got {value!r}"
                )
        if self.sigma_rad <= 0:
            raise ValueError(f"reward_weights['sigma_rad'] must be > 0, got {self.sigma_rad!r}")

    @classmethod
    def from_dict(cls, values: dict[str, float] | None) -> RewardWeights:
        """Defaults overridden by ``values``; unknown keys are an error listing the valid ones."""
        values = dict(values or {})
        valid = [f.name for f in dataclasses.fields(cls)]
        unknown = sorted(set(values) - set(valid))
        if unknown:
            raise ValueError(f"reward_weights: unknown key(s) {unknown}; valid keys: {valid}")
        return cls(**{k: float(v) for k, v in values.items()})


def tracking_reward(
    error: np.ndarray, action: np.ndarray, previous_action: np.ndarray, weights: RewardWeights
) -> tuple[float, float, float]:
    """(tracking, effort, smoothness) terms; the reward is tracking - effort - smoothness.

    :param error: (roll, pitch, yaw) attitude minus command, rad
    :param action: applied normalised fin commands (3,)
    :param previous_action: the previous step's applied normalised commands (3,)
    """
    s = weights.sigma_rad
    tracking = (
        weights.roll * math.exp(-abs(error[0]) / s)
        + weights.pitch * math.exp(-abs(error[1]) / s)
        + weights.yaw * math.exp(-abs(error[2]) / s)
    )
    effort = weights.effort * float(np.mean(np.square(action)))
    smooth = weights.smoothness * float(np.mean(np.square(action - previous_action)))
    return tracking, effort, smooth
