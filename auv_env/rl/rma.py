"""RMA's second phase: a student that infers the privileged teacher's latent from its history.

Kumar et al. 2021 ("RMA: Rapid Motor Adaptation for Legged Robots") train in two phases. In the
first, a teacher policy pi(x_t, z_t) learns with the true environment factors e_t, encoded to a
small latent z_t = mu(e_t); here that teacher is ``ppo_oracle``, whose privileged entries pass
through :class:`auv_env.rl.encoder.PrivilegedEncoder`. In the second, an adaptation module phi
estimates the latent from the recent history of states and actions,
z_hat_t = phi(x_{t-H+1}, ..., x_t), regressed on z_t with the mean squared error on the
student's own rollouts, and the student acts as pi(x_t, z_hat_t) with the teacher's frozen
policy head. Each sensor observation of AUVAttitude-v0 holds the previously applied fin
commands (entries 15-17), so a history of normalised sensor observations is a state-action
history (what ``ppo_history`` stacks with ``frame_stack: 50``).

* :class:`~auv_env.rl.adaptation.AdaptationModule` (re-exported here): phi, a torch module on
  the last H >= 50 normalised sensor observations (5 s at the env's 0.1 s step).
* :class:`Teacher` (:func:`load_teacher`): the teacher as its safe policy files hold it (numpy,
  no pickle): observation statistics, encoder, policy head, action transform and training env.
* :class:`RMAStudent`: phi feeding the teacher's head; :meth:`RMAStudent.to_numpy` gives the
  safe, torch-free policy (:mod:`auv_env.rl.policy_file`, format version 2), whose ``state`` is
  the history, as the frame stack of a stacked policy.
* :class:`Distillation` (:class:`DistillSettings`): DAgger-style on-policy regression, RMA's
  phase 2, on the batched env (:func:`auv_env.rl.sb3_vec.make_sb3_vec_env`).
* :func:`heldout_latent_error`: the latent error of a student on held-out episodes.

**The target.** The latent the teacher's head reads is z = g * mu(o_priv), ``g`` the gate of a
gated encoder, ``o_priv`` the privileged entries normalised with the teacher's frozen
statistics. The safe file folds ``g`` into the head's first layer and keeps ``mu``, so the
module estimates m = mu(o_priv), the latent where the file's head takes it, and the loss is the
gated error mean(g^2 (m_hat - m)^2) = MSE(z_hat, z) with z_hat = g * m_hat: entries that a
closed gate hides from the head cost nothing. A teacher file that does not record its gate
(``encoder_gate``, written by :func:`auv_env.rl.policy_file.export_sb3` since this module
exists; re-export an older one from its SB3 files with ``scripts/export_agent.py``) is taken
as ungated, g = 1, and the run's record says so.

This module imports torch and stable-baselines3; ``import auv_env`` and ``import auv_env.rl``
never import it.
"""

from __future__ import annotations

import json
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from auv_env.rl.adaptation import (  # AdaptationModule and the history constants re-exported
    DEFAULT_HISTORY,
    MIN_HISTORY,
    AdaptationModule,
    _activation_name,
    _positive_int,
    _widths,
)
from auv_env.rl.paths import resolve_agent_path  # re-exported (its earlier home)
from auv_env.rl.policy_file import (
    Adaptation,
    ChainTransforms,
    NumpyPolicy,
    load_policy_file,
)
from auv_env.task.observation import OBS_DIM

__all__ = [
    "DEFAULT_HISTORY",
    "MIN_HISTORY",
    "AdaptationModule",
    "DistillSettings",
    "Distillation",
    "RMAStudent",
    "Teacher",
    "heldout_latent_error",
    "load_teacher",
    "resolve_agent_path",
]

#: torch modules of the policy head's activations (the names of the safe format)
_HEAD_ACTIVATIONS: dict[str, Callable[[], nn.Module]] = {
    "tanh": nn.Tanh,
    "relu": nn.ReLU,
    "elu": nn.ELU,
    "leaky_relu": lambda: nn.LeakyReLU(0.01),
    "silu": nn.SiLU,
}


