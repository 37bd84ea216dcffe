"""The fin servo rate limit known to the MRAC (``MRACSettings.fin_rate_limit_dps``).

The reference trajectories of ``tests/data/mrac_reference`` were recorded (``record.py`` there)
with the law as it was before the setting existed: with the setting off the law must reproduce
them bit for bit, from the old policy files and from fresh policies.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import auv_env  # noqa: F401
from controllers.mrac import MRACState

REFERENCE = Path(__file__).resolve().parent / "data" / "mrac_reference"
_spec = importlib.util.spec_from_file_location("mrac_reference_record", REFERENCE / "record.py")
_record = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_record)
CONFIGS, SCENARIO, signals_digest = _record.CONFIGS, _record.SCENARIO, _record.signals_digest
policy_class = _record.policy_class


@pytest.fixture(scope="module")
def trajectories():
    with np.load(REFERENCE / "trajectories.npz") as data:
        return {k: data[k] for k in data.files}


def replay(policy, observations):
    """Actions, per-step signals and final state of the policy fed the recorded observations."""
    state, actions, signals = None, [], []
    for obs in observations:
        action, state = policy.predict(obs, state)
        actions.append(action)
        signals.append(state.signals[0])
    return np.array(actions), np.array(signals), state


@pytest.mark.parametrize("name", list(CONFIGS))
def test_reference_trajectory_is_reproduced_bit_for_bit(name, trajectories):
    cls, kwargs = policy_class(name), CONFIGS[name][1]
    loaded = cls.load(REFERENCE / f"{name}.npz")
    fresh = cls.from_env(gym.make("AUVAttitude-v0", scenario=SCENARIO), **kwargs)
    for policy in (loaded, fresh):
        actions, signals, state = replay(policy, trajectories[f"{name}.obs"])
        assert np.array_equal(actions, trajectories[f"{name}.actions"])
        assert signals_digest(signals) == str(trajectories[f"{name}.signals_sha256"])
        for field in MRACState.ARRAY_FIELDS:
            assert np.array_equal(getattr(state, field), getattr(loaded.saved_state, field))
