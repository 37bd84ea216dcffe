"""Reinforcement-learning helpers: zoo-format hyperparameters, shipped agents, raw-obs policies.

Everything that needs stable-baselines3 or torch imports them inside the function, so that
``import auv_env`` (and the ``controllers`` package) never pulls in the optional ``rl`` extra.

* :func:`load_hyperparams` reads one entry of an rl-baselines3-zoo ``hyperparams/<algo>.yml``
  and :func:`zoo_to_sb3` turns it into the constructor arguments of the SB3 algorithm, parsing
  the zoo's string forms (``"dict(net_arch=[64, 64])"``, ``lin_3e-4``) with a restricted
  evaluator (:func:`parse_zoo_expression`) instead of ``eval``.
* :class:`TrackingRewardShaping` is the training-only reward shaping the yml files name in the
  zoo's ``env_wrapper`` (:func:`make_env_wrapper` accepts only this module's wrappers).
* :class:`RLPolicy` loads a shipped agent from its safe files (``policy.json`` and
  ``policy.npz``, :mod:`auv_env.rl.policy_file`: no torch, no pickle) into an object with the SB3
  ``predict`` interface that takes RAW observations, so a comparison loop feeds RL agents and
  adaptive controllers the same observation. :func:`load_sb3_files_unsafe` reads SB3's own
  ``model.zip`` / ``vecnormalize.pkl`` (which can run code) for :class:`SB3Policy`.
* :func:`incremental_action` is the rate-command action transform of
  :class:`auv_env.rl.sb3_wrappers.VecIncrementalAction`.
* :func:`evaluate_tracking` rolls out any such policy on seeded episodes and reports the return
  and the mean absolute pitch and yaw errors.
* :mod:`auv_env.rl.rma` (imports torch; import it by its own name) distils a privileged
  teacher into an RMA student that infers the teacher's latent from 5 s of history; the
  student ships in the same safe format.
"""

from __future__ import annotations

import ast
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import gymnasium as gym
import numpy as np

# the action transform lives in its own module (policy_file and sb3_wrappers import it too);
# its names stay importable from here
from auv_env.rl.action_transform import (  # noqa: F401  (kept importable from auv_env.rl)
    DEFAULT_MAX_STEP,
    PREV_ACTION_SLICE,
    incremental_action,
)
from auv_env.rl.paths import agents_dir, resolve_agent_path
from auv_env.rl.policy_file import ChainTransforms, NumpyPolicy, load_policy_file

__all__ = [
    "ALGOS",
    "LinearSchedule",
    "RLPolicy",
    "RandomPolicy",
    "SB3Policy",
    "TrackingMetrics",
    "TrackingRewardShaping",
    "ZeroPolicy",
    "ZooConfig",
    "agents_dir",
    "evaluate_returns_batched",
    "evaluate_tracking",
    "incremental_action",
    "incremental_max_step",
    "load_hyperparams",
    "load_metadata",
    "load_sb3_files_unsafe",
    "make_env_wrapper",
    "make_vec_env_wrapper",
    "parse_zoo_expression",
    "resolve_agent_path",
    "zoo_to_sb3",
]

ALGOS = ("ppo", "sac")
#: the algorithms whose agents the safe format holds (sb3-contrib's RecurrentPPO too)
POLICY_ALGOS = (*ALGOS, "recurrent_ppo")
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
    "warm_start",
)
#: VecEnv wrappers a zoo entry may name in ``vec_env_wrapper``, by import path.
#: the zoo files' name of the rate-command wrapper (``auv_env.sb3_wrappers`` is the module's
#: public path; it is ``auv_env.rl.sb3_wrappers``), and its full name
_ALLOWED_VEC_WRAPPERS = (
    "auv_env.sb3_wrappers.VecIncrementalAction",
    "auv_env.rl.sb3_wrappers.VecIncrementalAction",
)
#: Constructor arguments that the zoo may write as a ``lin_<x>`` schedule.
_SCHEDULE_KEYS = ("learning_rate", "clip_range")
#: Names the restricted evaluator resolves (torch activations, by their usual zoo spellings).
_ACTIVATIONS = ("ReLU", "Tanh", "ELU", "LeakyReLU", "SiLU", "GELU")


def _privileged_encoder() -> type:
    from auv_env.rl.encoder import PrivilegedEncoder

    return PrivilegedEncoder


def _history_encoder() -> type:
    from auv_env.rl.adaptation import HistoryEncoder

    return HistoryEncoder


