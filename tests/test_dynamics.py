"""The vehicle model against its equations and its reference values (docs/vehicle.md, "What the
model reproduces")."""

from __future__ import annotations

import numpy as np
import pytest

from auv_env import VEHICLE_PRESETS, VehicleParams, design_model, linearize, trim, vehicle_params
from auv_env.dynamics.analysis import euler_state_derivative
from auv_env.dynamics.model import (
    I_CORIOLIS,
    LANES,
    STATE_DIM,
    euler_accelerations,
    euler_from_quaternion,
    euler_rates,
    make_state,
    new_block,
    pack_lane,
    pack_params,
    rk4_advance,
    rk4_block,
    state_derivative,
    state_derivative_block,
    unpack_lane,
)
from auv_env.fins import mix, mix_and_clip, unmix

DEG = np.pi / 180


# ----------------------------------------------------------------------------- trims
@pytest.mark.parametrize(
    "name, beta, pitch_deg, elevator_deg, u",
    [
        ("vt690_rev12", +0.01, -1.97, +6.9, 1.482),  # derived reference values [DER]
        ("vt690_rev12", -0.01, +1.98, -7.0, 1.475),
        ("vt690_avl", +0.01, -2.29, +3.75, None),
        ("vt690_avl", -0.01, +2.29, -3.75, None),
        ("remus100_prestero", +0.01, -1.19, +4.14, None),  # delta_s = -4.14 deg nose-up sense
    ],
)
def test_trim_matches_reference(name, beta, pitch_deg, elevator_deg, u):
    point = trim(name, speed=1.5, buoyancy_fraction=beta)
    # the reference rounds to 2-3 significant digits; tolerances are half a unit of its last digit
    # plus the spread between two independent implementations (0.03 deg, 0.1 deg of fin)
    assert point.pitch / DEG == pytest.approx(pitch_deg, abs=0.03)
    assert point.elevator / DEG == pytest.approx(elevator_deg, abs=0.1)
    if u is not None:
        assert point.u == pytest.approx(u, abs=1e-3)
    # it is a steady state of the simulator's own equations, at constant depth
    d = euler_state_derivative(
        point.euler_state, point.virtual_fins, vehicle_params(name), beta, 1.5
    )
    assert np.max(np.abs(d[[2, 6, 7, 8, 9, 10, 11]])) < 1e-8


def test_prestero_trim_rolls_from_propeller_torque():
    point = trim("remus100_prestero", 1.5, 0.01)
    assert point.roll / DEG == pytest.approx(-5.0, abs=0.1)  # reference: phi ~ -5 deg


def test_trim_rejects_bad_arguments():
    with pytest.raises(ValueError, match="speed"):
        trim("vt690_rev12", speed=0.0)
    with pytest.raises(ValueError, match="buoyancy_fraction"):
        trim("vt690_rev12", buoyancy_fraction=0.9)


def test_trim_is_solved_once_per_vehicle_speed_and_buoyancy():
    """trim caches its solves: a repeated call returns the same (frozen) Trim, equal to a
    fresh solve of equal parameters; another buoyancy, -0.0 against 0.0, a perturbed vehicle
    and another speed are solved apart; a failed solve raises every time."""
    from auv_env.dynamics import analysis

    nominal = vehicle_params("vt690_rev12")
    first = trim(nominal, 1.5, 0.01)
    assert trim("vt690_rev12", 1.5, 0.01) is first  # equal parameters: one entry
    fresh = analysis._solved_trim.__wrapped__(nominal, 1.5, 0.01, 1.0)
    assert fresh == first and fresh is not first
    assert trim(nominal, 1.5, -0.01) != first and trim(nominal, 1.2, 0.01) != first
    assert trim(nominal, 1.5, -0.0) is not trim(nominal, 1.5, 0.0)
    assert trim(nominal, 1.5, -0.0) == analysis._solved_trim.__wrapped__(nominal, 1.5, -0.0, -1.0)
    perturbed = nominal.perturbed(np.random.default_rng(0), 0.3)
    assert trim(perturbed, 1.5, 0.01) != first
    assert trim(perturbed, 1.5, 0.01) == analysis._solved_trim.__wrapped__(
        perturbed, 1.5, 0.01, 1.0
    )
    for _ in range(2):
        with pytest.raises(RuntimeError, match="no steady state"):
            trim(nominal, 1.5, 0.45)


