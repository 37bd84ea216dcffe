"""RMA student (auv_env.rl.rma): the adaptation module's arguments, the safe format's student
against torch through history and resets, distillation that lowers the held-out latent error,
reproducibility, the 5 s history, the run through scripts/train_rl.py, and the files of the
agents shipped before the format's version 2."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

import auv_env
from auv_env.rl import RLPolicy, agents_dir
from auv_env.rl.policy_file import (
    FORMAT_VERSION,
    Adaptation,
    Layer,
    NumpyPolicy,
    PolicyFileError,
    load_policy_file,
)

torch = pytest.importorskip("torch")
sb3 = pytest.importorskip("stable_baselines3")
from stable_baselines3.common.env_util import make_vec_env  # noqa: E402
from stable_baselines3.common.vec_env import VecNormalize  # noqa: E402

from auv_env.rl.encoder import PrivilegedEncoder  # noqa: E402
from auv_env.rl.policy_file import export_sb3  # noqa: E402
from auv_env.rl.rma import (  # noqa: E402
    DEFAULT_HISTORY,
    MIN_HISTORY,
    AdaptationModule,
    Distillation,
    DistillSettings,
    RMAStudent,
    heldout_latent_error,
    load_teacher,
    resolve_agent_path,
)

torch.set_num_threads(1)
ROOT = Path(__file__).resolve().parents[1]
ENV_ID = auv_env.ENV_ID
ORACLE_KWARGS = {"scenario": "random-2pct", "hydro_perturbation": 0.3, "privileged_obs": True}
RATE = [{"auv_env.sb3_wrappers.VecIncrementalAction": {"max_step": 0.1}}]
#: a trained gate's scale: entries of their own size and sign, one nearly closed
GATE = [0.8, -1.2, 0.3, 1.0, -0.6, 0.9, 0.05, 1.4]
#: a small run: 16 envs x 32 steps per iteration
TINY = dict(embed=(8,), hidden=(32,), n_envs=16, n_steps=32, n_epochs=2, batch_size=128)


def _privileged_observations(n_episodes: int = 6, steps: int = 20) -> np.ndarray:
    env = gym.make(ENV_ID, **ORACLE_KWARGS)
    rng = np.random.default_rng(1)
    rows = []
    for seed in range(n_episodes):
        obs, _ = env.reset(seed=seed)
        for _ in range(steps):
            rows.append(obs)
            obs, *_ = env.step(rng.uniform(-1, 1, 3).astype(np.float32))
    return np.array(rows)


def _write_teacher(folder: Path, gate=GATE, models: list | None = None) -> Path:
    """An untrained PPO teacher with a gated PrivilegedEncoder: weights of a trained net's scale,
    its gate opened to ``gate`` (None: no gate), observation statistics of real episodes, saved
    as a shipped agent (safe files and metadata.json); ``models`` receives (model, venv)."""
    venv = VecNormalize(make_vec_env(ENV_ID, n_envs=1, seed=0, env_kwargs=ORACLE_KWARGS))
    model = sb3.PPO(
        "MlpPolicy",
        venv,
        device="cpu",
        seed=0,
        use_sde=True,
        policy_kwargs=dict(
            squash_output=True,
            features_extractor_class=PrivilegedEncoder,
            features_extractor_kwargs=dict(latent_dim=8, hidden=[16], gated=gate is not None),
            net_arch=dict(pi=[32, 32], vf=[16]),
        ),
    )
    gen = torch.Generator().manual_seed(0)
    with torch.no_grad():
        for p in model.policy.parameters():
            scale = 1.5 / np.sqrt(p.shape[1]) if p.ndim == 2 else 0.1
            p.copy_(torch.randn(p.shape, generator=gen) * scale)
        # a latent with a part common to every vehicle (the encoder's output bias), which even
        # a tiny distillation run learns, and a part of each vehicle's own
        last = model.policy.features_extractor.encoder[-2]
        last.weight.mul_(0.5)
        last.bias.fill_(1.0)
        if gate is not None:
            model.policy.features_extractor.gate.copy_(torch.tensor(gate))
    raw = _privileged_observations()
    venv.obs_rms.mean, venv.obs_rms.var = raw.mean(axis=0), raw.var(axis=0) + 1e-3
    venv.training = False
    export_sb3(model, venv, action_transform="incremental", max_step=0.1).save(folder)
    meta = {
        "agent": "ppo_oracle",
        "algo": "ppo",
        "shipped_seed": 0,
        "hyperparameters": {"env_kwargs": ORACLE_KWARGS, "vec_env_wrapper": RATE},
    }
    (folder / "metadata.json").write_text(json.dumps(meta), encoding="utf-8")
    if models is not None:
        models.append((model, venv))
    return folder


@pytest.fixture(scope="module")
def teacher_dir(tmp_path_factory) -> Path:
    return _write_teacher(tmp_path_factory.mktemp("teacher") / "ppo_oracle")


def _student(teacher_dir: Path, seed: int = 0, **kwargs) -> RMAStudent:
    teacher = load_teacher(teacher_dir)
    torch.manual_seed(seed)
    module = AdaptationModule(teacher.sensor_dim, teacher.latent_dim, **kwargs)
    return RMAStudent(teacher, module)


# ---------------------------------------------------------------------- arguments and shapes
def test_the_default_history_is_at_least_5_s():
    dt = gym.make(ENV_ID).unwrapped.control_dt
    assert DEFAULT_HISTORY == MIN_HISTORY == 50 and MIN_HISTORY * dt >= 5.0 - 1e-9
    assert AdaptationModule().history * dt >= 5.0 - 1e-9
    assert DistillSettings().history * dt >= 5.0 - 1e-9
    entry = yaml.safe_load((ROOT / "hyperparams" / "ppo_rma.yml").read_text())[ENV_ID]
    settings = DistillSettings.from_entry(entry)
    assert settings.history * dt >= 5.0 - 1e-9 and settings.teacher == "agents/ppo_oracle"
    assert resolve_agent_path(settings.teacher) == agents_dir() / "ppo_oracle"


def test_adaptation_module_shapes_and_argument_errors():
    module = AdaptationModule(obs_dim=18, latent_dim=8, history=60, embed=(4,), hidden=(16, 8))
    flat = torch.randn(5, 60 * 18)
    out = module(flat)
    assert out.shape == (5, 8) and torch.all(out.abs() < 1)
    assert torch.equal(module(flat.reshape(5, 60, 18)), out)
    plain = AdaptationModule(history=50, embed=(), hidden=(8,), latent_activation="identity")
    assert plain(torch.randn(2, 900)).shape == (2, 8) and len(plain.step) == 0
    with pytest.raises(ValueError, match=r"history must have shape \(n, 1080\) or \(n, 60, 18\)"):
        module(torch.randn(5, 900))
    with pytest.raises(ValueError, match=r"got \(1080,\)"):
        module(torch.randn(1080))
    cases = [
        (dict(history=49), r"history must be an integer >= 50 \(5 s.*got 49"),
        (dict(history=50.0), "history must be an integer >= 50"),
        (dict(obs_dim=0), "obs_dim must be an integer >= 1, got 0"),
        (dict(latent_dim=True), "latent_dim must be an integer >= 1, got True"),
        (dict(embed=[0]), r"embed must be a possibly empty list of integer widths >= 1, got \[0\]"),
        (dict(hidden=()), r"hidden must be a non-empty list .*got \(\)"),
        (dict(activation="sigmoid"), "activation='sigmoid' is not known; allowed:"),
        (dict(latent_activation="exp"), "latent_activation='exp' is not known"),
    ]
    for kwargs, message in cases:
        with pytest.raises(ValueError, match=message):
            AdaptationModule(**kwargs)


def test_distill_settings_reject_what_they_cannot_run():
    assert DistillSettings(learning_rate="lin_1e-3").learning_rate_at(0.25) == pytest.approx(2.5e-4)
    assert DistillSettings(learning_rate=1e-3).learning_rate_at(0.25) == 1e-3
    assert DistillSettings.from_entry({"distill": "rma", "n_timesteps": 2.4e6}).n_timesteps == (
        2_400_000
    )
    cases = [
        ({"history": 10}, "history must be an integer >= 50"),
        ({"n_envs": 0}, "n_envs must be an integer >= 1, got 0"),
        ({"keep_rollouts": 1.5}, "keep_rollouts must be an integer >= 1"),
        ({"learning_rate": "lin_x"}, "learning_rate must be a number > 0 or 'lin_"),
        ({"learning_rate": -1.0}, "learning_rate must be a number > 0"),
        ({"n_timesteps": 2.5}, "n_timesteps must be an integer >= 1, got 2.5"),
        ({"hidden": []}, "hidden must be a non-empty list"),
        ({"teacher_seed": -1}, "teacher_seed must be an integer >= 0"),
        ({"teacher_seed": "mine"}, "teacher_seed must be an integer >= 0, null or 'own'"),
        ({"gamma": 0.99}, r"distillation settings \['gamma'\] are not known; allowed: \['teacher'"),
    ]
    for entry, message in cases:
        with pytest.raises(ValueError, match=message):
            DistillSettings.from_entry(entry)


def test_a_teacher_must_be_privileged_and_its_files_must_agree(teacher_dir, tmp_path):
    teacher = load_teacher(teacher_dir)
    assert teacher.sensor_dim == 18 and teacher.latent_dim == 8 and teacher.seed == 0
    np.testing.assert_allclose(teacher.gate, GATE, rtol=1e-6)  # recorded by export_sb3
    np.testing.assert_allclose(teacher.target_weights, np.square(GATE), rtol=1e-6)
    assert teacher.student_env_kwargs == {"scenario": "random-2pct", "hydro_perturbation": 0.3}
    with pytest.raises(ValueError, match="not a privileged teacher"):
        load_teacher(agents_dir() / "ppo")  # a shipped agent without an encoder
    with pytest.raises(FileNotFoundError, match="neither metadata.json"):
        load_teacher(tmp_path / "nothing")
    with pytest.raises(FileNotFoundError, match=r"no seeds/seed3/policy.json; it has \[\]"):
        load_teacher(teacher_dir, seed=3)
    wrong = tmp_path / "wrong"
    wrong.mkdir()
    for name in ("policy.json", "policy.npz"):
        (wrong / name).write_bytes((teacher_dir / name).read_bytes())
    meta = json.loads((teacher_dir / "metadata.json").read_text())
    meta["hyperparameters"]["vec_env_wrapper"] = []
    (wrong / "metadata.json").write_text(json.dumps(meta))
    with pytest.raises(ValueError, match="action transform .* is not its hyperparameters'"):
        load_teacher(wrong)
    meta["hyperparameters"] = {"env_kwargs": {"scenario": "random-2pct"}, "vec_env_wrapper": RATE}
    (wrong / "metadata.json").write_text(json.dumps(meta))
    with pytest.raises(ValueError, match="privileged_obs=True"):
        load_teacher(wrong)
    module = AdaptationModule(latent_dim=4)
    with pytest.raises(ValueError, match="gives 4; the teacher has 18 sensor entries and a latent"):
        RMAStudent(teacher, module)


def test_the_target_is_the_teachers_gated_latent(tmp_path):
    """The regression target from the safe files is the latent of the teacher's own torch
    encoder on its normalised privileged entries: g * Teacher.latent is the gated latent the
    SB3 features extractor hands its policy head, and the loss weights are g^2."""
    models: list = []
    teacher = load_teacher(_write_teacher(tmp_path / "teacher", models=models))
    (model, venv), raw = models[0], _privileged_observations(n_episodes=4, steps=5)
    normalised = torch.as_tensor(venv.normalize_obs(raw.astype(np.float32)))
    with torch.no_grad():
        features = model.policy.pi_features_extractor(normalised).numpy()
    np.testing.assert_allclose(features[:, :18], normalised[:, :18].numpy(), atol=1e-6)
    np.testing.assert_allclose(teacher.gate * teacher.latent(raw), features[:, 18:], atol=1e-5)
    assert np.std(teacher.latent(raw), axis=0).min() > 1e-3  # it varies with the vehicle


def test_a_teacher_file_without_its_gate_is_taken_as_ungated(tmp_path):
    teacher = load_teacher(_write_teacher(tmp_path / "ungated", gate=None))
    assert teacher.gate is None and np.array_equal(teacher.target_weights, np.ones(8))
    assert "does not record a gate" in teacher.record()["target"]


# ---------------------------------------------------------------------- numpy against torch
def _sensor_episodes(n_envs: int, steps: int, seed: int) -> np.ndarray:
    """Raw sensor observations (steps, n_envs, 18) of randomised episodes under random fins."""
    env = gym.make_vec(ENV_ID, num_envs=n_envs, scenario="random-2pct", hydro_perturbation=0.3)
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    rows = []
    for _ in range(steps):
        rows.append(obs)
        obs, *_ = env.step(rng.uniform(-1, 1, (n_envs, 3)).astype(np.float32))
    env.close()
    return np.array(rows)


def test_the_numpy_student_is_the_torch_student_through_history_and_resets(teacher_dir, tmp_path):
    """The safe file's forward pass (format version 2) gives the torch student's actions and
    history within 1e-5 over 130 steps of 3 envs, longer than the history, with episode starts
    at different steps in different envs (the history is zeroed there), after a save and load;
    its latent is the module's."""
    student = _student(teacher_dir, seed=1, history=60, embed=(8,), hidden=(32, 16))
    student.to_numpy().save(tmp_path)
    spec = json.loads((tmp_path / "policy.json").read_text())
    assert spec["format_version"] == FORMAT_VERSION == 2 and spec["frame_stack"] == 60
    assert [len(spec["adaptation"][k]) for k in ("step_layers", "layers")] == [1, 3]
    policy = load_policy_file(tmp_path)
    assert policy.obs_dim == 18 and policy.chain.input_dim == 60 * 18
    raw = _sensor_episodes(3, 130, seed=4)
    starts = np.zeros((130, 3), dtype=bool)
    starts[0] = True
    starts[40, 1] = starts[75, [0, 2]] = starts[110, 1] = True
    ours = theirs = None
    actions = []
    for t in range(130):
        a_np, ours = policy.predict(raw[t], state=ours, episode_start=starts[t])
        a_torch, theirs = student.predict(raw[t], state=theirs, episode_start=starts[t])
        np.testing.assert_allclose(a_np, a_torch, atol=1e-5, rtol=0)
        np.testing.assert_allclose(ours, theirs, atol=1e-12, rtol=0)
        actions.append(a_np)
    assert np.std(actions) > 0.02  # the actions move: the comparison is not of constants
    # env 1 restarted at step 110: 20 observations of its episode, zeros before them
    assert np.all(ours[1, : -20 * 18] == 0) and np.any(ours[1, -20 * 18 : -19 * 18] != 0)
    np.testing.assert_allclose(ours[:, -18:], policy.chain.normalize(raw[-1]), atol=1e-12)
    with torch.no_grad():
        expected = student.adaptation(torch.as_tensor(ours, dtype=torch.float32)).numpy()
    np.testing.assert_allclose(policy.adapted_latent(ours), expected, atol=1e-5, rtol=0)
    # one observation at a time (the benchmark's single env) is the batch's first row
    a_one, state_one = policy.predict(raw[0, 0], episode_start=np.array([True]))
    np.testing.assert_allclose(a_one, policy.predict(raw[0, :1])[0][0], atol=1e-12)
    assert a_one.shape == (3,) and state_one.shape == (1, 60 * 18)
    with pytest.raises(ValueError, match=r"state must have shape \(3, 1080\)"):
        policy.predict(raw[0], state=np.zeros((3, 900)))
    with pytest.raises(ValueError, match=r"observation must have shape \(18,\)"):
        policy.predict(np.zeros((3, 79)))
    with pytest.raises(ValueError, match=r"state must have shape \(n, 1080\)"):
        policy.adapted_latent(np.zeros((3, 18)))
    with pytest.raises(ValueError, match="deterministic=False"):
        student.predict(raw[0], deterministic=False)
    assert RLPolicy.load("ppo", tmp_path).policy.adaptation is not None


