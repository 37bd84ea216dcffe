"""The safe agent format: numpy forward pass against SB3's predict, no torch and no pickle when
loading, every malformed file a PolicyFileError, and the training-chain transforms (frame stack,
incremental action) reproduced exactly."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import auv_env
from auv_env.rl import RLPolicy, incremental_action
from auv_env.rl.policy_file import PolicyFileError, load_policy_file

ROOT = Path(__file__).resolve().parents[1]
ENV_ID = auv_env.ENV_ID


def _raw_observations(n: int = 64, seed: int = 0) -> np.ndarray:
    """Observations of a real episode under random fins (every entry varies)."""
    env = gym.make(ENV_ID)
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    rows = []
    for _ in range(n):
        rows.append(obs)
        obs, *_ = env.step(rng.uniform(-1, 1, 3).astype(np.float32))
    return np.array(rows)


# ---------------------------------------------------------------------- against SB3
sb3 = pytest.importorskip("stable_baselines3")
torch = pytest.importorskip("torch")
from stable_baselines3.common.env_util import make_vec_env  # noqa: E402
from stable_baselines3.common.vec_env import VecFrameStack, VecNormalize  # noqa: E402

from auv_env.rl import SB3Policy  # noqa: E402
from auv_env.rl.policy_file import export_sb3  # noqa: E402

torch.set_num_threads(1)

CASES = {
    "ppo-gsde-squash": ("PPO", dict(use_sde=True, policy_kwargs=dict(squash_output=True))),
    "ppo-gaussian-clip": ("PPO", dict(policy_kwargs=dict(net_arch=[32, 16]))),
    "ppo-relu": ("PPO", dict(policy_kwargs=dict(activation_fn=torch.nn.ReLU))),
    "sac-gsde": ("SAC", dict(use_sde=True, buffer_size=100)),
    "sac": ("SAC", dict(buffer_size=100, policy_kwargs=dict(net_arch=[32, 32]))),
}


def _randomise(model, seed: int) -> None:
    """Weights of a trained net's scale (std 1.5 / sqrt(fan_in)), biases std 0.1: every
    unit active and outputs spread over the action range, unlike the near-zero initial head."""
    gen = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for p in model.policy.parameters():
            scale = 1.5 / np.sqrt(p.shape[1]) if p.ndim == 2 else 0.1
            p.copy_(torch.randn(p.shape, generator=gen) * scale)


def _model(case: str, seed: int = 0):
    """A model with randomised weights and VecNormalize statistics, so that no layer is
    near zero and no output sits at the bound by construction."""
    algo, kwargs = CASES[case]
    venv = VecNormalize(make_vec_env(ENV_ID, n_envs=1, seed=seed))
    model = getattr(sb3, algo)("MlpPolicy", venv, device="cpu", seed=seed, **kwargs)
    _randomise(model, seed)
    rng = np.random.default_rng(seed)
    venv.obs_rms.mean = rng.normal(size=18) * 0.1
    venv.obs_rms.var = rng.uniform(0.01, 2.0, size=18)
    venv.training = False
    return model, venv


@pytest.mark.parametrize("case", list(CASES))
def test_numpy_forward_pass_matches_sb3_predict(case, tmp_path):
    """policy.json + policy.npz reproduce SB3's deterministic predict within 1e-5 on the same
    raw observations (normalised by the same VecNormalize)."""
    model, venv = _model(case)
    export_sb3(model, venv).save(tmp_path)
    policy = load_policy_file(tmp_path)
    raw = _raw_observations()
    expected, _ = model.predict(venv.normalize_obs(raw.astype(np.float32)), deterministic=True)
    actions, state = policy.predict(raw)
    assert state is None and actions.shape == (len(raw), 3) and actions.dtype == np.float32
    np.testing.assert_allclose(actions, expected, atol=1e-5, rtol=0)
    assert np.std(actions) > 0.05  # a meaningful comparison, not two constant outputs
    single, _ = policy.predict(raw[3])
    np.testing.assert_allclose(single, expected[3], atol=1e-5, rtol=0)


@pytest.mark.parametrize("layers, squash", [(1, False), (2, True)])
def test_recurrent_forward_pass_and_state_match_sb3_contrib(layers, squash, tmp_path):
    """A RecurrentPPO (LSTM) actor in the safe format: the same actions as sb3-contrib's
    deterministic predict within 1e-5 over a batch of sequences with episode starts in the
    middle, the LSTM state (h, c) carried explicitly through predict."""
    sb3_contrib = pytest.importorskip("sb3_contrib")
    venv = VecNormalize(make_vec_env(ENV_ID, n_envs=1, seed=layers))
    kwargs = dict(lstm_hidden_size=24, n_lstm_layers=layers, net_arch=dict(pi=[32], vf=[32]))
    if squash:
        kwargs["squash_output"] = True
    model = sb3_contrib.RecurrentPPO(
        "MlpLstmPolicy", venv, device="cpu", seed=layers, use_sde=squash, policy_kwargs=kwargs
    )
    _randomise(model, layers)
    rng = np.random.default_rng(layers)
    venv.obs_rms.mean, venv.obs_rms.var = rng.normal(size=18) * 0.1, rng.uniform(0.01, 2, 18)
    venv.training = False
    export_sb3(model, venv).save(tmp_path)
    policy = load_policy_file(tmp_path)
    assert policy.algo == "recurrent_ppo" and len(policy.lstm) == layers
    raw = _raw_observations(40).reshape(4, 10, 18).swapaxes(0, 1)  # 10 steps of 4 envs
    ours, theirs = None, None
    starts = np.zeros((10, 4), dtype=bool)
    starts[0], starts[6, 1], starts[3, 3] = True, True, True
    spread = []
    for step in range(10):
        expected, theirs = model.predict(
            venv.normalize_obs(raw[step].astype(np.float32)),
            state=theirs,
            episode_start=starts[step],
            deterministic=True,
        )
        actions, ours = policy.predict(raw[step], state=ours, episode_start=starts[step])
        np.testing.assert_allclose(actions, expected, atol=1e-5, rtol=0)
        for mine, sb3_state in zip(ours, theirs, strict=True):  # the state is sb3-contrib's
            np.testing.assert_allclose(mine, sb3_state, atol=1e-5, rtol=0)
        spread.append(actions)
    assert np.std(spread) > 0.05
    # the state matters: the same observation after another history gives another action
    fresh, _ = policy.predict(raw[9], state=None)
    assert np.abs(fresh - policy.predict(raw[9], state=ours)[0]).max() > 1e-3
    with pytest.raises(ValueError, match="state must be"):
        policy.predict(raw[0], state=(np.zeros((layers, 3, 24)), np.zeros((layers, 3, 24))))
    shipped = RLPolicy.load("recurrent_ppo", tmp_path)  # as a shipped agent loads
    np.testing.assert_array_equal(
        shipped.predict(raw[9], state=ours)[0], policy.predict(raw[9], state=ours)[0]
    )


def test_frame_stack_and_incremental_action_match_the_training_chain(tmp_path):
    """The stacked, incremental policy acts like SB3's predict inside the chain
    VecIncrementalAction -> VecNormalize -> VecFrameStack over an episode with a reset."""
    from auv_env.rl.sb3_wrappers import VecIncrementalAction

    venv = VecIncrementalAction(make_vec_env(ENV_ID, n_envs=1, seed=4), max_step=0.1)
    norm = VecNormalize(venv)
    chain = VecFrameStack(norm, 3)
    model = sb3.PPO(
        "MlpPolicy",
        chain,
        device="cpu",
        seed=0,
        use_sde=True,
        policy_kwargs=dict(squash_output=True),
    )
    _randomise(model, 1)
    norm.obs_rms.mean = np.linspace(-0.1, 0.1, 18)
    norm.obs_rms.var = np.linspace(0.05, 1.5, 18)
    norm.training = False
    export_sb3(model, norm, frame_stack=3, action_transform="incremental", max_step=0.1).save(
        tmp_path
    )
    policy = load_policy_file(tmp_path)
    reference = SB3Policy(model, norm, frame_stack=3, max_step=0.1)
    _drive_training_chain(venv, chain, model, [policy, reference], steps=60, reset_at=40)


def _drive_training_chain(venv, chain, model, policies, steps, reset_at):
    """Step the training chain (VecIncrementalAction -> VecNormalize -> VecFrameStack) with
    ``model``'s deterministic actions, a new episode at step ``reset_at``, and check that each
    of ``policies``, fed the raw observations, applies the same fin commands within 1e-5 and
    (the first) keeps the chain's frame stack as its state. Returns (agent actions, the first
    policy's last state)."""
    stacked = chain.reset()
    raw, start = venv._obs, np.array([True])
    states = [None] * len(policies)
    actions = []
    for step in range(steps):
        if step == reset_at:  # a new episode: the stack restarts
            chain.env_method("reset", seed=9)
            stacked = chain.reset()
            raw, start = venv._obs, np.array([True])
        agent_action, _ = model.predict(stacked, deterministic=True)
        applied = incremental_action(raw, agent_action, 0.1)
        for k, policy in enumerate(policies):
            ours, states[k] = policy.predict(raw, states[k], start)
            np.testing.assert_allclose(ours, applied, atol=1e-5, rtol=0)
        np.testing.assert_allclose(states[0], stacked, atol=1e-5, rtol=0)
        actions.append(agent_action)
        stacked, _, _, _ = chain.step(agent_action)
        raw, start = venv._obs, np.array([False])
    return actions, states[0]


