"""The centre sweep with the tensor-product kernel: ``auv_bench.analysis.center_sweep``, run
through its command line ``scripts/sweep_centers.py``.

The quick path runs end to end and writes its JSON and figure; on that shortened run the
product kernel at the paper's N = 1458 behaves like the dense kernel, and the cross-validated C
is never below the in-sample C. The sample-space fit the script uses for C at any N is checked
against ``MRACPolicy.ultimate_bound`` (dense normal equations in H_N) where both can run, and
the reason for cross-validating (an interpolating fit makes the in-sample C vanish) is checked
directly.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import auv_env  # noqa: F401
import controllers

ROOT = Path(__file__).resolve().parent.parent


def _script():
    from auv_bench.analysis import center_sweep

    return center_sweep


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep")
    json_path, fig_path = out / "sweep.json", out / "fig.png"
    proc = subprocess.run(
        [
            sys.executable,
            str(ROOT / "scripts" / "sweep_centers.py"),
            "--quick",
            "--json",
            str(json_path),
            "--out",
            str(fig_path),
        ],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=ROOT,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(json_path.read_text()), fig_path


def test_quick_run_writes_every_point_and_the_figure(quick):
    body, fig_path = quick
    assert fig_path.stat().st_size > 10_000
    keys = {(p["kernel"], p["n_centers"]) for p in body["points"]}
    assert keys == {("dense", 1458), ("product", 243), ("product", 1458)}
    for p in body["points"]:
        assert p["duration_s"] == pytest.approx(150.0)
        assert not p["terminated"]
        for name in (
            "mean_error_norm_ref",
            "mean_error_norm_ctrl",
            "steady_max_error",
            "mean_function_error",
            "sup_operator_power_function",
            "c_in_sample",
            "c_cv",
            "c_cv_second_half",
            "ultimate_bound_cv",
            "ultimate_bound_apriori",
            "compute_us_per_step",
        ):
            assert math.isfinite(p[name]) and p[name] >= 0.0, (p["kernel"], name)
        # the bounds are the formulas of (16) and the level-set factor
        lower = 2.0 * p["pb_norm"] * p["c_cv"] / p["lambda_min_q"]
        assert p["dead_zone_cv"] == pytest.approx(lower)
        assert p["ultimate_bound_cv"] == pytest.approx(
            max(p["dead_zone"], lower) * p["level_set_factor"]
        )
        assert p["c_apriori"] == pytest.approx(p["rkhs_norm_R"] * p["sup_operator_power_function"])


def test_product_kernel_at_1458_is_of_the_order_of_the_dense_kernel(quick):
    body, _ = quick
    by = {(p["kernel"], p["n_centers"]): p for p in body["points"]}
    dense, product = by[("dense", 1458)], by[("product", 1458)]
    assert product["counts"] == [3, 3, 1, 2, 3, 3, 1, 3, 3]
    for name in ("mean_error_norm_ref", "mean_function_error", "steady_max_error"):
        assert 0.5 < product[name] / dense[name] < 2.0, name
    assert product["sup_operator_power_function"] <= product["power_function_ceiling"]


def test_cross_validated_c_is_at_least_the_in_sample_c(quick):
    body, _ = quick
    for p in body["points"]:
        assert p["c_cv"] >= p["c_in_sample"], (p["kernel"], p["n_centers"])
        assert p["c_cv"] >= p["c_cv_second_half"]


def _samples(policy, m, seed=0):
    """Points of the centre box and a smooth vector function on them (M, 9), (M, 3)."""
    low, high = policy.settings.box()
    z = np.random.default_rng(seed).uniform(low, high, size=(m, 9))
    u = (z - (low + high) / 2) / (high - low)
    f = np.stack([np.sin(3 * u[:, 1]) + u[:, 0], np.cos(2 * u[:, 4]), u[:, 8] * u[:, 3]], 1)
    return z, 0.01 * f


@pytest.mark.parametrize("kernel", ["matern52", "product"])
def test_sample_space_fit_equals_the_ultimate_bound_fit(kernel):
    script = _script()
    env = gym.make("AUVAttitude-v0")
    policy = controllers.RKHSMRAC.from_env(env, n_centers=243, kernel=kernel)
    z, f = _samples(policy, 400)
    emp = script.empirical_c(policy, z, f)
    # the definition: min ||K c - f||^2 + mu c^T Ks c as one stacked (stable) least-squares problem
    basis = policy.basis
    kmat = policy.kernel.scalar(z, basis.centers)
    gram = basis.scalar_gram() if kernel == "product" else np.linalg.inv(basis.gram_inverse)
    mu = script.IN_SAMPLE_RIDGE * policy.kernel.scalar.diag_value
    stacked = np.vstack([kmat, math.sqrt(mu) * np.linalg.cholesky(gram).T])
    rhs = np.vstack([f, np.zeros((basis.n_centers, 3))])
    coef = np.linalg.lstsq(stacked, rhs, rcond=None)[0]
    c_direct = float(np.max(np.linalg.norm(f - kmat @ coef, axis=1)))
    assert emp["c_in_sample"] == pytest.approx(c_direct, rel=1e-6)
    bk_inv = np.linalg.inv(policy.kernel.output_matrix)
    norm_direct = math.sqrt(np.trace(bk_inv @ coef.T @ gram @ coef))
    assert emp["c_in_sample_fit_rkhs_norm"] == pytest.approx(norm_direct, rel=1e-4)
    # ultimate_bound solves the normal equations K^T K + mu Ks (condition number squared). They
    # are accurate for the dense kernel; for the product kernel's Gram (condition ~1e14 here)
    # they are not (C moves by about 1 % with the BLAS thread count, documented in
    # controllers.mrac.bounds), which is why the sweep uses the sample-space fit checked above.
    if kernel == "matern52":
        bound = policy.ultimate_bound(z, f_samples=f, ridge=script.IN_SAMPLE_RIDGE)
        assert emp["c_in_sample"] == pytest.approx(bound.c_empirical, rel=1e-3)


def test_in_sample_c_vanishes_when_the_fit_interpolates():
    # N = 1458 centres, 200 samples: the ridge fit in H_N interpolates them, so the in-sample
    # C says nothing about f off the samples; the held-out C does not vanish
    script = _script()
    env = gym.make("AUVAttitude-v0")
    policy = controllers.RKHSMRAC.from_env(env, n_centers=1458, kernel="product")
    z, f = _samples(policy, 200, seed=1)
    emp = script.empirical_c(policy, z, f)
    assert emp["c_in_sample"] < 1e-3 * emp["c_cv"]
    assert emp["c_cv"] > 0.1 * float(np.max(np.linalg.norm(f - f.mean(0), axis=1)))
