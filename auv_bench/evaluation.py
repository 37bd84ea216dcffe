"""One evaluation loop and one set of metrics for every controller (MRAC, baselines, RL).

Any object with the stable-baselines3 ``predict(observation, state=None, episode_start=None,
deterministic=True) -> (action, state)`` shape can be evaluated; every controller gets the same
raw observations, fin limits, noise and seeds. Metrics are computed from the recorded time
series, so they can be recomputed from the saved traces.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["Trace", "run_episode", "episode_metrics", "reference_response", "METRIC_DOC"]

DEG = np.pi / 180.0

#: name -> (unit, meaning) of every metric :func:`episode_metrics` returns
METRIC_DOC: dict[str, tuple[str, str]] = {
    "mean_error_norm_ref": (
        "-",
        "mean ||x - x_r|| over the episode, x = [phi, theta, psi, rates] "
        "(rad, rad/s), x_r the common reference model's response (paper's ||e||)",
    ),
    "mean_error_norm_cmd": ("deg", "mean ||attitude - command||"),
    "rms_roll_deg": ("deg", "RMS roll error against the command"),
    "rms_pitch_deg": ("deg", "RMS pitch error against the command"),
    "rms_yaw_deg": ("deg", "RMS yaw error against the command"),
    "overshoot_pitch_pct": ("%", "mean overshoot of the pitch steps"),
    "overshoot_yaw_pct": ("%", "mean overshoot of the yaw steps"),
    "settling_pitch_s": (
        "s",
        "mean 5 % settling time of the pitch steps (an unsettled step counts its dwell)",
    ),
    "settling_yaw_s": ("s", "mean 5 % settling time of the yaw steps"),
    "event_peak_pitch_dev_deg": (
        "deg",
        "after the first buoyancy event: peak |theta - theta_r| within 100 s",
    ),
    "event_recovery_s": (
        "s",
        "after the first buoyancy event: time until |theta - theta_r| stays < 1 deg for 10 s",
    ),
    "rms_fin_deg": ("deg", "RMS of the applied virtual fin commands"),
    "mean_fin_rate_dps": ("deg/s", "mean |d fin / dt| over the four physical fins"),
    "saturated_fraction": ("-", "fraction of steps with a fin at its limit"),
    "mean_function_error": ("rad", "mean ||f_hat(x) - f(x)|| (controllers that estimate f)"),
    "compute_us_per_step": ("us", "mean wall time of one predict call"),
    "episode_return": ("-", "sum of env rewards"),
    "steps": ("-", "steps run"),
    "terminated": ("-", "1 if the episode ended by a failure"),
}


@dataclass
class Trace:
    """Time series of one episode (row k = after step k; row 0 = after reset)."""

    time_s: np.ndarray
    attitude: np.ndarray  # (T, 3) rad, yaw unwrapped
    rates: np.ndarray  # (T, 3) Euler rates, rad/s
    command: np.ndarray  # (T, 3) rad, yaw unwrapped
    fins_rad: np.ndarray  # (T, 4) physical fins
    applied_rad: np.ndarray  # (T, 3) applied virtual fins
    saturated: np.ndarray  # (T,) bool
    buoyancy: np.ndarray  # (T,)
    f_true: np.ndarray  # (T, 3)
    f_hat: np.ndarray | None  # (T, 3) or None
    reward: np.ndarray  # (T,) (reward[0] = 0)
    compute_s: np.ndarray  # (T-1,) wall time per predict
    terminated: bool
    extra: dict[str, Any] = field(default_factory=dict)

    def to_arrays(self, prefix: str = "") -> dict[str, np.ndarray]:
        """Flat dict of arrays for ``np.savez``."""
        out = {}
        for name in (
            "time_s",
            "attitude",
            "rates",
            "command",
            "fins_rad",
            "applied_rad",
            "saturated",
            "buoyancy",
            "f_true",
            "reward",
            "compute_s",
        ):
            out[prefix + name] = getattr(self, name)
        if self.f_hat is not None:
            out[prefix + "f_hat"] = self.f_hat
        return out


def run_episode(
    env,
    policy,
    seed: int,
    options: dict[str, Any] | None = None,
    function_estimate: Callable[[Any, Any, np.ndarray], np.ndarray] | None = None,
    deterministic: bool = True,
) -> Trace:
    """Run ``policy`` on one seeded episode of ``env`` (a single, unwrapped-or-wrapped Gymnasium
    env) and record the trace.

    :param function_estimate: optional ``(policy, state, obs) -> f_hat`` called after each step
        (for controllers that estimate the matched uncertainty f)
    """
    obs, info = env.reset(seed=seed, options=options)
    rows: list[tuple] = []
    compute: list[float] = []
    state, start = None, np.array([True])
    f_hats: list[np.ndarray] = []
    terminated = truncated = False
    reward = 0.0

    def record(obs, info, reward):
        rows.append(
            (
                info["time_s"],
                info["euler_rates"].copy(),
                info["command"].copy(),
                info["tracking_error"].copy(),
                info["fins_rad"].copy(),
                info["applied_virtual_rad"].copy(),
                info["saturated"],
                info["buoyancy_fraction"],
                info["f_true"].copy(),
                reward,
            )
        )
        if function_estimate is not None:
            f_hats.append(np.asarray(function_estimate(policy, state, obs), dtype=float))

    record(obs, info, 0.0)
    while not (terminated or truncated):
        t0 = time.perf_counter()
        action, state = policy.predict(
            obs[None, :], state=state, episode_start=start, deterministic=deterministic
        )
        compute.append(time.perf_counter() - t0)
        start = np.array([False])
        obs, reward, terminated, truncated, info = env.step(np.asarray(action).reshape(-1))
        record(obs, info, reward)
    cols = list(zip(*rows, strict=True))
    command = np.unwrap(np.array(cols[2]), axis=0)
    attitude = command + np.array(cols[3])  # error = attitude - command (yaw wrapped)
    return Trace(
        time_s=np.array(cols[0]),
        attitude=attitude,
        rates=np.array(cols[1]),
        command=command,
        fins_rad=np.array(cols[4]),
        applied_rad=np.array(cols[5]),
        saturated=np.array(cols[6]),
        buoyancy=np.array(cols[7]),
        f_true=np.array(cols[8]),
        f_hat=np.array(f_hats) if f_hats else None,
        reward=np.array(cols[9]),
        compute_s=np.array(compute),
        terminated=bool(terminated),
    )


def reference_response(trace: Trace, a_d: np.ndarray, b_d: np.ndarray) -> np.ndarray:
    """Response x_r (T, 6) of the discrete reference model x_r+ = A_d x_r + B_d r to the recorded
    commands, started at the recorded initial attitude state (so every controller is measured
    against the same desired behaviour)."""
    x = np.concatenate([trace.attitude[0], trace.rates[0]])
    out = np.empty((trace.time_s.size, 6))
    out[0] = x
    for k in range(1, trace.time_s.size):
        x = a_d @ x + b_d @ trace.command[k - 1]
        out[k] = x
    return out


def _steps(command: np.ndarray) -> list[tuple[int, int]]:
    """(start index, end index) of each constant-command segment after a change."""
    change = np.flatnonzero(np.abs(np.diff(command)) > 1e-9) + 1
    bounds = list(change) + [command.size]
    return [(bounds[i], bounds[i + 1]) for i in range(len(bounds) - 1)]


def _step_response(angle: np.ndarray, command: np.ndarray, dt: float) -> tuple[float, float]:
    """Mean overshoot (%) and 5 % settling time (s) over the command steps of one axis."""
    overshoots, settling = [], []
    for start, end in _steps(command):
        size = command[start] - command[start - 1]
        if abs(size) < 1e-6:
            continue
        target = command[start]
        excess = (angle[start:end] - target) * np.sign(size)
        overshoots.append(100.0 * max(0.0, float(np.max(excess))) / abs(size))
        outside = np.flatnonzero(np.abs(angle[start:end] - target) > 0.05 * abs(size))
        settled_at = (outside[-1] + 1) if outside.size else 0
        settling.append(settled_at * dt)
    if not overshoots:
        return float("nan"), float("nan")
    return float(np.mean(overshoots)), float(np.mean(settling))


def _event_metrics(trace: Trace, x_ref: np.ndarray, dt: float) -> tuple[float, float]:
    events = np.flatnonzero(np.abs(np.diff(trace.buoyancy)) > 1e-12) + 1
    if events.size == 0:
        return float("nan"), float("nan")
    k0 = int(events[0])
    dev = np.abs(trace.attitude[:, 1] - x_ref[:, 1])
    window = dev[k0 : k0 + int(round(100.0 / dt))]
    peak = float(np.max(window)) / DEG
    hold = int(round(10.0 / dt))
    bad = np.flatnonzero(dev[k0:] >= 1.0 * DEG)
    if bad.size == 0:
        return peak, 0.0
    recovered = bad[-1] + 1
    if dev[k0:].size - recovered < hold:
        return peak, float("nan")  # never recovered for 10 s before the episode ended
    # first time after which it stays inside for at least `hold` steps
    gaps = np.diff(np.concatenate([bad, [dev[k0:].size]]))
    long_enough = np.flatnonzero(gaps > hold)
    recovery = (bad[long_enough[0]] + 1) if long_enough.size else recovered
    return peak, float(recovery * dt)


def episode_metrics(trace: Trace, a_d: np.ndarray, b_d: np.ndarray) -> dict[str, float]:
    """Every metric of :data:`METRIC_DOC` for one episode."""
    dt = float(np.median(np.diff(trace.time_s))) if trace.time_s.size > 1 else 0.1
    x = np.concatenate([trace.attitude, trace.rates], axis=1)
    x_ref = reference_response(trace, a_d, b_d)
    err_cmd = trace.attitude - trace.command
    ov_p, st_p = _step_response(trace.attitude[:, 1], trace.command[:, 1], dt)
    ov_y, st_y = _step_response(trace.attitude[:, 2], trace.command[:, 2], dt)
    peak, recovery = _event_metrics(trace, x_ref, dt)
    fin_rate = np.abs(np.diff(trace.fins_rad, axis=0)) / dt
    metrics = {
        "mean_error_norm_ref": float(np.mean(np.linalg.norm(x - x_ref, axis=1))),
        "mean_error_norm_cmd": float(np.mean(np.linalg.norm(err_cmd, axis=1))) / DEG,
        "rms_roll_deg": float(np.sqrt(np.mean(err_cmd[:, 0] ** 2))) / DEG,
        "rms_pitch_deg": float(np.sqrt(np.mean(err_cmd[:, 1] ** 2))) / DEG,
        "rms_yaw_deg": float(np.sqrt(np.mean(err_cmd[:, 2] ** 2))) / DEG,
        "overshoot_pitch_pct": ov_p,
        "overshoot_yaw_pct": ov_y,
        "settling_pitch_s": st_p,
        "settling_yaw_s": st_y,
        "event_peak_pitch_dev_deg": peak,
        "event_recovery_s": recovery,
        "rms_fin_deg": float(np.sqrt(np.mean(trace.applied_rad[1:] ** 2))) / DEG,
        "mean_fin_rate_dps": float(np.mean(fin_rate)) / DEG if fin_rate.size else 0.0,
        "saturated_fraction": float(np.mean(trace.saturated[1:])),
        "mean_function_error": (
            float(np.mean(np.linalg.norm(trace.f_hat - trace.f_true, axis=1)))
            if trace.f_hat is not None
            else float("nan")
        ),
        "compute_us_per_step": float(np.mean(trace.compute_s)) * 1e6
        if trace.compute_s.size
        else 0.0,
        "episode_return": float(np.sum(trace.reward)),
        "steps": float(trace.time_s.size - 1),
        "terminated": float(trace.terminated),
    }
    return metrics
