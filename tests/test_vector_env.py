"""The batched vector env against Gymnasium's SyncVectorEnv and single envs, and its SB3 adapter.

Both envs run the same compiled per-vehicle step, so the comparisons are exact (bit for bit),
not within a tolerance.
"""

from __future__ import annotations

import warnings

import gymnasium as gym
import numba
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_space_limit, data_equivalence
from gymnasium.vector import AutoresetMode, SyncVectorEnv
from gymnasium.wrappers.vector import DictInfoToList, RecordEpisodeStatistics

import auv_env  # noqa: F401  (registers AUVAttitude-v0)
from auv_env import vector_env
from auv_env.dynamics.model import LANES
from auv_env.env import AUVAttitudeEnv
from auv_env.vector_env import AUVAttitudeVectorEnv

N_ENVS = 3
SEED = 11

# first-episode options with command and buoyancy switches inside a short episode, some of them
# on step boundaries (0.5 s, 1.2 s), where the accumulated time is off by round-off
SCRIPTED = {
    "commands": [[0.0, 0.0, 0.0, 0.0], [0.5, 0.0, 0.08, 0.2], [1.2, 0.05, -0.08, -0.3]],
    "buoyancy": [[0.0, 0.01], [0.75, -0.01], [1.2, 0.004]],
    "duration_s": 2.0,
}
# a schedule of more segments than the batched env's padded schedule arrays hold at first
# (vector_env._SCHEDULE_CAPACITY): a reset with it grows them
LONG = {
    "commands": [[0.1 * k, 0.02 * (k % 3), -0.01 * (k % 2), 0.3 * ((-1) ** k)] for k in range(12)],
    "buoyancy": [[0.13 * k, 0.01 * ((-1) ** k)] for k in range(11)],
    "duration_s": 2.0,
}
# (env kwargs, first reset options, max_episode_steps or None)
CASES = {
    "random-scripted": ({}, SCRIPTED, None),
    "long-schedule": ({}, LONG, None),
    "paper-exp2": ({"scenario": "paper-exp2"}, {"duration_s": 2.5}, 30),
    "noise-perturbed": ({"sensor_noise": 1.0, "hydro_perturbation": 0.2}, {"duration_s": 1.5}, 40),
    "envelope": ({"max_attitude_deg": 5.0}, None, None),  # random actions terminate episodes
    "paper-like-2pct": ({"scenario": "paper-like-2pct"}, {"duration_s": 1.0}, 25),
    "rate-limited": ({"fin_rate_limit_dps": 40.0}, SCRIPTED, None),
    "rate-limited-lag": (
        {"fin_rate_limit_dps": 25.0, "fin_time_constant": 0.05, "sensor_noise": 1.0},
        {"duration_s": 1.5},
        None,
    ),
    # every stressor at once (auv_env.task.stressors), with noise and the servo
    "stressed": (
        {
            "action_delay_steps": 2,
            "fin_effectiveness": [1.0, 0.6, 0.8, 0.3],
            "stuck_fin": {"fin": "port", "angle_deg": -7.5, "at_s": 0.45},
            "current": {
                "speed_mps": 0.6,
                "direction_deg": 120.0,
                "variation_std_mps": 0.2,
                "time_constant_s": 5.0,
            },
            "sensor_noise": 1.0,
            "hydro_perturbation": 0.2,
            "fin_rate_limit_dps": 40.0,
        },
        SCRIPTED,
        None,
    ),
    # the oracle's observation: buoyancy switches and hydrodynamic draws in its extra entries
    "privileged": (
        {"privileged_obs": True, "scenario": "random-2pct", "hydro_perturbation": 0.3},
        SCRIPTED,
        None,
    ),
}


def random_actions(rng: np.random.Generator, n: int) -> np.ndarray:
    """float32 actions, some outside [-1, 1] (both envs clip them)."""
    return rng.uniform(-1.3, 1.3, size=(n, 3)).astype(np.float32)


def sync_reference(
    n: int, kwargs: dict, max_steps: int | None, mode: AutoresetMode
) -> SyncVectorEnv:
    """Gymnasium's SyncVectorEnv over single envs made as a user would (gym.make)."""
    extra = {} if max_steps is None else {"max_episode_steps": max_steps}
    return SyncVectorEnv(
        [lambda: gym.make("AUVAttitude-v0", **kwargs, **extra)] * n, autoreset_mode=mode
    )


def assert_same(batched, reference, what: str) -> None:
    assert data_equivalence(batched, reference, exact=True), (
        f"{what} differs: {_first_difference(batched, reference)}"
    )