#: features extractors a zoo string may name (dotted name -> loader; they import torch)
_EXTRACTORS = {
    "auv_env.rl.PrivilegedEncoder": _privileged_encoder,
    "auv_env.rl.HistoryEncoder": _history_encoder,
}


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
    vec_env_wrapper: Any = None  # the zoo's vec_env_wrapper spec (see make_vec_env_wrapper)
    frame_stack: int = 0  # VecFrameStack(n_stack) outside VecNormalize; 0: none
    warm_start: Any = None  # auv_env.rl.warm_start.WarmStart: the actor starts from a policy


def parse_zoo_expression(text: str) -> Any:
    """Evaluate a zoo hyperparameter string with a whitelist instead of ``eval``.

    Accepted: literals (numbers, strings, True/False/None), lists, tuples, dict displays,
    ``dict(key=value, ...)``, unary minus, and the activation classes ``nn.ReLU`` /
    ``th.nn.Tanh`` / ... (resolved to ``torch.nn`` classes), and the features extractors
    ``auv_env.rl.PrivilegedEncoder`` (:mod:`auv_env.rl.encoder`) and ``auv_env.rl.HistoryEncoder``
    (:mod:`auv_env.rl.adaptation`). Anything else raises ValueError.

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
    if isinstance(node, ast.Attribute) and _dotted_name(node) in _EXTRACTORS:
        return _EXTRACTORS[_dotted_name(node)]()
    if isinstance(node, ast.Attribute) and _dotted_name(node) is not None:
        return _activation(_dotted_name(node), text)
    raise ValueError(
        f"hyperparameter string {text!r}: {ast.unparse(node)!r} is not allowed; use literals, "
        f"lists, dict(...), nn.<{'|'.join(_ACTIVATIONS)}> and {', '.join(_EXTRACTORS)}"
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
    unsupported = sorted(k for k in ("callback", "monitor_kwargs") if entry.get(k))
    if unsupported:
        raise ValueError(f"zoo keys {unsupported} are not supported by this package's trainer")
    normalize = _normalize_kwargs(entry.get("normalize", False), entry.get("gamma"))
    algo_kwargs = {k: _parse_value(k, v) for k, v in entry.items() if k not in _ZOO_EXPERIMENT_KEYS}
    n_envs, n_timesteps = int(entry["n_envs"]), int(float(entry["n_timesteps"]))
    if n_envs < 1 or n_timesteps < 1:
        raise ValueError(f"n_envs={n_envs!r} and n_timesteps={n_timesteps!r} must be >= 1")
    make_env_wrapper(entry.get("env_wrapper"))  # validate early
    _vec_wrapper_items(entry.get("vec_env_wrapper"))
    frame_stack = entry.get("frame_stack") or 0
    if isinstance(frame_stack, bool) or not isinstance(frame_stack, int) or frame_stack < 0:
        raise ValueError(f"frame_stack must be an integer >= 0, got {frame_stack!r}")
    from auv_env.rl.warm_start import parse_warm_start

    return ZooConfig(
        n_envs,
        n_timesteps,
        str(entry["policy"]),
        normalize,
        algo_kwargs,
        entry.get("env_wrapper"),
        dict(entry.get("env_kwargs") or {}),
        entry.get("vec_env_wrapper"),
        int(frame_stack),
        parse_warm_start(entry.get("warm_start")),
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
              - k_r \lVert a_t - a_{t-1} \rVert_2


    with the env's own axis weights w = (roll, pitch, yaw) of ``RewardWeights``, e =
    ``info["tracking_error"]``, r_smooth = ``info["reward_smoothness"]`` (the env's
    c_s * mean((a - a_prev)^2) term, so the total smoothness weight becomes (1 + k_s) c_s) and
    r_effort = ``info["reward_effort"]`` (c_a * mean(a^2); total weight (1 + k_e) c_a).
    The env's kernel (sigma = 0.1 rad) is flat beyond about 30 deg, so a 60 deg heading step
    gives almost no gradient; the wide kernel (sigma_c = 0.5 rad) does, while the env's narrow
    kernel still sets the precision; k_s, k_e > 0 discourage bang-bang fin chatter.
    The rate term k_r ||a_t - a_{t-1}||_2 (normalised commands per step, recovered exactly from
    r_smooth = c_s mean((a_t - a_{t-1})^2) as sqrt(3 r_smooth / c_s)) is not squared: like an
    L1 penalty it is sharp at zero, so small dithering costs in proportion and the policy holds
    its fins still unless a move pays (the quadratic r_smooth barely charges small moves).

    Applied after ``Monitor`` (by ``make_vec_env``'s ``wrapper_class`` and by the zoo's
    ``env_wrapper``) or, for the batched env, through :meth:`batch_reward` outside its monitor;
    logged episode returns and every evaluation therefore use the unshaped env reward.

    :param env: an ``AUVAttitude-v0`` env
    :param coarse_weight: c, >= 0
    :param coarse_sigma_rad: sigma_c, rad, > 0
    :param extra_smoothness: k_s, >= 0
    :param extra_effort: k_e, >= 0
    :param rate_weight: k_r, >= 0 (needs the env's smoothness weight c_s > 0)
    """

    def __init__(
        self,
        env: gym.Env,
        coarse_weight: float = 1.0,
        coarse_sigma_rad: float = 0.5,
        extra_smoothness: float = 0.0,
        extra_effort: float = 0.0,
        rate_weight: float = 0.0,
    ) -> None:
        super().__init__(env)
        for name, value in (
            ("coarse_weight", coarse_weight),
            ("extra_smoothness", extra_smoothness),
            ("extra_effort", extra_effort),
            ("rate_weight", rate_weight),
        ):
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
        if not (np.isfinite(coarse_sigma_rad) and coarse_sigma_rad > 0):
            raise ValueError(
                f"coarse_sigma_rad must be a finite number > 0, got {coarse_sigma_rad!r}"
            )
        weights = env.unwrapped.reward_weights
        if rate_weight > 0 and not weights.smoothness > 0:
            raise ValueError(
                f"rate_weight={rate_weight!r} needs the env's smoothness weight > 0 (the rate is "
                f"recovered from reward_smoothness), got smoothness={weights.smoothness!r}"
            )
        self.axis_weights = np.array([weights.roll, weights.pitch, weights.yaw])
        self.smoothness_weight = float(weights.smoothness)
        self.coarse_weight, self.coarse_sigma_rad = float(coarse_weight), float(coarse_sigma_rad)
        self.extra_smoothness, self.extra_effort = float(extra_smoothness), float(extra_effort)
        self.rate_weight = float(rate_weight)

    def shaping(
        self, tracking_error: np.ndarray, reward_smoothness: np.ndarray, reward_effort: np.ndarray
    ) -> np.ndarray:
        """r' - r for errors (..., 3) in rad and the env's smoothness and effort terms (...)."""
        error = np.abs(np.asarray(tracking_error, dtype=np.float64))
        bonus = np.exp(-error / self.coarse_sigma_rad) @ self.axis_weights
        smooth = np.asarray(reward_smoothness, dtype=np.float64)
        shaped = (
            self.coarse_weight * bonus
            - self.extra_smoothness * smooth
            - self.extra_effort * np.asarray(reward_effort)
        )
        if self.rate_weight > 0:
            rate = np.sqrt(np.maximum(3.0 * smooth / self.smoothness_weight, 0.0))
            shaped = shaped - self.rate_weight * rate
        return shaped

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        extra = float(
            self.shaping(info["tracking_error"], info["reward_smoothness"], info["reward_effort"])
        )
        return obs, float(reward) + extra, terminated, truncated, info

    def batch_reward(self, rewards: np.ndarray, info: dict[str, np.ndarray]) -> np.ndarray:
        """The same shaping for a batch (``auv_env.rl.sb3_vec``): rewards (n,), batched info."""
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


