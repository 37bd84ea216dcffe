"""A safe, torch-free file format for trained agents, and its numpy forward pass.

An SB3 ``model.zip`` holds cloudpickled fields and ``vecnormalize.pkl`` is a pickle: loading
either runs whatever code the file carries. A shipped agent is therefore stored as plain data:

* ``policy.json``: the format version, the algorithm, the layer list (activation of each layer),
  the output squashing, the observation normalisation (clip and epsilon), the frame stack, the
  action transform, and the SHA-256 of ``policy.npz``;
* ``policy.npz``: the actor's weights and biases (``layer<i>_weight``, ``layer<i>_bias``), for a
  recurrent actor its LSTM layers (``lstm<l>_weight_ih``, ``_weight_hh``, ``_bias_ih``,
  ``_bias_hh``, torch's gate order i, f, g, o), and the observation statistics (``obs_mean``,
  ``obs_var``), read with ``allow_pickle=False``; a privileged teacher's encoder of its
  trailing privileged entries (``encoder<i>_weight``, ``encoder<i>_bias``;
  :class:`auv_env.rl.encoder.PrivilegedEncoder`) and, when it is gated, the gate
  (``encoder_gate``: already folded into the first layer, kept for an RMA student's targets);
  an RMA student's adaptation module (``adaptation_step<i>_weight``, ``_bias`` for its
  per-step layers, ``adaptation<i>_weight``, ``_bias`` for the layers after them;
  :mod:`auv_env.rl.rma`).

Format versions: 1 is every file without an adaptation module (what :meth:`NumpyPolicy.save`
still writes for them, so that older readers load them unchanged); 2 adds the ``adaptation``
entry of an RMA student. Both are read.

The deterministic action is computed exactly as stable-baselines3's ``predict`` does it:

.. math:: x = \\mathrm{clip}((o - \\mu) / \\sqrt{\\sigma^2 + \\epsilon}, \\pm c), \\quad
          h_{i+1} = g_i(W_i h_i + b_i), \\quad a = \\tanh(h_L)\\ \\text{(squashed policies)}

with the frame stack (SB3's ``VecFrameStack``, outside ``VecNormalize``: the newest normalised
observation last, zeros before the episode's first) as the policy's explicit ``state``, and
then the action transform (``"none"`` or ``"incremental"``, see
:func:`auv_env.rl.action_transform.incremental_action`). A recurrent actor (sb3-contrib's ``RecurrentPPO``) runs its
LSTM layers before the layers above,

.. math:: (i, f, g, o) = (\\sigma, \\sigma, \\tanh, \\sigma)(W_{ih} x + b_{ih} + W_{hh} h + b_{hh}),
          \\quad c' = f c + i g, \\quad h' = o \\tanh(c'),

and its ``state`` is sb3-contrib's: the tuple (h, c) of arrays (layers, n, hidden), zeroed for
the envs of ``episode_start``. A teacher with an encoder feeds the layers
:math:`[x_{sensor}, \\mu(x_{privileged})]`, its last ``encoder_inputs`` normalised entries
through the encoder layers :math:`\\mu` (same form as the layers above). An RMA student
(:mod:`auv_env.rl.rma`) has a frame stack of H normalised sensor observations as its ``state``
and feeds the layers :math:`[x_t, \\phi(x_{t-H+1}, \\dots, x_t)]`: the newest observation and
the adaptation module's latent estimate, :math:`\\phi` its per-step layers applied to each
stacked observation with the same weights, their outputs concatenated oldest first, then its
dense layers. Reading a file imports neither torch nor pickle.
:func:`export_sb3` (which needs torch) writes the format from an SB3 model.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from auv_env.rl.action_transform import incremental_action

__all__ = [
    "FORMAT_VERSION",
    "READABLE_VERSIONS",
    "Adaptation",
    "NumpyPolicy",
    "PolicyFileError",
    "export_sb3",
    "load_policy_file",
]

#: the newest format version (an RMA student's adaptation module); files without one are
#: still written as version 1, the version every earlier file has
FORMAT_VERSION = 2
#: the format versions :func:`load_policy_file` reads
READABLE_VERSIONS = (1, 2)
JSON_FILE, WEIGHTS_FILE = "policy.json", "policy.npz"
#: Elementwise activations the forward pass knows (torch module name -> numpy function).
ACTIVATIONS = {
    "identity": lambda x: x,
    "tanh": np.tanh,
    "relu": lambda x: np.maximum(x, 0.0),
    "elu": lambda x: np.where(x > 0, x, np.expm1(np.minimum(x, 0.0))),
    "leaky_relu": lambda x: np.where(x > 0, x, 0.01 * x),
    "silu": lambda x: x / (1.0 + np.exp(-x)),
}
_TORCH_ACTIVATIONS = {
    "Tanh": "tanh",
    "ReLU": "relu",
    "ELU": "elu",
    "LeakyReLU": "leaky_relu",
    "SiLU": "silu",
}
ACTION_TRANSFORMS = ("none", "incremental")


class PolicyFileError(ValueError):
    """A policy file is missing, malformed, or does not match its checksum."""


@dataclass(frozen=True)
class Layer:
    """One affine layer followed by an activation (and an optional clip, SAC's Hardtanh)."""

    weight: np.ndarray  # (out, in)
    bias: np.ndarray  # (out,)
    activation: str  # a key of ACTIVATIONS
    clip: float | None = None  # clip the output to [-clip, clip] after the activation

    def __call__(self, x: np.ndarray) -> np.ndarray:
        y = ACTIVATIONS[self.activation](x @ self.weight.T + self.bias)
        return y if self.clip is None else np.clip(y, -self.clip, self.clip)


@dataclass(frozen=True)
class LSTMLayer:
    """One LSTM layer (torch's ``nn.LSTM`` layer, gates in the order i, f, g, o)."""

    weight_ih: np.ndarray  # (4 hidden, in)
    weight_hh: np.ndarray  # (4 hidden, hidden)
    bias_ih: np.ndarray  # (4 hidden,)
    bias_hh: np.ndarray  # (4 hidden,)

    @property
    def hidden_size(self) -> int:
        return int(self.weight_hh.shape[1])

    def __call__(self, x: np.ndarray, h: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, ...]:
        """(h', c') of a batch: x (n, in), h and c (n, hidden)."""
        gates = x @ self.weight_ih.T + self.bias_ih + h @ self.weight_hh.T + self.bias_hh
        i, f, g, o = np.split(gates, 4, axis=1)
        c_new = _sigmoid(f) * c + _sigmoid(i) * np.tanh(g)
        return _sigmoid(o) * np.tanh(c_new), c_new


@dataclass(frozen=True)
class Adaptation:
    """An RMA student's adaptation module: the latent estimate from a history of observations.

    ``step_layers`` act on each observation of the history alone, with the same weights for
    every step (none: the history goes to ``layers`` as it is); ``layers`` act on the
    concatenation of their outputs, oldest first, and the last one gives the latent.
    """

    step_layers: tuple[Layer, ...]
    layers: tuple[Layer, ...]

    @property
    def latent_dim(self) -> int:
        return int(self.layers[-1].weight.shape[0])

    def __call__(self, stack: np.ndarray, history: int) -> np.ndarray:
        """The latent (n, latent_dim) of n histories ``stack`` (n, history * obs_dim), newest
        last (the frame stack)."""
        n = stack.shape[0]
        x = stack.reshape(n * history, -1)
        for layer in self.step_layers:
            x = layer(x)
        x = x.reshape(n, -1)
        for layer in self.layers:
            x = layer(x)
        return x


def _check_chain(name: str, chain: list[Layer] | tuple[Layer, ...]) -> None:
    """Each layer of ``chain`` takes as many values as the one before it gives."""
    for k in range(1, len(chain)):
        given, taken = chain[k - 1].weight.shape[0], chain[k].weight.shape[1]
        if given != taken:
            raise PolicyFileError(
                f"{name} layer {k - 1} gives {given} values; {name} layer {k} takes {taken}"
            )


def _sigmoid(x: np.ndarray) -> np.ndarray:
    return 0.5 * (1.0 + np.tanh(0.5 * x))  # the logistic function, without overflow


class ChainTransforms:
    """The training chain's transforms around an actor network, on RAW observations: the frozen
    VecNormalize statistics, the frame stack (SB3's ``VecFrameStack`` outside VecNormalize, the
    newest observation last, zeros before an episode's first; it is the policy's ``state``)
    and the action transform.

    :param obs_dim: size of one raw observation
    :param obs_mean: VecNormalize running mean (obs_dim,), or None (no normalisation)
    :param obs_var: VecNormalize running variance (obs_dim,)
    :param clip_obs: VecNormalize ``clip_obs``
    :param epsilon: VecNormalize ``epsilon``
    :param frame_stack: number of stacked observations (0 or 1: none)
    :param max_step: the incremental action transform's largest change per step (None: none)
    """

    def __init__(
        self,
        obs_dim: int,
        obs_mean: np.ndarray | None = None,
        obs_var: np.ndarray | None = None,
        clip_obs: float = 10.0,
        epsilon: float = 1e-8,
        frame_stack: int = 0,
        max_step: float | None = None,
    ) -> None:
        if obs_mean is not None and (np.shape(obs_mean) != (obs_dim,) or obs_var is None):
            raise PolicyFileError(
                f"obs_mean shape {np.shape(obs_mean)} does not match the observation size "
                f"{obs_dim} (or obs_var is missing)"
            )
        self.obs_dim, self.frame_stack, self.max_step = int(obs_dim), int(frame_stack), max_step
        self.obs_mean, self.obs_var = obs_mean, obs_var
        self.clip_obs, self.epsilon = float(clip_obs), float(epsilon)
        self._obs_std = None if obs_var is None else np.sqrt(obs_var + self.epsilon)
        self.input_dim = self.obs_dim * max(self.frame_stack, 1)

    def normalize(self, observation: np.ndarray) -> np.ndarray:
        """Raw observations (n, obs_dim) as the network saw them (before stacking)."""
        if self.obs_mean is None:
            return observation
        scaled = (observation - self.obs_mean) / self._obs_std
        return np.clip(scaled, -self.clip_obs, self.clip_obs)

    def inputs(
        self, observation: Any, state: Any, episode_start: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, bool]:
        """(raw obs (n, obs_dim), network input, new state, whether one observation came in).

        :raises ValueError: wrong shape or a non-finite observation
        """
        obs = np.asarray(observation, dtype=np.float64)
        single = obs.ndim == 1
        obs = obs[None, :] if single else obs
        if obs.ndim != 2 or obs.shape[1] != self.obs_dim:
            raise ValueError(
                f"observation must have shape ({self.obs_dim},) or (n, {self.obs_dim}), "
                f"got {np.shape(observation)}"
            )
        if not np.all(np.isfinite(obs)):
            raise ValueError("observation holds NaN or inf; the policy needs finite observations")
        x = self.normalize(obs)
        if self.frame_stack > 1:
            state = x = self._stack(x, state, episode_start)
        else:
            state = None
        return obs, x, state, single

    def actions(self, obs: np.ndarray, action: np.ndarray, single: bool) -> np.ndarray:
        """The agent's actions (n, 3) through the action transform, float32."""
        if self.max_step is not None:
            action = incremental_action(obs, action, self.max_step)
        action = np.asarray(action, dtype=np.float32)
        return action[0] if single else action

    def _stack(self, x: np.ndarray, state: Any, episode_start: Any) -> np.ndarray:
        n, width = x.shape[0], self.input_dim
        starts = np.zeros(n, dtype=bool) if episode_start is None else _bools(episode_start, n)
        if state is None:
            stack, starts = np.zeros((n, width)), np.ones(n, dtype=bool)
        else:
            stack = np.asarray(state, dtype=np.float64)
            if stack.shape != (n, width):
                raise ValueError(f"state must have shape ({n}, {width}), got {stack.shape}")
            stack = np.roll(stack, -self.obs_dim, axis=1)
        stack[starts] = 0.0
        stack[:, -self.obs_dim :] = x
        return stack


class NumpyPolicy:
    """A trained actor as numpy arrays, with the SB3 ``predict`` interface on RAW observations.

    :param layers: the actor network, input first
    :param obs_mean: VecNormalize running mean (obs_dim,), or None (no normalisation)
    :param obs_var: VecNormalize running variance (obs_dim,)
    :param clip_obs: VecNormalize ``clip_obs``
    :param epsilon: VecNormalize ``epsilon``
    :param squash: apply tanh to the network output (PPO with squash_output, SAC)
    :param frame_stack: number of stacked normalised observations (0 or 1: none)
    :param action_transform: ``"none"`` or ``"incremental"``
    :param max_step: the incremental transform's largest change per step
    :param algo: for messages and metadata only
    :param lstm: the LSTM layers of a recurrent actor, before ``layers`` (none: feed-forward)
    :param encoder: the layers of a privileged teacher's encoder (none: no encoder); they take
        the last ``encoder_inputs`` entries of the normalised observation, and the layers take
        the other entries followed by the encoder's output
    :param encoder_gate: a gated encoder's gate (latent_dim,), or None; it is already folded
        into the first layer (the forward pass does not use it), and is kept so that an RMA
        student can regress the gated latent
    :param adaptation: an RMA student's adaptation module (None: none); it takes the frame
        stack (``frame_stack`` >= 2 normalised observations), and the layers take the newest
        observation followed by the module's latent
    """

    def __init__(
        self,
        layers: list[Layer],
        obs_mean: np.ndarray | None,
        obs_var: np.ndarray | None,
        clip_obs: float = 10.0,
        epsilon: float = 1e-8,
        squash: bool = True,
        frame_stack: int = 0,
        action_transform: str = "none",
        max_step: float | None = None,
        algo: str = "",
        lstm: list[LSTMLayer] | tuple[LSTMLayer, ...] = (),
        encoder: list[Layer] | tuple[Layer, ...] = (),
        encoder_gate: np.ndarray | None = None,
        adaptation: Adaptation | None = None,
    ) -> None:
        if action_transform not in ACTION_TRANSFORMS:
            raise PolicyFileError(
                f"action_transform={action_transform!r} is not known; allowed: {ACTION_TRANSFORMS}"
            )
        if action_transform == "incremental" and not (max_step and max_step > 0):
            raise PolicyFileError(f"the incremental transform needs max_step > 0, got {max_step!r}")
        self.layers, self.squash = list(layers), bool(squash)
        self.action_transform, self.max_step, self.algo = action_transform, max_step, algo
        self.lstm = list(lstm)
        if self.lstm and int(frame_stack) > 1:
            raise PolicyFileError("a recurrent actor has no frame stack (its state is the LSTM's)")
        inputs = [int(cell.weight_ih.shape[1]) for cell in self.lstm[1:]]
        inputs.append(int(self.layers[0].weight.shape[1]))
        for k, cell in enumerate(self.lstm):
            if inputs[k] != cell.hidden_size:
                raise PolicyFileError(
                    f"LSTM layer {k} gives {cell.hidden_size} values; the layer after it takes "
                    f"{inputs[k]}"
                )
        self.encoder = list(encoder)
        first = self.lstm[0].weight_ih if self.lstm else self.layers[0].weight
        input_dim = int(first.shape[1])
        self.encoder_inputs = 0
        if self.encoder:
            input_dim = self._check_encoder(input_dim, int(frame_stack))
        self.encoder_gate = self._check_gate(encoder_gate)
        self.adaptation = adaptation
        if adaptation is not None:
            input_dim = self._check_adaptation(input_dim, int(frame_stack))
        self.obs_dim = input_dim // max(int(frame_stack), 1)
        self.action_dim = int(self.layers[-1].weight.shape[0])
        if self.obs_dim * max(int(frame_stack), 1) != input_dim:
            raise PolicyFileError(
                f"network input {input_dim} is not frame_stack={frame_stack} times "
                "an observation size"
            )
        transform_step = max_step if action_transform == "incremental" else None
        self.chain = ChainTransforms(
            self.obs_dim, obs_mean, obs_var, clip_obs, epsilon, frame_stack, transform_step
        )

    def _check_encoder(self, layers_input: int, frame_stack: int) -> int:
        """The observation size of a policy with an encoder (after checking the shapes)."""
        if self.lstm or frame_stack > 1:
            raise PolicyFileError(
                "an encoder of privileged entries is for a feed-forward actor without a frame "
                "stack (a privileged teacher)"
            )
        _check_chain("encoder", self.encoder)
        self.encoder_inputs = int(self.encoder[0].weight.shape[1])
        latent = int(self.encoder[-1].weight.shape[0])
        if layers_input <= latent:
            raise PolicyFileError(
                f"the first layer takes {layers_input} values, not more than the encoder's "
                f"{latent}: no sensor entries are left"
            )
        return layers_input - latent + self.encoder_inputs

    def _check_gate(self, gate: Any) -> np.ndarray | None:
        """The encoder's gate as float64 (latent_dim,), after checking it fits the encoder."""
        if gate is None:
            return None
        gate = np.asarray(gate, dtype=np.float64)
        latent = int(self.encoder[-1].weight.shape[0]) if self.encoder else None
        if latent is None or gate.shape != (latent,):
            raise PolicyFileError(
                f"encoder_gate of shape {gate.shape} does not fit the encoder (latent size "
                f"{latent}; a gate needs an encoder)"
            )
        return gate

    def _check_adaptation(self, layers_input: int, frame_stack: int) -> int:
        """The network input (the frame stack's width) of an RMA student, after checking the
        adaptation module's shapes."""
        module = self.adaptation
        if not isinstance(module, Adaptation) or not module.layers:
            raise PolicyFileError(
                "adaptation must be an Adaptation with at least one dense layer, got "
                f"{type(module).__name__}"
            )
        if self.lstm or self.encoder:
            raise PolicyFileError(
                "an adaptation module is for a feed-forward actor without an encoder (an RMA "
                "student)"
            )
        if frame_stack < 2:
            raise PolicyFileError(
                f"an adaptation module reads the frame stack: frame_stack must be >= 2, got "
                f"{frame_stack}"
            )
        _check_chain("adaptation step", module.step_layers)
        _check_chain("adaptation", module.layers)
        latent = module.latent_dim
        obs_dim = layers_input - latent
        if obs_dim < 1:
            raise PolicyFileError(
                f"the first layer takes {layers_input} values, not more than the adaptation "
                f"module's latent {latent}: no observation entries are left"
            )
        per_step = obs_dim
        if module.step_layers:
            taken = int(module.step_layers[0].weight.shape[1])
            if taken != obs_dim:
                raise PolicyFileError(
                    f"adaptation step layer 0 takes {taken} values; the observation has "
                    f"{obs_dim} (the first layer's {layers_input} inputs less the latent {latent})"
                )
            per_step = int(module.step_layers[-1].weight.shape[0])
        taken = int(module.layers[0].weight.shape[1])
        if taken != frame_stack * per_step:
            raise PolicyFileError(
                f"adaptation layer 0 takes {taken} values; the history gives frame_stack="
                f"{frame_stack} times {per_step}"
            )
        return obs_dim * frame_stack

    def features(self, x: np.ndarray) -> np.ndarray:
        """The layers' input from the normalised observation x (n, obs_dim): x itself, or for
        a teacher [x_sensor, encoder(x_privileged)], or for an RMA student, from its frame
        stack x (n, frame_stack * obs_dim), [newest observation, adaptation latent]."""
        if self.adaptation is not None:
            latent = self.adaptation(x, self.chain.frame_stack)
            return np.concatenate([x[:, -self.obs_dim :], latent], axis=1)
        if not self.encoder:
            return x
        split = x.shape[1] - self.encoder_inputs
        latent = x[:, split:]
        for layer in self.encoder:
            latent = layer(latent)
        return np.concatenate([x[:, :split], latent], axis=1)

    # ------------------------------------------------------------------ forward pass

    def network(self, x: np.ndarray) -> np.ndarray:
        """The deterministic action in the agent's own space (before the action transform),
        from the input of the layers after the LSTM (all layers for a feed-forward actor)."""
        for layer in self.layers:
            x = layer(x)
        return np.tanh(x) if self.squash else np.clip(x, -1.0, 1.0)

    def predict(
        self,
        observation: np.ndarray,
        state: np.ndarray | None = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """Actions in [-1, 1]^3 for one (obs_dim,) or a batch (n, obs_dim) of raw observations.

        ``state`` is the frame stack (n, frame_stack * obs_dim) for stacked policies, else None;
        ``episode_start`` (bool or (n,) bools) restarts it. Only deterministic actions exist.

        :raises ValueError: wrong shape, non-finite observation, or ``deterministic=False``
        """
        if not deterministic:
            raise ValueError(
                "deterministic=False: a policy file holds only the deterministic actor"
            )
        if self.lstm:
            obs, x, _, single = self.chain.inputs(observation, None, None)
            x, state = self._recurrent(x, state, episode_start)
            return self.chain.actions(obs, self.network(x), single), state
        obs, x, state, single = self.chain.inputs(observation, state, episode_start)
        return self.chain.actions(obs, self.network(self.features(x)), single), state

    def adapted_latent(self, state: np.ndarray) -> np.ndarray:
        """An RMA student's latent estimate (n, latent_dim) from its ``state``, the history of
        normalised observations (n, frame_stack * obs_dim) that :meth:`predict` returns.

        :raises ValueError: the policy has no adaptation module, or ``state`` has another shape
        """
        if self.adaptation is None:
            raise ValueError(
                f"this {self.algo or 'policy'} has no adaptation module (not an RMA student)"
            )
        stack = np.asarray(state, dtype=np.float64)
        width = self.chain.input_dim
        if stack.ndim != 2 or stack.shape[1] != width:
            raise ValueError(f"state must have shape (n, {width}), got {stack.shape}")
        return self.adaptation(stack, self.chain.frame_stack)

    def initial_state(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """The zero LSTM state (h, c) of n envs, each (layers, n, hidden)."""
        shape = (len(self.lstm), n, self.lstm[0].hidden_size)
        return np.zeros(shape), np.zeros(shape)

    def _recurrent(self, x: np.ndarray, state: Any, episode_start: Any) -> tuple[np.ndarray, Any]:
        """The LSTM layers on one step of the batch x (n, obs_dim): their output, new state."""
        n = x.shape[0]
        if state is None:
            h, c = self.initial_state(n)
        else:
            h, c = (np.array(part, dtype=np.float64) for part in state)
            expected = (len(self.lstm), n, self.lstm[0].hidden_size)
            if h.shape != expected or c.shape != expected:
                raise ValueError(
                    f"state must be (h, c), each of shape {expected}, got {h.shape}, {c.shape}"
                )
        if episode_start is not None:
            starts = _bools(episode_start, n)
            h[:, starts], c[:, starts] = 0.0, 0.0
        for k, layer in enumerate(self.lstm):
            h[k], c[k] = layer(x, h[k], c[k])
            x = h[k]
        return x, (h, c)

    # ------------------------------------------------------------------ files
    def save(self, directory: str | Path) -> Path:
        """Write ``policy.json`` and ``policy.npz`` into ``directory``; returns the json path."""
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        arrays: dict[str, np.ndarray] = {}

        def affine(prefix: str, chain: list[Layer]) -> list[dict[str, Any]]:
            """Store ``chain``'s weights as ``<prefix><i>_weight`` / ``_bias``; its spec."""
            for i, layer in enumerate(chain):
                arrays[f"{prefix}{i}_weight"] = np.asarray(layer.weight, dtype=np.float32)
                arrays[f"{prefix}{i}_bias"] = np.asarray(layer.bias, dtype=np.float32)
            return [{"activation": layer.activation, "clip": layer.clip} for layer in chain]

        layers, encoder = affine("layer", self.layers), affine("encoder", self.encoder)
        for k, cell in enumerate(self.lstm):
            for part in ("weight_ih", "weight_hh", "bias_ih", "bias_hh"):
                arrays[f"lstm{k}_{part}"] = np.asarray(getattr(cell, part), dtype=np.float32)
        # entries that only some files have (a file without them is as an earlier package wrote
        # it, and an earlier package reads it unchanged)
        optional: dict[str, Any] = {}
        if self.encoder_gate is not None:
            arrays["encoder_gate"] = np.asarray(self.encoder_gate, dtype=np.float32)
            optional["encoder_gate"] = True
        if self.adaptation is not None:
            optional["adaptation"] = {
                "step_layers": affine("adaptation_step", list(self.adaptation.step_layers)),
                "layers": affine("adaptation", list(self.adaptation.layers)),
            }
        chain = self.chain  # the observation statistics, clipping and frame stack live there
        if chain.obs_mean is not None:
            arrays["obs_mean"], arrays["obs_var"] = chain.obs_mean, chain.obs_var
        weights_path = directory / WEIGHTS_FILE
        with open(weights_path, "wb") as stream:
            np.savez(stream, **arrays)
        spec = {
            "format": "auv-policy",
            # version 2 only where its entry is needed: every other file stays readable by a
            # package that reads version 1 alone
            "format_version": FORMAT_VERSION if self.adaptation is not None else 1,
            "algo": self.algo,
            "layers": layers,
            "squash": self.squash,
            "normalize_obs": chain.obs_mean is not None,
            "clip_obs": chain.clip_obs,
            "epsilon": chain.epsilon,
            "frame_stack": chain.frame_stack,
            "action_transform": self.action_transform,
            "max_step": self.max_step,
            "lstm": [{"hidden_size": cell.hidden_size} for cell in self.lstm],
            "encoder": encoder,
            **optional,
            "weights_sha256": _sha256(weights_path),
        }
        json_path = directory / JSON_FILE
        json_path.write_text(json.dumps(spec, indent=2) + "\n", encoding="utf-8")
        return json_path


def load_policy_file(directory: str | Path) -> NumpyPolicy:
    """Read ``policy.json`` + ``policy.npz`` from ``directory`` (no torch, no pickle).

    :raises PolicyFileError: a file is missing, malformed or fails its checksum
    """
    directory = Path(directory)
    json_path, weights_path = directory / JSON_FILE, directory / WEIGHTS_FILE
    for path in (json_path, weights_path):
        if not path.is_file():
            raise PolicyFileError(
                f"{path} does not exist; a policy directory holds both "
                f"{JSON_FILE} and {WEIGHTS_FILE}"
            )
    try:
        spec = json.loads(json_path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise PolicyFileError(f"{json_path} is not valid JSON: {err}") from err
    if not isinstance(spec, dict) or spec.get("format") != "auv-policy":
        raise PolicyFileError(f"{json_path} is not an auv-policy file")
    version = spec.get("format_version")
    if isinstance(version, bool) or version not in READABLE_VERSIONS:
        raise PolicyFileError(
            f"{json_path}: format_version={version!r}, this package reads "
            f"{' and '.join(map(str, READABLE_VERSIONS))}"
        )
    if "adaptation" in spec and version < 2:
        raise PolicyFileError(
            f"{json_path}: an adaptation module needs format_version 2, the file says {version}"
        )
    digest = _sha256(weights_path)
    if spec.get("weights_sha256") != digest:
        raise PolicyFileError(f"{weights_path} does not match the checksum in {json_path}")
    try:
        with np.load(weights_path, allow_pickle=False) as data:
            arrays = {key: np.array(data[key]) for key in data.files}

        def affine(prefix: str, items: list[dict[str, Any]]) -> list[Layer]:
            return [
                Layer(
                    arrays[f"{prefix}{i}_weight"].astype(np.float64),
                    arrays[f"{prefix}{i}_bias"].astype(np.float64),
                    _activation(item["activation"]),
                    None if item.get("clip") is None else float(item["clip"]),
                )
                for i, item in enumerate(items)
            ]

        layers = affine("layer", spec["layers"])
        encoder = affine("encoder", spec.get("encoder", []))  # none before privileged teachers
        gate = arrays["encoder_gate"].astype(np.float64) if spec.get("encoder_gate") else None
        adaptation = None
        if "adaptation" in spec:  # an RMA student (format version 2)
            module = spec["adaptation"]
            adaptation = Adaptation(
                tuple(affine("adaptation_step", module["step_layers"])),
                tuple(affine("adaptation", module["layers"])),
            )
        normalize = bool(spec["normalize_obs"])
        lstm = [
            LSTMLayer(
                *(
                    arrays[f"lstm{k}_{part}"].astype(np.float64)
                    for part in ("weight_ih", "weight_hh", "bias_ih", "bias_hh")
                )
            )
            for k, _ in enumerate(spec.get("lstm", []))  # files before recurrent actors: none
        ]
        return NumpyPolicy(
            layers,
            arrays["obs_mean"].astype(np.float64) if normalize else None,
            arrays["obs_var"].astype(np.float64) if normalize else None,
            clip_obs=float(spec["clip_obs"]),
            epsilon=float(spec["epsilon"]),
            squash=bool(spec["squash"]),
            frame_stack=int(spec["frame_stack"]),
            action_transform=str(spec["action_transform"]),
            max_step=None if spec["max_step"] is None else float(spec["max_step"]),
            algo=str(spec.get("algo", "")),
            lstm=lstm,
            encoder=encoder,
            encoder_gate=gate,
            adaptation=adaptation,
        )
    except PolicyFileError:
        raise
    except (KeyError, TypeError, ValueError, IndexError, OSError) as err:
        raise PolicyFileError(
            f"{directory}: malformed policy file ({type(err).__name__}: {err})"
        ) from err


def _activation(name: Any) -> str:
    if name not in ACTIVATIONS:
        raise PolicyFileError(f"activation {name!r} is not known; allowed: {sorted(ACTIVATIONS)}")
    return str(name)


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _bools(value: Any, n: int) -> np.ndarray:
    flags = np.asarray(value)
    if flags.dtype != np.bool_:
        raise ValueError(f"episode_start must be bool or an array of bools, got {value!r}")
    return np.broadcast_to(flags.reshape(-1), (n,)).copy() if flags.size in (1, n) else flags


# ---------------------------------------------------------------------- export from SB3
def export_sb3(
    model: Any,
    vec_normalize: Any | None = None,
    *,
    frame_stack: int = 0,
    action_transform: str = "none",
    max_step: float | None = None,
) -> NumpyPolicy:
    """The deterministic actor of an SB3 PPO or SAC model (or sb3-contrib's RecurrentPPO) as a
    :class:`NumpyPolicy`.

    Supported: ``MlpPolicy`` with a flatten feature extractor, Gaussian or gSDE actions, with
    or without tanh squashing (PPO) and SAC's squashed actor (including gSDE's Hardtanh clip
    of the mean); RecurrentPPO's ``MlpLstmPolicy`` (its actor LSTM, unidirectional, with biases);
    PPO with the privileged teacher's :class:`auv_env.rl.encoder.PrivilegedEncoder`, gated or
    not (the gate is folded into the first layer, and recorded as ``encoder_gate`` for an RMA
    student's targets); PPO with the history agent's :class:`auv_env.rl.adaptation.HistoryEncoder`
    (its module as the file's adaptation module, the student layout; a gate folded into the
    first layer). Needs torch.

    :param model: a stable-baselines3 PPO or SAC, or an sb3-contrib RecurrentPPO
    :param vec_normalize: the VecNormalize the model trained with (statistics are copied)
    :param frame_stack: the ``VecFrameStack`` n_stack outside VecNormalize (0: none)
    :param action_transform: ``"none"`` or ``"incremental"`` (the VecIncrementalAction used)
    :param max_step: the incremental transform's max_step
    """
    import torch.nn as nn
    from stable_baselines3.common.torch_layers import FlattenExtractor

    name = type(model).__name__.lower()
    policy = model.policy
    lstm: list[LSTMLayer] = []
    if name == "recurrentppo":
        lstm = _lstm_layers(policy.lstm_actor)
        name = "recurrent_ppo"
    if name in ("ppo", "recurrent_ppo"):
        extractor = policy.pi_features_extractor
        modules = list(policy.mlp_extractor.policy_net) + [policy.action_net]
        squash = bool(policy.squash_output)
    elif name == "sac":
        extractor = policy.actor.features_extractor
        mu = policy.actor.mu
        modules = list(policy.actor.latent_pi) + (
            list(mu) if isinstance(mu, nn.Sequential) else [mu]
        )
        squash = True
    else:
        raise ValueError(f"model of type {type(model).__name__} is not supported; use PPO or SAC")
    encoder: list[Layer] = []
    from auv_env.rl.encoder import PrivilegedEncoder

    gate = fold = None
    adaptation = None
    if isinstance(extractor, PrivilegedEncoder) and name == "ppo":
        encoder = _layers(list(extractor.encoder), nn)
        if extractor.gate is not None:
            gate = fold = extractor.gate.detach().cpu().numpy().astype(np.float64)
    # auv_env.rl.adaptation.HistoryEncoder, known by its export method (that module imports
    # this one)
    elif hasattr(extractor, "to_adaptation") and name == "ppo":
        if frame_stack != extractor.history:
            raise ValueError(
                f"frame_stack={frame_stack}: the history encoder reads {extractor.history} "
                "stacked observations"
            )
        adaptation, fold = extractor.to_adaptation()
    elif not isinstance(extractor, FlattenExtractor):
        raise ValueError(
            f"feature extractor {type(extractor).__name__} is not supported; use MlpPolicy "
            "(or, for PPO, auv_env.rl.PrivilegedEncoder or auv_env.rl.HistoryEncoder)"
        )
    layers = _layers(modules, nn)
    if fold is not None:
        # the gate scales the latent, the last entries of the first layer's input: fold it into
        # that layer's columns (W [x, g * z] = [W_x, W_z diag(g)] [x, z]), so the file needs
        # no field for it
        weight = layers[0].weight.copy()
        weight[:, weight.shape[1] - fold.size :] *= fold
        layers[0] = replace(layers[0], weight=weight)
    mean = var = None
    clip_obs, epsilon = 10.0, 1e-8
    if vec_normalize is not None and vec_normalize.norm_obs:
        mean = np.array(vec_normalize.obs_rms.mean, dtype=np.float64)
        var = np.array(vec_normalize.obs_rms.var, dtype=np.float64)
        clip_obs, epsilon = float(vec_normalize.clip_obs), float(vec_normalize.epsilon)
    return NumpyPolicy(
        layers,
        mean,
        var,
        clip_obs=clip_obs,
        epsilon=epsilon,
        squash=squash,
        frame_stack=frame_stack,
        action_transform=action_transform,
        max_step=max_step,
        algo=name,
        lstm=lstm,
        encoder=encoder,
        encoder_gate=gate,
        adaptation=adaptation,
    )


def _lstm_layers(module: Any) -> list[LSTMLayer]:
    """The layers of a torch ``nn.LSTM`` (unidirectional, with biases, no projection)."""
    if module.bidirectional or not module.bias or module.proj_size or module.batch_first:
        raise ValueError(f"LSTM {module} is not supported: unidirectional, biased, no projection")

    def array(name: str) -> np.ndarray:
        return getattr(module, name).detach().cpu().numpy().astype(np.float64)

    return [
        LSTMLayer(
            array(f"weight_ih_l{k}"),
            array(f"weight_hh_l{k}"),
            array(f"bias_ih_l{k}"),
            array(f"bias_hh_l{k}"),
        )
        for k in range(module.num_layers)
    ]


def _layers(modules: list[Any], nn: Any) -> list[Layer]:
    """Fold a torch Sequential's Linear / activation / Hardtanh modules into :class:`Layer`s."""
    layers: list[Layer] = []
    for module in modules:
        if isinstance(module, nn.Linear):
            layers.append(
                Layer(
                    module.weight.detach().cpu().numpy().astype(np.float64),
                    module.bias.detach().cpu().numpy().astype(np.float64),
                    "identity",
                )
            )
        elif not layers:
            raise ValueError(f"the actor starts with {type(module).__name__}, not a Linear layer")
        elif isinstance(module, nn.Hardtanh):
            if module.min_val != -module.max_val:
                raise ValueError(f"asymmetric Hardtanh {module} is not supported")
            last = layers[-1]
            layers[-1] = Layer(last.weight, last.bias, last.activation, float(module.max_val))
        elif type(module).__name__ in _TORCH_ACTIVATIONS:
            last = layers[-1]
            if last.activation != "identity":
                raise ValueError(f"two activations in a row ({type(module).__name__})")
            activation = _TORCH_ACTIVATIONS[type(module).__name__]
            layers[-1] = Layer(last.weight, last.bias, activation, last.clip)
        else:
            raise ValueError(f"actor module {type(module).__name__} is not supported")
    return layers
