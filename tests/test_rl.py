"""RL side: zoo hyperparameter files, training-reward shaping, shipped agents, raw-obs policy."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import auv_env
from auv_env.rl import (
    LinearSchedule,
    RLPolicy,
    SB3Policy,
    TrackingRewardShaping,
    ZeroPolicy,
    evaluate_returns_batched,
    evaluate_tracking,
    load_hyperparams,
    load_metadata,
    make_env_wrapper,
    parse_zoo_expression,
    zoo_to_sb3,
)
from auv_env.task.observation import PRIVILEGED_NAMES

torch = pytest.importorskip("torch")
sb3 = pytest.importorskip("stable_baselines3")
from stable_baselines3.common.env_util import make_vec_env  # noqa: E402
from stable_baselines3.common.evaluation import evaluate_policy  # noqa: E402
from stable_baselines3.common.vec_env import VecNormalize  # noqa: E402

from auv_env.rl.encoder import PrivilegedEncoder  # noqa: E402

torch.set_num_threads(1)
ROOT = Path(__file__).resolve().parents[1]
HYPERPARAMS = ROOT / "hyperparams"
AGENTS = ROOT / "agents"
ALGOS = ("ppo", "sac")
#: shipped agents: name -> algorithm (hyperparams/<name>.yml)
AGENT_NAMES = {"ppo": "ppo", "sac": "sac", "ppo_history": "ppo", "ppo_oracle": "ppo"}
#: every shipped agent and its algorithm: the zoo-file agents and the RMA student (a
#: distillation whose file is not a zoo entry, with its teacher's algorithm)
SHIPPED = {**AGENT_NAMES, "ppo_rma": "ppo"}
ENV_ID = auv_env.ENV_ID


def _seen(meta: dict) -> dict | None:
    """The observation arguments a shipped agent trained with (the oracle's privileged_obs)."""
    from auv_bench.controllers import agent_observation_kwargs

    return agent_observation_kwargs(meta) or None


def _shipped(name: str) -> Path:
    directory = AGENTS / name
    if not (directory / "policy.json").is_file():
        pytest.skip(f"no shipped agent in agents/{name} yet (scripts/train_rl.py --ship-to)")
    return directory


# ---------------------------------------------------------------------- zoo strings
def test_parse_zoo_expression_literals_and_dict_calls():
    value = parse_zoo_expression("dict(log_std_init=-1.0, net_arch=dict(pi=[64, 64], vf=[32]))")
    assert value == {"log_std_init": -1.0, "net_arch": {"pi": [64, 64], "vf": [32]}}
    assert parse_zoo_expression("{'norm_obs': True, 'norm_reward': False}") == {
        "norm_obs": True,
        "norm_reward": False,
    }
    assert parse_zoo_expression("(1, 'step')") == (1, "step")


def test_parse_zoo_expression_resolves_activations_only():
    assert parse_zoo_expression("dict(activation_fn=nn.Tanh)")["activation_fn"] is torch.nn.Tanh
    assert parse_zoo_expression("th.nn.ReLU") is torch.nn.ReLU


def test_parse_zoo_expression_resolves_the_privileged_encoder():
    """The teacher's features extractor is the one class name a yml may give besides the
    activations; a neighbouring name of the package is still code, and refused."""
    value = parse_zoo_expression(
        "dict(features_extractor_class=auv_env.rl.PrivilegedEncoder, "
        "features_extractor_kwargs=dict(latent_dim=8, hidden=[64]))"
    )
    assert value["features_extractor_class"] is PrivilegedEncoder
    assert value["features_extractor_kwargs"] == {"latent_dim": 8, "hidden": [64]}
    import auv_env.rl

    assert auv_env.rl.PrivilegedEncoder is PrivilegedEncoder
    with pytest.raises(ValueError, match="'auv_env.rl.RLPolicy' is not an allowed"):
        parse_zoo_expression("auv_env.rl.RLPolicy")


@pytest.mark.parametrize(
    "text",
    [
        "__import__('os').system('true')",
        "dict(**x)",
        "nn.Module",
        "os.system",
        "[1, 2][0]",
        "lambda: 1",
        "dict(a=open('f'))",
        "not an expression (",
    ],
)
def test_parse_zoo_expression_rejects_code(text):
    with pytest.raises(ValueError, match="hyperparameter string"):
        parse_zoo_expression(text)


def test_linear_schedule_is_the_zoo_one():
    config = zoo_to_sb3(
        {
            "n_envs": 1,
            "n_timesteps": 10,
            "policy": "MlpPolicy",
            "learning_rate": "lin_3e-4",
            "clip_range": "lin_0.2",
        }
    )
    assert isinstance(config.algo_kwargs["learning_rate"], LinearSchedule)
    for progress in (1.0, 0.5, 0.0):
        assert config.algo_kwargs["learning_rate"](progress) == pytest.approx(3e-4 * progress)
        assert config.algo_kwargs["clip_range"](progress) == pytest.approx(0.2 * progress)


def test_zoo_to_sb3_normalize_forms_and_errors():
    base = {"n_envs": 2, "n_timesteps": "1e3", "policy": "MlpPolicy", "gamma": 0.98}
    assert zoo_to_sb3({**base, "normalize": True}).normalize == {
        "norm_obs": True,
        "norm_reward": True,
        "gamma": 0.98,
    }
    assert zoo_to_sb3({**base, "normalize": False}).normalize == {}
    assert zoo_to_sb3(base).n_timesteps == 1000
    with pytest.raises(ValueError, match="missing 'policy'"):
        zoo_to_sb3({"n_envs": 1, "n_timesteps": 10})
    with pytest.raises(ValueError, match="not supported"):
        zoo_to_sb3({**base, "callback": "my.Callback"})
    with pytest.raises(ValueError, match="not allowed"):
        zoo_to_sb3({**base, "env_wrapper": "gymnasium.wrappers.ClipAction"})
    with pytest.raises(ValueError, match="vec_env_wrapper 'os.system' is not allowed"):
        zoo_to_sb3({**base, "vec_env_wrapper": "os.system"})
    with pytest.raises(ValueError, match="frame_stack must be an integer >= 0"):
        zoo_to_sb3({**base, "frame_stack": -2})
    assert zoo_to_sb3({**base, "frame_stack": 4}).frame_stack == 4


# ---------------------------------------------------------------------- yml files
def test_plateau_is_flat_both_ways():
    """A seed is flat when its evaluation return changed by less than 2 % over the last 20 %
    of its budget, up or down: a curve that falls by 3.4 % is not flat."""
    plateau = _script().plateau

    def history(early, late):
        return [
            {"timesteps": 100, "mean_reward": 500.0},
            {"timesteps": 750, "mean_reward": early},
            {"timesteps": 950, "mean_reward": late},
        ]

    for early, late, flat in [
        (1000, 1015, True),
        (1000, 985, True),
        (1000, 1030, False),
        (1585.37, 1531.99, False),
    ]:
        result = plateau(history(early, late), 1000)
        assert result["flat"] is flat, (early, late, result)
        assert result["relative_improvement"] == pytest.approx((late - early) / early, abs=1e-4)
    assert plateau(history(1000, 1000)[:2], 1000)["relative_improvement"] is None


# tiny runs: 2 envs x 256 steps is less than ppo.yml's batch of 1024, which SB3 says aloud
@pytest.mark.filterwarnings("ignore:You have specified a mini-batch size")
@pytest.mark.parametrize("name", list(AGENT_NAMES))
def test_yml_parses_and_builds_the_training_chain(name):
    """Each shipped agent's file builds its model on the training script's chain, whose
    observations have the stacked width and whose actions are rate commands where asked."""
    script = _script()
    entry = load_hyperparams(HYPERPARAMS / f"{name}.yml", ENV_ID)
    config = zoo_to_sb3(entry)
    assert config.policy == "MlpPolicy"
    assert config.normalize["norm_obs"] and config.normalize["norm_reward"]
    assert config.normalize["gamma"] == entry["gamma"]
    venv, vec_normalize = script.make_train_env(config, 2, 0, "batched")
    algo = AGENT_NAMES[name]
    model = getattr(sb3, algo.upper())(
        config.policy, venv, device="cpu", seed=0, **config.algo_kwargs
    )
    assert model.gamma == pytest.approx(entry["gamma"])
    net_arch = config.algo_kwargs["policy_kwargs"]["net_arch"]
    hidden = net_arch["pi"] if isinstance(net_arch, dict) else net_arch
    width = 18 + (len(PRIVILEGED_NAMES) if config.env_kwargs.get("privileged_obs") else 0)
    extractor = model.policy.features_extractor or model.policy.actor.features_extractor  # SAC
    if isinstance(extractor, PrivilegedEncoder):  # the privileged entries through the encoder
        assert config.env_kwargs.get("privileged_obs") and config.frame_stack <= 1
        encoder = next(m for m in extractor.modules() if isinstance(m, torch.nn.Linear))
        assert encoder.in_features == len(PRIVILEGED_NAMES)
        width = 18 + extractor.features_dim - extractor.sensor_dim  # sensors + latent
    inside = {id(m) for m in extractor.modules()}
    first = next(
        m for m in model.policy.modules() if isinstance(m, torch.nn.Linear) and id(m) not in inside
    )
    assert (first.in_features, first.out_features) == (
        width * max(config.frame_stack, 1),
        hidden[0],
    )
    assert vec_normalize is not None and vec_normalize.norm_obs
    wrappers = [w for w in entry["vec_env_wrapper"] if "VecIncrementalAction" in next(iter(w))]
    assert len(wrappers) == 1  # rate commands, with the file's own step
    assert script.max_step_of(config) == pytest.approx(next(iter(wrappers[0].values()))["max_step"])
    assert 0.0 < script.max_step_of(config) <= 0.2
    venv.close()


@pytest.mark.parametrize("algo", ALGOS)
def test_yml_without_the_env_id_is_an_error(algo):
    with pytest.raises(ValueError, match="no entry env_id='Pendulum-v1'"):
        load_hyperparams(HYPERPARAMS / f"{algo}.yml", "Pendulum-v1")


# ---------------------------------------------------------------------- shaping wrapper
SHAPING = {
    "coarse_weight": 0.7,
    "coarse_sigma_rad": 0.4,
    "extra_smoothness": 2.0,
    "extra_effort": 3.0,
}


def test_shaping_adds_exactly_its_terms_and_monitor_sees_the_env_reward():
    """r' - r = c sum_i w_i exp(-|e_i|/sigma_c) - k_s r_smooth - k_e r_effort, step by step;
    the Monitor sits inside the wrapper and records the env reward."""
    plain = gym.make(ENV_ID)
    wrapper = make_env_wrapper([{"auv_env.rl.TrackingRewardShaping": SHAPING}])
    shaped = make_vec_env(ENV_ID, n_envs=1, seed=3, wrapper_class=wrapper)
    shaped.reset()
    plain.reset(seed=3)
    w = np.array([0.2, 0.4, 0.4])  # the env's default axis weights (RewardWeights)
    rng = np.random.default_rng(0)
    for _ in range(30):
        action = rng.uniform(-1, 1, size=3).astype(np.float32)
        _, reward, _, _, info = plain.step(action)
        _, shaped_reward, _, _ = shaped.step(action[None])
        bonus = 0.7 * float(w @ np.exp(-np.abs(info["tracking_error"]) / 0.4))
        expected = reward + bonus - 2.0 * info["reward_smoothness"] - 3.0 * info["reward_effort"]
        assert shaped_reward[0] == pytest.approx(expected, rel=1e-6, abs=1e-6)
    monitor = shaped.envs[0].env
    assert monitor.rewards[-1] == pytest.approx(reward, abs=1e-6)
    shaped.close()


def test_shaping_batch_reward_equals_the_per_env_shaping():
    env = TrackingRewardShaping(gym.make(ENV_ID), **SHAPING)
    rng = np.random.default_rng(1)
    errors, smooth = rng.normal(size=(6, 3)), rng.uniform(0, 0.4, size=6)
    effort, rewards = rng.uniform(0, 0.05, size=6), rng.uniform(-0.1, 1, size=6)
    batch = env.batch_reward(
        rewards, {"tracking_error": errors, "reward_smoothness": smooth, "reward_effort": effort}
    )
    single = [
        r + float(env.shaping(e, s, a))
        for r, e, s, a in zip(rewards, errors, smooth, effort, strict=True)
    ]
    np.testing.assert_allclose(batch, single, rtol=1e-12)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"coarse_weight": -1.0},
        {"coarse_sigma_rad": 0.0},
        {"extra_smoothness": float("nan")},
        {"extra_effort": -2.0},
    ],
)
def test_shaping_rejects_bad_arguments(kwargs):
    with pytest.raises(ValueError, match=next(iter(kwargs))):
        TrackingRewardShaping(gym.make(ENV_ID), **kwargs)