def _vec_wrapper_items(spec: Any) -> list[tuple[str, dict[str, Any]]]:
    if not spec:
        return []
    items = spec if isinstance(spec, list) else [spec]
    out = [(item, {}) if isinstance(item, str) else _single_pair(item) for item in items]
    for name, _ in out:
        if name not in _ALLOWED_VEC_WRAPPERS:
            raise ValueError(
                f"vec_env_wrapper {name!r} is not allowed; allowed: {list(_ALLOWED_VEC_WRAPPERS)}"
            )
    return [(name, dict(kwargs or {})) for name, kwargs in out]


def incremental_max_step(spec: Any) -> float | None:
    """The ``max_step`` of the ``VecIncrementalAction`` in a zoo ``vec_env_wrapper`` spec (the
    rate-command transform a shipped policy must repeat), or None when the spec has none."""
    for name, kwargs in _vec_wrapper_items(spec):
        if name.endswith("VecIncrementalAction"):
            return float(kwargs.get("max_step", DEFAULT_MAX_STEP))
    return None


def make_vec_env_wrapper(spec: Any):
    """The zoo's ``vec_env_wrapper`` spec as one callable ``venv -> wrapped venv`` (None if
    empty); only :data:`_ALLOWED_VEC_WRAPPERS` are accepted. Imports stable-baselines3."""
    items = _vec_wrapper_items(spec)
    if not items:
        return None
    from auv_env.rl import sb3_wrappers

    chain = [(getattr(sb3_wrappers, name.rpartition(".")[2]), kwargs) for name, kwargs in items]

    def wrap(venv):
        for cls, kwargs in chain:
            venv = cls(venv, **kwargs)
        return venv

    return wrap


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
    if algo == "recurrent_ppo":
        from sb3_contrib import RecurrentPPO

        return RecurrentPPO
    if algo not in ALGOS:
        raise ValueError(f"algo={algo!r} is not supported; valid: {list(POLICY_ALGOS)}")
    import stable_baselines3

    return getattr(stable_baselines3, algo.upper())


