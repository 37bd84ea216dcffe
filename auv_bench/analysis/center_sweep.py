"""Fig. 1 sweep extended to 10^4, 10^5 and 10^6 centres with the tensor-product kernel.

The paper calls more than 1458 centres prohibitive, and with the dense (isotropic Matern-5/2)
kernel the sweep of ``scripts/paper_checks.py`` stops at 4374. The tensor-product Matern-5/2 kernel
(``kernel="product"``, :mod:`controllers.product_basis`) makes k(z) and u(z) = Ks^{-1} k(z)
O(N), so the same ``paper-exp1`` run (1300 s, dt = 0.1 s, seed 0, default RKHS-MRAC settings)
can be made with up to 10^6 centres. Each point runs one episode and records:

* ``mean_error_norm_ref``: mean ||x - x_r|| against the common reference model
  (``episode_metrics``, the metric of the Fig. 1 sweep in ``paper_checks.py``);
* ``mean_error_norm_ctrl``: mean of the controller's own ||e|| = ||x - x_r|| (its hedged
  reference state, ``policy.tracking_error``), and ``steady_max_error``, its maximum over the
  second half of the run (the quantity an ultimate bound has to cover);
* ``mean_function_error``: mean ||f_hat - f_true|| along the run (``episode_metrics``);
* ``sup_power_function`` / ``sup_operator_power_function``: max of P_s and of
  sqrt(lambda_max(Bk)) P_s over the kernel inputs z of every 5th step (as ``paper_checks.py``);
* the a-priori C of Corollary 1, R sqrt(lambda_max(Bk)) sup P_s with R the projection radius
  (``rkhs_norm_bound`` = 10), its dead-zone bound (16) and ultimate bound;
* the empirical C (below), its dead-zone bound (16), 2 ||PB|| C / lambda_min(Q), and its
  ultimate bound max(dead zone, (16)) sqrt(lambda_max(P) / lambda_min(P));
* ``compute_us_per_step`` (mean wall time of one ``predict``), build and episode wall times.

**The empirical C.** Prop. 1 needs C >= sup over Omega of ||f(z) - f_N*(z)|| for some fixed
f_N* in H_N. Two estimates from the M = T/5 samples (z_j, f_true_j) of the run:

* ``c_in_sample``: what ``paper_checks.py`` reports, the largest residual of the ridge fit of all
  M samples (ridge 1e-8 k(0)). For N >= M the fit interpolates the samples and this C is
  near 0 whatever f is: it says nothing about sup over Omega.
* ``c_cv`` (the one the bounds use): 5-fold cross-validation over *contiguous* time blocks
  (260 s each on the full run; neighbouring samples are 0.5 s apart and nearly repeat each
  other, so interleaved folds would be in-sample in disguise). For each block f_N* is the ridge
  fit of the other four blocks, and C is the largest ||f - f_N*|| on the held-out block,
  maximised over the blocks. The ridge is taken from {1e-8, 1e-6, 1e-4, 1e-3, 1e-2, 1e-1} k(0)
  as the one with the smallest such C; that choice uses the held-out errors, so ``c_cv`` is
  slightly optimistic, which can only favour the bound.
* ``c_cv_second_half``: the same held-out errors, maximised over the samples of the second
  half only (Omega = where the trajectory stays after the initial transient; the more lenient
  reading of the ultimate bound, which is compared with the max ||e|| over that half).

Why not the interpolant Pi_N f at the centres: the env's f_true is B2^{-1} x_ddot - delta
(``auv_env.physics_step.diagnostics``); it depends on the applied fins delta (the fin effectiveness
falls with u^2, so df/d delta is about -3 % at the cruise speed and -13 % at 1.4 m/s) and on
the fin actuator state, not on z alone, so f(z) is not defined off the trajectory.

The ridge fit is computed in sample space, exactly and in O(N)-free memory: the minimiser of
||K c - f||^2 + mu c^T Ks c over c in R^N (K the M x N kernel matrix) is the kernel ridge
regression with the reproducing kernel of H_N, k_N(x, y) = k(x)^T Ks^{-1} k(y), so only the
M x M matrix Q = K Ks^{-1} K^T is needed. For the product kernel on a tensor grid
Q = a prod_d (K_d(Z)^T (K_d + jitter I)^{-1} K_d(Z)) (Hadamard product of 9 per-axis M x M
matrices; no N-vector at all, also at N = 10^6); for the dense kernel Q = K Ks^{-1} K^T from
the basis. The fit of component i is f_N*,i(z) = k_N(z, Z) (Q + mu I)^{-1} f_i, its norm is
||f_N*||_H^2 = trace(Bk^{-1} beta^T Q beta). With the same ridge this is the fit of
``MRACPolicy.ultimate_bound(z, f_samples=f)`` (the tests check that they agree).

    python scripts/sweep_centers.py                    # full runs (wall times: docs/controller.md)
    python scripts/sweep_centers.py --sizes 1000000    # one product point, merged into the JSON
    python scripts/sweep_centers.py --quick            # short runs, small N (under a minute)
    python scripts/sweep_centers.py --plot-only        # figure from the JSON
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
from scipy.linalg import solve_triangular

import auv_env  # noqa: F401
from auv_bench.evaluation import episode_metrics, run_episode

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = "paper-exp1"
#: product-kernel sizes of the full sweep (grid_counts gives 1458, 2916, 4374, 10368, 98304, 10^6)
PRODUCT_SIZES = [1458, 3000, 4374, 10_000, 100_000, 1_000_000]
#: dense-kernel reference points (the paper's N and the largest of paper_checks.py's sweep)
DENSE_SIZES = [1458, 4374]
QUICK_PRODUCT_SIZES = [243, 1458]
QUICK_DENSE_SIZES = [1458]
QUICK_DURATION_S = 150.0
#: every SAMPLE_STRIDE-th step is a sample of Omega (as paper_checks.py's ultimate_bound_check)
SAMPLE_STRIDE = 5
CV_FOLDS = 5
IN_SAMPLE_RIDGE = 1e-8
RIDGES = (1e-8, 1e-6, 1e-4, 1e-3, 1e-2, 1e-1)
#: the computed bound counts as non-vacuous within this factor of the steady max ||e||
NON_VACUOUS_FACTOR = 2.0
KERNELS = {"dense": "matern52", "product": "product"}


# ----------------------------------------------------------------------------- sample space
def sample_gram(policy, z: np.ndarray) -> np.ndarray:
    """Q = K Ks^{-1} K^T (M x M): the reproducing kernel of H_N at the samples.

    :param policy: an RKHS-MRAC with a dense or tensor-product basis.
    :param z: samples (M, 9) in kernel-input units.
    :return: symmetric (M, M).
    """
    from controllers.product_basis import TensorProductBasis, matern52_factor

    basis = policy.basis
    if isinstance(basis, TensorProductBasis):
        divisors = basis.kernel.scalar.divisors(basis.input_dim)
        q = np.full((z.shape[0], z.shape[0]), basis.kernel.scalar.diag_value)
        for axis, (points, factor) in enumerate(
            zip(basis.axis_points, basis.axis_cholesky_factors, strict=True)
        ):
            k_axis = matern52_factor(np.abs(np.subtract.outer(points, z[:, axis]) / divisors[axis]))
            v = solve_triangular(factor, k_axis, lower=True, check_finite=False)
            q *= v.T @ v
    else:
        kmat = basis.kernel.scalar(z, basis.centers)  # (M, N)
        q = kmat @ (basis.gram_inverse @ kmat.T)
    return 0.5 * (q + q.T)


def _ridge_fit(q_train: np.ndarray, f_train: np.ndarray, mus) -> list[np.ndarray]:
    """beta = (Q + mu I)^{-1} F for several mu from one eigendecomposition of Q."""
    w, v = np.linalg.eigh(q_train)
    w = np.maximum(w, 0.0)
    vf = v.T @ f_train
    return [v @ (vf / (w + mu)[:, None]) for mu in mus]


def empirical_c(policy, z: np.ndarray, f: np.ndarray, folds: int = CV_FOLDS) -> dict:
    """In-sample and block-cross-validated C (module docstring) from samples of f along a run.

    :param policy: the RKHS-MRAC of the run.
    :param z: kernel inputs (M, 9), in time order.
    :param f: f_true at z (M, 3).
    :param folds: number of contiguous blocks.
    :return: dict with ``c_in_sample``, ``c_cv``, ``cv_ridge``, ``c_cv_by_ridge`` and the
        RKHS norms of the fits of all samples.
    """
    q = sample_gram(policy, z)
    k0 = policy.kernel.scalar.diag_value
    bk_inv = np.linalg.inv(policy.kernel.output_matrix)
    mus = [r * k0 for r in RIDGES]

    def norm(beta: np.ndarray) -> float:
        return math.sqrt(max(float(np.trace(bk_inv @ (beta.T @ q @ beta))), 0.0))

    (beta_in,) = _ridge_fit(q, f, [IN_SAMPLE_RIDGE * k0])
    c_in = float(np.max(np.linalg.norm(f - q @ beta_in, axis=1)))
    m = z.shape[0]
    blocks = np.array_split(np.arange(m), folds)
    held_out = np.empty((len(RIDGES), m))  # ||f - f_N*|| at each sample, f_N* fit without its block
    for test in blocks:
        train = np.setdiff1d(np.arange(m), test)
        betas = _ridge_fit(q[np.ix_(train, train)], f[train], mus)
        for i, beta in enumerate(betas):
            held_out[i, test] = np.linalg.norm(f[test] - q[np.ix_(test, train)] @ beta, axis=1)
    worst = held_out.max(axis=1)
    best = int(np.argmin(worst))
    second = held_out[:, m // 2 :].max(axis=1)
    best_second = int(np.argmin(second))
    (beta_best,) = _ridge_fit(q, f, [mus[best]])
    return {
        "n_samples": int(m),
        "c_in_sample": c_in,
        "c_in_sample_fit_rkhs_norm": norm(beta_in),
        "c_cv": float(worst[best]),
        "cv_ridge": RIDGES[best],
        "c_cv_by_ridge": {f"{r:g}": float(c) for r, c in zip(RIDGES, worst, strict=True)},
        "c_cv_by_block": [float(held_out[best, b].max()) for b in blocks],
        "c_cv_fit_rkhs_norm": norm(beta_best),
        "c_cv_second_half": float(second[best_second]),
        "cv_ridge_second_half": RIDGES[best_second],
        "cv_folds": folds,
    }


# ----------------------------------------------------------------------------- one point
def coverage(policy, z: np.ndarray) -> dict:
    """Where the power function is large: the samples' position relative to the centre box and,
    for the product kernel, each axis's share at the sample of sup P_s.

    For the product kernel P_s^2 = a (1 - prod_d (1 - p_d^2)) with p_d^2 = 1 - k_d^T K_d^{-1} k_d
    the relative 1-D power function of axis d, so p_d^2 at the argmax says which axes set sup P.

    :param policy: the RKHS-MRAC.
    :param z: samples (M, 9).
    :return: dict (KERNEL_INPUT_NAMES order for the per-axis lists).
    """
    from controllers.product_basis import TensorProductBasis, matern52_factor

    center = np.asarray(policy.settings.box_center)
    half = np.asarray(policy.settings.box_halfwidth)
    excess = np.abs(z - center) / half  # <= 1 inside the box
    power = policy.basis.power_function_many(z)
    top = int(np.argmax(power))
    out = {
        "fraction_outside_box": float(np.mean(np.any(excess > 1.0, axis=1))),
        "box_excess_max": [float(v) for v in excess.max(axis=0)],
        "mean_power_function": float(np.mean(power)),
        "sup_power_sample": top,
        "sup_power_box_excess": [float(v) for v in excess[top]],
    }
    basis = policy.basis
    if isinstance(basis, TensorProductBasis):
        divisors = basis.kernel.scalar.divisors(basis.input_dim)
        shares = []
        for axis, (points, factor) in enumerate(
            zip(basis.axis_points, basis.axis_cholesky_factors, strict=True)
        ):
            k_axis = matern52_factor(np.abs(points - z[top, axis]) / divisors[axis])
            v = solve_triangular(factor, k_axis, lower=True, check_finite=False)
            shares.append(float(max(1.0 - v @ v, 0.0)))
        out["sup_power_axis_p2"] = shares
        out["axis_spacing_over_l"] = [
            float(np.min(np.diff(a)) / d) if a.size > 1 else None
            for a, d in zip(basis.axis_points, divisors, strict=True)
        ]
    return out


def reference_matrices():
    """(A_d, B_d) of the common reference model (as paper_checks.py's Fig. 1 sweep)."""
    import controllers

    reference = controllers.FixedGain.from_env(gym.make("AUVAttitude-v0")).discrete_reference
    return reference.a_d, reference.b_d_r


def sweep_point(kind: str, n_centers: int, duration_s: float | None) -> dict:
    """One Fig. 1 point on paper-exp1 (seed 0) with ``kind`` in ("dense", "product").

    :param kind: kernel of the RKHS-MRAC.
    :param n_centers: requested N (layout ``grid_counts``).
    :param duration_s: episode length, None for the full 1300 s.
    :return: the record (module docstring).
    """
    import controllers

    env = gym.make("AUVAttitude-v0", scenario=SCENARIO)
    t0 = time.perf_counter()
    policy = controllers.RKHSMRAC.from_env(env, n_centers=n_centers, kernel=KERNELS[kind])
    build_s = time.perf_counter() - t0
    zs, errors = [], []

    def estimate(pol, state, obs):
        zs.append(pol.kernel_input(obs))
        if state is None:
            errors.append(np.nan)
            return np.zeros(3)
        errors.append(float(np.linalg.norm(pol.tracking_error(state, obs))))
        return pol.f_hat(state, zs[-1])

    options = {"duration_s": duration_s} if duration_s else {}
    t0 = time.perf_counter()
    trace = run_episode(env, policy, seed=0, options=options, function_estimate=estimate)
    episode_s = time.perf_counter() - t0
    env.close()
    m = episode_metrics(trace, *reference_matrices())
    # rows 1..T (after each step), as paper_checks.py's ultimate_bound_check
    z, f, e = np.array(zs[1:]), trace.f_true[1:], np.array(errors[1:])
    t0 = time.perf_counter()
    samples, f_samples = z[::SAMPLE_STRIDE], f[::SAMPLE_STRIDE]
    apriori = policy.ultimate_bound(samples)
    emp = empirical_c(policy, samples, f_samples)
    cover = coverage(policy, samples)
    analysis_s = time.perf_counter() - t0
    level = apriori.level_set_factor
    dz = policy.settings.dead_zone
    steady_max = float(np.max(e[e.size // 2 :]))
    out = {
        "kernel": kind,
        "n_centers": policy.n_centers,
        "counts": list(getattr(policy.basis, "counts", ())) or None,
        "duration_s": float(trace.time_s[-1]),
        "steps": int(trace.time_s.size - 1),
        "terminated": bool(trace.terminated),
        "mean_error_norm_ref": m["mean_error_norm_ref"],
        "mean_error_norm_ctrl": float(np.mean(e)),
        "steady_max_error": steady_max,
        "mean_function_error": m["mean_function_error"],
        "compute_us_per_step": m["compute_us_per_step"],
        "sup_power_function": apriori.sup_power_function,
        "sup_operator_power_function": apriori.sup_operator_power_function,
        "power_function_ceiling": math.sqrt(
            policy.kernel.scalar.diag_value * policy.kernel.lambda_max
        ),
        "rkhs_norm_R": apriori.rkhs_norm_bound,
        "c_apriori": apriori.c_apriori,
        "dead_zone_apriori": apriori.dead_zone_apriori,
        "ultimate_bound_apriori": apriori.ultimate_bound_apriori,
        **emp,
        **cover,
        "dead_zone": dz,
        "pb_norm": apriori.pb_norm,
        "lambda_min_q": apriori.lambda_min_q,
        "level_set_factor": level,
    }
    for name in ("c_in_sample", "c_cv", "c_cv_second_half"):
        lower = policy.dead_zone_lower_bound(emp[name])
        tag = name[2:]
        out[f"dead_zone_{tag}"] = lower
        out[f"ultimate_bound_{tag}"] = max(dz, lower) * level
    out["bound_ratio_cv"] = out["ultimate_bound_cv"] / steady_max
    out["bound_ratio_cv_second_half"] = out["ultimate_bound_cv_second_half"] / steady_max
    out["bound_ratio_apriori"] = out["ultimate_bound_apriori"] / steady_max
    out["non_vacuous_cv"] = bool(out["bound_ratio_cv"] <= NON_VACUOUS_FACTOR)
    out["non_vacuous_cv_second_half"] = bool(
        out["bound_ratio_cv_second_half"] <= NON_VACUOUS_FACTOR
    )
    out["non_vacuous_apriori"] = bool(out["bound_ratio_apriori"] <= NON_VACUOUS_FACTOR)
    out["build_s"], out["episode_s"], out["analysis_s"] = build_s, episode_s, analysis_s
    return out


# ----------------------------------------------------------------------------- outputs
def _key(point: dict) -> tuple:
    return point["kernel"], point["n_centers"]


def merge(path: Path, new: dict) -> list[dict]:
    """Add ``new`` to the points stored in ``path`` (replacing one of the same kernel and N run
    over the same duration; points of another duration are dropped) and write the file."""
    points = json.loads(path.read_text())["points"] if path.exists() else []
    points = [
        p
        for p in points
        if _key(p) != _key(new) and math.isclose(p["duration_s"], new["duration_s"])
    ]
    points.append(new)
    points.sort(key=lambda p: (p["kernel"], p["n_centers"]))
    path.parent.mkdir(parents=True, exist_ok=True)
    body = {
        "scenario": SCENARIO,
        "seed": 0,
        "sample_stride": SAMPLE_STRIDE,
        "non_vacuous_factor": NON_VACUOUS_FACTOR,
        "points": points,
    }
    path.write_text(json.dumps(body, indent=1) + "\n")
    return points


def plot(points: list[dict], path: Path) -> None:
    """Errors, power function and bounds against N (log x), dense points marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    points = [dict(p) for p in points]  # the derived entries below stay local
    for p in points:
        p["mean_operator_power_function"] = (
            p["mean_power_function"] * p["sup_operator_power_function"] / p["sup_power_function"]
        )
    prod = sorted((p for p in points if p["kernel"] == "product"), key=lambda p: p["n_centers"])
    dense = sorted((p for p in points if p["kernel"] == "dense"), key=lambda p: p["n_centers"])
    fig, axes = plt.subplots(2, 2, figsize=(11, 8), sharex=True)

    def series(ax, key, label, color, scale=1.0):
        for group, style in ((prod, "-o"), (dense, "s")):
            if group:
                ax.plot(
                    [p["n_centers"] for p in group],
                    [scale * p[key] for p in group],
                    style,
                    color=color,
                    mfc="none" if group is dense else color,
                    ms=8 if group is dense else 5,
                    label=f"{label} ({'product' if group is prod else 'dense'})",
                )

    def spread(key):
        values = [p[key] for p in points]
        return max(values) / min(values)

    ax = axes[0, 0]
    series(ax, "mean_error_norm_ref", "mean ||e|| (reference model)", "C0")
    series(ax, "mean_error_norm_ctrl", "mean ||x - x_r|| (controller)", "C1")
    ax.set_ylabel("state error")
    ax.set_title(f"state error (zoomed: max/min = {spread('mean_error_norm_ref'):.3f})")
    ax = axes[0, 1]
    series(ax, "mean_function_error", "mean ||f_hat - f||", "C2")
    ax.set_title(f"function error (zoomed: max/min = {spread('mean_function_error'):.3f})")
    ax = axes[1, 0]
    series(ax, "sup_operator_power_function", "sup P^a along the run", "C3")
    series(ax, "mean_operator_power_function", "mean P^a along the run", "C9")
    ceiling = points[0]["power_function_ceiling"]
    ax.axhline(ceiling, color="0.5", ls=":", label="sqrt(k(0) lambda_max(Bk))")
    ax.set_ylim(0.0, 1.1 * ceiling)
    ax.set_title("operator power function")
    ax.set_ylabel("P")
    ax = axes[1, 1]
    series(ax, "ultimate_bound_apriori", "a-priori (Cor. 1, R = 10)", "C4")
    series(ax, "ultimate_bound_cv", "empirical C, cross-validated", "C5")
    series(ax, "ultimate_bound_cv_second_half", "empirical C, cross-val., 2nd half", "C6")
    series(ax, "ultimate_bound_in_sample", "empirical C, in-sample", "C7")
    series(ax, "steady_max_error", "observed max ||e||, 2nd half", "k")
    for group in (prod, dense):
        if group:
            ax.plot(
                [p["n_centers"] for p in group],
                [NON_VACUOUS_FACTOR * p["steady_max_error"] for p in group],
                "--" if group is prod else "x",
                color="k",
                alpha=0.5,
                label=f"{NON_VACUOUS_FACTOR:g}x observed: non-vacuous below"
                if group is prod
                else None,
            )
    ax.set_yscale("log")
    ax.set_title("ultimate bound on ||e||")
    for ax in axes.flat:
        ax.set_xscale("log")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    axes[1, 1].legend(fontsize=6, ncol=2, loc="center")  # the band between 0.3 and 3 is empty
    for ax in axes[1]:
        ax.set_xlabel("number of centres N")
    duration = points[0]["duration_s"]
    fig.suptitle(f"{SCENARIO} ({duration:.0f} s): tensor-product vs dense Matern-5/2 centres")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def markdown_tables(points: list[dict]) -> str:
    """The two tables of docs/controller.md (errors and cost; power function and bounds) from the
    points."""
    order = sorted(points, key=lambda p: (p["n_centers"], p["kernel"] != "dense"))

    def counts(p):
        from controllers.centers import grid_counts
        from controllers.mrac import MRACSettings

        layout = p.get("counts") or grid_counts(p["n_centers"], MRACSettings().dims_priority)
        return "x".join(str(c) for c in layout)

    def mean_op(p):  # mean of the operator power function sqrt(lambda_max(Bk)) P_s
        return p["mean_power_function"] * p["sup_operator_power_function"] / p["sup_power_function"]

    lines = [
        "| kernel | N | points per axis | mean ‖e‖ (ref.) | mean ‖x − x_r‖ | max ‖e‖, 2nd half "
        "| mean ‖f̂ − f‖ | µs per predict | episode wall s |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for p in order:
        lines.append(
            f"| {p['kernel']} | {p['n_centers']} | {counts(p)} | {p['mean_error_norm_ref']:.5f} "
            f"| {p['mean_error_norm_ctrl']:.5f} | {p['steady_max_error']:.4f} "
            f"| {p['mean_function_error']:.5f} | {p['compute_us_per_step']:.0f} "
            f"| {p['episode_s']:.0f} |"
        )
    lines += [
        "",
        "| kernel | N | sup P^a (mean) | C in-sample | C_cv | C_cv, 2nd half "
        "| bound from C_cv (÷ max ‖e‖) | from C_cv, 2nd half (÷) | a-priori, R = 10 (÷) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for p in order:
        lines.append(
            f"| {p['kernel']} | {p['n_centers']} | {p['sup_operator_power_function']:.4f} "
            f"({mean_op(p):.4f}) | {p['c_in_sample']:.4f} | {p['c_cv']:.4f} "
            f"| {p['c_cv_second_half']:.4f} | {p['ultimate_bound_cv']:.3f} "
            f"({p['bound_ratio_cv']:.0f}×) | {p['ultimate_bound_cv_second_half']:.3f} "
            f"({p['bound_ratio_cv_second_half']:.1f}×) | {p['ultimate_bound_apriori']:.1f} "
            f"({p['bound_ratio_apriori']:.0f}×) |"
        )
    return "\n".join(lines)


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="short runs, small N only")
    parser.add_argument("--sizes", type=int, nargs="*", help="product-kernel N (default: all)")
    parser.add_argument("--dense", type=int, nargs="*", help="dense-kernel N (default: all)")
    parser.add_argument("--duration", type=float, help="episode length, s (default: full)")
    parser.add_argument("--json", type=Path, help="results file (merged into)")
    parser.add_argument("--out", type=Path, help="figure file")
    parser.add_argument("--plot-only", action="store_true", help="only redraw the figure")
    parser.add_argument("--table", action="store_true", help="print the controller page's tables")
    args = parser.parse_args(argv)
    suffix = "_quick" if args.quick else ""
    if args.json is None:
        args.json = ROOT / "results" / f"sweep_product{suffix}.json"
    if args.out is None:
        args.out = ROOT / "results" / f"fig_centers_product{suffix}.png"
    if args.duration is None and args.quick:
        args.duration = QUICK_DURATION_S
    given = args.sizes is not None or args.dense is not None
    if args.sizes is None:
        args.sizes = [] if given else (QUICK_PRODUCT_SIZES if args.quick else PRODUCT_SIZES)
    if args.dense is None:
        args.dense = [] if given else (QUICK_DENSE_SIZES if args.quick else DENSE_SIZES)
    return args


def main(argv: list[str] | None = None) -> int:
    """``scripts/sweep_centers.py``."""
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    args = parse_args(argv)
    points = json.loads(args.json.read_text())["points"] if args.json.exists() else []
    if not args.plot_only:
        for kind, sizes in (("dense", args.dense), ("product", args.sizes)):
            for n in sizes:
                p = sweep_point(kind, n, args.duration)
                points = merge(args.json, p)
                print(
                    f"{kind:7s} N={p['n_centers']:8d}: ||e||ref {p['mean_error_norm_ref']:.5f} "
                    f"||e|| {p['mean_error_norm_ctrl']:.5f} max2 {p['steady_max_error']:.4f} "
                    f"||f~|| {p['mean_function_error']:.5f} supP {p['sup_power_function']:.4f} "
                    f"C in/cv/cv2 {p['c_in_sample']:.4g}/{p['c_cv']:.4g}/"
                    f"{p['c_cv_second_half']:.4g} "
                    f"bound cv {p['ultimate_bound_cv']:.4g} apriori "
                    f"{p['ultimate_bound_apriori']:.4g} | {p['compute_us_per_step']:.0f} us/step, "
                    f"episode {p['episode_s']:.0f} s",
                    flush=True,
                )
    if not points:
        print(f"no points in {args.json}", file=sys.stderr)
        return 1
    plot(points, args.out)
    print(f"wrote {args.json} and {args.out}")
    if args.table:
        print(markdown_tables(points))
    return 0


if __name__ == "__main__":
    sys.exit(main())
