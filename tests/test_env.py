"""AUVAttitude-v0 against the Gymnasium and SB3 contracts, and its task semantics."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env

import auv_env
from auv_env import SCENARIOS, VEHICLE_PRESETS, design_model

DEG = np.pi / 180


def make(**kwargs):
    return gym.make("AUVAttitude-v0", **kwargs)


@pytest.mark.parametrize("vehicle", VEHICLE_PRESETS)
@pytest.mark.parametrize("scenario", SCENARIOS)
def test_gymnasium_env_checker(vehicle, scenario):
    env = make(vehicle=vehicle, scenario=scenario)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the checker's warnings count as failures here
        gym_check_env(env.unwrapped, skip_render_check=True)
    env.close()


@pytest.mark.parametrize("vehicle", VEHICLE_PRESETS)
@pytest.mark.parametrize("scenario", SCENARIOS)
def test_sb3_env_checker(vehicle, scenario):
    sb3_env_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    env = auv_env.AUVAttitudeEnv(vehicle=vehicle, scenario=scenario, sensor_noise=1.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3_env_checker.check_env(env, warn=True)


# the checker also opens the "human" mode, which warns on this headless machine by design
@pytest.mark.filterwarnings("ignore:render_mode='human' without a display")
def test_render_modes_pass_checker_and_return_images():
    env = make(render_mode="rgb_array", scenario="paper-exp1")
    gym_check_env(env.unwrapped)
    env.reset(seed=0)
    for _ in range(3):
        env.step(env.action_space.sample())
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.std() > 0  # not a blank picture
    env.close()


def test_registration_forms():
    assert isinstance(gym.make("auv_env:AUVAttitude-v0").unwrapped, auv_env.AUVAttitudeEnv)
    env = make()
    assert env.unwrapped.obs_names == auv_env.OBS_NAMES
    assert len(auv_env.OBS_NAMES) == env.observation_space.shape[0]
    assert env.unwrapped.fin_limit_rad == pytest.approx(20 * DEG)
    a, b = env.unwrapped.design_model()
    np.testing.assert_array_equal(b, design_model("vt690_rev12")[1])
    assert a.shape == (6, 6)


def _rollout(env, seed: int, n: int, actions: np.ndarray):
    obs, info = env.reset(seed=seed)
    out = [obs]
    for k in range(n):
        obs, reward, terminated, truncated, info = env.step(actions[k])
        out.append(np.concatenate([obs, [reward, terminated, truncated], info["f_true"]]))
        if terminated or truncated:
            break
    return np.concatenate(out)


def test_seeded_episodes_are_identical_and_seeds_differ():
    actions = np.random.default_rng(1).uniform(-1, 1, size=(400, 3))
    kwargs = dict(scenario="random", sensor_noise=1.0, hydro_perturbation=0.3)
    a = _rollout(make(**kwargs), 7, 400, actions)
    b = _rollout(make(**kwargs), 7, 400, actions)
    c = _rollout(make(**kwargs), 8, 400, actions)
    np.testing.assert_array_equal(a, b)
    assert a.shape != c.shape or np.any(a != c)


def test_observations_do_not_share_memory():
    env = make()
    obs0, info0 = env.reset(seed=0)
    obs1, _, _, _, info1 = env.step(np.zeros(3, dtype=np.float32))
    obs2, _, _, _, info2 = env.step(np.ones(3, dtype=np.float32))
    assert not np.shares_memory(obs0, obs1) and not np.shares_memory(obs1, obs2)
    assert not np.shares_memory(info1["f_true"], info2["f_true"])
    assert not np.shares_memory(info1["command"], info2["command"])
    before = obs1.copy()
    obs2[:] = 99.0  # a user mutating an observation changes nothing inside the env
    env.step(np.zeros(3, dtype=np.float32))
    np.testing.assert_array_equal(obs1, before)


@pytest.mark.parametrize(
    "action, match",
    [
        (np.zeros(2), "shape"),
        (np.zeros((1, 3)), "shape"),
        (np.array([0.0, np.nan, 0.0]), "finite"),
        (np.array([np.inf, 0.0, 0.0]), "finite"),
        (np.array([0.5 + 0.25j, 0.0, 0.0]), "real numbers"),
        (np.zeros(3, dtype=np.complex64), "real numbers"),
        ([0.0, 1j, 0.0], "real numbers"),
        (np.array([True, False, True]), "real numbers"),
        (np.array(["0.1", "0", "0"]), "real numbers"),
        (np.array([0.1, None, 0.0], dtype=object), "real numbers"),
    ],
)
def test_bad_actions_raise(action, match):
    env = make()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=match):
        env.unwrapped.step(action)


def test_a_complex_action_is_refused_before_anything_changes():
    # NumPy would drop the imaginary part with a warning; the env raises its ValueError instead
    env, ref = make(), make()
    env.reset(seed=3)
    ref.reset(seed=3)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no ComplexWarning either
        with pytest.raises(ValueError, match="real numbers"):
            env.step(np.array([0.2 + 0.0j, 0.1, 0.0]))
    # the env is unchanged, and plain real actions (lists, ints, float16) still work
    for action in ([0.2, 0.1, 0], np.array([1, 0, -1]), np.array([0.5, 0.25, 0.0], np.float16)):
        a, b = env.step(action), ref.step(np.array(action, dtype=np.float64))
        np.testing.assert_array_equal(a[0], b[0])
        assert a[1] == b[1]


def test_out_of_range_actions_are_clipped():
    big = np.array([5.0, -7.0, 3.0])
    a = make(scenario="paper-exp1")
    b = make(scenario="paper-exp1")
    a.reset(seed=0)
    b.reset(seed=0)
    obs_a, *_ = a.unwrapped.step(big)
    obs_b, *_ = b.unwrapped.step(np.clip(big, -1, 1))
    np.testing.assert_array_equal(obs_a, obs_b)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(vehicle="vt999"), "valid presets"),
        (dict(scenario="paper-exp3"), "valid scenarios"),
        (dict(render_mode="ascii"), "render_mode"),
        (dict(physics_dt=0.03), "physics_dt"),
        (dict(speed=-1.0), "speed"),
        (dict(sensor_noise=-0.1), "sensor_noise"),
        (dict(hydro_perturbation=1.5), "hydro_perturbation"),
        (dict(reward_weights={"pich": 1.0}), "unknown key"),
    ],
)
def test_bad_constructor_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        auv_env.AUVAttitudeEnv(**kwargs)


def test_unknown_keyword_is_an_error():
    with pytest.raises(TypeError):
        auv_env.AUVAttitudeEnv(fin_limit=0.3)


@pytest.mark.parametrize(
    "options, match",
    [
        ({"sceanrio": "random"}, "unknown key"),
        ({"duration_s": -5.0}, "duration_s"),
        ({"commands": [[1.0, 0, 0, 0]]}, "start at 0"),
        ({"commands": [[0.0, 0, 0]]}, "shape"),
        ({"buoyancy": [[0.0, 0.7]]}, "buoyancy"),
    ],
)
def test_bad_reset_options(options, match):
    env = make()
    with pytest.raises(ValueError, match=match):
        env.reset(seed=0, options=options)


def test_paper_scenarios_run_to_full_length_with_the_buoyancy_switch():
    env = make(scenario="paper-exp2")
    obs, info = env.reset(seed=0)
    assert info["buoyancy_fraction"] == pytest.approx(0.01)
    assert obs[10] == pytest.approx(5 * DEG) and obs[11] == pytest.approx(10 * DEG)
    steps, events, truncated, terminated = 0, [], False, False
    while not (truncated or terminated):
        obs, _, terminated, truncated, info = env.step(np.zeros(3, dtype=np.float32))
        steps += 1
        if info["buoyancy_event"]:
            events.append((steps, info["buoyancy_fraction"]))
        assert env.observation_space.contains(obs)
    assert truncated and not terminated
    assert steps == 13000  # 1300 s at 10 Hz
    assert events == [(6500, pytest.approx(-0.01))]
    # with zero fins and +-1 % buoyancy the vehicle leaves its start depth: no surface is modelled
    assert abs(info["depth_m"] - 100.0) > 5.0


def test_scripted_commands_and_events_via_options():
    env = make(scenario="random")
    commands = [[0.0, 0.0, 0.1, 0.2], [3.0, 0.0, -0.1, -0.2]]
    obs, info = env.reset(
        seed=0,
        options={
            "commands": commands,
            "buoyancy": [[0, 0.0], [2.0, 0.02]],
            "duration_s": 5.0,
            "initial_heading": 0.5,
        },
    )
    assert obs[2] == pytest.approx(0.5, abs=1e-6)
    seen = []
    done = False
    while not done:
        obs, _, term, trunc, info = env.step(np.zeros(3, dtype=np.float32))
        seen.append(
            (round(info["time_s"], 1), obs[10], info["buoyancy_fraction"], info["command_changed"])
        )
        done = term or trunc
    assert trunc and len(seen) == 50
    assert seen[19][2] == pytest.approx(0.02) and seen[18][2] == pytest.approx(0.0)
    assert seen[29][1] == pytest.approx(-0.1) and seen[29][3] and not seen[28][3]


def test_random_scenario_commands_stay_in_the_envelope():
    env = make(scenario="random")
    for seed in range(5):
        env.reset(seed=seed)
        scen = env.unwrapped._scenario
        assert np.all(np.abs(scen.commands.values[:, 1]) <= 20 * DEG + 1e-12)
        assert np.all(np.abs(scen.buoyancy.values) <= 0.01 + 1e-12)
        assert scen.duration_s == 200.0


def test_leaving_the_envelope_terminates_with_a_flag():
    env = make(scenario="paper-exp1")
    env.reset(seed=0)
    for _ in range(2000):
        obs, reward, terminated, truncated, info = env.step(
            np.array([0.0, 1.0, 0.0], dtype=np.float32)
        )
        if terminated:
            break
    assert terminated and info["attitude_envelope_exceeded"] and not info["numerical_failure"]
    assert np.all(np.isfinite(obs)) and env.observation_space.contains(obs)


def test_numerical_blow_up_ends_the_episode_with_a_flag_and_finite_observation():
    env = make(scenario="paper-exp1")
    obs0, _ = env.reset(seed=0)
    env.unwrapped._state[10] = 1e12  # absurd roll rate: the integration diverges
    obs, reward, terminated, truncated, info = env.step(np.zeros(3, dtype=np.float32))
    assert terminated and info["numerical_failure"]
    assert np.all(np.isfinite(obs)) and np.isfinite(reward)
    np.testing.assert_array_equal(obs, obs0)  # the last valid observation


def test_reward_terms_and_info_contents():
    env = make(scenario="paper-exp1")
    _, info = env.reset(seed=0)
    obs, reward, _, _, info = env.step(np.array([0.0, 0.5, -0.5], dtype=np.float32))
    assert reward == pytest.approx(
        info["reward_tracking"] - info["reward_effort"] - info["reward_smoothness"]
    )
    w = env.unwrapped.reward_weights
    e = info["tracking_error"]
    expected = sum(
        wi * np.exp(-abs(ei) / w.sigma_rad)
        for wi, ei in zip((w.roll, w.pitch, w.yaw), e, strict=True)
    )
    assert info["reward_tracking"] == pytest.approx(expected)
    np.testing.assert_allclose(obs[12:15], e, atol=1e-6)  # obs errors = attitude - command
    assert info["error_norm"] == pytest.approx(np.linalg.norm(e))
    np.testing.assert_allclose(info["applied_virtual_rad"], [0.0, 0.5 * 20 * DEG, -0.5 * 20 * DEG])
    np.testing.assert_allclose(obs[15:18], [0.0, 0.5, -0.5], atol=1e-6)
    assert -0.15 <= reward <= 1.0


def test_f_true_is_the_matched_uncertainty_of_the_design_model():
    """x_dot = A x + B (delta + f): finite differences of the Euler rates recover B (delta + f)."""
    env = make(scenario="paper-exp1", physics_dt=0.001, control_dt=0.001)
    env.reset(seed=0)
    action = np.array([0.1, 0.4, -0.3], dtype=np.float32)
    _, b = env.unwrapped.design_model()
    obs1, _, _, _, info1 = env.step(action)
    obs2, _, _, _, info2 = env.step(action)
    rate_dot = (obs2[3:6].astype(float) - obs1[3:6].astype(float)) / 0.001
    predicted = b[3:6] @ (
        0.5
        * (
            info1["applied_virtual_rad"]
            + info1["f_true"]
            + info2["applied_virtual_rad"]
            + info2["f_true"]
        )
    )
    # float32 observations limit the finite difference to ~1e-7 / 1e-3 = 1e-4 rad/s^2
    np.testing.assert_allclose(rate_dot, predicted, atol=5e-4)


def test_fin_lag_delays_the_fins():
    env = make(scenario="paper-exp1", fin_time_constant=0.5)
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([0.0, 1.0, 0.0], dtype=np.float32))
    applied = info["applied_virtual_rad"][1]
    assert 0.05 < applied < 20 * DEG * 0.5  # first-order lag: 1 - exp(-0.1 / 0.5) of the way


def test_sensor_noise_changes_only_measured_entries():
    quiet = make(scenario="paper-exp1")
    noisy = make(scenario="paper-exp1", sensor_noise=5.0)
    a, _ = quiet.reset(seed=0)
    b, _ = noisy.reset(seed=0)
    assert np.any(a[0:9] != b[0:9])
    np.testing.assert_array_equal(a[9:12], b[9:12])
    assert np.max(np.abs(a[0:3] - b[0:3])) < 5 * 5 * 0.2 * DEG


_PLAIN_PYTHON_RUN = """
import json, sys
import numpy as np, gymnasium as gym, auv_env
out = {}
for tau, rate in ((0.0, None), (0.05, None), (0.0, 40.0), (0.05, 40.0)):
    env = gym.make(
        "AUVAttitude-v0", fin_time_constant=tau, fin_rate_limit_dps=rate, hydro_perturbation=0.2
    )
    rows = [env.reset(seed=3)[0]]
    for a in ([0.3, -0.2, 0.5], [-1.0, 0.4, 0.1], [0.0, 1.2, -0.7]):
        obs, reward, _, _, info = env.step(np.array(a, dtype=np.float32))
        rows += [obs, [reward, info["rate_limited"]]]
    out[f"{tau} {rate}"] = np.concatenate(rows).astype(np.float64).tolist()