def test_batched_training_env_accepts_the_shaping():
    sb3_vec = pytest.importorskip("auv_env.rl.sb3_vec")
    wrapper = make_env_wrapper([{"auv_env.rl.TrackingRewardShaping": SHAPING}])
    batched = sb3_vec.make_sb3_vec_env(2, seed=3, wrapper_class=wrapper)
    dummy = make_vec_env(ENV_ID, n_envs=2, seed=3, wrapper_class=wrapper)
    np.testing.assert_allclose(batched.reset(), dummy.reset(), atol=1e-6)
    actions = np.random.default_rng(2).uniform(-1, 1, size=(2, 3)).astype(np.float32)
    for _ in range(5):
        _, r_batched, _, _ = batched.step(actions)
        _, r_dummy, _, _ = dummy.step(actions)
        np.testing.assert_allclose(r_batched, r_dummy, rtol=1e-5, atol=1e-6)
    batched.close()
    dummy.close()


# ---------------------------------------------------------------------- smoke training
@pytest.mark.parametrize("algo", ALGOS)
def test_tiny_training_runs(algo):
    venv = VecNormalize(make_vec_env(ENV_ID, n_envs=2, seed=0))
    kwargs = (
        {"n_steps": 64, "batch_size": 64}
        if algo == "ppo"
        else {"learning_starts": 64, "batch_size": 32, "buffer_size": 1_000}
    )
    model = getattr(sb3, algo.upper())("MlpPolicy", venv, device="cpu", seed=0, **kwargs)
    model.learn(256)
    assert model.num_timesteps >= 256
    assert np.all(np.isfinite(venv.obs_rms.mean)) and venv.obs_rms.count > 256
    venv.close()