def test_a_student_file_loads_without_torch(teacher_dir, tmp_path):
    _student(teacher_dir).to_numpy().save(tmp_path)
    code = f"""
import sys
import numpy as np
from auv_env.rl import RLPolicy
policy = RLPolicy.load("ppo", {str(tmp_path)!r})
action, state = policy.predict(np.zeros(18), episode_start=np.array([True]))
assert action.shape == (3,) and state.shape == (1, 900), state.shape
bad = [m for m in ("torch", "stable_baselines3") if m in sys.modules]
assert not bad, bad
print("ok")
"""
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.strip().endswith("ok")


# ---------------------------------------------------------------------- the format
def _layer(rng, n_out: int, n_in: int) -> Layer:
    return Layer(rng.normal(size=(n_out, n_in)), rng.normal(size=n_out), "tanh")


def test_the_format_checks_an_adaptation_module(tmp_path):
    rng = np.random.default_rng(0)
    head = [_layer(rng, 8, 18 + 4), _layer(rng, 3, 8)]
    good = Adaptation((_layer(rng, 5, 18),), (_layer(rng, 6, 50 * 5), _layer(rng, 4, 6)))
    policy = NumpyPolicy(head, None, None, frame_stack=50, adaptation=good)
    assert policy.obs_dim == 18 and policy.chain.input_dim == 900
    cases = [
        (dict(frame_stack=0, adaptation=good), "frame_stack must be >= 2, got 0"),
        (dict(frame_stack=40, adaptation=good), "adaptation layer 0 takes 250 values; the history"),
        (
            dict(frame_stack=50, adaptation=Adaptation((_layer(rng, 5, 17),), good.layers)),
            "adaptation step layer 0 takes 17 values; the observation has 18",
        ),
        (
            dict(frame_stack=50, adaptation=Adaptation(good.step_layers, (_layer(rng, 6, 250),))),
            "adaptation step layer 0 takes 18 values; the observation has 16 .*less the latent 6",
        ),
        (
            dict(frame_stack=50, adaptation=Adaptation(good.step_layers, ())),
            "at least one dense layer",
        ),
        (
            dict(frame_stack=50, adaptation=good, encoder=[_layer(rng, 4, 10)]),
            "an encoder of privileged entries is for a feed-forward actor without a frame stack",
        ),
        (dict(encoder_gate=np.ones(4)), "a gate needs an encoder"),
    ]
    for kwargs, message in cases:
        with pytest.raises(PolicyFileError, match=message):
            NumpyPolicy(head, None, None, **kwargs)
    policy.save(tmp_path)
    path = tmp_path / "policy.json"
    spec = json.loads(path.read_text())
    spec["format_version"] = 1  # a version-1 reader knows no adaptation module
    path.write_text(json.dumps(spec))
    with pytest.raises(PolicyFileError, match="adaptation module needs format_version 2"):
        load_policy_file(tmp_path)
    spec["format_version"] = 3
    path.write_text(json.dumps(spec))
    with pytest.raises(PolicyFileError, match="format_version=3, this package reads 1 and 2"):
        load_policy_file(tmp_path)


