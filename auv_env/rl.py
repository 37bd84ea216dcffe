"""Reinforcement-learning helpers: zoo-format hyperparameters, shipped agents, raw-obs policies.

Everything that needs stable-baselines3 or torch imports them inside the function, so that
``import auv_env`` (and the ``controllers`` package) never pulls in the optional ``rl`` extra.

* :func:`load_hyperparams` reads one entry of an rl-baselines3-zoo ``hyperparams/<algo>.yml``
  and :func:`zoo_to_sb3` turns it into the constructor arguments of the SB3 algorithm, parsing
  the zoo's string forms (``"dict(net_arch=[64, 64])"``, ``lin_3e-4``) with a restricted
  evaluator (:func:`parse_zoo_expression`) instead of ``eval``.
* :class:`TrackingRewardShaping` is the training-only reward shaping the yml files name in the
  zoo's ``env_wrapper`` (:func:`make_env_wrapper` accepts only this module's wrappers).
* :func:`load_agent` loads ``<directory>/model.zip`` and ``vecnormalize.pkl`` as written by
  ``scripts/train_rl.py``; :class:`RLPolicy` wraps them into an object with the SB3
  ``predict`` interface that takes RAW observations, so a comparison loop feeds RL agents and
  adaptive controllers the same observation.
* :func:`evaluate_tracking` rolls out any such policy on seeded episodes and reports the return
  and the mean absolute pitch and yaw errors.
"""

from __future__ import annotations

import ast
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import gymnasium as gym
import numpy as np

__all__ = [
    "ALGOS",
    "LinearSchedule",
    "RLPolicy",
    "RandomPolicy",
    "TrackingMetrics",
    "TrackingRewardShaping",
    "ZeroPolicy",
    "ZooConfig",
    "evaluate_tracking",
    "load_agent",
    "load_hyperparams",
    "load_metadata",
    "make_env_wrapper",
    "parse_zoo_expression",
    "zoo_to_sb3",
]

ALGOS = ("ppo", "sac")
MODEL_FILE, VECNORMALIZE_FILE, METADATA_FILE = "model.zip", "vecnormalize.pkl", "metadata.json"

#: Keys of a zoo entry that configure the experiment rather than the algorithm's constructor.
_ZOO_EXPERIMENT_KEYS = (
    "n_envs",
    "n_timesteps",
    "policy",
    "normalize",
    "env_wrapper",
    "env_kwargs",
    "monitor_kwargs",
    "callback",
    "frame_stack",
    "vec_env_wrapper",
)
#: Constructor arguments that the zoo may write as a ``lin_<x>`` schedule.
_SCHEDULE_KEYS = ("learning_rate", "clip_range")
#: Names the restricted evaluator resolves (torch activations, by their usual zoo spellings).
_ACTIVATIONS = ("ReLU", "Tanh", "ELU", "LeakyReLU", "SiLU", "GELU")


# ---------------------------------------------------------------------- zoo hyperparameters
@dataclass(frozen=True)
class LinearSchedule:
    """The zoo's ``lin_<x>``: value = progress_remaining * initial (1 at the start, 0 at the end).

    A dataclass rather than a closure so that saved models pickle it by name.
    """

    initial: float

    def __call__(self, progress_remaining: float) -> float:
        return progress_remaining * self.initial


@dataclass(frozen=True)
class ZooConfig:
    """One zoo entry split into experiment settings and algorithm constructor arguments."""

    n_envs: int
    n_timesteps: int
    policy: str
    normalize: dict[str, Any]  # VecNormalize kwargs; empty = no normalisation
    algo_kwargs: dict[str, Any] = field(default_factory=dict)
    env_wrapper: Any = None  # the zoo's env_wrapper spec (see make_env_wrapper)
    env_kwargs: dict[str, Any] = field(default_factory=dict)


def parse_zoo_expression(text: str) -> Any:
    """Evaluate a zoo hyperparameter string with a whitelist instead of ``eval``.

    Accepted: literals (numbers, strings, True/False/None), lists, tuples, dict displays,
    ``dict(key=value, ...)``, unary minus, and the activation classes ``nn.ReLU`` /
    ``th.nn.Tanh`` / ... (resolved to ``torch.nn`` classes). Anything else raises ValueError.

    :param text: e.g. ``"dict(net_arch=[64, 64], activation_fn=nn.Tanh)"``
    """
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as err:
        raise ValueError(
            f"hyperparameter string {text!r} is not a Python expression: {err}"
        ) from err
    return _eval_node(tree.body, text)


