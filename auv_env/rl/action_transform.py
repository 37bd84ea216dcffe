"""The RL agents' rate-command action transform, shared by training and the shipped policies.

An agent's action in [-1, 1]^3 moves each normalised virtual fin command by at most
``max_step`` per control step, from the previous applied commands that the env reports in
observation entries 15-17:

.. math:: a^{env}_t = \\mathrm{clip}(a^{applied}_{t-1} + \\Delta\\, \\mathrm{clip}(a^{agent}_t, -1, 1), -1, 1)

The training chain applies it with :class:`auv_env.rl.sb3_wrappers.VecIncrementalAction`, a shipped
policy with :func:`incremental_action` (:mod:`auv_env.rl.policy_file`). Plain numpy: this module
imports nothing else of the package, so both sides import it and not each other.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["DEFAULT_MAX_STEP", "PREV_ACTION_SLICE", "incremental_action"]

#: Observation entries 15-17: the previous applied (roll, elevator, rudder), normalised.
PREV_ACTION_SLICE = slice(15, 18)
#: VecIncrementalAction's default largest change of a normalised command per step (20 deg/s).
DEFAULT_MAX_STEP = 0.1


def incremental_action(observation: Any, action: Any, max_step: float) -> np.ndarray:
    """clip(previous applied commands + max_step * clip(action, -1, 1), -1, 1), float32.

    The previous applied commands are the raw observation's entries 15-17
    (:data:`PREV_ACTION_SLICE`); see :mod:`auv_env.rl.sb3_wrappers`.

    :param observation: raw observation(s) (..., 18)
    :param action: agent action(s) (..., 3) in [-1, 1]
    :param max_step: largest change of a normalised command per step
    """
    prev = np.asarray(observation, dtype=np.float64)[..., PREV_ACTION_SLICE]
    step = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
    return np.clip(prev + max_step * step, -1.0, 1.0).astype(np.float32)