# ----------------------------------------------------------------------- eigenvalues
def _block_eigs(a: np.ndarray, names: list[str]) -> np.ndarray:
    order = ["x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r"]
    idx = [order.index(n) for n in names]
    return np.sort_complex(np.linalg.eigvals(a[np.ix_(idx, idx)]))


@pytest.mark.parametrize(
    "name, heave_pitch, sway_yaw, roll, tol",
    [
        (
            "vt690_rev12",
            [-1.680, -0.0074 - 0.2074j, -0.0074 + 0.2074j],
            [-1.879, -0.283],
            [-0.330 - 1.959j, -0.330 + 1.959j],
            2e-3,
        ),
        (
            "vt690_avl",
            [-1.554, -0.087 - 0.204j, -0.087 + 0.204j],
            [-1.602, -0.378],
            [-0.536 - 1.975j, -0.536 + 1.975j],
            2e-3,
        ),
        # given to 2-3 digits only (and open-loop unstable): compared to 1e-2
        (
            "remus100_prestero",
            [-2.117, 0.419 - 0.206j, 0.419 + 0.206j],
            [-2.253, 0.962],
            [-4.92j, 4.92j],
            1e-2,
        ),
    ],
)
def test_linearised_modes_match_reference(name, heave_pitch, sway_yaw, roll, tol):
    a, _, _ = linearize(name, speed=1.5)
    np.testing.assert_allclose(
        _block_eigs(a, ["w", "q", "theta"]), np.sort_complex(heave_pitch), atol=tol
    )
    np.testing.assert_allclose(_block_eigs(a, ["v", "r"]), np.sort_complex(sway_yaw), atol=tol)
    np.testing.assert_allclose(_block_eigs(a, ["p", "phi"]), np.sort_complex(roll), atol=tol)


def test_control_effectiveness_matches_reference_and_design_model():
    _, b, _ = linearize("vt690_rev12", speed=1.5)
    assert b[10, 1] == pytest.approx(0.52, abs=0.01)  # q_dot / delta_e, reference 0.52
    assert b[11, 2] == pytest.approx(-0.54, abs=0.01)  # r_dot / delta_r
    _, b_design = design_model("vt690_rev12", speed=1.5)
    # the design B is the fin moment over the diagonal rotational inertia: close to, but not
    # equal to, the full linearisation (which includes the heave/sway coupling through M)
    np.testing.assert_allclose(np.diag(b_design[3:6]), [b[9, 0], b[10, 1], b[11, 2]], rtol=0.05)
    assert np.all(b_design[0:3] == 0)


def test_design_model_structure():
    a, b = design_model("vt690_rev12")
    np.testing.assert_array_equal(a[0:3, 3:6], np.eye(3))
    assert np.count_nonzero(a) == 3
    p = vehicle_params("vt690_rev12")
    expected = p.fin_moment_coefficients() * 1.5**2 / p.rotational_inertia()
    np.testing.assert_allclose(np.diag(b[3:6]), expected)


# ----------------------------------------------------------------------------- fin signs
@pytest.mark.parametrize("name", VEHICLE_PRESETS)
@pytest.mark.parametrize("axis, rate_index, sign", [(0, 9, -1), (1, 10, +1), (2, 11, -1)])
def test_fin_sign_convention(name, axis, rate_index, sign):
    """+5 deg roll -> p_dot < 0; +5 deg elevator -> q_dot > 0 (nose up); +5 deg rudder -> r_dot < 0."""
    point = trim(name, 1.5, 0.0)
    base = euler_state_derivative(point.euler_state, point.virtual_fins, vehicle_params(name), 0.0)
    fins = point.virtual_fins.copy()
    fins[axis] += 5 * DEG
    moved = euler_state_derivative(point.euler_state, fins, vehicle_params(name), 0.0)
    assert sign * (moved[rate_index] - base[rate_index]) > 1e-3


# --------------------------------------------------------------------- simulation checks
def _simulate(
    params: VehicleParams,
    seconds: float,
    dt: float,
    fins_deg=(0, 0, 0),
    beta=0.0,
    euler=(0.0, 0.0, 0.0),
) -> np.ndarray:
    state = make_state(position=(0, 0, 100), euler=euler, velocity=(1.5, 0, 0, 0, 0, 0))
    physical, _ = mix_and_clip(np.deg2rad(fins_deg), params.fin_limit_rad)
    n = int(round(seconds / dt))
    assert rk4_advance(state, pack_params(params), beta, params.thrust(1.5), physical, 0.0, dt, n)
    return state