def test_the_agents_shipped_before_version_2_still_load_and_act_alike(tmp_path):
    """Every shipped agent's files load: those without an adaptation module are version 1 and,
    saved again by this package, stay version 1 without the version-2 entry (and with a gate
    only where they had one); the RMA student's are version 2 and stay so; each gives the same
    actions (state included) as loaded; the earliest form of the file (no ``lstm`` or
    ``encoder`` entry) loads too."""
    folders = sorted(p.parent for p in agents_dir().glob("*/policy.json"))
    assert folders, "no shipped agents"
    students = [
        f.name for f in folders if "adaptation" in json.loads((f / "policy.json").read_text())
    ]
    assert students == ["ppo_rma"]
    rng = np.random.default_rng(0)
    for folder in folders:
        spec = json.loads((folder / "policy.json").read_text())
        version = 2 if folder.name in students else 1
        assert spec["format_version"] == version
        policy = load_policy_file(folder)
        again_dir = tmp_path / folder.name
        policy.save(again_dir)
        again_spec = json.loads((again_dir / "policy.json").read_text())
        assert again_spec["format_version"] == version
        assert ("adaptation" in again_spec) == (version == 2)
        # a gate (the shipped oracle's encoder) is kept, and none is added where there was none
        assert again_spec.get("encoder_gate") == spec.get("encoder_gate")
        again = load_policy_file(again_dir)
        obs = rng.normal(scale=0.5, size=(60, 4, policy.obs_dim))
        s1 = s2 = None
        for t in range(60):
            start = np.array([t == 0, t == 0, t in (0, 30), t == 0])
            a1, s1 = policy.predict(obs[t], state=s1, episode_start=start)
            a2, s2 = again.predict(obs[t], state=s2, episode_start=start)
            np.testing.assert_array_equal(a1, a2)
    oldest = tmp_path / "oldest"
    oldest.mkdir()
    source = agents_dir() / "ppo"
    (oldest / "policy.npz").write_bytes((source / "policy.npz").read_bytes())
    spec = json.loads((source / "policy.json").read_text())
    spec.pop("lstm", None)
    spec.pop("encoder", None)
    (oldest / "policy.json").write_text(json.dumps(spec))
    x = rng.normal(size=(5, 18))
    np.testing.assert_array_equal(
        load_policy_file(oldest).predict(x)[0], load_policy_file(source).predict(x)[0]
    )