def _eval_node(node: ast.AST, text: str) -> Any:
    if isinstance(node, ast.Constant):
        return node.value
    if isinstance(node, (ast.List, ast.Tuple)):
        items = [_eval_node(e, text) for e in node.elts]
        return items if isinstance(node, ast.List) else tuple(items)
    if isinstance(node, ast.Dict) and all(k is not None for k in node.keys):
        pairs = zip(node.keys, node.values, strict=True)
        return {_eval_node(k, text): _eval_node(v, text) for k, v in pairs}
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        value = _eval_node(node.operand, text)
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return -value if isinstance(node.op, ast.USub) else value
    if (
        isinstance(node, ast.Call)
        and isinstance(node.func, ast.Name)
        and node.func.id == "dict"
        and not node.args
        and all(k.arg is not None for k in node.keywords)
    ):
        return {k.arg: _eval_node(k.value, text) for k in node.keywords}
    if isinstance(node, ast.Attribute) and _dotted_name(node) is not None:
        return _activation(_dotted_name(node), text)
    raise ValueError(
        f"hyperparameter string {text!r}: {ast.unparse(node)!r} is not allowed; use literals, "
        f"lists, dict(...) and nn.<{'|'.join(_ACTIVATIONS)}>"
    )


def _dotted_name(node: ast.AST) -> str | None:
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        base = _dotted_name(node.value)
        return None if base is None else f"{base}.{node.attr}"
    return None


def _activation(name: str, text: str) -> type:
    prefix, _, cls = name.rpartition(".")
    if prefix not in ("nn", "th.nn", "torch.nn") or cls not in _ACTIVATIONS:
        raise ValueError(
            f"hyperparameter string {text!r}: {name!r} is not an allowed activation; "
            f"allowed: nn.{{{', '.join(_ACTIVATIONS)}}}"
        )
    import torch.nn

    return getattr(torch.nn, cls)


def load_hyperparams(path: str | Path, env_id: str = "AUVAttitude-v0") -> dict[str, Any]:
    """The entry ``env_id`` of a zoo-format yml file, as written (strings not yet parsed).

    :param path: ``hyperparams/ppo.yml`` or ``hyperparams/sac.yml``
    :param env_id: the top-level key
    """
    import yaml

    with open(path, encoding="utf-8") as stream:
        content = yaml.safe_load(stream)
    if not isinstance(content, dict) or env_id not in content:
        keys = list(content) if isinstance(content, dict) else []
        raise ValueError(f"{Path(path).name} has no entry env_id={env_id!r}; entries: {keys}")
    return dict(content[env_id])


def zoo_to_sb3(entry: dict[str, Any]) -> ZooConfig:
    """Split a zoo entry into experiment settings and parsed SB3 constructor arguments.

    ``normalize`` may be a bool or a dict string (the zoo's two forms); VecNormalize's gamma
    follows the algorithm's gamma, as in the zoo. Unsupported experiment keys are errors.

    :param entry: as returned by :func:`load_hyperparams`
    """
    entry = dict(entry)
    for key in ("n_envs", "n_timesteps", "policy"):
        if key not in entry:
            raise ValueError(f"zoo entry is missing {key!r}; it has {sorted(entry)}")
    unsupported = sorted(
        k for k in ("callback", "frame_stack", "vec_env_wrapper", "monitor_kwargs") if entry.get(k)
    )
    if unsupported:
        raise ValueError(f"zoo keys {unsupported} are not supported by this package's trainer")
    normalize = _normalize_kwargs(entry.get("normalize", False), entry.get("gamma"))
    algo_kwargs = {k: _parse_value(k, v) for k, v in entry.items() if k not in _ZOO_EXPERIMENT_KEYS}
    n_envs, n_timesteps = int(entry["n_envs"]), int(float(entry["n_timesteps"]))
    if n_envs < 1 or n_timesteps < 1:
        raise ValueError(f"n_envs={n_envs!r} and n_timesteps={n_timesteps!r} must be >= 1")
    make_env_wrapper(entry.get("env_wrapper"))  # validate early
    return ZooConfig(
        n_envs,
        n_timesteps,
        str(entry["policy"]),
        normalize,
        algo_kwargs,
        entry.get("env_wrapper"),
        dict(entry.get("env_kwargs") or {}),
    )


def _normalize_kwargs(value: Any, gamma: Any) -> dict[str, Any]:
    if isinstance(value, str):
        value = parse_zoo_expression(value)
    if value is False or value is None:
        return {}
    kwargs = {"norm_obs": True, "norm_reward": True} if value is True else dict(value)
    if not isinstance(kwargs, dict):
        raise ValueError(f"normalize must be a bool or a dict string, got {value!r}")
    if gamma is not None:
        kwargs.setdefault("gamma", float(gamma))
    return kwargs