def test_neutral_straight_run_stays_level():
    params = vehicle_params("vt690_rev12")
    state = _simulate(params, 60.0, 0.01)
    phi, theta, psi = euler_from_quaternion(*state[3:7])
    assert max(abs(phi), abs(theta), abs(psi)) < 1e-12
    assert state[7] == pytest.approx(1.5, abs=1e-9)
    assert state[2] == pytest.approx(100.0, abs=1e-9)
    assert state[0] == pytest.approx(90.0, abs=1e-6)


def test_rk4_converges_at_fourth_order():
    params = vehicle_params("vt690_rev12")
    kwargs = dict(seconds=4.0, fins_deg=(3.0, 10.0, -8.0), beta=0.01, euler=(0.2, 0.1, 0.3))
    ref = _simulate(params, dt=0.00125, **kwargs)
    errors = [
        np.max(np.abs(_simulate(params, dt=dt, **kwargs)[3:13] - ref[3:13]))
        for dt in (0.04, 0.02, 0.01)
    ]
    ratios = errors[0] / errors[1], errors[1] / errors[2]
    # fourth order: halving the step divides the error by 2^4 = 16
    assert all(10.0 < r < 22.0 for r in ratios), (errors, ratios)
    assert errors[2] < 1e-9


def test_quaternion_stays_unit_and_euler_round_trips():
    params = vehicle_params("vt690_rev12")
    state = _simulate(params, 30.0, 0.01, fins_deg=(5.0, 15.0, 15.0))
    assert np.linalg.norm(state[3:7]) == pytest.approx(1.0, abs=1e-12)
    angles = (0.3, -0.7, 2.5)
    again = euler_from_quaternion(*make_state(euler=angles)[3:7])
    np.testing.assert_allclose(again, angles, atol=1e-12)


def test_euler_accelerations_match_finite_differences():
    rng = np.random.default_rng(0)
    for _ in range(20):
        phi, theta = rng.uniform(-1.2, 1.2, 2)
        p, q, r, pd, qd, rd = rng.normal(size=6)
        h = 1e-6
        # advance the Euler angles and body rates along the given derivatives
        rates0 = np.array(euler_rates(phi, theta, p, q, r))
        rates1 = np.array(
            euler_rates(
                phi + h * rates0[0], theta + h * rates0[1], p + h * pd, q + h * qd, r + h * rd
            )
        )
        numeric = (rates1 - rates0) / h
        analytic = euler_accelerations(phi, theta, p, q, r, pd, qd, rd)
        np.testing.assert_allclose(analytic, numeric, rtol=1e-4, atol=1e-4)


def test_restoring_moment_from_cg_below_cb():
    """A rolled, neutral vehicle at rest gets p_dot = -z_G W sin(phi) / I (roll righting)."""
    params = vehicle_params("vt690_rev12")
    phi = 10 * DEG
    state = make_state(euler=(phi, 0.0, 0.0))
    ds = np.empty(STATE_DIM)
    state_derivative(state, pack_params(params), 0.0, 0.0, np.zeros(4), 0.0, ds)
    moment = np.linalg.solve(np.linalg.inv(params.mass_matrix()), ds[7:13])
    assert moment[3] == pytest.approx(-params.z_g * params.weight * np.sin(phi), rel=1e-12)


def test_buoyancy_force_is_vertical_and_proportional():
    params = vehicle_params("vt690_rev12")
    state = make_state()
    ds = np.empty(STATE_DIM)
    state_derivative(state, pack_params(params), 0.01, 0.0, np.zeros(4), 0.0, ds)
    force = np.linalg.solve(np.linalg.inv(params.mass_matrix()), ds[7:13])
    np.testing.assert_allclose(force[0:3], [0, 0, -0.01 * params.weight], atol=1e-12)


def test_mass_matrix_inverse_and_asymmetry():
    params = vehicle_params("vt690_rev12")
    m = params.mass_matrix()
    minv = pack_params(params)[-36:].reshape(6, 6)
    np.testing.assert_allclose(m @ minv, np.eye(6), atol=1e-12)
    # [690-M] X-row cross added masses (docs/vehicle.md, "Cross added masses")
    assert m[0, 1] != m[1, 0]


