"""Tests for controllers.product_basis (tensor-product Matern-5/2 basis on a tensor grid).

Every quantity is checked against a dense reference built here from the definition of the
product kernel, k(x, y) = a prod_d m(|x_d - y_d| / (s_d l)), with numpy only: the dense Gram
on ``grid_centers``, dense solves, and the quadratic form of kron(Ks, Bk). Tolerances are
multiples of machine epsilon times the relevant condition number (stated at each check).
"""

from __future__ import annotations

import inspect
import math

import numpy as np
import pytest

from controllers.centers import IllConditionedGramError, KernelBasis, grid_centers, grid_counts
from controllers.kernels import PAPER_OUTPUT_MATRIX, Matern52
from controllers.mrac import MRACSettings
from controllers.product_basis import (
    DENSE_LIMIT,
    IllConditionedAxisError,
    ProductMatern52,
    ProductSeparableKernel,
    TensorProductBasis,
    matern52_factor,
)

EPS = np.finfo(float).eps
BK = np.array(PAPER_OUTPUT_MATRIX)
SETTINGS = MRACSettings()
LOW, HIGH = SETTINGS.box()
INPUT_SCALE = np.array(SETTINGS.input_scale())
AMPLITUDE = 0.1
SMALL_COUNTS = (
    (3, 2, 3, 1, 2, 1, 1, 2, 1),
    (2, 2, 2, 2, 2, 1, 1, 1, 3),
    (1, 4, 1, 1, 1, 3, 1, 1, 5),
)
LENGTH_SCALES = (0.3, 1.0)


def m_by_hand(r: np.ndarray) -> np.ndarray:
    """1-D Matern-5/2 factor written out: (1 + sqrt5 r + 5 r^2 / 3) exp(-sqrt5 r).

    :param r: scaled distances.
    :return: values.
    """
    return (1.0 + math.sqrt(5.0) * r + 5.0 * r**2 / 3.0) * np.exp(-math.sqrt(5.0) * r)


def dense_kernel(
    xs: np.ndarray, ys: np.ndarray, length_scale: float, scale: np.ndarray = INPUT_SCALE
) -> np.ndarray:
    """Product kernel block from its definition (amplitude AMPLITUDE, default input scale).

    :param xs: points (n, 9).
    :param ys: points (p, 9).
    :param length_scale: l.
    :param scale: per-axis input scale.
    :return: (n, p).
    """
    out = np.full((xs.shape[0], ys.shape[0]), AMPLITUDE)
    for d in range(xs.shape[1]):
        r = np.abs(xs[:, d][:, None] - ys[:, d][None, :]) / (scale[d] * length_scale)
        out *= m_by_hand(r)
    return out


def dense_jittered_gram(counts: tuple[int, ...], length_scale: float, jitter: float) -> np.ndarray:
    """a kron_d (K_d + jitter I), each K_d from the definition on the grid's axis points.

    :param counts: per-axis counts.
    :param length_scale: l.
    :param jitter: per-factor jitter.
    :return: (N, N).
    """
    out = np.array([[AMPLITUDE]])
    for d, n in enumerate(counts):
        axis = grid_centers(LOW[d : d + 1], HIGH[d : d + 1], [n])[:, 0]
        r = np.abs(axis[:, None] - axis[None, :]) / (INPUT_SCALE[d] * length_scale)
        out = np.kron(out, m_by_hand(r) + jitter * np.eye(n))
    return out


def make_basis(
    counts: tuple[int, ...],
    length_scale: float,
    jitter: float = 0.0,
    scale: np.ndarray = INPUT_SCALE,
    **kwargs: float,
) -> TensorProductBasis:
    """Basis on the controller's default box and input scaling.

    :param counts: per-axis counts.
    :param length_scale: l.
    :param jitter: per-factor jitter.
    :param scale: per-axis input scale.
    :param kwargs: forwarded to from_box.
    :return: the basis.
    """
    return TensorProductBasis.from_box(
        LOW,
        HIGH,
        counts,
        amplitude=AMPLITUDE,
        length_scale=length_scale,
        input_scale=tuple(scale),
        output_matrix=BK,
        jitter=jitter,
        **kwargs,
    )