def algo_class(algo: str):
    """The training class of ``algo``: stable-baselines3's PPO or SAC, or sb3-contrib's
    RecurrentPPO (``"recurrent_ppo"``, needs the ``rl`` extra's sb3-contrib).

    :raises ValueError: another algorithm
    """
    return _algo_class(algo)


def load_sb3_files_unsafe(
    algo: str,
    model_path: str | Path,
    stats_path: str | Path | None = None,
    env_id: str = "AUVAttitude-v0",
):
    """Load stable-baselines3's own files: ``(model, vec_normalize)`` on the CPU.

    **Warning: these files can run code.** SB3's ``model.zip`` holds cloudpickled fields and
    ``vecnormalize.pkl`` is a pickle; loading either executes whatever the file's author put in
    it. Use this only on files you made yourself (a training run directory, a zoo log folder),
    never on downloaded agents; shipped agents are read by :meth:`RLPolicy.load`, which reads
    plain arrays and JSON (:mod:`auv_env.rl.policy_file`).

    ``vec_normalize`` wraps a one-env DummyVecEnv of ``env_id`` and is switched to evaluation
    (``training=False``, ``norm_reward=False``); it is None without ``stats_path``.

    :param algo: "ppo" or "sac"
    :param model_path: e.g. ``runs/ppo/seed0/best/model.zip``
    :param stats_path: its ``vecnormalize.pkl``, or None
    """
    model_path = Path(model_path)
    if not model_path.is_file():
        raise FileNotFoundError(f"model_path={str(model_path)!r} does not exist")
    model = _algo_class(algo).load(model_path, device="cpu")
    if stats_path is None:
        return model, None
    if not Path(stats_path).is_file():
        raise FileNotFoundError(f"stats_path={str(stats_path)!r} does not exist")
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    import auv_env  # noqa: F401  (registers env_id)

    vec_normalize = VecNormalize.load(str(stats_path), DummyVecEnv([lambda: gym.make(env_id)]))
    vec_normalize.training, vec_normalize.norm_reward = False, False
    return model, vec_normalize


def load_metadata(directory: str | Path) -> dict[str, Any]:
    """The ``metadata.json`` written next to a shipped agent (algo, seeds, budget, metrics...)."""
    with open(Path(directory) / METADATA_FILE, encoding="utf-8") as stream:
        return json.load(stream)


class RLPolicy:
    """A shipped agent: its deterministic actor in numpy, fed RAW observations.

    Read from ``policy.json`` and ``policy.npz`` (:mod:`auv_env.rl.policy_file`): plain arrays
    and JSON, checksummed; loading imports neither torch nor stable-baselines3 and unpickles
    nothing. ``predict`` normalises the observation with the frozen VecNormalize statistics,
    stacks frames (the frame stack is the returned ``state``), runs the network and applies
    the action transform, exactly as the SB3 model's deterministic ``predict`` in its training
    chain (tested within 1e-5).

    :param policy: the numpy actor
    :param algo: "ppo", "sac" or "recurrent_ppo" (the algorithm that trained it; a recurrent
        agent's ``state`` is its LSTM state (h, c), as sb3-contrib's)
    """

    def __init__(self, policy: NumpyPolicy, algo: str) -> None:
        self.policy, self.algo = policy, algo
        self.observation_dim, self.action_dim = policy.obs_dim, policy.action_dim

    @classmethod
    def load(cls, algo: str, directory: str | Path | None = None) -> RLPolicy:
        """E.g. ``RLPolicy.load("ppo")`` (the shipped agent of that name, package data: works
        from an installed wheel) or ``RLPolicy.load("ppo", "agents/ppo")`` (a folder).

        :raises ValueError: ``algo`` is not one of :data:`ALGOS` or not the file's algorithm
        :raises PolicyFileError: the files are missing, malformed or fail their checksum
        """
        if algo not in POLICY_ALGOS:
            raise ValueError(f"algo={algo!r} is not supported; valid: {list(POLICY_ALGOS)}")
        if directory is None:
            directory = agents_dir() / algo
        policy = load_policy_file(directory)
        if policy.algo != algo:
            raise ValueError(
                f"algo={algo!r} but the agent in {directory} was trained with {policy.algo!r}"
            )
        return cls(policy, algo)

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """Actions in [-1, 1]^3 for one (18,) or a batch (n, 18) of raw observations."""
        return self.policy.predict(observation, state, episode_start, deterministic)