# ---------------------------------------------------------------------- the teacher
@dataclass(frozen=True)
class Teacher:
    """A privileged teacher as its safe policy files hold it: frozen observation statistics,
    the encoder of its privileged entries, its policy head and its action transform, with the
    hyperparameters it trained with (its env's distribution). Numpy only.

    :param policy: the teacher's policy (a feed-forward actor with an encoder, no frame stack)
    :param hyperparameters: the zoo entry it trained with (``env_kwargs`` with
        ``privileged_obs: True``, ``vec_env_wrapper``)
    :param source: where its policy files are (for records)
    :param seed: its training seed, if known
    :param weights_sha256: the checksum of its ``policy.npz`` (for records), if known
    :raises ValueError: not a privileged teacher, or files and hyperparameters disagree
    """

    policy: NumpyPolicy
    hyperparameters: Mapping[str, Any]
    source: str = ""
    seed: int | None = None
    weights_sha256: str = ""

    def __post_init__(self) -> None:
        from auv_env.rl import incremental_max_step

        policy, where = self.policy, self.source or "the teacher"
        if not policy.encoder or policy.lstm or policy.chain.frame_stack > 1:
            raise ValueError(
                f"{where} is not a privileged teacher: an RMA student needs a feed-forward actor "
                "whose privileged entries pass through an encoder (PrivilegedEncoder, as "
                "hyperparams/ppo_oracle.yml trains it), without frame stack or LSTM"
            )
        if policy.chain.obs_mean is None:
            raise ValueError(f"{where} has no observation statistics (trained without normalize)")
        kwargs = dict(self.hyperparameters.get("env_kwargs") or {})
        if not kwargs.get("privileged_obs"):
            raise ValueError(
                f"{where}: its env_kwargs {kwargs} do not have privileged_obs=True; the targets "
                "are computed from the privileged entries of its training env"
            )
        if self.sensor_dim != OBS_DIM:
            raise ValueError(
                f"{where}: {self.sensor_dim} sensor entries before the privileged ones, "
                f"expected {OBS_DIM}"
            )
        expected = incremental_max_step(self.hyperparameters.get("vec_env_wrapper"))
        got = policy.max_step if policy.action_transform == "incremental" else None
        if (expected is None) != (got is None) or (
            expected is not None and not np.isclose(expected, got)
        ):
            raise ValueError(
                f"{where}: the policy file's action transform (max_step={got}) is not its "
                f"hyperparameters' vec_env_wrapper (max_step={expected})"
            )

    @property
    def sensor_dim(self) -> int:
        return self.policy.obs_dim - self.policy.encoder_inputs

    @property
    def latent_dim(self) -> int:
        return int(self.policy.encoder[-1].weight.shape[0])

    @property
    def gate(self) -> np.ndarray | None:
        """The encoder's gate, if the file records it."""
        return self.policy.encoder_gate

    @property
    def target_weights(self) -> np.ndarray:
        """g^2 per latent entry (ones without a recorded gate): the loss weights."""
        gate = self.gate
        return np.ones(self.latent_dim) if gate is None else np.square(gate)

    @property
    def env_kwargs(self) -> dict[str, Any]:
        """Its training env's keyword arguments (with ``privileged_obs``)."""
        return dict(self.hyperparameters.get("env_kwargs") or {})

    @property
    def student_env_kwargs(self) -> dict[str, Any]:
        """The same distribution without the privileged entries: what the student observes."""
        return {k: v for k, v in self.env_kwargs.items() if k != "privileged_obs"}

    @property
    def max_step(self) -> float | None:
        return self.policy.max_step if self.policy.action_transform == "incremental" else None

    def latent(self, observation: np.ndarray) -> np.ndarray:
        """The target m = mu(o_priv) (n, latent_dim) of raw observations (n, sensor + privileged
        entries): the encoder on the privileged entries normalised with the frozen statistics."""
        x = self.policy.chain.normalize(np.asarray(observation, dtype=np.float64))
        latent = x[:, self.sensor_dim :]
        for layer in self.policy.encoder:
            latent = layer(latent)
        return latent

    def sensor_chain(self, history: int) -> ChainTransforms:
        """The student's transforms: the teacher's statistics of the sensor entries, a frame
        stack of ``history`` observations and the teacher's action transform."""
        chain, s = self.policy.chain, self.sensor_dim
        return ChainTransforms(
            s,
            chain.obs_mean[:s],
            chain.obs_var[:s],
            chain.clip_obs,
            chain.epsilon,
            frame_stack=history,
            max_step=self.max_step,
        )

    def student_policy(self, adaptation: Adaptation, history: int) -> NumpyPolicy:
        """The safe policy of a student: ``adaptation`` on the history feeding this head."""
        chain, s = self.policy.chain, self.sensor_dim
        return NumpyPolicy(
            self.policy.layers,
            chain.obs_mean[:s],
            chain.obs_var[:s],
            clip_obs=chain.clip_obs,
            epsilon=chain.epsilon,
            squash=self.policy.squash,
            frame_stack=history,
            action_transform=self.policy.action_transform,
            max_step=self.policy.max_step,
            algo=self.policy.algo,
            adaptation=adaptation,
        )

    def record(self) -> dict[str, Any]:
        """What a run record says about its teacher."""
        return {
            "source": self.source,
            "seed": self.seed,
            "weights_sha256": self.weights_sha256,
            "latent_dim": self.latent_dim,
            "gate": None if self.gate is None else [round(float(g), 6) for g in self.gate],
            "target": "gated latent g * mu(o_priv)"
            if self.gate is not None
            else "latent mu(o_priv) (the teacher file does not record a gate)",
        }