# ----------------------------------------------------------------------------- fins
def test_fin_mixing_round_trip_and_clipping():
    virtual = np.array([2.0, 5.0, -7.0]) * DEG
    physical, applied = mix_and_clip(virtual, 20 * DEG)
    np.testing.assert_allclose(applied, virtual, atol=1e-15)
    np.testing.assert_allclose(physical, [9 * DEG, -5 * DEG, 7 * DEG, -3 * DEG], atol=1e-15)
    np.testing.assert_allclose(unmix(mix(virtual)), virtual, atol=1e-15)
    big = np.array([15.0, 18.0, -25.0]) * DEG
    physical, applied = mix_and_clip(big, 20 * DEG)
    assert np.all(np.abs(physical) <= 20 * DEG + 1e-15)
    np.testing.assert_allclose(applied, unmix(physical), atol=1e-15)
    assert np.all(np.abs(applied) <= 20 * DEG + 1e-15)
    # inside the admissible set |rudder| + |roll| <= limit, |elevator| + |roll| <= limit the
    # command is reproduced exactly (docs/vehicle.md, "Fin mixing and signs")
    edge = np.array([5.0, 15.0, -15.0]) * DEG
    np.testing.assert_allclose(mix_and_clip(edge, 20 * DEG)[1], edge, atol=1e-15)
    with pytest.raises(ValueError, match="fin_limit_rad"):
        mix_and_clip(big, 0.0)


# ----------------------------------------------------------------------------- parameters
def test_presets_and_errors():
    assert set(VEHICLE_PRESETS) == {"vt690_rev12", "vt690_avl", "remus100_prestero"}
    p = vehicle_params("vt690_rev12")
    assert p.mass == 47.556 and p.N_uudr == -6.9036 and p.fin_limit_deg == 20.0
    assert vehicle_params("remus100_prestero").fin_limit_deg == 13.6
    with pytest.raises(ValueError, match="valid presets"):
        vehicle_params("vt691")
    with pytest.raises(ValueError, match="unknown key"):
        VehicleParams.from_dict({**p.to_dict(), "X_uuu": 1.0})
    with pytest.raises(ValueError, match="mass"):
        p.replace(mass=-1.0)
    assert VehicleParams.from_dict(p.to_dict()) == p


def test_perturbation_is_seeded_and_bounded():
    p = vehicle_params("vt690_rev12")
    a = p.perturbed(np.random.default_rng(5), 0.3)
    b = p.perturbed(np.random.default_rng(5), 0.3)
    assert a == b and a != p
    assert a.mass == p.mass and a.Ixx == p.Ixx
    ratio = a.M_uw / p.M_uw
    assert 0.7 <= ratio <= 1.3
    with pytest.raises(ValueError, match="unknown coefficient"):
        p.scaled_hydrodynamics({"mass": 2.0})


# ----------------------------------------------------------------------------- lane blocks
def _mixed_fleet(n: int, seed: int = 3) -> list[tuple]:
    """n vehicles that differ in everything a lane carries: preset (both Coriolis modes),
    perturbed coefficients, state, buoyancy, thrust, fin command, fin lag (on and off)."""
    rng = np.random.default_rng(seed)
    fleet = []
    for k in range(n):
        params = vehicle_params(VEHICLE_PRESETS[k % len(VEHICLE_PRESETS)])
        params = params.perturbed(rng, 0.3) if k % 2 else params
        state = make_state(
            position=rng.normal(0.0, 10.0, 3),
            euler=rng.uniform(-0.6, 0.6, 3),
            velocity=np.concatenate([[1.5], rng.normal(0.0, 0.1, 5)]),
            fins=rng.uniform(-0.3, 0.3, 4),
        )
        fin_cmd = rng.uniform(-0.35, 0.35, 4)
        tau = 0.0 if k % 3 == 0 else rng.uniform(0.02, 0.2)
        thrust = params.thrust(1.5)
        fleet.append((state, pack_params(params), rng.uniform(-0.02, 0.02), thrust, fin_cmd, tau))
    return fleet


def _packed(fleet: list[tuple]) -> tuple:
    sb, pb, ab, dsb, work = new_block()
    for lane, vehicle in enumerate(fleet):
        pack_lane(lane, *vehicle, sb, pb, ab)
    return sb, pb, ab, dsb, work