def _parse_value(key: str, value: Any) -> Any:
    if key in _SCHEDULE_KEYS and isinstance(value, str) and value.startswith("lin_"):
        return LinearSchedule(float(value[len("lin_") :]))
    if key == "policy_kwargs" and isinstance(value, str):
        return parse_zoo_expression(value)
    if key == "train_freq" and isinstance(value, list):
        return tuple(value)  # SB3 wants (frequency, "step" | "episode")
    return value


# ---------------------------------------------------------------------- training-reward shaping
class TrackingRewardShaping(gym.Wrapper):
    r"""Training-only reward shaping: a wide tracking kernel and heavier fin penalties.

    .. math:: r' = r + c \sum_i w_i e^{-|e_i| / \sigma_c} - k_s r_{smooth} - k_e r_{effort}

    with the env's own axis weights w = (roll, pitch, yaw) of ``RewardWeights``, e =
    ``info["tracking_error"]``, r_smooth = ``info["reward_smoothness"]`` (the env's
    c_s * mean((a - a_prev)^2) term, so the total smoothness weight becomes (1 + k_s) c_s) and
    r_effort = ``info["reward_effort"]`` (c_a * mean(a^2); total weight (1 + k_e) c_a).
    The env's kernel (sigma = 0.1 rad) is flat beyond about 30 deg, so a 60 deg heading step
    gives almost no gradient; the wide kernel (sigma_c = 0.5 rad) does, while the env's narrow
    kernel still sets the precision; k_s, k_e > 0 discourage bang-bang fin chatter.

    Applied after ``Monitor`` (by ``make_vec_env``'s ``wrapper_class`` and by the zoo's
    ``env_wrapper``) or, for the batched env, through :meth:`batch_reward` outside its monitor;
    logged episode returns and every evaluation therefore use the unshaped env reward.

    :param env: an ``AUVAttitude-v0`` env
    :param coarse_weight: c, >= 0
    :param coarse_sigma_rad: sigma_c, rad, > 0
    :param extra_smoothness: k_s, >= 0
    :param extra_effort: k_e, >= 0
    """

    def __init__(
        self,
        env: gym.Env,
        coarse_weight: float = 1.0,
        coarse_sigma_rad: float = 0.5,
        extra_smoothness: float = 0.0,
        extra_effort: float = 0.0,
    ) -> None:
        super().__init__(env)
        for name, value in (
            ("coarse_weight", coarse_weight),
            ("extra_smoothness", extra_smoothness),
            ("extra_effort", extra_effort),
        ):
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
        if not (np.isfinite(coarse_sigma_rad) and coarse_sigma_rad > 0):
            raise ValueError(
                f"coarse_sigma_rad must be a finite number > 0, got {coarse_sigma_rad!r}"
            )
        weights = env.unwrapped.reward_weights
        self.axis_weights = np.array([weights.roll, weights.pitch, weights.yaw])
        self.coarse_weight, self.coarse_sigma_rad = float(coarse_weight), float(coarse_sigma_rad)
        self.extra_smoothness, self.extra_effort = float(extra_smoothness), float(extra_effort)

    def shaping(
        self, tracking_error: np.ndarray, reward_smoothness: np.ndarray, reward_effort: np.ndarray
    ) -> np.ndarray:
        """r' - r for errors (..., 3) in rad and the env's smoothness and effort terms (...)."""
        error = np.abs(np.asarray(tracking_error, dtype=np.float64))
        bonus = np.exp(-error / self.coarse_sigma_rad) @ self.axis_weights
        return (
            self.coarse_weight * bonus
            - self.extra_smoothness * np.asarray(reward_smoothness)
            - self.extra_effort * np.asarray(reward_effort)
        )

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        extra = float(
            self.shaping(info["tracking_error"], info["reward_smoothness"], info["reward_effort"])
        )
        return obs, float(reward) + extra, terminated, truncated, info

    def batch_reward(self, rewards: np.ndarray, info: dict[str, np.ndarray]) -> np.ndarray:
        """The same shaping for a batch (``auv_env.sb3_vec``): rewards (n,), batched info."""
        return np.asarray(rewards, dtype=np.float64) + self.shaping(
            info["tracking_error"], info["reward_smoothness"], info["reward_effort"]
        )


#: Wrappers a zoo entry may name in ``env_wrapper`` (the zoo's own format), by import path.
_ALLOWED_WRAPPERS = {"auv_env.rl.TrackingRewardShaping": TrackingRewardShaping}


