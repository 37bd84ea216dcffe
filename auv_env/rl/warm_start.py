"""Start a PPO model from a shipped policy: the plain agent's actor under a wider observation.

An adaptive agent (50 frames of history, or the true parameters through the gated encoder)
trained from scratch on the randomised distribution must learn the heading axis again, and on
this task it often does not: seeds of the oracle and of the history agent that never turn are
the usual failure. Starting it from a shipped plain-PPO seed's weights (fine-tuning; not
kickstarting, Schmitt et al. 2018, which guides a student by a distillation loss) keeps what
that seed learned and leaves training to add what the wider observation allows.

:func:`warm_start` copies the source's actor (its hidden layers and action layer exactly, its
first layer onto the columns of the entries the source saw) and its observation statistics
into a fresh PPO model, so that the model's deterministic action equals the source's:

- **privileged entries** (:class:`auv_env.rl.encoder.PrivilegedEncoder`): the first layer's
  sensor columns are the source's; the latent columns keep their initialisation, and a gated
  encoder's gate is zero, so they contribute nothing until the gradient opens it. The
  statistics of the privileged entries come from another shipped agent that trained on the same
  distribution (``privileged_stats``): the source never saw those entries;
- **history** (``VecFrameStack``, the newest frame last): the newest frame's columns are the
  source's and the older frames' are zero;
- **history through a gated encoder** (:class:`auv_env.rl.adaptation.HistoryEncoder`, the first
  layer's input [newest frame, g * phi(history)]): the newest frame's columns are the source's,
  the latent's keep their initialisation, and the gate is zero, as for privileged entries.

The critic is new (the safe files hold no critic), so :func:`freeze_actor` trains it alone for
the first ``critic_steps`` env steps: a random critic's advantages would move the copied actor
away from what it learned before the critic knows anything. The copied observation statistics
weigh as ``stats_count`` samples in VecNormalize's running update, which goes on.

This module imports torch and stable-baselines3; ``import auv_env`` never imports it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["WarmStart", "freeze_actor", "parse_warm_start", "source_for_seed", "warm_start"]

#: the keys a zoo entry's ``warm_start`` mapping may hold
_KEYS = ("policy", "critic_steps", "privileged_stats", "stats_count")


@dataclass(frozen=True)
class WarmStart:
    """A zoo entry's ``warm_start``.

    :param policy: a shipped agent folder (``agents/<name>`` is the package's): training seed k
        starts from its ``seeds/seed<k>/`` when it has one, else from the shipped policy
    :param critic_steps: env steps at the start with the actor frozen (the critic learns)
    :param privileged_stats: a shipped agent whose observation statistics give those of the
        entries past the source's (None: the source saw every entry)
    :param stats_count: the sample count the copied statistics weigh as in VecNormalize's
        running update
    """

    policy: str
    critic_steps: int = 200_000
    privileged_stats: str | None = None
    stats_count: float = 1e6


def parse_warm_start(value: Any) -> WarmStart | None:
    """A zoo entry's ``warm_start`` (None or a mapping of :data:`_KEYS`), checked."""
    if value is None:
        return None
    if not isinstance(value, dict) or "policy" not in value:
        raise ValueError(f"warm_start must be a mapping with a 'policy' folder, got {value!r}")
    unknown = sorted(set(value) - set(_KEYS))
    if unknown:
        raise ValueError(f"warm_start keys {unknown} are not known; allowed: {list(_KEYS)}")
    steps = value.get("critic_steps", WarmStart.critic_steps)
    if isinstance(steps, bool) or not isinstance(steps, int) or steps < 0:
        raise ValueError(f"warm_start critic_steps must be an integer >= 0, got {steps!r}")
    count = value.get("stats_count", WarmStart.stats_count)
    if isinstance(count, bool) or not isinstance(count, (int, float)) or not count > 0:
        raise ValueError(f"warm_start stats_count must be a number > 0, got {count!r}")
    stats = value.get("privileged_stats")
    if stats is not None and not isinstance(stats, str):
        raise ValueError(f"warm_start privileged_stats must be a folder name, got {stats!r}")
    if not isinstance(value["policy"], str):
        raise ValueError(f"warm_start policy must be a folder name, got {value['policy']!r}")
    return WarmStart(str(value["policy"]), int(steps), stats, float(count))


def source_for_seed(folder: str | Path, seed: int) -> Path:
    """The policy folder training seed ``seed`` starts from: ``seeds/seed<seed>/`` of a shipped
    agent when there is one, else the agent's shipped policy."""
    from auv_env.rl.paths import resolve_agent_path

    path = resolve_agent_path(folder)
    own = path / "seeds" / f"seed{seed}"
    if (own / "policy.json").is_file():
        return own
    if (path / "policy.json").is_file():
        return path
    raise FileNotFoundError(f"warm_start policy {folder}: no policy.json in {path}")


def warm_start(
    model: Any,
    vec_normalize: Any,
    source: str | Path,
    *,
    privileged_stats: str | Path | None = None,
    stats_count: float = 1e6,
    max_step: float | None = None,
) -> None:
    """Copy the safe policy in ``source`` into ``model``'s actor and ``vec_normalize``'s
    observation statistics (module docstring).

    :param model: a fresh stable-baselines3 PPO with ``MlpPolicy`` (a flatten extractor, the
        :class:`~auv_env.rl.encoder.PrivilegedEncoder` or the
        :class:`~auv_env.rl.adaptation.HistoryEncoder`), the source's hidden widths and
        activations, and its squashing
    :param vec_normalize: the model's VecNormalize (observations normalised, as the source's)
    :param source: a policy folder (``policy.json``/``policy.npz``) of a plain PPO
    :param privileged_stats: a policy folder whose statistics give the entries past the
        source's (needed when the model observes more entries than the source)
    :param stats_count: the count the copied statistics weigh in the running update
    :param max_step: the model's rate-command step (its VecIncrementalAction's; None: none),
        which must be the source's: the observation holds the previous command, and an action
        means a step of that size
    :raises ValueError: the source does not fit the model
    """
    import torch
    from torch import nn

    from auv_env.rl.adaptation import HistoryEncoder
    from auv_env.rl.encoder import PrivilegedEncoder
    from auv_env.rl.policy_file import load_policy_file

    src = load_policy_file(source)
    chain = src.chain
    if src.algo != "ppo" or src.encoder or src.lstm or src.adaptation or chain.frame_stack > 1:
        raise ValueError(
            f"warm_start policy {source} must be a plain PPO actor (no encoder, memory or frame "
            f"stack), got algo={src.algo!r}"
        )
    if chain.obs_mean is None or vec_normalize is None or not vec_normalize.norm_obs:
        raise ValueError("warm_start needs normalised observations in the source and the model")
    if vec_normalize.clip_obs != chain.clip_obs or vec_normalize.epsilon != chain.epsilon:
        raise ValueError(
            f"warm_start: VecNormalize clip_obs/epsilon {vec_normalize.clip_obs}/"
            f"{vec_normalize.epsilon} are not the source's {chain.clip_obs}/{chain.epsilon}"
        )
    if src.max_step != max_step:
        raise ValueError(
            f"warm_start: the model's rate step max_step={max_step!r} is not the source's "
            f"{src.max_step!r}"
        )
    policy = model.policy
    linears = [m for m in policy.mlp_extractor.policy_net if isinstance(m, nn.Linear)]
    linears.append(policy.action_net)
    if len(linears) != len(src.layers):
        raise ValueError(
            f"warm_start policy {source} has {len(src.layers)} layers, the model's actor "
            f"{len(linears)}"
        )
    if bool(policy.squash_output) != bool(src.squash):
        raise ValueError(f"warm_start: squash_output {policy.squash_output} != {src.squash}")
    hidden = [
        type(m).__name__ for m in policy.mlp_extractor.policy_net if not isinstance(m, nn.Linear)
    ]
    want = [layer.activation for layer in src.layers[:-1]]
    if [name.lower() for name in hidden] != want:
        raise ValueError(
            f"warm_start: the model's activations {hidden} are not the source's {want}"
        )
    for k, (linear, layer) in enumerate(zip(linears, src.layers, strict=True)):
        # the first layer's inputs may be wider than the source's (checked below), not its outputs
        compared = 1 if k == 0 else 2
        if tuple(linear.weight.shape)[:compared] != layer.weight.shape[:compared]:
            raise ValueError(
                f"warm_start: layer {k} is {tuple(linear.weight.shape)} in the model and "
                f"{layer.weight.shape} in {source}"
            )
    sensor = src.obs_dim
    rms = vec_normalize.obs_rms
    width = int(rms.mean.shape[0])
    extractor = policy.features_extractor
    first = linears[0].weight
    history_encoder = isinstance(extractor, HistoryEncoder)  # features [newest frame, latent]
    if history_encoder:
        if extractor.obs_dim != sensor:
            raise ValueError(
                f"warm_start: the history encoder's observations have {extractor.obs_dim} "
                f"entries, the source's {sensor}"
            )
        columns = slice(0, sensor)  # [newest frame, latent]: the latent's keep their init
    elif isinstance(extractor, PrivilegedEncoder):
        if extractor.sensor_dim != sensor:
            raise ValueError(
                f"warm_start: the encoder's {extractor.sensor_dim} sensor entries are not the "
                f"source's {sensor}"
            )
        columns = slice(0, sensor)  # the latent's columns keep their initialisation
    elif width == sensor and first.shape[1] % sensor == 0:
        columns = slice(first.shape[1] - sensor, first.shape[1])  # the newest frame, last
    else:
        raise ValueError(
            f"warm_start: the model's observation ({width} entries, first layer "
            f"{first.shape[1]} inputs) does not extend the source's {sensor}"
        )
    mean, var = np.zeros(width), np.ones(width)
    mean[:sensor], var[:sensor] = chain.obs_mean, chain.obs_var
    if width > sensor:
        if privileged_stats is None:
            raise ValueError(
                f"warm_start: the model observes {width} entries and {source} {sensor}: name "
                "privileged_stats, an agent trained on the same distribution with them"
            )
        other = load_policy_file(privileged_stats).chain
        if other.obs_mean is None or other.obs_mean.shape != (width,):
            raise ValueError(
                f"warm_start privileged_stats {privileged_stats}: its statistics have shape "
                f"{None if other.obs_mean is None else other.obs_mean.shape}, not ({width},)"
            )
        mean[sensor:], var[sensor:] = other.obs_mean[sensor:], other.obs_var[sensor:]
    with torch.no_grad():
        for k, (linear, layer) in enumerate(zip(linears, src.layers, strict=True)):
            weight = torch.as_tensor(layer.weight, dtype=linear.weight.dtype)
            if k == 0:
                if not (history_encoder or isinstance(extractor, PrivilegedEncoder)):
                    linear.weight.zero_()  # older frames start unused
                linear.weight[:, columns] = weight
            else:
                linear.weight.copy_(weight)
            linear.bias.copy_(torch.as_tensor(layer.bias, dtype=linear.bias.dtype))
    rms.mean, rms.var, rms.count = mean, var, float(stats_count)


def _actor_parameters(model: Any) -> list[Any]:
    """The parameters the actor's action depends on: the (shared) features extractor, the
    policy MLP, the action layer and the exploration's log std."""
    policy = model.policy
    params = list(policy.features_extractor.parameters())
    params += list(policy.mlp_extractor.policy_net.parameters())
    params += list(policy.action_net.parameters())
    params.append(policy.log_std)
    return params


def freeze_actor(steps: int) -> Any:
    """A stable-baselines3 callback that freezes the actor (:func:`_actor_parameters`) for the
    first ``steps`` env steps, so that PPO's updates train the critic alone, then unfreezes it.
    Frozen parameters get no gradient, and Adam leaves a parameter without one as it is."""
    from stable_baselines3.common.callbacks import BaseCallback

    class _FreezeActor(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.steps, self.frozen = int(steps), False

        def _set(self, trainable: bool) -> None:
            for param in _actor_parameters(self.model):
                param.requires_grad_(trainable)
            self.frozen = not trainable

        def _on_training_start(self) -> None:
            if self.steps > 0:
                self._set(False)

        def _on_step(self) -> bool:
            if self.frozen and self.num_timesteps >= self.steps:
                self._set(True)
            return True

    return _FreezeActor()
