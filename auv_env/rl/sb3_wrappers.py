"""stable-baselines3 ``VecEnv`` wrappers of the RL agents' training chain.

:class:`VecIncrementalAction` makes the agent command fin *rates* instead of fin positions:

.. math:: a^{env}_t = \\mathrm{clip}(a^{applied}_{t-1} + \\Delta\\, a^{agent}_t, -1, 1)

with a^applied_{t-1} the previous applied (roll, elevator, rudder) commands, normalised, that
the env reports in observation entries 15-17, and Delta the largest change per control step.
A full agent action moves a fin by Delta * 20 deg per 0.1 s step, so Delta = 0.1 is a
20 deg/s rate limit. The transform is a function of the raw observation alone (no hidden
state), so the shipped policy applies it exactly as training did
(:func:`auv_env.rl.action_transform.incremental_action`). It sits innermost (before ``VecNormalize``), where the
observations are still raw, which is where rl-baselines3-zoo puts a ``vec_env_wrapper``.

This module imports stable-baselines3; ``import auv_env`` never imports it.
"""

from __future__ import annotations

import numpy as np
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper
from stable_baselines3.common.vec_env.base_vec_env import VecEnvStepReturn

from auv_env.rl.action_transform import DEFAULT_MAX_STEP, PREV_ACTION_SLICE, incremental_action

__all__ = ["VecIncrementalAction"]


class VecIncrementalAction(VecEnvWrapper):
    """Agent actions in [-1, 1]^3 are fin-command increments of at most ``max_step`` per step.

    :param venv: a VecEnv of ``AUVAttitude-v0`` (raw observations)
    :param max_step: largest change of a normalised command per control step, in (0, 2]
    """

    def __init__(self, venv: VecEnv, max_step: float = DEFAULT_MAX_STEP) -> None:
        if not (np.isfinite(max_step) and 0.0 < max_step <= 2.0):
            raise ValueError(f"max_step must be a number in (0, 2], got {max_step!r}")
        shape = venv.observation_space.shape
        if shape is None or shape[-1] < PREV_ACTION_SLICE.stop:
            raise ValueError(
                f"venv's observations (shape {shape}) do not hold the previous applied commands "
                f"at {PREV_ACTION_SLICE}; wrap the raw AUVAttitude-v0 env, inside VecNormalize"
            )
        super().__init__(venv)
        self.max_step = float(max_step)
        self._obs: np.ndarray | None = None

    def reset(self) -> np.ndarray:
        self._obs = self.venv.reset()
        return self._obs

    def step_async(self, actions: np.ndarray) -> None:
        if self._obs is None:
            raise RuntimeError("call reset() before step()")
        self.venv.step_async(incremental_action(self._obs, actions, self.max_step))

    def step_wait(self) -> VecEnvStepReturn:
        obs, rewards, dones, infos = self.venv.step_wait()
        self._obs = obs  # after an autoreset: the new episode's first observation
        return obs, rewards, dones, infos