# ---------------------------------------------------------------------- shipped agents
@pytest.mark.parametrize("name", list(SHIPPED))
def test_shipped_agent_files_and_metadata(name):
    """Safe files only, at least 3 training seeds each with its final held-out evaluation, the
    shipped seed the best of them, and a command that reproduces it."""
    directory = _shipped(name)
    meta = load_metadata(directory)
    assert meta["algo"] == SHIPPED[name] and meta["env_id"] == ENV_ID
    assert {p.name for p in directory.iterdir()} == {
        "policy.json",
        "policy.npz",
        "metadata.json",
        "seeds",
    }
    seeds = meta["training_seeds"]
    for entry in seeds:
        assert (directory / "seeds" / f"seed{entry['seed']}" / "policy.json").is_file()
    assert len(seeds) >= 3 and len({s["seed"] for s in seeds}) == len(seeds)
    for entry in seeds:
        assert entry["timesteps"] > 0 and entry["wall_time_s"] > 0
        assert entry["final_eval"]["episodes"] == len(entry["final_eval"]["seeds"])
        assert entry["eval_history"], entry["seed"]
        assert f"--seeds {entry['seed']}" in entry["command"]
    # shipped: the seed with the best benchmark score on the tuning episodes
    scores = {int(k): v for k, v in meta["selection_scores"].items()}
    assert set(scores) == {s["seed"] for s in seeds}
    assert meta["shipped_seed"] == max(scores, key=scores.get)
    assert f"--agent {name}" in meta["command"]
    assert sum(p.stat().st_size for p in directory.rglob("*") if p.is_file()) < 5e6


