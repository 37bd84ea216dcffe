"""One validated configuration of ``AUVAttitude-v0``, shared by the single and the batched env.

:class:`EnvConfig` holds the keyword arguments of ``gym.make("AUVAttitude-v0", ...)`` (and of
``gym.make_vec``) that describe the task: the vehicle, the scenario, the physics and actuator
settings, the sensor noise and hydrodynamic randomisation, the reward weights and the stressors.
Both :class:`auv_env.env.AUVAttitudeEnv` and :class:`auv_env.vector_env.AUVAttitudeVectorEnv`
build one (or take one as ``config=``), so that every argument is checked in one place and
means the same in both; the env's own keyword arguments keep working as before.

    from auv_env.config import EnvConfig

    config = EnvConfig(scenario="paper-like", fin_rate_limit_dps=40.0)
    env = gym.make("AUVAttitude-v0", config=config)
    vec = gym.make_vec("AUVAttitude-v0", 64, config=config)

Every bad value is a ``ValueError`` that names the argument, the value and what is allowed.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from auv_env.dynamics.analysis import trim
from auv_env.dynamics.params import VEHICLE_PRESETS, VehicleParams, vehicle_params
from auv_env.task.scenarios import SCENARIOS
from auv_env.task.stressors import Stressors

__all__ = ["EnvConfig", "MAX_SPEED", "MAX_SUBSTEPS"]

#: Largest forward speed the env accepts, m/s (the models are fitted at 1-2 m/s).
MAX_SPEED = 10.0
#: Most physics substeps per control step.
MAX_SUBSTEPS = 10_000


@dataclass(frozen=True)
class EnvConfig:
    """The task of ``AUVAttitude-v0``: every keyword argument of the env but ``render_mode``
    (the meaning of each is in the env's docstring, "Arguments"). Values are checked and
    normalised (numbers become floats) when the config is made.

    Derived and also checked: :attr:`params` (the nominal vehicle), :attr:`n_substeps` and
    :attr:`stressors`.
    """

    vehicle: str | VehicleParams = "vt690_rev12"
    scenario: str = "random"
    speed: float = 1.5
    control_dt: float = 0.1
    physics_dt: float = 0.01
    fin_time_constant: float = 0.0
    fin_rate_limit_dps: float | None = None
    sensor_noise: float = 0.0
    hydro_perturbation: float = 0.0
    max_attitude_deg: float = 60.0
    reward_weights: Mapping[str, float] | None = None
    action_delay_steps: int = 0
    fin_effectiveness: float | Sequence[float] = 1.0
    stuck_fin: Mapping[str, Any] | None = None
    current: Mapping[str, Any] | None = None
    privileged_obs: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.vehicle, (str, VehicleParams)):
            raise ValueError(
                f"vehicle must be a preset name {list(VEHICLE_PRESETS)} or a VehicleParams "
                f"(VehicleParams.from_dict builds one from a dict), got {self.vehicle!r}"
            )
        params = vehicle_params(self.vehicle)
        if not isinstance(self.scenario, str) or self.scenario not in SCENARIOS:
            raise ValueError(
                f"scenario={self.scenario!r} is not known; valid scenarios: {list(SCENARIOS)}"
            )
        speed = _check_positive("speed", self.speed)
        if speed > MAX_SPEED:
            raise ValueError(f"speed must be in (0, {MAX_SPEED}] m/s, got {self.speed!r}")
        control_dt = _check_positive("control_dt", self.control_dt)
        physics_dt = _check_positive("physics_dt", self.physics_dt)
        n_sub = control_dt / physics_dt
        if abs(n_sub - round(n_sub)) > 1e-9 or not 1 <= round(n_sub) <= MAX_SUBSTEPS:
            raise ValueError(
                f"physics_dt={self.physics_dt!r} must divide control_dt={self.control_dt!r} into "
                f"a whole number of steps between 1 and {MAX_SUBSTEPS}"
            )
        for name in ("fin_time_constant", "sensor_noise"):
            value = getattr(self, name)
            if not _real(name, value) >= 0:
                raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
        rate = _check_rate_limit(self.fin_rate_limit_dps)
        if not (0.0 <= _real("hydro_perturbation", self.hydro_perturbation) < 1.0):
            raise ValueError(
                f"hydro_perturbation must be in [0, 1), got {self.hydro_perturbation!r}"
            )
        if not (0.0 < _real("max_attitude_deg", self.max_attitude_deg) < 89.0):
            raise ValueError(
                f"max_attitude_deg must be in (0, 89) deg, got {self.max_attitude_deg!r}"
            )
        if self.reward_weights is not None and not isinstance(self.reward_weights, Mapping):
            raise ValueError(
                f"reward_weights must be None or a dict of RewardWeights fields, got "
                f"{self.reward_weights!r}"
            )
        if not isinstance(self.privileged_obs, bool):
            raise ValueError(
                f"privileged_obs must be True or False, got {self.privileged_obs!r} "
                f"({type(self.privileged_obs).__name__})"
            )
        _check_trim_speed(params, speed)
        stressors = Stressors.from_args(
            self.action_delay_steps,
            self.fin_effectiveness,
            self.stuck_fin,
            self.current,
            params.fin_limit_rad,
        )
        normalised = {
            "speed": speed,
            "control_dt": control_dt,
            "physics_dt": physics_dt,
            "fin_time_constant": float(self.fin_time_constant),
            "fin_rate_limit_dps": rate,
            "sensor_noise": float(self.sensor_noise),
            "hydro_perturbation": float(self.hydro_perturbation),
            "max_attitude_deg": float(self.max_attitude_deg),
        }
        for name, value in normalised.items():
            object.__setattr__(self, name, value)
        object.__setattr__(self, "_params", params)
        object.__setattr__(self, "_n_substeps", int(round(n_sub)))
        object.__setattr__(self, "_stressors", stressors)

    @property
    def params(self) -> VehicleParams:
        """The nominal vehicle's parameters."""
        return self._params  # type: ignore[attr-defined]

    @property
    def n_substeps(self) -> int:
        """Physics steps per control step."""
        return self._n_substeps  # type: ignore[attr-defined]

    @property
    def stressors(self) -> Stressors:
        """The validated stressors (:mod:`auv_env.task.stressors`)."""
        return self._stressors  # type: ignore[attr-defined]

    @classmethod
    def from_kwargs(cls, **kwargs: Any) -> EnvConfig:
        """A config from keyword arguments; an unknown one is a ``TypeError`` (as Python's for
        an unexpected keyword argument) that lists the valid names."""
        valid = [f.name for f in dataclasses.fields(cls)]
        unknown = sorted(set(kwargs) - set(valid))
        if unknown:
            raise TypeError(
                f"unknown env argument(s) {unknown}; the env's arguments are {valid} "
                "(and render_mode)"
            )
        return cls(**kwargs)

    def as_kwargs(self) -> dict[str, Any]:
        """The config as keyword arguments of ``gym.make("AUVAttitude-v0", ...)``."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}


def _real(name: str, value: Any) -> float:
    """``value`` as a finite float; anything else (bool, str, NaN, inf) is a ValueError."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a real number, got {value!r} ({type(value).__name__})")
    out = float(value)
    if not math.isfinite(out):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return out


def _check_rate_limit(value: Any) -> float | None:
    """``fin_rate_limit_dps`` as a float (or None: no limit)."""
    if value is None:
        return None
    allowed = "None (no rate limit) or a finite number > 0 (deg/s)"
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(
            f"fin_rate_limit_dps must be {allowed}, got {value!r} ({type(value).__name__})"
        )
    out = float(value)
    if not (math.isfinite(out) and out > 0):
        raise ValueError(f"fin_rate_limit_dps must be {allowed}, got {value!r}")
    return out


def _check_positive(name: str, value: Any) -> float:
    out = _real(name, value)
    if not out > 0:
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    return out


def _check_trim_speed(params: VehicleParams, speed: float) -> None:
    try:
        trim(params, speed, 0.0)
    except RuntimeError:
        raise ValueError(
            f"speed={speed!r} m/s: vehicle {params.name!r} has no level trim at this speed "
            f"(neutral buoyancy); use a speed in (0, {MAX_SPEED}] m/s at which it trims"
        ) from None