def _first_difference(a, b, path: str = "") -> str:
    """Where two nested structures first differ (for the failure message)."""
    if isinstance(a, dict) and isinstance(b, dict):
        if set(a) != set(b):
            return f"{path}: keys {sorted(set(a) ^ set(b))} in one only"
        for key in a:
            if not data_equivalence(a[key], b[key], exact=True):
                return _first_difference(a[key], b[key], f"{path}[{key!r}]")
        return path
    return f"{path}: {a!r} != {b!r}"


# ---------------------------------------------------------------------------- construction
def test_make_vec_returns_the_native_class_with_declared_autoreset():
    envs = gym.make_vec("AUVAttitude-v0", num_envs=4)
    assert isinstance(envs.unwrapped, AUVAttitudeVectorEnv)
    assert envs.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert envs.spec.id == "AUVAttitude-v0"
    same_step = gym.make_vec(
        "AUVAttitude-v0", num_envs=2, scenario="paper-exp1", autoreset_mode=AutoresetMode.SAME_STEP
    )
    assert same_step.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    assert same_step.unwrapped.scenario_name == "paper-exp1"
    assert envs.unwrapped.fin_rate_limit_dps is None
    limited = gym.make_vec("AUVAttitude-v0", num_envs=2, fin_rate_limit_dps=40)
    assert limited.unwrapped.fin_rate_limit_dps == 40.0


def test_spaces_dtypes_and_batch_shapes():
    single = AUVAttitudeEnv()
    envs = AUVAttitudeVectorEnv(N_ENVS)
    assert envs.single_observation_space == single.observation_space
    assert envs.single_action_space == single.action_space
    assert envs.observation_space.shape == (N_ENVS, 18)
    assert envs.action_space.shape == (N_ENVS, 3)
    assert envs.observation_space.dtype == envs.action_space.dtype == np.float32
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # Gymnasium's space checks warn on problems
        check_space_limit(envs.single_observation_space, "observation")
        check_space_limit(envs.single_action_space, "action")
    obs, info = envs.reset(seed=SEED)
    assert obs.dtype == np.float32 and envs.observation_space.contains(obs)
    envs.action_space.seed(0)
    obs, rewards, terminated, truncated, info = envs.step(envs.action_space.sample())
    assert envs.observation_space.contains(obs)
    assert rewards.shape == terminated.shape == truncated.shape == (N_ENVS,)
    assert rewards.dtype == np.float64 and terminated.dtype == truncated.dtype == np.bool_
    for key, value in info.items():
        assert len(value) == N_ENVS, key
        if not key.startswith("_"):
            assert info[f"_{key}"].dtype == np.bool_ and info[f"_{key}"].all(), key


# ---------------------------------------------------------------------------- equivalence
@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
@pytest.mark.parametrize("case", list(CASES))
def test_matches_sync_vector_env_step_by_step(case, mode):
    """obs, rewards, flags and the whole info dict (incl. final_obs / final_info) are identical
    to Gymnasium's SyncVectorEnv over gym.make envs, across episode ends and autoresets."""
    kwargs, options, max_steps = CASES[case]
    batched = AUVAttitudeVectorEnv(
        N_ENVS, autoreset_mode=mode, max_episode_steps=max_steps, **kwargs
    )
    reference = sync_reference(N_ENVS, kwargs, max_steps, mode)
    assert_same(
        batched.reset(seed=SEED, options=options),
        reference.reset(seed=SEED, options=options),
        "reset",
    )
    rng = np.random.default_rng(0)
    n_done = n_switches = n_limited = 0
    for t in range(150):
        actions = random_actions(rng, N_ENVS)
        out, ref = batched.step(actions), reference.step(actions)
        for k, name in enumerate(("obs", "reward", "terminated", "truncated", "info")):
            assert_same(out[k], ref[k], f"{name} at step {t}")
        n_done += int(np.sum(out[2] | out[3]))
        n_switches += int(np.sum(out[4]["buoyancy_event"]) + np.sum(out[4]["command_changed"]))
        n_limited += int(np.sum(out[4]["rate_limited"]))
    assert n_done >= 2, "the case must exercise episode ends"
    assert (n_limited > 0) == ("fin_rate_limit_dps" in kwargs), "the rate limit must act"
    if options is SCRIPTED:
        assert n_switches >= 4 * N_ENVS, "the scripted case must exercise schedule switches"
    if options is LONG:
        assert batched._cmd_times.shape[1] > vector_env._SCHEDULE_CAPACITY, "must grow"
        assert n_switches >= 15 * N_ENVS, "the long schedule's switches must happen"


