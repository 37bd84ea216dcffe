"""The fin servo rate limit known to the MRAC (``MRACSettings.fin_rate_limit_dps``).

The reference trajectories of ``tests/data/mrac_reference`` were recorded (``record.py`` there)
with the law as it was before the setting existed: with the setting off the law must reproduce
them bit for bit, from the old policy files and from fresh policies. The env does not apply a
rate limit in the env is its own (``fin_rate_limit_dps`` of AUVAttitude-v0), and the
design-model plant of :func:`design_plant_run` has the same servo built in.
"""

from __future__ import annotations

import importlib.util
import json
import math
import re
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import scipy.linalg

import auv_env  # noqa: F401
from auv_env.task.observation import OBS_NAMES
from controllers import RKHSMRAC, ClassicMRAC, FixedGain, MRACSettings
from controllers.mrac import MRACState

REFERENCE = Path(__file__).resolve().parent / "data" / "mrac_reference"
_spec = importlib.util.spec_from_file_location("mrac_reference_record", REFERENCE / "record.py")
_record = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_record)
CONFIGS, SCENARIO, signals_digest = _record.CONFIGS, _record.SCENARIO, _record.signals_digest
policy_class = _record.policy_class

#: the toolchain the reference trajectories were recorded with (record.py)
RECORDED_WITH = {"numpy": "2.4.6", "numba": "0.68.1"}
RATE_DPS = 40.0  # the benchmark's servo rate limit
SLOW_DPS = 10.0  # a slow servo, for the hedge's design-model test
FIN_LIMIT = math.radians(20.0)
DT = 0.1
B_DIAG = (-1.04, 0.527, -0.539)
PREV = slice(15, 18)  # observation: previous applied (roll, elevator, rudder), normalised
#: largest float32 rounding of an action in [-1, 1] (half an ulp below 1)
F32_TOL = 2.0**-24


def rate_step(rate_dps: float, fin_limit: float = FIN_LIMIT, dt: float = DT) -> float:
    """Largest change of a physical fin per control step, normalised by the fin limit."""
    return math.radians(rate_dps) * dt / fin_limit


#: virtual (roll, elevator, rudder) -> physical (top, bottom, port, starboard)
MIX = np.array([[1.0, 0.0, -1.0], [1.0, 0.0, 1.0], [1.0, 1.0, 0.0], [1.0, -1.0, 0.0]])


def servo(v: np.ndarray, prev: np.ndarray, step: float | None) -> np.ndarray:
    """The applied virtual command (normalised) of a command ``v`` after ``prev``: mixed,
    clipped, each fin within ``step`` of the mix of ``prev``, reconstructed (the env's rule)."""
    fins = np.clip(MIX @ np.clip(v, -1.0, 1.0), -1.0, 1.0)
    if step is not None:
        before = np.clip(MIX @ prev, -1.0, 1.0)
        fins = np.clip(fins, before - step, before + step)
    return np.array([fins.mean(), 0.5 * (fins[2] - fins[3]), 0.5 * (fins[1] - fins[0])])


# --------------------------------------------------------------------- envs
@dataclass
class DesignEnv:
    """The public attributes a controller reads from an AUVAttitude-v0 env (no dynamics)."""

    fin_limit_rad: float = FIN_LIMIT
    control_dt: float = DT
    obs_names: tuple[str, ...] = OBS_NAMES

    def design_model(self) -> tuple[np.ndarray, np.ndarray]:
        a = np.zeros((6, 6))
        a[:3, 3:] = np.eye(3)
        b = np.zeros((6, 3))
        b[3:, :] = np.diag(B_DIAG)
        return a, b


@dataclass
class RateLimitedDesignEnv(DesignEnv):
    fin_rate_limit_dps: float | None = RATE_DPS


class WrapperOf:
    """Stands for a gymnasium wrapper: only ``unwrapped`` leads to the attributes."""

    def __init__(self, env):
        self.unwrapped = env


class VecEnvOf:
    """The VecEnv interface env_design and env_fin_rate_limit read (get_attr, env_method)."""

    def __init__(self, env):
        self.env = env

    def get_attr(self, name, indices=None):
        return [getattr(self.env, name)]  # AttributeError if missing, as SB3's

    def env_method(self, name, *args, indices=None, **kwargs):
        return [getattr(self.env, name)(*args, **kwargs)]


