"""Tensor-product Matern-5/2 kernel on a full tensor grid of centres: exact H_N algebra in O(N).

The isotropic Matern-5/2 kernel of paper eq. (29) is *not* a product over the input axes, so
its Gram matrix on a tensor grid has no Kronecker structure and the cardinal vector
u(x) = Ks^{-1} k(x) costs O(N^2) per step. This module replaces it by the product of 1-D
Matern-5/2 kernels,

    k(x, y) = a prod_d m(|x_d - y_d| / (input_scale_d l)),
    m(r) = (1 + sqrt5 r + 5 r^2 / 3) exp(-sqrt5 r),

with the conventions of :class:`controllers.kernels.Matern52` (``amplitude`` a = k(x, x),
``length_scale`` l, per-axis divisors ``input_scale``). Its native space is the tensor
product of the 1-D native spaces H^3(R) (nu + 1/2 = 3), a Sobolev space of dominating mixed
smoothness, whereas the isotropic kernel's is H^7(R^9): a different function class, so using
it is a deviation from the paper's kernel, not an acceleration of it.

On a full tensor grid (per axis d a sorted point set c_d of n_d points, N = prod n_d, centres
in the C order of :func:`controllers.centers.grid_centers`) everything factorises. With K_d the
1-D Gram on c_d (unit amplitude) and k_d(x_d) = [m(|c_d,i - x_d| / (s_d l))]_i:

* Ks = a kron_d K_d and k(x) = a kron_d k_d(x_d) (O(N) by successive outer products),
* u(x) = Ks^{-1} k(x) = kron_d (K_d^{-1} k_d(x_d)) (the amplitude cancels),
* k(x)^T u(x) = a prod_d k_d^T K_d^{-1} k_d, so P_s(x)^2 = a - k^T u costs O(sum n_d^2) and
  needs no N-vector,
* A* = Ks^{-1} F Bk^{-1} applies K_d^{-1} along each axis of F reshaped to (n_1, ..., n_D, m),
  and trace(Bk A^T Ks A) applies K_d along each axis (both O(N m sum n_d)).

:class:`TensorProductBasis` offers the public interface of
:class:`controllers.centers.KernelBasis` with the same semantics, so the controller can use
either; its kernel is a :class:`ProductSeparableKernel` (k Bk with the product scalar kernel).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, NoReturn

import numpy as np
from numba import njit
from numpy.typing import ArrayLike
from scipy.linalg import cho_solve, cholesky, solve_triangular

from controllers.basis import BasisFunctions
from controllers.centers import IllConditionedGramError, grid_centers, grid_counts
from controllers.kernels import (
    PAPER_AMPLITUDE,
    PAPER_LENGTH_SCALE,
    PAPER_OUTPUT_MATRIX,
    FloatArray,
    ScaledInputKernel,
    SeparableKernel,
    as_points,
)

__all__ = [
    "DENSE_LIMIT",
    "IllConditionedAxisError",
    "ProductMatern52",
    "ProductSeparableKernel",
    "TensorProductBasis",
    "matern52_factor",
]

#: Largest side length of a dense matrix built by :meth:`TensorProductBasis.scalar_gram` (N)
#: and :meth:`TensorProductBasis.explicit_gram` (m N): 5000^2 doubles are 200 MB.
DENSE_LIMIT: int = 5000

_SQRT5 = math.sqrt(5.0)


def matern52_factor(r: ArrayLike) -> FloatArray:
    """The 1-D factor m(r) = (1 + sqrt5 r + 5 r^2 / 3) exp(-sqrt5 r), m(0) = 1.

    :param r: scaled distances r >= 0, any shape.
    :return: m(r) with the shape of ``r``.
    :raises ValueError: if any r is negative or not finite.
    """
    radii = np.asarray(r, dtype=float)
    if not np.all(np.isfinite(radii) & (radii >= 0.0)):
        raise ValueError(f"r must contain finite scaled distances >= 0, got {radii!r}")
    return _factor(radii)


def _factor(r: FloatArray) -> FloatArray:
    """m(r) without input checks (same operation order as ``Matern52._profile``).

    :param r: non-negative scaled distances.
    :return: m(r).
    """
    s = r * _SQRT5
    out = np.exp(-s)
    poly = s * s
    poly *= 1.0 / 3.0
    poly += s
    poly += 1.0
    out *= poly
    return out


# --------------------------------------------------------------------------------------------
# Kernels
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ProductMatern52(ScaledInputKernel):
    """Product of 1-D Matern-5/2 kernels: k(x, y) = a prod_d m(|x_d - y_d| / (s_d l)).

    The parameters mean what they mean for :class:`controllers.kernels.Matern52`: ``amplitude``
    is k(x, x), ``length_scale`` l divides every axis and ``input_scale`` s_d (None: 1)
    divides axis d first. The kernel is not radial, so this is deliberately *not* a
    :class:`controllers.kernels.ScalarKernel` (whose ``profile`` would be wrong for it). It
    shares ScalarKernel's parameters and input scaling (``diag_value``, ``scale``,
    ``input_dim``: :class:`controllers.kernels.ScaledInputKernel`) and duck-types the rest the
    controller uses (calling it for a Gram block, ``vector``).

    :param amplitude: k(x, x) > 0.
    :param length_scale: l > 0.
    :param input_scale: optional per-axis positive divisors.
    """

    #: Matern smoothness of each 1-D factor.
    smoothness: ClassVar[float] = 2.5

    def divisors(self, dim: int) -> FloatArray:
        """Per-axis divisors s_d l as an array of length ``dim``.

        :param dim: the input dimension (must equal ``input_dim`` when that is fixed).
        :return: array (dim,).
        :raises ValueError: if ``dim`` disagrees with ``input_scale``.
        """
        if self.input_dim is not None and dim != self.input_dim:
            raise ValueError(
                f"dimension must be d = {self.input_dim} (len(input_scale)), got {dim}"
            )
        return np.broadcast_to(np.asarray(self._divisor, dtype=float), (dim,)).copy()

    def __call__(self, x_points: ArrayLike, y_points: ArrayLike) -> FloatArray:
        """Gram block [k(x_i, y_j)]_{ij}.

        :param x_points: one point (d,) or points (n, d).
        :param y_points: one point (d,) or points (p, d).
        :return: array (n, p).
        :raises ValueError: on a shape mismatch or non-finite input.
        """
        xs = self.scale(as_points(x_points, "x_points", self.input_dim))
        ys = self.scale(as_points(y_points, "y_points", self.input_dim))
        if xs.shape[1] != ys.shape[1]:
            raise ValueError(
                f"x_points and y_points must have the same dimension, got {xs.shape[1]} "
                f"and {ys.shape[1]}"
            )
        out = np.full((xs.shape[0], ys.shape[0]), self.amplitude)
        for axis in range(xs.shape[1]):
            out *= _factor(np.abs(np.subtract.outer(xs[:, axis], ys[:, axis])))
        return out

    def vector(self, centers_scaled: FloatArray, x: FloatArray) -> FloatArray:
        """k(x) = [k(xi_i, x)]_i from explicit scaled centres, O(N d) (no input checks).

        :class:`TensorProductBasis` never needs this (its k(x) is a Kronecker product); it is
        here so that code written for ``ScalarKernel.vector`` works with this kernel.

        :param centers_scaled: centres passed through :meth:`scale`, shape (N, d).
        :param x: one unscaled point, shape (d,).
        :return: shape (N,).
        """
        diff = np.abs(centers_scaled - x / self._divisor)
        out = np.full(centers_scaled.shape[0], self.amplitude)
        for axis in range(centers_scaled.shape[1]):
            out *= _factor(diff[:, axis])
        return out


@dataclass(frozen=True, eq=False)
class ProductSeparableKernel(SeparableKernel):
    """Separable operator-valued kernel K(x, y) = k(x, y) Bk with a :class:`ProductMatern52`.

    :class:`controllers.kernels.SeparableKernel` (same validation of Bk, same properties and
    blocks) for the product scalar kernel; G = Ks (x) Bk, so the update law reduces to
    A' = gamma u(x) w^T exactly as for the isotropic kernel.

    :param scalar: the product scalar kernel.
    :param output_matrix: Bk, square, finite, symmetric (within ``symmetry_tol``) and positive
        definite; stored symmetrised and read-only.
    :param symmetry_tol: allowed max |Bk - Bk^T| relative to max(1, max |Bk|).
    """

    scalar: ProductMatern52  # type: ignore[assignment]
    scalar_type: ClassVar[type] = ProductMatern52


class IllConditionedAxisError(IllConditionedGramError):
    """One 1-D Gram factor K_d + jitter I of a tensor grid is too ill-conditioned.

    A subclass of :class:`controllers.centers.IllConditionedGramError`, so code that handles
    the dense basis's error handles this one too.

    :param message: the explanation.
    :param axis: the offending axis d.
    :param count: n_d, its number of points.
    :param condition_number: cond_2(K_d + jitter I) (``inf`` if Cholesky failed).
    :param min_separation: smallest spacing of axis d in scaled units.
    :param max_condition: the per-axis limit that was exceeded.
    """

    def __init__(
        self,
        message: str,
        axis: int,
        count: int,
        condition_number: float,
        min_separation: float,
        max_condition: float,
    ) -> None:
        super().__init__(message, condition_number, min_separation)
        self.axis = axis
        self.count = count
        self.max_condition = max_condition


# --------------------------------------------------------------------------------------------
# Compiled hot path
# --------------------------------------------------------------------------------------------


@njit(cache=True)
def _fill_kernel_and_cardinal(
    z: np.ndarray,
    points: np.ndarray,
    offsets: np.ndarray,
    inverses: np.ndarray,
    factors: np.ndarray,
    inv_offsets: np.ndarray,
    amplitude: float,
    k_out: np.ndarray,
    u_out: np.ndarray,
) -> float:
    """k(x) = a kron_d k_d and u(x) = kron_d K_d^{-1} k_d into k_out, u_out; returns P_s^2.

    The per-axis vectors cost O(sum n_d^2); the Kronecker products are expanded in place,
    axis by axis, from the back of the output (entry j of the partial product is read before
    the entries j n_d, ..., j n_d + n_d - 1 >= j are written), so the last axis varies
    fastest (C order) and no temporary N-vector is made. An empty k_out or u_out is skipped.
    P_s^2 uses the Newton-basis form q_d = ||L_d^{-1} k_d||^2 (one forward substitution per
    axis), which is more accurate than k_d^T u_d when the factor is ill-conditioned.

    :param z: the point in scaled coordinates x_d / (s_d l), shape (D,).
    :param points: scaled axis points, concatenated, shape (sum n_d,).
    :param offsets: start of axis d in ``points``, shape (D + 1,).
    :param inverses: (K_d + jitter I)^{-1} row-major, concatenated, shape (sum n_d^2,).
    :param factors: lower Cholesky factors L_d of K_d + jitter I, row-major, concatenated
        like ``inverses``.
    :param inv_offsets: start of axis d in ``inverses`` and ``factors``, shape (D + 1,).
    :param amplitude: a.
    :param k_out: output k(x), shape (N,) or (0,).
    :param u_out: output u(x), shape (N,) or (0,).
    :return: P_s(x)^2 = a (1 - prod_d q_d), q_d = ||L_d^{-1} k_d||^2, clipped to [0, a].
    """
    dim = z.shape[0]
    k_axes = np.empty(offsets[dim])
    u_axes = np.empty(offsets[dim])
    newton = np.empty(offsets[dim])
    log_q = 0.0
    vanishes = False
    for axis in range(dim):
        lo = offsets[axis]
        n = offsets[axis + 1] - lo
        for i in range(n):
            s = _SQRT5 * abs(points[lo + i] - z[axis])
            k_axes[lo + i] = math.exp(-s) * ((s * s) * (1.0 / 3.0) + s + 1.0)
        base = inv_offsets[axis]
        q = 0.0
        for i in range(n):
            acc = 0.0
            for j in range(n):
                acc += inverses[base + i * n + j] * k_axes[lo + j]
            u_axes[lo + i] = acc
            acc = k_axes[lo + i]
            for j in range(i):
                acc -= factors[base + i * n + j] * newton[lo + j]
            acc /= factors[base + i * n + i]
            newton[lo + i] = acc
            q += acc * acc
        if q > 0.0:
            log_q += math.log(q)
        else:
            vanishes = True
    power_sq = amplitude if vanishes else -amplitude * math.expm1(log_q)
    power_sq = min(max(power_sq, 0.0), amplitude)
    if k_out.shape[0] > 0:
        _expand_kron(k_out, k_axes, offsets, amplitude)
    if u_out.shape[0] > 0:
        _expand_kron(u_out, u_axes, offsets, 1.0)
    return power_sq


@njit(cache=True)
def _expand_kron(out: np.ndarray, axes: np.ndarray, offsets: np.ndarray, first: float) -> None:
    """out = first * kron_d axes[offsets[d]:offsets[d + 1]], in place, last axis fastest.

    :param out: output, shape (prod n_d,).
    :param axes: per-axis vectors, concatenated.
    :param offsets: start of axis d in ``axes``, shape (D + 1,).
    :param first: scalar factor.
    """
    out[0] = first
    size = 1
    for axis in range(offsets.shape[0] - 1):
        lo = offsets[axis]
        n = offsets[axis + 1] - lo
        if n == 4:  # the common counts written out: no inner loop per entry (same products)
            a0, a1, a2, a3 = axes[lo], axes[lo + 1], axes[lo + 2], axes[lo + 3]
            for j in range(size - 1, -1, -1):
                value = out[j]
                start = 4 * j
                out[start + 3] = value * a3
                out[start + 2] = value * a2
                out[start + 1] = value * a1
                out[start] = value * a0
        elif n == 3:
            a0, a1, a2 = axes[lo], axes[lo + 1], axes[lo + 2]
            for j in range(size - 1, -1, -1):
                value = out[j]
                start = 3 * j
                out[start + 2] = value * a2
                out[start + 1] = value * a1
                out[start] = value * a0
        elif n == 2:
            a0, a1 = axes[lo], axes[lo + 1]
            for j in range(size - 1, -1, -1):
                value = out[j]
                start = 2 * j
                out[start + 1] = value * a1
                out[start] = value * a0
        else:
            for j in range(size - 1, -1, -1):
                value = out[j]
                start = j * n
                for i in range(n):
                    out[start + i] = value * axes[lo + i]
        size *= n


# --------------------------------------------------------------------------------------------
# Argument checks
# --------------------------------------------------------------------------------------------


def _count(name: str, value: object) -> int:
    """Return ``value`` as an int after checking that it is an integer >= 1.

    :param name: argument name for the error message.
    :param value: candidate.
    :return: ``int(value)``.
    :raises ValueError: otherwise.
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
    if int(value) < 1:
        raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
    return int(value)