def make_env_wrapper(spec: Any):
    """The zoo's ``env_wrapper`` (a name, a ``{name: kwargs}`` dict or a list of them) as one
    callable ``env -> wrapped env`` for ``make_vec_env(wrapper_class=...)``; None if empty.

    Only the wrappers of this module are accepted (no arbitrary imports).
    """
    if not spec:
        return None
    items = spec if isinstance(spec, list) else [spec]
    chain = [_wrapper_item(item) for item in items]

    def wrap(env: gym.Env) -> gym.Env:
        for cls, kwargs in chain:
            env = cls(env, **kwargs)
        return env

    return wrap


def _wrapper_item(item: Any) -> tuple[type, dict[str, Any]]:
    name, kwargs = (item, {}) if isinstance(item, str) else _single_pair(item)
    if name not in _ALLOWED_WRAPPERS:
        raise ValueError(
            f"env_wrapper {name!r} is not allowed; allowed: {sorted(_ALLOWED_WRAPPERS)}"
        )
    return _ALLOWED_WRAPPERS[name], dict(kwargs or {})


def _single_pair(item: Any) -> tuple[str, dict[str, Any]]:
    if not (isinstance(item, dict) and len(item) == 1):
        raise ValueError(f"env_wrapper entries must be a name or a one-key dict, got {item!r}")
    return next(iter(item.items()))


# ---------------------------------------------------------------------- shipped agents
class Predictor(Protocol):
    """The SB3 ``PolicyPredictor`` protocol (``evaluate_policy`` accepts any such object)."""

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, Any]: ...


def _algo_class(algo: str):
    if algo not in ALGOS:
        raise ValueError(f"algo={algo!r} is not supported; valid: {list(ALGOS)}")
    import stable_baselines3

    return getattr(stable_baselines3, algo.upper())


def load_agent(algo: str, directory: str | Path, env_id: str = "AUVAttitude-v0"):
    """Load a shipped agent: ``(model, vec_normalize)`` on the CPU.

    ``vec_normalize`` wraps a one-env DummyVecEnv of ``env_id`` and is switched to evaluation
    (``training=False``, ``norm_reward=False``); it is None when the directory has no
    ``vecnormalize.pkl``.

    :param algo: "ppo" or "sac"
    :param directory: e.g. ``agents/ppo``
    """
    directory = Path(directory)
    model_path = directory / MODEL_FILE
    if not model_path.is_file():
        raise FileNotFoundError(
            f"no {MODEL_FILE} in {directory}; train with scripts/train_rl.py --train"
        )
    model = _algo_class(algo).load(model_path, device="cpu")
    stats_path = directory / VECNORMALIZE_FILE
    if not stats_path.is_file():
        return model, None
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    import auv_env  # noqa: F401  (registers env_id)

    vec_normalize = VecNormalize.load(str(stats_path), DummyVecEnv([lambda: gym.make(env_id)]))
    vec_normalize.training, vec_normalize.norm_reward = False, False
    return model, vec_normalize


def load_metadata(directory: str | Path) -> dict[str, Any]:
    """The ``metadata.json`` written next to a shipped model (algo, seed, budget, metrics...)."""
    with open(Path(directory) / METADATA_FILE, encoding="utf-8") as stream:
        return json.load(stream)


class RLPolicy:
    """An SB3 model plus frozen VecNormalize observation statistics, fed RAW observations.

    ``predict`` normalises as VecNormalize does, clip((obs - mean) / sqrt(var + eps), +-clip),
    then calls the model's ``predict``. The statistics are copied at construction and never
    updated, so the policy is a pure function of the observation (``state`` passes through).

    :param model: a stable-baselines3 algorithm (PPO, SAC, ...)
    :param vec_normalize: the VecNormalize the model was trained with, or None (no normalisation)
    """

    def __init__(self, model: Any, vec_normalize: Any | None = None) -> None:
        self.model = model
        self.observation_space = model.observation_space
        self.action_space = model.action_space
        self.normalize_obs = vec_normalize is not None and bool(vec_normalize.norm_obs)
        if self.normalize_obs:
            self.obs_mean = np.array(vec_normalize.obs_rms.mean, dtype=np.float64)
            self.obs_std = np.sqrt(
                np.array(vec_normalize.obs_rms.var, dtype=np.float64) + vec_normalize.epsilon
            )
            self.clip_obs = float(vec_normalize.clip_obs)

    @classmethod
    def load(cls, algo: str, directory: str | Path) -> RLPolicy:
        """:func:`load_agent` then wrap; e.g. ``RLPolicy.load("ppo", "agents/ppo")``."""
        return cls(*load_agent(algo, directory))

    def normalize(self, observation: np.ndarray) -> np.ndarray:
        """Raw observation(s) (..., 18) to what the network was trained on."""
        obs = np.asarray(observation, dtype=np.float64)
        if obs.shape[-1:] != self.observation_space.shape:
            raise ValueError(
                "observation must have last dimension "
                f"{self.observation_space.shape}, got shape {obs.shape}"
            )
        if not self.normalize_obs:
            return obs.astype(np.float32)
        scaled = np.clip((obs - self.obs_mean) / self.obs_std, -self.clip_obs, self.clip_obs)
        return scaled.astype(np.float32)

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """Actions in [-1, 1]^3 for one (18,) or a batch (n, 18) of raw observations."""
        return self.model.predict(
            self.normalize(observation),
            state=state,
            episode_start=episode_start,
            deterministic=deterministic,
        )