def _privileged_observations(n: int = 64) -> np.ndarray:
    """Raw observations with the privileged entries, from several randomised episodes (so
    that the episode-constant entries vary between rows)."""
    env = gym.make(ENV_ID, privileged_obs=True, hydro_perturbation=0.3, scenario="random-2pct")
    rng = np.random.default_rng(5)
    rows = []
    for seed in range(4):
        obs, _ = env.reset(seed=seed)
        for _ in range(n // 4):
            rows.append(obs)
            obs, *_ = env.step(rng.uniform(-1, 1, 3).astype(np.float32))
    return np.array(rows)


@pytest.mark.parametrize(
    "hidden, latent_activation, gated",
    [((32,), "tanh", False), ((24, 16), "identity", False), ((32,), "tanh", True)],
)
def test_privileged_encoder_teacher_matches_sb3_predict(hidden, latent_activation, gated, tmp_path):
    """A PPO teacher whose privileged entries pass through PrivilegedEncoder (gated or not):
    the safe file stores the encoder, and its actions are SB3's deterministic predict within
    1e-5."""
    from auv_env.rl import PrivilegedEncoder
    from auv_env.task.observation import PRIVILEGED_NAMES

    kwargs = dict(privileged_obs=True, hydro_perturbation=0.3, scenario="random-2pct")
    venv = VecNormalize(make_vec_env(ENV_ID, n_envs=1, seed=2, env_kwargs=kwargs))
    encoder_kwargs = dict(
        latent_dim=6, hidden=list(hidden), latent_activation=latent_activation, gated=gated
    )
    model = sb3.PPO(
        "MlpPolicy",
        venv,
        device="cpu",
        seed=2,
        use_sde=True,
        policy_kwargs=dict(
            squash_output=True,
            features_extractor_class=PrivilegedEncoder,
            features_extractor_kwargs=encoder_kwargs,
            net_arch=dict(pi=[32, 32], vf=[32]),
        ),
    )
    _randomise(model, 2)
    if gated:  # a trained gate's scale, each entry of its own size and sign
        gate = model.policy.features_extractor.gate
        with torch.no_grad():
            gate.copy_(torch.tensor([0.7, -1.3, 0.2, 1.1, -0.5, 0.9]))
    dim = 18 + len(PRIVILEGED_NAMES)
    rng = np.random.default_rng(2)
    venv.obs_rms.mean, venv.obs_rms.var = rng.normal(size=dim) * 0.1, rng.uniform(0.01, 2, dim)
    venv.training = False
    export_sb3(model, venv).save(tmp_path)
    policy = load_policy_file(tmp_path)
    assert policy.obs_dim == dim and policy.encoder_inputs == len(PRIVILEGED_NAMES)
    assert [layer.weight.shape[0] for layer in policy.encoder] == [*hidden, 6]
    assert policy.layers[0].weight.shape[1] == 18 + 6  # the sensor entries and the latent
    raw = _privileged_observations()
    expected, _ = model.predict(venv.normalize_obs(raw.astype(np.float32)), deterministic=True)
    actions, state = policy.predict(raw)
    assert state is None
    np.testing.assert_allclose(actions, expected, atol=1e-5, rtol=0)
    assert np.std(actions) > 0.05
    # the privileged entries reach the action through the encoder
    changed = raw.copy()
    changed[:, 18:] = 0.0
    assert np.abs(policy.predict(changed)[0] - actions).max() > 1e-3
    with pytest.raises(ValueError, match=rf"observation must have shape \({dim},\)"):
        policy.predict(raw[:, :18])


def test_gated_encoder_starts_closed_and_can_open():
    """With gated=True the untrained teacher ignores its privileged entries (the gate is 0
    after SB3's orthogonal initialisation), and the gate still gets a gradient, so training
    can open it."""
    from auv_env.rl import PrivilegedEncoder

    kwargs = dict(privileged_obs=True, hydro_perturbation=0.3, scenario="random-2pct")
    venv = make_vec_env(ENV_ID, n_envs=1, seed=3, env_kwargs=kwargs)
    model = sb3.PPO(
        "MlpPolicy",
        venv,
        device="cpu",
        seed=3,
        policy_kwargs=dict(
            features_extractor_class=PrivilegedEncoder,
            features_extractor_kwargs=dict(latent_dim=4, hidden=[16], gated=True),
            net_arch=dict(pi=[16], vf=[16]),
        ),
    )
    extractor = model.policy.features_extractor
    assert extractor.gate is not None and torch.count_nonzero(extractor.gate) == 0
    obs = torch.as_tensor(_privileged_observations(8), dtype=torch.float32)
    changed = obs.clone()
    changed[:, 18:] = torch.randn(changed[:, 18:].shape) * 3.0
    actions = model.policy.get_distribution(obs).distribution.mean
    assert torch.equal(actions, model.policy.get_distribution(changed).distribution.mean)
    actions.square().sum().backward()
    assert extractor.gate.grad is not None and extractor.gate.grad.abs().max() > 1e-6
    ungated = PrivilegedEncoder(venv.observation_space, latent_dim=4)
    assert ungated.gate is None
    with pytest.raises(ValueError, match="gated must be True or False, got 1"):
        PrivilegedEncoder(venv.observation_space, gated=1)


def _history_model(chain, gated=True, seed=5):
    from auv_env.rl import HistoryEncoder

    model = sb3.PPO(
        "MlpPolicy",
        chain,
        device="cpu",
        seed=seed,
        use_sde=True,
        policy_kwargs=dict(
            squash_output=True,
            features_extractor_class=HistoryEncoder,
            features_extractor_kwargs=dict(latent_dim=4, embed=[6], hidden=[16], gated=gated),
            net_arch=dict(pi=[32, 32], vf=[32]),
        ),
    )
    return model


def test_history_encoder_agent_matches_sb3_predict_along_an_episode(tmp_path):
    """PPO with HistoryEncoder ([newest frame, g * phi(50 frames)]) in the training chain
    VecIncrementalAction -> VecNormalize -> VecFrameStack(50): the safe file holds phi as its
    adaptation module with the open gate folded into the first layer, and acts as SB3's predict
    within 1e-5 over an episode with a reset; the older frames reach the action."""
    from auv_env.rl.sb3_wrappers import VecIncrementalAction

    venv = VecIncrementalAction(make_vec_env(ENV_ID, n_envs=1, seed=6), max_step=0.1)
    norm = VecNormalize(venv)
    chain = VecFrameStack(norm, 50)
    model = _history_model(chain)
    _randomise(model, 6)
    with torch.no_grad():  # a trained gate's scale, each entry of its own size and sign
        model.policy.features_extractor.gate.copy_(torch.tensor([0.8, -1.2, 0.3, 1.0]))
    norm.obs_rms.mean = np.linspace(-0.1, 0.1, 18)
    norm.obs_rms.var = np.linspace(0.05, 1.5, 18)
    norm.training = False
    export_sb3(model, norm, frame_stack=50, action_transform="incremental", max_step=0.1).save(
        tmp_path
    )
    policy = load_policy_file(tmp_path)
    assert policy.adaptation is not None and policy.adaptation.latent_dim == 4
    assert policy.layers[0].weight.shape[1] == 18 + 4
    actions, state = _drive_training_chain(venv, chain, model, [policy], steps=70, reset_at=55)
    assert np.std(actions) > 0.05
    older = state.copy()
    older[:, :-18] = 0.0  # the same newest frame, no history
    x = torch.as_tensor(np.concatenate([state, older]), dtype=torch.float32)
    with torch.no_grad():
        mean = model.policy.get_distribution(x).distribution.mean.numpy()
    assert np.abs(mean[0] - mean[1]).max() > 1e-3


def test_history_encoder_starts_closed_and_checks_its_input():
    """gated=True: the untrained agent is a function of the newest frame alone, and the gate
    gets a gradient; a stack shorter than 5 s, or a width that is not whole frames, is refused."""
    from auv_env.rl import HistoryEncoder

    chain = VecFrameStack(VecNormalize(make_vec_env(ENV_ID, n_envs=1, seed=7)), 50)
    model = _history_model(chain, seed=7)
    extractor = model.policy.features_extractor
    assert extractor.history == 50 and torch.count_nonzero(extractor.gate) == 0
    obs = torch.randn(8, 900)
    changed = obs.clone()
    changed[:, :-18] = torch.randn(8, 882) * 3.0
    actions = model.policy.get_distribution(obs).distribution.mean
    assert torch.equal(actions, model.policy.get_distribution(changed).distribution.mean)
    actions.square().sum().backward()
    assert extractor.gate.grad is not None and extractor.gate.grad.abs().max() > 1e-6
    assert HistoryEncoder(chain.observation_space, gated=False).gate is None
    short = VecFrameStack(make_vec_env(ENV_ID, n_envs=1, seed=7), 4).observation_space
    with pytest.raises(ValueError, match="a frame stack of at least 50 observations"):
        HistoryEncoder(short)
    with pytest.raises(ValueError, match="gated must be True or False, got 0"):
        HistoryEncoder(chain.observation_space, gated=0)
    with pytest.raises(ValueError, match="the history encoder reads 50 stacked observations"):
        export_sb3(model, None, frame_stack=4)


def test_privileged_encoder_rejects_what_it_cannot_encode(tmp_path):
    from auv_env.rl import PrivilegedEncoder
    from auv_env.rl.policy_file import Layer, NumpyPolicy

    plain = gym.make(ENV_ID).observation_space  # 18 entries: nothing privileged to split off
    with pytest.raises(ValueError, match=r"privileged_dim must be an integer in 1\.\.17"):
        PrivilegedEncoder(plain)
    space = gym.make(ENV_ID, privileged_obs=True).observation_space
    with pytest.raises(ValueError, match="activation='sigmoid' is not known"):
        PrivilegedEncoder(space, activation="sigmoid")
    with pytest.raises(ValueError, match="latent_dim must be an integer >= 1, got 0"):
        PrivilegedEncoder(space, latent_dim=0)
    rng = np.random.default_rng(0)

    def layer(n_out, n_in):
        return Layer(rng.normal(size=(n_out, n_in)), rng.normal(size=n_out), "tanh")

    head = [layer(8, 18 + 4), layer(3, 8)]
    with pytest.raises(PolicyFileError, match="without a frame stack"):
        NumpyPolicy(head, None, None, frame_stack=3, encoder=[layer(4, 10)])
    with pytest.raises(PolicyFileError, match="encoder layer 0 gives 5 values; encoder layer 1"):
        NumpyPolicy(head, None, None, encoder=[layer(5, 10), layer(4, 6)])
    with pytest.raises(PolicyFileError, match="no sensor entries are left"):
        NumpyPolicy([layer(3, 4)], None, None, encoder=[layer(4, 10)])
    policy = NumpyPolicy(head, None, None, encoder=[layer(4, 10)])
    assert policy.obs_dim == 28  # 18 sensor entries and 10 privileged ones
    policy.save(tmp_path)
    again = load_policy_file(tmp_path)
    raw = rng.normal(size=(5, 28))
    np.testing.assert_allclose(again.predict(raw)[0], policy.predict(raw)[0], atol=1e-6)


def test_incremental_action_moves_at_most_max_step_from_the_applied_command():
    raw = _raw_observations(8)
    agent = np.array([[1, -1, 0.5]] * 8, dtype=np.float32)
    out = incremental_action(raw, agent, 0.1)
    np.testing.assert_allclose(out, np.clip(raw[:, 15:18] + 0.1 * agent, -1, 1), atol=1e-7)
    # out-of-range agent actions are clipped to [-1, 1] first
    full = np.array([[1, -1, 1]] * 8, dtype=np.float32)
    np.testing.assert_allclose(
        incremental_action(raw, 5 * full, 0.1), incremental_action(raw, full, 0.1), atol=1e-7
    )


# ---------------------------------------------------------------------- safety
def test_loading_imports_no_torch_and_unpickles_nothing(tmp_path):
    model, venv = _model("ppo-gsde-squash")
    export_sb3(model, venv).save(tmp_path)
    code = f"""
import pickle, sys
def refuse(*a, **k):
    raise AssertionError("pickle used")
pickle.load = pickle.loads = refuse
pickle.Unpickler = refuse
from auv_env.rl import RLPolicy
import numpy as np
policy = RLPolicy.load("ppo", {str(tmp_path)!r})
action, _ = policy.predict(np.zeros(18))
assert action.shape == (3,)
bad = [m for m in ("torch", "stable_baselines3") if m in sys.modules]
assert not bad, bad
print("ok")
"""
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.strip().endswith("ok")


@pytest.fixture()
def saved(tmp_path):
    model, venv = _model("sac")
    export_sb3(model, venv).save(tmp_path)
    return tmp_path


def test_tampered_weights_fail_their_checksum(saved):
    data = bytearray((saved / "policy.npz").read_bytes())
    data[len(data) // 2] ^= 0xFF
    (saved / "policy.npz").write_bytes(bytes(data))
    with pytest.raises(PolicyFileError, match="checksum"):
        load_policy_file(saved)


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda spec: spec.update(format_version=99), "format_version"),
        (lambda spec: spec.update(format="other"), "not an auv-policy"),
        (lambda spec: spec["layers"][0].update(activation="exp"), "activation"),
        (lambda spec: spec.update(action_transform="delta"), "action_transform"),
        (lambda spec: spec.pop("squash"), "malformed"),
    ],
)
def test_malformed_policy_json_raises_policy_file_error(saved, edit, message):
    path = saved / "policy.json"
    spec = json.loads(path.read_text())
    edit(spec)
    path.write_text(json.dumps(spec))
    with pytest.raises(PolicyFileError, match=message):
        load_policy_file(saved)


def test_missing_or_non_json_files_raise_policy_file_error(saved):
    (saved / "policy.json").write_text("[1, 2")
    with pytest.raises(PolicyFileError, match="not valid JSON"):
        load_policy_file(saved)
    (saved / "policy.npz").unlink()
    with pytest.raises(PolicyFileError, match="does not exist"):
        load_policy_file(saved)


def test_rl_policy_checks_the_algorithm_and_its_inputs(saved):
    with pytest.raises(ValueError, match="trained with 'sac'"):
        RLPolicy.load("ppo", saved)
    with pytest.raises(ValueError, match="algo='td3'"):
        RLPolicy.load("td3", saved)
    policy = RLPolicy.load("sac", saved)
    obs = np.zeros(18)
    obs[4] = np.nan
    with pytest.raises(ValueError, match="NaN or inf"):
        policy.predict(obs)
    with pytest.raises(ValueError, match=r"shape \(18,\)"):
        policy.predict(np.zeros(17))
    with pytest.raises(ValueError, match="deterministic=False"):
        policy.predict(np.zeros(18), deterministic=False)
