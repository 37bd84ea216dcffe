"""Sampled-data stability limit of the RKHS-MRAC kernel law: linearised analysis and measurement.

The controller holds u_k for one control period dt (ZOH) and updates the coefficients by one
explicit Euler step, ``A+ = A + dt gamma_f u(z) w^T`` with ``w = B^T P e``, so that
``f_hat(z)`` moves by ``dt gamma_f kappa Bk w`` per step, ``kappa = k(z)^T Ks^{-1} k(z) <= k(0)``.
Around a fixed kernel input z the loop is linear in (plant state, function error)::

    X+     = Phi X + Gamma ((Kx^T C - G C_z) X - f_tilde)       (ZOH of the linearised vehicle)
    f_tilde+ = f_tilde + dt (gamma_f kappa Bk + phi^T M phi I) B^T P C X   (Euler step of (28))

with Phi, Gamma the exact ZOH discretisation of the vehicle linearised at the trim (the true
hydrodynamics, which the controller does not know), C the map to the controller's state x, G =
d f_hat / d z the gradient of what has been learnt (0 for a fresh controller, f_hat = 0) and
``phi^T M phi`` the Kx, Kr laws (10), (11), which act through the same integrator with Bk
replaced by I. The script prints:

1. the *analytical limit*: the smallest gamma_f at which the spectral radius of that loop
   reaches 1, as gamma_f and as ``dt * adaptation_bandwidth`` (the controller's own measure,
   ``dt gamma_f k(0) lambda_max(Bk) ||B^T P B||``), for the worst case kappa = k(0) and for the
   kappa of the operating point; also the same loop with the design model instead of the vehicle
   (what a controller that knows only (27) could compute) and the limit of the gain laws alone;
2. the *small-signal onset*, measured: a fresh controller holds straight-and-level flight with
   no dead zone, a roll command of ``--seed-rad`` for 1 s seeds the lateral (roll-yaw) channel,
   and the growth factor per step of the roll-fin envelope over the second half of the run is
   the measured spectral radius; the onset (growth factor 1) is bisected in gamma_f;
3. the *large-signal onset* on ``--scenario`` (default paper-exp2, the issue's measurement):
   bisection of gamma_f for chatter, i.e. a mean physical fin rate over the last half of the
   run above ``--fin-rate-threshold`` deg/s, or a diverged episode (NonFiniteError,
   termination); stable runs stay below 3 deg/s (except within 1 % of the onset) and
   chattering ones, at the fin limits, exceed 60 deg/s, so the threshold is not critical.
   Unless ``--quick``, also the analytical limit with the gradient G learnt by the end of the
   run at the largest stable gain (the learnt G is what moves this limit above the first);
4. unless ``--quick``: a pitch-only mission at ``--burst-gamma`` (the lateral channel never
   excited), which shows whether a gain that passes 3 survives when nothing teaches G.

    python scripts/sampled_data_limit.py [--quick]

The validation of the controller (``controllers.mrac.settings.MAX_SAMPLED_GAIN``) is raised to infinity
while the script runs, so that gains above it can be measured; :data:`VALIDATION_CONSTANT` names
it.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import math
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg

from auv_env.dynamics.analysis import linearize
from auv_env.env import AUVAttitudeEnv
from auv_env.task.scenarios import SCENARIOS
from controllers.mrac import RKHSMRAC, MRACState, NonFiniteError

#: The validation constant the script lifts (module path and name, one string).
VALIDATION_CONSTANT = "controllers.mrac.settings.MAX_SAMPLED_GAIN"
DEG = math.pi / 180.0
#: Physical fin rate (deg/s, mean over the four fins and the last half of a run) above which a
#: run counts as chattering.
FIN_RATE_THRESHOLD_DPS = 10.0
#: Roll-fin amplitude (rad) below which the small-signal run is in its linear regime.
LINEAR_AMPLITUDE_RAD = 1e-3
#: Length (steps) of the windows of the roll-fin envelope (about 3 periods of the lateral mode).
ENVELOPE_WINDOW = 50


@contextlib.contextmanager
def validation_bypassed(target: str = VALIDATION_CONSTANT) -> Iterator[None]:
    """Set the validation constant ``target`` ("module.NAME") to infinity inside the block."""
    module_name, _, name = target.rpartition(".")
    module = importlib.import_module(module_name)
    old = getattr(module, name)
    setattr(module, name, math.inf)
    try:
        yield
    finally:
        setattr(module, name, old)


def build_policy(env: Any, gamma_f: float, n_centers: int, **settings: Any) -> RKHSMRAC:
    """The default RKHS-MRAC with ``gamma_f`` (needs the validation lifted above its limit)."""
    return RKHSMRAC.from_env(env, n_centers=n_centers, gamma_f=float(gamma_f), **settings)


def sampled_gain(policy: RKHSMRAC, gamma_f: float | None = None) -> float:
    """``dt * adaptation_bandwidth`` of ``policy`` (at ``gamma_f`` instead of its own)."""
    per_gamma = policy.adaptation_bandwidth / policy.settings.gamma_f
    gamma = policy.settings.gamma_f if gamma_f is None else gamma_f
    return policy.design.control_dt * per_gamma * gamma


# --------------------------------------------------------------------------- analysis
@dataclass(frozen=True)
class LoopModel:
    """Linearised sampled-data loop around a trim (module docstring).

    :param dt: control period, s.
    :param phi: (n, n) ZOH transition of the plant.
    :param gamma: (n, 3) ZOH input matrix.
    :param c_x: (6, n) plant state -> controller state x.
    :param c_z: (9, n) plant state -> kernel input z (angles, Euler rates, body velocities).
    :param kx: (6, 3) state gains in u = Kx^T x.
    :param bk: (3, 3) output matrix of the kernel.
    :param btp: (3, 6) B^T P (design B, Lyapunov P).
    :param k0: k(0) of the scalar kernel.
    """

    dt: float
    phi: np.ndarray
    gamma: np.ndarray
    c_x: np.ndarray
    c_z: np.ndarray
    kx: np.ndarray
    bk: np.ndarray
    btp: np.ndarray
    k0: float

    def matrix(
        self,
        gamma_f: float,
        kappa: float,
        gradient: np.ndarray | None = None,
        gain_rate: float = 0.0,
    ) -> np.ndarray:
        """Transition matrix of (plant state, function error).

        :param gamma_f: adaptation gain, 1/s.
        :param kappa: k(z)^T Ks^{-1} k(z) at the operating point.
        :param gradient: (3, 9) d f_hat / d z of the learnt f_hat, or None (0).
        :param gain_rate: phi^T M phi of the Kx, Kr laws, 1/s (0: gain laws not linearised).
        """
        n = self.phi.shape[0]
        feedback = self.kx.T @ self.c_x
        if gradient is not None:
            feedback = feedback - gradient @ self.c_z
        integ = self.dt * (gamma_f * kappa * self.bk + gain_rate * np.eye(3))
        out = np.zeros((n + 3, n + 3))
        out[:n, :n] = self.phi + self.gamma @ feedback
        out[:n, n:] = -self.gamma
        out[n:, :n] = integ @ self.btp @ self.c_x
        out[n:, n:] = np.eye(3)
        return out

    def spectral_radius(self, gamma_f: float, kappa: float, **kw: Any) -> float:
        """Largest |eigenvalue| of :meth:`matrix`."""
        return float(np.max(np.abs(np.linalg.eigvals(self.matrix(gamma_f, kappa, **kw)))))


def _zoh(a: np.ndarray, b: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    n, m = b.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n], block[:n, n:] = a, b
    e = scipy.linalg.expm(block * dt)
    return e[:n, :n], e[:n, n:]


def loop_model(
    policy: RKHSMRAC, env: Any, buoyancy: float = 0.01, design_only: bool = False
) -> LoopModel:
    """The loop of ``policy`` on ``env``'s nominal vehicle linearised at the trim.

    :param buoyancy: buoyancy fraction of the trim (paper-exp2: +0.01, then -0.01).
    :param design_only: use the design model (27) (double integrator) instead of the vehicle.
    """
    base = env.unwrapped
    dt = policy.design.control_dt
    b_design = policy.design.design_b
    if design_only:
        a, b = policy.design.design_a, b_design
        c_x = np.eye(6)
        c_z = np.zeros((9, 6))
        c_z[:6] = np.eye(6)
    else:
        a12, b12, point = linearize(base.nominal_params, base.speed, buoyancy)
        keep = list(range(3, 12))  # phi, theta, psi, u, v, w, p, q, r (positions do not act)
        a, b = a12[np.ix_(keep, keep)], b12[keep]
        phi0, th0 = point.roll, point.pitch
        to_euler = np.array(  # Euler rates = T(phi, theta) [p, q, r] at the trim
            [
                [1.0, math.sin(phi0) * math.tan(th0), math.cos(phi0) * math.tan(th0)],
                [0.0, math.cos(phi0), -math.sin(phi0)],
                [0.0, math.sin(phi0) / math.cos(th0), math.cos(phi0) / math.cos(th0)],
            ]
        )
        c_x = np.zeros((6, 9))
        c_x[:3, :3] = np.eye(3)
        c_x[3:, 6:] = to_euler
        c_z = np.zeros((9, 9))
        c_z[:6] = c_x
        c_z[6:, 3:6] = np.eye(3)
    phi, gam = _zoh(a, b, dt)
    return LoopModel(
        dt=dt,
        phi=phi,
        gamma=gam,
        c_x=c_x,
        c_z=c_z,
        kx=np.asarray(policy.ideal_kx),
        bk=np.asarray(policy.kernel.output_matrix),
        btp=b_design.T @ policy.p,
        k0=float(policy.kernel.scalar.diag_value),
    )


def first_unstable(radius: Callable[[float], float], start: float, rel_tol: float = 1e-4) -> float:
    """Smallest x > 0 with ``radius(x) > 1`` (geometric scan up from ``start``, then bisection).

    :raises RuntimeError: no x up to ``1e6 * start`` is unstable.
    """
    lo, hi = 0.0, start
    while radius(hi) <= 1.0 + 1e-12:
        lo, hi = hi, hi * 1.25
        if hi > 1e6 * start:
            raise RuntimeError(f"the loop stays stable up to {hi:g}")
    while hi - lo > rel_tol * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if radius(mid) <= 1.0 + 1e-12 else (lo, mid)
    return hi


def analytic_limit(
    model: LoopModel, kappa: float, gradient: np.ndarray | None = None, gain_rate: float = 0.0
) -> float:
    """Smallest gamma_f at which the linearised loop is unstable."""
    return first_unstable(
        lambda g: model.spectral_radius(g, kappa, gradient=gradient, gain_rate=gain_rate), 1.0
    )


def gain_law_limit(model: LoopModel, gamma_f: float = 0.0, kappa: float | None = None) -> float:
    """Smallest phi^T M phi (1/s) at which the Kx, Kr laws make the loop unstable.

    :param gamma_f: the kernel law's gain in the same loop (0: the gain laws alone).
    :param kappa: its k^T u (None: k(0)).
    """
    kap = model.k0 if kappa is None else kappa
    return first_unstable(lambda c: model.spectral_radius(gamma_f, kap, gain_rate=c), 0.01)


def heading_error_limit(model: LoopModel, m_x: float, gamma_f: float = 0.0) -> float:
    """Heading error (rad, relative to the command) at which the Kx law with the uniform rate
    ``m_x`` makes the loop unstable (the heading dominates the regressor phi of (10))."""
    return math.sqrt(gain_law_limit(model, gamma_f) / m_x)


def kernel_overlap(policy: RKHSMRAC, z: np.ndarray) -> float:
    """kappa = k(z)^T Ks^{-1} k(z), the factor of k(0) in the function step at z."""
    basis = policy.basis
    kvec = basis.kernel.scalar(np.asarray(z, dtype=float)[None], basis.centers)[0]
    return float(kvec @ (basis.gram_inverse @ kvec))


def learnt_gradient(policy: RKHSMRAC, state: MRACState, z: np.ndarray, h: float = 1e-5):
    """(3, 9) central-difference gradient d f_hat / d z of the learnt f_hat at z."""
    out = np.empty((3, 9))
    for j in range(9):
        dz = np.zeros(9)
        dz[j] = h
        out[:, j] = (policy.f_hat(state, z + dz) - policy.f_hat(state, z - dz)) / (2.0 * h)
    return out


# --------------------------------------------------------------------------- measurement
@dataclass(frozen=True)
class SmallSignalRun:
    """Result of :func:`small_signal_run`.

    :param gamma_f: adaptation gain.
    :param growth: measured growth factor per step of the roll-fin envelope (second half).
    :param peak_rad: largest |roll fin| after the seed, rad (linear regime: < 1e-3).
    :param kappa: kernel overlap at the final kernel input.
    """

    gamma_f: float
    growth: float
    peak_rad: float
    kappa: float

    @property
    def unstable(self) -> bool:
        return self.growth > 1.0


def small_signal_run(
    env: AUVAttitudeEnv,
    gamma_f: float,
    n_centers: int,
    seed_rad: float = 1e-7,
    duration_s: float = 60.0,
) -> SmallSignalRun:
    """Fresh controller, no dead zone, level flight; a ``seed_rad`` roll command for 1 s."""
    policy = build_policy(env, gamma_f, n_centers, dead_zone=0.0)
    commands = [[0.0, seed_rad, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]]
    obs, _ = env.reset(seed=0, options={"duration_s": duration_s, "commands": commands})
    state, roll = None, []
    while True:
        action, state = policy.predict(obs, state)
        obs, _, terminated, truncated, info = env.step(action)
        roll.append(abs(float(info["applied_virtual_rad"][0])))
        if terminated or truncated:
            break
    w = ENVELOPE_WINDOW
    env_max = np.array([max(roll[i : i + w]) for i in range(0, len(roll) - w + 1, w)])
    half = env_max[len(env_max) // 2 :]
    slope = np.polyfit(np.arange(half.size) * w, np.log(np.maximum(half, 1e-300)), 1)[0]
    z = policy.kernel_input(obs)
    return SmallSignalRun(
        float(gamma_f), math.exp(slope), float(max(roll[10:])), kernel_overlap(policy, z)
    )


@dataclass(frozen=True)
class ScenarioRun:
    """Result of :func:`scenario_run`.

    :param gamma_f: adaptation gain.
    :param fin_rate_dps: mean |d fin / dt| of the four physical fins over the last half, deg/s.
    :param saturated: fraction of the last half's steps with a fin at its limit.
    :param diverged: NonFiniteError or a terminated episode.
    :param steps: steps run.
    :param peak_roll_fin_deg: largest |applied roll fin command| over the run, deg.
    :param first_roll_fin_s: first time the roll fin command exceeds 1 deg, s (None: never).
    """

    gamma_f: float
    fin_rate_dps: float
    saturated: float
    diverged: bool
    steps: int
    peak_roll_fin_deg: float
    first_roll_fin_s: float | None

    def chatters(self, threshold_dps: float = FIN_RATE_THRESHOLD_DPS) -> bool:
        return self.diverged or self.fin_rate_dps > threshold_dps


def scenario_run(
    env: AUVAttitudeEnv,
    gamma_f: float,
    n_centers: int,
    duration_s: float,
    commands: list[list[float]] | None = None,
    keep: dict[str, Any] | None = None,
    **settings: Any,
) -> ScenarioRun:
    """Run the default controller at ``gamma_f`` for ``duration_s`` of ``env``'s scenario.

    :param commands: reset-option command rows (None: the scenario's).
    :param keep: if given, receives the policy, final state and observation.
    :param settings: other :class:`MRACSettings` fields (``heading_bound_deg=None``: the gain
        laws without the heading bound, whose sampled-data limit a heading step shows).
    """
    policy = build_policy(env, gamma_f, n_centers, **settings)
    options: dict[str, Any] = {"duration_s": duration_s}
    if commands is not None:
        options["commands"] = commands
    obs, _ = env.reset(seed=0, options=options)
    state, fins, saturated, roll = None, [], [], []
    diverged = False
    while True:
        try:
            action, state = policy.predict(obs, state)
        except NonFiniteError:
            diverged = True
            break
        obs, _, terminated, truncated, info = env.step(action)
        fins.append(np.array(info["fins_rad"], dtype=float))
        saturated.append(bool(info["saturated"]))
        roll.append(abs(float(info["applied_virtual_rad"][0])) / DEG)
        if terminated:
            diverged = True
        if terminated or truncated:
            break
    if keep is not None:
        keep.update(policy=policy, state=state, observation=obs)
    half = len(fins) // 2
    tail = np.array(fins[half:])
    rate = float(np.mean(np.abs(np.diff(tail, axis=0)))) / env.control_dt / DEG
    above = np.flatnonzero(np.array(roll) > 1.0)
    return ScenarioRun(
        float(gamma_f),
        rate,
        float(np.mean(saturated[half:])),
        diverged,
        len(fins),
        max(roll, default=0.0),
        float((above[0] + 1) * env.control_dt) if above.size else None,
    )


def bisect_gain(
    unstable: Callable[[float], bool], low: float, high: float, rel_tol: float
) -> tuple[float, float, list[tuple[float, bool]]]:
    """Geometric bisection of the stability boundary between ``low`` and ``high``.

    :return: (largest stable gain, smallest unstable gain, [(gain, unstable)] in order).
    :raises ValueError: ``low`` is unstable or ``high`` is stable (no bracket).
    """
    log: list[tuple[float, bool]] = []
    for gain, expect in ((low, False), (high, True)):
        result = unstable(gain)
        log.append((gain, result))
        if result != expect:
            raise ValueError(
                f"no bracket: gamma_f={gain:g} is {'unstable' if result else 'stable'}; "
                f"the bisection needs a stable low and an unstable high gain"
            )
    while high / low > 1.0 + rel_tol:
        mid = math.sqrt(low * high)
        result = unstable(mid)
        log.append((mid, result))
        low, high = (low, mid) if result else (mid, high)
    return low, high, log


# --------------------------------------------------------------------------- command line
def _number(low: float, high: float = math.inf, integer: bool = False, unit: str = ""):
    """argparse type: a finite number in [low, high]; argparse prefixes the argument's name."""
    kind = "an integer" if integer else "a number"
    allowed = f"in [{low:g}, {high:g}]" if math.isfinite(high) else f">= {low:g}"
    allowed += f" {unit}" if unit else ""

    def parse(text: str) -> float:
        try:
            value = int(text) if integer else float(text)
        except ValueError:
            value = None
        if value is None or not (math.isfinite(value) and low <= value <= high):
            raise argparse.ArgumentTypeError(f"must be {kind} {allowed}, got {text!r}")
        return value

    return parse


def _choice(allowed: tuple[str, ...]):
    """argparse type: one of ``allowed``."""

    def parse(text: str) -> str:
        if text not in allowed:
            raise argparse.ArgumentTypeError(f"must be one of {list(allowed)}, got {text!r}")
        return text

    return parse


def build_parser() -> argparse.ArgumentParser:
    """The command-line parser (every type error names the argument, the value and the range)."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--quick", action="store_true", help="shorter runs, coarser bisection")
    p.add_argument(
        "--scenario",
        default="paper-exp2",
        type=_choice(SCENARIOS),
        help=f"scenario of the large-signal onset, one of {list(SCENARIOS)}",
    )
    p.add_argument(
        "--duration-s",
        type=_number(20.0, 1300.0, unit="s"),
        default=None,
        help="run length of the large-signal onset, s (default 400, --quick 60)",
    )
    p.add_argument(
        "--n-centers",
        type=_number(1, 20_000, integer=True),
        default=1458,
        help="grid centres of the controller (default 1458, the paper's)",
    )
    p.add_argument(
        "--bracket",
        type=_number(1e-3, unit="1/s"),
        nargs=2,
        default=(320.0, 640.0),
        metavar=("LOW", "HIGH"),
        help="stable and chattering gamma_f of the large-signal bisection (default 320 640)",
    )
    p.add_argument(
        "--rel-tol",
        type=_number(1e-3, 1.0),
        default=None,
        help="relative width at which the bisections stop (default 0.02, --quick 0.05)",
    )
    p.add_argument(
        "--fin-rate-threshold",
        type=_number(0.0, unit="deg/s"),
        default=FIN_RATE_THRESHOLD_DPS,
        help=f"chatter criterion, deg/s (default {FIN_RATE_THRESHOLD_DPS:g})",
    )
    p.add_argument(
        "--seed-rad",
        type=_number(1e-12, 1e-4, unit="rad"),
        default=1e-7,
        help="roll command seeding the small-signal run, rad (default 1e-7)",
    )
    p.add_argument(
        "--burst-gamma",
        type=_number(1e-3, unit="1/s"),
        default=320.0,
        help="gamma_f of the pitch-only check (default 320; skipped with --quick)",
    )
    return p


def parse_args(parser: argparse.ArgumentParser, argv: list[str] | None = None):
    """Parsed arguments with the ``--quick`` defaults filled in."""
    args = parser.parse_args(argv)
    low, high = args.bracket
    if not low < high:
        parser.error(f"argument --bracket: LOW must be below HIGH, got {low:g} {high:g}")
    if args.duration_s is None:
        args.duration_s = 60.0 if args.quick else 400.0
    if args.rel_tol is None:
        args.rel_tol = 0.05 if args.quick else 0.02
    return args


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parse_args(parser, argv)
    t_start = time.perf_counter()
    env = AUVAttitudeEnv(scenario="paper-exp2")
    module_name, _, name = VALIDATION_CONSTANT.rpartition(".")
    validation = float(getattr(importlib.import_module(module_name), name))
    with validation_bypassed():
        probe = build_policy(env, 20.0, 243)
        model = loop_model(probe, env)
        k0 = model.k0
        g_worst = analytic_limit(model, k0)
        g_design = analytic_limit(loop_model(probe, env, design_only=True), k0)
        g_gain = gain_law_limit(model)
        btpb = float(np.linalg.norm(probe.design.design_b.T @ probe.pb, 2))
        print("1. analytical limit (linearised ZOH loop, fresh controller, G = 0)")
        print(
            f"   vehicle at the trim, kappa = k(0):      gamma_f = {g_worst:7.1f}   "
            f"dt * adaptation_bandwidth = {sampled_gain(probe, g_worst):.3f}"
        )
        print(
            f"   design model (27) only, kappa = k(0):   gamma_f = {g_design:7.1f}   "
            f"dt * adaptation_bandwidth = {sampled_gain(probe, g_design):.3f}"
        )
        m_x = max(probe.settings.m_x)
        print(
            f"   Kx, Kr laws alone: phi^T M phi = {g_gain:.1f} 1/s, i.e. dt * "
            f"gain_adaptation_bandwidth = {model.dt * g_gain * btpb:.3f} (default M_x: "
            f"{model.dt * m_x * math.radians(20.0) ** 2 * btpb:.4f} at ||x|| = 20 deg)"
        )
        limits = ", ".join(
            f"{math.degrees(heading_error_limit(model, m_x, g)):.0f} deg at gamma_f = {g:g}"
            for g in (0.0, 20.0, 80.0)
        )
        print(
            f"   heading error (to the command) beyond which the Kx law (M_x = {m_x:g}) makes "
            f"the loop unstable: {limits}"
        )
        print(
            f"   validation {VALIDATION_CONSTANT} = {validation:g}: gamma_f = "
            f"{g_worst * validation / sampled_gain(probe, g_worst):.1f}"
        )

        print("2. small-signal onset (level flight, roll seed, no dead zone), measured")
        n_small = 243 if args.quick else args.n_centers
        runs: dict[float, SmallSignalRun] = {}

        def small_unstable(g: float) -> bool:
            runs[g] = small_signal_run(env, g, n_small, args.seed_rad)
            r = runs[g]
            print(
                f"   gamma_f = {g:7.1f} ({sampled_gain(probe, g):.3f}): growth/step "
                f"{r.growth:.4f}, peak {r.peak_rad:.1e} rad -> "
                f"{'unstable' if r.unstable else 'stable'}",
                flush=True,
            )
            return r.unstable

        try:
            lo, hi, _ = bisect_gain(small_unstable, 0.8 * g_worst, 1.5 * g_worst, args.rel_tol)
        except ValueError as exc:  # only with few centres (small k^T u): say so, do not guess
            print(f"   the onset is not within [0.8, 1.5] x the worst-case limit: {exc}")
            return 1
        kappa = runs[hi].kappa
        g_kappa = analytic_limit(model, kappa)
        print(
            f"   measured onset (N = {n_small}): gamma_f in ({lo:.1f}, {hi:.1f}], "
            f"dt * bandwidth in ({sampled_gain(probe, lo):.3f}, {sampled_gain(probe, hi):.3f}]"
        )
        print(
            f"   analytical at the run's kappa = {kappa / k0:.3f} k(0): gamma_f = {g_kappa:.1f} "
            f"({sampled_gain(probe, g_kappa):.3f}), "
            f"{'inside' if lo < g_kappa <= hi else 'outside'} the measured bracket"
        )

        print(
            f"3. large-signal onset on {args.scenario}, first {args.duration_s:g} s, "
            f"N = {args.n_centers}: chatter = fin rate (last half) > "
            f"{args.fin_rate_threshold:g} deg/s or diverged"
        )
        big_env = AUVAttitudeEnv(scenario=args.scenario)
        kept: dict[float, dict[str, Any]] = {}

        def chatters(g: float) -> bool:
            kept[g] = {}
            r = scenario_run(big_env, g, args.n_centers, args.duration_s, keep=kept[g])
            verdict = r.chatters(args.fin_rate_threshold)
            print(
                f"   gamma_f = {g:7.1f} ({sampled_gain(probe, g):.3f}): fin rate "
                f"{r.fin_rate_dps:6.2f} deg/s, saturated {r.saturated:.2f}, diverged "
                f"{r.diverged} -> {'chatter' if verdict else 'stable'}",
                flush=True,
            )
            return verdict

        low, high = args.bracket
        try:
            s_lo, s_hi, _ = bisect_gain(chatters, low, high, args.rel_tol)
        except ValueError as exc:  # exits with status 2, like the other argument errors
            parser.error(f"argument --bracket: {low:g} {high:g} does not bracket the onset ({exc})")
        print(
            f"   measured onset: gamma_f in ({s_lo:.1f}, {s_hi:.1f}], dt * bandwidth in "
            f"({sampled_gain(probe, s_lo):.3f}, {sampled_gain(probe, s_hi):.3f}]; "
            f"onset / small-signal analytical limit (kappa = k(0)) = "
            f"{math.sqrt(s_lo * s_hi) / g_worst:.2f}"
        )
        if not args.quick:
            k = kept[s_lo]
            z = k["policy"].kernel_input(k["observation"])
            grad = learnt_gradient(k["policy"], k["state"], z)
            kap = kernel_overlap(k["policy"], z)
            g_learnt = analytic_limit(model, kap, gradient=grad)
            print(
                f"   analytical limit with the gradient learnt at gamma_f = {s_lo:.1f} "
                f"(kappa = {kap / k0:.3f} k(0)): gamma_f = {g_learnt:.1f} "
                f"({sampled_gain(probe, g_learnt):.3f})"
            )
            print(
                f"4. pitch-only mission (+-5 deg every 50 s, no yaw steps) at gamma_f = "
                f"{args.burst_gamma:g} ({sampled_gain(probe, args.burst_gamma):.3f})"
            )
            commands = [
                [float(t), 0.0, (5.0 if (t // 50) % 2 == 0 else -5.0) * DEG, 0.0]
                for t in range(0, 500, 50)
            ]
            r = scenario_run(env, args.burst_gamma, args.n_centers, 500.0, commands)
            first = "never" if r.first_roll_fin_s is None else f"at {r.first_roll_fin_s:g} s"
            print(
                f"   500 s: peak roll fin {r.peak_roll_fin_deg:.2g} deg (above 1 deg {first}); "
                f"fin rate (last half) {r.fin_rate_dps:.2f} deg/s, saturated "
                f"{r.saturated:.2f}, diverged {r.diverged}"
            )
    print(f"({time.perf_counter() - t_start:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