@pytest.mark.parametrize("name", list(SHIPPED))
def test_shipped_agent_reproduces_its_recorded_evaluation(name):
    """The held-out mean return in metadata.json is that of the shipped files on all of its
    recorded seeds, raw obs in: the batched evaluation runs every recorded seed at once (about
    the cost of one episode), and the single-env path it stands for agrees on three of them."""
    directory = _shipped(name)
    meta = load_metadata(directory)
    final = next(s for s in meta["training_seeds"] if s["seed"] == meta["shipped_seed"])
    final = final["final_eval"]
    assert len(final["seeds"]) == final["episodes"] >= 3
    policy = RLPolicy.load(meta["algo"], directory)
    returns = evaluate_returns_batched(policy, final["seeds"], env_kwargs=_seen(meta))
    # batch vs one-row network evaluation rounds differently (test_batched_returns_...)
    assert float(np.mean(returns)) == pytest.approx(final["mean_reward"], rel=1e-6)
    assert float(np.std(returns)) == pytest.approx(final["std_reward"], rel=1e-4)
    single = evaluate_tracking(policy, final["seeds"][:3], env_kwargs=_seen(meta)).returns
    assert np.asarray(single) == pytest.approx(returns[:3], rel=1e-6)


@pytest.mark.parametrize("name", list(SHIPPED))
def test_rl_policy_plugs_into_evaluate_policy_on_raw_obs(name):
    directory = _shipped(name)
    meta = load_metadata(directory)
    policy = RLPolicy.load(meta["algo"], directory)
    from stable_baselines3.common.monitor import Monitor

    seen = _seen(meta) or {}  # the oracle observes its privileged entries
    env = Monitor(gym.make(ENV_ID, max_episode_steps=50, **seen))  # a shortened episode (5 s)
    returns, lengths = evaluate_policy(policy, env, n_eval_episodes=1, return_episode_rewards=True)
    assert lengths == [50]
    assert np.isfinite(returns[0]) and -0.15 * 50 <= returns[0] <= 50
    metrics = evaluate_tracking(policy, [7, 8], duration_s=5.0, env_kwargs=seen or None)
    assert len(metrics.returns) == 2 and np.all(np.isfinite(metrics.returns))


