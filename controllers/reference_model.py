"""Reference model (7), Lyapunov matrix (13), matching conditions (14) and their discretisation.

Everything here is a pure function of the design model ``(A, B)`` of the paper's form (27),
``x_dot = A x + B (delta + f)`` with ``x = [phi, theta, psi, phi_dot, theta_dot, psi_dot]`` and
``delta = [delta_roll, delta_e, delta_r]`` in rad, and of the reference-model design choices.

The reference model (7), ``x_r_dot = A_r x_r + B_r r``, is one second-order system per attitude
axis, ``phi_r_ddot = -2 zeta w phi_r_dot - w^2 (phi_r - phi_cmd)``, so that

    A_r = [[0, I], [-diag(w^2), -diag(2 zeta w)]],   B_r = [[0], [diag(w^2)]].

Choice of the natural frequencies (``natural_frequency_for_fin_authority``). With the ideal gains
of the matching conditions (14) the control law (8) is, per axis,
``delta = (w^2 (r - phi) - 2 zeta w phi_dot) / b``; at the instant of a command step of size
``dr`` it asks for ``w^2 dr / |b|`` rad of fin, which is the peak of the reference model's
acceleration ``w^2 dr`` divided by the fin effectiveness ``|b|``. Keeping that below a fraction
``usable_fraction`` of the fin limit leaves the rest of the +-20 deg for cancelling the
uncertainty f (restoring, Munk and buoyancy moments):

    w^2 * dr <= usable_fraction * |b| * fin_limit.

The paper's commands alternate between +-5 deg (pitch) and +-10 deg (yaw), so a command step is
``dr`` = 10 deg in pitch and 20 deg in yaw (twice the amplitude); roll is regulated to zero and
sized for a 10 deg step. With the VT 690 design B (b = -1.04, 0.527, -0.539 1/s^2 per rad) and
``usable_fraction = 0.4`` this gives w = (0.91, 0.65, 0.46) rad/s, i.e. fin demands of
(8, 8, 8) deg at the step, and 10-90 % rise times of about 3.3, 4.6 and 6.4 s (zeta = 0.9).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "DEFAULT_COMMAND_STEP_RAD",
    "DiscreteReferenceModel",
    "MatchingError",
    "ReferenceModel",
    "discretise",
    "discretise_reference_model",
    "ideal_gains",
    "lyapunov_matrix",
    "natural_frequency_for_fin_authority",
    "second_order_reference_model",
]

Array = NDArray[np.float64]

#: Command step sizes (rad) the default reference model is sized for: roll 10 deg, pitch 10 deg
#: (+-5 deg alternation of paper sec IV-C), yaw 20 deg (+-10 deg alternation).
DEFAULT_COMMAND_STEP_RAD = (np.deg2rad(10.0), np.deg2rad(10.0), np.deg2rad(20.0))


class MatchingError(ValueError):
    """The design model cannot match the reference model: (14) has no exact solution."""


@dataclass(frozen=True)
class ReferenceModel:
    """Continuous reference model (7), ``x_r_dot = A_r x_r + B_r r``.

    :param a_r: (n, n) Hurwitz state matrix A_r.
    :param b_r: (n, l) input matrix B_r.
    :param natural_frequency: (3,) rad/s, per-axis natural frequencies (roll, pitch, yaw).
    :param damping_ratio: (3,) per-axis damping ratios.
    """

    a_r: Array
    b_r: Array
    natural_frequency: Array
    damping_ratio: Array


@dataclass(frozen=True)
class DiscreteReferenceModel:
    """Exact ZOH discretisation of (7) with an extra (hedging) input over one control period.

    ``x_r[k+1] = a_d x_r[k] + b_d_r r[k] + b_d_hedge (u_applied[k] - u_cmd[k])``, exact when
    ``r`` and the hedge are held constant over the period ``dt``.

    :param dt: s, control period.
    :param a_d: (n, n) ``expm(A_r dt)``.
    :param b_d_r: (n, l) ``int_0^dt expm(A_r s) ds B_r``.
    :param b_d_hedge: (n, m) ``int_0^dt expm(A_r s) ds B`` (pseudo-control hedging input).
    """

    dt: float
    a_d: Array
    b_d_r: Array
    b_d_hedge: Array


def _as_positive_triplet(value: ArrayLike, name: str) -> Array:
    arr = np.broadcast_to(np.asarray(value, dtype=float), (3,)).copy()
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0.0):
        raise ValueError(f"{name} must be positive and finite (scalar or 3 values), got {value!r}")
    return arr


def natural_frequency_for_fin_authority(
    control_effectiveness: ArrayLike,
    fin_limit_rad: float,
    command_step_rad: ArrayLike = DEFAULT_COMMAND_STEP_RAD,
    usable_fraction: float = 0.4,
) -> Array:
    """Largest natural frequencies whose command steps need at most a fraction of the fins.

    ``w_i = sqrt(usable_fraction * |b_i| * fin_limit / dr_i)``, from ``w^2 dr <= f |b| limit``
    (see the module docstring).

    :param control_effectiveness: (3,) 1/s^2 per rad, the diagonal ``b`` of the design B.
    :param fin_limit_rad: rad, fin deflection limit (> 0).
    :param command_step_rad: (3,) rad, command step per axis the design is sized for.
    :param usable_fraction: fraction of the fin limit a step may use, in (0, 1].
    :return: (3,) rad/s.
    """
    b = np.abs(np.broadcast_to(np.asarray(control_effectiveness, dtype=float), (3,)))
    if not np.all(np.isfinite(b)) or np.any(b <= 0.0):
        raise ValueError(
            f"control_effectiveness must be nonzero and finite, got {control_effectiveness!r}"
        )
    if not (np.isfinite(fin_limit_rad) and fin_limit_rad > 0.0):
        raise ValueError(f"fin_limit_rad must be positive, got {fin_limit_rad!r}")
    if not 0.0 < usable_fraction <= 1.0:
        raise ValueError(f"usable_fraction must be in (0, 1], got {usable_fraction!r}")
    step = _as_positive_triplet(command_step_rad, "command_step_rad")
    return np.sqrt(usable_fraction * b * fin_limit_rad / step)


def second_order_reference_model(
    natural_frequency: ArrayLike, damping_ratio: ArrayLike = 0.9
) -> ReferenceModel:
    """Per-axis second-order reference model (7) for (roll, pitch, yaw).

    ``x_r = [phi_r, theta_r, psi_r, phi_r_dot, theta_r_dot, psi_r_dot]``, ``r`` = commanded
    (roll, pitch, yaw); unit DC gain from each command to its angle.

    :param natural_frequency: rad/s, scalar or (3,), > 0.
    :param damping_ratio: scalar or (3,), > 0 (0.9: under 0.2 % overshoot).
    """
    w = _as_positive_triplet(natural_frequency, "natural_frequency")
    zeta = _as_positive_triplet(damping_ratio, "damping_ratio")
    a_r = np.zeros((6, 6))
    a_r[:3, 3:] = np.eye(3)
    a_r[3:, :3] = -np.diag(w**2)
    a_r[3:, 3:] = -np.diag(2.0 * zeta * w)
    b_r = np.zeros((6, 3))
    b_r[3:, :] = np.diag(w**2)
    return ReferenceModel(a_r=a_r, b_r=b_r, natural_frequency=w, damping_ratio=zeta)


def discretise(a: ArrayLike, inputs: ArrayLike, dt: float) -> tuple[Array, Array]:
    """Exact ZOH discretisation by Van Loan's block exponential (computed once).

    ``expm([[A, B], [0, 0]] dt) = [[expm(A dt), int_0^dt expm(A s) ds B], [0, I]]``.

    :param a: (n, n) continuous state matrix.
    :param inputs: (n, p) continuous input matrix (several inputs stacked column-wise).
    :param dt: s, sampling period (> 0).
    :return: ``(a_d, b_d)`` of shapes (n, n) and (n, p).
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(inputs, dtype=float)
    if not (np.isfinite(dt) and dt > 0.0):
        raise ValueError(f"dt must be positive, got {dt!r}")
    n, p = a.shape[0], b.shape[1]
    block = np.zeros((n + p, n + p))
    block[:n, :n] = a
    block[:n, n:] = b
    phi = scipy.linalg.expm(block * dt)
    return phi[:n, :n], phi[:n, n:]