envs = gym.make_vec(
    "AUVAttitude-v0", num_envs=3, fin_time_constant=0.05, fin_rate_limit_dps=30.0
)
envs.reset(seed=1)
obs, rewards, *_ = envs.step(np.full((3, 3), 0.4, dtype=np.float32))
out["vec"] = np.concatenate([obs.ravel(), rewards]).astype(np.float64).tolist()
json.dump(out, sys.stdout)
"""


def test_plain_python_mode_runs_the_same_numbers():
    """NUMBA_DISABLE_JIT=1 runs the same source as plain Python (for debugging): no warning
    (e.g. no division by zero in the fin-lag select) and the same numbers as the compiled env."""
    import json
    import os
    import subprocess
    import sys

    def run(disable_jit: bool) -> dict:
        env = {**os.environ, "NUMBA_DISABLE_JIT": "1" if disable_jit else "0"}
        done = subprocess.run(
            [sys.executable, "-W", "error::RuntimeWarning", "-c", _PLAIN_PYTHON_RUN],
            env=env,
            capture_output=True,
            text=True,
            timeout=600,
        )
        assert done.returncode == 0, done.stderr[-2000:]
        return json.loads(done.stdout)

    plain, compiled = run(True), run(False)
    assert plain.keys() == compiled.keys()
    for key in compiled:
        assert np.array_equal(plain[key], compiled[key]), key


# ----------------------------------------------------------------------------- fin rate limit
RATE_DPS = 40.0


def _full_rollout(env, seed: int, n: int, actions: np.ndarray, options=None) -> list:
    """Every output of a seeded run (reset and steps, autoresetting), infos included."""
    out = [env.reset(seed=seed, options=options)]
    for k in range(n):
        out.append(env.step(actions[k]))
        if out[-1][2] or out[-1][3]:
            out.append(env.reset())
    return out


def _assert_same_run(a: list, b: list) -> None:
    from gymnasium.utils.env_checker import data_equivalence

    assert len(a) == len(b)
    for t, (x, y) in enumerate(zip(a, b, strict=True)):
        assert data_equivalence(x, y, exact=True), t


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(scenario="random"),
        dict(scenario="random-2pct", fin_time_constant=0.05, sensor_noise=1.0),
        dict(scenario="random", hydro_perturbation=0.3, max_attitude_deg=10.0),
    ],
)
def test_no_rate_limit_is_the_env_without_the_argument(kwargs):
    """fin_rate_limit_dps=None is bit for bit the env built without it (obs, rewards, flags,
    every info entry), over episode ends; rate_limited is then always False."""
    actions = np.random.default_rng(3).uniform(-1.2, 1.2, size=(300, 3))
    plain = _full_rollout(make(**kwargs), 5, 300, actions)
    explicit = _full_rollout(make(fin_rate_limit_dps=None, **kwargs), 5, 300, actions)
    _assert_same_run(plain, explicit)
    assert not any(out[-1]["rate_limited"] for out in explicit)
    assert make(**kwargs).unwrapped.fin_rate_limit_dps is None


@pytest.mark.parametrize("tau", [0.0, 0.05])
def test_huge_rate_limit_equals_the_unlimited_env(tau):
    actions = np.random.default_rng(4).uniform(-1.2, 1.2, size=(200, 3))
    kwargs = dict(scenario="random", fin_time_constant=tau, max_attitude_deg=10.0)
    free = _full_rollout(make(**kwargs), 6, 200, actions)
    limited = _full_rollout(make(fin_rate_limit_dps=1e6, **kwargs), 6, 200, actions)
    _assert_same_run(free, limited)


def test_rate_limited_step_ramps_at_the_limit_without_overshoot():
    """R = 40 deg/s, a 20 deg step from 0 on the elevator channel (port +20, starboard -20
    deg): the fins ramp by R x 0.1 s = 4 deg per control period, reach 20 deg after 0.5 s and
    hold it; info and the observation report the fins reached."""
    env = make(scenario="paper-exp1", fin_rate_limit_dps=RATE_DPS)
    assert env.unwrapped.fin_rate_limit_dps == RATE_DPS
    _, info = env.reset(seed=0, options={"buoyancy": [[0.0, 0.0]]})
    assert np.array_equal(info["fins_rad"], np.zeros(4))  # the neutral trim: fins at 0
    assert not info["rate_limited"]
    step = np.array([0.0, 1.0, 0.0], dtype=np.float32)
    for k in range(1, 11):
        obs, _, _, _, info = env.step(step)
        expected = min(4.0 * k, 20.0) * DEG
        fins = info["fins_rad"]
        np.testing.assert_allclose(fins, [0.0, 0.0, expected, -expected], rtol=0, atol=1e-12)
        assert np.all(np.abs(fins) <= 20 * DEG)  # never beyond the command
        np.testing.assert_allclose(
            info["applied_virtual_rad"], [0.0, expected, 0.0], rtol=0, atol=1e-12
        )
        np.testing.assert_allclose(obs[15:18], [0.0, expected / (20 * DEG), 0.0], atol=1e-6)
        assert info["rate_limited"] == (k <= 5), k
        if k >= 6:  # held at the command, which is the position limit
            assert fins[2] == 20 * DEG and info["saturated"]
        else:
            assert info["saturated"] == (k == 5), k


@pytest.mark.parametrize("tau", [0.0, 0.05])
def test_rate_limit_holds_for_every_fin_in_a_random_run(tau):
    env = make(scenario="random", fin_rate_limit_dps=RATE_DPS, fin_time_constant=tau)
    _, info = env.reset(seed=1)
    bound = RATE_DPS * DEG * env.unwrapped.control_dt + 1e-12
    rng = np.random.default_rng(5)
    fins, largest, n_limited = info["fins_rad"], 0.0, 0
    for _ in range(400):
        _, _, terminated, truncated, info = env.step(rng.uniform(-1, 1, 3))
        moved = np.abs(info["fins_rad"] - fins)
        assert np.all(moved <= bound), moved.max() / bound
        np.testing.assert_allclose(
            info["applied_virtual_rad"], auv_env.fins.unmix(info["fins_rad"]), atol=1e-15
        )
        largest, n_limited = max(largest, moved.max()), n_limited + info["rate_limited"]
        fins = info["fins_rad"]
        if terminated or truncated:
            _, info = env.reset()
            fins = info["fins_rad"]
    assert largest > 0.99 * RATE_DPS * DEG * 0.1 and n_limited > 100


@pytest.mark.parametrize("tau", [0.0, 0.05])
def test_checkers_pass_with_the_rate_limit(tau):
    sb3_env_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    env = make(scenario="random", fin_rate_limit_dps=RATE_DPS, fin_time_constant=tau)
    single = auv_env.AUVAttitudeEnv(fin_rate_limit_dps=RATE_DPS, fin_time_constant=tau)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        gym_check_env(env.unwrapped, skip_render_check=True)
        sb3_env_checker.check_env(single, warn=True)


@pytest.mark.parametrize(
    "value", [0, 0.0, -40.0, float("nan"), float("inf"), -float("inf"), True, "40", np.bool_(1)]
)
def test_bad_rate_limits_raise(value):
    pattern = r"fin_rate_limit_dps must be None \(no rate limit\) or a finite number > 0"
    with pytest.raises(ValueError, match=pattern) as raised:
        auv_env.AUVAttitudeEnv(fin_rate_limit_dps=value)
    assert repr(value) in str(raised.value)
    with pytest.raises(ValueError, match="fin_rate_limit_dps"):
        gym.make("AUVAttitude-v0", fin_rate_limit_dps=value)


def test_rate_limit_accepts_real_numbers():
    for value in (40, 40.0, np.float32(40.0), np.int64(40), 1e-3, 1e6):
        env = auv_env.AUVAttitudeEnv(fin_rate_limit_dps=value)
        assert type(env.fin_rate_limit_dps) is float and env.fin_rate_limit_dps == float(value)


def test_one_config_for_the_single_and_the_batched_env():
    """``EnvConfig`` is the one validated configuration: an env made from it equals the env
    made from the same keyword arguments bit for bit, in gym.make and gym.make_vec; the batched
    env checks its arguments with the same messages; a config and other task arguments at once
    are refused."""
    from auv_env.config import EnvConfig
    from auv_env.env import AUVAttitudeEnv
    from auv_env.vector_env import AUVAttitudeVectorEnv

    ENV_ID = "AUVAttitude-v0"
    kwargs = {"scenario": "paper-like", "fin_rate_limit_dps": 40.0, "sensor_noise": 1.0,
              "hydro_perturbation": 0.2, "action_delay_steps": 1}  # fmt: skip
    config = EnvConfig(**kwargs)
    assert config.as_kwargs()["fin_rate_limit_dps"] == 40.0 and config.n_substeps == 10
    a, b = gym.make(ENV_ID, config=config), gym.make(ENV_ID, **kwargs)
    assert a.unwrapped.config == b.unwrapped.config == config
    vec = gym.make_vec(ENV_ID, 2, vectorization_mode="vector_entry_point", config=config)
    assert vec.unwrapped.config == config
    oa, _ = a.reset(seed=4)
    ob, _ = b.reset(seed=4)
    ov, _ = vec.reset(seed=4)
    np.testing.assert_array_equal(oa, ob)
    np.testing.assert_array_equal(ov[0], oa)
    rng = np.random.default_rng(0)
    for _ in range(30):
        action = rng.uniform(-1, 1, 3).astype(np.float32)
        ra, rb = a.step(action), b.step(action)
        rv = vec.step(np.stack([action, action]))
        np.testing.assert_array_equal(ra[0], rb[0])
        np.testing.assert_array_equal(rv[0][0], ra[0])
        assert ra[1] == rb[1] == rv[1][0]
    with pytest.raises(ValueError, match=r"not both: got config and \['speed'\]"):
        AUVAttitudeEnv(config=config, speed=1.0)
    with pytest.raises(ValueError, match=r"not both: got config and \['scenario', 'speed'\]"):
        AUVAttitudeVectorEnv(2, scenario="random-2pct", config=config, speed=1.0)
    with pytest.raises(ValueError, match="config must be an auv_env.config.EnvConfig"):
        AUVAttitudeEnv(config=kwargs)
    for bad, match in [({"speed": -1.0}, "speed must be a positive"),
                       ({"physics_dt": 0.03}, "must divide control_dt"),
                       ({"scenario": "nope"}, "scenario='nope' is not known")]:  # fmt: skip
        for make in (EnvConfig, AUVAttitudeEnv, lambda **k: AUVAttitudeVectorEnv(2, **k)):
            with pytest.raises(ValueError, match=match):
                make(**bad)
    with pytest.raises(TypeError, match=r"unknown env argument\(s\) \['sped'\]"):
        AUVAttitudeVectorEnv(2, sped=1.0)


def test_the_privileged_observation_is_the_truth_appended_to_the_sensors():
    """``privileged_obs=True`` (an oracle's input): the first 18 entries are the plain env's
    bit for bit, then the true buoyancy fraction of the step (it follows a scripted switch) and
    each hydrodynamic coefficient's relative change of the episode's draw."""
    from auv_env.dynamics.params import hydrodynamic_coefficient_names
    from auv_env.task.observation import PRIVILEGED_NAMES

    kwargs = {"scenario": "random-2pct", "hydro_perturbation": 0.3}
    oracle, plain = make(privileged_obs=True, **kwargs), make(**kwargs)
    assert oracle.observation_space.shape == (18 + len(PRIVILEGED_NAMES),)
    assert oracle.unwrapped.obs_names[18:] == PRIVILEGED_NAMES
    options = {"buoyancy": [[0.0, 0.01], [0.75, -0.015]], "duration_s": 3.0}
    o, info = oracle.reset(seed=3, options=options)
    p, _ = plain.reset(seed=3, options=options)
    params, nominal = oracle.unwrapped.params, oracle.unwrapped.nominal_params
    names = hydrodynamic_coefficient_names()
    expected = [
        getattr(params, n) / getattr(nominal, n) - 1.0 if getattr(nominal, n) else 0.0
        for n in names
    ]
    np.testing.assert_allclose(o[19:], expected, atol=1e-6)
    assert np.abs(o[19:]).max() <= 0.3 + 1e-6 and np.abs(o[19:]).max() > 0.05
    for _ in range(12):
        np.testing.assert_array_equal(o[:18], p)
        assert o[18] == np.float32(info["buoyancy_fraction"])
        o, _, _, _, info = oracle.step(np.array([0.2, -0.1, 0.3], np.float32))
        p, *_ = plain.step(np.array([0.2, -0.1, 0.3], np.float32))
    assert o[18] == np.float32(-0.015)  # after the switch at 0.75 s
    gym_check_env(oracle.unwrapped, skip_render_check=True)
    with pytest.raises(ValueError, match="privileged_obs must be True or False, got 1"):
        make(privileged_obs=1)


def test_compile_notice_only_when_the_numba_cache_is_cold(monkeypatch, tmp_path, capsys):
    """The 'compiling the vehicle model' notice shows once per process, and only when no kernel
    of the physics module is cached yet (it showed on every start, its cache check looked for
    files of a renamed kernel)."""
    import numba

    from auv_env import physics_step

    monkeypatch.setattr(numba.config, "CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(physics_step, "_ANNOUNCED", [])
    monkeypatch.delenv("NUMBA_DISABLE_JIT", raising=False)
    physics_step.announce_compile_once()
    physics_step.announce_compile_once()  # once per process
    assert capsys.readouterr().err.count("compiling the vehicle model") == 1

    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "physics_step.control_step_one-415.py311.nbi").write_bytes(b"")
    monkeypatch.setattr(physics_step, "_ANNOUNCED", [])
    physics_step.announce_compile_once()
    assert "compiling" not in capsys.readouterr().err
