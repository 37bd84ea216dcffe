"""Scenarios: the paper's two experiments, jittered versions of experiment 2 and a seeded random
task for training.

A scenario fixes the episode length, the attitude commands (roll, pitch, yaw in rad), the
buoyancy schedule and the initial condition. All randomness comes from the generator passed in
(the env's ``np_random``): the same reset seed gives the same episode, bit for bit.

| name | duration | commands | buoyancy | initial condition |
|------|----------|----------|----------|-------------------|
| ``paper-exp1`` | 1300 s | pitch +-5 deg alternating every 50 s (+ first), yaw +-10 deg every 75 s (+ first), roll 0 | +1 % | trimmed, heading 0 |
| ``paper-exp2`` | 1300 s | as ``paper-exp1`` | +1 %, -1 % from 650 s | trimmed, heading 0 |
| ``paper-like`` | 1300 s | pitch +-A_theta, A_theta ~ U(3, 7) deg once per episode, alternating, first sign random, each dwell i.i.d. U(40, 60) s; yaw +-A_psi about heading 0, A_psi ~ U(7, 13) deg, alternating, first sign random, each dwell i.i.d. U(60, 90) s; roll 0 | +b0 until t_s, then -b1; b0, b1 ~ U(0.5 %, 1.5 %), t_s ~ U(550, 750) s | trimmed, heading 0 |
| ``paper-like-2pct`` | 1300 s | as ``paper-like`` | as ``paper-like`` with b0, b1 ~ U(1.5 %, 2.5 %) (the out-of-distribution +-2 % change) | trimmed, heading 0 |
| ``random`` | 200 s | pitch ~ U(-20, 20) deg, heading steps ~ U(-60, 60) deg from a heading ~ U(-pi, pi), each dwell U(10, 40) s, roll 0 | U(-1 %, 1 %), then Poisson(1) events at U(20, 180) s, each to a new U(-1 %, 1 %) | trimmed, then roll and pitch offset U(-2, 2) deg, heading as drawn |
| ``random-2pct`` | 200 s | as ``random`` | as ``random`` within +-2 %, Poisson(2) events | as ``random`` |

All distributions are independent. ``paper-like`` and ``paper-like-2pct`` draw in the same
order, so the same seed gives both the same commands and switch time t_s; only the buoyancy
magnitudes differ (the same uniform draws, mapped to the other range).
"""

from __future__ import annotations

import bisect
import math
import numbers
from dataclasses import dataclass

import numpy as np

from auv_env.task.schedules import PiecewiseConstant, wrap_angle

__all__ = ["SCENARIOS", "Scenario", "make_scenario"]

SCENARIOS = ("paper-exp1", "paper-exp2", "random", "random-2pct", "paper-like", "paper-like-2pct")

#: Paper sec IV-C: pitch commands alternate +-5 deg, yaw +-10 deg, 1.5 m/s, buoyancy +1 % -> -1 %
#: at 650 s in experiment 2. The paper does not give the switching times or the total length;
#: its figures span about 1300 s. The half-periods below are this package's choice.
PAPER_DURATION_S = 1300.0
PAPER_PITCH_DEG, PAPER_YAW_DEG = 5.0, 10.0
PAPER_PITCH_HALF_PERIOD_S, PAPER_YAW_HALF_PERIOD_S = 50.0, 75.0
PAPER_BUOYANCY_BEFORE, PAPER_BUOYANCY_AFTER, PAPER_SWITCH_S = 0.01, -0.01, 650.0
#: ``paper-like``: experiment 2 with every constant above jittered, as (low, high) of a uniform
#: distribution around it. The amplitudes are drawn once per episode, every dwell anew; the
#: pitch and yaw commands alternate in sign (first sign random), yaw about the initial heading 0.
PAPER_LIKE_PITCH_DEG = (3.0, 7.0)  # amplitude A_theta, around PAPER_PITCH_DEG
PAPER_LIKE_YAW_DEG = (7.0, 13.0)  # amplitude A_psi, around PAPER_YAW_DEG
PAPER_LIKE_PITCH_DWELL_S = (40.0, 60.0)  # each pitch dwell, around PAPER_PITCH_HALF_PERIOD_S
PAPER_LIKE_YAW_DWELL_S = (60.0, 90.0)  # each yaw dwell, around PAPER_YAW_HALF_PERIOD_S
PAPER_LIKE_SWITCH_S = (550.0, 750.0)  # buoyancy switch time t_s, around PAPER_SWITCH_S
PAPER_LIKE_BUOYANCY = (0.005, 0.015)  # b0 before and b1 after the switch: +b0 -> -b1
#: ``paper-like-2pct``: the same with b0, b1 around 2 %, the out-of-distribution buoyancy change
PAPER_LIKE_2PCT_BUOYANCY = (0.015, 0.025)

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
    """Combine per-axis piecewise-constant signals into one (roll, pitch, yaw) schedule: a
    segment wherever an axis switches, each axis's value the one in force then (its last
    switch at or before the time, with the same 1e-9 s margin as ``PiecewiseConstant.at``).

    Python lists rather than NumPy calls: the signals have a few dozen switches, and a random
    episode's start spent about 30 us here with np.unique and np.searchsorted."""
    axes = [(c[0].tolist(), c[1].tolist()) for c in columns]
    times = sorted({0.0, *(t for t_axis, _ in axes for t in t_axis)})
    times = [t for t in times if t < duration]
    values = np.empty((len(times), len(columns)))
    for k, (t_axis, v_axis) in enumerate(axes):
        values[:, k] = [v_axis[max(bisect.bisect_right(t_axis, t + 1e-9) - 1, 0)] for t in times]
    return PiecewiseConstant._of_valid(np.array(times), values)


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


