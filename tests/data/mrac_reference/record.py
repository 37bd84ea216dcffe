"""Record the reference trajectories of tests/test_mrac_rate_limit.py.

Run once with the law as it was before the fin rate limit existed
(``python tests/data/mrac_reference/record.py``): for each controller of :data:`CONFIGS`, a
seeded 20 s AUVAttitude-v0 episode (scenario ``random``, seed 0, which saturates the fins and
moves them by up to 0.78 of the limit per step) is run in closed loop; the policy is saved with
its final state (``<name>.npz``, a policy file without the ``fin_rate_limit_dps`` key) and the
observations, actions and per-step signals go to ``trajectories.npz``. The test replays the
observations through the loaded policy and through a fresh one and compares exactly.
"""

from __future__ import annotations

import hashlib
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
SCENARIO, SEED, DURATION_S = "random", 0, 20.0
#: name -> (policy class name in controllers, from_env keywords)
CONFIGS = {
    "rkhs_hedge": ("RKHSMRAC", {"n_centers": 81}),
    "rkhs_freeze": ("RKHSMRAC", {"n_centers": 81, "saturation": "freeze"}),
    "classic": ("ClassicMRAC", {}),
    "fixed": ("FixedGain", {}),
}


def policy_class(name: str) -> type:
    """The policy class of a :data:`CONFIGS` entry."""
    import controllers

    return getattr(controllers, CONFIGS[name][0])


def signals_digest(signals: np.ndarray) -> str:
    """SHA-256 of the per-step signals (float64, C order)."""
    return hashlib.sha256(np.ascontiguousarray(signals, dtype=np.float64).tobytes()).hexdigest()


def record() -> None:
    import gymnasium as gym

    import auv_env  # noqa: F401

    out = {}
    for name, (_, kwargs) in CONFIGS.items():
        cls = policy_class(name)
        env = gym.make("AUVAttitude-v0", scenario=SCENARIO)
        policy = cls.from_env(env, **kwargs)
        obs, _ = env.reset(seed=SEED, options={"duration_s": DURATION_S})
        state, observations, actions, signals = None, [], [], []
        while True:
            observations.append(obs)
            action, state = policy.predict(obs, state)
            actions.append(action)
            signals.append(state.signals[0])
            obs, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                break
        policy.save(HERE / f"{name}.npz", state)
        out[f"{name}.obs"] = np.array(observations, dtype=np.float32)
        out[f"{name}.actions"] = np.array(actions, dtype=np.float32)
        out[f"{name}.signals_sha256"] = np.array(signals_digest(np.array(signals)))
        print(name, len(actions), "steps")
    np.savez_compressed(HERE / "trajectories.npz", **out)


if __name__ == "__main__":
    sys.path.insert(0, str(HERE.parents[2]))  # this checkout's packages, not an installed copy
    record()
