"""Tests for controllers.kernels and controllers.centers.

The checks are identities of the paper's construction: the Matern closed forms against the
general Bessel formula, the Kronecker reduction G^{-1} Phi = u(x) (x) w of eq. (28) against the
explicit block Gram, the reproducing property, the operator power function of Corollary 1 and
its interpolation error bound, and the P-greedy selection of Remark 1.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from scipy.linalg import cho_solve
from scipy.special import gamma, kv

from controllers.centers import (
    IllConditionedGramError,
    KernelBasis,
    _condition_number,
    grid_centers,
    grid_counts,
    min_separation,
    p_greedy,
)
from controllers.kernels import (
    Gaussian,
    Matern12,
    Matern32,
    Matern52,
    OperatorValuedKernel,
    ScalarKernel,
    SeparableKernel,
    SumOfSeparableKernels,
    paper_kernel,
)

PAPER_BK = np.array([[1.0, 0.0, 0.5], [0.0, 1.0, 0.0], [0.5, 0.0, 1.0]])
ALL_KERNELS = (Matern12, Matern32, Matern52, Gaussian)


def matern_bessel(r: np.ndarray, nu: float, amplitude: float) -> np.ndarray:
    """General Matern kernel a 2^{1-nu}/Gamma(nu) z^nu K_nu(z), z = sqrt(2 nu) r (r > 0).

    :param r: positive scaled distances.
    :param nu: smoothness.
    :param amplitude: k(0).
    :return: kernel values.
    """
    z = math.sqrt(2.0 * nu) * r
    return amplitude * 2.0 ** (1.0 - nu) / gamma(nu) * z**nu * kv(nu, z)


def random_centers(rng: np.random.Generator, n: int, d: int = 9, half: float = 0.3) -> np.ndarray:
    """Uniform random points in [-half, half]^d.

    :param rng: generator.
    :param n: number of points.
    :param d: dimension.
    :param half: half-width of the box.
    :return: array (n, d).
    """
    return rng.uniform(-half, half, size=(n, d))


@pytest.fixture()
def rng() -> np.random.Generator:
    """Seeded generator."""
    return np.random.default_rng(20240611)


@pytest.fixture()
def basis20(rng: np.random.Generator) -> KernelBasis:
    """Paper kernel on 20 random centres in 9-D (jitter 0: exact interpolation)."""
    return KernelBasis(paper_kernel(), random_centers(rng, 20), jitter=0.0)


# ------------------------------------------------------------------------------------------
# Scalar kernels
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("cls", [Matern12, Matern32, Matern52])
def test_matern_closed_form_matches_bessel_formula(cls: type[ScalarKernel]) -> None:
    kernel = cls(amplitude=0.7, length_scale=0.3)
    assert kernel.smoothness is not None
    r = np.linspace(1e-3, 8.0, 400)
    np.testing.assert_allclose(
        kernel.profile(r), matern_bessel(r, kernel.smoothness, 0.7), rtol=1e-11, atol=1e-300
    )


@pytest.mark.parametrize("cls", [Matern12, Matern32, Matern52])
def test_matern_gram_uses_scaled_distance(
    cls: type[ScalarKernel], rng: np.random.Generator
) -> None:
    scales = np.array([0.5, 2.0, 1.0, 4.0])
    kernel = cls(amplitude=0.1, length_scale=0.3, input_scale=scales)
    x, y = rng.normal(size=(5, 4)), rng.normal(size=(3, 4))
    r = np.linalg.norm((x[:, None, :] - y[None, :, :]) / scales, axis=2) / 0.3
    np.testing.assert_allclose(kernel(x, y), matern_bessel(r, kernel.smoothness, 0.1), rtol=1e-11)


def test_gaussian_matches_direct_formula(rng: np.random.Generator) -> None:
    scales = np.array([1.0, 3.0, 0.2])
    kernel = Gaussian(amplitude=2.0, length_scale=0.8, input_scale=scales)
    x, y = rng.normal(size=(4, 3)), rng.normal(size=(6, 3))
    expected = np.array(
        [[2.0 * math.exp(-np.sum(((a - b) / scales) ** 2) / (2 * 0.8**2)) for b in y] for a in x]
    )
    np.testing.assert_allclose(kernel(x, y), expected, rtol=1e-13)


def test_matern52_explicit_polynomial() -> None:
    r = np.array([0.0, 0.1, 1.0, 3.0])
    s = math.sqrt(5.0) * r
    expected = 0.1 * (1 + math.sqrt(5.0) * r + 5 * r**2 / 3) * np.exp(-s)
    np.testing.assert_allclose(Matern52(amplitude=0.1).profile(r), expected, rtol=1e-14)


@pytest.mark.parametrize("cls", ALL_KERNELS)
def test_diagonal_equals_amplitude(cls: type[ScalarKernel], rng: np.random.Generator) -> None:
    kernel = cls(amplitude=0.37, length_scale=0.3)
    x = rng.normal(size=(7, 9))
    assert np.array_equal(np.diag(kernel(x, x)), np.full(7, 0.37))
    assert kernel.diag_value == 0.37
    assert kernel(x[0], x[0]).shape == (1, 1)


@pytest.mark.parametrize("cls", ALL_KERNELS)
def test_vector_matches_gram_column(cls: type[ScalarKernel], rng: np.random.Generator) -> None:
    kernel = cls(amplitude=0.1, length_scale=0.3, input_scale=np.linspace(0.5, 2.0, 9))
    centres, x = rng.normal(size=(30, 9)), rng.normal(size=9)
    np.testing.assert_allclose(
        kernel.vector(kernel.scale(centres), x), kernel(centres, x)[:, 0], rtol=1e-13
    )


@settings(max_examples=40, deadline=None)
@given(
    points=hnp.arrays(
        np.float64,
        st.tuples(st.integers(2, 12), st.integers(1, 4)),
        elements=st.floats(-2.0, 2.0, allow_nan=False),
    ),
    cls=st.sampled_from(ALL_KERNELS),
    length_scale=st.floats(0.1, 3.0),
)
def test_gram_is_symmetric_psd(
    points: np.ndarray, cls: type[ScalarKernel], length_scale: float
) -> None:
    gram = cls(amplitude=0.5, length_scale=length_scale)(points, points)
    assert np.array_equal(gram, gram.T)
    assert np.linalg.eigvalsh(gram)[0] >= -1e-12 * points.shape[0] * 0.5


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"amplitude": 0.0}, "amplitude"),
        ({"amplitude": -1.0}, "amplitude"),
        ({"amplitude": math.inf}, "amplitude"),
        ({"amplitude": math.nan}, "amplitude"),
        ({"amplitude": True}, "amplitude"),
        ({"amplitude": "0.1"}, "amplitude"),
        ({"length_scale": -0.3}, "length_scale"),
        ({"input_scale": (1.0, 0.0)}, "input_scale"),
        ({"input_scale": (1.0, math.inf)}, "input_scale"),
        ({"input_scale": ()}, "input_scale"),
        ({"input_scale": ((1.0,),)}, "input_scale"),
    ],
)
def test_scalar_kernel_validation(kwargs: dict[str, object], name: str) -> None:
    with pytest.raises(ValueError, match=name) as info:
        Matern52(**kwargs)  # type: ignore[arg-type]
    assert "positive" in str(info.value) or "non-empty" in str(info.value)


def test_scalar_kernel_validation_names_the_value() -> None:
    with pytest.raises(
        ValueError, match=r"amplitude must be a positive finite real number, got -2"
    ):
        Matern52(amplitude=-2)
    with pytest.raises(TypeError):
        Matern52(amplitde=0.1)  # type: ignore[call-arg]


def test_input_dimension_mismatch_is_an_error() -> None:
    kernel = Matern52(input_scale=(1.0, 2.0, 3.0))
    with pytest.raises(ValueError, match="dimension d = 3"):
        kernel(np.zeros((2, 2)), np.zeros((2, 2)))
    with pytest.raises(ValueError, match="same dimension"):
        Matern52()(np.zeros((2, 2)), np.zeros((2, 3)))
    with pytest.raises(ValueError, match="finite"):
        Matern52()(np.array([0.0, math.nan]), np.zeros(2))
    with pytest.raises(ValueError, match="non-negative"):
        Matern52().profile([-1.0])


# ------------------------------------------------------------------------------------------
# Operator-valued kernels
# ------------------------------------------------------------------------------------------


def test_paper_kernel_matches_eq_29(rng: np.random.Generator) -> None:
    kernel = paper_kernel()
    assert isinstance(kernel.scalar, Matern52)
    assert (kernel.scalar.amplitude, kernel.scalar.length_scale) == (0.1, 0.3)
    np.testing.assert_array_equal(kernel.output_matrix, PAPER_BK)
    np.testing.assert_allclose(np.linalg.eigvalsh(PAPER_BK), [0.5, 1.0, 1.5], rtol=1e-14)
    assert kernel.lambda_max == pytest.approx(1.5, rel=1e-14)
    assert kernel.lambda_min == pytest.approx(0.5, rel=1e-14)
    x, y = rng.normal(size=9), rng.normal(size=9)
    np.testing.assert_allclose(kernel.block(x, y), kernel.scalar(x, y)[0, 0] * PAPER_BK)
    np.testing.assert_allclose(kernel.diag_block(x), 0.1 * PAPER_BK)
    assert kernel.is_separable and kernel.output_dim == 3


@pytest.mark.parametrize(
    ("matrix", "message"),
    [
        (np.ones((2, 3)), "square"),
        (np.ones(3), "square"),
        (np.array([[1.0, 0.2], [0.0, 1.0]]), "symmetric"),
        (np.array([[1.0, 2.0], [2.0, 1.0]]), "positive definite"),
        (np.array([[1.0, 1.0], [1.0, 1.0]]), "positive definite"),
        (np.array([[1.0, math.nan], [math.nan, 1.0]]), "finite"),
    ],
)
def test_output_matrix_validation(matrix: np.ndarray, message: str) -> None:
    with pytest.raises(ValueError, match="output_matrix") as info:
        SeparableKernel(Matern52(), matrix)
    assert message in str(info.value)


def test_separable_kernel_rejects_non_kernel() -> None:
    with pytest.raises(ValueError, match="scalar must be a ScalarKernel"):
        SeparableKernel("matern", np.eye(3))  # type: ignore[arg-type]


def test_output_matrix_is_symmetrised_copy() -> None:
    matrix = np.array([[2.0, 1.0 + 1e-13], [1.0, 2.0]])
    kernel = SeparableKernel(Matern52(), matrix)
    assert np.array_equal(kernel.output_matrix, kernel.output_matrix.T)
    matrix[0, 0] = -5.0
    assert kernel.output_matrix[0, 0] == 2.0
    with pytest.raises(ValueError):
        kernel.output_matrix[0, 0] = 1.0


def test_generic_gram_equals_kronecker_form(rng: np.random.Generator) -> None:
    kernel = paper_kernel()
    x, y = random_centers(rng, 6), random_centers(rng, 4)
    generic = OperatorValuedKernel.cross_gram(kernel, x, y)  # block-by-block reference
    np.testing.assert_allclose(kernel.cross_gram(x, y), generic, rtol=1e-14)
    np.testing.assert_allclose(kernel.gram(x), np.kron(kernel.scalar(x, x), PAPER_BK))


def _kronecker_rank(gram: np.ndarray, n: int, m: int) -> int:
    """Rank of the Van Loan rearrangement: 1 iff gram = Ks (x) B for some Ks, B.

    :param gram: (m n, m n) matrix.
    :param n: number of blocks per side.
    :param m: block size.
    :return: numerical rank.
    """
    blocks = gram.reshape(n, m, n, m).transpose(0, 2, 1, 3).reshape(n * n, m * m)
    singular = np.linalg.svd(blocks, compute_uv=False)
    return int(np.sum(singular > 1e-10 * singular[0]))


def test_sum_of_separable_kernels_is_not_kronecker(rng: np.random.Generator) -> None:
    sep = paper_kernel()
    other = SeparableKernel(Gaussian(amplitude=0.2, length_scale=0.5), np.diag([1.0, 2.0, 3.0]))
    lmc = SumOfSeparableKernels((sep, other))
    x = random_centers(rng, 8)
    gram = lmc.gram(x)
    np.testing.assert_allclose(gram, OperatorValuedKernel.cross_gram(lmc, x, x), rtol=1e-13)
    np.testing.assert_allclose(gram, gram.T, atol=1e-15)
    assert np.linalg.eigvalsh(gram)[0] > 0
    assert not lmc.is_separable and lmc.output_dim == 3
    assert _kronecker_rank(sep.gram(x), 8, 3) == 1
    assert _kronecker_rank(gram, 8, 3) == 2
    with pytest.raises(ValueError, match="SeparableKernel"):
        KernelBasis(lmc, x)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="output dimension"):
        SumOfSeparableKernels((sep, SeparableKernel(Matern52(), np.eye(2))))


# ------------------------------------------------------------------------------------------
# Kronecker reduction, reproducing property, interpolation
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("jitter", [0.0, 1e-10])
def test_kronecker_reduction_of_update_law(rng: np.random.Generator, jitter: float) -> None:
    """G^{-1} Phi = vec(u(x) w^T), centre-major (eq. (28); docs/controller.md, "Kronecker
    reduction")."""
    kernel = paper_kernel()
    centres = random_centers(rng, 20)
    basis = KernelBasis(kernel, centres, jitter=jitter)
    x, w = random_centers(rng, 1)[0], rng.normal(size=3)
    # Phi_(i, j) = e^T P B K(xi_i, x) e_j = w^T K(xi_i, x) e_j, built block by block
    phi = np.array([w @ kernel.block(centres[i], x)[:, j] for i in range(20) for j in range(3)])
    gram = basis.explicit_gram()
    if jitter == 0.0:
        np.testing.assert_allclose(gram, OperatorValuedKernel.gram(kernel, centres), rtol=1e-13)
    lhs = np.linalg.solve(gram, phi)
    rhs = np.outer(basis.cardinal(x), w).reshape(-1)
    np.testing.assert_allclose(lhs, rhs, rtol=0, atol=1e-10 * np.max(np.abs(rhs)))


def test_reproducing_property(basis20: KernelBasis, rng: np.random.Generator) -> None:
    """<K_x a, f>_H = a^T f(x) for f = sum_i K_{xi_i} alpha_i, inner product through G."""
    kernel = basis20.kernel
    coefficients = rng.normal(size=(20, 3))
    for _ in range(5):
        x, a = random_centers(rng, 1)[0], rng.normal(size=3)
        augmented = np.vstack([basis20.centers, x])
        gram = kernel.gram(augmented)
        beta_f = np.concatenate([coefficients.reshape(-1), np.zeros(3)])
        beta_x = np.concatenate([np.zeros(60), a])
        f_at_x = sum(kernel.block(x, basis20.centers[i]) @ coefficients[i] for i in range(20))
        np.testing.assert_allclose(basis20.evaluate(coefficients, x), f_at_x, rtol=1e-12)
        assert beta_x @ gram @ beta_f == pytest.approx(a @ f_at_x, rel=1e-11, abs=1e-15)
        assert basis20.rkhs_norm_sq(coefficients) == pytest.approx(
            beta_f @ gram @ beta_f, rel=1e-11
        )


def test_rkhs_norm_with_jitter_is_the_native_norm(rng: np.random.Generator) -> None:
    centres = random_centers(rng, 20)
    basis = KernelBasis(paper_kernel(), centres, jitter=1e-6)
    coefficients = rng.normal(size=(20, 3))
    alpha = coefficients.reshape(-1)
    assert basis.rkhs_norm_sq(coefficients) == pytest.approx(
        alpha @ paper_kernel().gram(centres) @ alpha, rel=1e-12
    )


def test_interpolation_and_cardinal_functions(
    basis20: KernelBasis, rng: np.random.Generator
) -> None:
    values = rng.normal(size=(20, 3))
    coefficients = basis20.interpolate(values)
    for i, centre in enumerate(basis20.centers):
        np.testing.assert_allclose(basis20.evaluate(coefficients, centre), values[i], atol=1e-11)
        np.testing.assert_allclose(basis20.cardinal(centre), np.eye(20)[i], atol=1e-11)
    ks = basis20.kernel.scalar(basis20.centers, basis20.centers)
    expected = np.trace(np.linalg.solve(PAPER_BK, values.T) @ np.linalg.solve(ks, values))
    assert basis20.rkhs_norm_sq(coefficients) == pytest.approx(expected, rel=1e-10)
    x = random_centers(rng, 1)[0]
    np.testing.assert_allclose(
        basis20.evaluate(coefficients, x), values.T @ basis20.cardinal(x), rtol=1e-10
    )


def test_cardinal_hot_path_agrees_with_cholesky(
    basis20: KernelBasis, rng: np.random.Generator
) -> None:
    x = random_centers(rng, 1)[0]
    kx, u = basis20.kernel_vector_and_cardinal(x)
    np.testing.assert_allclose(kx, basis20.kernel.scalar(basis20.centers, x)[:, 0], rtol=1e-13)
    np.testing.assert_allclose(u, basis20.cardinal(x), rtol=1e-14)
    np.testing.assert_allclose(
        u, cho_solve((basis20.cholesky_factor, True), kx), rtol=1e-10, atol=1e-14
    )
    assert basis20.cholesky_factor.flags.f_contiguous
    np.testing.assert_allclose(basis20.gram_inverse @ basis20.scalar_gram(), np.eye(20), atol=1e-10)
    assert basis20.power_sq_from(kx, u) == pytest.approx(basis20.power_function(x) ** 2, rel=1e-9)


# ------------------------------------------------------------------------------------------
# Power function
# ------------------------------------------------------------------------------------------


def test_power_function_zero_at_centers_positive_elsewhere(
    basis20: KernelBasis, rng: np.random.Generator
) -> None:
    k0 = 0.1
    at_centers = basis20.power_function_many(basis20.centers)
    assert np.all(at_centers <= 1e-6 * math.sqrt(k0))
    points = random_centers(rng, 300)
    p_s = basis20.power_function_many(points)
    assert np.all(p_s > 1e-3 * math.sqrt(k0)) and np.all(p_s <= math.sqrt(k0))
    worst = np.array([basis20.operator_power_function(x) for x in points])
    assert np.all(worst <= math.sqrt(k0 * 1.5) * (1 + 1e-14))
    np.testing.assert_allclose(worst, math.sqrt(1.5) * p_s, rtol=1e-12)
    single = np.array([basis20.power_function(x) for x in points[:20]])
    np.testing.assert_allclose(single, p_s[:20], rtol=1e-12)


def test_power_function_at_centers_with_jitter_bounded_by_jitter(rng: np.random.Generator) -> None:
    basis = KernelBasis(paper_kernel(), random_centers(rng, 20), jitter=1e-8)
    # analytic: P^2(xi_i) = lam - lam^2 [(Ks + lam I)^{-1}]_ii <= lam = jitter k(0)
    assert np.all(basis.power_function_many(basis.centers) ** 2 <= 1e-8 * 0.1 * (1 + 1e-3))


def test_operator_power_function_matches_explicit_kernel_of_h_n(
    basis20: KernelBasis, rng: np.random.Generator
) -> None:
    """(P^a)^2 = <(K(x,x) - K_N(x,x)) a, a> with K_N(x,x) = Kx^T G^{-1} Kx (Corollary 1)."""
    kernel, gram = basis20.kernel, basis20.explicit_gram()
    for _ in range(5):
        x, a = random_centers(rng, 1)[0], rng.normal(size=3)
        k_x = kernel.cross_gram(basis20.centers, x)  # (3N, 3)
        deficit = kernel.diag_block(x) - k_x.T @ np.linalg.solve(gram, k_x)
        assert basis20.operator_power_function(x, a) == pytest.approx(
            math.sqrt(a @ deficit @ a), rel=1e-8
        )
        assert basis20.operator_power_function(x) == pytest.approx(
            math.sqrt(np.linalg.eigvalsh(deficit)[-1]), rel=1e-8
        )


def test_interpolation_error_bound_for_f_in_larger_space(rng: np.random.Generator) -> None:
    """|<f(x) - Pi_N f(x), a>| <= P^a(x) ||f||_H for f in H_M, M > N (Corollary 1)."""
    kernel = paper_kernel()
    big = random_centers(rng, 60)
    beta = rng.normal(size=180)
    norm_f = math.sqrt(beta @ kernel.gram(big) @ beta)
    basis = KernelBasis(kernel, big[:25] + rng.normal(scale=0.05, size=(25, 9)))

    def f(points: np.ndarray) -> np.ndarray:
        return (kernel.cross_gram(points, big) @ beta).reshape(-1, 3)

    coefficients = basis.interpolate(f(basis.centers))
    test_points = np.vstack([random_centers(rng, 150), big[:25]])
    errors = f(test_points) - np.array([basis.evaluate(coefficients, x) for x in test_points])
    ratios = []
    for x, error in zip(test_points, errors, strict=True):
        a = rng.normal(size=3)
        a /= np.linalg.norm(a)
        bound = basis.operator_power_function(x, a) * norm_f
        assert abs(a @ error) <= bound * (1 + 1e-9) + 1e-14
        worst = basis.operator_power_function(x) * norm_f
        assert np.linalg.norm(error) <= worst * (1 + 1e-9) + 1e-14
        ratios.append(np.linalg.norm(error) / worst)
    assert max(ratios) > 1e-3  # the bound is not checked on a trivially zero error


def test_power_function_bound_is_attained_by_kernel_section(
    basis20: KernelBasis, rng: np.random.Generator
) -> None:
    """For f = K_{x0} a: <f(x0) - Pi_N f(x0), a> = P^a(x0)^2 (definition of P^a)."""
    kernel = basis20.kernel
    x0, a = random_centers(rng, 1)[0], rng.normal(size=3)
    values = kernel.cross_gram(basis20.centers, x0) @ a  # f(xi_i) = K(xi_i, x0) a
    coefficients = basis20.interpolate(values.reshape(20, 3))
    residual = kernel.diag_block(x0) @ a - basis20.evaluate(coefficients, x0)
    assert a @ residual == pytest.approx(basis20.operator_power_function(x0, a) ** 2, rel=1e-9)


def test_power_function_decreases_when_centers_are_added(rng: np.random.Generator) -> None:
    centres = random_centers(rng, 25)
    small = KernelBasis(paper_kernel(), centres[:15])
    large = KernelBasis(paper_kernel(), centres)
    points = random_centers(rng, 300)
    p_small, p_large = small.power_function_many(points), large.power_function_many(points)
    assert np.all(p_large <= p_small + 1e-12)
    assert np.mean(p_large < p_small - 1e-6) > 0.5


# ------------------------------------------------------------------------------------------
# P-greedy
# ------------------------------------------------------------------------------------------


def _scalar_basis(kernel: ScalarKernel, centres: np.ndarray) -> KernelBasis:
    """KernelBasis of the scalar kernel (Bk = [[1]]), exact interpolation.

    :param kernel: scalar kernel.
    :param centres: centres.
    :return: the basis.
    """
    return KernelBasis(SeparableKernel(kernel, np.eye(1)), centres, jitter=0.0)


def test_p_greedy_picks_the_maximum_of_the_power_function(rng: np.random.Generator) -> None:
    kernel = Matern52(amplitude=0.1, length_scale=0.4)
    candidates = rng.uniform(0.0, 1.0, size=(150, 3))
    indices, history = p_greedy(kernel, candidates, 12)
    assert len(indices) == 12 and len(set(indices.tolist())) == 12
    assert history.shape == (13,)
    assert history[0] == pytest.approx(math.sqrt(0.1))
    assert np.all(np.diff(history) <= 1e-15)
    for step in range(1, 12):
        power = _scalar_basis(kernel, candidates[indices[:step]]).power_function_many(candidates)
        assert power[indices[step]] >= power.max() - 1e-9
        assert history[step] == pytest.approx(power.max(), rel=1e-7)


def test_p_greedy_separable_scaling_and_early_stop(rng: np.random.Generator) -> None:
    kernel = paper_kernel()
    candidates = random_centers(rng, 120, d=4, half=0.5)
    scalar_idx, scalar_hist = p_greedy(kernel.scalar, candidates, 10)
    idx, hist = p_greedy(kernel, candidates, 10)
    np.testing.assert_array_equal(idx, scalar_idx)
    np.testing.assert_allclose(hist, math.sqrt(1.5) * scalar_hist, rtol=1e-14)
    stopped_idx, stopped_hist = p_greedy(kernel.scalar, candidates, 10, tol=scalar_hist[5])
    np.testing.assert_array_equal(stopped_idx, scalar_idx[:5])
    assert stopped_hist[-1] <= scalar_hist[5]


def test_p_greedy_validation(rng: np.random.Generator) -> None:
    candidates = rng.normal(size=(10, 2))
    with pytest.raises(ValueError, match="n_centers must be at most"):
        p_greedy(Matern52(), candidates, 11)
    with pytest.raises(ValueError, match="n_centers must be an integer >= 1, got 0"):
        p_greedy(Matern52(), candidates, 0)
    with pytest.raises(ValueError, match="tol"):
        p_greedy(Matern52(), candidates, 3, tol=-1.0)
    with pytest.raises(ValueError, match="kernel"):
        p_greedy("matern", candidates, 3)  # type: ignore[arg-type]


# ------------------------------------------------------------------------------------------
# Grids
# ------------------------------------------------------------------------------------------


def test_grid_counts_paper_layout_and_others() -> None:
    assert grid_counts(1458, 9) == (3, 3, 3, 3, 3, 3, 2, 1, 1)
    assert grid_counts(243, 9) == (3, 3, 3, 3, 3, 1, 1, 1, 1)
    assert grid_counts(729, 9) == (3, 3, 3, 3, 3, 3, 1, 1, 1)
    assert grid_counts(4374, 9) == (3, 3, 3, 3, 3, 3, 3, 2, 1)
    for n in (10000, 1000, 97, 5):
        counts = grid_counts(n, 9)
        assert abs(math.prod(counts) / n - 1.0) <= 0.15
        assert list(counts) == sorted(counts, reverse=True)
    assert grid_counts(10000, 1) == (10000,)
    assert grid_counts(1458, list(range(8, -1, -1))) == (1, 1, 2, 3, 3, 3, 3, 3, 3)


def test_grid_counts_validation() -> None:
    with pytest.raises(ValueError, match="n_target must be an integer >= 1, got 0"):
        grid_counts(0, 9)
    with pytest.raises(ValueError, match="permutation"):
        grid_counts(10, [0, 0, 1])
    with pytest.raises(ValueError, match="rel_tol"):
        grid_counts(10, 3, rel_tol=1.5)


def test_grid_centers_layout() -> None:
    low, high = np.array([-1.0, 0.0, 2.0]), np.array([1.0, 4.0, 3.0])
    grid = grid_centers(low, high, (3, 1, 2))
    assert grid.shape == (6, 3)
    np.testing.assert_array_equal(np.unique(grid[:, 0]), [-1.0, 0.0, 1.0])
    np.testing.assert_array_equal(np.unique(grid[:, 1]), [2.0])  # count 1: midpoint
    np.testing.assert_array_equal(np.unique(grid[:, 2]), [2.0, 3.0])
    np.testing.assert_array_equal(grid[:2, 2], [2.0, 3.0])  # last axis fastest
    assert len(np.unique(grid, axis=0)) == 6
    paper = grid_centers(-np.ones(9), np.ones(9), grid_counts(1458, 9))
    assert paper.shape == (1458, 9)
    assert min_separation(paper) == pytest.approx(1.0)


@pytest.mark.parametrize(
    ("low", "high", "counts", "message"),
    [
        ([0.0, 0.0], [1.0, 1.0], (2,), "counts must be a sequence of 2"),
        ([0.0, 0.0], [1.0, 1.0], (2, 0), r"counts\[1\] must be an integer >= 1, got 0"),
        ([0.0, 0.0], [1.0, 1.0], (2, 1.5), r"counts\[1\]"),
        ([0.0, 2.0], [1.0, 1.0], (2, 2), "low must be <= high"),
        ([0.0, 1.0], [1.0, 1.0], (2, 2), "axis 1"),
        ([0.0], [1.0, 1.0], (2, 2), "same length"),
        ([0.0, math.nan], [1.0, 1.0], (2, 2), "finite"),
    ],
)
def test_grid_centers_validation(
    low: list[float], high: list[float], counts: tuple[int, ...], message: str
) -> None:
    with pytest.raises(ValueError, match=message):
        grid_centers(low, high, counts)


# ------------------------------------------------------------------------------------------
# Conditioning and KernelBasis validation
# ------------------------------------------------------------------------------------------


def test_ill_conditioned_gram_error_on_nearly_coincident_centers(
    rng: np.random.Generator,
) -> None:
    centres = random_centers(rng, 10)
    nearly = np.vstack([centres, centres[0] + 1e-7])
    with pytest.raises(IllConditionedGramError, match="condition number") as info:
        KernelBasis(paper_kernel(), nearly)
    error = info.value
    assert isinstance(error, ValueError)
    assert error.condition_number > 1e10
    assert f"{error.condition_number:.3e}" in str(error)
    assert error.min_separation == pytest.approx(3e-7 / 0.3, rel=1e-6)
    assert "length_scale/3" in str(error) and "reduce length_scale" in str(error)
    duplicated = np.vstack([centres, centres[0]])
    with pytest.raises(IllConditionedGramError, match="condition number inf"):
        KernelBasis(paper_kernel(), duplicated, jitter=0.0)


def test_condition_threshold_on_fine_grid() -> None:
    fine = grid_centers([0.0, 0.0], [0.3, 0.3], (7, 7))  # spacing 0.05 = length_scale / 6
    basis = KernelBasis(paper_kernel(), fine)
    assert basis.condition_number > 1e3
    with pytest.raises(IllConditionedGramError, match="max_condition"):
        KernelBasis(paper_kernel(), fine, max_condition=1e3)


def test_condition_number_exact_and_lanczos_agree(basis20: KernelBasis) -> None:
    gram = basis20.scalar_gram()
    assert basis20.condition_number == pytest.approx(np.linalg.cond(gram), rel=1e-8)
    lanczos = _condition_number(gram, basis20.cholesky_factor, exact_limit=0)
    assert lanczos == pytest.approx(basis20.condition_number, rel=1e-6)


def test_paper_grid_basis_builds_and_solves(rng: np.random.Generator) -> None:
    """1458 centres of the assumed paper layout on [-0.15, 0.15]^9 (docs/controller.md, "The
    paper's centre layout")."""
    centres = grid_centers(-0.15 * np.ones(9), 0.15 * np.ones(9), grid_counts(1458, 9))
    basis = KernelBasis(paper_kernel(), centres)
    assert basis.condition_number < 1e10
    x = rng.uniform(-0.15, 0.15, size=9)
    kx, u = basis.kernel_vector_and_cardinal(x)
    gram = basis.scalar_gram()
    assert np.linalg.norm(gram @ u - kx) <= 1e-9 * np.linalg.norm(kx)
    exact = cho_solve((basis.cholesky_factor, True), kx)
    assert np.linalg.norm(u - exact) <= 1e-9 * np.linalg.norm(exact)


def test_kernel_basis_validation(basis20: KernelBasis) -> None:
    centres = basis20.centers
    with pytest.raises(ValueError, match="SeparableKernel"):
        KernelBasis(Matern52(), centres)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="jitter must be a finite number >= 0, got -1"):
        KernelBasis(paper_kernel(), centres, jitter=-1.0)
    with pytest.raises(ValueError, match="max_condition"):
        KernelBasis(paper_kernel(), centres, max_condition=0.5)
    with pytest.raises(ValueError, match="centers"):
        KernelBasis(paper_kernel(), np.zeros((2, 3, 4)))
    with pytest.raises(ValueError, match=r"shape \(9,\)"):
        basis20.cardinal(np.zeros(8))
    with pytest.raises(ValueError, match="finite"):
        basis20.cardinal(np.full(9, math.nan))
    with pytest.raises(ValueError, match=r"coefficients must be a finite array of shape \(20, 3\)"):
        basis20.evaluate(np.zeros((3, 20)), np.zeros(9))
    with pytest.raises(ValueError, match="direction"):
        basis20.operator_power_function(np.zeros(9), np.zeros(2))
    with pytest.raises(ValueError, match="values"):
        basis20.interpolate(np.zeros((20, 2)))
    assert not basis20.centers.flags.writeable and not basis20.gram_inverse.flags.writeable
