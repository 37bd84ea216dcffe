"""Scenarios: the paper's two experiments and a seeded random task for training.

A scenario fixes the episode length, the attitude commands (roll, pitch, yaw in rad), the
buoyancy schedule and the initial condition. All randomness comes from the generator passed in
(the env's ``np_random``).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np

from auv_env.task.schedules import PiecewiseConstant, wrap_angle

__all__ = ["SCENARIOS", "Scenario", "make_scenario"]

SCENARIOS = ("paper-exp1", "paper-exp2", "random", "random-2pct")

#: Paper sec IV-C: pitch commands alternate +-5 deg, yaw +-10 deg, 1.5 m/s, buoyancy +1 % -> -1 %
#: at 650 s in experiment 2. The paper does not give the switching times or the total length;
#: its figures span about 1300 s. The half-periods below are this package's choice.
PAPER_DURATION_S = 1300.0
PAPER_PITCH_DEG, PAPER_YAW_DEG = 5.0, 10.0
PAPER_PITCH_HALF_PERIOD_S, PAPER_YAW_HALF_PERIOD_S = 50.0, 75.0
PAPER_BUOYANCY_BEFORE, PAPER_BUOYANCY_AFTER, PAPER_SWITCH_S = 0.01, -0.01, 650.0

RANDOM_DURATION_S = 200.0
RANDOM_PITCH_LIMIT_DEG = 20.0  # paper sec IV-B: pitch commands restricted to +-20 deg
RANDOM_YAW_STEP_DEG = 60.0
RANDOM_DWELL_S = (10.0, 40.0)
RANDOM_BUOYANCY_LIMIT = 0.01
RANDOM_EVENT_RATE_PER_S = 1.0 / 200.0
#: ``random-2pct``: the domain-randomised training task of the adaptive RL agent. The same
#: commands as ``random``, buoyancy within +-2 % (the comparison's ``buoyancy-2pct`` range) and
#: twice the event rate, so that most episodes hold at least one mid-episode change.
WIDE_BUOYANCY_LIMIT = 0.02
WIDE_EVENT_RATE_PER_S = 2.0 / 200.0


@dataclass(frozen=True)
class Scenario:
    """One episode's task definition."""

    name: str
    duration_s: float
    commands: PiecewiseConstant  # columns: roll, pitch, yaw (rad)
    buoyancy: PiecewiseConstant  # column: buoyancy fraction
    initial_heading: float = 0.0
    initial_attitude_offset: tuple[float, float] = (0.0, 0.0)  # roll, pitch added to the trim


def _alternating(
    duration: float, half_period: float, amplitude: float
) -> tuple[np.ndarray, np.ndarray]:
    times = np.arange(0.0, duration, half_period)
    signs = np.where(np.arange(times.size) % 2 == 0, 1.0, -1.0)
    return times, amplitude * signs


def _merge_commands(
    duration: float, columns: list[tuple[np.ndarray, np.ndarray]]
) -> PiecewiseConstant:
    """Combine per-axis piecewise-constant signals into one (roll, pitch, yaw) schedule."""
    times = np.unique(np.concatenate([c[0] for c in columns] + [np.array([0.0])]))
    times = times[times < duration]
    values = np.empty((times.size, len(columns)))
    for k, (t_axis, v_axis) in enumerate(columns):
        idx = np.searchsorted(t_axis, times + 1e-9, side="right") - 1
        values[:, k] = v_axis[np.maximum(idx, 0)]
    return PiecewiseConstant(times, values)


def paper_scenario(name: str) -> Scenario:
    """``paper-exp1`` (constant +1 % buoyancy) or ``paper-exp2`` (+1 % -> -1 % at 650 s)."""
    duration = PAPER_DURATION_S
    pitch = _alternating(duration, PAPER_PITCH_HALF_PERIOD_S, np.deg2rad(PAPER_PITCH_DEG))
    yaw = _alternating(duration, PAPER_YAW_HALF_PERIOD_S, np.deg2rad(PAPER_YAW_DEG))
    roll = (np.array([0.0]), np.array([0.0]))
    commands = _merge_commands(duration, [roll, pitch, yaw])
    if name == "paper-exp1":
        buoyancy = PiecewiseConstant(np.array([0.0]), np.array([[PAPER_BUOYANCY_BEFORE]]))
    else:
        buoyancy = PiecewiseConstant(
            np.array([0.0, PAPER_SWITCH_S]),
            np.array([[PAPER_BUOYANCY_BEFORE], [PAPER_BUOYANCY_AFTER]]),
        )
    return Scenario(name, duration, commands, buoyancy)


def _random_steps(rng: np.random.Generator, duration: float, draw) -> tuple[np.ndarray, np.ndarray]:
    times, values, t, previous = [], [], 0.0, None
    while t < duration:
        value = draw(previous)
        times.append(t)
        values.append(value)
        previous = value
        t += rng.uniform(*RANDOM_DWELL_S)
    return np.array(times), np.array(values)


