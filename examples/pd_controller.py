"""A controller of your own through the benchmark: a PD attitude controller in ten lines.

    auv-bench --quick --policy pd_controller:make_policy          # from this folder
    python -c "from auv_bench import evaluate; import pd_controller as m; \
               print(evaluate(m.make_policy, quick=True).summary['aggregate'])"

The factory gets the scenario's design env (spaces, control_dt, the sensor's noise, the fin
servo, the nominal design model) and returns an object with the stable-baselines3 ``predict``
contract on a batch of observations (n, 18): ``predict(obs, state, episode_start,
deterministic) -> (actions (n, 3) in [-1, 1], state)``.
"""

from __future__ import annotations

import numpy as np


class PD:
    """u = -(Kp e + Kd rate) per axis (roll, pitch, yaw), from the design model's B."""

    def __init__(self, b_diag: np.ndarray, fin_limit: float, bandwidth: float = 0.6) -> None:
        self.kp = bandwidth**2 / b_diag / fin_limit  # critically damped per-axis double integrator
        self.kd = 2.0 * bandwidth / b_diag / fin_limit

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        obs = np.atleast_2d(observation)
        error, rates = obs[:, 12:15], obs[:, 3:6]  # attitude - command, Euler rates
        action = -(self.kp * error + self.kd * rates)
        return np.clip(action, -1.0, 1.0).astype(np.float32), state


def make_policy(env) -> PD:
    _, b = env.unwrapped.design_model()  # (27): x = [angles, rates], B = [[0], diag(b)]
    return PD(np.diag(b[3:6, :]), env.unwrapped.fin_limit_rad)
