"""Tests of the reference model, the (RKHS-)MRAC policy object and the baselines.

Linear-plant tests simulate the paper's form (27), x_dot = A x + B (delta + f(z)), themselves
(RK4, ZOH over the 0.1 s control period); the env tests run AUVAttitude-v0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pytest
import scipy.linalg

from auv_env.task.observation import OBS_NAMES as auv_env_obs_names
from controllers import (
    RKHSMRAC,
    ClassicMRAC,
    FixedGain,
    MatchingError,
    MRACSettings,
    MRACState,
    PolicyFileError,
    applied_virtual_fins,
)
from controllers.reference_model import (
    discretise_reference_model,
    ideal_gains,
    lyapunov_matrix,
    natural_frequency_for_fin_authority,
    second_order_reference_model,
)

OBS_NAMES = auv_env_obs_names  # the env's own layout
FIN_LIMIT = math.radians(20.0)
B_DIAG = (-1.04, 0.527, -0.539)  # 1/s^2 per rad, the VT 690 design B (contract)


def design_model(b_diag: tuple[float, float, float] = B_DIAG) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of the paper's form (27)."""
    a = np.zeros((6, 6))
    a[:3, 3:] = np.eye(3)
    b = np.zeros((6, 3))
    b[3:, :] = np.diag(b_diag)
    return a, b


@dataclass
class DesignOnlyEnv:
    """The public attributes a controller reads from an AUVAttitude-v0 env (no dynamics)."""

    b_diag: tuple[float, float, float] = B_DIAG
    fin_limit_rad: float = FIN_LIMIT
    control_dt: float = 0.1
    obs_names: tuple[str, ...] = OBS_NAMES

    def design_model(self) -> tuple[np.ndarray, np.ndarray]:
        return design_model(self.b_diag)


def wrap(angle):
    return (np.asarray(angle) + np.pi) % (2 * np.pi) - np.pi


@dataclass
class LinearPlant:
    """x_dot = A x + B (delta + f(z)) with fins mixed and clipped as in the env."""

    f: object = None  # callable z (9,) -> (3,), or None for f = 0
    speed: float = 1.5
    x: np.ndarray = field(default_factory=lambda: np.zeros(6))
    prev: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def kernel_input(self, cmd: np.ndarray) -> np.ndarray:
        x = self.x
        return np.array([x[0], x[1], wrap(x[2] - cmd[2]), x[3], x[4], x[5], self.speed, 0.0, 0.0])

    def observation(self, cmd: np.ndarray) -> np.ndarray:
        x = self.x
        att = np.array([x[0], x[1], wrap(x[2])])
        cmd_w = np.array([cmd[0], cmd[1], wrap(cmd[2])])
        err = att - cmd_w
        err[2] = wrap(err[2])
        return np.concatenate([att, x[3:], [self.speed, 0.0, 0.0], cmd_w, err, self.prev])

    def step(
        self, action: np.ndarray, cmd: np.ndarray, dt: float = 0.1, substeps: int = 10
    ) -> None:
        a, b = design_model()
        delta = applied_virtual_fins(np.clip(action, -1, 1) * FIN_LIMIT, FIN_LIMIT)
        self.prev = delta / FIN_LIMIT
        h = dt / substeps

        def rhs(x: np.ndarray) -> np.ndarray:
            saved, self.x = self.x, x
            f = np.zeros(3) if self.f is None else self.f(self.kernel_input(cmd))
            self.x = saved
            return a @ x + b @ (delta + f)

        x = self.x
        for _ in range(substeps):
            k1 = rhs(x)
            k2 = rhs(x + 0.5 * h * k1)
            k3 = rhs(x + 0.5 * h * k2)
            k4 = rhs(x + h * k3)
            x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        self.x = x


