"""Equations of motion of the 6-DOF torpedo AUV: the only place the physics lives.

Everything here is a pure function of arrays (compiled with numba; set ``NUMBA_DISABLE_JIT=1``
to run the same source as plain Python for debugging). It imports nothing from Gymnasium.

The right-hand side is written once, for a block of up to :data:`LANES` vehicles
(:func:`state_derivative_block`, :func:`rk4_block`), so that the compiler can vectorise it across
vehicles; the one-vehicle functions :func:`state_derivative` and :func:`rk4_advance` run it on a
block of one.

State vector (float64, length :data:`STATE_DIM`)::

    0-2   x, y, z          NED position of the CB, m (z down)
    3-6   q0, q1, q2, q3   unit quaternion body -> NED (scalar first); integrated instead of
                           Euler angles so that no attitude is singular
    7-12  u, v, w, p, q, r body velocities, m/s and rad/s
    13-16 fin angles       top, bottom, port, starboard, rad (physical fins)

Model (T&R eqs. 5.1-5.10 in Fossen's form; ``docs/vehicle.md``, "Kinetics")::

    (M_RB - M_A) nu_dot + C_RB(nu) nu + C_A,red(nu) nu + g(eta) = tau_damping + tau_fins + tau_thrust

with the constant mass matrix inverted once (it is passed in the parameter vector).
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import njit

from auv_env.dynamics.params import VehicleParams

#: numba inlines the lane bodies of a block of one (``inline="always"``) on the numba versions
#: where that compiles in seconds (checked: 0.68); older ones (0.58) spend tens of minutes
#: copying the inlined IR, so there the block of one calls the same body (the same operations,
#: the same numbers, a little slower).
_INLINE = (
    "always" if tuple(int(v) for v in numba.__version__.split(".")[:2]) >= (0, 68) else "never"
)

__all__ = [
    "STATE_DIM",
    "PARAM_DIM",
    "pack_params",
    "state_derivative",
    "rk4_advance",
    "LANES",
    "new_block",
    "pack_lane",
    "pack_lane_inputs",
    "unpack_lane",
    "state_derivative_block",
    "rk4_block",
    "euler_from_quaternion",
    "quaternion_from_euler",
    "euler_rates",
    "euler_accelerations",
    "virtual_from_physical",
    "make_state",
]

STATE_DIM = 17
# ---------------------------------------------------------------------------- parameter vector
# Layout of the float64 parameter vector consumed by the compiled code.
_PARAM_NAMES = (
    "mass",
    "Ixx",
    "Iyy",
    "Izz",
    "z_g",
    "g",
    "X_udot",
    "Y_vdot",
    "Y_rdot",
    "Z_wdot",
    "Z_qdot",
    "K_pdot",
    "M_wdot",
    "M_qdot",
    "N_vdot",
    "N_rdot",
    "X_vdot",
    "X_wdot",
    "X_qdot",
    "X_rdot",
    "X_wq",
    "X_qq2",
    "X_vr",
    "X_rr2",
    "Y_wp",
    "Y_pq",
    "Z_vp",
    "Z_rp",
    "M_vp",
    "M_rp",
    "N_wp",
    "N_pq",
    "X_uu",
    "X_vv",
    "X_uv",
    "X_ww",
    "X_uw",
    "X_qq",
    "X_uq",
    "X_rr",
    "X_ur",
    "Y_vv",
    "Y_uv",
    "Y_rr",
    "Y_ur",
    "Z_ww",
    "Z_uw",
    "Z_qq",
    "Z_uq",
    "K_pp",
    "K_up",
    "M_ww",
    "M_uw",
    "M_qq",
    "M_uq",
    "N_vv",
    "N_uv",
    "N_rr",
    "N_ur",
    "Y_uudr",
    "N_uudr",
    "Z_uude",
    "M_uude",
    "K_uudroll",
    "X_uudd",
    "rudder_sideslip_gain",
    "prop_torque_per_thrust",
)
(
    I_MASS,
    I_IXX,
    I_IYY,
    I_IZZ,
    I_ZG,
    I_G,
    I_XUD,
    I_YVD,
    I_YRD,
    I_ZWD,
    I_ZQD,
    I_KPD,
    I_MWD,
    I_MQD,
    I_NVD,
    I_NRD,
    I_XVD,
    I_XWD,
    I_XQD,
    I_XRD,
    I_XWQ,
    I_XQQ2,
    I_XVR,
    I_XRR2,
    I_YWP,
    I_YPQ,
    I_ZVP,
    I_ZRP,
    I_MVP,
    I_MRP,
    I_NWP,
    I_NPQ,
    I_XUU,
    I_XVV,
    I_XUV,
    I_XWW,
    I_XUW,
    I_XQQ,
    I_XUQ,
    I_XRR,
    I_XUR,
    I_YVV,
    I_YUV,
    I_YRR,
    I_YUR,
    I_ZWW,
    I_ZUW,
    I_ZQQ,
    I_ZUQ,
    I_KPP,
    I_KUP,
    I_MWW,
    I_MUW,
    I_MQQ,
    I_MUQ,
    I_NVV,
    I_NUV,
    I_NRR,
    I_NUR,
    I_YUUDR,
    I_NUUDR,
    I_ZUUDE,
    I_MUUDE,
    I_KUUDROLL,
    I_XUUDD,
    I_SIDESLIP,
    I_PROPTQ,
) = range(len(_PARAM_NAMES))
I_CORIOLIS = len(_PARAM_NAMES)  # 1.0: reduced C_A, 0.0: none
# actuator faults (auv_env.task.stressors), per physical fin (top, bottom, port, starboard):
I_FIN_EFF = I_CORIOLIS + 1  # 4 entries: factor of the fin's force and moment (1.0: intact)
I_STUCK = I_FIN_EFF + 4  # 4 entries: 1.0 if the fin is stuck, else 0.0
I_STUCK_ANGLE = I_STUCK + 4  # 4 entries: the angle a stuck fin is held at, rad
I_MINV = I_STUCK_ANGLE + 4  # 36 entries, row-major inverse mass matrix
PARAM_DIM = I_MINV + 36


def pack_params(params: VehicleParams) -> np.ndarray:
    """The flat float64 parameter vector of ``params`` for the compiled dynamics."""
    vec = np.empty(PARAM_DIM)
    for index, name in enumerate(_PARAM_NAMES):
        vec[index] = float(getattr(params, name))
    vec[I_CORIOLIS] = 1.0 if params.added_mass_coriolis == "reduced" else 0.0
    vec[I_FIN_EFF : I_FIN_EFF + 4] = 1.0  # intact fins
    vec[I_STUCK:I_MINV] = 0.0  # none stuck
    vec[I_MINV:] = np.linalg.inv(params.mass_matrix()).ravel()
    return vec


# ---------------------------------------------------------------------------- kinematics
@njit(cache=True)
def euler_from_quaternion(q0: float, q1: float, q2: float, q3: float) -> tuple:
    """zyx Euler angles (phi, theta, psi) of a unit quaternion; psi in [-pi, pi]."""
    r11 = 1.0 - 2.0 * (q2 * q2 + q3 * q3)
    r21 = 2.0 * (q1 * q2 + q3 * q0)
    r31 = 2.0 * (q1 * q3 - q2 * q0)
    r32 = 2.0 * (q2 * q3 + q1 * q0)
    r33 = 1.0 - 2.0 * (q1 * q1 + q2 * q2)
    s = min(1.0, max(-1.0, -r31))
    return math.atan2(r32, r33), math.asin(s), math.atan2(r21, r11)


@njit(cache=True)
def quaternion_from_euler(phi: float, theta: float, psi: float) -> tuple:
    """Unit quaternion (scalar first) of zyx Euler angles."""
    cp, sp = math.cos(0.5 * phi), math.sin(0.5 * phi)
    ct, st = math.cos(0.5 * theta), math.sin(0.5 * theta)
    cy, sy = math.cos(0.5 * psi), math.sin(0.5 * psi)
    return (
        cp * ct * cy + sp * st * sy,
        sp * ct * cy - cp * st * sy,
        cp * st * cy + sp * ct * sy,
        cp * ct * sy - sp * st * cy,
    )


@njit(cache=True)
def euler_rates(phi: float, theta: float, p: float, q: float, r: float) -> tuple:
    """Theta_dot = T(phi, theta) omega (``docs/vehicle.md``, "Kinematics").

    Needs |theta| < 90 deg.
    """
    sphi, cphi = math.sin(phi), math.cos(phi)
    ctheta = math.cos(theta)
    tmp = q * sphi + r * cphi
    return p + tmp * math.tan(theta), q * cphi - r * sphi, tmp / ctheta


@njit(cache=True)
def euler_accelerations(
    phi: float, theta: float, p: float, q: float, r: float, pdot: float, qdot: float, rdot: float
) -> tuple:
    """d/dt [T(phi, theta) omega] = T omega_dot + (dT/dphi phi_dot + dT/dtheta theta_dot) omega."""
    sphi, cphi = math.sin(phi), math.cos(phi)
    ttheta, ctheta = math.tan(theta), math.cos(theta)
    phid, thetad, _ = euler_rates(phi, theta, p, q, r)
    a = q * sphi + r * cphi  # appears in rows 1 and 3
    b = q * cphi - r * sphi  # d a / d phi
    adot = qdot * sphi + rdot * cphi
    sec2 = 1.0 / (ctheta * ctheta)
    phidd = pdot + adot * ttheta + b * phid * ttheta + a * sec2 * thetad
    thetadd = qdot * cphi - rdot * sphi - a * phid
    psidd = adot / ctheta + b * phid / ctheta + a * ttheta / ctheta * thetad
    return phidd, thetadd, psidd


@njit(cache=True)
def virtual_from_physical(top: float, bottom: float, port: float, starboard: float) -> tuple:
    """(roll, elevator, rudder) reconstructed from the four fins (T&R sec 3.5)."""
    rudder = 0.5 * (bottom - top)
    elevator = 0.5 * (port - starboard)
    roll = 0.25 * (top + bottom + port + starboard)
    return roll, elevator, rudder


# ---------------------------------------------------------------------------- lane blocks
# The right-hand side is evaluated for a block of up to LANES vehicles at once, stored as flat
# float64 arrays indexed ``row * LANES + lane`` (structure of arrays). With the row stride a
# compile-time constant and no call or branch in the loop over lanes, LLVM vectorises that loop
# (SIMD across vehicles). The operations are the same IEEE operations in the same order for every
# lane (no fast-math, no contraction), so a lane of a block is bitwise equal to a block of one:
# the single env and the batched env run this code, and their trajectories agree exactly.
LANES = 16
# rows of the per-lane input block ``aux``
A_BETA = 0  # buoyancy fraction beta
A_THRUST = 1  # propeller thrust, N
A_TAU = 2  # fin time constant, s
A_FIN = 3  # 4 rows: commanded physical fins, rad
A_SLIP = 7  # scratch: side-slip angle atan2(-v, u) of the state being differentiated
A_DECAY_HALF = 8  # scratch of rk4_block: exp(-dt / (2 tau)) of the fin lag
A_DECAY_FULL = 9  # scratch of rk4_block: exp(-dt / tau)
A_RATE = 10  # fin rate (slew) limit, rad/s (0: none)
A_STEP_HALF = 11  # scratch of rk4_block: largest fin move in half a substep, rate dt / 2
A_STEP_FULL = 12  # scratch of rk4_block: largest fin move in a substep, rate dt (inf: none)
A_SLOWED = 13  # output of rk4_block: 1.0 if the rate limit slowed a fin of the lane, else 0.0
AUX_ROWS = 14
_RK4_ROWS = 5 * STATE_DIM  # k1, k2, k3, k4 and the stage state


@njit(cache=True)
def new_block() -> tuple:
    """Uninitialised (state, params, aux, derivative, rk4 workspace) arrays for one block."""
    return (
        np.empty(STATE_DIM * LANES),
        np.empty(PARAM_DIM * LANES),
        np.empty(AUX_ROWS * LANES),
        np.empty(STATE_DIM * LANES),
        np.empty(_RK4_ROWS * LANES),
    )


@njit(cache=True)
def pack_lane(
    lane, s, pv, beta, thrust, fin_cmd, fin_time_constant, sb, pb, ab, fin_rate_limit=0.0
):
    """Copy one vehicle's state, parameters and inputs into lane ``lane`` of a block
    (``fin_rate_limit``: the fins' slew limit, rad/s; 0 for none, see :func:`rk4_block`)."""
    for i in range(PARAM_DIM):
        pb[i * LANES + lane] = pv[i]
    pack_lane_inputs(lane, s, beta, thrust, fin_cmd, fin_time_constant, sb, ab, fin_rate_limit)


@njit(cache=True)
def pack_lane_inputs(lane, s, beta, thrust, fin_cmd, fin_time_constant, sb, ab, fin_rate_limit=0.0):
    """:func:`pack_lane` without the parameters, for a block whose parameter rows already hold
    the vehicle's (the batched env keeps them packed between steps)."""
    for i in range(STATE_DIM):
        sb[i * LANES + lane] = s[i]
    ab[A_BETA * LANES + lane] = beta
    ab[A_THRUST * LANES + lane] = thrust
    ab[A_TAU * LANES + lane] = fin_time_constant
    ab[A_RATE * LANES + lane] = fin_rate_limit
    for k in range(4):
        ab[(A_FIN + k) * LANES + lane] = fin_cmd[k]


@njit(cache=True)
def unpack_lane(lane, block, out):
    """Copy lane ``lane`` of a (rows x LANES) block into ``out`` (rows,)."""
    for i in range(out.shape[0]):
        out[i] = block[i * LANES + lane]


# ---------------------------------------------------------------------------- kinetics
@njit(cache=True, error_model="numpy")
def state_derivative_block(sb, pb, ab, dsb, n):
    """Write d(state)/dt of lanes 0..n-1 of the block ``sb`` into ``dsb``.

    Kinematics and kinetics (T&R eqs. 5.1-5.10; ``docs/vehicle.md``, "Kinematics" and "Kinetics")::

        (M_RB - M_A) nu_dot + C_RB(nu) nu + C_A,red(nu) nu + g(eta) = tau_damping + tau_fins + tau_thrust

    solved with the inverse mass matrix of the parameter vector; first-order fin lag.

    A block of one (the single env) runs a copy compiled for n = 1, without the set-up of the
    vectorised lane loops: the same operations per lane, so the same numbers.
    """
    if n == 1:
        _state_derivative_lanes(sb, pb, ab, dsb, 1)
    else:
        _state_derivative_lanes(sb, pb, ab, dsb, n)


@njit(cache=True, error_model="numpy", inline=_INLINE)
def _state_derivative_lanes(sb, pb, ab, dsb, n):
    """The body of :func:`state_derivative_block` (inlined there, once for n = 1): per lane,
    the loads, then one helper per term of the equations of motion (each inlined into the lane
    loop, so that the loop has no call and vectorises), then the solve for nu_dot."""
    L = LANES
    # the only library call, kept out of the vectorised loop (the lanes are independent)
    for b in range(n):
        ab[A_SLIP * L + b] = math.atan2(-sb[8 * L + b], sb[7 * L + b])
    for b in range(n):
        q0, q1, q2, q3 = sb[3 * L + b], sb[4 * L + b], sb[5 * L + b], sb[6 * L + b]
        u, v, w = sb[7 * L + b], sb[8 * L + b], sb[9 * L + b]
        p, q, r = sb[10 * L + b], sb[11 * L + b], sb[12 * L + b]
        top, bottom, port, stbd = sb[13 * L + b], sb[14 * L + b], sb[15 * L + b], sb[16 * L + b]
        m, zg = pb[I_MASS * L + b], pb[I_ZG * L + b]
        ixx, iyy, izz = pb[I_IXX * L + b], pb[I_IYY * L + b], pb[I_IZZ * L + b]
        beta, thrust, tau = ab[A_BETA * L + b], ab[A_THRUST * L + b], ab[A_TAU * L + b]

        _kinematics(dsb, b, q0, q1, q2, q3, u, v, w, p, q, r)
        crb0, crb1, crb2, crb3, crb4, crb5 = _rigid_body_coriolis(
            m, zg, ixx, iyy, izz, u, v, w, p, q, r
        )
        ca0, ca1, ca2, ca3, ca4, ca5 = _added_mass_coriolis(pb, b, u, v, w, p, q, r)
        g0, g1, g2, g3, g4 = _restoring(pb, b, m, zg, beta, q0, q1, q2, q3)
        dx, dy, dz, dk, dm, dn = _damping(pb, b, u, v, w, p, q, r)
        tx, ty, tz, tk, tm, tn = _fin_and_thrust(pb, ab, b, u, thrust, top, bottom, port, stbd)

        # kinetics: nu_dot = M^-1 (tau - C nu - g)
        f0 = tx + dx - crb0 - ca0 - g0
        f1 = ty + dy - crb1 - ca1 - g1
        f2 = tz + dz - crb2 - ca2 - g2
        f3 = tk + dk - crb3 - ca3 - g3
        f4 = tm + dm - crb4 - ca4 - g4
        f5 = tn + dn - crb5 - ca5
        # six calls, not a loop over the rows: the lane loop must stay innermost to vectorise
        _solve_row(pb, dsb, b, 0, f0, f1, f2, f3, f4, f5)
        _solve_row(pb, dsb, b, 1, f0, f1, f2, f3, f4, f5)
        _solve_row(pb, dsb, b, 2, f0, f1, f2, f3, f4, f5)
        _solve_row(pb, dsb, b, 3, f0, f1, f2, f3, f4, f5)
        _solve_row(pb, dsb, b, 4, f0, f1, f2, f3, f4, f5)
        _solve_row(pb, dsb, b, 5, f0, f1, f2, f3, f4, f5)
        _fin_lag(ab, dsb, b, tau, top, bottom, port, stbd)


@njit(cache=True, error_model="numpy", inline=_INLINE)
def _kinematics(dsb, b, q0, q1, q2, q3, u, v, w, p, q, r):
    """Rows 0-6 of the derivative: position rate R(q) [u, v, w] (NED) and the quaternion rate
    q_dot = 1/2 q (x) [0, omega] (T&R eqs. 5.1-5.2)."""
    L = LANES
    dsb[0 * L + b] = (
        (1 - 2 * (q2 * q2 + q3 * q3)) * u
        + 2 * (q1 * q2 - q3 * q0) * v
        + 2 * (q1 * q3 + q2 * q0) * w
    )
    dsb[1 * L + b] = (
        2 * (q1 * q2 + q3 * q0) * u
        + (1 - 2 * (q1 * q1 + q3 * q3)) * v
        + 2 * (q2 * q3 - q1 * q0) * w
    )
    dsb[2 * L + b] = (
        2 * (q1 * q3 - q2 * q0) * u
        + 2 * (q2 * q3 + q1 * q0) * v
        + (1 - 2 * (q1 * q1 + q2 * q2)) * w
    )
    dsb[3 * L + b] = 0.5 * (-q1 * p - q2 * q - q3 * r)
    dsb[4 * L + b] = 0.5 * (q0 * p - q3 * q + q2 * r)
    dsb[5 * L + b] = 0.5 * (q3 * p + q0 * q - q1 * r)
    dsb[6 * L + b] = 0.5 * (-q2 * p + q1 * q + q0 * r)


@njit(cache=True, error_model="numpy", inline=_INLINE)
def _rigid_body_coriolis(m, zg, ixx, iyy, izz, u, v, w, p, q, r):
    """C_RB(nu) nu, origin at the centre of buoyancy, r_G = (0, 0, z_g) (T&R eq. 5.4)."""
    c1, c2, c3 = q * w - r * v, r * u - p * w, p * v - q * u  # nu2 x nu1
    return (
        m * (c1 + zg * p * r),
        m * (c2 + zg * q * r),
        m * (c3 - zg * (p * p + q * q)),
        (izz - iyy) * q * r - m * zg * c2,
        (ixx - izz) * r * p + m * zg * c1,
        (iyy - ixx) * p * q,
    )


@njit(cache=True, error_model="numpy", inline=_INLINE)
def _added_mass_coriolis(pb, b, u, v, w, p, q, r):
    """The reduced added-mass Coriolis C_A(nu) nu: Fossen's form with every u-product removed,
    since the VPMM 'star' coefficients already contain them (T&R sec 5.3); computed for every
    lane and selected (``I_CORIOLIS``), so that the lane loop has no branch."""
    L = LANES
    a1x = -(
        pb[I_XVD * L + b] * v
        + pb[I_XWD * L + b] * w
        + pb[I_XQD * L + b] * q
        + pb[I_XRD * L + b] * r
    )
    a1y = -(pb[I_YVD * L + b] * v + pb[I_YRD * L + b] * r)
    a1z = -(pb[I_ZWD * L + b] * w + pb[I_ZQD * L + b] * q)
    a2x = -pb[I_KPD * L + b] * p
    a2y = -(pb[I_MWD * L + b] * w + pb[I_MQD * L + b] * q)
    a2z = -(pb[I_NVD * L + b] * v + pb[I_NRD * L + b] * r)
    reduced = pb[I_CORIOLIS * L + b] > 0.5
    return (
        q * a1z - r * a1y if reduced else 0.0,
        r * a1x - p * a1z if reduced else 0.0,
        p * a1y - q * a1x if reduced else 0.0,
        v * a1z - w * a1y + q * a2z - r * a2y if reduced else 0.0,
        w * a1x + r * a2x - p * a2z if reduced else 0.0,
        -v * a1x + p * a2y - q * a2x if reduced else 0.0,
    )


@njit(cache=True, error_model="numpy", inline=_INLINE)
def _restoring(pb, b, m, zg, beta, q0, q1, q2, q3):
    """g(eta), the restoring forces and moments on the left-hand side (T&R eq. 5.5): the
    gravity direction in the body frame is the third row of R(q); B - W = beta W, the weight
    acts at r_G = (0, 0, z_g) and the buoyancy at the origin (no yaw moment)."""
    gx = 2.0 * (q1 * q3 - q2 * q0)
    gy = 2.0 * (q2 * q3 + q1 * q0)
    gz = 1.0 - 2.0 * (q1 * q1 + q2 * q2)
    weight = m * pb[I_G * LANES + b]
    net_up = beta * weight  # B - W, B = (1 + beta) W
    return net_up * gx, net_up * gy, net_up * gz, zg * weight * gy, -zg * weight * gx


@njit(cache=True, error_model="numpy", inline=_INLINE)
def _damping(pb, b, u, v, w, p, q, r):
    """Hydrodynamic damping and lift as generalised forces (T&R eq. 5.7 form)."""
    L = LANES
    au, av, aw, ap, aq, ar = abs(u), abs(v), abs(w), abs(p), abs(q), abs(r)
    dx = (
        pb[I_XUU * L + b] * u * au
        + pb[I_XVV * L + b] * v * av
        + pb[I_XUV * L + b] * u * v
        + pb[I_XWW * L + b] * w * aw
        + pb[I_XUW * L + b] * u * w
        + pb[I_XQQ * L + b] * q * aq
        + pb[I_XUQ * L + b] * u * q
        + pb[I_XRR * L + b] * r * ar
        + pb[I_XUR * L + b] * u * r
        + pb[I_XWQ * L + b] * w * q
        + pb[I_XQQ2 * L + b] * q * q
        + pb[I_XVR * L + b] * v * r
        + pb[I_XRR2 * L + b] * r * r
    )
    dy = (
        pb[I_YVV * L + b] * v * av
        + pb[I_YUV * L + b] * u * v
        + pb[I_YRR * L + b] * r * ar
        + pb[I_YUR * L + b] * u * r
        + pb[I_YWP * L + b] * w * p
        + pb[I_YPQ * L + b] * p * q
    )
    dz = (
        pb[I_ZWW * L + b] * w * aw
        + pb[I_ZUW * L + b] * u * w
        + pb[I_ZQQ * L + b] * q * aq
        + pb[I_ZUQ * L + b] * u * q
        + pb[I_ZVP * L + b] * v * p
        + pb[I_ZRP * L + b] * r * p
    )
    dk = pb[I_KPP * L + b] * p * ap + pb[I_KUP * L + b] * u * p
    dm = (
        pb[I_MWW * L + b] * w * aw
        + pb[I_MUW * L + b] * u * w
        + pb[I_MQQ * L + b] * q * aq
        + pb[I_MUQ * L + b] * u * q
        + pb[I_MVP * L + b] * v * p
        + pb[I_MRP * L + b] * r * p
    )
    dn = (
        pb[I_NVV * L + b] * v * av
        + pb[I_NUV * L + b] * u * v
        + pb[I_NRR * L + b] * r * ar
        + pb[I_NUR * L + b] * u * r
        + pb[I_NWP * L + b] * w * p
        + pb[I_NPQ * L + b] * p * q
    )
    return dx, dy, dz, dk, dm, dn


@njit(cache=True, error_model="numpy", inline=_INLINE)
def _fin_and_thrust(pb, ab, b, u, thrust, top, bottom, port, stbd):
    """Fin forces and moments (force = coeff * u|u| * delta, the virtual commands reconstructed
    from the four fins: :func:`virtual_from_physical` written out), with the [690-M] L384
    side-slip correction of the rudder, plus the propeller's thrust and torque. Each fin's lift
    and drag are scaled by its effectiveness (1.0: intact, an exact multiplication, so intact
    fins give the numbers of the model without it)."""
    L = LANES
    eff_top, eff_bottom = pb[I_FIN_EFF * L + b], pb[(I_FIN_EFF + 1) * L + b]
    e_top = eff_top * top
    e_bottom = eff_bottom * bottom
    e_port = pb[(I_FIN_EFF + 2) * L + b] * port
    e_stbd = pb[(I_FIN_EFF + 3) * L + b] * stbd
    d_rud = 0.5 * (e_bottom - e_top)
    d_elev = 0.5 * (e_port - e_stbd)
    d_roll = 0.25 * (e_top + e_bottom + e_port + e_stbd)
    # the side-slip part of the rudder fins' angle of attack, scaled by their effectiveness
    slip = pb[I_SIDESLIP * L + b] * ab[A_SLIP * L + b] * (0.5 * (eff_top + eff_bottom))
    d_rud_eff = d_rud - slip
    uu = u * abs(u)
    fin_sq = top * e_top + bottom * e_bottom + port * e_port + stbd * e_stbd
    return (
        thrust + 0.5 * pb[I_XUUDD * L + b] * uu * fin_sq,
        pb[I_YUUDR * L + b] * uu * d_rud_eff,
        pb[I_ZUUDE * L + b] * uu * d_elev,
        pb[I_KUUDROLL * L + b] * uu * d_roll + pb[I_PROPTQ * L + b] * thrust,
        pb[I_MUUDE * L + b] * uu * d_elev,
        pb[I_NUUDR * L + b] * uu * d_rud_eff,
    )


@njit(cache=True, error_model="numpy", inline=_INLINE)
def _solve_row(pb, dsb, b, row, f0, f1, f2, f3, f4, f5):
    """Row ``row`` (0-5) of nu_dot = M^-1 f into derivative row 7 + row: the inverse mass
    matrix of the parameter vector (row-major from ``I_MINV``) times the net force f."""
    L = LANES
    k = I_MINV + 6 * row
    dsb[(7 + row) * L + b] = (
        pb[k * L + b] * f0
        + pb[(k + 1) * L + b] * f1
        + pb[(k + 2) * L + b] * f2
        + pb[(k + 3) * L + b] * f3
        + pb[(k + 4) * L + b] * f4
        + pb[(k + 5) * L + b] * f5
    )


@njit(cache=True, error_model="numpy", inline=_INLINE)
def _fin_lag(ab, dsb, b, tau, top, bottom, port, stbd):
    """Rows 13-16: the first-order fin lag towards the command (tau = 0: the fins are held)."""
    L = LANES
    lagging = tau > 0.0
    tau = tau if lagging else 1.0  # no division by zero in the unused branch
    lag0 = (ab[A_FIN * L + b] - top) / tau
    lag1 = (ab[(A_FIN + 1) * L + b] - bottom) / tau
    lag2 = (ab[(A_FIN + 2) * L + b] - port) / tau
    lag3 = (ab[(A_FIN + 3) * L + b] - stbd) / tau
    dsb[13 * L + b] = lag0 if lagging else 0.0
    dsb[14 * L + b] = lag1 if lagging else 0.0
    dsb[15 * L + b] = lag2 if lagging else 0.0
    dsb[16 * L + b] = lag3 if lagging else 0.0


@njit(cache=True)
def _exact_fins(sb, ab, n, decay_row, out):
    """Fin rows of ``out`` for the lanes with a fin lag: the exact solution of the first-order
    lag ``fin' = (cmd - fin) / tau`` with the command held, ``cmd + (fin - cmd) decay`` from
    the substep's start state ``sb`` (decay = exp(-t / tau)); other lanes are left as they are."""
    L = LANES
    for k in range(4):
        row, cmd_row = (13 + k) * L, (A_FIN + k) * L
        for b in range(n):
            lagging = ab[A_TAU * L + b] > 0.0
            cmd = ab[cmd_row + b]
            exact = cmd + (sb[row + b] - cmd) * ab[decay_row * L + b]
            out[row + b] = exact if lagging else out[row + b]


@njit(cache=True)
def _towards(start, target, max_step):
    """``start`` moved towards ``target`` by at most ``max_step`` (>= 0; inf: no limit), and
    whether the limit was active. Within reach the result is ``target`` itself (bitwise, not
    ``start + (target - start)``); a NaN passes through as NaN."""
    delta = target - start
    if delta > max_step:
        return start + max_step, True
    if delta < -max_step:
        return start - max_step, True
    return target, False


@njit(cache=True)
def _slew_fins(sb, ab, n):
    """Fin rows of ``sb`` at the start of a substep for the lanes with a rate limit and no lag:
    each fin moves towards its command by at most ``rate dt`` (and is then held for the
    substep); other lanes are left as they are. Marks the lanes it slowed in ``A_SLOWED``."""
    L = LANES
    for k in range(4):
        row, cmd_row = (13 + k) * L, (A_FIN + k) * L
        for b in range(n):
            slewing = ab[A_RATE * L + b] > 0.0 and ab[A_TAU * L + b] <= 0.0
            fin = sb[row + b]
            moved, slowed = _towards(fin, ab[cmd_row + b], ab[A_STEP_FULL * L + b])
            sb[row + b] = moved if slewing else fin
            if slewing and slowed:
                ab[A_SLOWED * L + b] = 1.0


@njit(cache=True)
def _exact_fins_limited(sb, ab, n, decay_row, step_row, out):
    """:func:`_exact_fins` with the rate limit: the exact lag value at the stage time t, moved
    from the substep's start fin by at most ``rate t`` (``ab[step_row]``; inf for lanes without
    a limit, which then get exactly :func:`_exact_fins`'s value). Marks slowed lanes."""
    L = LANES
    for k in range(4):
        row, cmd_row = (13 + k) * L, (A_FIN + k) * L
        for b in range(n):
            lagging = ab[A_TAU * L + b] > 0.0
            cmd = ab[cmd_row + b]
            start = sb[row + b]
            exact = cmd + (start - cmd) * ab[decay_row * L + b]
            moved, slowed = _towards(start, exact, ab[step_row * L + b])
            out[row + b] = moved if lagging else out[row + b]
            if lagging and slowed:
                ab[A_SLOWED * L + b] = 1.0


@njit(cache=True)
def _lag_fins(sb, ab, n, decay_row, step_row, out, any_rate):
    """The fin rows of a stage (or of the substep's end) for the lanes with a fin lag."""
    if any_rate:
        _exact_fins_limited(sb, ab, n, decay_row, step_row, out)
    else:
        _exact_fins(sb, ab, n, decay_row, out)


@njit(cache=True, error_model="numpy")
def rk4_block(sb, pb, ab, n, dt, n_substeps, work):
    """Advance lanes 0..n-1 of ``sb`` in place by ``n_substeps`` classical RK4 steps of ``dt``,
    fin commands held (zero-order hold); the quaternion is renormalised after every substep.
    ``work`` is the block's RK4 workspace (see :func:`new_block`). Checks nothing: the caller
    tests the lanes for finiteness.

    Fins: with tau = 0 the fin states jump to the command and are held. With a fin lag
    (tau > 0) the fin states are not integrated by RK4 but set to the exact solution of the
    linear lag at the stage times (0, dt/2, dt) and at the end of the substep, so the lag is
    stable and exact for every tau > 0 (RK4 on ``fin' = -fin / tau`` is unstable for
    dt / tau > 2.785); the rest of the state sees those exact fin angles.

    Fin rate limit R (``A_RATE`` > 0; a servo slew limit, on top of the lag), per substep:

    * tau = 0: at the start of the substep each fin moves towards its command by
      clamp(cmd - fin, -R dt, +R dt) and is held for the substep (it reaches the command
      exactly once within R dt of it);
    * tau > 0: at the stage times t = dt/2 and dt the fin is the exact lag value lag(t) from
      the substep's start fin f0, moved from f0 by at most R t:
      f0 + clamp(lag(t) - f0, -R t, +R t); the end value starts the next substep (a discrete
      form of fin' = clamp((cmd - fin) / tau, -R, R)).

    So no fin moves by more than R dt in a substep. ``ab[A_SLOWED]`` is set to 1.0 for the lanes
    where the limit was active at some substep (0.0 otherwise). Lanes without a rate limit
    (``A_RATE`` = 0) run exactly the arithmetic they ran before the limit existed; with no such
    lane in the block the limit's code is not entered at all.

    A block of one (the single env) runs a copy compiled for n = 1: the lane loops of a block
    of one cost more to set up than their one iteration; the operations are the same."""
    if n == 1:
        _rk4_lanes(sb, pb, ab, 1, dt, n_substeps, work)
    else:
        _rk4_lanes(sb, pb, ab, n, dt, n_substeps, work)


@njit(cache=True, error_model="numpy", inline=_INLINE)
def _rk4_lanes(sb, pb, ab, n, dt, n_substeps, work):
    """The body of :func:`rk4_block` (inlined there, once for n = 1)."""
    L = LANES
    size = STATE_DIM * L
    k1, k2, k3, k4 = (
        work[0:size],
        work[size : 2 * size],
        work[2 * size : 3 * size],
        work[3 * size : 4 * size],
    )
    stage = work[4 * size : 5 * size]
    any_lag = False
    any_rate = False
    half = 0.5 * dt
    for b in range(n):
        tau = ab[A_TAU * L + b]
        rate = ab[A_RATE * L + b]
        limited = rate > 0.0
        any_rate = any_rate or limited
        ab[A_SLOWED * L + b] = 0.0
        ab[A_STEP_HALF * L + b] = rate * half if limited else math.inf
        ab[A_STEP_FULL * L + b] = rate * dt if limited else math.inf
        if tau <= 0.0:
            if not limited:  # instantaneous fins: the fin states jump to the command
                for k in range(4):
                    sb[(13 + k) * L + b] = ab[(A_FIN + k) * L + b]
            ab[A_DECAY_HALF * L + b] = 0.0
            ab[A_DECAY_FULL * L + b] = 0.0
        else:
            any_lag = True
            ab[A_DECAY_HALF * L + b] = math.exp(-0.5 * dt / tau)
            ab[A_DECAY_FULL * L + b] = math.exp(-dt / tau)
    sixth = dt / 6.0
    for _ in range(n_substeps):
        if any_rate:  # rate-limited fins without a lag move now and are held for the substep
            _slew_fins(sb, ab, n)
        state_derivative_block(sb, pb, ab, k1, n)
        for i in range(STATE_DIM):
            for b in range(n):
                stage[i * L + b] = sb[i * L + b] + half * k1[i * L + b]
        if any_lag:
            _lag_fins(sb, ab, n, A_DECAY_HALF, A_STEP_HALF, stage, any_rate)
        state_derivative_block(stage, pb, ab, k2, n)
        for i in range(STATE_DIM):
            for b in range(n):
                stage[i * L + b] = sb[i * L + b] + half * k2[i * L + b]
        if any_lag:
            _lag_fins(sb, ab, n, A_DECAY_HALF, A_STEP_HALF, stage, any_rate)
        state_derivative_block(stage, pb, ab, k3, n)
        for i in range(STATE_DIM):
            for b in range(n):
                stage[i * L + b] = sb[i * L + b] + dt * k3[i * L + b]
        if any_lag:
            _lag_fins(sb, ab, n, A_DECAY_FULL, A_STEP_FULL, stage, any_rate)
        state_derivative_block(stage, pb, ab, k4, n)
        if any_lag:  # the substep's end fins, from its start state (before sb is updated)
            _lag_fins(sb, ab, n, A_DECAY_FULL, A_STEP_FULL, stage, any_rate)
        for i in range(STATE_DIM):
            for b in range(n):
                j = i * L + b
                sb[j] += sixth * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
        if any_lag:
            for k in range(4):
                row = (13 + k) * L
                for b in range(n):
                    sb[row + b] = stage[row + b] if ab[A_TAU * L + b] > 0.0 else sb[row + b]
        for b in range(n):
            q0, q1, q2, q3 = sb[3 * L + b], sb[4 * L + b], sb[5 * L + b], sb[6 * L + b]
            norm = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
            sb[3 * L + b] = q0 / norm
            sb[4 * L + b] = q1 / norm
            sb[5 * L + b] = q2 / norm
            sb[6 * L + b] = q3 / norm


# ---------------------------------------------------------------------------- one vehicle
@njit(cache=True)
def state_derivative(s, pv, buoyancy_fraction, thrust, fin_cmd, fin_time_constant, ds):
    """Write d(state)/dt of one vehicle into ``ds`` (a block of one lane); pure apart from that
    output argument.

    :param s: state (STATE_DIM,)
    :param pv: parameter vector from :func:`pack_params`
    :param buoyancy_fraction: beta in B = (1 + beta) m g
    :param thrust: propeller thrust, N
    :param fin_cmd: commanded physical fin angles (4,), already clipped, rad
    :param fin_time_constant: first-order fin lag, s (0: fins follow the command at once and
        the fin states are held)
    :param ds: output (STATE_DIM,)
    """
    sb, pb, ab, dsb, _ = new_block()
    pack_lane(0, s, pv, buoyancy_fraction, thrust, fin_cmd, fin_time_constant, sb, pb, ab)
    state_derivative_block(sb, pb, ab, dsb, 1)
    unpack_lane(0, dsb, ds)


@njit(cache=True)
def rk4_advance(
    s, pv, beta, thrust, fin_cmd, fin_time_constant, dt, n_substeps, fin_rate_limit=0.0
):
    """Advance one vehicle's ``s`` in place by ``n_substeps`` RK4 steps of ``dt`` with the fin
    command held (:func:`rk4_block` on a block of one lane; ``fin_rate_limit``: the fins' slew
    limit in rad/s, 0 for none). Returns False if the state stopped being finite."""
    sb, pb, ab, _, work = new_block()
    pack_lane(0, s, pv, beta, thrust, fin_cmd, fin_time_constant, sb, pb, ab, fin_rate_limit)
    rk4_block(sb, pb, ab, 1, dt, n_substeps, work)
    unpack_lane(0, sb, s)
    for i in range(s.shape[0]):
        if not math.isfinite(s[i]):
            return False
    return True


def make_state(
    position: tuple[float, float, float] = (0.0, 0.0, 0.0),
    euler: tuple[float, float, float] = (0.0, 0.0, 0.0),
    velocity: tuple[float, float, float, float, float, float] = (0.0,) * 6,
    fins: tuple[float, float, float, float] = (0.0,) * 4,
) -> np.ndarray:
    """Assemble a state vector from position, zyx Euler angles, body velocities and fins."""
    s = np.zeros(STATE_DIM)
    s[0:3] = position
    s[3:7] = quaternion_from_euler(*euler)
    s[7:13] = velocity
    s[13:17] = fins
    return s
