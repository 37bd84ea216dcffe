"""The paper's own checks, apart from the benchmark: Fig. 1's sweep over the number of kernel
centres and the dead zone (16) / ultimate bound of Corollary 1, both on the exact paper-exp1
schedule with the paper-setting RKHS-MRAC (ideal fins, no servo rate limit, as in the paper).

Writes ``<out>/paper_checks.md`` (the tables docs/controller.md cites), ``paper_checks.json`` and
``fig_centers.png``.

    python scripts/paper_checks.py                 # the full 1300 s runs (about 10 min)
    python scripts/paper_checks.py --quick         # 300 s runs, N up to 1458
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402

import auv_env  # noqa: E402, F401
from auv_bench.evaluation import episode_metrics, run_episode  # noqa: E402
from auv_bench.figures import _centers_figure  # noqa: E402
from auv_bench.runner import reference_matrices  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent


def _f_hat(policy, state, obs):
    return np.zeros(3) if state is None else policy.f_hat(state, policy.kernel_input(obs))


def sweep_point(n_centers: int, duration: float | None) -> dict:
    """Fig. 1, one point: state and function error of the RKHS-MRAC with ``n_centers``."""
    import controllers

    env = gym.make("AUVAttitude-v0", scenario="paper-exp1")
    policy = controllers.RKHSMRAC.from_env(env, n_centers=n_centers)
    options = {"duration_s": duration} if duration else {}
    trace = run_episode(env, policy, seed=0, options=options, function_estimate=_f_hat)
    m = episode_metrics(trace, *reference_matrices())
    return {
        "n_centers": policy.n_centers,
        "mean_error_norm_ref": m["mean_error_norm_ref"],
        "mean_function_error": m["mean_function_error"],
        "compute_us_per_step": m["compute_us_per_step"],
    }


def ultimate_bound_check(duration: float | None) -> dict:
    """(16) with C from Corollary 1 and from the sampled true f along the trajectory."""
    import controllers

    env = gym.make("AUVAttitude-v0", scenario="paper-exp1")
    policy = controllers.RKHSMRAC.from_env(env, n_centers=1458)
    obs, info = env.reset(seed=0, options={"duration_s": duration} if duration else {})
    state, start, done = None, np.array([True]), False
    z, f, e = [], [], []
    while not done:
        action, state = policy.predict(obs[None, :], state=state, episode_start=start)
        start = np.array([False])
        obs, _, terminated, truncated, info = env.step(action[0])
        done = terminated or truncated
        z.append(policy.kernel_input(obs))
        f.append(info["f_true"].copy())
        e.append(np.linalg.norm(policy.tracking_error(state, obs)))
    z, f, e = np.array(z), np.array(f), np.array(e)
    bound = policy.ultimate_bound(z[::5], f_samples=f[::5])
    apriori = policy.ultimate_bound(z[::5])
    out = dataclasses.asdict(bound)
    out.update(
        rkhs_norm_R_used_for_apriori=apriori.rkhs_norm_bound,
        c_apriori=apriori.c_apriori,
        dead_zone_apriori=apriori.dead_zone_apriori,
        ultimate_bound_apriori=apriori.ultimate_bound_apriori,
        max_error_second_half=float(np.max(e[e.size // 2 :])),
        mean_error=float(np.mean(e)),
    )
    return out


def markdown(sweep: list[dict], b: dict, duration: float | None) -> str:
    span = f" (first {duration:.0f} s)" if duration else ""
    lines = [
        f"## Error against the number of kernel centres (paper-exp1{span}, Fig. 1)",
        "",
        "| N | mean ‖e‖ | mean ‖f̂ − f‖ | µs per predict |",
        "|---|---|---|---|",
        *(
            f"| {r['n_centers']} | {r['mean_error_norm_ref']:.5f} | "
            f"{r['mean_function_error']:.5f} | {r['compute_us_per_step']:.0f} |"
            for r in sweep
        ),
        "",
        f"## Dead zone and ultimate bound (16), Corollary 1 (paper-exp1{span}, RKHS-MRAC paper)",
        "",
        f"- ||PB|| = {b['pb_norm']:.4g}, lambda_min(Q) = {b['lambda_min_q']:.4g}, level-set "
        f"factor sqrt(lambda_max(P)/lambda_min(P)) = {b['level_set_factor']:.4g}",
        f"- sup over {b['n_samples']} trajectory samples of the power function: P_s = "
        f"{b['sup_power_function']:.4g}, operator-valued {b['sup_operator_power_function']:.4g}"
        f" (<= sqrt(k(0) lambda_max(Bk)) = {np.sqrt(0.1 * 1.5):.4g})",
        f"- empirical C = max ||f - f_N*|| = {b['c_empirical']:.4g} ({b['comparison']} "
        f"comparison element, ||f_N*||_H = {b['comparison_rkhs_norm']:.4g}) -> dead zone (16) "
        f">= {b['dead_zone_empirical']:.4g}",
        f"- a priori C (Corollary 1, R = {b['rkhs_norm_R_used_for_apriori']:.4g}) = "
        f"{b['c_apriori']:.4g} -> dead zone (16) >= {b['dead_zone_apriori']:.4g}",
        f"- dead zone used: {b['dead_zone']:.4g}; tracking error reached: max ||e|| over the "
        f"second half {b['max_error_second_half']:.4g}, mean {b['mean_error']:.4g}",
        f"- ultimate bound on ||e|| implied by the empirical C (dead zone x level-set factor): "
        f"{b['ultimate_bound_empirical']:.4g}",
        "",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--quick", action="store_true", help="300 s runs, N up to 1458")
    p.add_argument("--out", type=Path, default=ROOT / "results", help="output folder")
    p.add_argument("--sweep", type=int, nargs="*", default=[243, 729, 1458, 4374])
    args = p.parse_args(argv)
    duration = 300.0 if args.quick else None
    sizes = [n for n in args.sweep if not (args.quick and n > 1458)]
    sweep = [sweep_point(n, duration) for n in sizes]
    bound = ultimate_bound_check(duration)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "paper_checks.json").write_text(
        json.dumps({"centers_sweep": sweep, "ultimate_bound": bound}, indent=1)
    )
    (args.out / "paper_checks.md").write_text(markdown(sweep, bound, duration))
    _centers_figure(sweep, args.out / "fig_centers.png")
    print(markdown(sweep, bound, duration))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
