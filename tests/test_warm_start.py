"""Warm starts (auv_env.rl.warm_start): a model started from a shipped PPO acts as that PPO,
whatever it observes beyond it, and its actor stays frozen while the new critic learns."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
import stable_baselines3 as sb3  # noqa: E402
import torch  # noqa: E402

from auv_bench import training  # noqa: E402
from auv_env.rl import load_hyperparams, resolve_agent_path, zoo_to_sb3  # noqa: E402
from auv_env.rl.policy_file import load_policy_file  # noqa: E402
from auv_env.rl.warm_start import (  # noqa: E402
    _actor_parameters,
    freeze_actor,
    parse_warm_start,
    source_for_seed,
    warm_start,
)

ROOT = Path(__file__).resolve().parents[1]
ENV_ID = "AUVAttitude-v0"
PRIVILEGED = {"scenario": "random-2pct", "hydro_perturbation": 0.3, "privileged_obs": True}
ENCODER = (
    "dict(features_extractor_class=auv_env.rl.PrivilegedEncoder, features_extractor_kwargs="
    "dict(latent_dim=8, hidden=[64], gated=True), log_std_init=-2.0, squash_output=True, "
    "net_arch=dict(pi=[128, 128], vf=[128, 128]))"
)


def _entry(**changes):
    entry = load_hyperparams(ROOT / "hyperparams" / "ppo.yml", ENV_ID)
    entry.update(n_steps=64, batch_size=64, **changes)
    return entry


def _model(entry):
    config = zoo_to_sb3(entry)
    venv, vec_normalize = training.make_train_env(config, 2, 0, "batched")
    model = sb3.PPO(config.policy, venv, device="cpu", seed=0, **config.algo_kwargs)
    return model, vec_normalize, config


def _max_action_gap(policy, source, env_kwargs, steps=150):
    """Largest |action - source action| along an episode the warm-started policy drives."""
    env = gym.make(ENV_ID, **env_kwargs)
    obs, _ = env.reset(seed=11)
    gap = 0.0
    for _ in range(steps):
        action, _ = policy.predict(obs, deterministic=True)
        reference, _ = source.predict(obs[:18], deterministic=True)
        gap = max(gap, float(np.abs(action - reference).max()))
        obs, *_ = env.step(action)
    return gap


def test_an_oracle_started_from_ppo_acts_as_that_ppo_seed():
    """The privileged entries enter through the gated encoder, whose gate is zero: the
    started model's deterministic action is the PPO seed's (float32 rounding), and the
    statistics of its privileged entries are the shipped oracle's."""
    entry = _entry(env_kwargs=PRIVILEGED, policy_kwargs=ENCODER)
    model, vec_normalize, config = _model(entry)
    source = source_for_seed("agents/ppo", 2)
    assert source == resolve_agent_path("agents/ppo") / "seeds" / "seed2"
    stats = resolve_agent_path("agents/ppo_oracle")
    before = _max_action_gap(
        training.sb3_policy(model, vec_normalize, config), load_policy_file(source), PRIVILEGED
    )
    assert before > 0.01  # a fresh model is not the source
    warm_start(model, vec_normalize, source, privileged_stats=stats, max_step=0.1)
    policy = training.sb3_policy(model, vec_normalize, config)
    assert _max_action_gap(policy, load_policy_file(source), PRIVILEGED) < 1e-6
    oracle = load_policy_file(stats).chain
    np.testing.assert_array_equal(vec_normalize.obs_rms.mean[18:], oracle.obs_mean[18:])
    np.testing.assert_array_equal(
        vec_normalize.obs_rms.var[:18], load_policy_file(source).chain.obs_var
    )


