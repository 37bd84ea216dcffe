"""The kernel space H_N a policy's settings describe: its centres and its basis.

* :func:`centres_for`: the centres of ``RKHSMRAC.from_env`` (the grid of the settings' box with
  the ``grid_counts`` layout, P-greedy among candidates, or given points), with the size limit
  :data:`MAX_CENTRES` of the dense basis;
* :func:`build_basis`: the basis (:mod:`controllers.basis`) on given centres, with the kernel
  of the settings (family, amplitude, length scale, input scaling of the box, Bk).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from controllers.basis import KernelBasisLike
from controllers.centers import KernelBasis, grid_centers, grid_counts, p_greedy
from controllers.kernels import ScalarKernel, SeparableKernel
from controllers.mrac.settings import KERNEL_FAMILIES, MAX_CENTRES, MRACSettings

__all__ = ["build_basis", "centres_for", "scalar_kernel"]

Array = NDArray[np.float64]


def scalar_kernel(settings: MRACSettings) -> ScalarKernel:
    """The radial scalar kernel k of the settings (family, amplitude, length scale, box scaling)."""
    return KERNEL_FAMILIES[settings.kernel](
        amplitude=settings.amplitude,
        length_scale=settings.length_scale,
        input_scale=settings.input_scale(),
    )


def build_basis(settings: MRACSettings, centres: ArrayLike) -> KernelBasisLike:
    """The basis of H_N on ``centres`` (N, 9) for the kernel ``K = k Bk`` of the settings.

    :raises controllers.centers.IllConditionedGramError: Ks too ill-conditioned.
    """
    kernel = SeparableKernel(
        scalar=scalar_kernel(settings), output_matrix=np.array(settings.output_matrix)
    )
    return KernelBasis(
        kernel, centres, jitter=settings.jitter, max_condition=settings.max_condition
    )


def centres_for(
    settings: MRACSettings, kernel_centres: Any, n_centers: int, candidates: ArrayLike | None
) -> Array:
    """Centres (N, 9) in kernel-input units for ``RKHSMRAC.from_env``.

    :param settings: the settings (box, layout priority, kernel for P-greedy).
    :param kernel_centres: ``"grid"``, ``"p-greedy"`` or an (N, 9) array.
    :param n_centers: N for ``"grid"`` and ``"p-greedy"``.
    :param candidates: (M, 9) candidates of P-greedy.
    :raises ValueError: naming the argument that is out of range.
    """
    low, high = settings.box()
    if isinstance(kernel_centres, str):
        if isinstance(n_centers, bool) or not isinstance(n_centers, (int, np.integer)):
            raise ValueError(f"n_centers must be an int, got {n_centers!r}")
        if not 1 <= n_centers <= MAX_CENTRES:
            raise ValueError(
                f"n_centers must be in [1, {MAX_CENTRES}] (the Gram matrix and its inverse take "
                f"16 N^2 bytes: {16 * float(n_centers) ** 2 / 1e9:.3g} GB here), got {n_centers!r}"
            )
        if kernel_centres == "grid":
            return grid_centers(low, high, grid_counts(n_centers, settings.dims_priority))
        if kernel_centres == "p-greedy":
            if candidates is None:
                raise ValueError("centers='p-greedy' needs candidates (M, 9) in kernel-input units")
            scalar = scalar_kernel(settings)
            cand = np.asarray(candidates, dtype=float)
            index, _ = p_greedy(scalar, cand, n_centers)
            return cand[index]
        raise ValueError(
            f"centers must be 'grid', 'p-greedy' or an (N, 9) array, got {kernel_centres!r}"
        )
    arr = np.asarray(kernel_centres, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 9 or not 1 <= arr.shape[0] <= MAX_CENTRES:
        raise ValueError(
            f"centers array must have shape (N, 9) with 1 <= N <= {MAX_CENTRES}, got {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise ValueError("centers array must be finite")
    return arr
