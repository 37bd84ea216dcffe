"""Soak the batched env: many steps of random and adversarial actions on every preset and scenario.

For every vehicle preset x scenario x configuration (nominal; ``hydro_perturbation=0.3`` with
``sensor_noise=2``), a batched :class:`auv_env.vector_env.AUVAttitudeVectorEnv` runs its share of
``--steps`` env steps (autoreset on). Sub-env i gets one of three action patterns: uniform random
in [-1, 1]^3, alternating +-1 on every channel each step, or constant full deflection (+1). The
script counts non-finite observations, rewards and info entries (there should be none) and the
episode ends by reason (numerical failure, attitude envelope, truncation), and prints a table.
The exit status is 1 if any non-finite value was seen.

    nice -n 15 python scripts/soak.py --steps 5000000 [--envs 64] [--seed 0]
"""

from __future__ import annotations

import argparse
import itertools
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from auv_env.dynamics.params import VEHICLE_PRESETS  # noqa: E402
from auv_env.task.scenarios import SCENARIOS  # noqa: E402
from auv_env.vector_env import AUVAttitudeVectorEnv  # noqa: E402

CONFIGS = {
    "nominal": {},
    "hydro0.3+noise2": {"hydro_perturbation": 0.3, "sensor_noise": 2.0},
}
PATTERNS = ("random", "alternating", "constant")
INFO_KEYS = ("tracking_error", "fins_rad", "applied_virtual_rad", "f_true", "depth_m", "time_s")


def actions_for(step: int, n: int, rng: np.random.Generator) -> np.ndarray:
    """Sub-env i uses pattern PATTERNS[i % 3] (random, alternating +-1, constant +1)."""
    out = np.empty((n, 3))
    kind = np.arange(n) % len(PATTERNS)
    out[kind == 0] = rng.uniform(-1.0, 1.0, size=(int(np.sum(kind == 0)), 3))
    out[kind == 1] = 1.0 if step % 2 == 0 else -1.0
    out[kind == 2] = 1.0
    return out


def soak_one(vehicle: str, scenario: str, config: dict, steps: int, n: int, seed: int) -> dict:
    """Run ``steps`` env steps (``steps // n`` batched steps); counts of the module docstring."""
    env = AUVAttitudeVectorEnv(n, vehicle=vehicle, scenario=scenario, **config)
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    counts = {"steps": 0, "non_finite": 0, "numerical_failure": 0, "envelope": 0, "truncated": 0}
    for k in range(max(1, steps // n)):
        obs, reward, terminated, truncated, info = env.step(actions_for(k, n, rng))
        counts["steps"] += n
        bad = int(np.sum(~np.isfinite(obs))) + int(np.sum(~np.isfinite(reward)))
        bad += sum(int(np.sum(~np.isfinite(np.asarray(info[key], float)))) for key in INFO_KEYS)
        counts["non_finite"] += bad
        counts["numerical_failure"] += int(np.sum(info["numerical_failure"] & terminated))
        counts["envelope"] += int(np.sum(info["attitude_envelope_exceeded"] & terminated))
        counts["truncated"] += int(np.sum(truncated))
    env.close()
    return counts


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=5_000_000, help="total env steps")
    parser.add_argument("--envs", type=int, default=64, help="sub-envs per batched env")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    combos = list(itertools.product(VEHICLE_PRESETS, SCENARIOS, CONFIGS))
    share = args.steps // len(combos)
    print(
        f"{args.steps:,} env steps over {len(combos)} combinations ({share:,} each), "
        f"{args.envs} sub-envs, patterns {PATTERNS}"
    )
    header = f"{'vehicle':18s} {'scenario':12s} {'config':16s}"
    fields = ("steps", "non_finite", "numerical_failure", "envelope", "truncated")
    print(header + "".join(f"{f:>18s}" for f in fields))
    total = dict.fromkeys(fields, 0)
    start = time.perf_counter()
    for vehicle, scenario, config in combos:
        counts = soak_one(vehicle, scenario, CONFIGS[config], share, args.envs, args.seed)
        for f in fields:
            total[f] += counts[f]
        print(
            f"{vehicle:18s} {scenario:12s} {config:16s}"
            + "".join(f"{counts[f]:>18,}" for f in fields),
            flush=True,
        )
    wall = time.perf_counter() - start
    print(f"{'total':48s}" + "".join(f"{total[f]:>18,}" for f in fields))
    print(f"{wall:.0f} s, {total['steps'] / wall:,.0f} env steps/s")
    return 1 if total["non_finite"] else 0


if __name__ == "__main__":
    raise SystemExit(main())
