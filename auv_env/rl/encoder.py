"""The privileged teacher's feature extractor: an encoder of the environment factors.

An RMA teacher (Kumar et al. 2021, "RMA: Rapid Motor Adaptation for Legged Robots") does not
feed its privileged environment factors e_t to the policy as they are: an encoder MLP
compresses them to a small latent z_t = mu(e_t) (8 entries there), and the base policy sees
the state next to z_t. Here the factors are the 61 trailing entries that ``privileged_obs=True``
appends to the 18 sensor entries (:data:`auv_env.task.observation.PRIVILEGED_NAMES`): fed raw,
they are 61 of 79 network inputs, constant over an episode, and the first layer starts out as
a function mostly of them.

:class:`PrivilegedEncoder` is that split as a stable-baselines3 features extractor::

    features = [o_sensor, mu(o_privileged)]

(``o`` the normalised observation; ``mu`` Linear-activation layers, the last one to
``latent_dim`` values). With ``gated=True`` the latent is scaled entrywise by a learned gate
that starts at zero, ``z = g * mu(o_privileged)`` with ``g = 0`` at initialisation (as ReZero
gates a residual branch: Bachlechner et al. 2021, "ReZero is All You Need"): the untrained
policy is then a function of the sensor entries alone, as a policy without privileged entries
is, and the privileged latent enters only as far as the gradient moves ``g``. The gate is an
``nn.Parameter`` of the extractor, not a Linear layer, so stable-baselines3's orthogonal
initialisation, which resets every Linear, leaves it at zero. On-policy algorithms share the
extractor between actor and critic by default. The safe policy file stores it as the actor's
``encoder`` (:mod:`auv_env.rl.policy_file`), so a shipped teacher runs without torch.

This module imports torch and stable-baselines3; ``import auv_env`` never imports it. A zoo
yml names the class in ``policy_kwargs`` as ``auv_env.rl.PrivilegedEncoder``.
"""

from __future__ import annotations

import gymnasium as gym
import torch
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

__all__ = ["ENCODER_ACTIVATIONS", "PrivilegedEncoder"]

#: activations of the encoder's layers (name -> torch module)
ENCODER_ACTIVATIONS = {"tanh": nn.Tanh, "relu": nn.ReLU, "elu": nn.ELU, "identity": nn.Identity}


def _default_privileged_dim() -> int:
    from auv_env.task.observation import PRIVILEGED_NAMES

    return len(PRIVILEGED_NAMES)


class PrivilegedEncoder(BaseFeaturesExtractor):
    """Sensor entries as they are, the trailing privileged entries through an MLP encoder.

    :param observation_space: a flat Box whose last ``privileged_dim`` entries are privileged
    :param privileged_dim: how many trailing entries the encoder takes (default: all of
        ``PRIVILEGED_NAMES``, what ``privileged_obs=True`` appends)
    :param latent_dim: the encoder's output size (RMA's z has 8)
    :param hidden: the encoder's hidden layer widths
    :param activation: activation after each hidden layer (a key of ENCODER_ACTIVATIONS)
    :param latent_activation: activation of the output (``"tanh"`` bounds z to (-1, 1), so it
        cannot outweigh the sensor entries by its scale)
    :param gated: scale the latent entrywise by a learned gate initialised to zero (``gate``;
        None without it)
    """

    def __init__(
        self,
        observation_space: gym.spaces.Box,
        privileged_dim: int | None = None,
        latent_dim: int = 8,
        hidden: tuple[int, ...] | list[int] = (64,),
        activation: str = "tanh",
        latent_activation: str = "tanh",
        gated: bool = False,
    ) -> None:
        shape = getattr(observation_space, "shape", None)
        if not isinstance(observation_space, gym.spaces.Box) or shape is None or len(shape) != 1:
            raise ValueError(f"observation_space must be a flat Box, got {observation_space!r}")
        obs_dim = int(shape[0])
        privileged_dim = _default_privileged_dim() if privileged_dim is None else privileged_dim
        if not (isinstance(privileged_dim, int) and 0 < privileged_dim < obs_dim):
            raise ValueError(
                f"privileged_dim must be an integer in 1..{obs_dim - 1} (the observation has "
                f"{obs_dim} entries), got {privileged_dim!r}; train with privileged_obs=True"
            )
        if not (isinstance(latent_dim, int) and latent_dim >= 1):
            raise ValueError(f"latent_dim must be an integer >= 1, got {latent_dim!r}")
        widths = list(hidden)
        if not all(isinstance(w, int) and w >= 1 for w in widths):
            raise ValueError(f"hidden must be integer widths >= 1, got {hidden!r}")
        for name, value in (("activation", activation), ("latent_activation", latent_activation)):
            if value not in ENCODER_ACTIVATIONS:
                raise ValueError(
                    f"{name}={value!r} is not known; allowed: {sorted(ENCODER_ACTIVATIONS)}"
                )
        if not isinstance(gated, bool):
            raise ValueError(f"gated must be True or False, got {gated!r}")
        super().__init__(observation_space, features_dim=obs_dim - privileged_dim + latent_dim)
        self.sensor_dim, self.privileged_dim = obs_dim - privileged_dim, privileged_dim
        modules: list[nn.Module] = []
        width = privileged_dim
        for out, act in [(w, activation) for w in widths] + [(latent_dim, latent_activation)]:
            modules.append(nn.Linear(width, out))
            if act != "identity":
                modules.append(ENCODER_ACTIVATIONS[act]())
            width = out
        self.encoder = nn.Sequential(*modules)
        self.gate = nn.Parameter(torch.zeros(latent_dim)) if gated else None

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        sensor = observations[..., : self.sensor_dim]
        latent = self.encoder(observations[..., self.sensor_dim :])
        if self.gate is not None:
            latent = latent * self.gate
        return torch.cat([sensor, latent], dim=-1)