def test_batched_returns_equal_single_env_returns():
    """evaluate_returns_batched steps all episodes at once, with the single env's returns.

    The env is bit for bit the single env (tests/test_vector_env.py), but a float32 network
    evaluated on a batch rounds differently from one row at a time (BLAS kernels), so actions
    differ at 1e-7 and returns at ~1e-8 relative."""
    policy = SB3Policy(
        sb3.PPO("MlpPolicy", make_vec_env(ENV_ID, n_envs=1), device="cpu", seed=0),
        max_step=0.1,
    )
    seeds = [3, 4, 5]
    batched = evaluate_returns_batched(policy, seeds, env_kwargs={"scenario": "paper-exp1"})
    single = evaluate_tracking(
        policy, seeds, env_kwargs={"scenario": "paper-exp1"}, duration_s=None
    ).returns
    np.testing.assert_allclose(batched, single, rtol=1e-6)


def test_evaluate_tracking_zero_policy_errors_follow_the_trace():
    """With zero fins and a scripted constant command, the reported mean |errors| are the time
    means of |info['tracking_error']| of the same episode rolled out by hand."""
    options = {"commands": [[0.0, 0.0, 0.1, 0.3]], "duration_s": 3.0}
    env = gym.make(ENV_ID)
    env.reset(seed=5, options=options)
    errors, total = [], 0.0
    for _ in range(30):
        _, reward, _, _, info = env.step(np.zeros(3, np.float32))
        errors.append(np.abs(info["tracking_error"][1:3]))
        total += reward

    class Scripted(ZeroPolicy):
        pass

    import auv_env.rl as rl

    metrics = rl.TrackingMetrics(
        *zip(*[rl._episode(gym.make(ENV_ID), Scripted(), 5, options, True)], strict=True)
    )
    assert metrics.returns[0] == pytest.approx(total)
    np.testing.assert_allclose(
        [metrics.pitch_error_deg[0], metrics.yaw_error_deg[0]], np.rad2deg(np.mean(errors, axis=0))
    )
    with pytest.raises(ValueError, match="seeds"):
        evaluate_tracking(ZeroPolicy(), [])


# ---------------------------------------------------------------------- the script
def _script():
    from auv_bench import training

    return training


