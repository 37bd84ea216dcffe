"""Reliability: every input works or fails clearly, episode time never drifts, the MRAC stays
finite and bounded under noise (one test per finding of the input audit and the soak)."""

from __future__ import annotations

import hashlib
import json
import math
import re
import zipfile
from pathlib import Path

import numpy as np
import pytest

from auv_env.dynamics.params import vehicle_params
from auv_env.env import AUVAttitudeEnv, episode_steps
from auv_env.task.observation import NOISE_STD
from auv_env.vector_env import AUVAttitudeVectorEnv
from controllers import (
    RKHSMRAC,
    ClassicMRAC,
    MRACState,
    NonFiniteError,
    PolicyFileError,
    noise_dead_zone,
)
from controllers.mrac.files import _metadata_checksum

ROOT = Path(__file__).resolve().parents[1]


def _steps(env, n, rng=None, action=None):
    """Step ``n`` times (random actions unless ``action``); the last info and whether a
    numerical failure occurred."""
    rng = rng or np.random.default_rng(0)
    failed = False
    for _ in range(n):
        a = rng.uniform(-1, 1, 3) if action is None else action
        _, _, terminated, truncated, info = env.step(a)
        failed |= info["numerical_failure"]
        if terminated or truncated:
            env.reset()
    return info, failed


# ----------------------------------------------------------------------------- accepted, wrong
@pytest.mark.parametrize("speed", [5.0, 8.0])
def test_high_speed_episodes_run_and_bounds_follow_speed(speed):
    env = AUVAttitudeEnv(speed=speed, scenario="paper-exp2")
    obs, _ = env.reset(seed=0)
    assert env.observation_space.high[6] >= 2 * speed and env.observation_space.contains(obs)
    info, failed = _steps(env, 100, action=np.zeros(3))
    assert not failed and info["speed_mps"] == pytest.approx(speed, rel=0.05)
    with pytest.raises(ValueError, match=r"speed must be in \(0, 10"):
        AUVAttitudeEnv(speed=11.0)


def test_default_bounds_unchanged():
    assert AUVAttitudeEnv().observation_space.high[6:9].tolist() == [5.0, 5.0, 5.0]


@pytest.mark.parametrize("tau", [1e-4, 1e-3, 3e-3])
def test_short_fin_lag_is_stable(tau):
    env = AUVAttitudeEnv(fin_time_constant=tau)
    env.reset(seed=1)
    _, failed = _steps(env, 60)
    assert not failed


def test_fin_lag_is_the_exact_first_order_solution():
    tau = 0.05
    env = AUVAttitudeEnv(fin_time_constant=tau, scenario="paper-exp1")
    _, info0 = env.reset(seed=0)
    fins0 = info0["fins_rad"]
    action = np.array([0.1, 0.3, -0.2])
    _, _, _, _, info = env.step(action)
    cmd = env.fin_limit_rad * np.array([0.1 - -0.2, 0.1 + -0.2, 0.1 + 0.3, 0.1 - 0.3])
    expected = cmd + (fins0 - cmd) * math.exp(-env.control_dt / tau)
    assert np.allclose(info["fins_rad"], expected, rtol=0, atol=1e-12)


@pytest.mark.parametrize(
    "commands, axis", [([[0, 0, 3.0, 0]], "pitch"), ([[0, 1e10, 0, 0]], "roll")]
)
def test_commands_beyond_the_observation_bound_are_rejected(commands, axis):
    env = AUVAttitudeEnv()
    with pytest.raises(ValueError, match=f"{axis} commands must lie within"):
        env.reset(seed=0, options={"commands": commands})


def _small_mrac(env, **settings):
    return RKHSMRAC.from_env(env, n_centers=27, **settings)