def square_commands(
    t: float, pitch_deg: float = 5.0, yaw_deg: float = 10.0, hold_after: float = np.inf
) -> np.ndarray:
    """Paper-style alternating pitch and yaw steps, frozen after ``hold_after`` seconds."""
    t = min(t, hold_after)
    pitch = math.radians(pitch_deg) * (1 if int(t // 30) % 2 == 0 else -1)
    yaw = math.radians(yaw_deg) * (1 if int(t // 45) % 2 == 0 else -1)
    return np.array([0.0, pitch, yaw])


def simulate(policy, plant: LinearPlant, duration: float, commands=square_commands):
    """Closed loop on the linear plant; returns (errors ||x - x_r||, states, actions)."""
    state, errors, states, actions = None, [], [], []
    for k in range(int(round(duration / 0.1))):
        cmd = commands(0.1 * k)
        action, state = policy.predict(plant.observation(cmd), state)
        plant.step(action, cmd)
        errors.append(np.linalg.norm(policy.tracking_error(state, plant.observation(cmd))))
        states.append(state)
        actions.append(action)
    return np.array(errors), states, np.array(actions)


def small_policy(**settings) -> RKHSMRAC:
    return RKHSMRAC.from_env(DesignOnlyEnv(), n_centers=settings.pop("n_centers", 81), **settings)


# --------------------------------------------------------------------- reference model, (13), (14)
def test_lyapunov_residual() -> None:
    policy = FixedGain.from_env(DesignOnlyEnv())
    a_r, p, q = policy.reference_model.a_r, policy.p, policy.q
    residual = a_r.T @ p + p @ a_r + q  # (13)
    assert np.linalg.norm(residual) <= 1e-10 * np.linalg.norm(q)
    assert np.allclose(p, p.T) and np.min(np.linalg.eigvalsh(p)) > 0.0
    with pytest.raises(ValueError, match="Hurwitz"):
        lyapunov_matrix(np.eye(6), np.eye(6))


def test_matching_residual_and_unmatchable_design() -> None:
    a, b = design_model()
    model = second_order_reference_model([0.9, 0.6, 0.5], 0.9)
    kx, kr = ideal_gains(a, b, model.a_r, model.b_r)
    assert np.linalg.norm(a + b @ kx.T - model.a_r) < 1e-12  # (14)
    assert np.linalg.norm(b @ kr.T - model.b_r) < 1e-12
    b_bad = b.copy()
    b_bad[5, 2] = 0.0  # the rudder no longer acts on the yaw acceleration
    with pytest.raises(MatchingError, match="full column rank"):
        ideal_gains(a, b_bad, model.a_r, model.b_r)
    b_bad[2, 2] = 1.0  # full rank again, but A_r - A is not in range(B)
    with pytest.raises(MatchingError, match="cannot match"):
        ideal_gains(a, b_bad, model.a_r, model.b_r)


def test_discretisation_equals_continuous_solution() -> None:
    a, b = design_model()
    model = second_order_reference_model([0.9, 0.6, 0.5], [0.9, 0.8, 0.7])
    disc = discretise_reference_model(model, b, 0.1)
    rng = np.random.default_rng(0)
    x0, r, hedge = rng.normal(size=6), rng.normal(size=3), rng.normal(size=3)
    # closed form with constant inputs: x(t) = e^{At} x0 + A^{-1} (e^{At} - I) (B_r r + B h)
    phi = scipy.linalg.expm(model.a_r * 0.1)
    forced = np.linalg.solve(model.a_r, (phi - np.eye(6)) @ (model.b_r @ r + b @ hedge))
    exact = phi @ x0 + forced
    assert np.allclose(
        disc.a_d @ x0 + disc.b_d_r @ r + disc.b_d_hedge @ hedge, exact, rtol=1e-12, atol=1e-14
    )


def test_reference_model_fin_authority() -> None:
    omega = natural_frequency_for_fin_authority(B_DIAG, FIN_LIMIT, np.radians([10, 10, 20]), 0.4)
    # peak fin of a command step with the ideal gains: w^2 dr / |b| = usable * limit
    assert np.allclose(omega**2 * np.radians([10, 10, 20]) / np.abs(B_DIAG), 0.4 * FIN_LIMIT)
    policy = FixedGain.from_env(DesignOnlyEnv())
    assert np.allclose(policy.reference_model.natural_frequency, omega)
    # a paper-size step (pitch 10 deg, yaw 20 deg) on f = 0: fins stay within the limit unsaturated
    plant = LinearPlant()
    plant.x[1], plant.x[2] = math.radians(-5), math.radians(-10)
    _, _, actions = simulate(policy, plant, 20.0, commands=lambda t: np.radians([0.0, 5.0, 10.0]))
    assert np.max(np.abs(actions)) <= 0.41 and np.max(np.abs(actions)) > 0.3


def test_fin_mixing_matches_env() -> None:
    fins = pytest.importorskip("auv_env.fins")
    rng = np.random.default_rng(1)
    virtual = rng.uniform(-0.6, 0.6, size=(200, 3))
    assert np.allclose(
        applied_virtual_fins(virtual, FIN_LIMIT), fins.mix_and_clip(virtual, FIN_LIMIT)[1]
    )


# --------------------------------------------------------------------- update law and diagnostics
def test_kronecker_reduced_law_equals_gram_weighted_law() -> None:
    """One adaptation step of A equals gamma dt G^{-1} Phi of (28) with G = Ks (x) Bk."""
    policy = small_policy(n_centers=27, m_x=0.0, m_r=0.0, dead_zone=0.0)
    cmd = np.array([0.0, 0.05, 0.1])
    plant = LinearPlant()
    _, state0 = policy.predict(plant.observation(cmd))  # e = 0 at the first step: A stays 0
    assert not np.any(state0.coefficients)
    plant.x = np.array([0.02, -0.03, 0.05, 0.01, -0.02, 0.01])
    obs = plant.observation(cmd)
    e = policy.tracking_error(state0, obs)
    assert np.linalg.norm(e) > 0.0
    _, state1 = policy.predict(obs, state0)
    w = policy.pb.T @ e
    z = policy.kernel_input(obs)
    basis = policy.basis
    gram = basis.explicit_gram()  # centre-major, as the coefficient ordering
    phi = np.kron(basis.kernel_vector(z), basis.kernel.output_matrix @ w)  # Phi of (28)
    expected = policy.settings.gamma_f * 0.1 * np.linalg.solve(gram, phi)
    assert np.allclose(state1.coefficients[0].reshape(-1), expected, rtol=1e-8, atol=1e-14)


def test_rkhs_norm_tracking_and_power_function() -> None:
    policy = small_policy(n_centers=81, dead_zone=0.0)
    errors, states, _ = simulate(
        policy, LinearPlant(f=lambda z: np.array([0.01, -0.03, 0.02])), 30.0
    )
    final = states[-1]
    coef = final.coefficients[0]
    ks = policy.basis.scalar_gram(include_jitter=True)
    exact = np.trace(policy.kernel.output_matrix @ coef.T @ ks @ coef)
    assert final.rkhs_norm_sq[0] == pytest.approx(exact, rel=1e-9)
    # at a centre P_s^2 = jitter k(0) (the jittered Gram), i.e. zero up to the jitter
    jitter_floor = math.sqrt(policy.settings.jitter * policy.settings.amplitude)
    assert np.all(policy.power_function(policy.centers[:5]) <= 1.001 * jitter_floor)
    z = np.array([0.05, -0.1, 0.0, 0.01, 0.0, 0.0, 1.5, 0.0, 0.02])
    p_s = policy.power_function(z)
    assert 0.0 < p_s <= math.sqrt(policy.settings.amplitude)
    assert policy.power_function(z, operator=True) == pytest.approx(math.sqrt(1.5) * p_s)
    a = np.array([1.0, 0.0, 0.0])
    assert policy.power_function(z, direction=a, operator=True) == pytest.approx(p_s)


def test_ultimate_bound_quantities() -> None:
    policy = small_policy(n_centers=81, rkhs_norm_bound=2.0)
    rng = np.random.default_rng(2)
    low, high = policy.settings.box()
    samples = rng.uniform(low, high, size=(300, 9))
    coef = rng.normal(scale=0.05, size=(81, 3))

    def inside(z):
        return np.atleast_2d(
            policy.basis.kernel.scalar(z, policy.centers) @ coef @ policy.kernel.output_matrix
        )

    ub = policy.ultimate_bound(samples, inside)
    assert ub.c_empirical == pytest.approx(0.0, abs=1e-8)  # f in H_N: Pi_N f = f
    assert ub.comparison == "interpolant"
    assert ub.comparison_rkhs_norm == pytest.approx(
        math.sqrt(policy.basis.rkhs_norm_sq(coef)), rel=1e-6
    )
    sup_p = float(np.max(policy.power_function(samples)))
    assert ub.c_apriori == pytest.approx(2.0 * math.sqrt(1.5) * sup_p)  # Corollary 1
    pb_norm = np.linalg.norm(policy.pb, 2)
    assert ub.dead_zone_apriori == pytest.approx(2 * pb_norm * ub.c_apriori / 1.0)  # (16), Q = I
    eig = np.linalg.eigvalsh(policy.p)
    assert ub.ultimate_bound_apriori == pytest.approx(
        max(ub.dead_zone, ub.dead_zone_apriori) * math.sqrt(eig[-1] / eig[0])
    )
    assert policy.with_dead_zone(ub.dead_zone_apriori).settings.dead_zone == ub.dead_zone_apriori
    outside = lambda z: np.sin(np.atleast_2d(z)[:, :3] * 7.0)  # noqa: E731
    values = outside(samples)
    ub_ls = policy.ultimate_bound(samples, values)
    assert ub_ls.comparison == "least-squares" and ub_ls.c_empirical > 0.0


# ------------------------------------------------------------- closed loop on the linear plant (27)
def test_linear_plant_with_f_in_rkhs_ends_inside_dead_zone() -> None:
    policy = small_policy(n_centers=81, dead_zone=0.004, rkhs_norm_bound=None)
    rng = np.random.default_rng(3)
    coef = rng.normal(size=(81, 3))
    kernel, centres, bk = policy.basis.kernel.scalar, policy.centers, policy.kernel.output_matrix

    def f_true(z):
        return (kernel(z, centres) @ coef @ bk)[0]

    scale = 0.05 / np.max(np.abs(f_true(np.array(policy.settings.box_center))))
    coef *= scale  # |f| about 0.05 rad of fin near the operating point
    hold = lambda t: square_commands(t, hold_after=150.0)  # noqa: E731
    errors, states, _ = simulate(policy, LinearPlant(f=f_true), 240.0, commands=hold)
    assert errors[-1] < policy.settings.dead_zone  # Prop. 1 with C = 0
    assert np.max(errors[-300:]) < policy.settings.dead_zone * 1.5
    fixed_errors, _, _ = simulate(
        FixedGain.from_env(DesignOnlyEnv()), LinearPlant(f=f_true), 240.0, commands=hold
    )
    assert fixed_errors[-1] > 3 * policy.settings.dead_zone  # the uncertainty matters


def test_hedging_keeps_parameters_bounded_under_saturation() -> None:
    """A 120 deg heading step saturates the fins; hedging keeps Kx, Kr and f_hat near their
    ideal values, while ignoring the saturation winds them up to the gain box and norm bound."""
    big_step = lambda t: np.radians([0.0, 15.0 if t > 5 else 0.0, 120.0 if t > 5 else 0.0])  # noqa: E731
    f_const = lambda z: np.array([0.0, -0.08, 0.03])  # noqa: E731
    drift, norm = {}, {}
    for mode in ("hedge", "none"):
        policy = small_policy(n_centers=81, saturation=mode)
        _, states, actions = simulate(policy, LinearPlant(f=f_const), 60.0, commands=big_step)
        assert np.sum(np.max(np.abs(actions), axis=1) >= 0.999) > 10  # the fins saturate
        gains = np.array([s.gains[0] for s in states])
        drift[mode] = np.max(np.abs(gains - policy.ideal_gains))
        norm[mode] = max(s.rkhs_norm_sq[0] for s in states)
        assert norm[mode] <= policy.settings.rkhs_norm_bound**2 * (1 + 1e-12)  # backstop holds
    assert drift["hedge"] < 0.2 * drift["none"]
    assert norm["hedge"] < 0.1 * norm["none"]


# --------------------------------------------------------------------- the policy object
def _few_steps(policy, n_steps: int = 15, seed: int = 0):
    plant = LinearPlant(f=lambda z: np.array([0.01, -0.04, 0.02]))
    plant.x = np.random.default_rng(seed).normal(scale=0.03, size=6)
    state, observations = None, []
    for k in range(n_steps):
        cmd = square_commands(0.1 * k + 25.0 * seed)
        obs = plant.observation(cmd)
        observations.append(obs)
        action, state = policy.predict(obs, state)
        plant.step(action, cmd)
    return state, observations


def test_predict_is_pure_and_arrays_read_only() -> None:
    policy = small_policy(dead_zone=0.0)
    state, observations = _few_steps(policy)
    before = state.copy()
    obs = observations[-1]
    action1, new1 = policy.predict(obs, state)
    action2, new2 = policy.predict(obs, state)
    for name in MRACState.ARRAY_FIELDS:
        assert np.array_equal(getattr(state, name), getattr(before, name))
        assert np.array_equal(getattr(new1, name), getattr(new2, name))
    assert (
        np.array_equal(action1, action2) and action1.shape == (3,) and action1.dtype == np.float32
    )
    assert not np.array_equal(new1.coefficients, state.coefficients)
    with pytest.raises(ValueError):
        state.coefficients[0, 0, 0] = 1.0


def test_episode_start_resets_and_batched_equals_per_env() -> None:
    policy = small_policy(dead_zone=0.0)
    state, observations = _few_steps(policy)
    obs = observations[3]
    fresh_action, fresh_state = policy.predict(obs)
    reset_action, reset_state = policy.predict(obs, state, episode_start=np.array([True]))
    assert np.array_equal(fresh_action, reset_action)
    for name in MRACState.ARRAY_FIELDS:
        assert np.array_equal(getattr(fresh_state, name), getattr(reset_state, name))
    # two envs in one batch == each env alone
    seqs = [_few_steps(policy, 12, seed)[1] for seed in (0, 1)]
    single = [None, None]
    batch = None
    for k in range(12):
        obs_b = np.stack([seqs[0][k], seqs[1][k]])
        start = np.array([k == 0, k == 0 or k == 6])
        act_b, batch = policy.predict(obs_b, batch, episode_start=start)
        assert act_b.shape == (2, 3)
        for i in range(2):
            act_i, single[i] = policy.predict(
                obs_b[i : i + 1], single[i], episode_start=start[i : i + 1]
            )
            assert act_i.shape == (1, 3)
            assert np.array_equal(act_b[i], act_i[0])  # the same compiled law, env by env
    for i in range(2):
        for name in MRACState.ARRAY_FIELDS:
            assert np.array_equal(getattr(batch, name)[i], getattr(single[i], name)[0])


@pytest.mark.parametrize(
    "settings",
    [
        {"dead_zone": 0.003},
        {"dead_zone": 0.003, "saturation": "freeze", "leakage": 0.3, "rkhs_norm_bound": 0.05},
        {"use_kernel": False, "dead_zone": 0.003},
    ],
)
def test_batch_of_n_equals_n_single_env_runs(settings) -> None:
    """A batch of n envs gives bit for bit what n single-env predicts give, while some envs
    adapt and others sit in the dead zone, with resets; envs that do not adapt keep their
    parameter rows, and a step in which no env adapts shares the parameter arrays."""
    cls = RKHSMRAC if settings.get("use_kernel", True) else ClassicMRAC
    settings = {k: v for k, v in settings.items() if k != "use_kernel"}
    policy = (
        small_policy(n_centers=81, **settings)
        if cls is RKHSMRAC
        else ClassicMRAC.from_env(DesignOnlyEnv(), **settings)
    )
    n, steps = 4, 40
    seqs = [_few_steps(policy, steps, seed)[1] for seed in range(n)]
    single, batch = [None] * n, None
    mixed = 0
    for k in range(steps):
        obs_b = np.stack([seqs[i][k] for i in range(n)])
        start = np.array([k == 0, k == 0, k in (0, 17), k in (0, 30)])
        before = batch
        act_b, batch = policy.predict(obs_b, batch, episode_start=start)
        adapted = []
        for i in range(n):
            act_i, single[i] = policy.predict(seqs[i][k], single[i], episode_start=start[i : i + 1])
            assert np.array_equal(act_b[i], act_i)
            for name in MRACState.ARRAY_FIELDS:
                assert np.array_equal(getattr(batch, name)[i], getattr(single[i], name)[0])
            adapted.append(
                k > 0 and not start[i] and batch.adapting_steps[i] > before.adapting_steps[i]
            )
            if k > 0 and not start.any() and not adapted[i]:  # a frozen env keeps its row
                assert np.array_equal(batch.gains[i], before.gains[i])
                assert np.array_equal(batch.coefficients_t[i], before.coefficients_t[i])
        mixed += any(adapted) and not all(adapted)
        assert not any(getattr(batch, name).flags.writeable for name in MRACState.ARRAY_FIELDS)
    assert mixed > 0  # some steps had adapting and non-adapting envs side by side
    frozen = policy.with_dead_zone(1e9)  # nothing adapts: the parameter arrays are shared
    _, again = frozen.predict(np.stack([seqs[i][-1] for i in range(n)]), batch)
    assert again.gains is batch.gains and again.coefficients_t is batch.coefficients_t


def test_save_load_round_trip_and_errors(tmp_path) -> None:
    policy = small_policy(dead_zone=0.001, gamma_f=15.0)
    state, observations = _few_steps(policy)
    path = policy.save(tmp_path / "policy.npz", state)
    loaded = RKHSMRAC.load(path, env=DesignOnlyEnv())
    assert loaded.settings == policy.settings
    assert np.array_equal(loaded.centers, policy.centers)
    for name in MRACState.ARRAY_FIELDS:
        assert np.array_equal(getattr(loaded.saved_state, name), getattr(state, name))
    a1, s1 = policy.predict(observations[-1], state)
    a2, s2 = loaded.predict(observations[-1], loaded.saved_state)
    assert np.array_equal(a1, a2) and np.array_equal(s1.coefficients, s2.coefficients)
    with pytest.raises(PolicyFileError, match="'RKHSMRAC' policy, not 'ClassicMRAC'"):
        ClassicMRAC.load(path)
    with pytest.raises(PolicyFileError, match="fin_limit_rad"):
        RKHSMRAC.load(path, env=DesignOnlyEnv(fin_limit_rad=math.radians(15)))
    with pytest.raises(PolicyFileError, match="design_b"):
        RKHSMRAC.load(path, env=DesignOnlyEnv(b_diag=(-1.0, 0.5, -0.5)))
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files}
    arrays["centres"] = arrays["centres"] + 1e-9
    corrupt = tmp_path / "corrupt.npz"
    np.savez(corrupt, **arrays)
    with pytest.raises(PolicyFileError, match="'centres' does not match its checksum"):
        RKHSMRAC.load(corrupt)
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(PolicyFileError, match="not a readable policy file"):
        RKHSMRAC.load(tmp_path / "junk.npz")
    baseline = FixedGain.from_env(DesignOnlyEnv())
    assert FixedGain.load(baseline.save(tmp_path / "fixed")).settings == baseline.settings


def test_bad_inputs_raise_clear_errors() -> None:
    policy = small_policy()
    obs = LinearPlant().observation(np.zeros(3))
    with pytest.raises(ValueError, match=r"shape \(18,\) or \(n, 18\)"):
        policy.predict(obs[:17])
    bad = obs.copy()
    bad[1] = np.nan
    with pytest.raises(ValueError, match="non-finite entries in \\['pitch'\\]"):
        policy.predict(bad)
    _, state = policy.predict(obs)
    with pytest.raises(ValueError, match="n_envs=1"):
        policy.predict(np.stack([obs, obs]), state)
    with pytest.raises(ValueError, match="episode_start must have shape"):
        policy.predict(obs, state, episode_start=np.array([True, False]))
    with pytest.raises(ValueError, match="unknown MRAC setting"):
        small_policy(gamma=3.0)
    with pytest.raises(ValueError, match="saturation must be one of"):
        MRACSettings(saturation="clip")
    with pytest.raises(ValueError, match="lacks"):
        FixedGain.from_env(DesignOnlyEnv(obs_names=OBS_NAMES[:6]))
    with pytest.raises(ValueError, match="centers must be"):
        RKHSMRAC.from_env(DesignOnlyEnv(), centers="random")


def test_heading_unwrap_has_no_jumps() -> None:
    """Crossing +-pi: e stays continuous and the command frame follows the heading."""
    policy = ClassicMRAC.from_env(DesignOnlyEnv())
    plant = LinearPlant()
    plant.x[2] = math.radians(175.0)
    turn = lambda t: np.array([0.0, 0.0, math.radians(175.0 + 20.0)])  # noqa: E731
    errors, states, _ = simulate(policy, plant, 30.0, commands=turn)
    assert np.max(errors) < math.radians(21.0)  # no 2 pi jump
    assert abs(plant.x[2] - math.radians(195.0)) < math.radians(1.0)
    assert abs(states[-1].yaw_unwrapped[0] - math.radians(20.0)) < math.radians(1.0)


def test_p_greedy_and_explicit_centers() -> None:
    env = DesignOnlyEnv()
    rng = np.random.default_rng(4)
    low, high = MRACSettings().box()
    candidates = rng.uniform(low, high, size=(400, 9))
    greedy = RKHSMRAC.from_env(env, n_centers=30, centers="p-greedy", candidates=candidates)
    assert greedy.n_centers == 30
    explicit = RKHSMRAC.from_env(env, centers=greedy.centers)
    assert np.array_equal(explicit.centers, greedy.centers)


# --------------------------------------------------------------------- AUVAttitude-v0
@pytest.fixture(scope="module")
def gym_env_module():
    gym = pytest.importorskip("gymnasium")
    pytest.importorskip("auv_env")
    return gym


def run_episode(gym, policy, scenario: str = "paper-exp1", duration: float = 300.0) -> float:
    """Mean ||x - x_r|| over an env episode (errors against the controller's reference model)."""
    env = gym.make("AUVAttitude-v0", scenario=scenario)
    obs, _ = env.reset(seed=0, options={"duration_s": duration})
    state, errors = None, []
    while True:
        action, state = policy.predict(obs, state)
        obs, _, terminated, truncated, _ = env.step(action)
        errors.append(np.linalg.norm(policy.tracking_error(state, obs)))
        if terminated or truncated:
            break
    assert not terminated
    return float(np.mean(errors))


@pytest.fixture(scope="module")
def exp1_errors(gym_env_module):
    gym = gym_env_module
    env = gym.make("AUVAttitude-v0", scenario="paper-exp1")
    return {
        "rkhs_1458": run_episode(gym, RKHSMRAC.from_env(env)),
        "rkhs_27": run_episode(gym, RKHSMRAC.from_env(env, n_centers=27)),
        "rkhs_243": run_episode(gym, RKHSMRAC.from_env(env, n_centers=243)),
        "fixed": run_episode(gym, FixedGain.from_env(env)),
        "classic": run_episode(gym, ClassicMRAC.from_env(env)),
    }


@pytest.mark.slow
def test_env_rkhs_beats_baselines(exp1_errors) -> None:
    assert exp1_errors["rkhs_1458"] < 0.5 * exp1_errors["classic"]
    assert exp1_errors["classic"] < exp1_errors["fixed"]


@pytest.mark.slow
def test_env_error_falls_with_number_of_centers(exp1_errors) -> None:
    """Fig. 1's trend on a shortened paper-exp1 (27 -> 243 -> 1458 grid centres)."""
    assert exp1_errors["rkhs_27"] > exp1_errors["rkhs_243"] > exp1_errors["rkhs_1458"]


@pytest.mark.slow
def test_env_adaptation_bandwidth_below_control_rate(gym_env_module) -> None:
    env = gym_env_module.make("AUVAttitude-v0")
    policy = RKHSMRAC.from_env(env, n_centers=27)
    dt = env.unwrapped.control_dt
    assert policy.adaptation_bandwidth < 0.5 / dt
    # regressor of the paper's manoeuvres in the command frame: heading error 20 deg, 5 deg pitch
    assert max(policy.gain_adaptation_bandwidth(math.radians(20.0), math.radians(5.0))) < 0.1 / dt


def test_env_evaluate_policy_dummy_vec_env(gym_env_module) -> None:
    gym = gym_env_module
    evaluation = pytest.importorskip("stable_baselines3.common.evaluation")
    from stable_baselines3.common.env_util import make_vec_env

    venv = make_vec_env("AUVAttitude-v0", n_envs=2, env_kwargs={"scenario": "paper-exp1"})
    venv.set_options({"duration_s": 5.0})
    policy = RKHSMRAC.from_env(venv, n_centers=81)
    rewards, lengths = evaluation.evaluate_policy(
        policy, venv, n_eval_episodes=2, return_episode_rewards=True
    )
    assert lengths == [50, 50] and all(np.isfinite(rewards))
    single = gym.make("AUVAttitude-v0", scenario="paper-exp1")
    from gymnasium.wrappers import TimeLimit

    wrapped = TimeLimit(single, max_episode_steps=30)
    mean, _ = evaluation.evaluate_policy(
        FixedGain.from_env(wrapped), wrapped, n_eval_episodes=1, warn=False
    )
    assert np.isfinite(mean)


def test_kernel_input_heading_is_wrapped_when_the_command_runs_ahead() -> None:
    """Two +150 deg heading steps before the vehicle turns: the unwrapped command is 300 deg
    ahead of a vehicle at 16 deg. The control path's kernel input must be the wrapped -284 deg
    = +76 deg (inside the centre box), the value of the stateless diagnostic ``kernel_input``;
    the unwrapped -284 deg would lie far outside the box, where k(z) ~ 0."""
    from controllers.mrac import law

    policy = small_policy()
    obs = np.zeros(18, dtype=np.float64)
    gather = policy._layout.gather
    obs[gather[2]] = math.radians(16.0)  # heading
    obs[gather[8]] = wrap(math.radians(300.0))  # heading command, observed wrapped (-60 deg)
    signals = np.zeros((1, 10))
    signals[0, 7] = math.radians(10.0)  # unwrapped heading of the previous step
    signals[0, 8] = math.radians(300.0)  # unwrapped command: two +150 deg steps
    z = np.empty(9)
    code = law.kernel_input(obs, gather, signals, policy._step.consts, z, True)
    assert code in (law.INSIDE_DEAD_ZONE, law.OUTSIDE_DEAD_ZONE)
    assert z[2] == pytest.approx(math.radians(76.0), abs=1e-12)
    assert z[2] == pytest.approx(policy.kernel_input(obs)[2], abs=1e-12)


def test_the_old_centre_spellings_keep_working_and_warn() -> None:
    """Identifiers spell "center"; the names users had before still work, with a warning."""
    import gymnasium as gym

    import auv_env  # noqa: F401
    import controllers.mrac as mrac
    from controllers.mrac import MRACPolicy
    from controllers.mrac import policy as policy_module

    env = gym.make("AUVAttitude-v0")
    policy = RKHSMRAC.from_env(env, n_centers=243)
    policy_module._WARNED.clear()
    with pytest.warns(DeprecationWarning, match="n_centres is now MRACPolicy.n_centers"):
        assert policy.n_centres == policy.n_centers == 243
    with pytest.warns(DeprecationWarning, match="centres is now MRACPolicy.centers"):
        np.testing.assert_array_equal(policy.centres, policy.centers)
    with pytest.warns(DeprecationWarning, match="MAX_CENTRES is now MAX_CENTERS"):
        assert mrac.MAX_CENTRES == mrac.MAX_CENTERS
    rebuilt = MRACPolicy(policy.settings, policy.design, centres=policy.centers)
    assert rebuilt.n_centers == 243
    with pytest.raises(ValueError, match="give centers"):
        MRACPolicy(policy.settings, policy.design, policy.centers, centres=policy.centers)
    with pytest.raises(AttributeError, match="no attribute 'MAX_CENTRS'"):
        mrac.MAX_CENTRS  # noqa: B018
