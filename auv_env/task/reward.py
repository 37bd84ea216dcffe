"""Weights of the tracking reward (documented in the env docstring); the reward itself is
computed in the compiled step, :func:`auv_env.physics_step.control_step`."""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Mapping
from dataclasses import dataclass

__all__ = ["RewardWeights"]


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
        if values is not None and not isinstance(values, Mapping):
            raise ValueError(f"reward_weights must be None or a dict, got {values!r}")
        values = dict(values or {})
        valid = [f.name for f in dataclasses.fields(cls)]
        unknown = sorted(set(values) - set(valid))
        if unknown:
            raise ValueError(f"reward_weights: unknown key(s) {unknown}; valid keys: {valid}")
        for key, value in values.items():
            if isinstance(value, bool) or not isinstance(value, numbers.Real):
                raise ValueError(
                    f"reward_weights[{key!r}] must be a real number, got {value!r} "
                    f"({type(value).__name__})"
                )
        return cls(**{k: float(v) for k, v in values.items()})
