"""Dead-zone lower bounds (16) and the ultimate bound on ||e|| (paper sec III; docs/controller.md,
"Dead zone and ultimate bound").

* :func:`dead_zone_lower_bound`: the right-hand side of (16), ``2 ||PB|| C / lambda_min(Q)``;
* :func:`ultimate_bound`: the constant C of Corollary 1 from the power function over a sample
  set (a priori, with the class radius R) and from a comparison element f_N* of H_N (empirical:
  the interpolant Pi_N f of a callable f, or the least-squares fit of samples of f), the dead
  zones (16) they imply and the resulting ultimate bounds, as an :class:`UltimateBound`.

:meth:`MRACPolicy.dead_zone_lower_bound` and :meth:`MRACPolicy.ultimate_bound` are these
functions applied to a policy's design and basis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from controllers.basis import KernelBasisLike, kernel_expansion
from controllers.mrac.settings import MAX_LEAST_SQUARES_CENTERS

__all__ = ["UltimateBound", "dead_zone_lower_bound", "ultimate_bound"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class UltimateBound:
    """Dead-zone lower bounds (16) and the ultimate bound on ||e|| (paper sec III;
    docs/controller.md, "Dead zone and ultimate bound").

    :param pb_norm: ||P B||_2.
    :param lambda_min_q: lambda_min(Q).
    :param level_set_factor: sqrt(lambda_max(P) / lambda_min(P)) (docs/controller.md, "Dead zone and
        ultimate bound").
    :param n_samples: number of sample points used for the suprema.
    :param sup_power_function: max over the samples of the scalar power function P_s.
    :param sup_operator_power_function: sqrt(lambda_max(Bk)) * sup P_s (Corollary 1).
    :param rkhs_norm_bound: R of the uncertainty class B_R (None if not given).
    :param c_apriori: C = R sqrt(lambda_max(Bk)) sup P_s of Corollary 1 (None without R).
    :param dead_zone_apriori: 2 ||PB|| C / lambda_min(Q) from c_apriori (16).
    :param c_empirical: max over the samples of ||f(x) - f_N*(x)|| (None without f samples).
    :param comparison: how f_N* was built: ``"interpolant"`` (Pi_N f, from a callable f) or
        ``"least-squares"`` (fit of the samples in H_N; any fixed element of H_N is a valid
        comparison element in the proof of Prop. 1, docs/controller.md, "Interpolant and comparison
        element"), or None.
    :param comparison_rkhs_norm: ||f_N*||_H (a lower bound for ||f||_H if f_N* = Pi_N f).
    :param dead_zone_empirical: 2 ||PB|| c_empirical / lambda_min(Q) (16).
    :param dead_zone: the controller's dead zone.
    :param ultimate_bound_apriori: max(dead_zone, dead_zone_apriori) * level_set_factor.
    :param ultimate_bound_empirical: max(dead_zone, dead_zone_empirical) * level_set_factor.
    """

    pb_norm: float
    lambda_min_q: float
    level_set_factor: float
    n_samples: int
    sup_power_function: float
    sup_operator_power_function: float
    rkhs_norm_bound: float | None
    c_apriori: float | None
    dead_zone_apriori: float | None
    c_empirical: float | None
    comparison: str | None
    comparison_rkhs_norm: float | None
    dead_zone_empirical: float | None
    dead_zone: float
    ultimate_bound_apriori: float | None
    ultimate_bound_empirical: float | None


def dead_zone_lower_bound(pb: Array, q: Array, c: float) -> float:
    """Right-hand side of (16), 2 ||PB|| C / lambda_min(Q).

    :param pb: P B (6, 3).
    :param q: Q of the Lyapunov equation (13).
    :param c: the constant C (>= 0).
    """
    if not c >= 0.0:
        raise ValueError(f"c must be >= 0, got {c!r}")
    return 2.0 * float(np.linalg.norm(pb, 2)) * c / float(np.min(np.linalg.eigvalsh(q)))


def ultimate_bound(
    basis: KernelBasisLike,
    p: Array,
    pb: Array,
    q: Array,
    dead_zone: float,
    samples: ArrayLike,
    f_samples: Any = None,
    rkhs_norm_bound: float | None = None,
    ridge: float = 1e-8,
) -> UltimateBound:
    """Dead-zone lower bounds (16) over a sample set Omega and the resulting ultimate bounds.

    Where this departs from the paper. Proposition 1 assumes a dead zone satisfying (16),
    ``eps >= 2 ||PB|| C / lambda_min(Q)`` with ``C = sup_Omega ||E_x(f - Pi_N f)||``, and states
    (17): ``||e(t)|| <= eps`` for t >= T, the error ultimately inside the dead-zone ball
    (Corollary 1: C = R sup_Omega sqrt(||K(x, x) - K_N(x, x)||) for the class B_R). The proof
    shows only that the Lyapunov function (18), ``V = e^T P e + gamma_f^-1 ||f_tilde||_H^2 +
    tr(Kx~^T M_x^-1 Kx~) + tr(Kr~^T M_r^-1 Kr~)``, does not increase while ``||e|| >= eps``
    ((20), (21)). A function that decreases outside a ball does not make the ball invariant:
    its level sets in e are the ellipsoids ``e^T P e = c``, so at the edge of the ball e can move
    outwards along a direction in which e^T P e falls while ||e|| grows. What the argument gives
    is the smallest sub-level set containing the ball (Khalil, *Nonlinear Systems*, Thm 4.18:
    the ultimate bound alpha_1^-1(alpha_2(mu))). With ``lambda_min(P) ||e||^2 <= e^T P e <=
    lambda_max(P) ||e||^2`` that set is ``{e^T P e <= lambda_max(P) eps^2}``, whose largest ||e||
    is ``sqrt(lambda_max(P) / lambda_min(P)) eps``. The ``ultimate_bound_*`` fields therefore
    report ``max(dead_zone, (16)) * level_set_factor``, the factor 3.83 for the default design
    (eig(P) from 0.365 to 5.37): the bound the Lyapunov argument supports, conservative (it
    covers the worst direction of e) and equal to (17) only when P = c I. Like (17) it assumes
    that the parameter part of V does not grow (frozen inside the dead zone, bounded by the
    projection and the gain box). It is sufficient, not a prediction of the measured ||e||.

    :param basis: the space H_N of the controller.
    :param p: P of the Lyapunov equation (13); ``pb`` = P B; ``q`` = Q.
    :param dead_zone: the controller's dead zone.
    :param samples: (M, 9) kernel inputs standing for the set Omega of Prop. 1.
    :param f_samples: the true f, either a callable ``f(z (M, 9)) -> (M, 3)`` (then
        f_N* = Pi_N f, the interpolant at the centres) or an (M, 3) array of f at the
        samples (then f_N* is the ridge-regularised least-squares fit in H_N, solved by its
        normal equations ``K^T K + ridge k(0) Ks``: accurate for the dense kernels, about 1 %
        for the tensor-product kernel, whose Gram is far worse conditioned; the exact
        sample-space fit of scripts/sweep_centers.py serves there); or None.
    :param rkhs_norm_bound: R of the class B_R for Corollary 1 (None: no a-priori bound).
    :param ridge: ridge parameter (relative to k(0)) of the least-squares comparison.
    """
    pts = np.atleast_2d(np.asarray(samples, dtype=float))
    if pts.ndim != 2 or pts.shape[1] != 9 or not np.all(np.isfinite(pts)):
        raise ValueError(f"samples must be finite with shape (M, 9), got {np.shape(samples)}")
    pb_norm = float(np.linalg.norm(pb, 2))
    lam_q = float(np.min(np.linalg.eigvalsh(q)))
    eig_p = np.linalg.eigvalsh(p)
    factor = math.sqrt(eig_p[-1] / eig_p[0])
    sup_p = float(np.max(basis.power_function_many(pts)))
    sup_op = math.sqrt(basis.kernel.lambda_max) * sup_p
    radius = None if rkhs_norm_bound is None else float(rkhs_norm_bound)
    c_apriori = None if radius is None else radius * sup_op
    c_emp, comparison, comp_norm = _empirical_c(basis, pts, f_samples, ridge)
    dz = dead_zone
    dz_a = None if c_apriori is None else dead_zone_lower_bound(pb, q, c_apriori)
    dz_e = None if c_emp is None else dead_zone_lower_bound(pb, q, c_emp)
    return UltimateBound(
        pb_norm=pb_norm,
        lambda_min_q=lam_q,
        level_set_factor=factor,
        n_samples=int(pts.shape[0]),
        sup_power_function=sup_p,
        sup_operator_power_function=sup_op,
        rkhs_norm_bound=radius,
        c_apriori=c_apriori,
        dead_zone_apriori=dz_a,
        c_empirical=c_emp,
        comparison=comparison,
        comparison_rkhs_norm=comp_norm,
        dead_zone_empirical=dz_e,
        dead_zone=dz,
        ultimate_bound_apriori=None if dz_a is None else max(dz, dz_a) * factor,
        ultimate_bound_empirical=None if dz_e is None else max(dz, dz_e) * factor,
    )


def _empirical_c(
    basis: KernelBasisLike, pts: Array, f_samples: Any, ridge: float
) -> tuple[float | None, str | None, float | None]:
    """C = max over the samples of ||f - f_N*|| for the comparison element f_N* of H_N.

    :return: (C, how f_N* was built, ||f_N*||_H), or three None without ``f_samples``.
    """
    if f_samples is None:
        return None, None, None
    bk = basis.kernel.output_matrix
    if callable(f_samples):
        values_c = np.asarray(f_samples(basis.centers), dtype=float)
        values_s = np.asarray(f_samples(pts), dtype=float)
        coef = basis.interpolate(values_c)
        comparison = "interpolant"
    else:
        values_s = np.asarray(f_samples, dtype=float)
        if values_s.shape != (pts.shape[0], 3):
            raise ValueError(f"f_samples must have shape ({pts.shape[0]}, 3), got {values_s.shape}")
        n = basis.n_centers
        if n > MAX_LEAST_SQUARES_CENTERS:
            raise ValueError(
                f"the least-squares comparison (f_samples an array) solves an N x N system: "
                f"it is limited to N <= {MAX_LEAST_SQUARES_CENTERS}, the basis has N = {n}; "
                f"pass f_samples as a callable (the interpolant Pi_N f, O(N) memory)"
            )
        kmat = basis.kernel_matrix(pts)  # (M, N)
        k0 = basis.kernel.scalar.diag_value
        gram = kmat.T @ kmat + ridge * k0 * basis.kernel_matrix(basis.centers)  # + ridge Ks
        coef = np.linalg.solve(gram, kmat.T @ values_s) @ np.linalg.inv(bk)
        comparison = "least-squares"
    fit = kernel_expansion(basis, pts, coef) @ bk
    c_emp = float(np.max(np.linalg.norm(values_s - fit, axis=1)))
    return c_emp, comparison, math.sqrt(basis.rkhs_norm_sq(coef))