def _jitter(value: object) -> float:
    """Check the jitter (a finite real number >= 0).

    :param value: candidate.
    :return: as float.
    :raises ValueError: otherwise.
    """
    ok = isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(
        value, (bool, np.bool_)
    )
    if not ok or not (math.isfinite(float(value)) and float(value) >= 0.0):  # type: ignore[arg-type]
        raise ValueError(f"jitter must be a finite number >= 0, got {value!r}")
    return float(value)  # type: ignore[arg-type]


def _max_condition(value: object) -> float:
    """Check the per-axis condition limit (a number > 1, ``inf`` allowed).

    :param value: candidate.
    :return: as float.
    :raises ValueError: otherwise.
    """
    ok = isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(
        value, (bool, np.bool_)
    )
    if not ok or not float(value) > 1.0:  # type: ignore[arg-type]
        raise ValueError(f"max_condition must be a number > 1 (or inf), got {value!r}")
    return float(value)  # type: ignore[arg-type]


def _axis_points(axis_points: object) -> list[FloatArray]:
    """Check per-axis point sets: D >= 1 one-dimensional, finite, strictly increasing arrays.

    :param axis_points: candidate sequence.
    :return: copies as read-only float arrays.
    :raises ValueError: otherwise.
    """
    if isinstance(axis_points, (str, bytes, np.ndarray)) or not isinstance(axis_points, Sequence):
        raise ValueError(
            f"axis_points must be a sequence of D >= 1 one-dimensional arrays, got "
            f"{type(axis_points).__name__}"
        )
    if len(axis_points) == 0:
        raise ValueError("axis_points must hold at least one axis, got an empty sequence")
    out = []
    for axis, values in enumerate(axis_points):
        arr = np.array(values, dtype=float)
        if arr.ndim != 1 or arr.size == 0:
            raise ValueError(
                f"axis_points[{axis}] must be a non-empty 1-D array, got shape {arr.shape}"
            )
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"axis_points[{axis}] must be finite, got {arr.tolist()}")
        if arr.size > 1 and not np.all(np.diff(arr) > 0.0):
            raise ValueError(f"axis_points[{axis}] must be strictly increasing, got {arr.tolist()}")
        arr.flags.writeable = False
        out.append(arr)
    return out