@pytest.mark.parametrize("rate_limit", [None, 40.0])
def test_batch_over_several_lane_blocks_matches_sync_and_any_thread_count(rate_limit, monkeypatch):
    """A batch of two full SIMD lane blocks plus a partial one, vehicles with perturbed
    coefficients, lagging fins (with and without the fin rate limit) and noise: identical to
    SyncVectorEnv, with one numba thread or all of them (the blocks are spread over threads,
    however small the batch)."""
    monkeypatch.setattr(vector_env, "PARALLEL_MIN_ENVS", 1)
    n = 2 * LANES + 5
    kwargs = {
        "hydro_perturbation": 0.3,
        "sensor_noise": 1.0,
        "fin_time_constant": 0.05,
        "fin_rate_limit_dps": rate_limit,
    }
    options = {"duration_s": 3.0}
    rng = np.random.default_rng(4)
    actions = [random_actions(rng, n) for _ in range(40)]

    def run(envs) -> list:
        out = [envs.reset(seed=SEED, options=options)]
        out += [envs.step(a) for a in actions]
        return out

    reference = run(sync_reference(n, kwargs, None, AutoresetMode.NEXT_STEP))
    threads = numba.get_num_threads()
    # all of numba's threads, not the current count: an earlier test of the suite may have
    # left it at one (a search trial sets one thread per process)
    try:
        for n_threads in sorted({1, numba.config.NUMBA_NUM_THREADS}):
            numba.set_num_threads(n_threads)
            batched = run(AUVAttitudeVectorEnv(n, **kwargs))
            for t, (got, ref) in enumerate(zip(batched, reference, strict=True)):
                assert_same(got, ref, f"step {t} with {n_threads} numba threads")
    finally:
        numba.set_num_threads(threads)
    # the lanes really differ (otherwise equal lanes could hide a mix-up between them)
    assert len({tuple(row) for row in batched[-1][0]}) == n
    limited = np.concatenate([out[4]["rate_limited"] for out in batched[1:]])
    assert limited.any() == (rate_limit is not None)


@pytest.mark.parametrize("rate_limit", [None, 40.0])
def test_sub_env_i_is_a_single_env_seeded_s_plus_i(rate_limit):
    """Written out by hand: env i of the batch against its own single env, whose episode ends
    are followed (next-step autoreset) by env.reset() with the generator it already has."""
    kwargs = {"sensor_noise": 2.0, "scenario": "paper-exp2", "fin_rate_limit_dps": rate_limit}
    batched = AUVAttitudeVectorEnv(N_ENVS, **kwargs)
    singles = [AUVAttitudeEnv(**kwargs) for _ in range(N_ENVS)]
    obs, _ = batched.reset(seed=SEED, options={"duration_s": 1.0})
    for i, env in enumerate(singles):
        assert np.array_equal(obs[i], env.reset(seed=SEED + i, options={"duration_s": 1.0})[0])
    rng = np.random.default_rng(1)
    ended = [False] * N_ENVS
    for t in range(120):
        actions = random_actions(rng, N_ENVS)
        obs, rewards, terminated, truncated, info = batched.step(actions)
        for i, env in enumerate(singles):
            if ended[i]:
                expected_obs, expected_info = env.reset()
                expected = (expected_obs, 0.0, False, False)
            else:
                *step, expected_info = env.step(actions[i])
                expected = tuple(step)
            got = (obs[i], rewards[i], terminated[i], truncated[i])
            assert np.array_equal(got[0], expected[0]), (t, i)
            assert got[1:] == expected[1:], (t, i)
            assert np.array_equal(info["attitude_rad"][i], expected_info["attitude_rad"])
            assert np.array_equal(info["fins_rad"][i], expected_info["fins_rad"])
            assert info["rate_limited"][i] == expected_info["rate_limited"]
            assert info["time_s"][i] == expected_info["time_s"]
            ended[i] = bool(expected[2] or expected[3])
    assert info["time_s"].max() > 1.0, "episodes must have restarted with default options"


def test_reset_seeding_determinism_and_seed_lists():
    envs = AUVAttitudeVectorEnv(N_ENVS)
    obs_a, info_a = envs.reset(seed=SEED)
    obs_b, info_b = envs.reset(seed=SEED)
    assert_same((obs_a, info_a), (obs_b, info_b), "reset with the same seed")
    assert envs.np_random_seed == tuple(SEED + i for i in range(N_ENVS))
    assert not np.array_equal(obs_a[0], obs_a[1]), "sub-envs must draw different episodes"
    obs_list, _ = envs.reset(seed=[SEED + i for i in range(N_ENVS)])
    assert np.array_equal(obs_list, obs_a)
    obs_other, _ = envs.reset(seed=SEED + 100)
    assert not np.array_equal(obs_other, obs_a)
    single = AUVAttitudeEnv()
    assert np.array_equal(obs_a[2], single.reset(seed=SEED + 2)[0])