def env_run(policy, rate_dps=None, seed=0, duration=20.0, n_steps=None):
    """Closed loop in AUVAttitude-v0 (scenario random), with the env's servo rate limit
    ``rate_dps`` (None: none); ``env.binding_steps`` counts the steps the servo slowed a fin.

    :return: observations fed to the policy, actions, states, mean ||x - x_r||, the env
    """
    env = gym.make("AUVAttitude-v0", scenario=SCENARIO, fin_rate_limit_dps=rate_dps)
    env.binding_steps = 0
    obs, _ = env.reset(seed=seed, options={"duration_s": duration})
    state, observations, actions, states, errors = None, [], [], [], []
    while n_steps is None or len(actions) < n_steps:
        observations.append(obs)
        action, state = policy.predict(obs, state)
        actions.append(action)
        states.append(state)
        obs, _, terminated, truncated, info = env.step(action)
        env.binding_steps += bool(info["rate_limited"])
        errors.append(np.linalg.norm(policy.tracking_error(state, obs)))
        if terminated or truncated:
            assert not terminated
            break
    return observations, np.array(actions), states, float(np.mean(errors)), env


def replay(policy, observations):
    """Actions, per-step signals and final state of the policy fed the recorded observations."""
    state, actions, signals = None, [], []
    for obs in observations:
        action, state = policy.predict(obs, state)
        actions.append(action)
        signals.append(state.signals[0])
    return np.array(actions), np.array(signals), state


# --------------------------------------------------------------------- off: the law as it was
@pytest.fixture(scope="module")
def trajectories():
    with np.load(REFERENCE / "trajectories.npz") as data:
        return {k: data[k] for k in data.files}


@pytest.mark.parametrize("name", list(CONFIGS))
def test_reference_trajectory_is_reproduced_to_rounding(name, trajectories):
    """Old policy files (no fin_rate_limit_dps key) load with the limit off, and both they and
    fresh policies reproduce the recorded actions, reference states and final state: to the
    rounding of the CPU's BLAS kernels (about 1e-14 after the 200 steps), and bit for bit where
    the final state is (the recording's CPU and toolchain)."""
    cls, kwargs = policy_class(name), CONFIGS[name][1]
    path = REFERENCE / f"{name}.npz"
    with np.load(path) as data:
        assert "fin_rate_limit_dps" not in json.loads(str(data["metadata"]))["settings"]
    loaded = cls.load(path)
    assert loaded.settings.fin_rate_limit_dps is None and loaded.rate_step is None
    fresh = cls.from_env(gym.make("AUVAttitude-v0", scenario=SCENARIO), **kwargs)
    assert fresh.settings.fin_rate_limit_dps is None
    import numba

    # against the recording only on the toolchain it was recorded with (numpy and numba
    # versions change the kernel products); the old file and a fresh policy must agree with
    # each other exactly everywhere. BLAS kernels also differ between CPUs (OpenBLAS picks one
    # per CPU at run time), so elsewhere than the recording's CPU the states agree to rounding.
    recorded_here = {"numpy": np.__version__, "numba": numba.__version__} == RECORDED_WITH
    runs = [replay(policy, trajectories[f"{name}.obs"]) for policy in (loaded, fresh)]
    for actions, signals, state in runs:
        assert np.array_equal(actions, runs[0][0]) and np.array_equal(signals, runs[0][1])
        if not recorded_here:
            continue
        np.testing.assert_allclose(actions, trajectories[f"{name}.actions"], rtol=0, atol=1e-6)
        exact = True
        for field in MRACState.ARRAY_FIELDS:
            mine, recorded = getattr(state, field), getattr(loaded.saved_state, field)
            np.testing.assert_allclose(mine, recorded, rtol=1e-10, atol=1e-12, err_msg=field)
            exact &= np.array_equal(mine, recorded)
        if exact:  # the recording's CPU: the per-step signals are the recorded ones too
            assert np.array_equal(actions, trajectories[f"{name}.actions"])
            assert signals_digest(signals) == str(trajectories[f"{name}.signals_sha256"])


@pytest.mark.parametrize(
    ("cls", "kwargs"),
    [
        (RKHSMRAC, {"n_centers": 81}),
        (RKHSMRAC, {"n_centers": 81, "saturation": "freeze"}),
        (ClassicMRAC, {}),
    ],
)
def test_a_limit_that_never_binds_changes_nothing(cls, kwargs):
    """A seeded saturating episode: the policy with a rate limit too large to bind gives the
    actions and states of the policy without one, bit for bit, step by step."""
    env = gym.make("AUVAttitude-v0", scenario=SCENARIO)
    off = cls.from_env(env, **kwargs)
    huge = cls.from_env(env, fin_rate_limit_dps=1e9, **kwargs)
    assert huge.rate_step > 2.0  # a normalised command moves at most 2
    observations, actions, states, _, _ = env_run(off)
    state = None
    for obs, action, ref in zip(observations, actions, states, strict=True):
        a, state = huge.predict(obs, state)
        assert np.array_equal(a, action)
        for field in MRACState.ARRAY_FIELDS:
            assert np.array_equal(getattr(state, field), getattr(ref, field))
    assert np.max(np.abs(actions - np.array(observations)[:, PREV])) > 0.5  # fast moves