# tiny runs: 2 envs x 256 steps is less than ppo.yml's batch of 1024, which SB3 says aloud
@pytest.mark.filterwarnings("ignore:You have specified a mini-batch size")
@pytest.mark.parametrize("vec", ["dummy", "batched"])
def test_script_trains_seeds_ships_the_best_and_checks(tmp_path, vec, capsys):
    script = _script()
    runs, agents = tmp_path / "runs", tmp_path / "agents"
    common = [
        "--timesteps",
        "512",
        "--n-envs",
        "2",
        "--eval-freq",
        "256",
        "--checkpoint-freq",
        "512",
        "--eval-seeds",
        "20000",
        "--report-seeds",
        "10000",
        "10001",
        "--tuning-duration-s",
        "20",
        "--vec",
        vec,
    ]
    code = script.main(
        ["--train", "--agent", "ppo", "--seeds", "0", "1", "--run-dir", str(runs), *common]
    )
    assert code == 0
    assert not agents.exists()  # training never writes outside its run directory
    out = capsys.readouterr().out
    assert str(runs / "ppo" / "seed0") in out and "record.json" in out
    for seed in (0, 1):
        run = runs / "ppo" / f"seed{seed}"
        record = json.loads((run / "record.json").read_text())
        assert record["timesteps"] >= 512 and record["seed"] == seed
        assert [r["timesteps"] for r in record["eval_history"]][:2] == [256, 512]
        # the kept checkpoint is the one with the best benchmark score on the tuning episodes
        best = max(record["eval_history"], key=lambda r: r["tuning_score"])
        assert record["selected_model"]["at_timesteps"] == best["timesteps"]
        assert (run / "best" / "policy.json").is_file() and (run / "checkpoints").is_dir()
        assert any((run / "tb").iterdir())
    code = script.main(
        [
            "--ship-from",
            str(runs / "ppo"),
            "--agent",
            "ppo",
            "--ship-to",
            str(agents / "ppo"),
            "--setting-from",
            "sac",
            "--report-seeds",
            "10000",
            "10001",
        ]
    )
    assert code == 0
    meta = json.loads((agents / "ppo" / "metadata.json").read_text())
    assert meta["setting_from"] == "sac"  # recorded for the budgets table
    # shipped: the seed with the best benchmark score on the tuning episodes
    scores = {int(k): v for k, v in meta["selection_scores"].items()}
    assert set(scores) == {0, 1} and meta["shipped_seed"] == max(scores, key=scores.get)
    assert [s["seed"] for s in meta["training_seeds"]] == [0, 1]
    assert {p.name for p in (agents / "ppo").iterdir()} == {
        "policy.json",
        "policy.npz",
        "metadata.json",
        "seeds",
    }
    assert sorted(p.name for p in (agents / "ppo" / "seeds").iterdir()) == ["seed0", "seed1"]
    assert script.main(["--agents", str(agents), "--report-seeds", "10000", "10001"]) == 0
    assert "recorded" in capsys.readouterr().out

    # --add-to: seed 1, trained elsewhere, joins an agent shipped with seed 0 alone; the result
    # is the agent shipped with both at once
    for seed in (0, 1):
        shutil.copytree(
            runs / "ppo" / f"seed{seed}", tmp_path / f"runs{seed}" / "ppo" / f"seed{seed}"
        )
    ship = ["--agent", "ppo", "--report-seeds", "10000", "10001"]
    one = tmp_path / "one" / "ppo"
    assert (
        script.main(["--ship-from", str(tmp_path / "runs0" / "ppo"), "--ship-to", str(one), *ship])
        == 0
    )
    assert json.loads((one / "metadata.json").read_text())["shipped_seed"] == 0
    assert (
        script.main(["--ship-from", str(tmp_path / "runs1" / "ppo"), "--add-to", str(one), *ship])
        == 0
    )
    added = json.loads((one / "metadata.json").read_text())
    assert added["training_seeds"] == meta["training_seeds"]
    assert added["selection_scores"] == meta["selection_scores"]
    assert added["shipped_seed"] == meta["shipped_seed"]
    assert (one / "policy.npz").read_bytes() == (agents / "ppo" / "policy.npz").read_bytes()
    with pytest.raises(SystemExit, match="seed 1 is shipped already"):
        script.main(["--ship-from", str(tmp_path / "runs1" / "ppo"), "--add-to", str(one), *ship])


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--timesteps", "5000"], "only apply with --train"),
        (["--seeds", "0", "1"], "only apply with --train"),
        (["--ship-to", "x"], "needs --train or --ship-from"),
        (["--add-to", "x"], "needs --train or --ship-from"),
        (["--ship-from", "r", "--agent", "ppo", "--ship-to", "x", "--add-to", "y"], "give one"),
        (["--train"], "need --agent"),
        (["--train", "--agent", "td3"], "no .*td3.yml"),
        (["--train", "--agent", "ppo", "--seeds", "1", "1"], "distinct"),
        (["--report-seeds", "100000"], "seed 100000 is not a selection seed.*'test'"),
        (["--train", "--agent", "ppo", "--eval-seeds", "30000"], "not a selection seed"),
        (["--train", "--agent", "ppo", "--seeds", "9999"], "not a training seed"),
        (["--ship-from", "r", "--agent", "ppo", "--setting-from", "sac"], "give --ship-to"),
        (
            ["--ship-from", "r", "--agent", "ppo", "--ship-to", "x", "--setting-from", "td3"],
            "--setting-from 'td3': no committed search.*known: .*'sac'",
        ),
    ],
)
def test_script_rejects_flags_that_do_not_apply(argv, message, capsys):
    script = _script()
    with pytest.raises(SystemExit):
        script.parse_args(argv)
    assert re.search(message, capsys.readouterr().err)