@pytest.mark.filterwarnings("ignore:invalid value encountered:RuntimeWarning")  # the overflow
def test_mrac_rejects_an_overflowing_step_and_keeps_working():
    env = AUVAttitudeEnv(scenario="paper-exp2")
    policy = _small_mrac(env)
    obs, _ = env.reset(seed=0)
    _, state = policy.predict(obs)
    huge = obs.astype(np.float64)
    huge[3] = 1e154
    with pytest.raises(NonFiniteError, match="non-finite action"):
        policy.predict(huge, state)
    action, state = policy.predict(obs, state)
    assert np.all(np.isfinite(action)) and np.all(np.isfinite(state.gains))
    with pytest.raises(NonFiniteError):  # the batched path checks the same
        policy.predict(np.stack([huge, huge]))
    _, batch = policy.predict(np.stack([obs, obs, obs]))
    before = batch.copy()
    with pytest.raises(NonFiniteError, match="non-finite action"):  # one bad env of three
        policy.predict(np.stack([obs, huge, obs]), batch)
    for name in MRACState.ARRAY_FIELDS:  # the state passed in is untouched
        assert np.array_equal(getattr(batch, name), getattr(before, name))
    action, batch = policy.predict(np.stack([obs, obs, obs]), batch)
    assert np.all(np.isfinite(action)) and np.all(np.isfinite(batch.coefficients))


def test_mrac_gain_limits():
    env = AUVAttitudeEnv(scenario="paper-exp2")
    with pytest.raises(ValueError, match="gamma_f=1000000.0: the kernel law's sampled-data gain"):
        _small_mrac(env, gamma_f=1e6, rkhs_norm_bound=None, gain_box=None)
    policy = _small_mrac(env, m_x=1e6, gain_box=None)
    obs, _ = env.reset(seed=0)
    state = None
    with pytest.raises(NonFiniteError, match="Kx, Kr"):
        for _ in range(300):
            action, state = policy.predict(obs, state)
            obs, *_ = env.step(action)


@pytest.mark.parametrize(
    "name", ["gain_box", "projection_tolerance", "rkhs_norm_bound", "amplitude", "leakage"]
)
def test_infinite_settings_are_rejected(name):
    with pytest.raises(ValueError, match=f"{name} must be finite"):
        _small_mrac(AUVAttitudeEnv(), **{name: math.inf})


def test_seeds_are_validated_identically():
    single, vector = AUVAttitudeEnv(), AUVAttitudeVectorEnv(2)
    a, _ = single.reset(seed=np.int64(3))
    b, _ = single.reset(seed=3)
    c, _ = vector.reset(seed=np.int64(3))
    assert np.array_equal(a, b) and np.array_equal(c[0], a)
    messages = []
    for env in (single, vector):
        for bad in (True, 1.5, "3", -1):
            with pytest.raises(ValueError, match="seed must be None or an int >= 0") as err:
                env.reset(seed=bad)
            messages.append(str(err.value))
    assert messages[:4] == messages[4:]
    with pytest.raises(ValueError, match="seed must be None or an int >= 0"):
        vector.reset(seed=[1, True])


def test_episode_start_strings_are_rejected():
    env = AUVAttitudeEnv()
    policy = _small_mrac(env)
    obs, _ = env.reset(seed=0)
    _, state = policy.predict(obs)
    with pytest.raises(ValueError, match="episode_start must be None or bools"):
        policy.predict(obs[None], state, episode_start="False")
    _, kept = policy.predict(obs[None], state, episode_start=np.array([0.0]))
    assert kept.steps[0] == 2


def test_episode_time_is_whole_steps():
    assert episode_steps(3250.0, 0.1) == 32_500 and episode_steps(200.05, 0.1) == 2001
    options = {"duration_s": 3250.0, "commands": [[0, 0, 0, 0], [3000.0, 0, 0.05, 0]]}
    for env in (
        AUVAttitudeEnv(scenario="paper-exp1"),
        AUVAttitudeVectorEnv(1, "vt690_rev12", "paper-exp1"),
    ):
        env.reset(seed=0, options=options)
        steps, switched_at, done = 0, None, False
        action = np.zeros((1, 3)) if isinstance(env, AUVAttitudeVectorEnv) else np.zeros(3)
        while not done:
            _, _, terminated, truncated, info = env.step(action)
            steps += 1
            if np.any(info["command_changed"]):
                switched_at = steps
            done = bool(np.any(terminated) or np.any(truncated))
        assert (steps, switched_at) == (32_500, 30_000)
        assert float(np.ravel(info["time_s"])[0]) == 32_500 * 0.1


