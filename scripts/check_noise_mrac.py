"""Check the noise-aware RKHS-MRAC against its targets on paper-exp2 with sensor noise.

Runs the paper's controller (N = 1458 grid centres) on ``paper-exp2`` with ``sensor_noise=2``
over ``duration_s`` (default 3250 s = 32,500 steps), once with today's defaults (the dead zone
sized for noise-free measurements) and once built with ``RKHSMRAC.from_env(env,
sensor_noise=2)``, and prints, for each, the parameter drift and the tracking:

* ``gain_drift``: final ||Kx - Kx*||_F / ||Kx*||_F (Kx* the ideal gains (14));
* ``saturated_last_1000``: fraction of the last 1000 steps with a fin at its limit;
* ``f_hat_norm``: final ||f_hat||_H, against half the projection bound;
* ``mean_error_norm_ref``: :func:`auv_bench.evaluation.episode_metrics`' mean ||x - x_r|| against
  the common reference model (the comparison's metric).

Targets for the noise-aware controller: gain_drift <= 0.2, saturated_last_1000 <= 0.05,
f_hat_norm < bound / 2, and mean_error_norm_ref no worse than the default's on the same run.
The exit status is 0 when every target holds. Takes a few minutes (run it under ``nice``).

    python scripts/check_noise_mrac.py [--duration 3250] [--seed 0] [--noise 2]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import auv_env  # noqa: E402,F401
from auv_bench.evaluation import episode_metrics, run_episode  # noqa: E402
from auv_env.env import AUVAttitudeEnv  # noqa: E402
from controllers import RKHSMRAC, FixedGain  # noqa: E402

GAIN_DRIFT_MAX = 0.2
SATURATED_MAX = 0.05
LAST_STEPS = 1000


def run(policy, env, seed: int, duration: float) -> dict[str, float]:
    """One seeded episode; the drift, saturation, norm and tracking figures of the module doc."""
    last = {}

    def keep_state(pol, state, obs):  # run_episode's per-step hook: remember the final state
        last["state"] = state
        return np.zeros(3)

    start = time.perf_counter()
    trace = run_episode(
        env, policy, seed=seed, options={"duration_s": duration}, function_estimate=keep_state
    )
    wall = time.perf_counter() - start
    reference = FixedGain.from_env(env).discrete_reference
    metrics = episode_metrics(trace, reference.a_d, reference.b_d_r)
    state = last["state"]
    ideal = policy.ideal_kx
    return {
        "steps": metrics["steps"],
        "terminated": metrics["terminated"],
        "gain_drift": float(np.linalg.norm(state.kx[0] - ideal) / np.linalg.norm(ideal)),
        "saturated_last_1000": float(np.mean(trace.saturated[-LAST_STEPS:])),
        "f_hat_norm": float(np.sqrt(state.rkhs_norm_sq[0])),
        "mean_error_norm_ref": metrics["mean_error_norm_ref"],
        "adapting_fraction": float(state.adapting_steps[0] / max(1, state.steps[0])),
        "wall_s": wall,
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=3250.0, help="episode length, s")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--noise", type=float, default=2.0, help="the env's sensor_noise")
    args = parser.parse_args()
    env = AUVAttitudeEnv(scenario="paper-exp2", sensor_noise=args.noise)
    default = RKHSMRAC.from_env(env)
    aware = RKHSMRAC.from_env(env, sensor_noise=args.noise)
    bound = aware.settings.rkhs_norm_bound
    print(f"paper-exp2, sensor_noise={args.noise}, {args.duration:g} s, seed {args.seed}")
    print(f"default:     {default!r}")
    print(f"noise-aware: {aware!r}")
    rows = {
        "default": run(default, env, args.seed, args.duration),
        "noise-aware": run(aware, env, args.seed, args.duration),
    }
    names = list(rows["default"])
    print(f"{'':22s}" + "".join(f"{k:>14s}" for k in rows))
    for name in names:
        print(f"{name:22s}" + "".join(f"{rows[k][name]:14.4g}" for k in rows))
    new, old = rows["noise-aware"], rows["default"]
    checks = [
        (
            f"gain drift {new['gain_drift']:.3f} <= {GAIN_DRIFT_MAX}",
            new["gain_drift"] <= GAIN_DRIFT_MAX,
        ),
        (
            f"saturated fraction (last {LAST_STEPS}) {new['saturated_last_1000']:.3f} <= "
            f"{SATURATED_MAX}",
            new["saturated_last_1000"] <= SATURATED_MAX,
        ),
        (
            f"||f_hat||_H {new['f_hat_norm']:.3f} < bound / 2 = {0.5 * bound:.3g}",
            new["f_hat_norm"] < 0.5 * bound,
        ),
        (
            f"mean_error_norm_ref {new['mean_error_norm_ref']:.5f} <= default's "
            f"{old['mean_error_norm_ref']:.5f}",
            new["mean_error_norm_ref"] <= old["mean_error_norm_ref"],
        ),
        ("no termination", new["terminated"] == 0.0),
    ]
    for text, ok in checks:
        print(("PASS  " if ok else "FAIL  ") + text)
    return 0 if all(ok for _, ok in checks) else 1


if __name__ == "__main__":
    raise SystemExit(main())