def load_teacher(folder: str | Path, seed: int | None = None) -> Teacher:
    """The privileged teacher in ``folder``, from its safe policy files (no pickle).

    :param folder: a shipped agent folder (``metadata.json``, ``policy.json``,
        ``seeds/seed<k>/``; ``agents/<name>`` is the package's, :func:`resolve_agent_path`) or
        one seed's training run (``record.json`` and its selected model, ``best/`` or
        ``final/``)
    :param seed: the training seed to take from a shipped folder (None: the shipped seed); for
        a run folder, None or its own seed
    :raises FileNotFoundError: no such agent or seed
    :raises ValueError: the agent is not a privileged teacher
    """
    path = resolve_agent_path(folder)
    if seed is not None:
        _positive_int("seed", seed, minimum=0)
    if (path / "metadata.json").is_file():
        meta = json.loads((path / "metadata.json").read_text(encoding="utf-8"))
        hyperparameters = meta.get("hyperparameters") or {}
        if seed is None:
            policy_dir, seed = path, meta.get("shipped_seed")
        else:
            policy_dir = path / "seeds" / f"seed{seed}"
            if not (policy_dir / "policy.json").is_file():
                found = sorted(p.parent.name for p in path.glob("seeds/seed*/policy.json"))
                raise FileNotFoundError(
                    f"teacher {folder}: no seeds/seed{seed}/policy.json; it has {found}"
                )
    elif (path / "record.json").is_file():
        record = json.loads((path / "record.json").read_text(encoding="utf-8"))
        hyperparameters = record.get("hyperparameters") or {}
        if seed is not None and seed != record.get("seed"):
            raise ValueError(
                f"teacher {folder} is the run of seed {record.get('seed')}, not seed={seed}"
            )
        seed = record.get("seed")
        policy_dir = path / record["selected_model"]["which"]
    else:
        raise FileNotFoundError(
            f"teacher {folder} ({path}) has neither metadata.json (a shipped agent) nor "
            "record.json (one seed's training run)"
        )
    policy = load_policy_file(policy_dir)  # checks the weights against their checksum
    spec = json.loads((policy_dir / "policy.json").read_text(encoding="utf-8"))
    return Teacher(policy, hyperparameters, str(policy_dir), seed, spec["weights_sha256"])