# --------------------------------------------------------------------- settings and construction
@pytest.mark.parametrize("value", [0, 0.0, -40.0, math.inf, math.nan, True, "40", [40.0]])
def test_invalid_rate_limit_is_a_clear_error(value):
    message = (
        r"fin_rate_limit_dps must be None \(no fin rate limit\) or a finite number > 0 "
        r"\(deg/s\), got " + re.escape(repr(value)) + "$"
    )
    with pytest.raises(ValueError, match=message):
        MRACSettings(fin_rate_limit_dps=value)


def test_valid_rate_limit_and_its_step():
    assert MRACSettings().fin_rate_limit_dps is None
    opts = MRACSettings(fin_rate_limit_dps=40)
    assert opts.fin_rate_limit_dps == 40.0 and isinstance(opts.fin_rate_limit_dps, float)
    assert MRACSettings.from_dict(opts.to_dict()) == opts
    policy = FixedGain.from_env(DesignEnv(), fin_rate_limit_dps=RATE_DPS)
    # R dt / fin_limit: 40 deg/s over 0.1 s of a 20 deg limit
    assert policy.rate_step == pytest.approx(0.2, rel=1e-15)
    assert FixedGain.from_env(DesignEnv()).rate_step is None


@pytest.mark.parametrize("cls", [RKHSMRAC, ClassicMRAC, FixedGain])
def test_from_env_takes_the_env_rate_limit_unless_given(cls):
    kw = {"n_centers": 27} if cls is RKHSMRAC else {}
    for env in (
        RateLimitedDesignEnv(),
        WrapperOf(RateLimitedDesignEnv()),
        VecEnvOf(RateLimitedDesignEnv()),
    ):
        assert cls.from_env(env, **kw).settings.fin_rate_limit_dps == RATE_DPS
        assert cls.from_env(env, fin_rate_limit_dps=25.0, **kw).settings.fin_rate_limit_dps == 25.0
        assert cls.from_env(env, fin_rate_limit_dps=None, **kw).settings.fin_rate_limit_dps is None
    for env in (DesignEnv(), WrapperOf(DesignEnv()), VecEnvOf(DesignEnv())):
        assert cls.from_env(env, **kw).settings.fin_rate_limit_dps is None
    with pytest.raises(ValueError, match="fin_rate_limit_dps must be None"):
        cls.from_env(RateLimitedDesignEnv(fin_rate_limit_dps=-1.0), **kw)


def test_strict_paper_does_not_use_the_rate_limit():
    env = RateLimitedDesignEnv()
    assert (
        RKHSMRAC.from_env(env, n_centers=27, strict_paper=True).settings.fin_rate_limit_dps is None
    )
    with pytest.raises(ValueError, match="strict_paper=True .*fin_rate_limit_dps"):
        RKHSMRAC.from_env(env, n_centers=27, strict_paper=True, fin_rate_limit_dps=RATE_DPS)


def test_rate_limit_needs_the_previous_applied_commands():
    names = tuple(n for n in OBS_NAMES if n != "elevator_prev")
    FixedGain.from_env(DesignEnv(obs_names=names))  # off: not read
    with pytest.raises(ValueError, match=r"lacks \['elevator_prev'\] \(fin_rate_limit_dps"):
        FixedGain.from_env(DesignEnv(obs_names=names), fin_rate_limit_dps=RATE_DPS)


def test_policy_file_round_trips_the_rate_limit(tmp_path):
    policy = RKHSMRAC.from_env(RateLimitedDesignEnv(), n_centers=27)
    observations, actions, states, _, _ = env_run(policy, RATE_DPS, n_steps=40)
    path = policy.save(tmp_path / "policy.npz", states[-1])
    loaded = RKHSMRAC.load(path, env=DesignEnv())
    assert loaded.settings == policy.settings and loaded.rate_step == policy.rate_step
    again, _, _ = replay(loaded, observations)
    assert np.array_equal(again, actions)


