"""Time one RKHS-MRAC ``predict`` against the floor of the exact law, and a paper-exp2 run.

For each number of centres N the script builds the controller on AUVAttitude-v0 (paper grid
layout from ``grid_counts``) and times, in the same process and with the same arrays:

* ``predict``: one control step for a single env while adapting (dead zone 0, so the full
  update law (28) runs every step);
* the floor of the exact law: one kernel vector k(z) plus one dense N x N matrix-vector product
  Ks^{-1} k(z) (docs/controller.md, "Cost of a step"), the two operations no implementation of the
  Gram-weighted law can avoid.

The ratio predict / floor is printed (target: <= 1.5). Then the tensor-product kernel
(``kernel="product"``, O(N) per step on a full tensor grid) is timed in the same run: ``predict``
at N = 10^5 against the dense kernel at the paper's N = 1458 (ratio printed, target <= 1), and
at N = 10^6 against the 100 ms control period. Then the wall time of a whole paper-exp2 episode
(13000 steps) with N = 1458 is printed, split into controller and env time.

Command line: ``python scripts/bench_mrac.py [--quick] [--repeats R] [--json PATH]``.
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass

import gymnasium as gym
import numpy as np

import auv_env  # noqa: F401  (registers AUVAttitude-v0)
from controllers import RKHSMRAC

FULL_SIZES = (243, 729, 1458, 4374, 10000)
QUICK_SIZES = (243, 729)
#: (N of the product kernel, N of the dense kernel it is compared with)
PRODUCT_VS_DENSE = (100_000, 1458)
PRODUCT_LARGE = 1_000_000


@dataclass(frozen=True)
class Args:
    """Command-line arguments.

    :param quick: small N only (243, 729), no N = 10^6 product kernel and no paper-exp2 run.
    :param repeats: timing repeats per N (the minimum over repeats is reported).
    :param json_path: optional path of a JSON file receiving the results.
    """

    quick: bool
    repeats: int
    json_path: str | None


@dataclass(frozen=True)
class Timing:
    """One line of the table (microseconds per step)."""

    n_centers: int
    predict_us: float
    floor_us: float
    ratio: float


def parse_args() -> Args:
    """Parse the command line."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="small N only, no paper-exp2 run")
    parser.add_argument("--repeats", type=int, default=5, help="timing repeats (min is kept)")
    parser.add_argument("--json", dest="json_path", default=None, help="write results here")
    ns = parser.parse_args()
    return Args(quick=ns.quick, repeats=max(1, ns.repeats), json_path=ns.json_path)


def _loops_for(n_centers: int) -> int:
    return int(np.clip(4e8 / n_centers**2, 20, 4000))


def _time_per_call(fn: Callable[[], object], loops: int) -> float:
    """Mean time of ``fn()`` over ``loops`` calls, in microseconds."""
    start = time.perf_counter()
    for _ in range(loops):
        fn()
    return (time.perf_counter() - start) / loops * 1e6


def time_predict(env: gym.Env, n_centers: int, repeats: int) -> Timing:
    """Time ``predict`` and the floor for one N (same kernel routine, centres and Ks^{-1}).

    Floor and predict are timed alternately in each repeat (the machine may be shared); the
    minimum of each over the repeats is reported, and their ratio.
    """
    policy = RKHSMRAC.from_env(env, n_centers=n_centers, dead_zone=0.0)
    obs, _ = env.reset(seed=0)
    action, state = policy.predict(obs)
    for _ in range(20):  # move away from the initial state so that every step adapts
        obs, *_ = env.step(action)
        action, state = policy.predict(obs, state)
    z = policy.kernel_input(obs)
    vector, centres = policy.kernel.scalar.vector, policy.basis.centers_scaled
    kinv = policy.basis.gram_inverse

    def floor() -> None:
        np.dot(kinv, vector(centres, z))

    def step() -> None:
        policy.predict(obs, state)

    loops = _loops_for(n_centers)
    floors, predicts = [], []
    for _ in range(repeats):
        floors.append(_time_per_call(floor, loops))
        predicts.append(_time_per_call(step, loops))
    floor_us, predict_us = min(floors), min(predicts)
    return Timing(n_centers, predict_us, floor_us, predict_us / floor_us)