def test_a_history_agent_started_from_ppo_acts_as_that_ppo_seed():
    """With stacked frames the newest frame's columns are the source's and the older frames'
    zero: the started model ignores its history until training uses it."""
    entry = _entry(env_kwargs={"scenario": "random-2pct"}, frame_stack=4)
    model, vec_normalize, config = _model(entry)
    source = source_for_seed("agents/ppo", 0)
    warm_start(model, vec_normalize, source, max_step=0.1)
    first = model.policy.mlp_extractor.policy_net[0].weight
    assert torch.count_nonzero(first[:, : 3 * 18]) == 0
    policy = training.sb3_policy(model, vec_normalize, config)
    gap = _max_action_gap(policy, load_policy_file(source), {"scenario": "random-2pct"})
    assert gap < 1e-6


HISTORY_ENCODER = (
    "dict(features_extractor_class=auv_env.rl.HistoryEncoder, features_extractor_kwargs="
    "dict(latent_dim=8, embed=[16], hidden=[128, 64], gated=True), log_std_init=-2.0, "
    "squash_output=True, net_arch=dict(pi=[128, 128], vf=[128, 128]))"
)


def test_a_gated_history_agent_started_from_ppo_acts_as_that_ppo_seed():
    """Through the gated history encoder ([newest frame, g * phi(50 frames)], g = 0) the
    started model acts as the PPO seed; its first layer's newest-frame columns are the seed's,
    and its sensor statistics are the seed's (no privileged entries to take from elsewhere)."""
    kwargs = {"scenario": "random-2pct", "hydro_perturbation": 0.3}
    entry = _entry(env_kwargs=kwargs, frame_stack=50, policy_kwargs=HISTORY_ENCODER)
    model, vec_normalize, config = _model(entry)
    source = source_for_seed("agents/ppo", 1)
    seed = load_policy_file(source)
    before = _max_action_gap(training.sb3_policy(model, vec_normalize, config), seed, kwargs)
    assert before > 0.01
    warm_start(model, vec_normalize, source, max_step=0.1)
    first = model.policy.mlp_extractor.policy_net[0].weight.detach().numpy()
    np.testing.assert_array_equal(first[:, :18], seed.layers[0].weight.astype(np.float32))
    assert np.abs(first[:, 18:]).max() > 0  # the latent's columns keep their initialisation
    np.testing.assert_array_equal(vec_normalize.obs_rms.var, seed.chain.obs_var)
    policy = training.sb3_policy(model, vec_normalize, config)
    assert _max_action_gap(policy, seed, kwargs) < 1e-6
    # an encoder that splits the stack into observations of another size is refused by name
    halves = _entry(
        env_kwargs=kwargs,
        frame_stack=50,
        policy_kwargs=HISTORY_ENCODER.replace("latent_dim=8,", "latent_dim=8, obs_dim=9,"),
    )
    other, other_stats, _ = _model(halves)
    with pytest.raises(ValueError, match="history encoder's observations have 9 entries"):
        warm_start(other, other_stats, source, max_step=0.1)


def test_the_actor_is_frozen_while_the_critic_learns_then_trains():
    entry = _entry(env_kwargs=PRIVILEGED, policy_kwargs=ENCODER)
    model, vec_normalize, _ = _model(entry)
    warm_start(
        model,
        vec_normalize,
        source_for_seed("agents/ppo", 0),
        privileged_stats=resolve_agent_path("agents/ppo_oracle"),
        max_step=0.1,
    )
    actor = [p.detach().clone() for p in _actor_parameters(model)]
    critic = copy.deepcopy(model.policy.value_net.state_dict())
    model.learn(256, callback=freeze_actor(10_000))  # 2 updates, inside the critic's phase
    assert all(torch.equal(a, p) for a, p in zip(actor, _actor_parameters(model), strict=True))
    assert not torch.equal(critic["weight"], model.policy.value_net.weight)
    model.learn(256, callback=freeze_actor(128), reset_num_timesteps=True)
    moved = [not torch.equal(a, p) for a, p in zip(actor, _actor_parameters(model), strict=True)]
    assert any(moved)  # after 128 steps the actor trains
    assert all(p.requires_grad for p in _actor_parameters(model))