@pytest.mark.slow
def test_script_trains_seeds_in_parallel_on_ray(tmp_path):
    """--ray runs each seed as a Ray task (a local Ray of 2 CPUs): one run directory per seed,
    each with its record, and the same records as in-process training would write."""
    ray = pytest.importorskip("ray")
    script = _script()
    runs = tmp_path / "runs"
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        code = script.main(
            [
                "--train",
                "--agent",
                "ppo",
                "--seeds",
                "3",
                "4",
                "--ray",
                "--run-dir",
                str(runs),
                "--timesteps",
                "256",
                "--n-envs",
                "2",
                "--eval-freq",
                "256",
                "--eval-seeds",
                "20000",
                "--report-seeds",
                "10000",
                "--tuning-duration-s",
                "20",
            ]
        )
    finally:
        ray.shutdown()
    assert code == 0
    for seed in (3, 4):
        record = json.loads((runs / "ppo" / f"seed{seed}" / "record.json").read_text())
        assert record["seed"] == seed and record["timesteps"] >= 256
        assert record["hardware"]["torch_threads"] == 1


def test_the_agents_table_is_the_metadata_of_every_shipped_seed(tmp_path):
    """The docs' agents table (``train_rl.py --table``) is generated from ``metadata.json``:
    one row per agent with every seed's held-out return, the shipped seed and how many seeds
    are flat both ways."""
    from auv_env.rl import load_metadata

    script = _script()
    out = tmp_path / "agents.md"
    assert script.main(["--table", str(out)]) == 0
    rows = out.read_text().splitlines()[2:]
    agents = [n for n in script.AGENT_LABELS if (AGENTS / n / "metadata.json").is_file()]
    assert len(rows) == len(agents)
    for name, row in zip(agents, rows, strict=True):
        meta = load_metadata(AGENTS / name)
        cells = [c.strip() for c in row.strip("|").split("|")]
        seeds = sorted(meta["training_seeds"], key=lambda s: s["seed"])
        assert cells[0] == script.AGENT_LABELS[name]
        assert cells[1].startswith(f"{len(seeds)} (")
        assert cells[4] == ", ".join(f"{s['final_eval']['mean_reward']:.0f}" for s in seeds)
        assert cells[5] == f"seed {meta['shipped_seed']}"
        # a warm-started agent's env steps are its own, after the seed it started from
        warm = (meta["hyperparameters"].get("warm_start") or {}).get("policy")
        own = meta["hyperparameters"].get("teacher_seed") == "own"  # an RMA student's
        assert cells[2].endswith("of its number") == bool(warm or own), cells[2]
        if warm:
            assert f"after {script.AGENT_LABELS[Path(warm).name]}'s seed" in cells[2]
        # a distilled agent's are its distillation's, from its teacher's seed
        if meta["hyperparameters"].get("distill"):
            which = "seed of its number" if own else "seed"
            assert f" of distillation from PPO oracle's {which}" in cells[2], cells[2]
        flat = sum(abs(s["plateau"]["relative_improvement"]) < 0.02 for s in seeds)
        assert cells[7] == f"{flat} of {len(seeds)}"