# ----------------------------------------------------------------------------- MRAC files
@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    env = AUVAttitudeEnv(scenario="paper-exp2")
    policy = _small_mrac(env)
    obs, _ = env.reset(seed=0)
    _, state = policy.predict(obs)
    for _ in range(5):
        obs, *_ = env.step(np.zeros(3))
        _, state = policy.predict(obs, state)
    return policy.save(tmp_path_factory.mktemp("mrac") / "policy.npz", state)


def _members(path):
    with np.load(path) as data:
        return {k: data[k] for k in data.files}


def _rewrite(path, out, edit_meta=None, edit_arrays=None, rechecksum=True):
    """A copy of a policy file with edited metadata / arrays, checksums recomputed (a forger's
    file) unless ``rechecksum`` is False."""
    from controllers.mrac.files import _checksum

    arrays = _members(path)
    meta = json.loads(str(arrays.pop("metadata")))
    if edit_arrays:
        edit_arrays(arrays)
    if edit_meta:
        edit_meta(meta)
    if rechecksum:
        meta["checksums"] = {k: _checksum(v) for k, v in arrays.items()}
        meta["metadata_checksum"] = _metadata_checksum(meta)
    np.savez(out, metadata=np.array(json.dumps(meta)), **arrays)
    return out


def test_forged_files_are_rejected(saved, tmp_path):
    def nan_gains(arrays):
        arrays["state.gains"] = np.array(arrays["state.gains"])
        arrays["state.gains"][0, 0, 0] = np.nan

    def gamma(meta):
        meta["settings"]["gamma_f"] = 1e9

    def relabel(meta):
        meta["kind"] = "ClassicMRAC"

    with pytest.raises(PolicyFileError, match="state.gains has non-finite"):
        RKHSMRAC.load(_rewrite(saved, tmp_path / "a.npz", edit_arrays=nan_gains))
    with pytest.raises(PolicyFileError, match="metadata .* does not match its checksum"):
        RKHSMRAC.load(_rewrite(saved, tmp_path / "b.npz", gamma, rechecksum=False))
    with pytest.raises(PolicyFileError, match="gamma_f"):
        RKHSMRAC.load(_rewrite(saved, tmp_path / "c.npz", gamma))
    with pytest.raises(PolicyFileError, match="no kernel term"):
        ClassicMRAC.load(_rewrite(saved, tmp_path / "d.npz", relabel))