def sample_points(rng: np.random.Generator, n: int) -> np.ndarray:
    """Points in the box enlarged by 20 % per side (so some lie outside the grid's hull).

    :param rng: generator.
    :param n: number of points.
    :return: (n, 9).
    """
    width = HIGH - LOW
    return LOW - 0.2 * width + 1.4 * width * rng.uniform(size=(n, 9))


@pytest.fixture()
def rng() -> np.random.Generator:
    """Seeded generator."""
    return np.random.default_rng(20250117)


#: The default input scale maps every box axis to the same scaled width, so axes with equal
#: counts have identical 1-D Grams; the anisotropic scale makes them differ (an axis mix-up
#: would go unnoticed otherwise).
SCALES = {
    "default": INPUT_SCALE,
    "anisotropic": INPUT_SCALE * np.array([1.0, 0.5, 2.0, 1.0, 0.7, 1.0, 1.3, 1.6, 0.8]),
}
CASES = [(c, ell, "default") for c in SMALL_COUNTS for ell in LENGTH_SCALES] + [
    (c, 0.3, "anisotropic") for c in SMALL_COUNTS
]


# ------------------------------------------------------------------------------------------
# The kernel
# ------------------------------------------------------------------------------------------


def test_matern_factor_values_by_hand() -> None:
    """m(r) at a few r, written out: m(0) = 1, m(1) = (1 + sqrt5 + 5/3) e^{-sqrt5}."""
    r = np.array([0.0, 0.5, 1.0, 2.0])
    expected = [
        1.0,
        (1.0 + math.sqrt(5.0) / 2.0 + 5.0 / 12.0) * math.exp(-math.sqrt(5.0) / 2.0),
        (1.0 + math.sqrt(5.0) + 5.0 / 3.0) * math.exp(-math.sqrt(5.0)),
        (1.0 + 2.0 * math.sqrt(5.0) + 20.0 / 3.0) * math.exp(-2.0 * math.sqrt(5.0)),
    ]
    np.testing.assert_allclose(matern52_factor(r), expected, rtol=4 * EPS, atol=0.0)


def test_product_kernel_reduces_to_one_dimensional_matern() -> None:
    """One input axis, or offsets along a single axis: the isotropic Matern-5/2; all axes
    offset by the same scaled r: a m(r)^D."""
    one_d = ProductMatern52(amplitude=0.7, length_scale=0.4)
    x = np.array([[0.0], [0.1], [0.5], [-1.3]])
    np.testing.assert_allclose(
        one_d(x, x), Matern52(amplitude=0.7, length_scale=0.4)(x, x), rtol=1e-15, atol=1e-17
    )
    scalar = ProductMatern52(amplitude=0.7, length_scale=0.4, input_scale=tuple(INPUT_SCALE))
    iso = Matern52(amplitude=0.7, length_scale=0.4, input_scale=tuple(INPUT_SCALE))
    base = 0.5 * (LOW + HIGH)
    for d in range(9):
        y = base.copy()
        y[d] += 0.3 * INPUT_SCALE[d]
        np.testing.assert_allclose(scalar(base, y), iso(base, y), rtol=1e-14)
        assert scalar(base, y)[0, 0] == pytest.approx(0.7 * m_by_hand(0.3 / 0.4), rel=1e-14)
    y = base + 0.2 * INPUT_SCALE  # scaled offset 0.2 / 0.4 = 0.5 on every axis
    assert scalar(base, y)[0, 0] == pytest.approx(0.7 * m_by_hand(0.5) ** 9, rel=1e-13)
    assert scalar.diag_value == 0.7