def test_reset_mask_resets_only_the_masked_envs_like_sync_vector_env():
    batched = AUVAttitudeVectorEnv(N_ENVS)
    reference = sync_reference(N_ENVS, {}, None, AutoresetMode.NEXT_STEP)
    batched.reset(seed=SEED)
    reference.reset(seed=SEED)
    rng = np.random.default_rng(2)
    for _ in range(5):
        actions = random_actions(rng, N_ENVS)
        last_obs = batched.step(actions)[0]
        reference.step(actions)
    mask = np.array([False, True, False])
    options = {"scenario": "paper-exp1"}
    out = batched.reset(seed=[None, 5, None], options={**options, "reset_mask": mask})
    ref = reference.reset(seed=[None, 5, None], options={**options, "reset_mask": mask.copy()})
    assert_same(out, ref, "masked reset")
    obs, info = out
    assert np.array_equal(obs[~mask], last_obs[~mask]), "unmasked envs keep their observation"
    assert np.array_equal(info["_time_s"], mask) and info["time_s"][1] == 0.0
    for _ in range(5):
        actions = random_actions(rng, N_ENVS)
        assert_same(batched.step(actions), reference.step(actions), "step after masked reset")


# ---------------------------------------------------------------------------- autoreset semantics
def test_next_step_autoreset_ignores_the_action_and_returns_the_reset_obs():
    envs = [AUVAttitudeVectorEnv(2, max_episode_steps=3) for _ in range(2)]
    zeros = np.zeros((2, 3))
    for env in envs:
        env.reset(seed=SEED)
        for t in range(3):
            _, _, terminated, truncated, info = env.step(zeros)
            assert not terminated.any() and truncated.all() == (t == 2)
    first = envs[0].step(zeros)
    second = envs[1].step(np.ones((2, 3)))  # a different action, ignored
    assert_same(first, second, "autoreset step")
    obs, rewards, terminated, truncated, info = first
    assert np.array_equal(rewards, [0.0, 0.0]) and not terminated.any() and not truncated.any()
    assert np.array_equal(info["time_s"], [0.0, 0.0])
    following = envs[0].step(zeros)[4]["time_s"]
    assert np.allclose(following, envs[0].control_dt, rtol=0, atol=1e-12)


def test_same_step_autoreset_reports_final_obs_and_final_info():
    next_step = AUVAttitudeVectorEnv(2, max_episode_steps=3)
    same_step = AUVAttitudeVectorEnv(2, max_episode_steps=3, autoreset_mode="SameStep")
    actions = np.full((2, 3), 0.3)
    next_step.reset(seed=SEED)
    same_step.reset(seed=SEED)
    for _ in range(2):
        assert_same(next_step.step(actions), same_step.step(actions), "before the end")
    end_obs, _, _, end_truncated, end_info = next_step.step(actions)
    obs, rewards, terminated, truncated, info = same_step.step(actions)
    assert truncated.all() and np.array_equal(truncated, end_truncated)
    assert np.array_equal(info["_final_obs"], [True, True])
    for i in range(2):
        assert np.array_equal(info["final_obs"][i], end_obs[i])
    final = {k: v for k, v in info["final_info"].items()}
    assert_same(final, end_info, "final_info")
    assert np.array_equal(info["time_s"], [0.0, 0.0]), "the returned obs is the reset one"
    reset_obs = next_step.step(actions)[0]  # next-step mode returns it one step later
    assert np.array_equal(obs, reset_obs)


def test_what_a_caller_keeps_never_changes_and_what_it_drops_is_reused():
    """A step returns new arrays unless nothing refers to an earlier step's any more: every
    array and info entry a caller keeps (or a view of one) stays as it was returned, and
    arrays nobody holds come back (the same memory) in a later step."""
    env = AUVAttitudeVectorEnv(5, max_episode_steps=4)
    env.reset(seed=SEED)
    rng = np.random.default_rng(0)
    kept = []
    for t in range(12):
        obs, rewards, terminated, truncated, info = env.step(rng.uniform(-1, 1, (5, 3)))
        if t % 3 == 0:  # keep this step's outputs (one entry as a view only), with copies
            outputs = (obs, rewards, terminated, truncated, info["tracking_error"][:, 1])
            kept.append((outputs, [np.array(x) for x in outputs]))
        del obs, rewards, terminated, truncated, info
    for t, (outputs, copies) in enumerate(kept):
        for got, want in zip(outputs, copies, strict=True):
            assert np.array_equal(got, want), f"a kept output of step {3 * t} changed"
    kept.clear()
    first = env.step(np.zeros((5, 3)))
    address, pool = first[0].ctypes.data, list(env._results_pool)
    del first
    second = env.step(np.zeros((5, 3)))
    # the same memory, and one of the pool's own arrays (malloc alone could hand back a freed
    # block at the same address)
    assert second[0].ctypes.data == address, "the dropped arrays were not reused"
    assert any(second[0] is results.obs for results in pool), "not a pool array"
    assert [id(r) for r in env._results_pool] == [id(r) for r in pool], "the step made a new set"
    held = second[4]["f_true"]  # a view keeps its base, the step's info array, alive
    del second
    third = env.step(np.zeros((5, 3)))
    assert third[4]["f_true"].base is not held.base


