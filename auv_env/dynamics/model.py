"""Equations of motion of the 6-DOF torpedo AUV: the only place the physics lives.

Everything here is a pure function of arrays (compiled with numba; set ``NUMBA_DISABLE_JIT=1``
to run the same source as plain Python for debugging). It imports nothing from Gymnasium.

State vector (float64, length :data:`STATE_DIM`)::

    0-2   x, y, z          NED position of the CB, m (z down)
    3-6   q0, q1, q2, q3   unit quaternion body -> NED (scalar first); integrated instead of
                           Euler angles so that no attitude is singular
    7-12  u, v, w, p, q, r body velocities, m/s and rad/s
    13-16 fin angles       top, bottom, port, starboard, rad (physical fins)

Model (``auv_dynamics.md`` sec 2.2, T&R eqs. 5.1-5.10)::

    (M_RB - M_A) nu_dot + C_RB(nu) nu + C_A,red(nu) nu + g(eta) = tau_damping + tau_fins + tau_thrust

with the constant mass matrix inverted once (it is passed in the parameter vector).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from auv_env.dynamics.params import VehicleParams

__all__ = [
    "STATE_DIM",
    "PARAM_DIM",
    "pack_params",
    "state_derivative",
    "rk4_advance",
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
I_MINV = I_CORIOLIS + 1  # 36 entries, row-major inverse mass matrix
PARAM_DIM = I_MINV + 36


def pack_params(params: VehicleParams) -> np.ndarray:
    """The flat float64 parameter vector of ``params`` for the compiled dynamics."""
    vec = np.empty(PARAM_DIM)
    for index, name in enumerate(_PARAM_NAMES):
        vec[index] = float(getattr(params, name))
    vec[I_CORIOLIS] = 1.0 if params.added_mass_coriolis == "reduced" else 0.0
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
    """Theta_dot = T(phi, theta) omega (``auv_dynamics.md`` sec 2.1); needs |theta| < 90 deg."""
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


# ---------------------------------------------------------------------------- kinetics
@njit(cache=True)
def _generalised_forces(s, pv, buoyancy_fraction, thrust):
    """Right-hand side tau - C(nu) nu - g(eta) of the 6 body equations, as a 6-tuple (the hot
    path allocates nothing)."""
    q0, q1, q2, q3 = s[3], s[4], s[5], s[6]
    u, v, w, p, q, r = s[7], s[8], s[9], s[10], s[11], s[12]
    m, zg = pv[I_MASS], pv[I_ZG]
    ixx, iyy, izz = pv[I_IXX], pv[I_IYY], pv[I_IZZ]

    # rigid-body Coriolis and centripetal terms, C_RB(nu) nu, origin at the CB, r_G = (0, 0, z_g)
    c1, c2, c3 = q * w - r * v, r * u - p * w, p * v - q * u  # nu2 x nu1
    crb0 = m * (c1 + zg * p * r)
    crb1 = m * (c2 + zg * q * r)
    crb2 = m * (c3 - zg * (p * p + q * q))
    crb3 = (izz - iyy) * q * r - m * zg * c2
    crb4 = (ixx - izz) * r * p + m * zg * c1
    crb5 = (iyy - ixx) * p * q

    # reduced added-mass Coriolis C_A(nu) nu: Fossen's form with every u-product removed,
    # since the VPMM 'star' coefficients already contain them (T&R sec 5.3)
    ca0 = ca1 = ca2 = ca3 = ca4 = ca5 = 0.0
    if pv[I_CORIOLIS] > 0.5:
        a1x = -(pv[I_XVD] * v + pv[I_XWD] * w + pv[I_XQD] * q + pv[I_XRD] * r)
        a1y = -(pv[I_YVD] * v + pv[I_YRD] * r)
        a1z = -(pv[I_ZWD] * w + pv[I_ZQD] * q)
        a2x = -pv[I_KPD] * p
        a2y = -(pv[I_MWD] * w + pv[I_MQD] * q)
        a2z = -(pv[I_NVD] * v + pv[I_NRD] * r)
        ca0 = q * a1z - r * a1y
        ca1 = r * a1x - p * a1z
        ca2 = p * a1y - q * a1x
        ca3 = v * a1z - w * a1y + q * a2z - r * a2y
        ca4 = w * a1x + r * a2x - p * a2z
        ca5 = -v * a1x + p * a2y - q * a2x

    # restoring: gravity direction in the body frame is the third row of R(q)
    gx = 2.0 * (q1 * q3 - q2 * q0)
    gy = 2.0 * (q2 * q3 + q1 * q0)
    gz = 1.0 - 2.0 * (q1 * q1 + q2 * q2)
    weight = m * pv[I_G]
    net_up = buoyancy_fraction * weight  # B - W, B = (1 + beta) W
    g0, g1, g2 = net_up * gx, net_up * gy, net_up * gz  # g(eta) force part (LHS)
    g3, g4 = zg * weight * gy, -zg * weight * gx  # g(eta) moment part (LHS)

    # damping and lift (T&R eq. 5.7 form), generalised forces
    au, av, aw, ap, aq, ar = abs(u), abs(v), abs(w), abs(p), abs(q), abs(r)
    dx = (
        pv[I_XUU] * u * au
        + pv[I_XVV] * v * av
        + pv[I_XUV] * u * v
        + pv[I_XWW] * w * aw
        + pv[I_XUW] * u * w
        + pv[I_XQQ] * q * aq
        + pv[I_XUQ] * u * q
        + pv[I_XRR] * r * ar
        + pv[I_XUR] * u * r
        + pv[I_XWQ] * w * q
        + pv[I_XQQ2] * q * q
        + pv[I_XVR] * v * r
        + pv[I_XRR2] * r * r
    )
    dy = (
        pv[I_YVV] * v * av
        + pv[I_YUV] * u * v
        + pv[I_YRR] * r * ar
        + pv[I_YUR] * u * r
        + pv[I_YWP] * w * p
        + pv[I_YPQ] * p * q
    )
    dz = (
        pv[I_ZWW] * w * aw
        + pv[I_ZUW] * u * w
        + pv[I_ZQQ] * q * aq
        + pv[I_ZUQ] * u * q
        + pv[I_ZVP] * v * p
        + pv[I_ZRP] * r * p
    )
    dk = pv[I_KPP] * p * ap + pv[I_KUP] * u * p
    dm = (
        pv[I_MWW] * w * aw
        + pv[I_MUW] * u * w
        + pv[I_MQQ] * q * aq
        + pv[I_MUQ] * u * q
        + pv[I_MVP] * v * p
        + pv[I_MRP] * r * p
    )
    dn = (
        pv[I_NVV] * v * av
        + pv[I_NUV] * u * v
        + pv[I_NRR] * r * ar
        + pv[I_NUR] * u * r
        + pv[I_NWP] * w * p
        + pv[I_NPQ] * p * q
    )

    # fins: force = coeff * u|u| * delta, virtual commands reconstructed from the four fins
    top, bottom, port, stbd = s[13], s[14], s[15], s[16]
    d_roll, d_elev, d_rud = virtual_from_physical(top, bottom, port, stbd)
    d_rud_eff = d_rud - pv[I_SIDESLIP] * math.atan2(-v, u)  # [690-M] L384 side-slip correction
    uu = u * au
    fin_sq = top * top + bottom * bottom + port * port + stbd * stbd
    tx = thrust + 0.5 * pv[I_XUUDD] * uu * fin_sq
    ty = pv[I_YUUDR] * uu * d_rud_eff
    tz = pv[I_ZUUDE] * uu * d_elev
    tk = pv[I_KUUDROLL] * uu * d_roll + pv[I_PROPTQ] * thrust
    tm = pv[I_MUUDE] * uu * d_elev
    tn = pv[I_NUUDR] * uu * d_rud_eff

    return (
        tx + dx - crb0 - ca0 - g0,
        ty + dy - crb1 - ca1 - g1,
        tz + dz - crb2 - ca2 - g2,
        tk + dk - crb3 - ca3 - g3,
        tm + dm - crb4 - ca4 - g4,
        tn + dn - crb5 - ca5,
    )


@njit(cache=True)
def state_derivative(s, pv, buoyancy_fraction, thrust, fin_cmd, fin_time_constant, ds):
    """Write d(state)/dt into ``ds``; pure apart from that output argument.

    :param s: state (STATE_DIM,)
    :param pv: parameter vector from :func:`pack_params`
    :param buoyancy_fraction: beta in B = (1 + beta) m g
    :param thrust: propeller thrust, N
    :param fin_cmd: commanded physical fin angles (4,), already clipped, rad
    :param fin_time_constant: first-order fin lag, s (0: fins follow the command at once and
        the fin states are held)
    :param ds: output (STATE_DIM,)
    """
    q0, q1, q2, q3 = s[3], s[4], s[5], s[6]
    u, v, w, p, q, r = s[7], s[8], s[9], s[10], s[11], s[12]
    # position: R(q) [u, v, w]
    ds[0] = (
        (1 - 2 * (q2 * q2 + q3 * q3)) * u
        + 2 * (q1 * q2 - q3 * q0) * v
        + 2 * (q1 * q3 + q2 * q0) * w
    )
    ds[1] = (
        2 * (q1 * q2 + q3 * q0) * u
        + (1 - 2 * (q1 * q1 + q3 * q3)) * v
        + 2 * (q2 * q3 - q1 * q0) * w
    )
    ds[2] = (
        2 * (q1 * q3 - q2 * q0) * u
        + 2 * (q2 * q3 + q1 * q0) * v
        + (1 - 2 * (q1 * q1 + q2 * q2)) * w
    )
    # attitude: q_dot = 1/2 q (x) [0, omega]
    ds[3] = 0.5 * (-q1 * p - q2 * q - q3 * r)
    ds[4] = 0.5 * (q0 * p - q3 * q + q2 * r)
    ds[5] = 0.5 * (q3 * p + q0 * q - q1 * r)
    ds[6] = 0.5 * (-q2 * p + q1 * q + q0 * r)
    # kinetics: nu_dot = M^-1 (tau - C nu - g)
    f0, f1, f2, f3, f4, f5 = _generalised_forces(s, pv, buoyancy_fraction, thrust)
    for i in range(6):
        row = I_MINV + 6 * i
        ds[7 + i] = (
            pv[row] * f0
            + pv[row + 1] * f1
            + pv[row + 2] * f2
            + pv[row + 3] * f3
            + pv[row + 4] * f4
            + pv[row + 5] * f5
        )
    for k in range(4):
        if fin_time_constant > 0.0:
            ds[13 + k] = (fin_cmd[k] - s[13 + k]) / fin_time_constant
        else:
            ds[13 + k] = 0.0


@njit(cache=True)
def _rk4_substep(s, pv, beta, thrust, fin_cmd, tau, h, k1, k2, k3, k4, tmp):
    n = s.shape[0]
    state_derivative(s, pv, beta, thrust, fin_cmd, tau, k1)
    for i in range(n):
        tmp[i] = s[i] + 0.5 * h * k1[i]
    state_derivative(tmp, pv, beta, thrust, fin_cmd, tau, k2)
    for i in range(n):
        tmp[i] = s[i] + 0.5 * h * k2[i]
    state_derivative(tmp, pv, beta, thrust, fin_cmd, tau, k3)
    for i in range(n):
        tmp[i] = s[i] + h * k3[i]
    state_derivative(tmp, pv, beta, thrust, fin_cmd, tau, k4)
    for i in range(n):
        s[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    norm = math.sqrt(s[3] * s[3] + s[4] * s[4] + s[5] * s[5] + s[6] * s[6])
    for i in range(3, 7):
        s[i] /= norm


@njit(cache=True)
def rk4_advance(s, pv, beta, thrust, fin_cmd, fin_time_constant, dt, n_substeps):
    """Advance ``s`` in place by ``n_substeps`` classical RK4 steps of ``dt`` with the fin
    command held (zero-order hold). Returns False if the state stopped being finite."""
    n = s.shape[0]
    k1, k2, k3, k4, tmp = np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    if fin_time_constant <= 0.0:
        for k in range(4):
            s[13 + k] = fin_cmd[k]
    for _ in range(n_substeps):
        _rk4_substep(s, pv, beta, thrust, fin_cmd, fin_time_constant, dt, k1, k2, k3, k4, tmp)
    for i in range(n):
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