def _train_tiny(script, tmp_path, agent):
    """One seed of ``agent`` for 512 env steps on 2 envs, shipped: (run dir, agent folder)."""
    runs, folder = tmp_path / "runs", tmp_path / "agents" / agent
    argv = ["--train", "--agent", agent, "--seeds", "0", "--timesteps", "512"]
    argv += ["--n-envs", "2", "--eval-freq", "256", "--checkpoint-freq", "512"]
    argv += ["--eval-seeds", "20000", "--report-seeds", "10000", "--tuning-duration-s", "10"]
    argv += ["--run-dir", str(runs), "--ship-to", str(folder)]
    assert script.main(argv) == 0
    return runs, folder


@pytest.mark.filterwarnings("ignore:You have specified a mini-batch size")
def test_a_recurrent_agent_trains_ships_and_acts_as_its_safe_file(tmp_path):
    """RecurrentPPO through train_rl: a tiny run on its randomised distribution, selected on
    the adaptive tuning episodes, shipped in the safe format; SB3Policy (the model itself, the
    training chain's transforms, the LSTM state as ``state``) and the shipped numpy policy give
    the same actions over an episode with a reset in the middle."""
    pytest.importorskip("sb3_contrib")
    from sb3_contrib import RecurrentPPO

    from auv_bench.protocol import ADAPTIVE_TUNING_EPISODES
    from auv_env.rl.policy_file import load_policy_file

    script = _script()
    runs, folder = _train_tiny(script, tmp_path, "recurrent_ppo")
    meta = json.loads((folder / "metadata.json").read_text())
    assert meta["algo"] == "recurrent_ppo" and meta["shipped_seed"] == 0
    assert meta["selection_episodes"] == ADAPTIVE_TUNING_EPISODES.as_dict()
    shipped = load_policy_file(folder)
    assert shipped.algo == "recurrent_ppo" and len(shipped.lstm) == 1
    assert RLPolicy.load("recurrent_ppo", folder) is not None

    run = runs / "recurrent_ppo" / "seed0" / meta["training_seeds"][0]["selected_model"]["which"]
    model = RecurrentPPO.load(run / "model.zip", device="cpu")
    venv = VecNormalize.load(str(run / "vecnormalize.pkl"), make_vec_env(ENV_ID, n_envs=1))
    config = zoo_to_sb3(load_hyperparams(ROOT / "hyperparams" / "recurrent_ppo.yml"))
    torch_policy = script.sb3_policy(model, venv, config)
    assert torch_policy.recurrent
    env = gym.make(ENV_ID, scenario="random-2pct", hydro_perturbation=0.3)
    obs, _ = env.reset(seed=5)
    ours = theirs = None
    for step in range(60):
        start = np.array([step in (0, 30)])
        if step == 30:
            obs, _ = env.reset(seed=6)
        a_np, ours = shipped.predict(obs[None], state=ours, episode_start=start)
        a_sb3, theirs = torch_policy.predict(obs[None], state=theirs, episode_start=start)
        np.testing.assert_allclose(a_np, a_sb3, atol=1e-5, rtol=0)
        obs, *_ = env.step(a_sb3[0])


@pytest.mark.filterwarnings("ignore:You have specified a mini-batch size")
def test_an_oracle_trains_on_the_truth_and_the_benchmark_gives_it_the_truth(tmp_path):
    """ppo_oracle (privileged_obs): trained, evaluated and shipped with its 79-entry
    observation; the benchmark's spec of the shipped agent asks its episodes for the privileged
    entries (only the observation may change), and runs them."""
    from auv_bench.controllers import ControllerSpec, _Agent, observation_kwargs
    from auv_bench.runner import run_episodes
    from auv_env.rl.policy_file import load_policy_file

    script = _script()
    runs, folder = _train_tiny(script, tmp_path, "ppo_oracle")
    assert load_policy_file(folder).chain.obs_dim == 79
    agent = _Agent("ppo_oracle", folder)
    assert agent.env_kwargs() == {"privileged_obs": True}
    spec = ControllerSpec("oracle", agent, agent.seeds(), env_kwargs=agent.env_kwargs())
    rows, _ = run_episodes(spec, 0, "paper-like", [30_000], {"duration_s": 5.0})
    assert rows[0]["full_steps"] == 50 and np.isfinite(rows[0]["episode_return"])
    with pytest.raises(ValueError, match="observation"):
        ControllerSpec("cheat", agent, env_kwargs={"hydro_perturbation": 0.0})
    assert observation_kwargs({"scenario": "random", "privileged_obs": False}) == {}
