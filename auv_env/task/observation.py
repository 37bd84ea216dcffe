"""Observation layout and the measurement function (compiled, shared by single and batched envs)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from auv_env.dynamics.model import (
    _INLINE,
    euler_from_quaternion,
    state_derivative,
)

__all__ = [
    "OBS_NAMES",
    "OBS_DIM",
    "PRIVILEGED_NAMES",
    "privileged_block",
    "privileged_bounds",
    "observation_bounds",
    "velocity_bound",
    "measure",
    "measure_with_rates",
    "measurement",
    "NOISE_STD",
]

OBS_NAMES: tuple[str, ...] = (
    "roll",
    "pitch",
    "yaw",
    "roll_rate",
    "pitch_rate",
    "yaw_rate",
    "u",
    "v",
    "w",
    "roll_cmd",
    "pitch_cmd",
    "yaw_cmd",
    "roll_error",
    "pitch_error",
    "yaw_error",
    "roll_fin_prev",
    "elevator_prev",
    "rudder_prev",
)
OBS_DIM = len(OBS_NAMES)

RATE_LIMIT = 5.0  # rad/s, bound of the Euler-angle rates (beyond: numerical failure)
SPEED_LIMIT = 5.0  # m/s, smallest bound of each body velocity component
#: the velocity bound is max(SPEED_LIMIT, SPEED_BOUND_FACTOR * speed): 5 m/s up to 2.5 m/s
SPEED_BOUND_FACTOR = 2.0

#: 1-sigma sensor noise per unit of ``sensor_noise`` for (angles, Euler rates, body velocities):
#: 0.2 deg, 0.2 deg/s, 0.01 m/s, a typical AHRS / DVL grade.
NOISE_STD = np.array([np.deg2rad(0.2)] * 3 + [np.deg2rad(0.2)] * 3 + [0.01] * 3)


def velocity_bound(speed: float = 1.5) -> float:
    """Bound of each body velocity component (m/s) at the commanded ``speed``: 5 m/s, or twice
    the speed above 2.5 m/s (so that cruise is always well inside the observation space)."""
    return max(SPEED_LIMIT, SPEED_BOUND_FACTOR * float(speed))


def observation_bounds(speed: float = 1.5) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) of the observation space at the commanded ``speed`` (m/s), float32."""
    vel = velocity_bound(speed)
    high = np.array(
        [
            np.pi,
            np.pi / 2,
            np.pi,
            RATE_LIMIT,
            RATE_LIMIT,
            RATE_LIMIT,
            vel,
            vel,
            vel,
            np.pi,
            np.pi / 2,
            np.pi,
            2 * np.pi,
            np.pi,
            np.pi,
            1.0,
            1.0,
            1.0,
        ],
        dtype=np.float32,
    )
    return -high, high


@njit(cache=True, inline=_INLINE)
def measure_with_rates(s, pdot, qdot, rdot, out):
    """:func:`measure` given the body angular accelerations (pdot, qdot, rdot) of ``s``, for
    callers that already evaluated the right-hand side."""
    ok, values = measurement(
        s[3], s[4], s[5], s[6], s[7], s[8], s[9], s[10], s[11], s[12], pdot, qdot, rdot
    )
    for i in range(12):
        out[i] = values[i]
    return ok


@njit(cache=True, inline=_INLINE)
def measurement(q0, q1, q2, q3, u, v, w, p, q, r, pdot, qdot, rdot):
    """``(ok, values)``: the 12 values of :func:`measure` of a state given by its quaternion,
    body velocities and rates, and its body angular accelerations, as scalars (so that the
    batched step's per-vehicle loop calls no function of arrays). ``ok`` is False near the
    Euler singularity (|theta| > 89 deg): then all but the angles are zero."""
    phi, theta, psi = euler_from_quaternion(q0, q1, q2, q3)
    if abs(theta) > math.radians(89.0):
        return False, (phi, theta, psi, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    # euler_rates and euler_accelerations written out with their sines, cosines and tangent
    # evaluated once (the same expressions, so the same numbers, with 7 library calls less)
    sphi, cphi = math.sin(phi), math.cos(phi)
    ttheta, ctheta = math.tan(theta), math.cos(theta)
    a = q * sphi + r * cphi
    phid = p + a * ttheta
    thetad = q * cphi - r * sphi
    b = q * cphi - r * sphi
    adot = qdot * sphi + rdot * cphi
    sec2 = 1.0 / (ctheta * ctheta)
    phidd = pdot + adot * ttheta + b * phid * ttheta + a * sec2 * thetad
    thetadd = qdot * cphi - rdot * sphi - a * phid
    psidd = adot / ctheta + b * phid / ctheta + a * ttheta / ctheta * thetad
    return True, (phi, theta, psi, phid, thetad, a / ctheta, u, v, w, phidd, thetadd, psidd)


@njit(cache=True)
def measure(s, pv, beta, thrust, out):
    """Attitude, Euler rates, body velocities and Euler accelerations of the state ``s``.

    ``out`` (12,) receives [phi, theta, psi, phi_dot, theta_dot, psi_dot, u, v, w,
    phi_ddot, theta_ddot, psi_ddot]; the accelerations use the fins held in the state.
    Returns False when the attitude is too close to the Euler singularity (|theta| > 89 deg).
    """
    ds = np.empty(s.shape[0])
    state_derivative(s, pv, beta, thrust, s[13:17], 0.0, ds)
    return measure_with_rates(s, ds[10], ds[11], ds[12], out)


# ---------------------------------------------------------------------- privileged entries
def _hydro_names() -> tuple[str, ...]:
    from auv_env.dynamics.params import hydrodynamic_coefficient_names

    return tuple(hydrodynamic_coefficient_names())


#: Names of the entries ``privileged_obs=True`` appends to the observation (an oracle's input,
#: never a controller's in the benchmark's other rows): the true buoyancy fraction now, and
#: each hydrodynamic coefficient of the episode divided by its nominal value, minus 1 (0 for a
#: nominal coefficient and for one that is zero on the vehicle).
PRIVILEGED_NAMES: tuple[str, ...] = ("buoyancy_fraction", *(f"hydro_{n}" for n in _hydro_names()))
#: bound of |buoyancy fraction| and of each hydrodynamic factor's |change| in the space
PRIVILEGED_BOUND = 1.0


def privileged_bounds() -> tuple[np.ndarray, np.ndarray]:
    """(low, high) of the privileged entries, float32: +-1 each (buoyancy fractions are a few
    per cent; hydrodynamic factors change by at most ``hydro_perturbation`` < 1)."""
    high = np.full(len(PRIVILEGED_NAMES), PRIVILEGED_BOUND, dtype=np.float32)
    return -high, high


def privileged_block(params, nominal) -> np.ndarray:
    """The episode's hydrodynamic entries of the privileged observation (everything after the
    buoyancy fraction): coefficient / nominal - 1 per coefficient, float64."""
    out = np.zeros(len(PRIVILEGED_NAMES) - 1)
    for k, name in enumerate(_hydro_names()):
        base = float(getattr(nominal, name))
        if base != 0.0:
            out[k] = float(getattr(params, name)) / base - 1.0
    return out