def test_separable_kernel_blocks(rng: np.random.Generator) -> None:
    scalar = ProductMatern52(AMPLITUDE, 0.3, tuple(INPUT_SCALE))
    kernel = ProductSeparableKernel(scalar, BK)
    x, y = sample_points(rng, 2)
    np.testing.assert_allclose(kernel.block(x, y), dense_kernel(x[None], y[None], 0.3) * BK)
    eig = np.linalg.eigvalsh(BK)
    assert kernel.lambda_max == pytest.approx(eig[-1]) and kernel.lambda_min == pytest.approx(
        eig[0]
    )
    np.testing.assert_allclose(kernel.output_cholesky @ kernel.output_cholesky.T, BK)
    pts = sample_points(rng, 4)
    np.testing.assert_allclose(
        kernel.cross_gram(pts, pts), np.kron(dense_kernel(pts, pts, 0.3), BK), rtol=1e-13
    )


# ------------------------------------------------------------------------------------------
# Grid, kernel vector, cardinal vector, power function
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("counts", SMALL_COUNTS + ((5, 5, 5, 4, 4, 1, 1, 1, 1),))
def test_centers_are_grid_centers_in_order(counts: tuple[int, ...]) -> None:
    basis = make_basis(counts, 0.3)
    expected = grid_centers(LOW, HIGH, counts)
    assert basis.n_centers == expected.shape[0] == math.prod(counts)
    assert basis.counts == counts and basis.input_dim == 9 and basis.output_dim == 3
    np.testing.assert_array_equal(basis.centers, expected)
    np.testing.assert_array_equal(basis.centers_scaled, expected / (INPUT_SCALE * 0.3))
    for d in range(9):
        np.testing.assert_array_equal(basis.axis_points[d], np.unique(expected[:, d]))
    assert not basis.centers.flags.writeable