def test_malformed_files_raise_policy_file_error(saved, tmp_path):
    raw = saved.read_bytes()
    (tmp_path / "truncated.npz").write_bytes(raw[: len(raw) // 2])
    flipped = bytearray(raw)
    for k in range(len(raw) // 3, len(raw) // 3 + 64):
        flipped[k] ^= 0xFF
    (tmp_path / "flipped.npz").write_bytes(bytes(flipped))
    np.save(tmp_path / "array.npy", np.zeros(3))
    arrays = _members(saved)
    arrays["metadata"] = np.array(json.dumps([1, 2]))
    np.savez(tmp_path / "list.npz", **arrays)
    with zipfile.ZipFile(tmp_path / "nometa.npz", "w") as archive:
        archive.writestr("centres.npy", b"junk")
    for name in ("truncated.npz", "flipped.npz", "array.npy", "list.npz", "nometa.npz"):
        with pytest.raises(PolicyFileError):
            RKHSMRAC.load(tmp_path / name)
    assert RKHSMRAC.load(saved).saved_state is not None


# ----------------------------------------------------------------------------- clear errors
def test_no_validation_relies_on_assert():
    for package in ("auv_env", "controllers"):
        for path in (ROOT / package).rglob("*.py"):
            text = path.read_text()
            assert not re.search(r"^\s*assert\b", text, re.M), f"assert in {path}"


def test_initial_heading_nan_is_rejected():
    with pytest.raises(ValueError, match=r"options\['initial_heading'\] must be finite"):
        AUVAttitudeEnv().reset(seed=0, options={"initial_heading": float("nan")})


@pytest.mark.parametrize("value", [math.nan, math.inf])
def test_non_finite_coefficient_names_the_field(value):
    with pytest.raises(ValueError, match="VehicleParams.M_qq must be finite"):
        vehicle_params("vt690_rev12").replace(M_qq=value)


def test_untrimmable_starting_buoyancy_fails_clearly_and_later_changes_work():
    env = AUVAttitudeEnv(scenario="paper-exp1")
    with pytest.raises(ValueError, match=r"options\['buoyancy'\] starts at 0.05: .*no level trim"):
        env.reset(seed=0, options={"buoyancy": [[0.0, 0.05]]})
    env.reset(seed=0, options={"buoyancy": [[0.0, 0.02], [0.2, 0.3]]})
    info, failed = _steps(env, 5, action=np.zeros(3))
    assert not failed and info["buoyancy_fraction"] == 0.3


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"vehicle": {"mass": 1.0}}, "vehicle must be a preset name"),
        ({"speed": "1.5"}, "speed must be a real number"),
        ({"speed": True}, "speed must be a real number"),
        ({"reward_weights": [0.2, 0.4]}, "reward_weights must be None or a dict"),
        ({"reward_weights": {"roll": "a"}}, r"reward_weights\['roll'\] must be a real number"),
        ({"sensor_noise": "2"}, "sensor_noise must be a real number"),
        ({"physics_dt": 1e-6}, "between 1 and"),
    ],
)
def test_env_arguments_fail_at_construction(kwargs, match):
    with pytest.raises(ValueError, match=match):
        AUVAttitudeEnv(**kwargs)


def test_n_centers_is_bounded_before_allocating():
    env = AUVAttitudeEnv()
    for bad in (10**6, 0, 2.5, True):
        with pytest.raises(ValueError, match="n_centers must be"):
            RKHSMRAC.from_env(env, n_centers=bad)


# ----------------------------------------------------------------------------- noise-aware MRAC
def test_noise_dead_zone_is_the_chi_quantile():
    std = np.full(6, 0.007)
    eps = noise_dead_zone(std)
    norms = np.linalg.norm(np.random.default_rng(0).normal(0, 0.007, (400_000, 6)), axis=1)
    assert 0.0007 < np.mean(norms >= eps) < 0.0013  # 1 - 0.999 within sampling error
    env = AUVAttitudeEnv(sensor_noise=2.0)
    policy = _small_mrac(env, sensor_noise=2.0)
    assert policy.settings.dead_zone == pytest.approx(noise_dead_zone(2.0 * NOISE_STD[:6]))
    assert policy.settings.leakage > 0 and _small_mrac(env).settings.dead_zone == 0.002
    assert (
        ClassicMRAC.from_env(env, sensor_noise=2.0).settings.dead_zone == policy.settings.dead_zone
    )


def test_leakage_step_matches_between_single_and_batched_paths():
    env = AUVAttitudeEnv(scenario="paper-exp2")
    policy = _small_mrac(env, leakage=0.5, dead_zone=0.0)
    obs, _ = env.reset(seed=0)
    single = batch = None
    for _ in range(30):
        a1, single = policy.predict(obs, single)
        a2, batch = policy.predict(np.stack([obs, obs]), batch)
        obs, *_ = env.step(a1)
    for i in range(2):  # the batch runs the single-env law env by env: bit for bit equal
        assert np.array_equal(a2[i], a1)
        for name in MRACState.ARRAY_FIELDS:
            assert np.array_equal(getattr(batch, name)[i], getattr(single, name)[0])


