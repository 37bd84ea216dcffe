"""The batched env as a stable-baselines3 ``VecEnv``: n vehicles in one process, no wrappers.

SB3 does not accept Gymnasium vector envs (``gym.make_vec``): its ``VecEnv`` API returns only
the observations from ``reset`` (infos in ``reset_infos``), a 4-tuple from ``step`` with
``dones = terminated | truncated``, a list of per-env info dicts carrying
``"TimeLimit.truncated"`` and, for an env that just ended, ``"terminal_observation"`` (the env
has already been reset: same-step autoreset), and takes seeds and options through ``seed()``
and ``set_options()`` before ``reset()``. :class:`SB3VecEnv` presents an
:class:`~auv_env.vector_env.AUVAttitudeVectorEnv` in ``SAME_STEP`` autoreset mode that way,
returning the same data as SB3's ``DummyVecEnv`` over single envs with the same seeds.

Usage::

    from auv_env.rl.sb3_vec import make_sb3_vec_env
    venv = make_sb3_vec_env(64, seed=0)  # BatchedRewardShaping(VecMonitor(SB3VecEnv)), 64 vehicles
    model = PPO("MlpPolicy", venv, device="cpu").learn(100_000)

Reward-shaping ``gym.Wrapper``s (``make_vec_env``'s ``wrapper_class``) cannot wrap one vehicle
of a batch; :func:`make_sb3_vec_env` accepts them when every layer also provides
``batch_reward(rewards, info) -> rewards``, the same shaping for a batch (rewards (n,) float64,
``info`` the batched step info), and applies it outside the monitor (as ``make_vec_env`` applies
``wrapper_class`` after ``Monitor``), so logged episode returns stay unshaped.

**Wrapper order.** The ``VecMonitor`` is inside the chain, as ``make_vec_env``'s ``Monitor``
is: wrap the result in ``VecNormalize`` and add no ``VecMonitor`` outside it, since
``evaluate_policy`` reports the monitor's episode returns, which a monitor outside
``VecNormalize`` records normalised.

**Worker processes.** Everything here runs in the calling process. Where SB3 makes envs in
worker processes (``make_vec_env(..., vec_env_cls=SubprocVecEnv)``), pass the id as
``"auv_env:AUVAttitude-v0"``: a worker that never imported ``auv_env`` does not know the plain
id, and ``SubprocVecEnv`` then reports only a ``ConnectionResetError``.

This module imports stable-baselines3; ``import auv_env`` never imports it.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper, VecMonitor
from stable_baselines3.common.vec_env.base_vec_env import VecEnvIndices, VecEnvStepReturn

from auv_env.env import AUVAttitudeEnv
from auv_env.vector_env import AUVAttitudeVectorEnv

__all__ = ["BatchedRewardShaping", "SB3VecEnv", "make_sb3_vec_env"]


class SB3VecEnv(VecEnv):
    """stable-baselines3 ``VecEnv`` over one batched :class:`AUVAttitudeVectorEnv`.

    Per-env info dicts hold ``"TimeLimit.truncated"`` (truncated and not terminated, as
    ``DummyVecEnv``), ``"terminal_observation"`` for envs that just ended, and the entries of
    the env info listed in ``info_keys`` (for an env that ended, the values of its last step);
    other info keys are left out, since building them costs per-env Python work every step.
    ``reset_infos[i]`` holds env i's full reset info.

    Attributes (``get_attr``, ``set_attr``, ``env_method``) are those of the batched env and
    hence common to all sub-envs: ``get_attr`` returns the same value for every index, and
    ``set_attr`` only accepts all indices.

    :param venv: the batched env; its ``autoreset_mode`` must be ``SAME_STEP``
    :param info_keys: env info keys to copy into the per-env info dicts (e.g. for
        ``VecMonitor(info_keywords=...)``)
    """

    def __init__(self, venv: AUVAttitudeVectorEnv, info_keys: Sequence[str] = ()) -> None:
        if not isinstance(venv, AUVAttitudeVectorEnv):
            raise ValueError(f"venv must be an AUVAttitudeVectorEnv, got {type(venv).__name__}")
        if venv.autoreset_mode != AutoresetMode.SAME_STEP:
            raise ValueError(
                f"venv.autoreset_mode must be AutoresetMode.SAME_STEP for SB3 (which expects "
                f"same-step autoreset), got {venv.autoreset_mode}"
            )
        self.venv = venv
        self.info_keys = tuple(info_keys)
        self._actions: np.ndarray | None = None
        self._last_rewards = np.zeros(venv.num_envs)
        self._last_info: dict[str, Any] = {}
        self._last_dones = np.zeros(venv.num_envs, dtype=np.bool_)
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)

    # ------------------------------------------------------------------ VecEnv API
    def reset(self) -> np.ndarray:
        """Reset every env with the seeds of ``seed()`` and the options of ``set_options()``."""
        seeds = None if all(s is None for s in self._seeds) else list(self._seeds)
        groups = _group_options(self._options)
        obs = None
        for options, rows in groups:
            if len(groups) > 1:
                mask = np.zeros(self.num_envs, dtype=np.bool_)
                mask[rows] = True
                options = {**options, "reset_mask": mask}
            obs, info = self.venv.reset(seed=seeds, options=options or None)
            for i in rows:
                self.reset_infos[i] = _info_row(info, i)
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self) -> VecEnvStepReturn:
        if self._actions is None:
            raise RuntimeError("step_wait() called without step_async(actions)")
        obs, rewards, terminated, truncated, info = self.venv.step(self._actions)
        self._actions = None
        dones = terminated | truncated
        self._last_rewards, self._last_info, self._last_dones = rewards, info, dones
        time_limit = (truncated & ~terminated).tolist()
        infos: list[dict[str, Any]] = [{"TimeLimit.truncated": t} for t in time_limit]
        ended = np.flatnonzero(dones)
        for key in self.info_keys:
            for i, value in enumerate(_rows(info[key])):
                infos[i][key] = value
            for i in ended:
                infos[i][key] = _python(info["final_info"][key][i])
        for i in ended:
            infos[i]["terminal_observation"] = info["final_obs"][i]
            self.reset_infos[i] = _info_row(info, i)
        return obs, rewards.astype(np.float32), dones, infos

    def step_rewards(self) -> np.ndarray:
        """The float64 rewards of the last step (``step_wait`` returns them as float32)."""
        return self._last_rewards.copy()

    def step_info(self) -> dict[str, np.ndarray]:
        """The batched info of the last step as each env returned it from ``step``: for envs
        that ended, the entries of their final step, not those of the reset that followed."""
        info, done = self._last_info, self._last_dones
        out = {}
        for key, value in info.items():
            if key.startswith("_") or key in ("final_obs", "final_info"):
                continue
            out[key] = value.copy()
            if done.any():
                out[key][done] = info["final_info"][key][done]
        return out

    def close(self) -> None:
        self.venv.close()

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        value = getattr(self.venv, attr_name)
        return [value for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        if sorted(self._get_indices(indices)) != list(range(self.num_envs)):
            raise ValueError(
                f"indices={indices!r}: the batched env shares its attributes across "
                "sub-envs, so set_attr only accepts all of them (indices=None)"
            )
        setattr(self.venv, attr_name, value)

    def env_method(
        self,
        method_name: str,
        *method_args: Any,
        indices: VecEnvIndices = None,
        **method_kwargs: Any,
    ) -> list[Any]:
        result = getattr(self.venv, method_name)(*method_args, **method_kwargs)
        return [result for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class: type, indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        if self.venv.render_mode != "rgb_array":
            return [None for _ in range(self.num_envs)]
        return list(self.venv.render())

    def _get_indices(self, indices: VecEnvIndices) -> Iterable[int]:
        rows = list(super()._get_indices(indices))
        bad = [i for i in rows if not 0 <= int(i) < self.num_envs]
        if bad:
            raise ValueError(f"indices {bad} are out of range for {self.num_envs} envs")
        return rows


class BatchedRewardShaping(VecEnvWrapper):
    """Apply reward-shaping layers to a batch: each layer's ``batch_reward(rewards, info)``.

    :param venv: a VecEnv whose ``unwrapped`` is an :class:`SB3VecEnv`
    :param layers: objects with ``batch_reward(rewards (n,), info) -> rewards (n,)``, applied in
        order (innermost wrapper first); none: the env's own reward is passed through
    """

    def __init__(self, venv: VecEnv, layers: Sequence[Any]) -> None:
        if not isinstance(venv.unwrapped, SB3VecEnv):
            raise ValueError(f"venv must wrap an SB3VecEnv, got {type(venv.unwrapped).__name__}")
        super().__init__(venv)
        self.layers = tuple(layers)

    def reset(self) -> np.ndarray:
        return self.venv.reset()

    def step_wait(self) -> VecEnvStepReturn:
        if not self.layers:  # no shaping: the env's own reward, as the inner env returned it
            return self.venv.step_wait()
        obs, _, dones, infos = self.venv.step_wait()
        inner = self.venv.unwrapped
        rewards, info = inner.step_rewards(), inner.step_info()
        for layer in self.layers:
            rewards = np.asarray(layer.batch_reward(rewards, info), dtype=np.float64)
        return obs, rewards.astype(np.float32), dones, infos


def make_sb3_vec_env(
    n_envs: int,
    seed: int | None = None,
    env_kwargs: dict[str, Any] | None = None,
    wrapper_class: Callable[[gym.Env], gym.Env] | None = None,
    *,
    monitor: bool = True,
    info_keywords: Sequence[str] = (),
) -> VecEnv:
    """A stable-baselines3 VecEnv of ``n_envs`` vehicles batched in one process, in the place of
    ``make_vec_env("AUVAttitude-v0", n_envs, seed, env_kwargs=..., wrapper_class=...)``.

    :param n_envs: number of vehicles
    :param seed: env i is seeded with seed + i at the first ``reset()`` (``None``: random)
    :param env_kwargs: keyword arguments of :class:`AUVAttitudeVectorEnv` (``vehicle``,
        ``scenario``, ``sensor_noise``, ``max_episode_steps``, ...); ``autoreset_mode`` is
        fixed to ``SAME_STEP``
    :param wrapper_class: reward-shaping ``gym.Wrapper`` (chain) whose every layer has
        ``batch_reward(rewards, info)``; applied outside the monitor
    :param monitor: wrap in ``VecMonitor`` (episode returns and lengths for SB3's logger)
    :param info_keywords: info keys that the monitor logs at the end of each episode
    """
    env_kwargs = dict(env_kwargs or {})
    if "autoreset_mode" in env_kwargs:
        raise ValueError("env_kwargs['autoreset_mode']: fixed to SAME_STEP (SB3's semantics)")
    venv = AUVAttitudeVectorEnv(n_envs, autoreset_mode=AutoresetMode.SAME_STEP, **env_kwargs)
    layers = _shaping_layers(wrapper_class, env_kwargs)
    vec_env: VecEnv = SB3VecEnv(venv, info_keys=info_keywords)
    if seed is not None:
        vec_env.seed(seed)
    if monitor:
        vec_env = VecMonitor(vec_env, info_keywords=tuple(info_keywords))
    # the shaping layer is there even without shaping (then it passes the env's reward through),
    # so that the wrapper chain does not depend on wrapper_class: SB3's EvalCallback syncs
    # VecNormalize by walking the training and the evaluation chains in step
    return BatchedRewardShaping(vec_env, layers)


def _shaping_layers(
    wrapper_class: Callable[[gym.Env], gym.Env] | None, env_kwargs: dict[str, Any]
) -> list[Any]:
    """The layers ``wrapper_class`` puts around a single env, innermost first; each must
    have ``batch_reward``."""
    if wrapper_class is None:
        return []
    single_kwargs = {k: v for k, v in env_kwargs.items() if k != "max_episode_steps"}
    env = wrapper_class(AUVAttitudeEnv(**single_kwargs))
    layers = []
    while isinstance(env, gym.Wrapper):
        if not callable(getattr(type(env), "batch_reward", None)):
            raise ValueError(
                f"wrapper_class: {type(env).__name__} has no batch_reward(rewards, info) method; "
                "a batched env can only take reward-shaping wrappers that provide one"
            )
        layers.append(env)
        env = env.env
    return layers[::-1]


def _rows(values: np.ndarray) -> list[Any]:
    """The per-env entries of a batched info array, scalars as Python numbers (as single envs)."""
    return values.tolist() if values.ndim == 1 else list(values)


def _python(value: Any) -> Any:
    return value.item() if isinstance(value, np.generic) else value


def _info_row(info: dict[str, Any], i: int) -> dict[str, Any]:
    """Env i's entries of a batched info dict (keys whose ``_key`` mask is set for i), scalars
    as Python numbers (as a single env returns them)."""
    return {
        key: _python(value[i])
        for key, value in info.items()
        if not key.startswith("_")
        and key not in ("final_obs", "final_info")
        and info.get(f"_{key}", np.ones(i + 1, dtype=np.bool_))[i]
    }


def _group_options(options: list[dict[str, Any]]) -> list[tuple[dict[str, Any], list[int]]]:
    """Envs with equal reset options, grouped: [(options, env indices), ...]."""
    groups: list[tuple[dict[str, Any], list[int]]] = []
    for i, opts in enumerate(options):
        for group_opts, rows in groups:
            if _same_options(group_opts, opts):
                rows.append(i)
                break
        else:
            groups.append((dict(opts), [i]))
    return groups


def _same_options(a: dict[str, Any], b: dict[str, Any]) -> bool:
    if a.keys() != b.keys():
        return False
    return all(
        np.array_equal(np.asarray(a[k], dtype=object), np.asarray(b[k], dtype=object)) for k in a
    )