def test_disabled_autoreset_requires_a_masked_reset():
    envs = AUVAttitudeVectorEnv(2, max_attitude_deg=5.0, autoreset_mode=AutoresetMode.DISABLED)
    envs.reset(seed=SEED)
    rng = np.random.default_rng(3)
    done = np.zeros(2, dtype=bool)
    while not done.any():
        _, _, terminated, truncated, _ = envs.step(random_actions(rng, 2))
        done = terminated | truncated
    with pytest.raises(RuntimeError, match="reset_mask"):
        envs.step(random_actions(rng, 2))
    obs, info = envs.reset(options={"reset_mask": done})
    assert np.array_equal(info["_time_s"], done) and np.all(info["time_s"][done] == 0.0)
    envs.step(random_actions(rng, 2))


def test_gymnasium_vector_wrappers_accept_it():
    """RecordEpisodeStatistics reads the autoreset mode from the metadata; DictInfoToList
    needs the info masks to be consistent."""
    stats = RecordEpisodeStatistics(AUVAttitudeVectorEnv(2, max_episode_steps=4))
    envs = DictInfoToList(stats)
    envs.reset(seed=SEED)
    zeros = np.zeros((2, 3))
    total = np.zeros(2)
    for _ in range(4):
        _, rewards, _, truncated, infos = envs.step(zeros)
        total += rewards
    assert isinstance(infos, list) and len(infos) == 2 and truncated.all()
    assert infos[0]["time_s"] == pytest.approx(0.4, abs=1e-12)
    for i in range(2):  # the episode statistics are in the info of the step that ended it
        assert infos[i]["episode"]["l"] == 4
        assert infos[i]["episode"]["r"] == pytest.approx(total[i], rel=1e-6)
    _, rewards, _, _, infos = envs.step(zeros)  # the next-step autoreset
    assert np.array_equal(rewards, [0.0, 0.0]) and "episode" not in infos[0]


def test_render_rgb_array_matches_the_single_env_frame():
    envs = AUVAttitudeVectorEnv(2, render_mode="rgb_array")
    single = AUVAttitudeEnv(render_mode="rgb_array")
    envs.reset(seed=SEED)
    single.reset(seed=SEED + 1)
    actions = np.array([[0.1, -0.2, 0.3], [0.4, 0.2, -0.1]])
    for _ in range(3):
        envs.step(actions)
        single.step(actions[1])
    frames = envs.render()
    assert len(frames) == 2 and frames[1].dtype == np.uint8 and frames[1].ndim == 3
    assert np.array_equal(frames[1], single.render())
    envs.close()
    single.close()


# ---------------------------------------------------------------------------- bad input
def test_bad_inputs_raise_value_errors_naming_the_argument():
    envs = AUVAttitudeVectorEnv(2)
    with pytest.raises(RuntimeError, match="reset"):
        envs.step(np.zeros((2, 3)))
    obs, _ = envs.reset(seed=SEED)
    with pytest.raises(ValueError, match="actions"):
        envs.step(np.zeros(3))
    with pytest.raises(ValueError, match="actions"):
        envs.step(np.array([[0.0, np.nan, 0.0], [0.0, 0.0, 0.0]]))
    for non_real in (
        np.array([[0.5j, 0.0, 0.0], [0.0, 0.0, 0.0]]),
        [[0.0, 0.0, 0.0], [0.0, 1 + 0j, 0.0]],
        np.zeros((2, 3), dtype=bool),
        np.full((2, 3), "0.1"),
    ):
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # no ComplexWarning: refused, not converted
            with pytest.raises(ValueError, match="actions must hold real numbers"):
                envs.step(non_real)
    with pytest.raises(ValueError, match="reset_mask"):
        envs.reset(options={"reset_mask": np.array([1, 0])})
    with pytest.raises(ValueError, match="unknown key"):
        envs.reset(seed=SEED + 50, options={"not_an_option": 1})
    assert np.array_equal(envs.step(np.zeros((2, 3)))[4]["time_s"], [0.1, 0.1]), (
        "a rejected reset must leave the envs untouched"
    )
    with pytest.raises(ValueError, match="seed"):
        envs.reset(seed=[1, 2, 3])
    bad = (
        ({"num_envs": 0}, "num_envs"),
        ({"autoreset_mode": "bogus"}, "autoreset_mode"),
        ({"render_mode": "human"}, "render_mode"),
        ({"speed": -1.0}, "speed"),
        ({"max_episode_steps": 0}, "max_episode_steps"),
        ({"fin_rate_limit_dps": 0.0}, "fin_rate_limit_dps"),
        ({"fin_rate_limit_dps": "40"}, "fin_rate_limit_dps"),
    )
    for kwargs, name in bad:
        with pytest.raises(ValueError, match=name):
            AUVAttitudeVectorEnv(**kwargs)
    with pytest.raises(TypeError):
        AUVAttitudeVectorEnv(2, not_an_argument=1)