def _drift_run(policy, env, steps, checkpoint):
    """Gain drift ||Kx - Kx*|| / ||Kx*|| at step ``checkpoint`` and at the end, and the
    fraction of steps outside the dead zone (adapting)."""
    obs, _ = env.reset(seed=0, options={"duration_s": steps * env.control_dt})
    state, drifts = None, []
    for k in range(1, steps + 1):
        action, state = policy.predict(obs, state)
        obs, _, terminated, truncated, info = env.step(action)
        if k in (checkpoint, steps):
            kx = state.kx[0]
            drifts.append(np.linalg.norm(kx - policy.ideal_kx) / np.linalg.norm(policy.ideal_kx))
    return drifts, state.adapting_steps[0] / state.steps[0]


def test_noise_aware_mrac_adapts_rarely_and_drifts_less():
    """Short regression of scripts/check_noise_mrac.py (the full 32,500-step check).

    Parameter drift is a growth: the default dead zone, sized for exact measurements, adapts
    on noise at every step and its gains walk away at a steady rate, while the noise-aware one
    adapts rarely. Both start with the same learning transient, so the test compares the
    growth of the drift between steps 3000 and 8000."""
    env = AUVAttitudeEnv(scenario="paper-exp2", sensor_noise=2.0)
    (d0_default, d1_default), adapting_default = _drift_run(_small_mrac(env), env, 8000, 3000)
    (d0_aware, d1_aware), adapting_aware = _drift_run(
        _small_mrac(env, sensor_noise=2.0), env, 8000, 3000
    )
    assert adapting_default > 0.9 and adapting_aware < 0.2
    assert d1_default > d0_default  # the default drifts
    assert (d1_aware - d0_aware) < 0.5 * (d1_default - d0_default)


# ----------------------------------------------------------------------------- unchanged numbers
def _pd(obs):
    err, rate = obs[12:15], obs[3:6]
    law = [2.0 * err[0] + rate[0], -3.0 * err[1] - 2.0 * rate[1], 3.0 * err[2] + 2.0 * rate[2]]
    return np.clip(np.array(law), -1, 1).astype(np.float32)


def _digest(scenario, seed, steps, policy):
    env = AUVAttitudeEnv(scenario=scenario)
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    observations, rewards = [obs], []
    for _ in range(steps):
        action = _pd(obs) if policy == "pd" else rng.uniform(-1, 1, 3).astype(np.float32)
        obs, reward, terminated, truncated, _ = env.step(action)
        observations.append(obs)
        rewards.append(reward)
        if terminated or truncated:
            obs, _ = env.reset()
            observations.append(obs)
    return hashlib.sha256(np.array(observations).tobytes() + np.array(rewards).tobytes())


#: SHA-256 of the observation and reward sequences recorded with the code before the step
#: counter, the speed-dependent bounds and the exact fin lag (commit 12523e2): default
#: settings must reproduce them bit for bit (the shipped agents' evaluations depend on it).
RECORDED = {
    (
        "paper-exp2",
        0,
        13000,
        "pd",
    ): "4376eaf8be6834f9dc9eafc7c77a87043cbea0e1f8544585486b149244e5cc04",
    ("random", 3, 6000, "rand"): "f867b9368c226b4048a69761b57d32e750062588bf53c17affdea94a988ce379",
}


#: The toolchain the digests were recorded with: bit-for-bit equality is a property of one
#: numpy/numba/LLVM build (numpy 1.24 rounds two entries of the reset observation that are
#: zero to 1e-31 differently), so other versions compare against their own runs only.
RECORDED_WITH = {"numpy": "2.4.6", "numba": "0.68.1"}


@pytest.mark.parametrize("run", list(RECORDED))
def test_default_trajectories_are_unchanged(run):
    import numba

    found = {"numpy": np.__version__, "numba": numba.__version__}
    if found != RECORDED_WITH:
        pytest.skip(f"digests recorded with {RECORDED_WITH}, running {found}")
    assert _digest(*run).hexdigest() == RECORDED[run]
