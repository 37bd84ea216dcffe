"""The adaptation module phi of a history agent, and its features extractor.

phi maps the last H normalised sensor observations (a frame stack, H >= 50: 5 s at the env's
0.1 s step) to a small latent. An RMA student (:mod:`auv_env.rl.rma`; Kumar et al. 2021) regresses
it on a privileged teacher's latent; :class:`HistoryEncoder` instead trains it end to end by the
RL loss, as a stable-baselines3 features extractor of a history agent in the student's layout.
Each sensor observation holds the previously applied fin commands (entries 15-17), so the
history is a state-action history.

This module imports torch and stable-baselines3; ``import auv_env`` and ``import auv_env.rl``
never import it. A zoo yml names the extractor in ``policy_kwargs`` as
``auv_env.rl.HistoryEncoder``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import torch
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

from auv_env.rl.encoder import ENCODER_ACTIVATIONS
from auv_env.rl.policy_file import Adaptation, _layers
from auv_env.task.observation import OBS_DIM

__all__ = ["DEFAULT_HISTORY", "MIN_HISTORY", "AdaptationModule", "HistoryEncoder"]

#: the shortest history the module accepts: 5 s of the env's 0.1 s control steps (RMA's window
#: is 50 steps too)
MIN_HISTORY = 50
DEFAULT_HISTORY = MIN_HISTORY


def _positive_int(name: str, value: Any, minimum: int = 1) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _widths(name: str, value: Any, allow_empty: bool) -> tuple[int, ...]:
    items = tuple(value) if isinstance(value, (list, tuple)) else None
    if (
        items is None
        or (not items and not allow_empty)
        or not all(isinstance(w, int) and not isinstance(w, bool) and w >= 1 for w in items)
    ):
        empty = "a possibly empty" if allow_empty else "a non-empty"
        raise ValueError(f"{name} must be {empty} list of integer widths >= 1, got {value!r}")
    return items


def _activation_name(name: str, value: Any) -> str:
    if not isinstance(value, str) or value not in ENCODER_ACTIVATIONS:
        raise ValueError(f"{name}={value!r} is not known; allowed: {sorted(ENCODER_ACTIVATIONS)}")
    return str(value)


def _mlp(width: int, widths: Sequence[int], activation: str) -> tuple[list[nn.Module], int]:
    """Linear-activation pairs from ``width`` through ``widths``: (modules, output width)."""
    modules: list[nn.Module] = []
    for out in widths:
        modules.append(nn.Linear(width, out))
        if activation != "identity":
            modules.append(ENCODER_ACTIVATIONS[activation]())
        width = out
    return modules, width


# ---------------------------------------------------------------------- the adaptation module
class AdaptationModule(nn.Module):
    """phi: the latent estimate from the last ``history`` normalised sensor observations.

    The input is the history as a frame stack, newest observation last and zeros before the
    episode's first (SB3's ``VecFrameStack``), flat (n, history * obs_dim) or (n, history,
    obs_dim); the output is (n, latent_dim).

    **Architecture: a per-step embedding, then dense layers over the whole window.** Each
    observation of the history passes through the same small MLP (``embed``: RMA's per-step
    embedding of a state-action pair, its weights shared by every step of the window); the H
    embeddings, concatenated oldest first, pass through an MLP (``hidden``) to the latent. RMA
    follows its embedding with three 1-D convolutions over time. Over a fixed window of 50
    steps a dense layer on the concatenated embeddings can form every temporal feature such a
    convolution stack forms (differences of consecutive states, the response to a fin move a
    second ago), at the price of more weights (history * embed * hidden[0]) and without the
    convolution's sharing across shifts; the budget of a distillation run (millions of
    samples) is large against those weights. The choice keeps the safe numpy format to dense
    layers (:class:`auv_env.rl.policy_file.Adaptation`: the per-step layers are dense layers
    applied to each row of the reshaped history), so its forward pass needed no convolution
    arithmetic. ``embed=()`` gives a plain MLP on the flattened history. The defaults (an
    embedding of 16 per step, dense layers of 128 and 64) give the first dense layer 800 inputs,
    near the 900 of ``ppo_history``'s, so a step costs about as much as that agent's.

    :param obs_dim: entries of one sensor observation (18)
    :param latent_dim: the teacher's latent size
    :param history: H, observations in the history, >= :data:`MIN_HISTORY` (5 s)
    :param embed: widths of the per-step embedding's layers (empty: none)
    :param hidden: widths of the hidden layers after the embedding (at least one)
    :param activation: activation after each embedding and hidden layer (a key of
        :data:`auv_env.rl.encoder.ENCODER_ACTIVATIONS`)
    :param latent_activation: activation of the output (``"tanh"``: in (-1, 1), where a tanh
        encoder's latent lies)
    """

    def __init__(
        self,
        obs_dim: int = OBS_DIM,
        latent_dim: int = 8,
        history: int = DEFAULT_HISTORY,
        embed: Sequence[int] = (16,),
        hidden: Sequence[int] = (128, 64),
        activation: str = "tanh",
        latent_activation: str = "tanh",
    ) -> None:
        super().__init__()
        self.obs_dim = _positive_int("obs_dim", obs_dim)
        self.latent_dim = _positive_int("latent_dim", latent_dim)
        if isinstance(history, bool) or not isinstance(history, int) or history < MIN_HISTORY:
            raise ValueError(
                f"history must be an integer >= {MIN_HISTORY} (5 s of the env's 0.1 s steps), "
                f"got {history!r}"
            )
        self.history = int(history)
        self.embed = _widths("embed", embed, allow_empty=True)
        self.hidden = _widths("hidden", hidden, allow_empty=False)
        self.activation = _activation_name("activation", activation)
        self.latent_activation = _activation_name("latent_activation", latent_activation)
        step, per_step = _mlp(self.obs_dim, self.embed, self.activation)
        body, width = _mlp(self.history * per_step, self.hidden, self.activation)
        body.append(nn.Linear(width, self.latent_dim))
        if self.latent_activation != "identity":
            body.append(ENCODER_ACTIVATIONS[self.latent_activation]())
        self.step = nn.Sequential(*step)
        self.body = nn.Sequential(*body)

    @property
    def input_dim(self) -> int:
        """Width of the flat history: history * obs_dim."""
        return self.history * self.obs_dim

    def steps(self, history: torch.Tensor) -> torch.Tensor:
        """The history as (n, history, obs_dim), from either accepted shape.

        :raises ValueError: another shape
        """
        shape = tuple(history.shape)
        if len(shape) == 2 and shape[1] == self.input_dim:
            return history.reshape(shape[0], self.history, self.obs_dim)
        if len(shape) == 3 and shape[1:] == (self.history, self.obs_dim):
            return history
        raise ValueError(
            f"history must have shape (n, {self.input_dim}) or (n, {self.history}, "
            f"{self.obs_dim}) (history={self.history} observations of {self.obs_dim} entries), "
            f"got {shape}"
        )

    def forward(self, history: torch.Tensor) -> torch.Tensor:
        steps = self.steps(history)
        embedded = self.step(steps)  # the same layers on every step of the window
        return self.body(embedded.reshape(steps.shape[0], -1))

    def to_numpy(self) -> Adaptation:
        """The module as the safe format's :class:`~auv_env.rl.policy_file.Adaptation`."""
        return Adaptation(tuple(_layers(list(self.step), nn)), tuple(_layers(list(self.body), nn)))


class HistoryEncoder(BaseFeaturesExtractor):
    """A stable-baselines3 features extractor: the newest observation and a gated latent of the
    history, ``[x_t, g * phi(x_{t-H+1}, ..., x_t)]``, phi an :class:`AdaptationModule`.

    It gives a history agent the layout of an RMA student, [newest observation, latent], with
    the latent learned end to end by the RL loss rather than regressed on a teacher's. With
    ``gated=True`` the latent is scaled entrywise by a learned gate that starts at zero (as
    :class:`auv_env.rl.encoder.PrivilegedEncoder` gates the privileged latent): the untrained
    policy is a function of the newest observation alone, as a memoryless policy is, so a policy
    started from a plain PPO actor (:mod:`auv_env.rl.warm_start`) acts as that actor and the
    history enters only as far as the gradient opens the gate. (A frame stack fed to the first
    layer as it is gives the older frames' columns a gradient at once; started from a PPO seed,
    that agent fell below the seed as soon as its actor trained.)

    The observation is SB3's ``VecFrameStack`` of ``history`` normalised observations, newest
    last, flat. The safe policy file stores phi as the policy's adaptation module and folds the
    gate into the first layer (:func:`auv_env.rl.policy_file.export_sb3`), so the shipped
    policy is the student layout :class:`~auv_env.rl.policy_file.NumpyPolicy` runs without
    torch.

    :param observation_space: a flat Box of ``history * obs_dim`` entries
    :param obs_dim: entries of one observation (18, the sensor observation)
    :param latent_dim, embed, hidden, activation, latent_activation: phi's
        (:class:`AdaptationModule`)
    :param gated: scale the latent by a learned gate initialised to zero (``gate``; None without)
    """

    def __init__(
        self,
        observation_space: Any,
        obs_dim: int = OBS_DIM,
        latent_dim: int = 8,
        embed: Sequence[int] = (16,),
        hidden: Sequence[int] = (128, 64),
        activation: str = "tanh",
        latent_activation: str = "tanh",
        gated: bool = True,
    ) -> None:
        import gymnasium as gym

        shape = getattr(observation_space, "shape", None)
        if not isinstance(observation_space, gym.spaces.Box) or shape is None or len(shape) != 1:
            raise ValueError(f"observation_space must be a flat Box, got {observation_space!r}")
        obs_dim = _positive_int("obs_dim", obs_dim)
        width = int(shape[0])
        if width % obs_dim or width // obs_dim < MIN_HISTORY:
            raise ValueError(
                f"the observation has {width} entries; a history encoder needs a frame stack "
                f"of at least {MIN_HISTORY} observations of obs_dim={obs_dim} (frame_stack: "
                f">= {MIN_HISTORY} in the zoo entry)"
            )
        if not isinstance(gated, bool):
            raise ValueError(f"gated must be True or False, got {gated!r}")
        latent_dim = _positive_int("latent_dim", latent_dim)
        super().__init__(observation_space, features_dim=obs_dim + latent_dim)
        self.obs_dim, self.history = obs_dim, width // obs_dim
        self.adaptation = AdaptationModule(
            obs_dim, latent_dim, self.history, embed, hidden, activation, latent_activation
        )
        self.gate = nn.Parameter(torch.zeros(latent_dim)) if gated else None

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        latent = self.adaptation(observations)
        if self.gate is not None:
            latent = latent * self.gate
        return torch.cat([observations[..., -self.obs_dim :], latent], dim=-1)

    def to_adaptation(self) -> tuple[Adaptation, np.ndarray | None]:
        """phi in the safe format and the gate (float64, None without one): what
        :func:`~auv_env.rl.policy_file.export_sb3` writes (it recognises an extractor by this
        method, so that the policy file need not import this module)."""
        gate = None if self.gate is None else self.gate.detach().cpu().numpy().astype(np.float64)
        return self.adaptation.to_numpy(), gate
