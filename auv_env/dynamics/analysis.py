"""Trim, linearisation and the paper's design model, all computed from the one set of equations
in :mod:`auv_env.dynamics.model`."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy.optimize import root

from auv_env.dynamics.model import (
    STATE_DIM,
    euler_rates,
    pack_params,
    quaternion_from_euler,
    state_derivative,
)
from auv_env.dynamics.params import VehicleParams, vehicle_params
from auv_env.fins import MIX, mix

__all__ = ["Trim", "trim", "euler_state_derivative", "linearize", "design_model"]

EULER_STATE_NAMES = ("x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r")


def euler_state_derivative(
    x12: np.ndarray,
    virtual_fins: np.ndarray,
    params: VehicleParams,
    buoyancy_fraction: float = 0.0,
    speed: float = 1.5,
    packed: np.ndarray | None = None,
) -> np.ndarray:
    """Time derivative of the Euler-angle state [x, y, z, phi, theta, psi, u, v, w, p, q, r].

    Same equations as the simulator (the quaternion model), expressed in Euler coordinates for
    trim and linearisation. Fins are taken as given (no clipping) so that derivatives are smooth.

    :param packed: ``pack_params(params)``, when the caller has it (saves the repacking in
        iterative solvers)
    """
    x12 = np.asarray(x12, dtype=float)
    state = np.zeros(STATE_DIM)
    state[0:3] = x12[0:3]
    state[3:7] = quaternion_from_euler(x12[3], x12[4], x12[5])
    state[7:13] = x12[6:12]
    state[13:17] = mix(np.asarray(virtual_fins, dtype=float))
    ds = np.empty(STATE_DIM)
    state_derivative(
        state,
        pack_params(params) if packed is None else packed,
        buoyancy_fraction,
        params.thrust(speed),
        state[13:17].copy(),
        0.0,
        ds,
    )
    out = np.empty(12)
    out[0:3] = ds[0:3]
    out[3:6] = euler_rates(x12[3], x12[4], x12[9], x12[10], x12[11])
    out[6:12] = ds[7:13]
    return out


@njit(cache=True)
def _trim_residual(z, packed, beta, thrust, out):
    """The residual of :func:`trim` at z = (u, v, w, phi, theta, elevator, rudder): the body
    accelerations and the depth rate of :func:`euler_state_derivative` at the level state of z
    with the fins of (roll 0, elevator, rudder) (the same compiled right-hand side, without the
    Python around it)."""
    state = np.zeros(STATE_DIM)
    state[3], state[4], state[5], state[6] = quaternion_from_euler(z[3], z[4], 0.0)
    state[7], state[8], state[9] = z[0], z[1], z[2]
    # auv_env.fins.mix of (0, elevator, rudder), term by term: every product is exact (the
    # coefficients are 0 and +-1) and the roll term is +0, so any order of the sums, fused or
    # not, gives these numbers, those of NumPy's matrix product included (signed zeros too)
    roll, elevator, rudder = 0.0, z[5], z[6]
    for k in range(4):
        state[13 + k] = (
            MIX[k, 0] * roll + MIX[k, 1] * elevator + MIX[k, 2] * rudder
        )  # fmt: skip
    ds = np.empty(STATE_DIM)
    state_derivative(state, packed, beta, thrust, state[13:17].copy(), 0.0, ds)
    for k in range(6):
        out[k] = ds[7 + k]
    out[6] = ds[2]


@dataclass(frozen=True)
class Trim:
    """Steady straight flight at constant depth (all angles in rad, speeds in m/s).

    The roll fin is held at zero; roll, side-slip and rudder absorb any propeller torque.
    """

    speed_command: float
    buoyancy_fraction: float
    u: float
    v: float
    w: float
    roll: float
    pitch: float
    elevator: float
    rudder: float
    thrust: float

    @property
    def virtual_fins(self) -> np.ndarray:
        """(roll, elevator, rudder) fin commands of the trim, rad."""
        return np.array([0.0, self.elevator, self.rudder])

    @property
    def euler_state(self) -> np.ndarray:
        """The 12-element Euler-angle state of the trim at the origin, heading 0."""
        return np.array([0, 0, 0, self.roll, self.pitch, 0, self.u, self.v, self.w, 0, 0, 0])


def trim(
    params: VehicleParams | str = "vt690_rev12",
    speed: float = 1.5,
    buoyancy_fraction: float = 0.0,
) -> Trim:
    """Solve for level, straight, constant-depth flight at a commanded speed.

    Unknowns (u, v, w, phi, theta, elevator, rudder) with p = q = r = 0; equations: the six body
    accelerations vanish and the depth rate is zero (reference values: ``docs/vehicle.md``, "What
    the model reproduces").

    :param params: vehicle parameters or preset name
    :param speed: commanded speed U of the thrust law T = -X_uu U|U|, m/s (> 0)
    :param buoyancy_fraction: beta in B = (1 + beta) m g, e.g. +0.01 for 1 % positively buoyant
    """
    params = vehicle_params(params)
    if not speed > 0:
        raise ValueError(f"trim: speed must be positive (m/s), got {speed!r}")
    if not abs(buoyancy_fraction) < 0.5:
        raise ValueError(
            f"trim: buoyancy_fraction must be in (-0.5, 0.5), got {buoyancy_fraction!r}"
        )
    beta = float(buoyancy_fraction)
    return _solved_trim(params, float(speed), beta, math.copysign(1.0, beta))


#: trims solved so far, by (vehicle parameters, speed, buoyancy fraction): every episode of a
#: nominal vehicle starts from the same few (the solve costs about 0.3 ms; a perturbed vehicle
#: of domain randomisation is new each episode and is solved anew)
TRIM_CACHE_SIZE = 256


@functools.lru_cache(maxsize=TRIM_CACHE_SIZE)
def _packed_params(params: VehicleParams) -> np.ndarray:
    """``pack_params(params)``, read only, kept for the vehicles of the trims kept (a nominal
    vehicle's trims at new buoyancy fractions, each solved anew, then skip the packing)."""
    packed = pack_params(params)
    packed.flags.writeable = False
    return packed


@functools.lru_cache(maxsize=TRIM_CACHE_SIZE)
def _solved_trim(params: VehicleParams, speed: float, beta: float, _sign: float) -> Trim:
    """:func:`trim` after its checks (``_sign``: the sign of ``beta``, so that -0.0 and 0.0
    are solved apart, as the uncached solve would treat them); Trim is frozen, so one object
    can be returned to every caller."""
    packed = _packed_params(params)
    thrust = params.thrust(speed)

    def residual(z: np.ndarray) -> np.ndarray:
        # euler_state_derivative at the level state of z, its rows 6-11 and 2, compiled
        out = np.empty(7)
        _trim_residual(z, packed, beta, thrust, out)
        return out

    sol = root(
        residual,
        np.array([speed, 0, 0, 0, 0, 0, 0], dtype=float),
        method="hybr",
        options={"xtol": 1e-12},
    )
    if not sol.success or np.max(np.abs(residual(sol.x))) > 1e-8:
        raise RuntimeError(
            f"trim: no steady state found for {params.name} at {speed} m/s, "
            f"buoyancy {beta}: {sol.message}"
        )
    u, v, w, phi, theta, elevator, rudder = (float(val) for val in sol.x)
    return Trim(speed, beta, u, v, w, phi, theta, elevator, rudder, params.thrust(speed))


def linearize(
    params: VehicleParams | str = "vt690_rev12",
    speed: float = 1.5,
    buoyancy_fraction: float = 0.0,
    step: float = 1e-6,
) -> tuple[np.ndarray, np.ndarray, Trim]:
    """Jacobians (A 12x12, B 12x3) of :func:`euler_state_derivative` at the trim, by central
    differences, with B for the virtual (roll, elevator, rudder) fins."""
    params = vehicle_params(params)
    point = trim(params, speed, buoyancy_fraction)
    x0, f0 = point.euler_state, point.virtual_fins
    a = np.empty((12, 12))
    b = np.empty((12, 3))
    for j in range(12):
        dx = np.zeros(12)
        dx[j] = step
        a[:, j] = (
            euler_state_derivative(x0 + dx, f0, params, buoyancy_fraction, speed)
            - euler_state_derivative(x0 - dx, f0, params, buoyancy_fraction, speed)
        ) / (2 * step)
    for j in range(3):
        df = np.zeros(3)
        df[j] = step
        b[:, j] = (
            euler_state_derivative(x0, f0 + df, params, buoyancy_fraction, speed)
            - euler_state_derivative(x0, f0 - df, params, buoyancy_fraction, speed)
        ) / (2 * step)
    return a, b, point


def design_model(
    params: VehicleParams | str = "vt690_rev12", speed: float = 1.5
) -> tuple[np.ndarray, np.ndarray]:
    """The known linear part (A, B) of the paper's form (27), x_dot = A x + B (delta + f).

    x = [phi, theta, psi, phi_dot, theta_dot, psi_dot] and delta = [roll, elevator, rudder] in rad.
    Following the paper's sec IV-A (eq. 25), the attitude kinematics are a double integrator
    (small angles, CG at the CB, diagonal mass), A = [[0, I], [0, 0]], and B holds the inertia and
    fin effectiveness: B = [[0], [diag(coeff_i U^2 / I_i)]] with I_i the rotational inertia incl.
    added inertia and coeff_i = (K_uudroll, M_uude, N_uudr). Everything else (damping, Coriolis,
    restoring, coupling, speed changes) is the matched uncertainty f of eq. (26).

    :param params: vehicle parameters or preset name
    :param speed: speed at which the fin effectiveness is evaluated, m/s
    """
    params = vehicle_params(params)
    if not speed > 0:
        raise ValueError(f"design_model: speed must be positive (m/s), got {speed!r}")
    gains = params.fin_moment_coefficients() * speed * abs(speed) / params.rotational_inertia()
    if np.any(gains == 0):
        raise ValueError(
            f"design_model: vehicle {params.name!r} has a zero fin moment coefficient "
            f"{params.fin_moment_coefficients()}; B would be singular"
        )
    a = np.zeros((6, 6))
    a[0:3, 3:6] = np.eye(3)
    b = np.zeros((6, 3))
    b[3:6, :] = np.diag(gains)
    return a, b