def random_scenario(
    rng: np.random.Generator,
    duration: float = RANDOM_DURATION_S,
    buoyancy_limit: float = RANDOM_BUOYANCY_LIMIT,
    event_rate_per_s: float = RANDOM_EVENT_RATE_PER_S,
    name: str = "random",
) -> Scenario:
    """Seeded random step commands and buoyancy events within the practical envelope.

    :param buoyancy_limit: buoyancy fractions are drawn from U(-limit, limit)
    :param event_rate_per_s: Poisson rate of mid-episode buoyancy changes (1/s)
    """
    heading = float(rng.uniform(-np.pi, np.pi))
    pitch_limit = np.deg2rad(RANDOM_PITCH_LIMIT_DEG)
    yaw_step = np.deg2rad(RANDOM_YAW_STEP_DEG)
    pitch = _random_steps(rng, duration, lambda prev: rng.uniform(-pitch_limit, pitch_limit))
    yaw = _random_steps(
        rng,
        duration,
        lambda prev: float(
            wrap_angle((heading if prev is None else prev) + rng.uniform(-yaw_step, yaw_step))
        ),
    )
    roll = (np.array([0.0]), np.array([0.0]))
    commands = _merge_commands(duration, [roll, pitch, yaw])
    n_events = rng.poisson(event_rate_per_s * duration)
    event_times = np.sort(rng.uniform(0.1 * duration, 0.9 * duration, size=n_events))
    event_times = np.unique(np.round(event_times, 1))
    fractions = rng.uniform(-buoyancy_limit, buoyancy_limit, size=event_times.size + 1)
    buoyancy = PiecewiseConstant(np.concatenate([[0.0], event_times]), fractions.reshape(-1, 1))
    offset = tuple(float(x) for x in rng.uniform(-np.deg2rad(2.0), np.deg2rad(2.0), size=2))
    return Scenario(name, duration, commands, buoyancy, heading, offset)


_OPTION_KEYS = ("scenario", "duration_s", "commands", "buoyancy", "initial_heading")


def make_scenario(name: str, rng: np.random.Generator, options: dict | None = None) -> Scenario:
    """Build the scenario ``name`` and apply ``reset(options=...)`` overrides.

    Options: ``scenario`` (a name of :data:`SCENARIOS`), ``duration_s`` (s, > 0), ``commands``
    (rows ``[t, roll, pitch, yaw]`` in s and rad, first t = 0), ``buoyancy`` (rows
    ``[t, fraction]``), ``initial_heading`` (rad).
    """
    options = dict(options or {})
    unknown = sorted(set(options) - set(_OPTION_KEYS))
    if unknown:
        raise ValueError(f"reset options: unknown key(s) {unknown}; allowed: {list(_OPTION_KEYS)}")
    name = options.get("scenario", name)
    if name not in SCENARIOS:
        raise ValueError(f"scenario={name!r} is not known; valid scenarios: {list(SCENARIOS)}")
    if name.startswith("paper"):
        base = paper_scenario(name)
    elif name == "random-2pct":
        base = random_scenario(
            rng,
            buoyancy_limit=WIDE_BUOYANCY_LIMIT,
            event_rate_per_s=WIDE_EVENT_RATE_PER_S,
            name=name,
        )
    else:
        base = random_scenario(rng)
    duration = _real_option(options, "duration_s", base.duration_s)
    if not duration > 0:
        raise ValueError(
            f"options['duration_s'] must be a positive number of seconds, got {duration!r}"
        )
    commands = base.commands
    if "commands" in options:
        commands = PiecewiseConstant.from_rows(options["commands"], 3, "commands")
        for axis, (column, limit) in enumerate(COMMAND_LIMITS_RAD.items()):
            worst = float(np.max(np.abs(commands.values[:, axis])))
            if worst > limit:
                raise ValueError(
                    f"options['commands'] {column} commands must lie within +-{limit:.6g} rad "
                    f"(the observation bound), got {worst!r}"
                )
    buoyancy = base.buoyancy
    if "buoyancy" in options:
        buoyancy = PiecewiseConstant.from_rows(options["buoyancy"], 1, "buoyancy")
        if np.any(np.abs(buoyancy.values) >= 0.5):
            raise ValueError(
                f"options['buoyancy'] fractions must lie in (-0.5, 0.5), got "
                f"{buoyancy.values[:, 0].tolist()}"
            )
    heading = _real_option(options, "initial_heading", base.initial_heading)
    return Scenario(name, duration, commands, buoyancy, heading, base.initial_attitude_offset)


#: |roll| and |pitch| command limits (the observation bounds of roll_cmd, pitch_cmd); the yaw
#: command may be any finite angle (it is wrapped).
COMMAND_LIMITS_RAD = {"roll": np.pi, "pitch": np.pi / 2}


def _real_option(options: dict, key: str, default: float) -> float:
    """``options[key]`` as a finite float (``default`` if absent); a ValueError naming the key
    otherwise (bool and str are not numbers)."""
    value = options.get(key, default)
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise ValueError(f"options[{key!r}] must be a real number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"options[{key!r}] must be finite, got {value!r}")
    return value