# ---------------------------------------------------------------------- distillation
def test_distillation_lowers_the_heldout_latent_error(teacher_dir):
    """A tiny DAgger run (16 envs x 32 steps x 4 iterations, 5 s episodes) lowers the latent
    error on held-out episodes of the teacher's distribution to less than half the same module's
    untrained error, and records one loss-curve row per iteration. So small a run learns the
    part of the latent common to every vehicle; inferring each vehicle's own part takes a real
    budget. (The targets themselves: test_the_target_is_the_teachers_gated_latent.)"""
    teacher = load_teacher(teacher_dir)
    settings = DistillSettings(**TINY, learning_rate=1e-3, teacher=str(teacher_dir))
    distillation = Distillation(teacher, settings, seed=0, env_overrides={"max_episode_steps": 50})
    seeds = list(range(20_000, 20_008))
    before = heldout_latent_error(distillation.student, teacher, seeds, duration_s=5.0)
    distillation.learn(2048)
    distillation.close()
    after = heldout_latent_error(distillation.student, teacher, seeds, duration_s=5.0)
    assert after["latent_mse"] < 0.5 * before["latent_mse"], (before, after)
    assert after["latent_mse_ungated"] < 0.5 * before["latent_mse_ungated"]
    curve = distillation.loss_curve
    assert [row["timesteps"] for row in curve] == [512, 1024, 1536, 2048]
    assert curve[-1]["rollout_mse"] < 0.5 * curve[0]["rollout_mse"]
    assert sum(row["episodes_ended"] for row in curve) >= 16 * 2  # the histories restart
    assert distillation.num_timesteps == 2048


