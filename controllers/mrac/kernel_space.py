"""The kernel space H_N a policy's settings describe: its centres and its basis.

* :func:`basis_for`: the basis of ``RKHSMRAC.from_env``: the grid of the settings' box with the
  ``grid_counts`` layout, P-greedy among candidates, or given centres; a dense
  :class:`controllers.centers.KernelBasis` for the radial kernels (N <= :data:`MAX_CENTERS`),
  a :class:`controllers.product_basis.TensorProductBasis` for ``kernel="product"``
  (a full tensor grid, N <= :data:`MAX_PRODUCT_CENTERS`);
* :func:`build_basis`: the basis on given centres (N, 9), e.g. those of a saved policy;
* :func:`centers_for`: the centres of the dense kernels.

Both bases use the same box, input scaling, length scale, amplitude and Bk of the settings and
are used by the policy only through :mod:`controllers.basis`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from controllers.basis import KernelBasisLike
from controllers.centers import KernelBasis, grid_centers, grid_counts, p_greedy
from controllers.kernels import ScalarKernel, SeparableKernel
from controllers.mrac.settings import (
    KERNEL_FAMILIES,
    MAX_CENTERS,
    MAX_PRODUCT_CENTERS,
    PRODUCT_KERNEL,
    MRACSettings,
)
from controllers.product_basis import ProductMatern52, ProductSeparableKernel, TensorProductBasis

__all__ = ["basis_for", "build_basis", "centers_for", "scalar_kernel"]

Array = NDArray[np.float64]


def scalar_kernel(settings: MRACSettings) -> ScalarKernel | ProductMatern52:
    """The scalar kernel k of the settings (family, amplitude, length scale, box scaling)."""
    family = (
        ProductMatern52 if settings.kernel == PRODUCT_KERNEL else KERNEL_FAMILIES[settings.kernel]
    )
    return family(
        amplitude=settings.amplitude,
        length_scale=settings.length_scale,
        input_scale=settings.input_scale(),
    )


def _operator_kernel(settings: MRACSettings) -> SeparableKernel | ProductSeparableKernel:
    """``K = k Bk`` of the settings."""
    bk = np.array(settings.output_matrix)
    if settings.kernel == PRODUCT_KERNEL:
        return ProductSeparableKernel(scalar=scalar_kernel(settings), output_matrix=bk)
    return SeparableKernel(scalar=scalar_kernel(settings), output_matrix=bk)


def build_basis(settings: MRACSettings, centres: ArrayLike) -> KernelBasisLike:
    """The basis of H_N on ``centres`` (N, 9) for the kernel ``K = k Bk`` of the settings.

    For ``kernel="product"`` the centres must be a full tensor grid in ``grid_centers`` order
    (as :func:`basis_for` and a saved policy give them).

    :raises controllers.centers.IllConditionedGramError: Ks (or an axis factor) too
        ill-conditioned.
    :raises ValueError: centres that do not fit the kernel.
    """
    kernel = _operator_kernel(settings)
    if isinstance(kernel, ProductSeparableKernel):
        n = np.shape(centres)[0] if np.ndim(centres) == 2 else 0
        if not 1 <= n <= MAX_PRODUCT_CENTERS:
            raise ValueError(
                f"centers array must have shape (N, 9) with 1 <= N <= {MAX_PRODUCT_CENTERS} "
                f"for kernel='product', got {np.shape(centres)}"
            )
        return TensorProductBasis.from_centers(
            kernel, centres, jitter=settings.jitter, max_condition=settings.max_condition
        )
    return KernelBasis(
        kernel, centres, jitter=settings.jitter, max_condition=settings.max_condition
    )


def basis_for(
    settings: MRACSettings, kernel_centers: Any, n_centers: Any, candidates: ArrayLike | None
) -> KernelBasisLike:
    """The basis of ``RKHSMRAC.from_env`` (arguments as :func:`centers_for`).

    :raises ValueError: naming the argument that is out of range or does not fit the kernel.
    """
    if settings.kernel != PRODUCT_KERNEL:
        return build_basis(settings, centers_for(settings, kernel_centers, n_centers, candidates))
    if isinstance(kernel_centers, str):
        if kernel_centers != "grid":
            raise ValueError(
                f"centers={kernel_centers!r} is not available with kernel='product', whose "
                f"centres form a full tensor grid: use centers='grid' or an (N, 9) tensor grid"
            )
        _check_n_centers(n_centers, MAX_PRODUCT_CENTERS, _product_memory)
        low, high = settings.box()
        return TensorProductBasis.from_box(
            low,
            high,
            grid_counts(n_centers, settings.dims_priority),
            amplitude=settings.amplitude,
            length_scale=settings.length_scale,
            input_scale=settings.input_scale(),
            output_matrix=np.array(settings.output_matrix),
            jitter=settings.jitter,
            max_condition=settings.max_condition,
        )
    return build_basis(settings, np.asarray(kernel_centers, dtype=float))


def _check_n_centers(n_centers: Any, limit: int, why: Any) -> None:
    """Raise ValueError unless ``n_centers`` is an int in [1, limit]; ``why(n)`` explains."""
    if isinstance(n_centers, bool) or not isinstance(n_centers, (int, np.integer)):
        raise ValueError(f"n_centers must be an int, got {n_centers!r}")
    if not 1 <= n_centers <= limit:
        raise ValueError(f"n_centers must be in [1, {limit}] ({why(n_centers)}), got {n_centers!r}")


def _dense_memory(n: int) -> str:
    return (
        f"the Gram matrix and its inverse take 16 N^2 bytes: {16 * float(n) ** 2 / 1e9:.3g} GB "
        f"here; kernel='product' allows up to {MAX_PRODUCT_CENTERS} centres on a tensor grid"
    )


def _product_memory(n: int) -> str:
    return (
        f"kernel='product': a state holds 3 N coefficients per env, "
        f"{24 * float(n) / 1e6:.3g} MB here"
    )


def centers_for(
    settings: MRACSettings, kernel_centers: Any, n_centers: int, candidates: ArrayLike | None
) -> Array:
    """Centres (N, 9) in kernel-input units of the dense kernels.

    :param settings: the settings (box, layout priority, kernel for P-greedy).
    :param kernel_centers: ``"grid"``, ``"p-greedy"`` or an (N, 9) array.
    :param n_centers: N for ``"grid"`` and ``"p-greedy"``.
    :param candidates: (M, 9) candidates of P-greedy.
    :raises ValueError: naming the argument that is out of range.
    """
    low, high = settings.box()
    if isinstance(kernel_centers, str):
        _check_n_centers(n_centers, MAX_CENTERS, _dense_memory)
        if kernel_centers == "grid":
            return grid_centers(low, high, grid_counts(n_centers, settings.dims_priority))
        if kernel_centers == "p-greedy":
            if candidates is None:
                raise ValueError("centers='p-greedy' needs candidates (M, 9) in kernel-input units")
            scalar = scalar_kernel(settings)
            cand = np.asarray(candidates, dtype=float)
            index, _ = p_greedy(scalar, cand, n_centers)
            return cand[index]
        raise ValueError(
            f"centers must be 'grid', 'p-greedy' or an (N, 9) array, got {kernel_centers!r}"
        )
    arr = np.asarray(kernel_centers, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 9 or not 1 <= arr.shape[0] <= MAX_CENTERS:
        raise ValueError(
            f"centers array must have shape (N, 9) with 1 <= N <= {MAX_CENTERS}, got {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise ValueError("centers array must be finite")
    return arr