def discretise_reference_model(
    model: ReferenceModel, b_design: ArrayLike, dt: float
) -> DiscreteReferenceModel:
    """Discretise (7) and its hedging input ``B (u_applied - u_cmd)`` over one control period.

    :param model: continuous reference model.
    :param b_design: (n, m) design input matrix B of (27).
    :param dt: s, control period.
    """
    b_design = np.asarray(b_design, dtype=float)
    l_inputs = model.b_r.shape[1]
    a_d, b_d = discretise(model.a_r, np.hstack([model.b_r, b_design]), dt)
    return DiscreteReferenceModel(
        dt=float(dt), a_d=a_d, b_d_r=b_d[:, :l_inputs], b_d_hedge=b_d[:, l_inputs:]
    )


def lyapunov_matrix(a_r: ArrayLike, q: ArrayLike, rtol: float = 1e-8) -> Array:
    """Solve the algebraic Lyapunov equation (13), ``A_r^T P + P A_r = -Q``.

    scipy solves ``A X + X A^H = Q``, so it is called with ``(A_r^T, -Q)``. The residual
    ``||A_r^T P + P A_r + Q||_F`` is checked against ``rtol * ||Q||_F``.

    :param a_r: (n, n) Hurwitz matrix.
    :param q: (n, n) symmetric positive definite Q.
    :param rtol: relative residual tolerance.
    :return: (n, n) symmetric positive definite P.
    """
    a_r = np.asarray(a_r, dtype=float)
    q = np.asarray(q, dtype=float)
    if np.max(np.linalg.eigvals(a_r).real) >= 0.0:
        raise ValueError("a_r must be Hurwitz (all eigenvalues with negative real part)")
    if not np.allclose(q, q.T) or np.min(np.linalg.eigvalsh(q)) <= 0.0:
        raise ValueError("q must be symmetric positive definite")
    p = scipy.linalg.solve_continuous_lyapunov(a_r.T, -q)
    p = 0.5 * (p + p.T)
    residual = np.linalg.norm(a_r.T @ p + p @ a_r + q)
    if residual > rtol * np.linalg.norm(q):
        raise ValueError(
            f"Lyapunov residual ||A_r^T P + P A_r + Q|| = {residual:.3e} exceeds "
            f"{rtol:.1e} * ||Q|| (ill-conditioned A_r?)"
        )
    if np.min(np.linalg.eigvalsh(p)) <= 0.0:
        raise ValueError("Lyapunov solution P is not positive definite")
    return p