# ---------------------------------------------------------------------------- SB3 adapter
sb3 = pytest.importorskip("stable_baselines3")


@pytest.fixture(scope="module")
def torch_single_thread():
    import torch

    torch.set_num_threads(1)
    return torch


def dummy_reference(n: int, max_steps: int):
    from stable_baselines3.common.vec_env import DummyVecEnv

    return DummyVecEnv([lambda: gym.make("AUVAttitude-v0", max_episode_steps=max_steps)] * n)


@pytest.mark.parametrize(
    "options", [{"duration_s": 1.5}, [{"duration_s": 1.0}, {"duration_s": 2.0}]]
)
def test_sb3_adapter_matches_dummy_vec_env(options):
    """reset returns obs only, step a 4-tuple; dones, rewards, terminal_observation,
    TimeLimit.truncated and reset_infos equal those of SB3's DummyVecEnv over gym.make envs."""
    from auv_env.rl.sb3_vec import SB3VecEnv

    n, max_steps = 2, 25
    venv = AUVAttitudeVectorEnv(n, max_episode_steps=max_steps, autoreset_mode="SameStep")
    ours, reference = SB3VecEnv(venv, info_keys=("error_norm",)), dummy_reference(n, max_steps)
    for vec in (ours, reference):
        vec.seed(SEED)
        vec.set_options(options)
    obs = ours.reset()
    assert isinstance(obs, np.ndarray) and obs.shape == (n, 18) and obs.dtype == np.float32
    assert np.array_equal(obs, reference.reset())
    for i in range(n):
        assert_same(ours.reset_infos[i], reference.reset_infos[i], "reset_infos")
    rng = np.random.default_rng(4)
    ends = 0
    for t in range(60):
        actions = random_actions(rng, n)
        result = ours.step(actions)
        assert len(result) == 4
        obs, rewards, dones, infos = result
        ref_obs, ref_rewards, ref_dones, ref_infos = reference.step(actions)
        assert np.array_equal(obs, ref_obs) and np.array_equal(dones, ref_dones), t
        assert rewards.dtype == ref_rewards.dtype and np.array_equal(rewards, ref_rewards), t
        for i in range(n):
            assert infos[i]["TimeLimit.truncated"] == ref_infos[i]["TimeLimit.truncated"]
            assert infos[i]["error_norm"] == ref_infos[i]["error_norm"]
            assert ("terminal_observation" in infos[i]) == dones[i]
            if dones[i]:
                ends += 1
                assert np.array_equal(
                    infos[i]["terminal_observation"], ref_infos[i]["terminal_observation"]
                )
                assert_same(ours.reset_infos[i], reference.reset_infos[i], "autoreset info")
    assert ends >= 4


def test_sb3_adapter_rejects_next_step_autoreset_and_partial_set_attr():
    from auv_env.rl.sb3_vec import SB3VecEnv, make_sb3_vec_env

    with pytest.raises(ValueError, match="autoreset_mode"):
        SB3VecEnv(AUVAttitudeVectorEnv(2))
    vec = make_sb3_vec_env(2, seed=0, monitor=False)
    assert vec.get_attr("control_dt") == [0.1, 0.1]
    assert vec.env_is_wrapped(gym.Wrapper) == [False, False]
    with pytest.raises(ValueError, match="indices"):
        vec.set_attr("render_mode", None, indices=[0])


class ErrorPenalty(gym.Wrapper):
    """A reward-shaping wrapper with its batched form, as make_sb3_vec_env requires."""

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        return obs, reward - 0.5 * info["error_norm"], terminated, truncated, info

    def batch_reward(self, rewards: np.ndarray, info: dict) -> np.ndarray:
        return rewards - 0.5 * info["error_norm"]