# --------------------------------------------------------------------- on: the rule
def test_the_hedge_models_the_envs_servo():
    """The controller sends its command unchanged (the servo limits it) and hedges with what
    the servo applies: the rule the law uses (mix, clip, each fin within R dt of the mix of
    the previous applied command, reconstruct) predicts the env's applied command to rounding
    on the steps where the servo binds, which happen."""
    policy = RKHSMRAC.from_env(
        gym.make("AUVAttitude-v0"), n_centers=81, fin_rate_limit_dps=RATE_DPS
    )
    assert policy.rate_step == pytest.approx(rate_step(RATE_DPS))
    env = gym.make("AUVAttitude-v0", scenario=SCENARIO, fin_rate_limit_dps=RATE_DPS)
    obs, _ = env.reset(seed=0, options={"duration_s": 40.0})
    state, binding, matched, steps = None, 0, 0, 0
    for _ in range(400):
        action, state = policy.predict(obs, state)
        predicted = servo(action.astype(np.float64), obs[PREV].astype(np.float64), policy.rate_step)
        obs, _, terminated, truncated, info = env.step(action)
        applied = np.asarray(info["applied_virtual_rad"]) / env.unwrapped.fin_limit_rad
        steps += 1
        binding += bool(info["rate_limited"])
        matched += bool(np.max(np.abs(predicted - applied)) < 1e-6)
        if terminated or truncated:
            break
    assert binding > 5
    assert matched >= steps - 2  # off only after a fin clip left the fins off the mix


@pytest.mark.parametrize(
    ("cls", "kwargs"),
    [
        (RKHSMRAC, {"n_centers": 81, "dead_zone": 0.003}),
        (ClassicMRAC, {"saturation": "freeze", "dead_zone": 0.003}),
    ],
)
def test_batch_equals_single_env_with_the_rate_limit(cls, kwargs):
    policy = cls.from_env(gym.make("AUVAttitude-v0"), fin_rate_limit_dps=RATE_DPS, **kwargs)
    n, steps = 3, 60
    seqs = [env_run(policy, RATE_DPS, seed=seed, n_steps=steps)[0] for seed in range(n)]
    single, batch = [None] * n, None
    for k in range(steps):
        obs_b = np.stack([seqs[i][k] for i in range(n)])
        start = np.array([k == 0, k in (0, 25), k == 0])
        act_b, batch = policy.predict(obs_b, batch, episode_start=start)
        for i in range(n):
            act_i, single[i] = policy.predict(seqs[i][k], single[i], episode_start=start[i : i + 1])
            assert np.array_equal(act_b[i], act_i)
            for field in MRACState.ARRAY_FIELDS:
                assert np.array_equal(getattr(batch, field)[i], getattr(single[i], field)[0])


def test_freeze_also_freezes_where_the_rate_limit_binds():
    """One step outside the dead zone whose command is inside the fin limits but far from the
    previous applied one: "freeze" adapts without the rate limit, not with it; "hedge" adapts
    with it (and its reference model takes the deficit)."""
    obs = np.zeros(len(OBS_NAMES))
    obs[OBS_NAMES.index("pitch")] = math.radians(2.0)
    obs[PREV] = (0.5, -0.4, 0.3)
    adapted = {}
    for mode in ("freeze", "hedge"):
        for rate in (None, RATE_DPS):
            policy = ClassicMRAC.from_env(
                DesignEnv(), saturation=mode, dead_zone=0.0, fin_rate_limit_dps=rate
            )
            state = policy.initial_state(obs)
            state = MRACState(
                state.gains, state.coefficients_t, state.signals + 0.0, state.counters
            )
            action, new = policy.predict(obs, state)
            assert np.max(np.abs(action)) < 0.5  # inside the fin limits
            adapted[mode, rate] = int(new.adapting_steps[0])
    assert adapted == {
        ("freeze", None): 1,
        ("freeze", RATE_DPS): 0,
        ("hedge", None): 1,
        ("hedge", RATE_DPS): 1,
    }


# --------------------------------------------------------------------- on: closed loop
def _design_plant():
    a, b = DesignEnv().design_model()
    m = scipy.linalg.expm(np.block([[a, b], [np.zeros((3, 9))]]) * DT)
    return m[:6, :6], m[:6, 6:]


