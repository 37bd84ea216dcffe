"""Heading commands of any size: the default RKHS-MRAC on AUVAttitude-v0 turns without
rattling its fins, keeps the command within 180 deg of the vehicle, and runs ordinary episodes
(heading errors below ``heading_bound_deg``) exactly as the law without the bound."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import auv_env  # noqa: F401  (registers AUVAttitude-v0)
from controllers import RKHSMRAC

DEG = math.pi / 180.0


def _run(commands, duration_s, policy=None, seed=0, **settings):
    """(time, fins, saturated, policy states' heading frame, terminated) of a scripted episode."""
    env = gym.make("AUVAttitude-v0", scenario="paper-exp1")
    policy = policy or RKHSMRAC.from_env(env, **settings)
    obs, info = env.reset(
        seed=seed,
        options={
            "commands": commands,
            "buoyancy": [[0.0, 0.01]],
            "duration_s": duration_s,
            "initial_heading": 0.0,
        },
    )
    times, fins, saturated, frame = [0.0], [info["fins_rad"]], [info["saturated"]], []
    state, terminated = None, False
    while True:
        action, state = policy.predict(obs, state)
        frame.append((state.yaw_unwrapped[0], state.yaw_cmd_unwrapped[0]))
        obs, _, terminated, truncated, info = env.step(action)
        times.append(info["time_s"])
        fins.append(info["fins_rad"])
        saturated.append(info["saturated"])
        if terminated or truncated:
            break
    return np.array(times), np.array(fins), np.array(saturated), np.array(frame), terminated


def _mean_fin_rate_dps(times, fins, start, end):
    rate = np.abs(np.diff(fins, axis=0)) / np.diff(times)[:, None] / DEG
    window = (times[1:] > start) & (times[1:] <= end)
    return float(rate[window].mean())


@pytest.mark.parametrize("step_deg", [120.0, 170.0, -170.0])
def test_a_large_heading_step_holds_the_rudder_instead_of_rattling_it(step_deg):
    commands = [[0.0, 0.0, 0.0, 0.0], [20.0, 0.0, 0.0, step_deg * DEG]]
    times, fins, saturated, _, terminated = _run(commands, 80.0)
    assert not terminated
    # the rudder is held at its limit during the turn (saturated), not switched between limits
    assert saturated[(times > 20.0) & (times <= 60.0)].mean() > 0.2
    assert _mean_fin_rate_dps(times, fins, 20.0, 60.0) < 3.0  # 1.4-1.8 deg/s measured


def test_without_the_bound_a_170_deg_step_rattles_the_fins():
    # the problem the bound removes: the gain laws' gradient past its sampled-data limit
    commands = [[0.0, 0.0, 0.0, 0.0], [20.0, 0.0, 0.0, 170.0 * DEG]]
    times, fins, *_ = _run(commands, 60.0, heading_bound_deg=None)
    assert _mean_fin_rate_dps(times, fins, 20.0, 60.0) > 15.0  # 39 deg/s measured


def test_a_long_mission_of_accumulating_turns():
    # eight 170 deg turns one way: the unwrapped heading passes three full turns
    commands = [[0.0, 0.0, 0.0, 0.0]]
    for k in range(8):
        heading = math.remainder((k + 1) * 170.0 * DEG, 2.0 * math.pi)
        commands.append([20.0 + 60.0 * k, 0.0, 0.0, heading])
    times, fins, _, frame, terminated = _run(commands, 20.0 + 60.0 * 8 + 20.0)
    assert not terminated
    assert frame[-1, 0] > 3 * 2 * math.pi  # the vehicle made the turns
    assert _mean_fin_rate_dps(times, fins, 20.0, 20.0 + 60.0 * 8) < 4.0  # 2.3 measured


def test_a_command_that_runs_ahead_stays_within_180_deg_of_the_vehicle():
    # two +150 deg steps 3 s apart: the accumulated command is 300 deg ahead, which is the
    # heading 60 deg behind; the law takes it the short way round
    commands = [[0.0, 0.0, 0.0, 0.0], [5.0, 0.0, 0.0, 150.0 * DEG], [8.0, 0.0, 0.0, -60.0 * DEG]]
    times, fins, _, frame, terminated = _run(commands, 60.0)
    assert not terminated
    gap = frame[:, 0] - frame[:, 1]
    assert np.all(np.abs(gap) <= math.pi)
    assert abs(frame[-1, 0] - frame[-1, 1]) < 2.0 * DEG  # settled on the command
    assert frame[-1, 0] > -2.0 * math.pi and frame[-1, 0] < 2.0 * math.pi


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_ordinary_random_episodes_are_unchanged_bit_for_bit(seed):
    # the random scenario's heading steps are within +-60 deg: no heading error reaches the
    # 90 deg bound, so the law with it gives exactly the actions of the law without it
    env = gym.make("AUVAttitude-v0", scenario="random")
    bounded = RKHSMRAC.from_env(env)
    unbounded = RKHSMRAC.from_env(env, heading_bound_deg=None)
    assert bounded.settings.heading_bound_deg == 90.0
    obs, _ = env.reset(seed=seed)
    state_b = state_u = None
    largest = 0.0
    while True:
        action_b, state_b = bounded.predict(obs, state_b)
        action_u, state_u = unbounded.predict(obs, state_u)
        assert action_b.tobytes() == action_u.tobytes()
        largest = max(largest, abs(state_b.yaw_unwrapped[0] - state_b.yaw_cmd_unwrapped[0]))
        obs, _, terminated, truncated, _ = env.step(action_b)
        if terminated or truncated:
            break
    for name in ("gains", "coefficients_t", "signals", "counters"):
        assert getattr(state_b, name).tobytes() == getattr(state_u, name).tobytes(), name
    assert largest < 75.0 * DEG  # at most 60 deg measured over 40 seeds: a margin to 90


def test_heading_bound_setting_is_checked():
    env = gym.make("AUVAttitude-v0")
    for bad in (0.0, -10.0, 181.0, float("nan")):
        with pytest.raises(ValueError, match="heading_bound_deg"):
            RKHSMRAC.from_env(env, heading_bound_deg=bad)
    assert RKHSMRAC.from_env(env, strict_paper=True).settings.heading_bound_deg is None