def test_sb3_reward_shaping_matches_make_vec_env_wrapper_class():
    """Shaped rewards equal DummyVecEnv's with the same wrapper_class; the monitor logs the
    unshaped episode return in both."""
    from stable_baselines3.common.env_util import make_vec_env

    from auv_env.rl.sb3_vec import make_sb3_vec_env

    kwargs = {"max_episode_steps": 12}
    ours = make_sb3_vec_env(2, seed=SEED, env_kwargs=kwargs, wrapper_class=ErrorPenalty)
    reference = make_vec_env(
        "AUVAttitude-v0", n_envs=2, seed=SEED, env_kwargs=kwargs, wrapper_class=ErrorPenalty
    )
    assert np.array_equal(ours.reset(), reference.reset())
    rng = np.random.default_rng(5)
    for _ in range(12):
        actions = random_actions(rng, 2)
        obs, rewards, dones, infos = ours.step(actions)
        ref_obs, ref_rewards, ref_dones, ref_infos = reference.step(actions)
        assert np.array_equal(obs, ref_obs) and np.array_equal(rewards, ref_rewards)
    assert dones.all() and ref_dones.all()
    for i in range(2):
        assert infos[i]["episode"]["l"] == ref_infos[i]["episode"]["l"] == 12
        assert infos[i]["episode"]["r"] == pytest.approx(ref_infos[i]["episode"]["r"], abs=1e-5)
    with pytest.raises(ValueError, match="wrapper_class"):
        make_sb3_vec_env(2, wrapper_class=lambda env: gym.wrappers.ClipReward(env, 0.0, 1.0))


def test_sb3_chains_with_and_without_shaping_have_the_same_shape():
    """SB3's sync_envs_normalization (EvalCallback) walks both chains in step: a shaped
    training env and an unshaped evaluation env from make_sb3_vec_env must sync, and the
    unshaped chain returns the env's own reward."""
    from stable_baselines3.common.vec_env import VecNormalize, sync_envs_normalization

    from auv_env.rl.sb3_vec import make_sb3_vec_env

    train = VecNormalize(make_sb3_vec_env(2, seed=0, wrapper_class=ErrorPenalty))
    evaluation = VecNormalize(make_sb3_vec_env(1, seed=5), training=False, norm_reward=False)
    train.reset()
    evaluation.reset()
    rng = np.random.default_rng(2)
    for _ in range(5):
        train.step(random_actions(rng, 2))
        _, rewards, _, _ = evaluation.step(random_actions(rng, 1))
        own = evaluation.unwrapped.step_rewards().astype(np.float32)
        assert np.array_equal(rewards, own)
    sync_envs_normalization(train, evaluation)
    assert train.obs_rms.count > 5
    assert np.array_equal(evaluation.obs_rms.mean, train.obs_rms.mean)
    assert np.array_equal(evaluation.obs_rms.var, train.obs_rms.var)


def test_ppo_learns_on_the_adapter(torch_single_thread):
    from stable_baselines3 import PPO

    from auv_env.rl.sb3_vec import make_sb3_vec_env

    vec = make_sb3_vec_env(2, seed=0, env_kwargs={"max_episode_steps": 50})
    model = PPO("MlpPolicy", vec, n_steps=64, batch_size=64, n_epochs=1, device="cpu", seed=0)
    model.learn(128)
    assert model.num_timesteps >= 128
    # VecMonitor saw finished (time-limited) episodes of the right length
    assert len(model.ep_info_buffer) >= 2 and model.ep_info_buffer[0]["l"] == 50


def test_the_step_breakdown_of_bench_env_runs_and_its_rows_add_up():
    """bench_env's breakdown (a smoke run, 32 envs, short windows; no speed is asserted): the
    Python row is the step minus the compiled call, and the last row the call minus the RK4
    of its blocks, in the printed microseconds."""
    from auv_bench.analysis import env_speed

    settings = env_speed.Settings(
        window_s=0.02, repeats=1, sizes=(32,), sb3_sizes=(), sb3_timesteps=0
    )
    results: dict[str, float] = {}
    lines = env_speed.breakdown_table(settings, results)
    assert lines[0].startswith("| batched step, 32 envs, 1 thread |") and len(lines) == 8
    us = [float(line.split("|")[2]) for line in lines[2:]]
    limit, step, python, call, rk4, rest = us
    assert all(x > 0 for x in (limit, step, call, rk4))
    assert python == pytest.approx(step - call, abs=2e-3)
    assert rest == pytest.approx(call - rk4, abs=2e-3)
    # the limit's row gives its share of the step (the printed figures are rounded)
    share = float(lines[2].split("|")[3].strip(" %"))
    assert share == pytest.approx(100 * limit / step, abs=1.0)
    assert set(results) == {"step_us", "call_us", "rk4_us", "limit_us"}