def test_distillation_is_reproducible(teacher_dir):
    teacher = load_teacher(teacher_dir)
    settings = DistillSettings(**TINY, keep_rollouts=2)

    def run(seed: int) -> tuple[list, np.ndarray]:
        distillation = Distillation(teacher, settings, seed=seed)
        distillation.learn(1024)
        distillation.close()
        weights = torch.cat([p.detach().flatten() for p in distillation.module.parameters()])
        return distillation.loss_curve, weights.numpy()

    curve, weights = run(3)
    again_curve, again_weights = run(3)
    assert len(curve) == 2 and curve == again_curve and np.array_equal(weights, again_weights)
    other_curve, _ = run(4)
    assert other_curve != curve


# ---------------------------------------------------------------------- the command line
@pytest.mark.filterwarnings("ignore:You have specified a mini-batch size")
def test_train_rl_distils_a_student_and_ships_it(teacher_dir, tmp_path):
    """``train_rl.py --train --agent ppo_rma`` with hyperparams/ppo_rma.yml (its teacher
    pointed at a tiny one): the run folder and record the other agents write, the loss curve,
    the held-out latent error, and --ship-to picking the seed on the adaptive tuning
    episodes."""
    from auv_bench import training
    from auv_bench.protocol import ADAPTIVE_TUNING_EPISODES

    hyperparams = tmp_path / "hyperparams"
    hyperparams.mkdir()
    entry = yaml.safe_load((ROOT / "hyperparams" / "ppo_rma.yml").read_text())
    # the tiny teacher is one shipped policy, without seeds/ (teacher_seed: own is tested below)
    entry[ENV_ID].update(teacher=str(teacher_dir), teacher_seed=None)
    (hyperparams / "ppo_rma.yml").write_text(yaml.safe_dump(entry))
    runs, folder = tmp_path / "runs", tmp_path / "agents" / "ppo_rma"
    argv = ["--train", "--agent", "ppo_rma", "--seeds", "0", "--timesteps", "512"]
    argv += ["--n-envs", "2", "--eval-freq", "256", "--checkpoint-freq", "512"]
    argv += ["--eval-seeds", "20000", "--report-seeds", "10000", "--tuning-duration-s", "10"]
    argv += ["--run-dir", str(runs), "--hyperparams", str(hyperparams), "--ship-to", str(folder)]
    assert training.main(argv) == 0
    run = runs / "ppo_rma" / "seed0"
    record = json.loads((run / "record.json").read_text())
    assert record["algo"] == "ppo" and record["timesteps"] == 512 and record["n_envs"] == 2
    assert record["hyperparameters"]["env_kwargs"] == {
        "scenario": "random-2pct",
        "hydro_perturbation": 0.3,
    }
    sha = json.loads((teacher_dir / "policy.json").read_text())["weights_sha256"]
    assert record["hyperparameters"]["teacher_weights_sha256"] == sha
    rows = record["eval_history"]
    assert [r["timesteps"] for r in rows] == [512]
    assert {"mean_reward", "tuning_score", "latent_mse"} <= set(rows[0])
    assert record["selected_model"]["which"] == "best"
    distilled = record["distillation"]
    assert distilled["method"] == "rma" and distilled["teacher"]["seed"] == 0
    assert [r["timesteps"] for r in distilled["loss_curve"]] == [512]
    assert np.isfinite(distilled["heldout"]["latent_mse"])
    for sub in ("best", "final", "checkpoints/student_512_steps"):
        assert load_policy_file(run / sub).adaptation is not None, sub
    assert any((run / "tb").iterdir())
    meta = json.loads((folder / "metadata.json").read_text())
    assert meta["algo"] == "ppo" and meta["shipped_seed"] == 0
    assert meta["selection_episodes"] == ADAPTIVE_TUNING_EPISODES.as_dict()
    (summary,) = meta["training_seeds"]
    assert summary["distillation"]["loss_curve"] == distilled["loss_curve"]
    assert summary["plateau"] == training.plateau(rows, 512)
    assert RLPolicy.load("ppo", folder).policy.adaptation is not None
    with pytest.raises(ValueError, match="--vec batched"):
        training.main([*argv[:-2], "--vec", "dummy"])


