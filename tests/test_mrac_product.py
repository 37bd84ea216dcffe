"""The RKHS-MRAC with the tensor-product Matern-5/2 kernel (``kernel="product"``).

The controller runs the same compiled law with a :class:`TensorProductBasis` behind the basis
interface; these tests check it against the same law with a dense basis of the product kernel
built from its definition, and that the large-N controller builds, steps, batches, saves and
bounds.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_mrac import DesignOnlyEnv, _few_steps

from controllers import RKHSMRAC, MRACState, PolicyFileError
from controllers.centers import grid_centers, grid_counts
from controllers.product_basis import ProductMatern52, ProductSeparableKernel, TensorProductBasis


def _matern52_1d(r: np.ndarray) -> np.ndarray:
    """m(r) = (1 + sqrt5 r + 5 r^2 / 3) exp(-sqrt5 r), by hand."""
    s = math.sqrt(5.0) * r
    return (1.0 + s + s * s / 3.0) * np.exp(-s)


class DenseProductBasis:
    """The basis interface for the product kernel from dense matrices built from its
    definition, k(x, y) = a prod_d m(|x_d - y_d| / (s_d l)) (no Kronecker algebra)."""

    def __init__(self, settings, centers: np.ndarray) -> None:
        self.kernel = ProductSeparableKernel(  # metadata only: values are computed below
            scalar=ProductMatern52(settings.amplitude, settings.length_scale),
            output_matrix=np.array(settings.output_matrix),
        )
        self._a = settings.amplitude
        self._div = np.array(settings.box_halfwidth) / settings.normalised_halfwidth
        self._div *= settings.length_scale
        self.centers = centers
        self.n_centers = centers.shape[0]
        self._gram = self.kernel_matrix(centers)
        self.condition_number = float(np.linalg.cond(self._gram))

    def kernel_matrix(self, points):
        diff = np.abs(np.atleast_2d(points)[:, None, :] - self.centers[None]) / self._div
        return self._a * np.prod(_matern52_1d(diff), axis=2)

    def kernel_vector(self, x):
        return self.kernel_matrix(x)[0]

    def cardinal(self, x):
        return np.linalg.solve(self._gram, self.kernel_vector(x))

    def kernel_vector_and_cardinal(self, x):
        k = self.kernel_vector(x)
        return k, np.linalg.solve(self._gram, k)

    def power_sq_from(self, kx, u):
        return max(self._a - float(kx @ u), 0.0)

    def power_function_many(self, points):
        k = self.kernel_matrix(points)
        return np.sqrt(np.maximum(self._a - np.sum(k * np.linalg.solve(self._gram, k.T).T, 1), 0))

    def power_function(self, x):
        return float(self.power_function_many(x)[0])

    def interpolate(self, values):
        return np.linalg.solve(self._gram, values) @ np.linalg.inv(self.kernel.output_matrix)

    def evaluate(self, coefficients, x):
        return self.kernel.output_matrix @ (coefficients.T @ self.kernel_vector(x))

    def rkhs_norm_sq(self, coefficients):
        return float(
            np.trace(self.kernel.output_matrix @ coefficients.T @ self._gram @ coefficients)
        )


def _run(policy, sequences):
    """Single-env predicts over the given observation sequences; (actions, states)."""
    actions, states = [], []
    for seq in sequences:
        state = None
        for obs in seq:
            action, state = policy.predict(obs, state)
            actions.append(action)
            states.append(state)
    return np.array(actions), states


def test_product_controller_equals_the_law_with_a_dense_product_basis() -> None:
    env = DesignOnlyEnv()
    policy = RKHSMRAC.from_env(env, n_centers=48, kernel="product", jitter=0.0, dead_zone=0.0)
    assert isinstance(policy.basis, TensorProductBasis)
    settings = policy.settings
    low, high = settings.box()  # the dense path's box and grid layout
    expected_centers = grid_centers(low, high, grid_counts(48, settings.dims_priority))
    assert np.array_equal(policy.centers, expected_centers)
    reference = RKHSMRAC(settings, policy.design, basis=DenseProductBasis(settings, policy.centers))
    assert reference.adaptation_bandwidth == policy.adaptation_bandwidth
    sequences = [_few_steps(policy, 40, seed)[1] for seed in (0, 1)]
    actions, states = _run(policy, sequences)
    ref_actions, ref_states = _run(reference, sequences)
    assert np.max(np.abs(actions)) > 0.05 and states[-1].rkhs_norm_sq[0] > 0.0  # it adapts
    # the same law, two exact bases: agreement to rounding times cond(Ks) (4e3 here), the
    # float32 actions to their resolution
    cond = policy.basis.condition_number
    assert cond < 1e5
    assert np.allclose(actions, ref_actions, rtol=0.0, atol=1e-7)
    tol = 1e-14 * cond
    for mine, ref in zip(states, ref_states, strict=True):
        for name in MRACState.ARRAY_FIELDS:
            a, b = getattr(mine, name), getattr(ref, name)
            assert np.allclose(a, b, rtol=tol, atol=tol * np.max(np.abs(b)))
    rng = np.random.default_rng(1)
    samples = rng.uniform(low, high, size=(60, 9))
    values = 0.01 * np.sin(3.0 * samples[:, :3])
    for f in (lambda z: 0.01 * np.sin(3.0 * np.atleast_2d(z)[:, :3]), values):
        mine, ref = policy.ultimate_bound(samples, f), reference.ultimate_bound(samples, f)
        for name in ("sup_power_function", "c_apriori", "c_empirical", "comparison_rkhs_norm"):
            assert getattr(mine, name) == pytest.approx(getattr(ref, name), rel=1e-6)
    # and it is not the isotropic Matern-5/2: the dense radial controller acts differently
    radial, _ = _run(RKHSMRAC.from_env(env, n_centers=48, jitter=0.0, dead_zone=0.0), sequences)
    assert np.max(np.abs(radial - actions)) > 1e-4


def test_product_kernel_at_1e5_centres_builds_steps_batches_saves_and_bounds(tmp_path) -> None:
    env = DesignOnlyEnv()
    policy = RKHSMRAC.from_env(env, n_centers=10**5, kernel="product", dead_zone=0.0)
    counts = grid_counts(10**5, policy.settings.dims_priority)
    assert policy.basis.counts == counts and policy.n_centers == math.prod(counts) > 95_000
    sequences = [_few_steps(policy, 12, seed)[1] for seed in (0, 1)]
    actions, states = _run(policy, [sequences[0]])
    assert np.all(np.isfinite(actions)) and states[-1].rkhs_norm_sq[0] > 0.0
    assert states[-1].coefficients_t.shape == (1, 3, policy.n_centers)
    # a batch of two equals the two single-env runs bit for bit
    single = [None, None]
    batch = None
    for k in range(12):
        act_b, batch = policy.predict(np.stack([sequences[0][k], sequences[1][k]]), batch)
        for i in range(2):
            act_i, single[i] = policy.predict(sequences[i][k], single[i])
            assert np.array_equal(act_b[i], act_i)
    for i in range(2):
        assert np.array_equal(batch.coefficients_t[i], single[i].coefficients_t[0])
    # save / load rebuilds the same tensor grid and continues bit for bit
    path = policy.save(tmp_path / "product.npz", single[0])
    loaded = RKHSMRAC.load(path, env=env)
    assert isinstance(loaded.basis, TensorProductBasis) and loaded.basis.counts == counts
    a1, s1 = policy.predict(sequences[0][-1], single[0])
    a2, s2 = loaded.predict(sequences[0][-1], loaded.saved_state)
    assert np.array_equal(a1, a2) and np.array_equal(s1.coefficients_t, s2.coefficients_t)
    # the bounds: the interpolant comparison is O(N); least squares names its limit
    rng = np.random.default_rng(0)
    low, high = policy.settings.box()
    samples = rng.uniform(low, high, size=(40, 9))
    smooth = lambda z: 0.01 * np.sin(3.0 * np.atleast_2d(z)[:, :3])  # noqa: E731
    bound = policy.ultimate_bound(samples, smooth)  # Pi_N f: O(N) memory at any N
    assert bound.comparison == "interpolant"
    assert 0.0 < bound.c_empirical < np.max(np.linalg.norm(smooth(samples), axis=1))
    assert bound.sup_power_function <= math.sqrt(policy.settings.amplitude)
    with pytest.raises(ValueError, match=r"least-squares .* N <= 20000, the basis has N = 98304"):
        policy.ultimate_bound(samples, smooth(samples))
    # f_hat at many points (chunked kernel matrix) is Bk A^T k(z) point by point
    expected = np.array([policy.basis.evaluate(s1.coefficients[0], z) for z in samples])
    assert np.allclose(policy.f_hat(s1, samples), expected, rtol=1e-12, atol=1e-15)


def test_product_kernel_errors_name_the_argument() -> None:
    env = DesignOnlyEnv()
    with pytest.raises(ValueError, match=r"n_centers must be in \[1, 1000000\] \(kernel='product'"):
        RKHSMRAC.from_env(env, n_centers=10**6 + 1, kernel="product")
    with pytest.raises(ValueError, match=r"n_centers must be in \[1, 20000\].*kernel='product'"):
        RKHSMRAC.from_env(env, n_centers=30_000)  # the dense cap points to the product kernel
    with pytest.raises(ValueError, match="centers='p-greedy' is not available with kernel="):
        RKHSMRAC.from_env(env, n_centers=10, kernel="product", centers="p-greedy")
    grid = RKHSMRAC.from_env(env, n_centers=48, kernel="product").centers
    with pytest.raises(ValueError, match="centers must be a full tensor grid"):
        RKHSMRAC.from_env(env, kernel="product", centers=grid[:-1])
    with pytest.raises(ValueError, match="kernel must be one of .*'product'"):
        RKHSMRAC.from_env(env, n_centers=48, kernel="tensor")
    dense = RKHSMRAC.from_env(env, n_centers=48)
    with pytest.raises(ValueError, match="does not have the kernel of the settings"):
        RKHSMRAC(
            dense.settings,
            dense.design,
            basis=TensorProductBasis.from_settings(dense.settings, n_centers=48),
        )


def test_product_policy_file_cannot_be_read_as_another_grid(tmp_path) -> None:
    """A stored product controller whose centres are no longer a tensor grid is refused."""
    policy = RKHSMRAC.from_env(DesignOnlyEnv(), n_centers=48, kernel="product")
    path = policy.save(tmp_path / "p.npz")
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files}
    import json

    from controllers.mrac.files import _checksum, _metadata_checksum

    arrays["centres"] = arrays["centres"][::-1].copy()  # same points, not grid_centers order
    meta = json.loads(str(arrays.pop("metadata")))
    meta["checksums"]["centres"] = _checksum(arrays["centres"])
    meta["metadata_checksum"] = _metadata_checksum(meta)
    np.savez(tmp_path / "q.npz", metadata=np.array(json.dumps(meta)), **arrays)
    with pytest.raises(PolicyFileError, match="cannot be built: centers must be a full tensor"):
        RKHSMRAC.load(tmp_path / "q.npz")


def test_a_predict_allocates_no_kernel_vectors():
    # k(z) and u(z) go into the step's buffers: an adapting step allocates only the new
    # coefficient matrix of its state (3 N floats), a step in the dead zone no N-vector at all
    import tracemalloc

    import gymnasium as gym

    import auv_env  # noqa: F401

    env = gym.make("AUVAttitude-v0", scenario="paper-exp1")
    n = 20_000
    for dead_zone, most in ((0.0, 3.5 * n * 8), (1e9, 0.5 * n * 8)):
        policy = RKHSMRAC.from_env(env, n_centers=n, kernel="product", dead_zone=dead_zone)
        obs, _ = env.reset(seed=0)
        action, state = policy.predict(obs)
        obs, *_ = env.step(action)
        policy.predict(obs, state)  # the buffers exist from here on
        tracemalloc.start()
        try:
            before = tracemalloc.get_traced_memory()[0]
            new_state = policy.predict(obs, state)[1]
            peak = tracemalloc.get_traced_memory()[1] - before
        finally:
            tracemalloc.stop()
        assert peak < most, (dead_zone, peak)
        assert (new_state.coefficients_t is state.coefficients_t) == (dead_zone > 0)