def test_bench_env_runs_table_gives_every_runs_ratios_and_their_median():
    """bench_env --runs: one column per run of the three target ratios, computed from each
    run's own figures, and the median (synthetic figures, no timing)."""
    from auv_bench.analysis import env_speed

    runs = [
        {"single_ratio": r, "limit_us": 1.5, "step_us": step, "batched_1_1024": one,
         "batched_many_1024": many}
        for r, step, one, many in ((1.5, 2.5, 400_000, 700_000), (1.7, 2.0, 460_000, 800_000),
                                   (1.6, 3.0, 300_000, 600_000))
    ]  # fmt: skip
    lines = env_speed.runs_table(runs)
    assert lines[0] == "| same-run ratio (target) | run 1 | run 2 | run 3 | median |"
    assert lines[2].endswith("| 1.50x | 1.70x | 1.60x | 1.60x |")
    assert lines[3].endswith("| 60% | 75% | 50% | 60% |")  # 1.5 us / 2.5 us = 60 %
    assert lines[4].endswith("| 1.75x | 1.74x | 2.00x | 1.75x |")


def test_batched_step_takes_the_bundles_fields_in_order():
    """control_step_batch takes its arrays one by one (numba 0.58 types some tuples of arrays
    through Python at every call); its parameters must be the fields of
    physics_step.BATCH_BUNDLES in order, then ``serial``, or the env's ``*bundle`` call would
    bind arrays to the wrong names (those named like a field of an earlier bundle carry a
    prefix)."""
    import inspect

    from auv_env import physics_step

    names = list(inspect.signature(physics_step.control_step_batch.py_func).parameters)
    fields = [f for bundle in physics_step.BATCH_BUNDLES for f in bundle._fields]
    assert names[-1] == "serial"
    assert len(names) - 1 == len(fields)
    for name, field in zip(names[:-1], fields, strict=True):
        assert name == field or name in (f"ep_{field}", f"res_{field}"), (name, field)
    assert len(set(names)) == len(names)
    # copy_results reads the step outputs and clocks by the bundles' names
    copy_names = list(inspect.signature(physics_step.copy_results.py_func).parameters)
    assert copy_names[-5:] == [f"res_{f}" if f in ("obs", "info") else f
                               for f in physics_step.StepResults._fields]  # fmt: skip
    assert set(copy_names[2:-5]) <= set(physics_step.StepOutputs._fields) | set(
        physics_step.Episodes._fields
    )


def test_parallel_step_leaves_the_callers_chunk_size(monkeypatch):
    """The parallel step hands its ranges out one at a time (numba's parallel chunk size 1)
    and gives the calling thread's own setting back, whatever it was."""
    if numba.config.NUMBA_NUM_THREADS < 2 or vector_env._threading_layer() == "workqueue":
        pytest.skip("needs two numba threads on a layer the parallel step runs on")
    monkeypatch.setattr(vector_env, "PARALLEL_MIN_ENVS", 1)
    seen = []  # (chunk size during the launch, serial) of each compiled call
    kernel = vector_env.control_step_batch

    def recording(*args):
        seen.append((numba.get_parallel_chunksize(), args[-1]))
        kernel(*args)

    monkeypatch.setattr(vector_env, "control_step_batch", recording)
    envs = AUVAttitudeVectorEnv(2 * LANES)
    envs.reset(seed=SEED)
    previous, threads = numba.get_parallel_chunksize(), numba.get_num_threads()
    numba.set_num_threads(2)  # an earlier test may have left one
    try:
        for size in (0, 3):
            numba.set_parallel_chunksize(size)
            envs.step(np.zeros((2 * LANES, 3)))
            assert numba.get_parallel_chunksize() == size
            assert seen[-1] == (1, False)  # the parallel path, ranges one at a time
    finally:
        numba.set_parallel_chunksize(previous)
        numba.set_num_threads(threads)


def test_bench_env_times_episode_starts_of_both_envs():
    """bench_env's episode-start table (a smoke run with short windows; no speed is asserted):
    one row per env, positive microseconds, the figures it prints are those it records."""
    from auv_bench.analysis import env_speed

    settings = env_speed.Settings(
        window_s=0.02, repeats=1, sizes=(32,), sb3_sizes=(), sb3_timesteps=0
    )
    results: dict[str, float] = {}
    lines = env_speed.episode_start_table(settings, results)
    assert len(lines) == 4 and lines[0].startswith("| episode start")
    single, batched = (float(line.split("|")[2]) for line in lines[2:])
    assert single == round(results["start_single_us"]) and single > 0
    assert batched == round(results["start_batched_us"]) and batched > 0
    assert f"batched env of {env_speed.START_BATCH}" in lines[3]