@pytest.mark.parametrize("n", [1, 5, LANES])
def test_block_lanes_are_bitwise_single_vehicles(n):
    """The SIMD loop over lanes (and its scalar remainder) computes every lane exactly as a
    block of one: the single env and the batched env cannot drift apart."""
    fleet = _mixed_fleet(n)
    if n >= 3:  # both added-mass Coriolis modes, i.e. both sides of the select in the loop
        assert {v[1][I_CORIOLIS] for v in fleet} == {0.0, 1.0}
    sb, pb, ab, dsb, work = _packed(fleet)
    state_derivative_block(sb, pb, ab, dsb, n)
    for lane, (state, pv, beta, thrust, fin_cmd, tau) in enumerate(fleet):
        expected = np.empty(STATE_DIM)
        state_derivative(state, pv, beta, thrust, fin_cmd, tau, expected)
        got = np.empty(STATE_DIM)
        unpack_lane(lane, dsb, got)
        assert np.array_equal(got, expected), lane

    rk4_block(sb, pb, ab, n, 0.01, 7, work)
    for lane, (state, pv, beta, thrust, fin_cmd, tau) in enumerate(fleet):
        expected = state.copy()
        assert rk4_advance(expected, pv, beta, thrust, fin_cmd, tau, 0.01, 7)
        got = np.empty(STATE_DIM)
        unpack_lane(lane, sb, got)
        assert np.array_equal(got, expected), lane
        if tau == 0.0:  # instantaneous fins jump to the command and are then held
            assert np.array_equal(got[13:17], fin_cmd)


def test_block_lane_does_not_depend_on_its_neighbours():
    """Lane 0 gives the same derivative whatever the other lanes hold, even non-finite values."""
    fleet = _mixed_fleet(LANES)
    sb, pb, ab, dsb, _ = _packed(fleet)
    state_derivative_block(sb, pb, ab, dsb, LANES)
    first = dsb[0::LANES].copy()
    for lane in range(1, LANES):
        sb[7 * LANES + lane] = np.nan
        sb[11 * LANES + lane] = np.inf
    state_derivative_block(sb, pb, ab, dsb, LANES)
    assert np.array_equal(dsb[0::LANES], first)
    assert np.isnan(dsb[7 * LANES + 1])


# ----------------------------------------------------------------------------- fin rate limit
def test_block_lanes_with_rate_limits_are_bitwise_single_vehicles():
    """Lanes with and without a rate limit, with and without a lag, in one block: each lane is
    exactly its own block of one, and the lanes without a limit are exactly the old model."""
    fleet = _mixed_fleet(LANES, seed=8)
    rates = [0.0 if k % 4 == 0 else (10.0 + 20.0 * k) * DEG for k in range(LANES)]
    assert {v[5] > 0 for v, r in zip(fleet, rates, strict=True) if r > 0} == {False, True}
    sb, pb, ab, _, work = new_block()
    for lane, (vehicle, rate) in enumerate(zip(fleet, rates, strict=True)):
        pack_lane(lane, *vehicle, sb, pb, ab, rate)
    rk4_block(sb, pb, ab, LANES, 0.01, 7, work)
    for lane, ((state, pv, beta, thrust, fin_cmd, tau), rate) in enumerate(
        zip(fleet, rates, strict=True)
    ):
        expected = state.copy()
        assert rk4_advance(expected, pv, beta, thrust, fin_cmd, tau, 0.01, 7, rate)
        got = np.empty(STATE_DIM)
        unpack_lane(lane, sb, got)
        assert np.array_equal(got, expected), lane
        if rate == 0.0:
            unlimited = state.copy()
            assert rk4_advance(unlimited, pv, beta, thrust, fin_cmd, tau, 0.01, 7)
            assert np.array_equal(got, unlimited), lane


def _fin_vehicle(fins=(0.0,) * 4):
    params = vehicle_params("vt690_rev12")
    state = make_state(position=(0, 0, 100), velocity=(1.5, 0, 0, 0, 0, 0), fins=fins)
    return state, pack_params(params), 0.0, params.thrust(1.5)


@pytest.mark.parametrize("tau", [0.0, 0.05])
def test_rate_limit_holds_at_every_substep(tau):
    """Random fin commands changing every 10 substeps: no fin moves by more than R h in any
    substep, the limit is active in some, and a fin within reach lands on its command."""
    rate, h = 40 * DEG, 0.01
    state, pv, beta, thrust = _fin_vehicle()
    rng = np.random.default_rng(2)
    largest, reached = 0.0, 0
    for _ in range(60):
        cmd = np.clip(rng.uniform(-25, 25, 4) * DEG, -20 * DEG, 20 * DEG)
        for _ in range(10):
            before = state[13:17].copy()
            assert rk4_advance(state, pv, beta, thrust, cmd, tau, h, 1, rate)
            step = np.abs(state[13:17] - before)
            assert np.all(step <= rate * h * (1 + 1e-12)), step / (rate * h)
            largest = max(largest, float(step.max()))
            reached += int(np.sum(state[13:17] == cmd))
    assert largest == pytest.approx(rate * h, rel=1e-12)  # the limit was active
    if tau == 0.0:
        assert reached > 0  # within reach the fin takes the command itself, no overshoot