@pytest.mark.parametrize(("counts", "length_scale", "scale_name"), CASES)
def test_kernel_vector_and_cardinal_match_dense(
    counts: tuple[int, ...], length_scale: float, scale_name: str, rng: np.random.Generator
) -> None:
    """k(x) from the definition; u(x) = dense solve with the dense Gram from the definition."""
    scale = SCALES[scale_name]
    basis = make_basis(counts, length_scale, scale=scale)
    centres = grid_centers(LOW, HIGH, counts)
    gram = dense_kernel(centres, centres, length_scale, scale)
    cond = np.linalg.cond(gram)
    assert basis.condition_number == pytest.approx(cond, rel=100 * EPS * cond)
    points = np.vstack([sample_points(rng, 6), centres[[0, -1, len(centres) // 2]]])
    for x in points:
        expected_k = dense_kernel(centres, x[None], length_scale, scale)[:, 0]
        expected_u = np.linalg.solve(gram, expected_k)
        kx, u = basis.kernel_vector_and_cardinal(x)
        np.testing.assert_allclose(kx, expected_k, rtol=1e-13, atol=1e-13 * AMPLITUDE)
        np.testing.assert_array_equal(basis.kernel_vector(x), kx)
        np.testing.assert_array_equal(basis.cardinal(x), u)
        # the dense reference solves a system of condition `cond`: forward error eps cond
        tol = EPS * cond * max(1.0, float(np.max(np.abs(expected_u))))
        np.testing.assert_allclose(u, expected_u, rtol=0.0, atol=tol)
        # residual: u = kron_d u_d with each u_d = K_d^{-1} k_d from an explicit inverse
        # (residual up to eps cond_d ||k_d||), so ||Ks u - k|| is of order eps sum_d cond_d ||k||
        tol = 10 * EPS * sum(basis.axis_condition_numbers) * float(np.max(expected_k))
        np.testing.assert_allclose(gram @ u, expected_k, rtol=0.0, atol=tol)


@pytest.mark.parametrize(("counts", "length_scale", "scale_name"), CASES)
def test_power_function_matches_dense(
    counts: tuple[int, ...], length_scale: float, scale_name: str, rng: np.random.Generator
) -> None:
    """P_s(x)^2 = k(0) - k^T Ks^{-1} k, by every route the basis offers."""
    scale = SCALES[scale_name]
    basis = make_basis(counts, length_scale, scale=scale)
    centres = grid_centers(LOW, HIGH, counts)
    gram = dense_kernel(centres, centres, length_scale, scale)
    points = np.vstack([sample_points(rng, 8), centres[[0, -1]]])
    expected = np.empty(len(points))
    for i, x in enumerate(points):
        kx = dense_kernel(centres, x[None], length_scale, scale)[:, 0]
        expected[i] = max(AMPLITUDE - kx @ np.linalg.solve(gram, kx), 0.0)
    # P_s^2 in [0, k(0)] is computed stably by both routes (its error is not amplified by
    # cond(Ks), which reaches 1e14 here): 1000 eps k(0)
    tol = 1000 * EPS * AMPLITUDE
    np.testing.assert_allclose(basis.power_function_many(points) ** 2, expected, atol=tol, rtol=0)
    np.testing.assert_allclose(
        basis.power_function_many(points, chunk_size=3) ** 2, expected, atol=tol, rtol=0
    )
    k_out, u_out = np.empty(basis.n_centers), np.empty(basis.n_centers)
    for i, x in enumerate(points):
        assert basis.power_function(x) ** 2 == pytest.approx(expected[i], abs=tol)
        p_sq = basis.kernel_vector_and_cardinal_into(x, k_out, u_out)
        assert p_sq == pytest.approx(expected[i], abs=tol)
        # k0 - k^T u with u from explicit per-axis inverses: error eps sum_d cond_d k(0)
        tol_dot = tol + EPS * sum(basis.axis_condition_numbers) * AMPLITUDE
        assert basis.power_sq_from(k_out, u_out) == pytest.approx(expected[i], abs=tol_dot)
        np.testing.assert_array_equal(k_out, basis.kernel_vector(x))
        np.testing.assert_array_equal(u_out, basis.cardinal(x))
    # at the centres the power function vanishes
    assert np.all(expected[-2:] <= tol)
    assert np.all(expected[:-2] > 10 * tol)  # and the random points are not trivially zero


def test_operator_power_function(rng: np.random.Generator) -> None:
    basis = make_basis(SMALL_COUNTS[0], 0.3)
    x = sample_points(rng, 1)[0]
    p_s = basis.power_function(x)
    assert basis.operator_power_function(x) == pytest.approx(math.sqrt(1.5) * p_s, rel=1e-15)
    a = np.array([1.0, -2.0, 0.5])
    assert basis.operator_power_function(x, a) == pytest.approx(
        p_s * math.sqrt(a @ BK @ a), rel=1e-15
    )


# ------------------------------------------------------------------------------------------
# Jitter and conditioning
# ------------------------------------------------------------------------------------------


def test_jitter_regularises_each_factor(rng: np.random.Generator) -> None:
    """The matrix inverted is a kron_d (K_d + jitter I), not Ks + jitter a I."""
    counts, ell, jitter = SMALL_COUNTS[0], 0.3, 1e-3
    basis = make_basis(counts, ell, jitter=jitter)
    centres = grid_centers(LOW, HIGH, counts)
    expected = dense_jittered_gram(counts, ell, jitter)
    plain = dense_kernel(centres, centres, ell)
    np.testing.assert_allclose(basis.scalar_gram(), expected, rtol=1e-13, atol=1e-16)
    np.testing.assert_allclose(
        basis.scalar_gram(include_jitter=False), plain, rtol=1e-13, atol=1e-16
    )
    # the product regularisation differs from the dense basis's Ks + jitter k(0) I
    dense_style = plain + jitter * AMPLITUDE * np.eye(len(centres))
    assert np.max(np.abs(expected - dense_style)) > 1e-3 * jitter * AMPLITUDE
    # and it is what u and P_s use
    x = sample_points(rng, 1)[0]
    kx = dense_kernel(centres, x[None], ell)[:, 0]
    u = np.linalg.solve(expected, kx)
    np.testing.assert_allclose(basis.cardinal(x), u, rtol=0, atol=1e-12 * np.max(np.abs(u)))
    assert basis.power_function(x) ** 2 == pytest.approx(AMPLITUDE - kx @ u, abs=1e-14)
    cond = np.linalg.cond(expected)
    assert basis.condition_number == pytest.approx(cond, rel=1e-10)
    assert basis.condition_number == pytest.approx(math.prod(basis.axis_condition_numbers))
    np.testing.assert_allclose(basis.explicit_gram(), np.kron(expected, BK), rtol=1e-13, atol=1e-16)


def test_ill_conditioned_axis_is_named() -> None:
    counts = (1, 40, 1, 1, 1, 1, 1, 1, 1)  # 40 points across one box width, l = 3
    with pytest.raises(IllConditionedAxisError) as info:
        make_basis(counts, 3.0, jitter=1e-10)
    err = info.value
    assert isinstance(err, IllConditionedGramError)
    assert err.axis == 1 and err.count == 40 and err.max_condition == 1e10
    assert err.condition_number > 1e10
    message = str(err)
    assert "axis 1" in message and "counts[1] = 40" in message
    assert f"{err.condition_number:.3e}" in message and "max_condition = 1.000e+10" in message
    # the same axis is accepted with a looser limit, and its factor has that condition number
    basis = make_basis(counts, 3.0, jitter=1e-10, max_condition=math.inf)
    assert basis.axis_condition_numbers[1] == pytest.approx(err.condition_number, rel=1e-12)


def test_singular_axis_factor_is_named() -> None:
    """Points closer than round-off resolves: the factor is singular, not just ill-conditioned."""
    kernel = ProductSeparableKernel(ProductMatern52(1.0, 1.0), BK)
    with pytest.raises(IllConditionedAxisError, match="axis 0 .*condition number"):
        TensorProductBasis(kernel, [[0.0, 1e-9, 2e-9, 3e-9]], jitter=0.0)


def test_kernel_types_are_kept_apart() -> None:
    """The product kernel is a SeparableKernel with its own scalar type: each kernel refuses
    the other's scalar, and the dense basis refuses the product kernel by name."""
    from controllers.kernels import SeparableKernel

    with pytest.raises(ValueError, match="scalar must be a ProductMatern52 instance"):
        ProductSeparableKernel(Matern52(), BK)
    with pytest.raises(ValueError, match="scalar must be a ScalarKernel instance"):
        SeparableKernel(ProductMatern52(1.0, 1.0), BK)
    kernel = ProductSeparableKernel(ProductMatern52(1.0, 1.0), BK)
    with pytest.raises(ValueError, match="radial ScalarKernel.*controllers.product_basis"):
        KernelBasis(kernel, np.zeros((1, 1)))


# ------------------------------------------------------------------------------------------
# Functions in H_N
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize(("counts", "length_scale", "scale_name"), CASES)
def test_interpolate_and_evaluate(
    counts: tuple[int, ...], length_scale: float, scale_name: str, rng: np.random.Generator
) -> None:
    scale = SCALES[scale_name]
    basis = make_basis(counts, length_scale, scale=scale)
    centres = grid_centers(LOW, HIGH, counts)
    gram = dense_kernel(centres, centres, length_scale, scale)
    cond = np.linalg.cond(gram)
    values = rng.normal(size=(len(centres), 3))
    coef = basis.interpolate(values)
    expected = np.linalg.solve(gram, values) @ np.linalg.inv(BK)
    coef_size = float(np.max(np.abs(expected)))
    np.testing.assert_allclose(coef, expected, rtol=0, atol=EPS * cond * coef_size)
    cond_sum = sum(basis.axis_condition_numbers)

    def rounding(x: np.ndarray) -> np.ndarray:
        """Rounding level of Bk A^T k(x): eps |Bk| |A|^T |k(x)| (A is large when Ks is
        ill-conditioned, so the sum cancels), plus eps sum_d cond_d |F|^T |u(x)|."""
        kx = dense_kernel(centres, x[None], length_scale, scale)[:, 0]
        u = np.abs(basis.cardinal(x))
        return EPS * (np.abs(BK) @ (np.abs(coef).T @ kx) + cond_sum * (np.abs(values).T @ u))

    # the interpolant reproduces the values at the centres (backward-stable per-axis solves)
    for i in (0, 1, len(centres) // 2, len(centres) - 1):
        error = np.abs(basis.evaluate(coef, centres[i]) - values[i])
        assert np.all(error <= 10 * rounding(centres[i])), (i, error)
    # evaluate = Bk A^T k(x) from the definition, and = F^T u(x)
    for x in sample_points(rng, 4):
        kx = dense_kernel(centres, x[None], length_scale, scale)[:, 0]
        for reference in (BK @ (coef.T @ kx), values.T @ basis.cardinal(x)):
            error = np.abs(basis.evaluate(coef, x) - reference)
            assert np.all(error <= 10 * rounding(x)), error


@pytest.mark.parametrize(("counts", "length_scale", "scale_name"), CASES)
@pytest.mark.parametrize("jitter", [0.0, 1e-6])
def test_rkhs_norm_matches_dense_quadratic_form(
    counts: tuple[int, ...],
    length_scale: float,
    scale_name: str,
    jitter: float,
    rng: np.random.Generator,
) -> None:
    """alpha^T (Ks (x) Bk) alpha with the jitter-free Ks, alpha = A.reshape(-1)."""
    scale = SCALES[scale_name]
    basis = make_basis(counts, length_scale, jitter=jitter, scale=scale)
    centres = grid_centers(LOW, HIGH, counts)
    coef = rng.normal(size=(len(centres), 3))
    alpha = coef.reshape(-1)
    expected = alpha @ np.kron(dense_kernel(centres, centres, length_scale, scale), BK) @ alpha
    assert basis.rkhs_norm_sq(coef) == pytest.approx(expected, rel=1e-12)


# ------------------------------------------------------------------------------------------
# Large grid: O(N) structure at N = 10^6
# ------------------------------------------------------------------------------------------


def test_million_centers_product_structure(rng: np.random.Generator) -> None:
    counts = (5, 5, 5, 5, 5, 5, 4, 4, 4)
    basis = make_basis(counts, 0.3)
    n = basis.n_centers
    assert n == 10**6
    k_out, u_out = np.empty(n), np.empty(n)
    cond_sum = sum(basis.axis_condition_numbers)
    for x in sample_points(rng, 3):
        p_sq = basis.kernel_vector_and_cardinal_into(x, k_out, u_out)
        dot = float(np.dot(k_out, u_out))
        # a prod_d (k_d^T u_d) vs the O(N) dot product: the dot product's rounding bound
        # N eps sum |k_i u_i| plus the per-axis error eps sum_d cond_d
        tol = n * EPS * float(np.sum(np.abs(k_out * u_out))) + 100 * EPS * cond_sum * AMPLITUDE
        assert AMPLITUDE - p_sq == pytest.approx(dot, abs=tol)
        assert basis.power_sq_from(k_out, u_out) == pytest.approx(p_sq, abs=tol)
        # a few entries of k(x) from the definition, centre coordinates from the index
        for i in rng.integers(0, n, size=5):
            multi = np.unravel_index(i, counts)
            centre = np.array([basis.axis_points[d][multi[d]] for d in range(9)])
            assert k_out[i] == pytest.approx(
                dense_kernel(centre[None], x[None], 0.3)[0, 0], rel=1e-13, abs=1e-300
            )
    # cardinal property u(xi_i) = e_i (jitter 0), to the per-axis accuracy eps sum_d cond_d
    for i in (0, 123_457, n - 1):
        multi = np.unravel_index(i, counts)
        centre = np.array([basis.axis_points[d][multi[d]] for d in range(9)])
        basis.kernel_vector_and_cardinal_into(centre, k_out, u_out)
        assert u_out[i] == pytest.approx(1.0, abs=100 * EPS * cond_sum)
        u_out[i] = 0.0
        assert np.max(np.abs(u_out)) <= 100 * EPS * cond_sum
        assert k_out[i] == pytest.approx(AMPLITUDE, rel=1e-15)
    assert basis.power_function(centre) <= math.sqrt(100 * EPS * cond_sum * AMPLITUDE)


# ------------------------------------------------------------------------------------------
# Constructors and interface
# ------------------------------------------------------------------------------------------


def test_from_settings_uses_the_controller_grid() -> None:
    basis = TensorProductBasis.from_settings(SETTINGS, n_centers=1458)
    counts = grid_counts(1458, SETTINGS.dims_priority)
    assert basis.counts == counts
    np.testing.assert_array_equal(basis.centers, grid_centers(LOW, HIGH, counts))
    assert basis.jitter == SETTINGS.jitter
    assert basis.kernel.scalar == ProductMatern52(
        SETTINGS.amplitude, SETTINGS.length_scale, SETTINGS.input_scale()
    )
    np.testing.assert_array_equal(basis.kernel.output_matrix, BK)
    same = TensorProductBasis.from_settings(SETTINGS, counts=counts)
    np.testing.assert_array_equal(same.axis_inverses[0], basis.axis_inverses[0])


def test_from_centers_round_trip_and_rejects_other_sets() -> None:
    counts = SMALL_COUNTS[1]
    basis = make_basis(counts, 0.3)
    again = TensorProductBasis.from_centers(basis.kernel, basis.centers, jitter=0.0)
    assert again.counts == counts
    np.testing.assert_array_equal(again.centers, basis.centers)
    with pytest.raises(ValueError, match="full tensor grid"):
        TensorProductBasis.from_centers(basis.kernel, basis.centers[::-1])
    with pytest.raises(ValueError, match="full tensor grid"):
        TensorProductBasis.from_centers(basis.kernel, basis.centers[:-1])


def test_same_public_interface_as_kernel_basis() -> None:
    """Every public member of KernelBasis except its dense factors, with the same parameters."""
    dense_only = {"cholesky_factor", "gram_inverse"}
    names = {n for n in dir(KernelBasis) if not n.startswith("_")} - dense_only
    for name in sorted(names):
        ours, theirs = getattr(TensorProductBasis, name, None), getattr(KernelBasis, name)
        assert ours is not None, name
        assert isinstance(ours, property) == isinstance(theirs, property), name
        if callable(theirs):
            assert list(inspect.signature(ours).parameters) == list(
                inspect.signature(theirs).parameters
            ), name


def test_dense_matrices_are_refused_above_the_limit() -> None:
    basis = make_basis((5, 5, 5, 5, 4, 4, 1, 1, 1), 0.3)  # N = 10^4
    assert basis.n_centers > DENSE_LIMIT
    with pytest.raises(ValueError, match=f"10000 x 10000 .*DENSE_LIMIT = {DENSE_LIMIT}"):
        basis.scalar_gram()
    small = make_basis((5, 5, 5, 5, 4, 1, 1, 1, 1), 0.3)  # N = 2500, m N = 7500
    assert small.scalar_gram().shape == (2500, 2500)
    with pytest.raises(ValueError, match=f"explicit_gram .*7500 x 7500 .*{DENSE_LIMIT}"):
        small.explicit_gram()


# ------------------------------------------------------------------------------------------
# Bad input
# ------------------------------------------------------------------------------------------


def test_bad_input_errors_name_argument_value_and_allowed() -> None:
    basis = make_basis(SMALL_COUNTS[0], 0.3)
    n = basis.n_centers
    kernel = basis.kernel
    cases = [
        (lambda: make_basis((3, 2, 3), 0.3), r"counts must have one entry per axis \(9\), got 3"),
        (
            lambda: make_basis((3, 2, 0, 1, 1, 1, 1, 1, 1), 0.3),
            r"counts\[2\] must be an integer >= 1, got 0",
        ),
        (
            lambda: make_basis((3, 2, 2.5, 1, 1, 1, 1, 1, 1), 0.3),
            r"counts\[2\] must be an integer >= 1, got 2.5",
        ),
        (lambda: make_basis(SMALL_COUNTS[0], -0.3), r"length_scale must be a positive .*-0.3"),
        (lambda: make_basis(SMALL_COUNTS[0], 0.3, jitter=-1.0), r"jitter must be .*>= 0.*-1.0"),
        (
            lambda: make_basis(SMALL_COUNTS[0], 0.3, max_condition=0.5),
            r"max_condition must be a number > 1.*0.5",
        ),
        (
            lambda: TensorProductBasis.from_box(HIGH, LOW, SMALL_COUNTS[0]),
            r"low\[0\] = .* must be <= high\[0\]",
        ),
        (
            lambda: TensorProductBasis.from_box(LOW, LOW, SMALL_COUNTS[0]),
            r"counts\[0\] = 3 > 1 needs high\[0\] > low\[0\]",
        ),
        (
            lambda: TensorProductBasis.from_box(LOW, HIGH, SMALL_COUNTS[0], input_scale=(1.0,)),
            r"input_scale must have one entry per axis \(9\), got 1",
        ),
        (
            lambda: TensorProductBasis(kernel, [[0.0, 1.0]] * 8),
            r"axis_points must hold one array per input axis, D = 9 .*got 8",
        ),
        (
            lambda: TensorProductBasis(kernel, [[0.0, 1.0, 0.5]] + [[0.0]] * 8),
            r"axis_points\[0\] must be strictly increasing, got \[0.0, 1.0, 0.5\]",
        ),
        (
            lambda: TensorProductBasis(Matern52(), [[0.0]]),  # type: ignore[arg-type]
            r"kernel must be a ProductSeparableKernel.*Matern52",
        ),
        (
            lambda: ProductSeparableKernel(Matern52(), BK),  # type: ignore[arg-type]
            r"scalar must be a ProductMatern52 instance, got Matern52",
        ),
        (lambda: basis.kernel_vector(np.zeros(3)), r"x must be a finite point of shape \(9,\)"),
        (
            lambda: basis.cardinal(np.full(9, np.nan)),
            r"x must be a finite point of shape \(9,\), got .*nan",
        ),
        (
            lambda: basis.interpolate(np.zeros((n, 2))),
            rf"values must be a finite array of shape \({n}, 3\), got \({n}, 2\)",
        ),
        (
            lambda: basis.rkhs_norm_sq(np.full((n, 3), np.inf)),
            rf"coefficients must be .*\({n}, 3\), got {3 * n} non-finite",
        ),
        (
            lambda: basis.kernel_vector_and_cardinal_into(
                np.zeros(9), np.empty(n, np.float32), np.empty(n)
            ),
            rf"k_out must be a writeable C-contiguous float64 array of shape \({n},\), "
            r"got float32",
        ),
        (
            lambda: basis.kernel_vector_and_cardinal_into(np.zeros(9), np.empty(n), np.empty(3)),
            rf"u_out must be .*shape \({n},\), got float64 array of shape \(3,\)",
        ),
        (
            lambda: basis.power_function_many(np.zeros((4, 9)), chunk_size=0),
            r"chunk_size must be an integer >= 1, got 0",
        ),
        (
            lambda: basis.operator_power_function(np.zeros(9), np.ones(2)),
            r"direction must be a finite vector of shape \(3,\) or None, got \[1.0, 1.0\]",
        ),
        (
            lambda: TensorProductBasis.from_settings(SETTINGS),
            r"exactly one of counts and n_centers, got counts=None and n_centers=None",
        ),
        (
            lambda: TensorProductBasis.from_settings(MRACSettings(kernel="gaussian"), n_centers=10),
            r"settings.kernel must be 'matern52' .*got 'gaussian'",
        ),
        (lambda: matern52_factor([-1.0]), r"r must contain finite scaled distances >= 0"),
    ]
    for call, pattern in cases:
        with pytest.raises(ValueError, match=pattern):
            call()
    shared = np.empty(2 * n)
    with pytest.raises(ValueError, match="k_out and u_out must not share memory"):
        basis.kernel_vector_and_cardinal_into(np.zeros(9), shared[:n], shared[:n])