def _box(low: ArrayLike, high: ArrayLike, counts: object) -> tuple[FloatArray, FloatArray, list]:
    """Check a box and its per-axis counts.

    :param low: lower corner (D,).
    :param high: upper corner (D,).
    :param counts: D integers >= 1.
    :return: (low, high, counts as ints).
    :raises ValueError: on inconsistent shapes or values.
    """
    lo = np.asarray(low, dtype=float)
    hi = np.asarray(high, dtype=float)
    if lo.ndim != 1 or lo.size == 0 or hi.shape != lo.shape:
        raise ValueError(
            f"low and high must be 1-D of the same length D >= 1, got shapes {lo.shape} "
            f"and {hi.shape}"
        )
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        raise ValueError(f"low and high must be finite, got {lo.tolist()} and {hi.tolist()}")
    if isinstance(counts, (str, bytes)) or not isinstance(counts, (Sequence, np.ndarray)):
        raise ValueError(f"counts must be a sequence of {lo.size} integers, got {counts!r}")
    if len(counts) != lo.size:
        raise ValueError(
            f"counts must have one entry per axis ({lo.size}), got {len(counts)}: {counts!r}"
        )
    ints = [_count(f"counts[{axis}]", c) for axis, c in enumerate(counts)]
    for axis, count in enumerate(ints):
        if not lo[axis] <= hi[axis]:
            raise ValueError(f"low[{axis}] = {lo[axis]} must be <= high[{axis}] = {hi[axis]}")
        if count > 1 and not hi[axis] > lo[axis]:
            raise ValueError(
                f"counts[{axis}] = {count} > 1 needs high[{axis}] > low[{axis}], got "
                f"low = high = {lo[axis]}; use a count of 1 on a degenerate axis"
            )
    return lo, hi, ints