def test_teacher_seed_own_needs_a_shipped_teacher_and_says_so(teacher_dir, tmp_path):
    """``teacher_seed: own`` takes student seed k's teacher from the teacher folder's
    ``seeds/seed<k>/``: a teacher given as one seed's run folder (record.json and its kept
    model) has none, and the error names the option, the folder and what to give instead;
    without ``own`` that run folder teaches every student seed."""
    import shutil

    run = tmp_path / "runs" / "ppo_oracle" / "seed0"
    shutil.copytree(teacher_dir, run / "best", ignore=shutil.ignore_patterns("metadata.json"))
    meta = json.loads((teacher_dir / "metadata.json").read_text())
    record = {
        "seed": 0,
        "selected_model": {"which": "best"},
        "hyperparameters": meta["hyperparameters"],
    }
    (run / "record.json").write_text(json.dumps(record))
    with pytest.raises(
        ValueError, match=r"teacher_seed 'own' needs a shipped teacher folder"
    ) as err:
        DistillSettings(teacher=str(run), teacher_seed="own").teacher_for(1)
    assert str(run) in str(err.value) and "teacher_seed null" in str(err.value)
    from_run = DistillSettings(teacher=str(run)).teacher_for(3)
    assert from_run.seed == 0 and from_run.source == str(run / "best")
    shipped = DistillSettings(teacher=str(teacher_dir), teacher_seed=None).teacher_for(3)
    assert shipped.weights_sha256 == from_run.weights_sha256


