"""AUVAttitude-v0: attitude control of the Virginia Tech 690 AUV, as a Gymnasium environment.

``import auv_env`` registers ``AUVAttitude-v0``; ``gym.make("auv_env:AUVAttitude-v0")`` imports
the package for you. Use that form wherever the env is made in a process that may not have
imported ``auv_env`` (SubprocVecEnv and AsyncVectorEnv workers, RLlib env runners): Gymnasium
1.x has no plugin mechanism that would register the plain id in a fresh process.

``import auv_env`` also selects numba's ``"forksafe"`` threading layer (TBB if installed, else
workqueue) unless ``NUMBA_THREADING_LAYER`` or ``numba.config.THREADING_LAYER`` says otherwise
(:mod:`auv_env.vector_env`): with numba's default on Linux, GNU OpenMP, a process that forks
after stepping the batched env gets the child killed at its first batched step.
"""

from gymnasium.envs.registration import register, registry

from auv_env import fins
from auv_env.dynamics import (
    VEHICLE_PRESETS,
    Trim,
    VehicleParams,
    design_model,
    linearize,
    load_vehicle_file,
    trim,
    vehicle_params,
)
from auv_env.env import AUVAttitudeEnv
from auv_env.task.observation import OBS_NAMES
from auv_env.task.scenarios import SCENARIOS
from auv_env.vector_env import AUVAttitudeVectorEnv

__all__ = [
    "AUVAttitudeEnv",
    "AUVAttitudeVectorEnv",
    "OBS_NAMES",
    "SCENARIOS",
    "VEHICLE_PRESETS",
    "Trim",
    "VehicleParams",
    "design_model",
    "fins",
    "linearize",
    "load_vehicle_file",
    "trim",
    "vehicle_params",
]
__version__ = "0.1.0"

ENV_ID = "AUVAttitude-v0"

if ENV_ID not in registry:
    register(
        id=ENV_ID,
        entry_point="auv_env.env:AUVAttitudeEnv",
        vector_entry_point="auv_env.vector_env:AUVAttitudeVectorEnv",
        # episode length is the scenario's (1300 s paper runs, 200 s random); the env truncates
        max_episode_steps=None,
    )