# --------------------------------------------------------------------------------------------
# The basis
# --------------------------------------------------------------------------------------------


class TensorProductBasis(BasisFunctions):
    """H_N for the product Matern-5/2 kernel k Bk on a full tensor grid, exact, in O(N).

    Same public interface and semantics as :class:`controllers.centers.KernelBasis`; the
    scalar Gram is never formed (except by :meth:`scalar_gram` / :meth:`explicit_gram` for
    small N). Centre i is row i of ``grid_centers``: the last axis varies fastest, so centre
    (i_1, ..., i_D) has index ravel_multi_index((i_1, ..., i_D), counts). Coefficient matrices
    A (N x m) hold the rows alpha_i^T, centre-major (G = Ks (x) Bk).

    Jitter. Each 1-D factor is regularised, K_d + jitter I (relative to m(0) = 1), and
    factorised by Cholesky; the product Gram actually used is therefore

        Ks_j = a kron_d (K_d + jitter I),

    *not* Ks + jitter k(0) I as in :class:`KernelBasis`. Expanding the product, Ks_j - Ks is
    a sum of Kronecker products of positive semidefinite factors, hence positive semidefinite,
    and its norm is a (prod_d (lambda_max(K_d) + jitter) - prod_d lambda_max(K_d)), about
    a jitter sum_d prod_{e != d} lambda_max(K_e); off the diagonal it is not zero. What the
    jitter bounds is each factor: cond_2(K_d + jitter I) <= (lambda_max(K_d) + jitter) /
    jitter. As for the dense basis, u(x) = Ks_j^{-1} k(x), the
    interpolant uses Ks_j, and the power function a - k^T Ks_j^{-1} k is an upper bound of the
    jitter-free one; :meth:`rkhs_norm_sq` uses the jitter-free Ks.

    Conditioning. The eigenvalues of a Kronecker product are the products of the factors'
    eigenvalues, so cond_2(Ks_j) = prod_d cond_2(K_d + jitter I) (:attr:`condition_number`),
    which grows geometrically with D and is meaningless for accuracy here: nothing is ever
    solved with Ks_j. The hot-path quantities come from 1-D solves only. u_d = K_d^{-1} k_d has
    relative error of order eps cond_2(K_d), and since ||kron_d v_d|| = prod_d ||v_d||,
    u = kron_d u_d has relative error of order eps sum_d cond_2(K_d); likewise
    k^T u = a prod_d q_d and P_s^2. The ``max_condition`` check is therefore applied to each
    axis factor, with an error naming the axis. (For a general right-hand side, as in
    :meth:`interpolate`, every axis stage is a backward-stable 1-D Cholesky solve, but the
    stages' forward errors can compound towards the product condition number in the worst
    case; the interpolant's residual at the centres stays small.)

    :param kernel: the separable kernel with a :class:`ProductMatern52` scalar part.
    :param axis_points: per axis d a strictly increasing 1-D array c_d of n_d >= 1 points
        (unscaled kernel-input units); len(axis_points) = D = ``kernel.scalar.input_dim`` when
        that is fixed.
    :param jitter: regularisation of every 1-D factor relative to m(0) = 1, >= 0.
    :param max_condition: largest accepted cond_2(K_d + jitter I) of each axis factor, > 1
        (``inf`` disables the check).
    :raises IllConditionedAxisError: when an axis factor is too ill-conditioned.
    :raises ValueError: on invalid arguments.
    """

    def __init__(
        self,
        kernel: ProductSeparableKernel,
        axis_points: Sequence[ArrayLike],
        jitter: float = 1e-10,
        max_condition: float = 1e10,
    ) -> None:
        if not isinstance(kernel, ProductSeparableKernel):
            raise ValueError(
                f"kernel must be a ProductSeparableKernel (a ProductMatern52 times Bk), got "
                f"{kernel!r}"
            )
        self._kernel = kernel
        self._scalar = kernel.scalar
        self._axes = _axis_points(axis_points)
        dim = len(self._axes)
        if self._scalar.input_dim is not None and dim != self._scalar.input_dim:
            raise ValueError(
                f"axis_points must hold one array per input axis, D = {self._scalar.input_dim} "
                f"(len(input_scale)), got {dim}"
            )
        self._jitter = _jitter(jitter)
        self._max_condition = _max_condition(max_condition)
        self._counts = tuple(int(a.size) for a in self._axes)
        self._n = math.prod(self._counts)
        self._k0 = self._scalar.diag_value
        self._divisors = self._scalar.divisors(dim)
        self._divisors.flags.writeable = False
        self._axes_scaled = [
            _readonly(a / s) for a, s in zip(self._axes, self._divisors, strict=True)
        ]
        grams, factors, inverses, conditions = [], [], [], []
        for axis, scaled in enumerate(self._axes_scaled):
            gram = _factor(np.abs(np.subtract.outer(scaled, scaled)))
            gram_j = gram.copy()
            gram_j[np.diag_indices_from(gram_j)] += self._jitter
            factor, inverse, condition = self._factorise(axis, gram_j)
            grams.append(_readonly(gram))
            factors.append(factor)
            inverses.append(inverse)
            conditions.append(condition)
        self._grams = tuple(grams)
        self._factors = tuple(factors)
        self._inverses = tuple(inverses)
        self._conditions = tuple(conditions)
        self._condition = math.prod(conditions)
        # packed constants of the compiled hot path
        self._points_flat = np.ascontiguousarray(np.concatenate(self._axes_scaled))
        self._offsets = np.concatenate([[0], np.cumsum(self._counts)]).astype(np.int64)
        self._inv_flat = np.ascontiguousarray(np.concatenate([v.ravel() for v in inverses]))
        self._factors_flat = np.ascontiguousarray(
            np.concatenate([np.ravel(f, order="C") for f in factors])
        )
        self._inv_offsets = np.concatenate([[0], np.cumsum([c * c for c in self._counts])]).astype(
            np.int64
        )
        self._empty = np.zeros(0)
        self._centers: FloatArray | None = None
        self._centers_scaled: FloatArray | None = None

    # -- constructors -----------------------------------------------------------------------

    @classmethod
    def from_box(
        cls,
        low: ArrayLike,
        high: ArrayLike,
        counts: Sequence[int],
        amplitude: float = PAPER_AMPLITUDE,
        length_scale: float = PAPER_LENGTH_SCALE,
        input_scale: Sequence[float] | None = None,
        output_matrix: ArrayLike = PAPER_OUTPUT_MATRIX,
        jitter: float = 1e-10,
        max_condition: float = 1e10,
    ) -> TensorProductBasis:
        """The grid of :func:`controllers.centers.grid_centers` (low, high, counts).

        Along axis d: ``counts[d]`` equally spaced points including both ends, or the box
        midpoint when ``counts[d] = 1``; :attr:`centers` equals ``grid_centers(low, high,
        counts)`` exactly.

        :param low: lower corner (D,).
        :param high: upper corner (D,).
        :param counts: D integers >= 1.
        :param amplitude: k(x, x).
        :param length_scale: l.
        :param input_scale: per-axis divisors (D,), or None for 1.
        :param output_matrix: Bk (m, m), symmetric positive definite.
        :param jitter: per-factor jitter (see the class docstring).
        :param max_condition: per-axis condition limit.
        :return: the basis.
        :raises ValueError: on invalid arguments.
        """
        lo, hi, ints = _box(low, high, counts)
        axes = [grid_centers(lo[d : d + 1], hi[d : d + 1], [n])[:, 0] for d, n in enumerate(ints)]
        scalar = ProductMatern52(
            amplitude=amplitude,
            length_scale=length_scale,
            input_scale=None if input_scale is None else tuple(input_scale),
        )
        if scalar.input_dim is not None and scalar.input_dim != lo.size:
            raise ValueError(
                f"input_scale must have one entry per axis ({lo.size}), got "
                f"{len(scalar.input_scale or ())}: {input_scale!r}"
            )
        kernel = ProductSeparableKernel(scalar=scalar, output_matrix=np.array(output_matrix))
        return cls(kernel, axes, jitter=jitter, max_condition=max_condition)

    @classmethod
    def from_settings(
        cls,
        settings: Any,
        counts: Sequence[int] | None = None,
        n_centers: int | None = None,
    ) -> TensorProductBasis:
        """The controller's grid for ``MRACSettings``-like settings.

        Reads ``box()``, ``input_scale()``, ``amplitude``, ``length_scale``,
        ``output_matrix``, ``jitter``, ``max_condition``, ``kernel`` (must be ``"matern52"``:
        the product replaces the isotropic Matern-5/2) and, for ``n_centers``,
        ``dims_priority``.

        :param settings: the controller settings.
        :param counts: per-axis counts, or None to take ``grid_counts(n_centers,
            settings.dims_priority)`` (the layout the dense grid uses).
        :param n_centers: target N when ``counts`` is None.
        :return: the basis.
        :raises ValueError: if neither or both of counts and n_centers are given, or the
            kernel family is not matern52.
        """
        family = getattr(settings, "kernel", None)
        if family != "matern52":
            raise ValueError(
                f"settings.kernel must be 'matern52' for the product Matern-5/2 basis, got "
                f"{family!r}"
            )
        if (counts is None) == (n_centers is None):
            raise ValueError(
                f"give exactly one of counts and n_centers, got counts={counts!r} and "
                f"n_centers={n_centers!r}"
            )
        if counts is None:
            counts = grid_counts(_count("n_centers", n_centers), settings.dims_priority)
        low, high = settings.box()
        return cls.from_box(
            low,
            high,
            counts,
            amplitude=settings.amplitude,
            length_scale=settings.length_scale,
            input_scale=settings.input_scale(),
            output_matrix=np.array(settings.output_matrix),
            jitter=settings.jitter,
            max_condition=settings.max_condition,
        )

    @classmethod
    def from_centers(
        cls,
        kernel: ProductSeparableKernel,
        centers: ArrayLike,
        jitter: float = 1e-10,
        max_condition: float = 1e10,
    ) -> TensorProductBasis:
        """Recover the axes of an explicit full tensor grid in ``grid_centers`` order.

        :param kernel: the separable product kernel.
        :param centers: (N, D) array that must equal the C-ordered tensor grid of its
            per-column distinct values (as ``grid_centers`` returns it).
        :param jitter: per-factor jitter.
        :param max_condition: per-axis condition limit.
        :return: the basis (its :attr:`centers` equal ``centers``).
        :raises ValueError: if ``centers`` is not such a grid.
        """
        pts = as_points(centers, "centers", kernel.scalar.input_dim)
        axes = [np.unique(pts[:, d]) for d in range(pts.shape[1])]
        counts = tuple(a.size for a in axes)
        if math.prod(counts) != pts.shape[0] or not np.array_equal(_mesh(axes), pts):
            raise ValueError(
                f"centers must be a full tensor grid in grid_centers order (last axis "
                f"fastest); got {pts.shape[0]} rows whose per-axis distinct values number "
                f"{counts} (product {math.prod(counts)})"
            )
        return cls(kernel, axes, jitter=jitter, max_condition=max_condition)

    # -- construction -----------------------------------------------------------------------

    def _factorise(self, axis: int, gram_j: FloatArray) -> tuple[FloatArray, FloatArray, float]:
        """Cholesky factor, explicit inverse and condition number of K_d + jitter I.

        :param axis: d.
        :param gram_j: the jittered 1-D Gram.
        :return: (Fortran lower factor, symmetric inverse, cond_2), all read-only.
        :raises IllConditionedAxisError: if cond_2 > max_condition or Cholesky fails.
        """
        try:
            factor = np.asfortranarray(cholesky(gram_j, lower=True, check_finite=False))
        except np.linalg.LinAlgError:
            self._raise_ill_conditioned(axis, math.inf)
        eigenvalues = np.linalg.eigvalsh(gram_j)
        condition = float(eigenvalues[-1] / eigenvalues[0]) if eigenvalues[0] > 0.0 else math.inf
        if not condition <= self._max_condition:
            self._raise_ill_conditioned(axis, condition)
        inverse = cho_solve((factor, True), np.eye(gram_j.shape[0]), check_finite=False)
        inverse = np.ascontiguousarray(0.5 * (inverse + inverse.T))
        return _readonly(factor), _readonly(inverse), condition

    def _raise_ill_conditioned(self, axis: int, condition: float) -> NoReturn:
        """Raise :class:`IllConditionedAxisError` for one axis.

        :param axis: d.
        :param condition: its condition number (inf if Cholesky failed).
        :raises IllConditionedAxisError: always.
        """
        scaled = self._axes_scaled[axis]
        count = int(scaled.size)
        separation = float(np.min(np.diff(scaled))) if count > 1 else math.inf
        what = (
            "is not numerically positive definite (Cholesky failed; condition number inf)"
            if math.isinf(condition)
            else f"has condition number {condition:.3e} > max_condition = {self._max_condition:.3e}"
        )
        raise IllConditionedAxisError(
            f"axis {axis} of the tensor grid (counts[{axis}] = {count} points, smallest "
            f"scaled spacing {separation:.3g} = spacing / (input_scale[{axis}] * "
            f"length_scale)): its 1-D Gram factor K_{axis} + jitter I {what}. The limit "
            f"applies to each axis factor (the Kronecker solve is as accurate as its factors). "
            f"Use fewer points on axis {axis}, a smaller length_scale, or a larger jitter "
            f"(now {self._jitter:g}).",
            axis=axis,
            count=count,
            condition_number=condition,
            min_separation=separation,
            max_condition=self._max_condition,
        )

    # -- read-only properties ---------------------------------------------------------------

    @property
    def kernel(self) -> ProductSeparableKernel:
        """The operator-valued kernel k Bk."""
        return self._kernel

    @property
    def counts(self) -> tuple[int, ...]:
        """n_d per axis."""
        return self._counts

    @property
    def axis_points(self) -> tuple[FloatArray, ...]:
        """The sorted per-axis point sets c_d (unscaled, read-only)."""
        return tuple(self._axes)

    @property
    def axis_grams(self) -> tuple[FloatArray, ...]:
        """Jitter-free 1-D Grams K_d (unit amplitude, read-only)."""
        return self._grams

    @property
    def axis_cholesky_factors(self) -> tuple[FloatArray, ...]:
        """Lower Cholesky factors of K_d + jitter I (Fortran-ordered, read-only)."""
        return self._factors

    @property
    def axis_inverses(self) -> tuple[FloatArray, ...]:
        """(K_d + jitter I)^{-1} (symmetric, read-only)."""
        return self._inverses

    @property
    def axis_condition_numbers(self) -> tuple[float, ...]:
        """cond_2(K_d + jitter I) per axis (each checked against ``max_condition``)."""
        return self._conditions

    @property
    def centers(self) -> FloatArray:
        """Centres xi_i, shape (N, D), read-only; built on first use (8 N D bytes)."""
        if self._centers is None:
            self._centers = _readonly(_mesh(self._axes))
        return self._centers

    @property
    def centers_scaled(self) -> FloatArray:
        """Centres in scaled coordinates (see :meth:`ProductMatern52.scale`), built lazily."""
        if self._centers_scaled is None:
            self._centers_scaled = _readonly(_mesh(self._axes_scaled))
        return self._centers_scaled

    @property
    def n_centers(self) -> int:
        """N = prod_d n_d."""
        return self._n

    @property
    def input_dim(self) -> int:
        """D."""
        return len(self._axes)

    @property
    def output_dim(self) -> int:
        """m (3 for the paper)."""
        return self._kernel.output_dim

    @property
    def jitter(self) -> float:
        """Jitter of every 1-D factor relative to m(0) = 1."""
        return self._jitter

    @property
    def condition_number(self) -> float:
        """cond_2(Ks_j) = prod_d cond_2(K_d + jitter I) (exact; see the class docstring)."""
        return self._condition

    # -- hot path ---------------------------------------------------------------------------

    def _point(self, x: ArrayLike) -> FloatArray:
        """Check one kernel input point (O(D)) and return it scaled.

        :param x: point of shape (D,).
        :return: x_d / (s_d l), C-contiguous.
        :raises ValueError: on a wrong shape or non-finite entries.
        """
        arr = np.asarray(x, dtype=float)
        if arr.shape != (self.input_dim,) or not np.isfinite(arr).all():
            raise ValueError(
                f"x must be a finite point of shape ({self.input_dim},), got shape "
                f"{arr.shape}" + ("" if arr.shape != (self.input_dim,) else f": {arr.tolist()}")
            )
        return np.ascontiguousarray(arr / self._divisors)

    def _fill(self, x: ArrayLike, k_out: FloatArray, u_out: FloatArray) -> float:
        """Run the compiled filler.

        :param x: point (D,).
        :param k_out: output for k(x) or an empty array.
        :param u_out: output for u(x) or an empty array.
        :return: P_s(x)^2.
        """
        return _fill_kernel_and_cardinal(
            self._point(x),
            self._points_flat,
            self._offsets,
            self._inv_flat,
            self._factors_flat,
            self._inv_offsets,
            self._k0,
            k_out,
            u_out,
        )

    def kernel_vector(self, x: ArrayLike) -> FloatArray:
        """k(x) = [k(xi_i, x)]_i = a kron_d k_d(x_d), O(N).

        :param x: point of shape (D,).
        :return: shape (N,).
        """
        out = np.empty(self._n)
        self._fill(x, out, self._empty)
        return out

    def cardinal(self, x: ArrayLike) -> FloatArray:
        """Cardinal vector u(x) = Ks_j^{-1} k(x) = kron_d (K_d + jitter I)^{-1} k_d(x_d), O(N).

        The Kronecker-reduced law (28) is A' = gamma u(x) w^T with w = B^T P e.

        :param x: point of shape (D,).
        :return: shape (N,).
        """
        out = np.empty(self._n)
        self._fill(x, self._empty, out)
        return out

    def kernel_vector_and_cardinal(self, x: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """(k(x), u(x)) for one point, sharing the per-axis work.

        :param x: point of shape (D,).
        :return: both vectors, shape (N,).
        """
        kx, u = np.empty(self._n), np.empty(self._n)
        self._fill(x, kx, u)
        return kx, u

    def fill_kernel_vector(self, x: ArrayLike, k_out: FloatArray, u_out: FloatArray) -> None:
        """The controller's hot path (:class:`controllers.mrac.step.LawStep`): k(x) into
        ``k_out`` and, unless ``u_out`` is empty, u(x) into ``u_out``, without allocating an
        N-vector and without checking the outputs (the caller owns them: C-contiguous float64
        arrays of shape (N,), or (0,) for ``u_out``); the values of :meth:`kernel_vector` and
        :meth:`kernel_vector_and_cardinal`.

        :param x: point of shape (D,) (checked).
        :param k_out: output k(x).
        :param u_out: output u(x), or an empty array.
        """
        self._fill(x, k_out, u_out)

    def kernel_vectors_and_cardinals(
        self, points: ArrayLike, cardinals: bool = True
    ) -> tuple[FloatArray, FloatArray]:
        """(k(x_m), u(x_m)) for a batch of points as rows (the same interface as
        ``KernelBasis.kernel_vectors_and_cardinals``): here point after point, exact in O(N)
        each, so the rows are bit for bit :meth:`kernel_vector_and_cardinal`'s.

        :param points: points (M, D).
        :param cardinals: compute u (else the second array has shape (M, 0)).
        :return: shapes (M, N) and (M, N) (or (M, 0)).
        """
        pts = as_points(points, "points", self.input_dim)
        k = np.empty((pts.shape[0], self._n))
        u = np.empty((pts.shape[0], self._n if cardinals else 0))
        for row, x in enumerate(pts):
            if cardinals:
                self._fill(x, k[row], u[row])
            else:
                k[row] = self.kernel_vector(x)
        return k, u

    def kernel_vector_and_cardinal_into(
        self, x: ArrayLike, k_out: FloatArray, u_out: FloatArray
    ) -> float:
        """Hot path: write k(x) and u(x) into preallocated arrays; return P_s(x)^2.

        Compiled; costs O(sum n_d^2) for the axes plus about 2 N multiplications per vector,
        with no allocation of N-vectors. The returned P_s^2 = a (1 - prod_d q_d) comes from
        the per-axis q_d = k_d^T K_d^{-1} k_d = ||L_d^{-1} k_d||^2 (Newton form, as
        :meth:`power_function`; no N-length dot product), clipped to [0, k(0)].
        :meth:`power_sq_from` (k0 - k^T u from the N-vectors) agrees with it to about
        eps sum_d cond_2(K_d) k(0).

        :param x: point of shape (D,).
        :param k_out: float64 array of shape (N,), C-contiguous and writeable.
        :param u_out: the same for u(x) (distinct from ``k_out``).
        :return: P_s(x)^2.
        :raises ValueError: on a wrong point or output array.
        """
        for name, out in (("k_out", k_out), ("u_out", u_out)):
            if not (
                isinstance(out, np.ndarray)
                and out.dtype == np.float64
                and out.shape == (self._n,)
                and out.flags.c_contiguous
                and out.flags.writeable
            ):
                raise ValueError(
                    f"{name} must be a writeable C-contiguous float64 array of shape "
                    f"({self._n},), got "
                    + (
                        f"{out.dtype} array of shape {out.shape}"
                        if isinstance(out, np.ndarray)
                        else type(out).__name__
                    )
                )
        if np.may_share_memory(k_out, u_out):
            raise ValueError("k_out and u_out must not share memory")
        return self._fill(x, k_out, u_out)

    def kernel_matrix(self, points: ArrayLike) -> FloatArray:
        """[k(x_m, xi_i)]_{m i} for many points: row m is :meth:`kernel_vector` of point m.

        :param points: points (M, D).
        :return: shape (M, N) (M N memory: chunk large M).
        """
        pts = as_points(points, "points", self.input_dim)
        out = np.empty((pts.shape[0], self._n))
        for row, x in enumerate(pts):
            self._fill(x, out[row], self._empty)
        return out

    # -- power function ---------------------------------------------------------------------

    def _power_sq_many(self, scaled: FloatArray) -> FloatArray:
        """P_s^2 at scaled points: a (1 - prod_d ||L_d^{-1} k_d||^2), O(M sum n_d^2).

        1 - prod_d q_d is evaluated as -expm1(sum_d log q_d), accurate where P_s is small.

        :param scaled: points in scaled coordinates (M, D).
        :return: shape (M,), in [0, k(0)].
        """
        log_q = np.zeros(scaled.shape[0])
        vanishes = np.zeros(scaled.shape[0], dtype=bool)
        for axis, (points, factor) in enumerate(zip(self._axes_scaled, self._factors, strict=True)):
            k_axis = _factor(np.abs(np.subtract.outer(points, scaled[:, axis])))  # (n_d, M)
            v = solve_triangular(factor, k_axis, lower=True, check_finite=False)
            q = np.einsum("ij,ij->j", v, v)
            positive = q > 0.0
            vanishes |= ~positive
            log_q[positive] += np.log(q[positive])
        out = -np.expm1(log_q)
        out[vanishes] = 1.0
        out *= self._k0
        return np.clip(out, 0.0, self._k0)

    def power_function(self, x: ArrayLike) -> float:
        """Scalar power function P_s(x) = sqrt(k(0) - k^T Ks_j^{-1} k), O(sum n_d^2).

        Per axis the Newton-basis form ||L_d^{-1} k_d||^2 is used, and their product through
        -expm1(sum log), which is accurate for small P_s; tiny negative round-off is clipped.

        :param x: point of shape (D,).
        :return: P_s(x) in [0, sqrt(k(0))].
        """
        return math.sqrt(float(self._power_sq_many(self._point(x)[np.newaxis, :])[0]))

    def power_function_many(self, points: ArrayLike, chunk_size: int = 2048) -> FloatArray:
        """P_s at many points, vectorised, O(M sum n_d^2) (no N-vector is formed).

        :param points: points (M, D).
        :param chunk_size: points per batch of 1-D triangular solves (bounds memory to
            max_d n_d * chunk_size).
        :return: shape (M,).
        """
        pts = as_points(points, "points", self.input_dim)
        chunk = _count("chunk_size", chunk_size)
        scaled = pts / self._divisors
        out = np.empty(pts.shape[0])
        for start in range(0, pts.shape[0], chunk):
            out[start : start + chunk] = self._power_sq_many(scaled[start : start + chunk])
        return np.sqrt(out)

    # -- functions in H_N -------------------------------------------------------------------

    def _along_axes(self, values: FloatArray, apply: Any) -> FloatArray:
        """Apply a 1-D operator along every grid axis of an (N, m) array.

        :param values: (N, m), rows in centre order.
        :param apply: callable (axis, X of shape (n_d, columns)) -> same shape.
        :return: (N, m).
        """
        tensor = values.reshape(*self._counts, values.shape[1])
        for axis in range(self.input_dim):
            moved = np.moveaxis(tensor, axis, 0)
            shape = moved.shape
            result = apply(axis, moved.reshape(shape[0], -1))
            tensor = np.moveaxis(result.reshape(shape), 0, axis)
        return np.ascontiguousarray(tensor).reshape(self._n, values.shape[1])

    def interpolate(self, values: ArrayLike) -> FloatArray:
        """Coefficients A* = Ks_j^{-1} F Bk^{-1} of the interpolant Pi_N f.

        Ks_j^{-1} = a^{-1} kron_d (K_d + jitter I)^{-1} is applied as one Cholesky solve along
        each axis, O(N m sum n_d).

        :param values: F, shape (N, m), rows f(xi_i)^T in centre order.
        :return: A*, shape (N, m); then :meth:`evaluate` (A*, x) = F^T u(x).
        """
        f_values = self._coefficients(values, "values")
        factors = self._factors
        solved = self._along_axes(
            f_values, lambda axis, block: cho_solve((factors[axis], True), block)
        )
        solved /= self._k0
        return cho_solve((self._kernel.output_cholesky, True), solved.T).T

    def rkhs_norm_sq(self, coefficients: ArrayLike) -> float:
        """||f_hat||_H^2 = alpha^T (Ks (x) Bk) alpha = trace(Bk A^T Ks A), O(N m sum n_d).

        Ks A = a (kron_d K_d) A is applied along each axis with the jitter-free K_d, i.e. this
        is the true native-space norm.

        :param coefficients: A, shape (N, m).
        :return: the squared norm (>= 0).
        """
        a_matrix = self._coefficients(coefficients, "coefficients")
        grams = self._grams
        ks_a = self._along_axes(a_matrix, lambda axis, block: grams[axis] @ block)
        ks_a *= self._k0
        value = float(np.sum((a_matrix @ self._kernel.output_matrix) * ks_a))
        return max(value, 0.0)

    def _dense_check(self, side: int, what: str) -> None:
        """Refuse dense matrices larger than :data:`DENSE_LIMIT`.

        :param side: side length of the requested matrix.
        :param what: its description.
        :raises ValueError: if ``side`` > DENSE_LIMIT.
        """
        if side > DENSE_LIMIT:
            raise ValueError(
                f"{what} would be a dense {side} x {side} matrix "
                f"({8 * float(side) ** 2 / 1e9:.3g} GB); it is built only for sides up to "
                f"DENSE_LIMIT = {DENSE_LIMIT} (counts {self._counts}, N = {self._n})"
            )

    def scalar_gram(self, include_jitter: bool = True) -> FloatArray:
        """Dense scalar Gram (tests and diagnostics; N <= DENSE_LIMIT).

        :param include_jitter: True for a kron_d (K_d + jitter I), the matrix the basis
            inverts; False for the jitter-free Ks = a kron_d K_d.
        :return: shape (N, N), centre order.
        :raises ValueError: if N > DENSE_LIMIT.
        """
        self._dense_check(self._n, "scalar_gram")
        out = np.array([[self._k0]])
        for gram in self._grams:
            if include_jitter:
                gram = gram + self._jitter * np.eye(gram.shape[0])
            out = np.kron(out, gram)
        return out

    def explicit_gram(self) -> FloatArray:
        """G = np.kron(Ks_j, Bk) of eq. (28) with the jittered Gram (m N <= DENSE_LIMIT).

        :return: shape (m N, m N), centre-major.
        :raises ValueError: if m N > DENSE_LIMIT.
        """
        self._dense_check(self._n * self.output_dim, "explicit_gram")
        return np.kron(self.scalar_gram(), self._kernel.output_matrix)


def _readonly(array: np.ndarray) -> np.ndarray:
    """Mark an array read-only and return it.

    :param array: the array.
    :return: the same array.
    """
    array.flags.writeable = False
    return array


def _mesh(axes: Sequence[FloatArray]) -> FloatArray:
    """The tensor grid of per-axis points, last axis fastest (as ``grid_centers``).

    :param axes: per-axis 1-D arrays.
    :return: array (prod n_d, D).
    """
    mesh = np.meshgrid(*axes, indexing="ij")
    return np.stack([m.reshape(-1) for m in mesh], axis=1)