@pytest.mark.parametrize(
    "value, message",
    [
        ({"critic_steps": 5}, "mapping with a 'policy'"),
        ({"policy": "agents/ppo", "steps": 5}, r"keys \['steps'\] are not known"),
        ({"policy": "agents/ppo", "critic_steps": -1}, "critic_steps must be an integer >= 0"),
        ({"policy": "agents/ppo", "stats_count": 0}, "stats_count must be a number > 0"),
        ("agents/ppo", "mapping"),
    ],
)
def test_warm_start_entries_are_checked(value, message):
    with pytest.raises(ValueError, match=message):
        parse_warm_start(value)
    assert parse_warm_start(None) is None
    assert parse_warm_start({"policy": "agents/ppo"}).critic_steps == 200_000


def test_a_source_that_does_not_fit_is_refused():
    """Another rate step, or privileged entries without their statistics, are refused by name."""
    entry = _entry(env_kwargs=PRIVILEGED, policy_kwargs=ENCODER)
    model, vec_normalize, _ = _model(entry)
    source = source_for_seed("agents/ppo", 0)
    with pytest.raises(ValueError, match="max_step=0.2 is not the source's 0.1"):
        warm_start(model, vec_normalize, source, max_step=0.2)
    with pytest.raises(ValueError, match="name privileged_stats"):
        warm_start(model, vec_normalize, source, max_step=0.1)
    with pytest.raises(ValueError, match="must be a plain PPO actor"):
        warm_start(model, vec_normalize, resolve_agent_path("agents/ppo_oracle"), max_step=0.1)
    narrow = _entry(env_kwargs=PRIVILEGED, policy_kwargs=ENCODER.replace("[128, 128]", "[64, 64]"))
    small, small_stats, _ = _model(narrow)
    with pytest.raises(ValueError, match=r"layer 0 is \(64, 26\) in the model"):
        warm_start(small, small_stats, source, max_step=0.1)
    with pytest.raises(FileNotFoundError, match="no policy.json"):
        source_for_seed(ROOT / "no-such-agent", 0)


@pytest.mark.filterwarnings("ignore:You have specified a mini-batch size")
def test_train_rl_starts_each_seed_from_the_source_seed_of_its_number(tmp_path):
    """``train_rl.py --train`` with a ``warm_start`` file: seed k's record names the source's
    seed k, and its first evaluation (inside the critic's phase) is the source seed's held-out
    return on the same episodes."""
    import yaml

    from auv_env.rl import evaluate_tracking

    entry = _entry(env_kwargs=PRIVILEGED, policy_kwargs=ENCODER)
    entry["warm_start"] = {
        "policy": "agents/ppo",
        "critic_steps": 10_000,
        "privileged_stats": "agents/ppo_oracle",
    }
    folder = tmp_path / "hp"
    folder.mkdir()
    (folder / "ppo_oracle.yml").write_text(yaml.safe_dump({ENV_ID: entry}), encoding="utf-8")
    runs = tmp_path / "runs"
    code = training.main(
        ["--train", "--agent", "ppo_oracle", "--hyperparams", str(folder), "--seeds", "1",
         "--run-dir", str(runs), "--timesteps", "256", "--n-envs", "2", "--eval-freq", "256",
         "--eval-seeds", "20000", "--report-seeds", "10000", "--tuning-duration-s", "20"]
    )  # fmt: skip
    assert code == 0
    record = json.loads((runs / "ppo_oracle" / "seed1" / "record.json").read_text())
    assert record["warm_start"]["policy"].endswith("ppo/seeds/seed1")
    assert record["hyperparameters"]["warm_start"] == entry["warm_start"]
    source = load_policy_file(source_for_seed("agents/ppo", 1))
    expected = evaluate_tracking(source, [20000], env_kwargs=None).returns
    first = record["eval_history"][0]
    assert first["timesteps"] == 256
    # the running statistics took in 512 samples against the copied 1e6 (a 5e-4 weight), so the
    # return moves a little; an untrained actor scores hundreds lower
    assert first["mean_reward"] == pytest.approx(float(np.mean(expected)), rel=1e-4)