def _commands(t: float) -> np.ndarray:
    """Pitch steps of +-15 deg every 20 s and 60 deg heading steps every 30 s."""
    return np.radians([0.0, 15.0 if (t // 20) % 2 == 0 else -15.0, 60.0 * ((t // 30) % 2)])


def design_plant_run(policy, rate_dps, f=(0.0, -0.05, 0.02), duration=120.0):
    """Closed loop on the exact ZOH design model (27) with a constant matched f and fins
    mixed, clipped and (with ``rate_dps``) each fin rate limited at R (:func:`servo`).

    :return: mean ||x - x_r||, mean ||attitude - command||, largest |K - K*|, steps the
        servo cut the action (beyond float32 rounding)
    """
    phi, gam = _design_plant()
    wrap = lambda v: (v + np.pi) % (2 * np.pi) - np.pi  # noqa: E731
    step = None if rate_dps is None else rate_step(rate_dps)
    x, prev, state = np.zeros(6), np.zeros(3), None
    errors, cmd_errors, drift, cut = [], [], 0.0, 0
    for k in range(int(round(duration / DT))):
        c = _commands(k * DT)
        att = np.array([x[0], x[1], wrap(x[2])])
        cw = np.array([c[0], c[1], wrap(c[2])])
        obs = np.concatenate([att, x[3:], [1.5, 0.0, 0.0], cw, wrap(att - cw), prev])
        if state is not None:
            errors.append(np.linalg.norm(policy.tracking_error(state, obs)))
        action, state = policy.predict(obs, state)
        drift = max(drift, float(np.max(np.abs(state.gains[0] - policy.ideal_gains))))
        v = np.clip(action.astype(np.float64), -1.0, 1.0)
        applied = servo(v, prev, step)
        cut += bool(np.max(np.abs(applied - servo(v, prev, None))) > F32_TOL)
        delta = applied * FIN_LIMIT
        prev = applied
        x = phi @ x + gam @ (delta + np.asarray(f))
        cmd_errors.append(np.linalg.norm(x[:3] - c))
    return float(np.mean(errors)), float(np.mean(cmd_errors)), drift, cut


def test_hedge_with_the_rate_limit_on_the_design_model():
    """Design model, rate-limited servo, steps that saturate the rate: the fixed-gain
    controller's e = x - x_r is that of the unlimited plant (the hedge takes the whole rate
    deficit; position-only hedging does not). The adaptive controllers that know the limit
    track well and do not wind up; without a hedge they wind up, with position-only hedging
    they drift. A slow servo (10 deg/s per fin), so that the limit binds on most steps."""
    env = DesignEnv()
    fixed = {
        "free": design_plant_run(FixedGain.from_env(env), None),
        "known": design_plant_run(FixedGain.from_env(env, fin_rate_limit_dps=SLOW_DPS), SLOW_DPS),
        "position": design_plant_run(FixedGain.from_env(env), SLOW_DPS),
    }
    assert fixed["known"][0] == pytest.approx(fixed["free"][0], rel=1e-3)
    assert fixed["position"][0] > fixed["known"][0] * 1.02
    assert fixed["known"][3] > 20 and fixed["position"][3] > 20  # the servo cuts both
    for cls, kw in ((ClassicMRAC, {}), (RKHSMRAC, {"n_centers": 81})):
        free = design_plant_run(cls.from_env(env, **kw), None)
        known = design_plant_run(cls.from_env(env, fin_rate_limit_dps=SLOW_DPS, **kw), SLOW_DPS)
        position = design_plant_run(cls.from_env(env, **kw), SLOW_DPS)
        unhedged = design_plant_run(cls.from_env(env, saturation="none", **kw), SLOW_DPS)
        assert known[0] < 1.25 * free[0]
        assert known[1] < 1.25 * free[1]  # attitude - command
        assert known[2] < 1.5 * free[2]  # parameter drift
        assert position[0] > 2.0 * known[0] and position[2] > known[2]
        assert unhedged[0] > 10.0 * known[0] and unhedged[2] > 2.0 * known[2]


def test_hedged_controller_tracks_in_the_rate_limited_env():
    """AUVAttitude-v0 with the servo rate limit (scenario random, seed 0, 100 s):
    the RKHS-MRAC that knows the limit keeps its mean ||x - x_r|| within 1.5 times that of the
    unlimited run; with the hedge off it is worse."""
    env = gym.make("AUVAttitude-v0")
    free = env_run(RKHSMRAC.from_env(env, n_centers=243), None, duration=100.0)[3]
    known_policy = RKHSMRAC.from_env(env, n_centers=243, fin_rate_limit_dps=RATE_DPS)
    _, _, _, known, limited_env = env_run(known_policy, RATE_DPS, duration=100.0)
    assert limited_env.binding_steps > 50  # the servo limits the command; the hedge knows it
    unhedged_policy = RKHSMRAC.from_env(env, n_centers=243, saturation="none")
    _, _, _, unhedged, unhedged_env = env_run(unhedged_policy, RATE_DPS, duration=100.0)
    assert unhedged_env.binding_steps > 50
    assert known < 1.5 * free
    assert unhedged >= known