# ---------------------------------------------------------------------- the student
def _torch_head(policy: NumpyPolicy) -> nn.Sequential:
    """The policy's layers as a frozen float32 torch network (before the squashing)."""
    modules: list[nn.Module] = []
    for layer in policy.layers:
        linear = nn.Linear(layer.weight.shape[1], layer.weight.shape[0])
        with torch.no_grad():
            linear.weight.copy_(torch.as_tensor(layer.weight))
            linear.bias.copy_(torch.as_tensor(layer.bias))
        modules.append(linear)
        if layer.activation != "identity":
            modules.append(_HEAD_ACTIVATIONS[layer.activation]())
        if layer.clip is not None:
            modules.append(nn.Hardtanh(-layer.clip, layer.clip))
    head = nn.Sequential(*modules)
    head.requires_grad_(False)
    return head


class RMAStudent(nn.Module):
    """The student: the adaptation module's latent estimate into the teacher's frozen head,
    pi(x_t, phi(history)), with the SB3 ``predict`` interface on RAW sensor observations.

    ``predict`` normalises with the teacher's frozen statistics, keeps the history as the
    explicit ``state`` (n, history * obs_dim), zeroed at ``episode_start``, and applies the
    teacher's action transform, as the safe policy of :meth:`to_numpy` does.

    :param teacher: the privileged teacher
    :param adaptation: the module; its ``obs_dim`` must be the teacher's sensor entries and its
        ``latent_dim`` the teacher's latent size
    """

    def __init__(self, teacher: Teacher, adaptation: AdaptationModule) -> None:
        super().__init__()
        if adaptation.obs_dim != teacher.sensor_dim or adaptation.latent_dim != teacher.latent_dim:
            raise ValueError(
                f"adaptation takes {adaptation.obs_dim} entries and gives {adaptation.latent_dim}"
                f"; the teacher has {teacher.sensor_dim} sensor entries and a latent of "
                f"{teacher.latent_dim}"
            )
        self.teacher = teacher
        self.adaptation = adaptation
        self.head = _torch_head(teacher.policy)
        self.squash = bool(teacher.policy.squash)
        self.chain = teacher.sensor_chain(adaptation.history)

    def forward(self, history: torch.Tensor) -> torch.Tensor:
        """The agent's actions (n, 3), before the action transform, from normalised histories."""
        steps = self.adaptation.steps(history)
        latent = self.adaptation(steps)
        out = self.head(torch.cat([steps[:, -1, :], latent], dim=1))
        return torch.tanh(out) if self.squash else torch.clamp(out, -1.0, 1.0)

    def act(self, history: np.ndarray) -> np.ndarray:
        """:meth:`forward` without gradients, numpy in and out (float32 actions)."""
        with torch.no_grad():
            return self(torch.as_tensor(history, dtype=torch.float32)).numpy()

    def predict(
        self,
        observation: np.ndarray,
        state: np.ndarray | None = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Actions in [-1, 1]^3 for one (obs_dim,) or a batch (n, obs_dim) of raw sensor
        observations; ``state`` is the history (None: a new episode).

        :raises ValueError: wrong shape, non-finite observation or ``deterministic=False``
        """
        if not deterministic:
            raise ValueError("deterministic=False: the student acts with the teacher's mean")
        obs, x, state, single = self.chain.inputs(observation, state, episode_start)
        return self.chain.actions(obs, self.act(x), single), state

    def to_numpy(self) -> NumpyPolicy:
        """The student as a safe, torch-free policy (``save`` writes format version 2)."""
        return self.teacher.student_policy(self.adaptation.to_numpy(), self.adaptation.history)


# ---------------------------------------------------------------------- distillation
#: ``teacher_seed`` for "the student's own training seed"
OWN_SEED = "own"


@dataclass(frozen=True)
class DistillSettings:
    """The settings of a distillation run (the entry of ``hyperparams/ppo_rma.yml``).

    :param teacher: the teacher's folder (:func:`load_teacher`; default the shipped oracle)
    :param teacher_seed: which of its training seeds (None: its shipped seed; ``"own"``: the
        student's own training seed, so that student seed k learns from teacher seed k and the
        student's seeds are as independent as the teacher's)
    :param history: observations in the student's history, >= :data:`MIN_HISTORY` (5 s)
    :param embed: widths of the module's per-step embedding (:class:`AdaptationModule`)
    :param hidden: widths of its hidden layers
    :param activation: its hidden activation
    :param latent_activation: its output activation
    :param learning_rate: Adam's step size, a number > 0 or ``"lin_<x>"`` (decaying linearly
        from x to 0 over the run, the zoo's form)
    :param n_envs: batched envs of each rollout
    :param n_steps: env steps per env and iteration
    :param n_timesteps: env steps of the run (rounded up to whole iterations)
    :param n_epochs: passes over the kept data per iteration
    :param batch_size: minibatch size
    :param keep_rollouts: rollouts the regression data hold (1: the last only, RMA's on-policy
        data; more: DAgger's aggregate of the student's recent states)
    """

    teacher: str = "agents/ppo_oracle"
    teacher_seed: int | str | None = None
    history: int = DEFAULT_HISTORY
    embed: tuple[int, ...] = (16,)
    hidden: tuple[int, ...] = (128, 64)
    activation: str = "tanh"
    latent_activation: str = "tanh"
    learning_rate: float | str = 5e-4
    n_envs: int = 32
    n_steps: int = 256
    n_timesteps: int = 2_400_000
    n_epochs: int = 4
    batch_size: int = 1024
    keep_rollouts: int = 1

    def __post_init__(self) -> None:
        if not isinstance(self.teacher, (str, Path)) or not str(self.teacher):
            raise ValueError(f"teacher must be a folder, got {self.teacher!r}")
        if self.teacher_seed is not None and self.teacher_seed != OWN_SEED:
            if isinstance(self.teacher_seed, str):
                raise ValueError(
                    f"teacher_seed must be an integer >= 0, null or {OWN_SEED!r}, got "
                    f"{self.teacher_seed!r}"
                )
            _positive_int("teacher_seed", self.teacher_seed, minimum=0)
        if (
            isinstance(self.history, bool)
            or not isinstance(self.history, int)
            or self.history < MIN_HISTORY
        ):
            raise ValueError(
                f"history must be an integer >= {MIN_HISTORY} (5 s of the env's 0.1 s steps), "
                f"got {self.history!r}"
            )
        object.__setattr__(self, "embed", _widths("embed", self.embed, allow_empty=True))
        object.__setattr__(self, "hidden", _widths("hidden", self.hidden, allow_empty=False))
        _activation_name("activation", self.activation)
        _activation_name("latent_activation", self.latent_activation)
        for name in ("n_envs", "n_steps", "n_timesteps", "n_epochs", "batch_size", "keep_rollouts"):
            _positive_int(name, getattr(self, name))
        _learning_rate(self.learning_rate)

    @classmethod
    def from_entry(cls, entry: Mapping[str, Any]) -> DistillSettings:
        """Settings from a yml entry; ``distill`` (the trainer's marker, ``rma``) is skipped.

        :raises ValueError: an unknown key or a bad value
        """
        known = [f.name for f in fields(cls)]
        entry = {k: v for k, v in dict(entry).items() if k != "distill"}
        unknown = sorted(set(entry) - set(known))
        if unknown:
            raise ValueError(f"distillation settings {unknown} are not known; allowed: {known}")
        if isinstance(entry.get("n_timesteps"), float) and float(entry["n_timesteps"]).is_integer():
            entry["n_timesteps"] = int(entry["n_timesteps"])  # the zoo's !!float 2.4e6
        for key in ("embed", "hidden"):
            if isinstance(entry.get(key), list):
                entry[key] = tuple(entry[key])
        return cls(**entry)

    def teacher_seed_for(self, seed: int) -> int | None:
        """The teacher's training seed that student seed ``seed`` learns from (None: the
        teacher's shipped seed)."""
        return seed if self.teacher_seed == OWN_SEED else self.teacher_seed

    def teacher_for(self, seed: int) -> Teacher:
        """The teacher student seed ``seed`` learns from: :func:`load_teacher` of ``teacher``
        at :meth:`teacher_seed_for`.

        :raises ValueError: ``teacher_seed: own`` with a teacher that is not a shipped folder
            (one seed's run folder has no seeds of other numbers)
        """
        shipped = (resolve_agent_path(self.teacher) / "metadata.json").is_file()
        if self.teacher_seed == OWN_SEED and not shipped:
            raise ValueError(
                f"teacher_seed {OWN_SEED!r} needs a shipped teacher folder (metadata.json and "
                f"seeds/seed<k>/), but teacher {str(self.teacher)!r} is not one; give "
                "teacher_seed null (that folder's own policy) or a shipped folder"
            )
        return load_teacher(self.teacher, self.teacher_seed_for(seed))

    def learning_rate_at(self, progress_remaining: float) -> float:
        """Adam's step size when ``progress_remaining`` (1 at the start, 0 at the end) is left."""
        initial, linear = _learning_rate(self.learning_rate)
        return initial * progress_remaining if linear else initial


def _learning_rate(value: Any) -> tuple[float, bool]:
    linear = isinstance(value, str) and value.startswith("lin_")
    try:
        rate = float(value[len("lin_") :]) if linear else float(value)
    except (TypeError, ValueError):
        rate = float("nan")
    if isinstance(value, bool) or not (np.isfinite(rate) and rate > 0):
        raise ValueError(f"learning_rate must be a number > 0 or 'lin_<number > 0>', got {value!r}")
    return rate, linear


def make_distillation_env(
    teacher: Teacher, n_envs: int, seed: int, env_overrides: Mapping[str, Any] | None = None
):
    """The teacher's training envs as it trained: the batched env of its distribution (with the
    privileged entries, for the targets; env i seeded seed + i) and its ``vec_env_wrapper`` (the
    rate-command transform). No reward shaping and no VecNormalize: the student is fitted, not
    rewarded, and normalises with the teacher's frozen statistics.

    :param teacher: the privileged teacher (its ``env_kwargs`` and ``vec_env_wrapper``)
    :param n_envs: vehicles in the batch
    :param seed: env i is seeded ``seed + i`` at the first reset
    :param env_overrides: more env keyword arguments (e.g. ``max_episode_steps``)
    """
    from auv_env.rl import make_vec_env_wrapper
    from auv_env.rl.sb3_vec import make_sb3_vec_env

    env_kwargs = {"scenario": "random", **teacher.env_kwargs, **dict(env_overrides or {})}
    venv = make_sb3_vec_env(n_envs, seed=seed, env_kwargs=env_kwargs)
    wrap = make_vec_env_wrapper(teacher.hyperparameters.get("vec_env_wrapper"))
    return venv if wrap is None else wrap(venv)


class Distillation:
    """DAgger-style distillation of the teacher's latent into an adaptation module (RMA's phase
    2), on-policy: the data are the student's own states.

    Each iteration rolls the current student out for ``n_steps`` in each of ``n_envs`` batched
    envs of the teacher's distribution (:func:`make_distillation_env`; deterministic actions of
    the teacher's head on [x_t, z_hat_t], through the teacher's action transform), records every
    step's history and target (:meth:`Teacher.latent`), then fits the module to the rollouts
    kept (``keep_rollouts``) by minibatch Adam on the gated squared error
    mean(g^2 (m_hat - m)^2), ``n_epochs`` passes. The envs run on across iterations (histories
    and episodes continue, as a PPO rollout's). ``loss_curve`` has one row per iteration:
    ``rollout_mse``, the error on the new rollout before the update (the student's error on its
    own states), and ``fit_mse``, the mean over the last pass's minibatches.

    Reproducible: ``seed`` fixes the module's initial weights, the envs (env i: seed + i) and
    the minibatch order; torch runs on the CPU.

    :param teacher: the privileged teacher
    :param settings: the run's settings
    :param seed: the run's seed
    :param n_envs: overrides ``settings.n_envs``
    :param env_overrides: more env keyword arguments (:func:`make_distillation_env`)
    """

    def __init__(
        self,
        teacher: Teacher,
        settings: DistillSettings,
        seed: int,
        n_envs: int | None = None,
        env_overrides: Mapping[str, Any] | None = None,
    ) -> None:
        self.teacher, self.settings = teacher, settings
        self.seed = _positive_int("seed", seed, minimum=0)
        self.n_envs = _positive_int("n_envs", settings.n_envs if n_envs is None else n_envs)
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(self.seed)
            module = AdaptationModule(
                teacher.sensor_dim,
                teacher.latent_dim,
                settings.history,
                settings.embed,
                settings.hidden,
                settings.activation,
                settings.latent_activation,
            )
        self.student = RMAStudent(teacher, module)
        self.module = module
        self.optimizer = torch.optim.Adam(module.parameters(), lr=settings.learning_rate_at(1.0))
        self.weights = torch.as_tensor(teacher.target_weights, dtype=torch.float32)
        self.rng = np.random.default_rng(self.seed)
        self.env = make_distillation_env(teacher, self.n_envs, self.seed, env_overrides)
        self.num_timesteps = 0
        self.loss_curve: list[dict[str, Any]] = []
        self._data: deque[tuple[np.ndarray, np.ndarray]] = deque(maxlen=settings.keep_rollouts)
        self._obs = self.env.reset()
        self._history: np.ndarray | None = None
        self._starts = np.ones(self.n_envs, dtype=bool)
        self._total = settings.n_timesteps

    # ------------------------------------------------------------------ one iteration
    def collect(self) -> tuple[np.ndarray, np.ndarray, list[float]]:
        """One rollout of the student: histories (N, history * obs_dim) and targets
        (N, latent_dim), float32, N = n_steps * n_envs, and the env returns of the episodes
        that ended in it."""
        steps, s = self.settings.n_steps, self.teacher.sensor_dim
        width = self.module.input_dim
        histories = np.empty((steps, self.n_envs, width), dtype=np.float32)
        targets = np.empty((steps, self.n_envs, self.teacher.latent_dim), dtype=np.float32)
        returns: list[float] = []
        for t in range(steps):
            raw = np.asarray(self._obs, dtype=np.float64)
            _, x, self._history, _ = self.student.chain.inputs(
                raw[:, :s], self._history, self._starts
            )
            histories[t], targets[t] = x, self.teacher.latent(raw)
            self._obs, _, dones, infos = self.env.step(self.student.act(histories[t]))
            self._starts = np.asarray(dones, dtype=bool)
            returns += [float(info["episode"]["r"]) for info in infos if "episode" in info]
        self.num_timesteps += steps * self.n_envs
        return histories.reshape(-1, width), targets.reshape(-1, targets.shape[-1]), returns

    def error(self, histories: np.ndarray, targets: np.ndarray, chunk: int = 8192) -> float:
        """The gated mean squared error of the module on (histories, targets), no gradient."""
        total = 0.0
        with torch.no_grad():
            for start in range(0, len(histories), chunk):
                x = torch.as_tensor(histories[start : start + chunk])
                y = torch.as_tensor(targets[start : start + chunk])
                total += float((torch.square(self.module(x) - y) * self.weights).sum())
        return total / (len(histories) * targets.shape[1])

    def fit(self, histories: np.ndarray, targets: np.ndarray) -> float:
        """``n_epochs`` passes of minibatch Adam over the data; the last pass's mean loss."""
        x, y = torch.as_tensor(histories), torch.as_tensor(targets)
        size = self.settings.batch_size
        losses: list[float] = []
        for _ in range(self.settings.n_epochs):
            losses = []
            for batch in np.array_split(self.rng.permutation(len(x)), max(1, -(-len(x) // size))):
                index = torch.as_tensor(batch)
                loss = (torch.square(self.module(x[index]) - y[index]) * self.weights).mean()
                self.optimizer.zero_grad()
                loss.backward()
                self.optimizer.step()
                losses.append(loss.item())
        return float(np.mean(losses))

    def iteration(self) -> dict[str, Any]:
        """Collect one rollout, fit; the iteration's row of ``loss_curve``."""
        progress = max(0.0, 1.0 - self.num_timesteps / self._total)
        rate = self.settings.learning_rate_at(progress)
        for group in self.optimizer.param_groups:
            group["lr"] = rate
        histories, targets, returns = self.collect()
        rollout_mse = self.error(histories, targets)
        self._data.append((histories, targets))
        fit_mse = self.fit(
            np.concatenate([d[0] for d in self._data]), np.concatenate([d[1] for d in self._data])
        )
        row = {
            "iteration": len(self.loss_curve) + 1,
            "timesteps": self.num_timesteps,
            "rollout_mse": round(rollout_mse, 8),
            "fit_mse": round(fit_mse, 8),
            "learning_rate": rate,
            "episodes_ended": len(returns),
            "mean_episode_return": round(float(np.mean(returns)), 2) if returns else None,
        }
        self.loss_curve.append(row)
        return row

    def learn(
        self,
        total_timesteps: int | None = None,
        callback: Callable[[Distillation], Any] | None = None,
    ) -> Distillation:
        """Iterate until ``total_timesteps`` env steps (default ``settings.n_timesteps``) ran;
        ``callback(self)`` after every iteration (False stops the run).

        :param total_timesteps: the run's env steps (also the learning-rate decay's horizon)
        """
        total = self.settings.n_timesteps if total_timesteps is None else total_timesteps
        self._total = _positive_int("total_timesteps", total)
        while self.num_timesteps < self._total:
            self.iteration()
            if callback is not None and callback(self) is False:
                break
        return self

    def close(self) -> None:
        self.env.close()


# ---------------------------------------------------------------------- held-out evaluation
def heldout_latent_error(
    policy: NumpyPolicy | RMAStudent,
    teacher: Teacher,
    seeds: Sequence[int],
    *,
    duration_s: float | None = None,
) -> dict[str, float]:
    """A student's latent error on held-out episodes of the teacher's distribution.

    One episode per seed of the teacher's training env (with its privileged entries, which the
    student does not see), all stepped as one batch
    (:class:`~auv_env.vector_env.AUVAttitudeVectorEnv`); the student acts on the sensor entries
    and its latent estimate is compared with the teacher's at every step of every episode (its
    first steps included, with the zeros before the episode's first observation in the
    history).

    :param policy: the student, as its safe policy (:meth:`RMAStudent.to_numpy`) or in torch
    :param teacher: its teacher
    :param seeds: reset seeds, one episode each (held out: not the training envs' seeds)
    :param duration_s: shortens the episodes
    :return: ``latent_mse`` (gated, the loss), ``latent_mse_ungated``, ``mean_reward`` (the
        env's own return), ``steps``
    """
    from auv_env.vector_env import AUVAttitudeVectorEnv

    if len(seeds) == 0:
        raise ValueError("seeds must name at least one episode, got an empty sequence")
    if isinstance(policy, RMAStudent):
        policy = policy.to_numpy()
    if policy.adaptation is None:
        raise ValueError("policy has no adaptation module: not an RMA student")
    s, weights = teacher.sensor_dim, teacher.target_weights
    env = AUVAttitudeVectorEnv(len(seeds), **{"scenario": "random", **teacher.env_kwargs})
    options = None if duration_s is None else {"duration_s": float(duration_s)}
    obs, _ = env.reset(seed=[int(k) for k in seeds], options=options)
    running = np.ones(len(seeds), dtype=bool)
    totals = np.zeros(len(seeds))
    gated = ungated = 0.0
    steps, state, start = 0, None, np.ones(len(seeds), dtype=bool)
    while running.any():
        action, state = policy.predict(obs[:, :s], state=state, episode_start=start)
        squared = np.square(policy.adapted_latent(state) - teacher.latent(obs))[running]
        gated += float((squared * weights).sum())
        ungated += float(squared.sum())
        steps += int(running.sum())
        start = np.zeros(len(seeds), dtype=bool)
        obs, rewards, terminated, truncated, _ = env.step(np.asarray(action, dtype=np.float32))
        totals += np.where(running, rewards, 0.0)
        running &= ~(terminated | truncated)
    env.close()
    entries = steps * teacher.latent_dim
    return {
        "latent_mse": gated / entries,
        "latent_mse_ungated": ungated / entries,
        "mean_reward": float(np.mean(totals)),
        "steps": steps,
    }
