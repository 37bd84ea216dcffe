"""The evaluation metrics on synthetic traces with known answers, and the loop on the env."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import auv_env  # noqa: F401  (registers the env)
from auv_bench.evaluation import METRIC_DOC, Trace, episode_metrics, reference_response, run_episode

DEG = np.pi / 180


def _trace(pitch: np.ndarray, pitch_cmd: np.ndarray, dt: float = 0.1, buoyancy=None) -> Trace:
    n = pitch.size
    att = np.zeros((n, 3))
    att[:, 1] = pitch
    cmd = np.zeros((n, 3))
    cmd[:, 1] = pitch_cmd
    return Trace(
        time_s=np.arange(n) * dt,
        attitude=att,
        rates=np.zeros((n, 3)),
        command=cmd,
        fins_rad=np.zeros((n, 4)),
        applied_rad=np.zeros((n, 3)),
        saturated=np.zeros(n, bool),
        buoyancy=np.zeros(n) if buoyancy is None else buoyancy,
        f_true=np.zeros((n, 3)),
        f_hat=None,
        reward=np.zeros(n),
        compute_s=np.full(n - 1, 1e-6),
        terminated=False,
    )


def _identity_reference():
    return np.eye(6), np.zeros((6, 3))


def test_overshoot_and_settling_of_a_known_step_response():
    dt = 0.1
    t = np.arange(0, 60, dt)
    cmd = np.where(t >= 10, 5 * DEG, 0.0)
    # second-order response with zeta = 0.5, omega = 1: overshoot exp(-pi z / sqrt(1 - z^2)) = 16.3 %
    z, w = 0.5, 1.0
    wd = w * np.sqrt(1 - z**2)
    tau = np.clip(t - 10, 0, None)
    resp = 1 - np.exp(-z * w * tau) * (np.cos(wd * tau) + z / np.sqrt(1 - z**2) * np.sin(wd * tau))
    pitch = 5 * DEG * np.where(t >= 10, resp, 0.0)
    m = episode_metrics(_trace(pitch, cmd, dt), *_identity_reference())
    assert m["overshoot_pitch_pct"] == pytest.approx(
        100 * np.exp(-np.pi * z / np.sqrt(1 - z**2)), abs=0.2
    )
    # 5 % settling of this response: last exit from the 5 % band (computed on the same grid)
    outside = np.flatnonzero(np.abs(resp[t >= 10] - 1) > 0.05)
    assert m["settling_pitch_s"] == pytest.approx((outside[-1] + 1) * dt)
    assert 5.0 < m["settling_pitch_s"] < 7.0  # about 3 / (z w) = 6 s


def test_rms_and_error_norms():
    pitch = np.full(100, 2 * DEG)
    m = episode_metrics(_trace(pitch, np.zeros(100)), *_identity_reference())
    assert m["rms_pitch_deg"] == pytest.approx(2.0)
    assert m["mean_error_norm_cmd"] == pytest.approx(2.0)
    # the identity "reference model" holds its initial state, the measured pitch: zero error
    assert m["mean_error_norm_ref"] == pytest.approx(0.0, abs=1e-12)


def test_event_peak_and_recovery():
    dt = 0.1
    n = 2000
    t = np.arange(n) * dt
    buoyancy = np.where(t >= 50, -0.01, 0.01)
    pitch = np.where(t >= 50, 4 * DEG * np.exp(-(t - 50) / 10.0), 0.0)
    m = episode_metrics(_trace(pitch, np.zeros(n), dt, buoyancy), *_identity_reference())
    assert m["event_peak_pitch_dev_deg"] == pytest.approx(4.0, abs=1e-6)
    # |dev| < 1 deg once 4 exp(-t/10) < 1: t = 10 ln 4 = 13.86 s
    assert m["event_recovery_s"] == pytest.approx(10 * np.log(4), abs=dt)


def test_reference_response_matches_the_recursion():
    tr = _trace(np.zeros(5), np.ones(5))
    a = 0.5 * np.eye(6)
    b = np.zeros((6, 3))
    b[1, 1] = 1.0
    x = reference_response(tr, a, b)
    assert x[1, 1] == pytest.approx(1.0) and x[2, 1] == pytest.approx(1.5)


def test_run_episode_records_every_step_and_all_metrics():
    class Hold:
        def predict(self, observation, state=None, episode_start=None, deterministic=True):
            return np.zeros((observation.shape[0], 3), np.float32), state

    env = gym.make("AUVAttitude-v0", scenario="paper-exp2")
    trace = run_episode(env, Hold(), seed=0, options={"duration_s": 20.0})
    assert trace.time_s.size == 201 and trace.compute_s.size == 200
    m = episode_metrics(trace, *_identity_reference())
    assert set(m) == set(METRIC_DOC)
    assert m["steps"] == 200 and m["terminated"] == 0.0
    assert m["rms_fin_deg"] == 0.0