def _alternating_random(
    rng: np.random.Generator, duration: float, dwell_s: tuple[float, float], amplitude: float
) -> tuple[np.ndarray, np.ndarray]:
    """+-``amplitude`` alternating in sign (first sign random), each value held for a dwell
    i.i.d. U(*dwell_s). Draws a fixed number of dwells (enough to cover ``duration`` at the
    shortest dwell), so that the number of draws does not depend on their values."""
    sign = 1.0 if rng.integers(0, 2) == 1 else -1.0
    n = math.ceil(duration / dwell_s[0]) + 1
    dwells = rng.uniform(dwell_s[0], dwell_s[1], size=n)
    times = np.concatenate([[0.0], np.cumsum(dwells[:-1])])
    keep = times < duration
    signs = np.where(np.arange(n) % 2 == 0, sign, -sign)
    return times[keep], (amplitude * signs)[keep]


def paper_like_scenario(
    rng: np.random.Generator,
    buoyancy_range: tuple[float, float] = PAPER_LIKE_BUOYANCY,
    name: str = "paper-like",
) -> Scenario:
    """Paper experiment 2 with jitter (``paper-like``; ``paper-like-2pct`` with
    ``buoyancy_range=PAPER_LIKE_2PCT_BUOYANCY``): see the module's table.

    Draw order: A_theta, the pitch sign and dwells, A_psi, the yaw sign and dwells, t_s, b0, b1.
    """
    duration = PAPER_DURATION_S
    pitch_amplitude = np.deg2rad(rng.uniform(*PAPER_LIKE_PITCH_DEG))
    pitch = _alternating_random(rng, duration, PAPER_LIKE_PITCH_DWELL_S, pitch_amplitude)
    yaw_amplitude = np.deg2rad(rng.uniform(*PAPER_LIKE_YAW_DEG))
    yaw = _alternating_random(rng, duration, PAPER_LIKE_YAW_DWELL_S, yaw_amplitude)
    roll = (np.array([0.0]), np.array([0.0]))
    commands = _merge_commands(duration, [roll, pitch, yaw])
    switch = rng.uniform(*PAPER_LIKE_SWITCH_S)
    before, after = rng.uniform(buoyancy_range[0], buoyancy_range[1], size=2)
    buoyancy = PiecewiseConstant(np.array([0.0, switch]), np.array([[before], [-after]]))
    return Scenario(name, duration, commands, buoyancy)


def _random_steps(rng: np.random.Generator, duration: float, draw) -> tuple[np.ndarray, np.ndarray]:
    times, values, t, previous = [], [], 0.0, None
    low, high = RANDOM_DWELL_S
    while t < duration:
        value = draw(previous)
        times.append(t)
        values.append(value)
        previous = value
        t += rng.uniform(low, high)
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
        lambda prev: wrap_angle(
            (heading if prev is None else prev) + rng.uniform(-yaw_step, yaw_step)
        ),
    )
    roll = (np.array([0.0]), np.array([0.0]))
    commands = _merge_commands(duration, [roll, pitch, yaw])
    n_events = rng.poisson(event_rate_per_s * duration)
    event_times = np.sort(rng.uniform(0.1 * duration, 0.9 * duration, size=n_events))
    event_times = np.unique(np.round(event_times, 1))
    fractions = rng.uniform(-buoyancy_limit, buoyancy_limit, size=event_times.size + 1)
    buoyancy = PiecewiseConstant._of_valid(
        np.concatenate([[0.0], event_times]), fractions.reshape(-1, 1)
    )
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
    if name in ("paper-exp1", "paper-exp2"):
        base = paper_scenario(name)
    elif name == "paper-like":
        base = paper_like_scenario(rng)
    elif name == "paper-like-2pct":
        base = paper_like_scenario(rng, PAPER_LIKE_2PCT_BUOYANCY, name)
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