def test_rate_limited_step_is_a_ramp_without_overshoot():
    """tau = 0, R = 40 deg/s, a 20 deg step on one fin from 0: the fin moves R h at the start
    of every substep (0.4 deg), so it is at 0.4 k deg after k substeps until it reaches 20 deg
    exactly, and then holds it."""
    rate, h = 40 * DEG, 0.01
    state, pv, beta, thrust = _fin_vehicle()
    cmd = np.array([0.0, 0.0, 20 * DEG, 0.0])
    for k in range(1, 71):
        assert rk4_advance(state, pv, beta, thrust, cmd, 0.0, h, 1, rate)
        assert state[15] == pytest.approx(min(0.4 * k, 20.0) * DEG, abs=1e-13), k
        assert state[15] <= 20 * DEG
        assert state[13] == state[14] == state[16] == 0.0
    assert state[15] == 20 * DEG


def test_rate_limited_lag_follows_the_rate_limited_first_order_servo():
    """tau > 0: the fin obeys fin' = clamp((cmd - fin) / tau, -R, R). From 0 towards 20 deg
    with R = 40 deg/s and tau = 0.05 s it slews at R until cmd - fin = R tau (t1 = 0.45 s, a
    substep boundary, where the discrete model is exact), then decays exponentially."""
    rate, tau, h, c = 40.0, 0.05, 0.01, 20.0
    t1 = (c - rate * tau) / rate
    state, pv, beta, thrust = _fin_vehicle()
    cmd = np.array([0.0, 0.0, c * DEG, 0.0])
    for k in range(1, 101):
        assert rk4_advance(state, pv, beta, thrust, cmd, tau, h, 1, rate * DEG)
        t = k * h
        exact = rate * t if t <= t1 + 1e-12 else c - rate * tau * np.exp(-(t - t1) / tau)
        assert state[15] / DEG == pytest.approx(exact, abs=1e-10), k


@pytest.mark.parametrize("tau", [0.0, 0.05])
def test_huge_rate_limit_is_exactly_no_limit(tau):
    for vehicle in _mixed_fleet(5, seed=4):
        state, pv, beta, thrust, fin_cmd, _ = vehicle
        limited, free = state.copy(), state.copy()
        assert rk4_advance(limited, pv, beta, thrust, fin_cmd, tau, 0.01, 10, 1e6 * DEG)
        assert rk4_advance(free, pv, beta, thrust, fin_cmd, tau, 0.01, 10)
        assert np.array_equal(limited, free)


def test_trim_residual_is_the_euler_state_derivative_bit_for_bit():
    """The trim's compiled residual mixes the fins itself: its numbers must be those of
    euler_state_derivative (NumPy's mix) at the level state, bit for bit, zero fins of either
    sign included (the solve, and so every episode's initial state, depends on them; a
    residual off by one unit in the last place of one fin fails here)."""
    from auv_env.dynamics import analysis
    from auv_env.dynamics.analysis import euler_state_derivative
    from auv_env.dynamics.model import pack_params

    rng = np.random.default_rng(8)
    for name in ("vt690_rev12", "remus100_prestero"):
        params = vehicle_params(name)
        packed = pack_params(params)
        for case in range(200):
            z = rng.normal(0.0, 0.2, size=7)
            z[0] += 1.5
            if case % 4 == 0:
                z[5:7] = [0.0, -0.0] if case % 8 == 0 else [-0.0, 0.0]
            beta = float(rng.uniform(-0.02, 0.02))
            out = np.empty(7)
            analysis._trim_residual(z, packed, beta, params.thrust(1.5), out)
            x12 = np.array([0, 0, 0, z[3], z[4], 0, z[0], z[1], z[2], 0, 0, 0], dtype=float)
            ref = euler_state_derivative(x12, [0.0, z[5], z[6]], params, beta, 1.5, packed)
            expected = np.concatenate([ref[6:12], ref[2:3]])
            assert out.tobytes() == expected.tobytes(), (name, case)