# ---------------------------------------------------------------------- evaluation
@dataclass(frozen=True)
class TrackingMetrics:
    """Per-episode returns and mean absolute tracking errors (deg) of one policy."""

    returns: tuple[float, ...]
    pitch_error_deg: tuple[float, ...]
    yaw_error_deg: tuple[float, ...]
    terminated: tuple[bool, ...]

    def summary(self) -> dict[str, float]:
        """Means over episodes (and the return's standard deviation), JSON-ready."""
        return {
            "mean_reward": float(np.mean(self.returns)),
            "std_reward": float(np.std(self.returns)),
            "mean_abs_pitch_error_deg": float(np.mean(self.pitch_error_deg)),
            "mean_abs_yaw_error_deg": float(np.mean(self.yaw_error_deg)),
            "episodes": len(self.returns),
            "terminated_episodes": int(sum(self.terminated)),
        }


def evaluate_tracking(
    policy: Predictor,
    seeds: list[int] | tuple[int, ...],
    *,
    env_id: str = "AUVAttitude-v0",
    env_kwargs: dict[str, Any] | None = None,
    duration_s: float | None = None,
    deterministic: bool = True,
) -> TrackingMetrics:
    """Roll ``policy`` out on one episode per seed of ``gym.make(env_id, **env_kwargs)``.

    The policy gets raw observations, one at a time, with ``episode_start`` True on the first
    step. The errors are the time means of |info["tracking_error"]| (pitch, yaw), in degrees.

    :param policy: any object with the SB3 ``predict`` interface (e.g. :class:`RLPolicy`)
    :param seeds: reset seeds, one episode each
    :param duration_s: shortens the episodes (``reset(options={"duration_s": ...})``)
    """
    if len(seeds) == 0:
        raise ValueError("seeds must name at least one episode, got an empty sequence")
    import auv_env  # noqa: F401  (registers env_id)

    env = gym.make(env_id, **(env_kwargs or {}))
    options = None if duration_s is None else {"duration_s": float(duration_s)}
    rows = [_episode(env, policy, int(seed), options, deterministic) for seed in seeds]
    env.close()
    returns, pitch, yaw, terminated = zip(*rows, strict=True)
    return TrackingMetrics(returns, pitch, yaw, terminated)


def _episode(
    env: gym.Env, policy: Predictor, seed: int, options: dict | None, deterministic: bool
) -> tuple[float, float, float, bool]:
    obs, _ = env.reset(seed=seed, options=options)
    state, start, total, abs_error, steps = None, True, 0.0, np.zeros(2), 0
    terminated = truncated = False
    while not (terminated or truncated):
        action, state = policy.predict(
            obs, state=state, episode_start=np.array([start]), deterministic=deterministic
        )
        obs, reward, terminated, truncated, info = env.step(np.asarray(action).reshape(3))
        total, start, steps = total + reward, False, steps + 1
        abs_error += np.abs(info["tracking_error"][1:3])
    pitch, yaw = np.rad2deg(abs_error / steps)
    return float(total), float(pitch), float(yaw), bool(terminated)


class ZeroPolicy:
    """Fins at zero (the reference the RL agents must beat); SB3 ``predict`` interface."""

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        obs = np.asarray(observation)
        return np.zeros(obs.shape[:-1] + (3,), dtype=np.float32), state


class RandomPolicy:
    """Uniform random fin commands from a seeded generator; SB3 ``predict`` interface."""

    def __init__(self, seed: int = 0) -> None:
        self.rng = np.random.default_rng(seed)

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        shape = np.asarray(observation).shape[:-1] + (3,)
        return self.rng.uniform(-1.0, 1.0, size=shape).astype(np.float32), state