@pytest.mark.filterwarnings("ignore:You have specified a mini-batch size")
def test_with_teacher_seed_own_each_student_seed_learns_from_the_teacher_seed_of_its_number(
    tmp_path,
):
    """``teacher_seed: own``: student seed k is distilled from the teacher's seed k (so that the
    student's seeds are as independent as the teacher's, not students of one teacher seed), and
    its record keeps every teacher seed's checksum (the same for all its seeds, as --add-to
    compares)."""
    import shutil

    from auv_bench import training

    assert DistillSettings(teacher_seed="own").teacher_seed_for(3) == 3
    assert DistillSettings(teacher_seed=2).teacher_seed_for(3) == 2
    assert DistillSettings().teacher_seed_for(3) is None
    teacher = tmp_path / "agents" / "ppo_oracle"
    for k, gate in ((0, GATE), (1, [-g for g in GATE])):  # two teacher seeds that differ
        _write_teacher(tmp_path / f"teacher{k}", gate=gate)
        shutil.copytree(tmp_path / f"teacher{k}", teacher / "seeds" / f"seed{k}")
    shutil.copytree(tmp_path / "teacher0", teacher / "seeds" / "seed2")  # a third, as seed 0
    for name in ("policy.json", "policy.npz", "metadata.json"):
        shutil.copyfile(tmp_path / "teacher0" / name, teacher / name)
    meta = json.loads((teacher / "metadata.json").read_text())
    meta["training_seeds"] = [{"seed": 0}, {"seed": 1}, {"seed": 2}]
    (teacher / "metadata.json").write_text(json.dumps(meta))
    sha = {
        str(k): json.loads((tmp_path / f"teacher{k % 2}" / "policy.json").read_text())[
            "weights_sha256"
        ]
        for k in (0, 1, 2)
    }
    assert sha["0"] != sha["1"]
    hyperparams = tmp_path / "hyperparams"
    hyperparams.mkdir()
    entry = yaml.safe_load((ROOT / "hyperparams" / "ppo_rma.yml").read_text())
    entry[ENV_ID].update(teacher=str(teacher), teacher_seed="own")
    (hyperparams / "ppo_rma.yml").write_text(yaml.safe_dump(entry))
    runs = tmp_path / "runs"
    argv = ["--train", "--agent", "ppo_rma", "--seeds", "1", "--timesteps", "512"]
    argv += ["--n-envs", "2", "--eval-freq", "512", "--checkpoint-freq", "512"]
    argv += ["--eval-seeds", "20000", "--report-seeds", "10000", "--tuning-duration-s", "10"]
    argv += ["--run-dir", str(runs), "--hyperparams", str(hyperparams)]
    assert training.main(argv) == 0
    record = json.loads((runs / "ppo_rma" / "seed1" / "record.json").read_text())
    assert record["distillation"]["teacher"]["seed"] == 1
    assert record["distillation"]["teacher"]["weights_sha256"] == sha["1"]
    assert record["hyperparameters"]["teacher_weights_sha256"] == sha

    # --add-to: seed 0, distilled in another run from the same teacher, joins the shipped seed 1
    shipped = tmp_path / "shipped"
    assert training.main(["--agent", "ppo_rma", "--ship-from", str(runs / "ppo_rma"),
                          "--ship-to", str(shipped), "--hyperparams", str(hyperparams)]) == 0  # fmt: skip
    more = [*argv[:4], "0", *argv[5:]]
    more[more.index("--run-dir") + 1] = str(tmp_path / "runs0")
    assert training.main([*more, "--add-to", str(shipped)]) == 0
    meta = json.loads((shipped / "metadata.json").read_text())
    assert sorted(s["seed"] for s in meta["training_seeds"]) == [0, 1]
    taught = {s["seed"]: s["distillation"]["teacher"]["seed"] for s in meta["training_seeds"]}
    assert taught == {0: 0, 1: 1}
    # a student of the teacher after its seed 2 changed (so its checksums differ) is refused
    for name in ("policy.json", "policy.npz"):
        shutil.copyfile(tmp_path / "teacher1" / name, teacher / "seeds" / "seed2" / name)
    other = [*argv[:4], "2", *argv[5:]]
    other[other.index("--run-dir") + 1] = str(tmp_path / "runs2")
    with pytest.raises(SystemExit, match="seed 2 was trained with other hyperparameters"):
        training.main([*other, "--add-to", str(shipped)])
    changed = json.loads((tmp_path / "runs2" / "ppo_rma" / "seed2" / "record.json").read_text())
    assert changed["hyperparameters"]["teacher_weights_sha256"] == {**sha, "2": sha["1"]}