def ideal_gains(
    a: ArrayLike, b: ArrayLike, a_r: ArrayLike, b_r: ArrayLike, rtol: float = 1e-9
) -> tuple[Array, Array]:
    """Ideal gains from the matching conditions (14): ``A + B Kx^T = A_r``, ``B Kr^T = B_r``.

    ``Kx^T = B^+ (A_r - A)`` and ``Kr^T = B^+ B_r`` (least squares); the residuals of (14) are
    then checked, so a design model that cannot match the reference model is an error.

    :param a: (n, n) design A.
    :param b: (n, m) design B (full column rank).
    :param a_r: (n, n) reference A_r.
    :param b_r: (n, l) reference B_r.
    :param rtol: relative residual tolerance.
    :return: ``(Kx, Kr)`` of shapes (n, m) and (l, m).
    :raises MatchingError: if (14) is not satisfied to ``rtol``.
    """
    a, b, a_r, b_r = (np.asarray(m, dtype=float) for m in (a, b, a_r, b_r))
    if np.linalg.matrix_rank(b) < b.shape[1]:
        raise MatchingError(f"design B (shape {b.shape}) must have full column rank")
    b_pinv = np.linalg.pinv(b)
    kx = (b_pinv @ (a_r - a)).T
    kr = (b_pinv @ b_r).T
    res_x = np.linalg.norm(a + b @ kx.T - a_r)
    res_r = np.linalg.norm(b @ kr.T - b_r)
    scale = max(np.linalg.norm(a_r), np.linalg.norm(b_r), 1.0)
    if res_x > rtol * scale or res_r > rtol * scale:
        raise MatchingError(
            "the design model cannot match the reference model (14): "
            f"||A + B Kx^T - A_r|| = {res_x:.3e}, ||B Kr^T - B_r|| = {res_r:.3e} "
            f"(tolerance {rtol * scale:.1e}); A_r - A and B_r must lie in the range of B"
        )
    return kx, kr
