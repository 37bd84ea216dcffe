"""The control step of :class:`controllers.mrac.MRACPolicy`, compiled (numba): the one source of
the law.

:func:`kernel_input` and :func:`step_one` are one control step of one env: the heading
unwrapping, the control law (8), the env's saturation pipeline (with the fin rate limit, when
known) and the hedge, the exact reference-model step, the dead zone, the Kx, Kr step (10),
(11) with the box, and the coefficient step (28) with the RKHS-norm projection and the hard
backstop. The kernel vector k(z) and the cardinal vector u(z) come from the policy's basis
(:mod:`controllers.basis`) between the two calls. A batch runs the same two functions env
after env (:func:`kernel_inputs`, :func:`step_batch`), as the physics steps its block of one,
so a batch of n gives bit for bit the results of n single-env steps.

The small constant matrices of a policy are packed into one float vector
(:func:`pack_constants`, offsets ``_O_*``) so that a call passes few arguments. No fastmath.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["kernel_input", "kernel_inputs", "pack_constants", "step_batch", "step_one"]

_TWO_PI = 2.0 * math.pi
#: |observation| entries up to this bound cannot make the validation sum overflow.
_FAST_OBS_BOUND = 1e300

# scalar parameters (indices into the constant vector)
_P_DEAD_ZONE = 0
_P_LIMIT = 1
_P_INV_LIMIT = 2
_P_HEDGE = 3
_P_FREEZE = 4
_P_ADAPT_GAINS = 5
_P_GAIN_BOX = 6
_P_COEF_RATE = 7
_P_HAS_BOUND = 8
_P_BOUND = 9
_P_PROJ_EPS = 10
_P_HAS_KERNEL = 11
# matrices, row-major
_O_PBT = 12  # (3, 6) B^T P
_O_BK = _O_PBT + 18  # (3, 3) Bk
_O_REF = _O_BK + 9  # (6, 12) [A_d, B_d_r, B_d_hedge]
_O_RATE = _O_REF + 72  # (9,) gain rates M dt
_O_LO = _O_RATE + 9  # (9, 3) gain box, lower
_O_HI = _O_LO + 27  # (9, 3) gain box, upper
_P_GAIN_LEAK = _O_HI + 27  # sigma dt of the sigma-modification of (10), (11)
_P_COEF_KEEP = _P_GAIN_LEAK + 1  # 1 - sigma dt, the leakage factor of A in (28)
_O_IDEAL = _P_COEF_KEEP + 1  # (9, 3) the gains the leakage pulls towards (ideal gains (14))
_P_RATE_STEP = _O_IDEAL + 27  # largest step of a normalised virtual command per period; 0: off
_P_HEADING_BOUND = _P_RATE_STEP + 1  # |psi - psi_cmd| beyond which (10), (11) relax instead
_P_HEADING_RELAX = _P_HEADING_BOUND + 1  # sigma_h dt of that relaxation
_N_CONSTANTS = _P_HEADING_RELAX + 1

#: Codes returned by :func:`kernel_input`.
INSIDE_DEAD_ZONE = 1
OUTSIDE_DEAD_ZONE = 2
#: Bits of the code returned by :func:`step_one`.
ADAPTED = 1
GAINS_UPDATED = 2
COEFFICIENTS_UPDATED = 4
#: set when an output (action, signals, new gains or coefficients) is not finite
NON_FINITE = 8


def pack_constants(
    dead_zone: float,
    fin_limit: float,
    hedge: bool,
    freeze: bool,
    coef_rate: float,
    norm_bound: float | None,
    proj_eps: float,
    has_kernel: bool,
    pbt: np.ndarray,
    bk: np.ndarray | None,
    ref_matrix: np.ndarray,
    gain_rate: np.ndarray | None,
    gain_lo: np.ndarray | None,
    gain_hi: np.ndarray | None,
    gain_leak: float = 0.0,
    coef_keep: float = 1.0,
    ideal_gains: np.ndarray | None = None,
    rate_step: float | None = None,
    heading_bound: float = math.inf,
    heading_relax: float = 0.0,
) -> np.ndarray:
    """The constant vector :func:`step_one` reads (read-only float64).

    :param rate_step: the fin rate limit as the largest change of a physical fin
        (normalised by the fin limit) per control step, > 0, or None for no rate limit (then
        :func:`step_one` reads only the 12 first ``gather`` indices; with it, 15).
    :param heading_bound: rad; on steps whose heading error |psi - psi_cmd| exceeds it, the
        gain laws (10), (11) do not integrate their gradient but relax Kx, Kr towards the ideal
        gains (inf: never).
    :param heading_relax: sigma_h dt of that relaxation.
    """
    out = np.zeros(_N_CONSTANTS)
    out[_P_DEAD_ZONE] = dead_zone
    out[_P_LIMIT] = fin_limit
    out[_P_INV_LIMIT] = 1.0 / fin_limit
    out[_P_HEDGE] = float(hedge)
    out[_P_FREEZE] = float(freeze)
    out[_P_ADAPT_GAINS] = float(gain_rate is not None)
    out[_P_GAIN_BOX] = float(gain_lo is not None)
    out[_P_COEF_RATE] = coef_rate
    out[_P_HAS_BOUND] = float(norm_bound is not None)
    out[_P_BOUND] = 0.0 if norm_bound is None else norm_bound
    out[_P_PROJ_EPS] = proj_eps
    out[_P_HAS_KERNEL] = float(has_kernel)
    out[_O_PBT:_O_BK] = np.asarray(pbt, dtype=float).reshape(-1)
    if bk is not None:
        out[_O_BK:_O_REF] = np.asarray(bk, dtype=float).reshape(-1)
    out[_O_REF:_O_RATE] = np.asarray(ref_matrix, dtype=float).reshape(-1)
    if gain_rate is not None:
        out[_O_RATE:_O_LO] = np.asarray(gain_rate, dtype=float).reshape(-1)
    if gain_lo is not None and gain_hi is not None:
        out[_O_LO:_O_HI] = np.asarray(gain_lo, dtype=float).reshape(-1)
        out[_O_HI:_P_GAIN_LEAK] = np.asarray(gain_hi, dtype=float).reshape(-1)
    out[_P_GAIN_LEAK] = gain_leak
    out[_P_COEF_KEEP] = coef_keep
    if ideal_gains is not None:
        out[_O_IDEAL:_P_RATE_STEP] = np.asarray(ideal_gains, dtype=float).reshape(-1)
    if rate_step is not None:
        if not (math.isfinite(rate_step) and rate_step > 0.0):
            raise ValueError(f"rate_step must be None or finite and > 0, got {rate_step!r}")
        out[_P_RATE_STEP] = rate_step
    out[_P_HEADING_BOUND] = heading_bound
    out[_P_HEADING_RELAX] = heading_relax
    out.flags.writeable = False
    return out


@njit(cache=True)
def _wrap(angle):
    return (angle + math.pi) % _TWO_PI - math.pi


@njit(cache=True)
def _heading_frame(obs, gather, signals):
    """(unwrapped heading, unwrapped command, reference heading) of this step.

    The observed heading and command are unwrapped by accumulating wrapped differences
    (:mod:`controllers.mrac`, Heading frame). The command, and the reference model's heading,
    are then kept within +-pi of the vehicle's: one that runs further ahead (turns commanded
    faster than the vehicle makes them) moves by whole turns to the same heading, the short
    way round, so the heading error never exceeds pi. Nothing changes while both are within
    pi of the vehicle, as in every ordinary manoeuvre.
    """
    origin = signals[0, 6]
    yaw = signals[0, 7]
    cmd = signals[0, 8]
    yaw += _wrap(obs[gather[2]] - origin - yaw)
    cmd += _wrap(obs[gather[8]] - origin - cmd)
    if abs(yaw - cmd) > math.pi:
        cmd = yaw - _wrap(yaw - cmd)
    ref = signals[0, 2]
    if abs(yaw - ref) > math.pi:
        ref = yaw - _wrap(yaw - ref)
    return yaw, cmd, ref


@njit(cache=True)
def _clip_unit(value):
    return -1.0 if value < -1.0 else (1.0 if value > 1.0 else value)


@njit(cache=True)
def _clamp(value, lo, hi):
    return lo if value < lo else (hi if value > hi else value)


@njit(cache=True)
def kernel_input(obs, gather, signals, consts, z, check):
    """Kernel input z (9,) of one observation, and whether e is outside the dead zone.

    With ``check``, only entries with ``|x| <= 1e300`` are accepted (so that the finiteness
    test of the observation sum cannot fail); otherwise the caller validates with numpy.

    :param obs: (n_obs,) observation.
    :param gather: (12,) indices of [x(6), r(3), u, v, w].
    :param signals: (1, 10) signals of the state.
    :param consts: packed constants (:func:`pack_constants`).
    :param z: (9,) output.
    :param check: apply the fast checks (False: obs is already validated).
    :return: 0 if the fast checks fail (z not written), else OUTSIDE_DEAD_ZONE or
        INSIDE_DEAD_ZONE (``||e|| >= dead_zone`` or not).
    """
    if check:
        for j in range(obs.shape[0]):
            if not abs(obs[j]) <= _FAST_OBS_BOUND:
                return 0
    yaw, cmd, ref = _heading_frame(obs, gather, signals)
    z[0] = obs[gather[0]]
    z[1] = obs[gather[1]]
    z[2] = _wrap(yaw - cmd)  # kernel input: wrapped (module docstring, Kernel input)
    z[3] = obs[gather[3]]
    z[4] = obs[gather[4]]
    z[5] = obs[gather[5]]
    z[6] = obs[gather[9]]
    z[7] = obs[gather[10]]
    z[8] = obs[gather[11]]
    ee = 0.0
    for i in range(6):
        ei = z[i] - (ref if i == 2 else signals[0, i])  # (9), e = x - x_r
        if i == 2:
            ei += cmd
        ee += ei * ei
    return OUTSIDE_DEAD_ZONE if math.sqrt(ee) >= consts[_P_DEAD_ZONE] else INSIDE_DEAD_ZONE


@njit(cache=True)
def step_one(
    obs,
    gather,
    signals,
    counters,
    gains,
    coef_t,
    kvec,
    card,
    outside,
    consts,
    action,
    new_signals,
    new_counters,
    new_gains,
    new_coef,
):
    """One control step of one env (the law (8), (10)-(12), (28); module docstring).

    The coefficient step is one Euler step of (28), ``A' = gamma_f u(z) w^T``, with the
    RKHS-norm projection. S is propagated exactly (docs/controller.md, "RKHS norm and
    projection"): with ``dA = c u w^T`` and ``c = gamma_f dt``,
    ``<f_hat, df_hat>_H = c w^T f_hat(z) = c (Bk w)^T (A^T k)`` and
    ``||df_hat||_H^2 = c^2 (k^T u) (w^T Bk w)``.

    With the fin rate limit (``rate_step`` of :func:`pack_constants`), the hedge models the
    servo: each clipped physical fin is clamped to within ``rate_step`` of the fin mixed from
    the previous applied virtual commands (observation, ``gather[12:15]``), and the applied
    command is reconstructed from those fins, as the env reconstructs it. The action itself is
    not changed (the env's servo does the limiting), so the controller loses no authority; the
    reference model is hedged with what the servo will apply, so the adaptation does not wind
    up on the rate limit. The position-limit flag of "freeze" is unchanged, and a step where
    the rate limit binds also freezes.

    :param obs: (n_obs,) observation (validated).
    :param gather: (12,) indices of [x(6), r(3), u, v, w]; (15,) with the previous applied
        (roll, elevator, rudder) appended when the rate limit is on.
    :param signals: (1, 10), counters (1, 2), gains (1, 9, 3), coef_t (1, 3, N): the state.
    :param kvec: (N,) k(z) (unused without the kernel term).
    :param card: (N,) u(z) = Ks^{-1} k(z) (used only if outside and the coefficients adapt).
    :param outside: the code of :func:`kernel_input` (dead-zone test on ||e||).
    :param consts: packed constants (:func:`pack_constants`).
    :param action: (3,) float32, output.
    :param new_signals: (1, 10), new_counters (1, 2) int64: outputs.
    :param new_gains: (1, 9, 3), output, written iff the code has GAINS_UPDATED.
    :param new_coef: (1, 3, N), output, written iff the code has COEFFICIENTS_UPDATED.
    :return: code with the bits ADAPTED, GAINS_UPDATED and COEFFICIENTS_UPDATED.
    """
    origin = signals[0, 6]
    norm_sq = signals[0, 9]
    xs = np.empty(9)  # regressor [x; r]
    e = np.empty(6)  # (9)
    yaw, cmd, ref, r0, r1 = _measure(obs, gather, signals, xs, e)
    # beyond the heading bound the gain laws' sampled-data loop (gain ~ M_x x_psi^2) is past
    # its limit, and in saturation the gradient makes Kx rattle the rudder between its limits
    beyond = abs(xs[2]) > consts[_P_HEADING_BOUND]
    u_cmd = np.zeros(3)
    ka = np.zeros(3)
    _control_law(xs, gains, coef_t, kvec, consts, u_cmd, ka)
    h0, h1, h2, saturated, rate_limited = _action_pipeline(u_cmd, obs, gather, consts, action)
    _reference_step(signals, ref, r0, r1, cmd, h0, h1, h2, consts, new_signals)
    # ---- dead zone and adaptation
    adapt = outside == OUTSIDE_DEAD_ZONE and not (
        (saturated or rate_limited) and consts[_P_FREEZE] != 0.0
    )
    code = 0
    if adapt:
        code |= ADAPTED
        w = np.empty(3)  # B^T P e
        for j in range(3):
            acc = 0.0
            for i in range(6):
                acc += consts[_O_PBT + 6 * j + i] * e[i]
            w[j] = acc
        if consts[_P_ADAPT_GAINS] != 0.0:
            code |= GAINS_UPDATED
            _gain_laws(xs, w, gains, beyond, consts, new_gains)
        if consts[_P_COEF_RATE] > 0.0:
            code |= COEFFICIENTS_UPDATED
            norm_sq = _coefficient_law(w, ka, coef_t, kvec, card, norm_sq, consts, new_coef)
    new_signals[0, 6] = origin
    new_signals[0, 7] = yaw
    new_signals[0, 8] = cmd
    new_signals[0, 9] = norm_sq
    new_counters[0, 0] = counters[0, 0] + 1
    new_counters[0, 1] = counters[0, 1] + (1 if adapt else 0)
    if not _all_finite(action, new_signals[0], new_gains, new_coef, code):
        code |= NON_FINITE
    return code


# The parts of step_one, one per equation; inlined into it by numba (inline="always"), so the
# compiled step is one function, as before the split, with the same operations in the same order.
@njit(cache=True, inline="always")
def _measure(obs, gather, signals, xs, e):
    """The heading frame (module docstring of controllers.mrac), the regressor ``xs`` = [x; r]
    of (8) with the heading entry relative to the command, and the error (9) ``e`` = x - x_r.

    :return: (unwrapped heading, unwrapped command, reference heading, roll and pitch commands)
    """
    yaw, cmd, ref = _heading_frame(obs, gather, signals)
    for i in range(9):
        xs[i] = obs[gather[i]]
    r0 = xs[6]
    r1 = xs[7]
    xs[2] = yaw - cmd
    xs[8] = 0.0
    for i in range(6):
        e[i] = xs[i] - (ref if i == 2 else signals[0, i])
    e[2] += cmd
    return yaw, cmd, ref, r0, r1


@njit(cache=True, inline="always")
def _control_law(xs, gains, coef_t, kvec, consts, u_cmd, ka):
    """The control law (8): ``u_cmd`` = Kx^T x + Kr^T r - f_hat(z), with ``ka`` = A^T k(z)
    (zero without the kernel term) and f_hat = Bk A^T k(z)."""
    for j in range(3):
        acc = 0.0
        for i in range(9):
            acc += xs[i] * gains[0, i, j]
        u_cmd[j] = acc
    if consts[_P_HAS_KERNEL] != 0.0:
        n = coef_t.shape[2]
        coef = coef_t[0]
        ka0 = 0.0
        ka1 = 0.0
        ka2 = 0.0
        for i in range(n):  # A^T k(z)
            k = kvec[i]
            ka0 += coef[0, i] * k
            ka1 += coef[1, i] * k
            ka2 += coef[2, i] * k
        ka[0] = ka0
        ka[1] = ka1
        ka[2] = ka2
        for j in range(3):
            fj = 0.0
            for i in range(3):
                fj += consts[_O_BK + 3 * j + i] * ka[i]
            u_cmd[j] -= fj  # - f_hat(z), f_hat = Bk A^T k(z)


@njit(cache=True, inline="always")
def _action_pipeline(u_cmd, obs, gather, consts, action):
    """The env's action pipeline: clip, (rate limit,) mix, clip the fins, and the hedge, the
    applied command reconstructed as the env does minus the commanded one. Writes the
    normalised ``action``.

    :return: (the hedge's three entries, saturated, rate-limited)
    """
    lim = consts[_P_LIMIT]
    inv_lim = consts[_P_INV_LIMIT]
    roll = _clip_unit(u_cmd[0] * inv_lim)
    elev = _clip_unit(u_cmd[1] * inv_lim)
    rud = _clip_unit(u_cmd[2] * inv_lim)
    top = _clip_unit(roll - rud)
    bottom = _clip_unit(roll + rud)
    port = _clip_unit(roll + elev)
    stbd = _clip_unit(roll - elev)
    h0 = 0.25 * lim * (top + bottom + port + stbd) - u_cmd[0]
    h1 = 0.5 * lim * (port - stbd) - u_cmd[1]
    h2 = 0.5 * lim * (bottom - top) - u_cmd[2]
    tol = 1e-12 * lim
    saturated = not (-tol < h0 < tol and -tol < h1 < tol and -tol < h2 < tol)
    rate_step = consts[_P_RATE_STEP]
    rate_limited = False
    if rate_step > 0.0:  # the servo: each physical fin within rate_step of where it was
        p_roll = obs[gather[12]]
        p_elev = obs[gather[13]]
        p_rud = obs[gather[14]]
        top_r = _clamp(
            top, _clip_unit(p_roll - p_rud) - rate_step, _clip_unit(p_roll - p_rud) + rate_step
        )
        bottom_r = _clamp(
            bottom, _clip_unit(p_roll + p_rud) - rate_step, _clip_unit(p_roll + p_rud) + rate_step
        )
        port_r = _clamp(
            port, _clip_unit(p_roll + p_elev) - rate_step, _clip_unit(p_roll + p_elev) + rate_step
        )
        stbd_r = _clamp(
            stbd, _clip_unit(p_roll - p_elev) - rate_step, _clip_unit(p_roll - p_elev) + rate_step
        )
        rate_limited = top_r != top or bottom_r != bottom or port_r != port or stbd_r != stbd
        if rate_limited:  # the hedge: what the servo will apply, reconstructed as the env does
            h0 = 0.25 * lim * (top_r + bottom_r + port_r + stbd_r) - u_cmd[0]
            h1 = 0.5 * lim * (port_r - stbd_r) - u_cmd[1]
            h2 = 0.5 * lim * (bottom_r - top_r) - u_cmd[2]
    if consts[_P_HEDGE] == 0.0:
        h0 = 0.0
        h1 = 0.0
        h2 = 0.0
    action[0] = roll
    action[1] = elev
    action[2] = rud
    return h0, h1, h2, saturated, rate_limited


@njit(cache=True, inline="always")
def _reference_step(signals, ref, r0, r1, cmd, h0, h1, h2, consts, new_signals):
    """The exact ZOH step of the reference model (7), driven by the command and the hedge."""
    ref_in = np.empty(12)
    for i in range(6):
        ref_in[i] = signals[0, i]
    ref_in[2] = ref
    ref_in[6] = r0
    ref_in[7] = r1
    ref_in[8] = cmd
    ref_in[9] = h0
    ref_in[10] = h1
    ref_in[11] = h2
    for k in range(6):
        acc = 0.0
        for i in range(12):
            acc += consts[_O_REF + 12 * k + i] * ref_in[i]
        new_signals[0, k] = acc


@njit(cache=True, inline="always")
def _gain_laws(xs, w, gains, beyond, consts, new_gains):
    """The gain laws (10), (11): one Euler step with ``w`` = B^T P e, the optional leakage
    towards the ideal gains (14) and the box projection; beyond the heading bound no gradient,
    only the relaxation."""
    box = consts[_P_GAIN_BOX] != 0.0
    leak = consts[_P_GAIN_LEAK]
    if beyond:  # no gradient: relax towards the ideal gains (14)
        leak = consts[_P_HEADING_RELAX]
    for i in range(9):
        step = 0.0 if beyond else consts[_O_RATE + i] * xs[i]
        for j in range(3):
            g = gains[0, i, j] - step * w[j]
            if leak != 0.0:  # sigma-modification towards the ideal gains
                g -= leak * (gains[0, i, j] - consts[_O_IDEAL + 3 * i + j])
            if box:
                lo = consts[_O_LO + 3 * i + j]
                hi = consts[_O_HI + 3 * i + j]
                g = lo if g < lo else g
                g = hi if g > hi else g
            new_gains[0, i, j] = g


@njit(cache=True, inline="always")
def _coefficient_law(w, ka, coef_t, kvec, card, norm_sq, consts, new_coef):
    """The coefficient law (12) in the Kronecker-reduced form of (28), one Euler step
    ``A^T += c w u(z)^T`` (c = gamma_f dt), with the RKHS-norm projection (Lavretsky-Gibson),
    the leakage and the hard backstop; S = ||f_hat||_H^2 propagated exactly.

    :return: the new S
    """
    c = consts[_P_COEF_RATE]
    n = coef_t.shape[2]
    coef = coef_t[0]
    w0 = w[0]
    w1 = w[1]
    w2 = w[2]
    b = consts[_O_BK : _O_BK + 9]
    bkw0 = b[0] * w0 + b[1] * w1 + b[2] * w2
    bkw1 = b[3] * w0 + b[4] * w1 + b[5] * w2
    bkw2 = b[6] * w0 + b[7] * w1 + b[8] * w2
    inner = c * (bkw0 * ka[0] + bkw1 * ka[1] + bkw2 * ka[2])  # c w^T f_hat(z)
    kc0 = 0.0
    kc1 = 0.0
    kc2 = 0.0
    kc3 = 0.0
    m = n - n % 4
    for i in range(0, m, 4):  # k^T u
        kc0 += kvec[i] * card[i]
        kc1 += kvec[i + 1] * card[i + 1]
        kc2 += kvec[i + 2] * card[i + 2]
        kc3 += kvec[i + 3] * card[i + 3]
    for i in range(m, n):
        kc0 += kvec[i] * card[i]
    kc = (kc0 + kc1) + (kc2 + kc3)
    step_sq = c * c * kc * (w0 * bkw0 + w1 * bkw1 + w2 * bkw2)
    keep = 1.0
    has_bound = consts[_P_HAS_BOUND] != 0.0
    bound = consts[_P_BOUND]
    eps = consts[_P_PROJ_EPS]
    if has_bound and norm_sq > 0.0 and inner > 0.0:  # Lavretsky-Gibson
        proj = ((1.0 + eps) * norm_sq - bound * bound) / (eps * bound * bound)
        if proj > 0.0:
            keep = 1.0 - min(proj, 1.0) * inner / norm_sq
    keep *= consts[_P_COEF_KEEP]  # sigma-modification: A <- (1 - sigma dt) A
    norm_sq = keep * keep * norm_sq + 2.0 * keep * inner + step_sq
    rescale = has_bound and norm_sq > bound * bound  # hard backstop
    scale = 1.0
    if rescale:
        scale = bound / math.sqrt(norm_sq)
        norm_sq = bound * bound
    norm_sq = max(norm_sq, 0.0)
    out = new_coef[0]
    for j in range(3):  # A^T += c w u^T
        cw = c * w[j]
        if keep == 1.0:
            if rescale:
                for i in range(n):
                    out[j, i] = (cw * card[i] + coef[j, i]) * scale
            else:
                for i in range(n):
                    out[j, i] = cw * card[i] + coef[j, i]
        else:
            if rescale:
                for i in range(n):
                    out[j, i] = (cw * card[i] + keep * coef[j, i]) * scale
            else:
                for i in range(n):
                    out[j, i] = cw * card[i] + keep * coef[j, i]
    return norm_sq


@njit(cache=True)
def _all_finite(action, signals, new_gains, new_coef, code):
    """Whether the action, the signals and the gains / coefficients written by this step are
    finite (a sum is finite only if every term is: one test per array in the common case)."""
    acc = 0.0
    for i in range(3):
        acc += action[i] * 0.0
    for i in range(signals.shape[0]):
        acc += signals[i] * 0.0
    if code & GAINS_UPDATED:
        for i in range(9):
            for j in range(3):
                acc += new_gains[0, i, j] * 0.0
    if code & COEFFICIENTS_UPDATED:
        # four independent sums: one chain of 3 N dependent additions would take longer than
        # the step that wrote the coefficients
        out = new_coef[0]
        n = out.shape[1]
        m = n - n % 4
        acc1 = acc2 = acc3 = 0.0
        for j in range(3):
            row = out[j]
            for i in range(0, m, 4):
                acc += row[i] * 0.0
                acc1 += row[i + 1] * 0.0
                acc2 += row[i + 2] * 0.0
                acc3 += row[i + 3] * 0.0
            for i in range(m, n):
                acc += row[i] * 0.0
        acc += (acc1 + acc2) + acc3
    return acc == 0.0


@njit(cache=True)
def kernel_inputs(obs, gather, signals, consts, z, codes):
    """:func:`kernel_input` for each env of a batch (observations already validated).

    :param obs: (n, n_obs) observations.
    :param gather: (12,) indices of [x(6), r(3), u, v, w].
    :param signals: (n, 10) signals of the state.
    :param consts: packed constants (:func:`pack_constants`).
    :param z: (n, 9) output, the kernel inputs.
    :param codes: (n,) int64 output, OUTSIDE_DEAD_ZONE or INSIDE_DEAD_ZONE per env.
    """
    for i in range(obs.shape[0]):
        codes[i] = kernel_input(obs[i], gather, signals[i : i + 1], consts, z[i], False)


@njit(cache=True)
def step_batch(
    obs,
    gather,
    signals,
    counters,
    gains,
    coef_t,
    kvecs,
    cards,
    outside,
    consts,
    action,
    new_signals,
    new_counters,
    new_gains,
    new_coef,
    codes,
):
    """:func:`step_one` for each env of a batch; returns the bitwise or of the env codes.

    The parameter outputs are either full ((n, 9, 3), (n, 3, N)) or empty (no env can
    adapt them); a full output gets the old row of every env whose step did not update it,
    so that it is the new state of the whole batch.

    :param obs: (n, n_obs) validated observations.
    :param signals: (n, 10), counters (n, 2), gains (n, 9, 3), coef_t (n, 3, N): the state.
    :param kvecs: (n, N) k(z) per env ((n, 0) without the kernel term).
    :param cards: (n, N) u(z) per env, read only for envs outside the dead zone ((n, 0) when
        no env needs it).
    :param outside: (n,) codes of :func:`kernel_inputs`.
    :param action: (n, 3) float32, new_signals (n, 10), new_counters (n, 2): outputs.
    :param new_gains: (n, 9, 3) or (0, 9, 3); new_coef: (n, 3, N) or (0, 3, N): outputs.
    :param codes: (n,) int64 output, the code of each env's step.
    """
    code = 0
    full_gains = new_gains.shape[0] != 0
    full_coef = new_coef.shape[0] != 0
    for i in range(obs.shape[0]):
        c = step_one(
            obs[i],
            gather,
            signals[i : i + 1],
            counters[i : i + 1],
            gains[i : i + 1],
            coef_t[i : i + 1],
            kvecs[i],
            cards[i],
            outside[i],
            consts,
            action[i],
            new_signals[i : i + 1],
            new_counters[i : i + 1],
            new_gains[i : i + 1],
            new_coef[i : i + 1],
        )
        if full_gains and not c & GAINS_UPDATED:
            new_gains[i] = gains[i]
        if full_coef and not c & COEFFICIENTS_UPDATED:
            new_coef[i] = coef_t[i]
        codes[i] = c
        code |= c
    return code