class SB3Policy:
    """An SB3 model in its training chain's transforms, fed RAW observations (needs torch).

    The same steps as :class:`RLPolicy` (frozen VecNormalize statistics, frame stack as the
    ``state``, the action transform) around the model's own ``predict``; used to evaluate
    training runs and to test the numpy forward pass against SB3.

    :param model: a stable-baselines3 algorithm
    :param vec_normalize: the VecNormalize the model trained with, or None
    :param frame_stack: ``VecFrameStack`` n_stack outside VecNormalize (0: none)
    :param max_step: the ``VecIncrementalAction`` max_step (None: no transform)
    """

    def __init__(
        self,
        model: Any,
        vec_normalize: Any | None = None,
        frame_stack: int = 0,
        max_step: float | None = None,
    ) -> None:
        self.model = model
        stats = {}
        if vec_normalize is not None and vec_normalize.norm_obs:
            stats = {
                "obs_mean": np.array(vec_normalize.obs_rms.mean, dtype=np.float64),
                "obs_var": np.array(vec_normalize.obs_rms.var, dtype=np.float64),
                "clip_obs": float(vec_normalize.clip_obs),
                "epsilon": float(vec_normalize.epsilon),
            }
        obs_dim = int(model.observation_space.shape[-1]) // max(int(frame_stack), 1)
        self.chain = ChainTransforms(obs_dim, frame_stack=frame_stack, max_step=max_step, **stats)
        #: sb3-contrib's RecurrentPPO: the LSTM state (h, c) is the ``state`` (as in the safe
        #: format), and episode starts reset it
        self.recurrent = hasattr(getattr(model, "policy", None), "lstm_actor")

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        if self.recurrent:
            obs, x, _, single = self.chain.inputs(observation, None, episode_start)
            starts = np.zeros(x.shape[0], dtype=bool) if episode_start is None else episode_start
            starts = np.ones(x.shape[0], dtype=bool) if state is None else starts
            action, state = self.model.predict(
                x.astype(np.float32),
                state=state,
                episode_start=np.asarray(starts, dtype=bool).reshape(-1),
                deterministic=deterministic,
            )
            return self.chain.actions(obs, action, single), state
        obs, x, state, single = self.chain.inputs(observation, state, episode_start)
        action, _ = self.model.predict(x.astype(np.float32), deterministic=deterministic)
        return self.chain.actions(obs, action, single), state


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


def evaluate_returns_batched(
    policy: Predictor,
    seeds: list[int] | tuple[int, ...],
    *,
    env_kwargs: dict[str, Any] | None = None,
) -> np.ndarray:
    """The env's own return of one episode per seed, all episodes stepped as one batch.

    Uses the native batched env (bit for bit the single env's episodes), so the returns equal
    :func:`evaluate_tracking`'s; a sub-env that finished stops counting.

    :param policy: any object with the SB3 ``predict`` interface, taking (n, 18) observations
    :param seeds: reset seeds, one episode each
    :param env_kwargs: keyword arguments of the env (default: the ``random`` scenario)
    """
    if len(seeds) == 0:
        raise ValueError("seeds must name at least one episode, got an empty sequence")
    from auv_env.vector_env import AUVAttitudeVectorEnv

    env = AUVAttitudeVectorEnv(len(seeds), **{"scenario": "random", **(env_kwargs or {})})
    obs, _ = env.reset(seed=[int(s) for s in seeds])
    totals = np.zeros(len(seeds))
    running = np.ones(len(seeds), dtype=bool)
    state, start = None, np.ones(len(seeds), dtype=bool)
    while running.any():
        action, state = policy.predict(obs, state=state, episode_start=start, deterministic=True)
        start = np.zeros(len(seeds), dtype=bool)
        obs, rewards, terminated, truncated, _ = env.step(np.asarray(action, dtype=np.float32))
        totals += np.where(running, rewards, 0.0)
        running &= ~(terminated | truncated)
    env.close()
    return totals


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


def __getattr__(name: str) -> Any:
    """``auv_env.rl.PrivilegedEncoder`` and ``auv_env.rl.HistoryEncoder``, imported on first
    use (they need torch)."""
    if name == "PrivilegedEncoder":
        return _privileged_encoder()
    if name == "HistoryEncoder":
        return _history_encoder()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