def _adapting_policy(env: gym.Env, **kwargs: object) -> tuple[RKHSMRAC, np.ndarray, object]:
    """A policy with dead zone 0 and an observation / state 20 steps into paper-exp1."""
    policy = RKHSMRAC.from_env(env, dead_zone=0.0, **kwargs)
    obs, _ = env.reset(seed=0)
    action, state = policy.predict(obs)
    for _ in range(20):
        obs, *_ = env.step(action)
        action, state = policy.predict(obs, state)
    return policy, obs, state


def time_product(env: gym.Env, repeats: int, quick: bool) -> dict[str, float]:
    """``predict`` with the product kernel at N = 10^5 against the dense kernel at N = 1458
    (alternately, minimum over repeats), and at N = 10^6 (unless ``quick``), microseconds."""
    n_product, n_dense = PRODUCT_VS_DENSE
    product, obs_p, state_p = _adapting_policy(env, n_centers=n_product, kernel="product")
    dense, obs_d, state_d = _adapting_policy(env, n_centers=n_dense)
    products, denses = [], []
    for _ in range(repeats):
        products.append(_time_per_call(lambda: product.predict(obs_p, state_p), 40))
        denses.append(_time_per_call(lambda: dense.predict(obs_d, state_d), 40))
    out = {
        "product_n_centers": product.n_centers,
        "product_predict_us": min(products),
        "dense_n_centers": dense.n_centers,
        "dense_predict_us": min(denses),
    }
    out["ratio"] = out["product_predict_us"] / out["dense_predict_us"]
    if not quick:
        del product, state_p
        large, obs_l, state_l = _adapting_policy(env, n_centers=PRODUCT_LARGE, kernel="product")
        out["large_n_centers"] = large.n_centers
        out["large_predict_us"] = min(
            _time_per_call(lambda: large.predict(obs_l, state_l), 5) for _ in range(repeats)
        )
    return out


def time_paper_exp2(n_centers: int = 1458) -> dict[str, float]:
    """Wall time of one whole paper-exp2 episode (13000 steps)."""
    env = gym.make("AUVAttitude-v0", scenario="paper-exp2")
    policy = RKHSMRAC.from_env(env, n_centers=n_centers)
    obs, _ = env.reset(seed=0)
    state, steps, controller_s = None, 0, 0.0
    start = time.perf_counter()
    while True:
        tick = time.perf_counter()
        action, state = policy.predict(obs, state)
        controller_s += time.perf_counter() - tick
        obs, _, terminated, truncated, _ = env.step(action)
        steps += 1
        if terminated or truncated:
            break
    wall = time.perf_counter() - start
    return {
        "n_centers": n_centers,
        "steps": steps,
        "wall_s": wall,
        "controller_s": controller_s,
        "env_s": wall - controller_s,
    }


def main() -> None:
    """Run the benchmark and print the table."""
    args = parse_args()
    env = gym.make("AUVAttitude-v0", scenario="paper-exp1")
    sizes = QUICK_SIZES if args.quick else FULL_SIZES
    print(f"{'N':>6} {'predict [us]':>13} {'floor [us]':>11} {'ratio':>6}")
    rows = []
    for n in sizes:
        row = time_predict(env, n, args.repeats)
        rows.append(row)
        print(
            f"{row.n_centers:>6} {row.predict_us:>13.1f} {row.floor_us:>11.1f} {row.ratio:>6.2f}",
            flush=True,
        )
    result: dict = {"predict": [asdict(r) for r in rows]}
    prod = time_product(env, args.repeats, args.quick)
    result["product_kernel"] = prod
    print(
        f"product kernel, N = {prod['product_n_centers']}: {prod['product_predict_us']:.1f} us; "
        f"dense, N = {prod['dense_n_centers']}: {prod['dense_predict_us']:.1f} us; "
        f"ratio {prod['ratio']:.2f} (target <= 1)",
        flush=True,
    )
    if "large_predict_us" in prod:
        print(
            f"product kernel, N = {prod['large_n_centers']}: "
            f"{prod['large_predict_us'] / 1e3:.1f} ms per predict "
            f"({prod['large_predict_us'] / 1e5:.0%} of the 100 ms control period)",
            flush=True,
        )
    if not args.quick:
        run = time_paper_exp2()
        result["paper_exp2"] = run
        print(
            f"paper-exp2, N = {run['n_centers']}: {run['steps']} steps in {run['wall_s']:.1f} s "
            f"(controller {run['controller_s']:.1f} s, env {run['env_s']:.1f} s)"
        )
    if args.json_path:
        with open(args.json_path, "w", encoding="utf-8") as handle:
            json.dump(result, handle, indent=2)


if __name__ == "__main__":
    main()
