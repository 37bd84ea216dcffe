"""The policy: :class:`MRACPolicy` (one implementation for the RKHS-MRAC and the baselines) and
:class:`RKHSMRAC`, the paper's controller (the ``controllers.mrac`` docstring has the law).

The policy builds the design (reference model (7), P of (13), the ideal gains (14)), the
gain box and the kernel space, and delegates: the control step to :mod:`controllers.mrac.step`
(which runs the compiled law of :mod:`controllers.mrac.law`), the bounds of sec III to
:mod:`controllers.mrac.bounds` and files to :mod:`controllers.mrac.files`.
"""

from __future__ import annotations

import inspect
import math
import warnings
from dataclasses import replace
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from controllers.basis import KernelBasisLike, OutputKernelLike, kernel_expansion
from controllers.mrac import law as _law
from controllers.mrac import settings as _settings
from controllers.mrac.bounds import UltimateBound, dead_zone_lower_bound, ultimate_bound
from controllers.mrac.design import EnvDesign, _layout, env_design, env_fin_rate_limit
from controllers.mrac.files import load_policy, save_policy
from controllers.mrac.kernel_space import basis_for, build_basis
from controllers.mrac.settings import (
    PRODUCT_KERNEL,
    MRACSettings,
    noise_aware_settings,
    strict_paper_settings,
)
from controllers.mrac.state import MRACState, _readonly
from controllers.mrac.step import LawStep
from controllers.product_basis import ProductMatern52
from controllers.reference_model import (
    DiscreteReferenceModel,
    ReferenceModel,
    discretise_reference_model,
    ideal_gains,
    lyapunov_matrix,
    natural_frequency_for_fin_authority,
    second_order_reference_model,
)

__all__ = ["MRACPolicy", "RKHSMRAC"]

Array = NDArray[np.float64]
_TWO_PI = 2.0 * math.pi
_NO_CENTERS = _readonly(np.zeros((0, 9)))
_MISSING = object()
_BASIS_MEMBERS = tuple(
    name for name in vars(KernelBasisLike) if not name.startswith("_") and name != "__init__"
)


class MRACPolicy:
    """Model-reference adaptive controller with an optional RKHS kernel term (module docstring).

    Use the ``from_env`` constructors of :class:`RKHSMRAC`, ``FixedGain`` or ``ClassicMRAC``.

    :param settings: design settings.
    :param design: env design information (:func:`env_design`).
    :param centers: (N, 9) kernel centres in kernel-input units (required iff use_kernel,
        unless ``basis`` is given); a full tensor grid for ``kernel="product"``.
    :param basis: the kernel basis itself (:mod:`controllers.basis`) instead of ``centers``,
        e.g. that of another policy with the same kernel settings; it must have the settings'
        kernel (product or not, amplitude, Bk).
    """

    #: Name stored in saved files; subclasses override.
    kind: ClassVar[str] = "MRACPolicy"

    def __init__(
        self,
        settings: MRACSettings,
        design: EnvDesign,
        centers: ArrayLike | None = None,
        *,
        basis: KernelBasisLike | None = None,
        centres: ArrayLike | None = None,
    ) -> None:
        if centres is not None:  # the package's earlier spelling
            _renamed("centres", "centers")
            if centers is not None:
                raise ValueError("give centers (or its old name centres), not both")
            centers = centres
        if not isinstance(settings, MRACSettings):
            raise ValueError(f"settings must be MRACSettings, got {type(settings).__name__}")
        if not (design.control_dt > 0.0 and design.fin_limit_rad > 0.0):
            raise ValueError(f"control_dt and fin_limit_rad must be positive, got {design}")
        if design.design_a.shape != (6, 6) or design.design_b.shape != (6, 3):
            raise ValueError(
                f"design model must be A (6, 6) and B (6, 3) of form (27), got "
                f"{design.design_a.shape} and {design.design_b.shape}"
            )
        if settings.leakage * design.control_dt >= 1.0:
            raise ValueError(
                f"leakage={settings.leakage!r} 1/s must be below 1/control_dt = "
                f"{1.0 / design.control_dt:g} 1/s"
            )
        self.settings = settings
        self.design = design
        self.saved_state: MRACState | None = None
        self._layout = _layout(
            design.obs_names, previous_action=settings.fin_rate_limit_dps is not None
        )
        self._dead_zone = settings.dead_zone
        self._hedge = settings.saturation == "hedge"
        self._freeze = settings.saturation == "freeze"
        self._norm_bound = settings.rkhs_norm_bound
        self._proj_eps = settings.projection_tolerance
        self._build_reference(settings, design)
        self._build_gains(settings)
        self._build_kernel(settings, centers, basis)
        self._check_sampled_gain()
        self._build_step()

    def _check_sampled_gain(self) -> None:
        gain = self.adaptation_bandwidth * self.design.control_dt
        max_gain = _settings.MAX_SAMPLED_GAIN  # read where it is defined (a study may lift it)
        if gain >= max_gain:
            limit = self.settings.gamma_f * max_gain / gain
            raise ValueError(
                f"gamma_f={self.settings.gamma_f!r}: the kernel law's sampled-data gain "
                f"dt * gamma_f k(0) lambda_max(Bk) ||B^T P B|| = {gain:.3g} must be below "
                f"{max_gain:g} (the linearised sampled-data loop of a fresh controller is "
                f"unstable above it for the VT 690 at 1.5 m/s, controllers.mrac.MAX_SAMPLED_GAIN); "
                f"use gamma_f < {limit:.4g} (well below for a margin: gamma_f = 80 is at 1.18)"
            )

    # ------------------------------------------------------------------ construction
    def _build_reference(self, s: MRACSettings, d: EnvDesign) -> None:
        b_diag = np.diag(d.design_b[3:, :])
        if s.natural_frequency is None:
            omega = natural_frequency_for_fin_authority(
                b_diag, d.fin_limit_rad, np.deg2rad(s.command_step_deg), s.usable_fraction
            )
        else:
            omega = np.asarray(s.natural_frequency)
        self.reference_model: ReferenceModel = second_order_reference_model(omega, s.damping_ratio)
        self.discrete_reference: DiscreteReferenceModel = discretise_reference_model(
            self.reference_model, d.design_b, d.control_dt
        )
        self.q = np.diag(s.q_diagonal)
        self.p = lyapunov_matrix(self.reference_model.a_r, self.q)  # (13)
        self.pb = self.p @ d.design_b
        self._pbt = np.ascontiguousarray(self.pb.T)
        kx, kr = ideal_gains(
            d.design_a, d.design_b, self.reference_model.a_r, self.reference_model.b_r
        )
        self.ideal_kx, self.ideal_kr = kx, kr  # (14)
        dr = self.discrete_reference
        self._ref_matrix = np.hstack([dr.a_d, dr.b_d_r, dr.b_d_hedge])  # acts on [x_r, r, hedge]

    def _build_gains(self, s: MRACSettings) -> None:
        ideal = np.vstack([self.ideal_kx, self.ideal_kr])
        self._ideal_gains = _readonly(ideal)
        if s.gain_box is None:
            self._gain_lo = self._gain_hi = None
        else:
            width = s.gain_box * np.max(np.abs(ideal), axis=0, keepdims=True) * np.ones_like(ideal)
            self._gain_lo, self._gain_hi = ideal - width, ideal + width
        rate = np.concatenate([s.m_x, s.m_r]) * self.design.control_dt
        self._gain_rate = rate if (s.adapt_gains and np.any(rate > 0.0)) else None
        self._gain_leak = s.leakage * self.design.control_dt if self._gain_rate is not None else 0.0

    def _build_kernel(
        self, s: MRACSettings, centers: ArrayLike | None, basis: KernelBasisLike | None
    ) -> None:
        self.kernel: OutputKernelLike | None = None
        self.basis: KernelBasisLike | None = None
        self._coef_rate = 0.0
        self._coef_keep = 1.0
        if not s.use_kernel:
            if (centers is not None and np.size(centers) > 0) or basis is not None:
                raise ValueError("centers or a basis given but use_kernel is False")
            return
        if basis is None:
            if centers is None:
                raise ValueError("use_kernel=True needs centers (N, 9) in kernel-input units")
            basis = build_basis(s, centers)
        else:
            if centers is not None:
                raise ValueError("give centers or a basis, not both")
            _check_basis(basis, s)
        self.basis = basis
        self.kernel = basis.kernel
        self._bk = self.kernel.output_matrix
        self._coef_rate = s.gamma_f * self.design.control_dt
        self._coef_keep = 1.0 - s.leakage * self.design.control_dt

    def _build_step(self) -> None:
        """The compiled law's constants and the step that runs it (controllers.mrac.step)."""
        consts = _law.pack_constants(
            dead_zone=self._dead_zone,
            fin_limit=self.design.fin_limit_rad,
            hedge=self._hedge,
            freeze=self._freeze,
            coef_rate=self._coef_rate,
            norm_bound=self._norm_bound,
            proj_eps=self._proj_eps,
            has_kernel=self.basis is not None,
            pbt=self._pbt,
            bk=self._bk if self.basis is not None else None,
            ref_matrix=self._ref_matrix,
            gain_rate=self._gain_rate,
            gain_lo=self._gain_lo,
            gain_hi=self._gain_hi,
            gain_leak=self._gain_leak,
            coef_keep=self._coef_keep,
            ideal_gains=self._ideal_gains,
            rate_step=self.rate_step,
            heading_bound=(
                math.inf
                if self.settings.heading_bound_deg is None
                else math.radians(self.settings.heading_bound_deg)
            ),
            heading_relax=_settings.HEADING_RELAXATION * self.design.control_dt,
        )
        self._step = LawStep(
            consts,
            self._layout.gather,
            self._layout.n_obs,
            self.basis,
            adapt_coefficients=self._coef_rate > 0.0,
            adapt_gains=self._gain_rate is not None,
        )

    # ------------------------------------------------------------------ properties
    @property
    def rate_step(self) -> float | None:
        """Largest change of a physical fin per control step, normalised by the fin limit,
        ``R dt / fin_limit`` with R = ``fin_rate_limit_dps`` in rad/s; None without it."""
        rate = self.settings.fin_rate_limit_dps
        if rate is None:
            return None
        return math.radians(rate) * self.design.control_dt / self.design.fin_limit_rad

    @property
    def n_centers(self) -> int:
        """Number of kernel centres N (0 without kernel term)."""
        return 0 if self.basis is None else int(self.basis.n_centers)

    @property
    def centers(self) -> np.ndarray:
        """(N, 9) kernel centres in kernel-input units, read-only ((0, 9) without the kernel)."""
        return _NO_CENTERS if self.basis is None else self.basis.centers

    @property
    def n_centres(self) -> int:
        """Deprecated name of :attr:`n_centers` (warns once)."""
        _renamed("n_centres", "n_centers")
        return self.n_centers

    @property
    def centres(self) -> np.ndarray:
        """Deprecated name of :attr:`centers` (warns once)."""
        _renamed("centres", "centers")
        return self.centers

    @property
    def ideal_gains(self) -> np.ndarray:
        """(9, 3) stacked ideal ``[Kx; Kr]`` of the matching conditions (14)."""
        return self._ideal_gains

    @property
    def adaptation_bandwidth(self) -> float:
        """Kernel-law bandwidth gamma_f k(0) lambda_max(Bk) ||B^T P B||, 1/s (docs/controller.md,
        "Sampled-data implementation").

        An upper bound (the function update is gamma_f K_N(z, z) w with K_N <= k(0) Bk). The
        sampled-data loop of a fresh controller is unstable from ``dt`` times this = 1.745 on
        the VT 690 at 1.5 m/s (:data:`~controllers.mrac.MAX_SAMPLED_GAIN`, module docstring);
        settings at or above the constant are rejected. Keep well below it.
        """
        if self.kernel is None:
            return 0.0
        btpb = np.linalg.norm(self.design.design_b.T @ self.pb, 2)
        return self.settings.gamma_f * self.kernel.scalar.diag_value * self.kernel.lambda_max * btpb

    def gain_adaptation_bandwidth(
        self, state_norm: float, command_norm: float
    ) -> tuple[float, float]:
        """Bandwidths ``max(M) ||phi||^2 ||B^T P B||`` (1/s) of the Kx and Kr laws (10), (11).

        Measured limit (scripts/sampled_data_limit.py): alone, the Kx law's sampled-data loop is
        unstable from ``dt`` times the Kx bandwidth = 1.56; with the kernel law in the loop, from
        ``phi^T M phi`` = 14 1/s at gamma_f = 20 (5.9 at 80). With M_x = 3 that is a heading
        error relative to the command of about 124 deg (80 deg at gamma_f = 80): larger heading
        steps make the gain law chatter while the error is large (measured: 100 and 110 deg
        steps run clean, 150 and 160 deg chatter).

        :param state_norm: ||x|| in the command frame (heading minus heading command).
        :param command_norm: ||r|| in the command frame (roll and pitch commands).
        :return: (Kx bandwidth, Kr bandwidth).
        """
        if not self.settings.adapt_gains:
            return 0.0, 0.0
        btpb = float(np.linalg.norm(self.design.design_b.T @ self.pb, 2))
        return (
            max(self.settings.m_x) * state_norm**2 * btpb,
            max(self.settings.m_r) * command_norm**2 * btpb,
        )

    # ------------------------------------------------------------------ state
    def initial_state(self, observation: ArrayLike) -> MRACState:
        """Fresh state for a batch of first observations (ideal gains, f_hat = 0, x_r = x).

        :param observation: (18,) or (n, 18).
        """
        obs = self._check_obs(observation)
        n = obs.shape[0]
        g = obs[:, self._layout.gather]
        signals = np.zeros((n, 10))
        signals[:, :6] = g[:, :6]
        signals[:, 2] = 0.0  # x_r heading = observed heading, relative to the origin
        signals[:, 6] = g[:, 2]  # heading_origin
        signals[:, 8] = _wrap_array(g[:, 8] - g[:, 2])  # command, shortest way round
        return MRACState(
            gains=_readonly(np.repeat(self._ideal_gains[None], n, axis=0)),
            coefficients_t=_readonly(np.zeros((n, 3, self.n_centers))),
            signals=_readonly(signals),
            counters=_readonly(np.zeros((n, 2), dtype=np.int64)),
        )

    def _reset_where(self, obs: Array, state: MRACState | None, episode_start: Any) -> MRACState:
        n = obs.shape[0]
        if state is None:
            return self.initial_state(obs)
        if type(state) is not MRACState:
            raise ValueError(f"state must be None or an MRACState, got {type(state).__name__}")
        if state.gains.shape[0] != n or state.coefficients_t.shape[2] != self.n_centers:
            raise ValueError(
                f"state has n_envs={state.n_envs} and N={state.coefficients.shape[1]}; the "
                f"observation batch has n={n} and the policy N={self.n_centers}"
            )
        if episode_start is None:
            return state
        start = _episode_start_mask(episode_start)
        if start.shape != (n,):
            raise ValueError(f"episode_start must have shape ({n},), got {np.shape(episode_start)}")
        if not start.any():
            return state
        if start.all():
            return self.initial_state(obs)
        fresh = self.initial_state(obs[start])
        merged = {}
        for name in MRACState.ARRAY_FIELDS:
            arr = np.array(getattr(state, name))
            arr[start] = getattr(fresh, name)
            merged[name] = _readonly(arr)
        return MRACState(**merged)

    def _check_obs(self, observation: ArrayLike) -> Array:
        obs = np.asarray(observation, dtype=np.float64)
        n_obs = self._layout.n_obs
        if obs.ndim == 1:
            obs = obs[None]
        if obs.ndim != 2 or obs.shape[1] != n_obs:
            raise ValueError(
                f"observation must have shape ({n_obs},) or (n, {n_obs}), "
                f"got {np.shape(observation)}"
            )
        if not math.isfinite(obs.sum()):
            bad = sorted({self.design.obs_names[j] for j in np.nonzero(~np.isfinite(obs))[1]})
            raise ValueError(f"observation has non-finite entries in {bad}")
        return obs

    # ------------------------------------------------------------------ predict
    def predict(
        self,
        observation: ArrayLike,
        state: MRACState | None = None,
        episode_start: ArrayLike | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, MRACState]:
        """One control step (SB3 ``PolicyPredictor`` protocol).

        Pure: returns a new state and never modifies ``state`` (see the module docstring).
        Envs whose ``episode_start`` is True (or all, if ``state`` is None) are reset from the
        current observation first. ``deterministic`` is accepted for SB3 compatibility (the
        controller is deterministic).

        :param observation: (18,) or (n, 18) raw (not normalised) observations.
        :param state: previous state or None.
        :param episode_start: (n,) bools, or None.
        :param deterministic: ignored.
        :return: ``(action, new_state)``; action float32 (3,) or (n, 3) in [-1, 1].
        """
        step = self._step
        if episode_start is None and type(state) is MRACState:
            # fast path: one env, one observation, no reset; validated by kernel_input
            out = step.fast(observation, state)
            if out is not None:
                return out
        obs = self._check_obs(observation)
        st = self._reset_where(obs, state, episode_start)
        if obs.shape[0] == 1:
            action, new = step.one(obs[0], st)
            return (action if np.ndim(observation) == 1 else action[None]), new
        return step.batch(obs, st)

    @property
    def batch_matmul(self) -> bool:
        """Whether a batch of n envs gets k(z) and u(z) from one kernel matrix and one matrix
        product (False, the default: n matrix-vector products, bit for bit n single-env steps).
        True is several times faster for large N and n (the benchmark sets it); the results
        then differ from the single-env steps at the rounding level. Single-env steps are
        unaffected. Only the dense basis has the batched form."""
        return self._step.batch_matmul

    @batch_matmul.setter
    def batch_matmul(self, value: bool) -> None:
        if not isinstance(value, bool | np.bool_):
            raise ValueError(f"batch_matmul must be True or False, got {value!r}")
        self._step.batch_matmul = bool(value)

    def tracking_error(self, state: MRACState, observation: ArrayLike) -> Array:
        """e = x - x_r (9) for observations taken after the step that produced ``state``.

        The observed heading is unwrapped with the state's heading, exactly as the next
        ``predict`` does.

        :param state: state returned by ``predict``.
        :param observation: (18,) or (n, 18).
        :return: (6,) or (n, 6).
        """
        obs = self._check_obs(observation)
        x = obs[:, self._layout.gather[:6]]
        origin, yaw = state.heading_origin, state.yaw_unwrapped
        x[:, 2] = yaw + _wrap_array(x[:, 2] - origin - yaw)
        e = x - state.reference_state
        return e[0] if np.ndim(observation) == 1 else e

    # ------------------------------------------------------------------ diagnostics
    def kernel_input(self, observation: ArrayLike) -> Array:
        """Kernel input z (KERNEL_INPUT_NAMES) of observations; heading error wrapped.

        :param observation: (18,) or (n, 18).
        :return: (9,) or (n, 9).
        """
        obs = self._check_obs(observation)
        g = obs[:, self._layout.gather]
        z = g[:, [0, 1, 2, 3, 4, 5, 9, 10, 11]]
        z[:, 2] = _wrap_array(g[:, 2] - g[:, 8])
        return z[0] if np.ndim(observation) == 1 else z

    def _require_kernel(self) -> KernelBasisLike:
        if self.basis is None:
            raise ValueError(f"{self.kind} has no kernel term (use_kernel=False)")
        return self.basis

    def f_hat(self, state: MRACState, z: ArrayLike, env_index: int = 0) -> Array:
        """Estimate f_hat(z) = Bk A^T k(z) of env ``env_index`` at kernel input(s) z.

        :param state: controller state.
        :param z: (9,) or (M, 9) kernel inputs (KERNEL_INPUT_NAMES units).
        :param env_index: which env of the batch.
        :return: (3,) or (M, 3) rad (fin-angle units, as delta in (27)).
        """
        basis = self._require_kernel()
        coef = state.select(env_index).coefficients[0]
        points = np.atleast_2d(np.asarray(z, dtype=float))
        out = kernel_expansion(basis, points, coef) @ basis.kernel.output_matrix
        return out[0] if np.ndim(z) == 1 else out

    def power_function(
        self, z: ArrayLike, direction: ArrayLike | None = None, operator: bool = False
    ) -> float | Array:
        """Scalar power function P_s(z), or the operator-valued one (Corollary 1).

        :param z: (9,) or (M, 9) kernel inputs.
        :param direction: with ``operator=True``: a in R^3 for P^a, or None for the worst
            direction sqrt(lambda_max(Bk)) P_s.
        :param operator: return the operator-valued power function.
        """
        basis = self._require_kernel()
        points = np.atleast_2d(np.asarray(z, dtype=float))
        p_s = basis.power_function_many(points)
        if operator:
            if direction is None:
                factor = math.sqrt(basis.kernel.lambda_max)
            else:
                a = np.asarray(direction, dtype=float)
                if a.shape != (3,):
                    raise ValueError(f"direction must have shape (3,), got {a.shape}")
                factor = math.sqrt(float(a @ basis.kernel.output_matrix @ a))
            p_s = p_s * factor
        return float(p_s[0]) if np.ndim(z) == 1 else p_s

    def dead_zone_lower_bound(self, c: float) -> float:
        """Right-hand side of (16), 2 ||PB|| C / lambda_min(Q) (:mod:`controllers.mrac.bounds`).

        :param c: the constant C (>= 0).
        """
        return dead_zone_lower_bound(self.pb, self.q, c)

    def ultimate_bound(
        self,
        samples: ArrayLike,
        f_samples: Any = None,
        rkhs_norm_bound: float | None = None,
        ridge: float = 1e-8,
    ) -> UltimateBound:
        """Dead-zone lower bounds (16) over a sample set Omega and the resulting ultimate bounds.

        The ultimate bounds multiply the dead zone by sqrt(lambda_max(P) / lambda_min(P)): the
        sub-level set of the Lyapunov function that contains the dead-zone ball, not the
        paper's (17) ``||e|| <= eps`` (why: :func:`controllers.mrac.bounds.ultimate_bound`).

        :param samples: (M, 9) kernel inputs standing for the set Omega of Prop. 1.
        :param f_samples: the true f, either a callable ``f(z (M, 9)) -> (M, 3)`` (then
            f_N* = Pi_N f, the interpolant at the centres) or an (M, 3) array of f at the
            samples (then f_N* is the ridge-regularised least-squares fit in H_N); or None.
        :param rkhs_norm_bound: R of the class B_R for Corollary 1 (None: the projection bound
            of the settings, if any).
        :param ridge: ridge parameter (relative to k(0)) of the least-squares comparison.
        """
        radius = self.settings.rkhs_norm_bound if rkhs_norm_bound is None else rkhs_norm_bound
        return ultimate_bound(
            self._require_kernel(),
            self.p,
            self.pb,
            self.q,
            self.settings.dead_zone,
            samples,
            f_samples,
            radius,
            ridge,
        )

    def with_dead_zone(self, dead_zone: float) -> MRACPolicy:
        """A copy of this policy with another dead zone, e.g. from (16).

        Typical use: ``policy.with_dead_zone(policy.ultimate_bound(...).dead_zone_apriori)``.

        :param dead_zone: >= 0.
        """
        return type(self)(
            replace(self.settings, dead_zone=float(dead_zone)), self.design, basis=self.basis
        )

    # ------------------------------------------------------------------ save / load
    def save(self, path: str | Path, state: MRACState | None = None) -> Path:
        """Write settings, design, centres and (optionally) a state to one ``.npz`` file.

        The file holds the arrays and a JSON metadata record (kind, format, settings, obs
        names, timing, fin limit, a SHA-256 checksum of every array and one of the metadata
        itself, so that every byte that matters is checksummed; :mod:`controllers.mrac.files`).

        :param path: target path (``.npz`` is appended by numpy if missing).
        :param state: state to store (``RKHSMRAC.load(path).saved_state``), or None.
        """
        return save_policy(self, path, state)

    @classmethod
    def load(cls, path: str | Path, env: Any = None) -> MRACPolicy:
        """Load a policy written by :meth:`save`; the stored state is ``policy.saved_state``.

        :param path: file path.
        :param env: optional env; if given, its obs names, timing, fin limit and design model
            must match the file's (the error names what differs).
        :raises PolicyFileError: corrupt file, another policy kind, or a mismatch with ``env``.
        """
        return load_policy(cls, path, env)

    @classmethod
    def check_kind_settings(cls, settings: MRACSettings) -> None:
        """Raise ValueError if ``settings`` do not describe a policy of this kind (subclasses
        fix some switches, e.g. ClassicMRAC has no kernel term)."""

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(N={self.n_centers}, gamma_f={self.settings.gamma_f}, "
            f"dead_zone={self.settings.dead_zone}, saturation={self.settings.saturation!r})"
        )


def _static(obj: Any, name: str) -> Any:
    return inspect.getattr_static(obj, name, _MISSING)


def _check_basis(basis: Any, settings: MRACSettings) -> None:
    """Raise ValueError unless ``basis`` is a basis of the settings' kernel."""
    missing = [name for name in _BASIS_MEMBERS if _static(basis, name) is _MISSING]
    if missing:  # without calling properties: a lazy one (product-basis centres) is not built
        raise ValueError(
            f"basis must implement controllers.basis.KernelBasisLike; "
            f"{type(basis).__name__} lacks {missing}"
        )
    product = isinstance(basis.kernel.scalar, ProductMatern52)
    same = (
        product == (settings.kernel == PRODUCT_KERNEL)
        and basis.kernel.scalar.diag_value == settings.amplitude
        and np.array_equal(basis.kernel.output_matrix, np.array(settings.output_matrix))
    )
    if not same:
        raise ValueError(
            f"basis {type(basis).__name__} does not have the kernel of the settings "
            f"(kernel={settings.kernel!r}, amplitude={settings.amplitude!r}, output_matrix)"
        )


def _wrap_array(angle: Array) -> Array:
    return (angle + math.pi) % _TWO_PI - math.pi


def _episode_start_mask(episode_start: Any) -> np.ndarray:
    """``episode_start`` as a flat bool array: bools, or numbers that are 0 or 1 (SB3 passes
    either); strings and other objects are an error (``bool("False")`` would be True)."""
    arr = np.asarray(episode_start)
    if arr.dtype == np.bool_:
        return arr.reshape(-1)
    if arr.dtype.kind in "iuf" and np.all((arr == 0) | (arr == 1)):
        return arr.astype(bool).reshape(-1)
    raise ValueError(
        f"episode_start must be None or bools (or numbers 0 / 1), got {episode_start!r}"
    )


class RKHSMRAC(MRACPolicy):
    """The paper's RKHS-MRAC: kernel term f_hat plus Kx, Kr adaptation with the dead zone.

    **Noisy measurements** (``from_env(env, sensor_noise=k)``). The dead zone of (10)-(12)
    acts on the measured error e + n. The paper sizes it by (16) for exact measurements; with
    noise every step has ||e + n|| above a small dead zone, the law adapts on the noise, and
    because the regressor (x + n) and the error (e + n) share the noise, E[(x + n) w^T] has the
    bias E[n n^T] P B: the gains and ||f_hat||_H drift linearly in time (the classic parameter
    drift, Ioannou & Sun 1996, sec 8.4; Narendra & Annaswamy 1989, ch. 8). ``sensor_noise=k``
    (the env's unit) sizes the dead zone above the noise (:func:`noise_dead_zone`: the 0.999
    quantile of ||n||) and may add a sigma-modification (``leakage`` sigma, 1/s; Ioannou &
    Kokotovic 1983, Ioannou & Sun sec 8.5.2)::

        Kx' = -M_x x w^T - sigma (Kx - Kx*),   Kr' = -M_r r w^T - sigma (Kr - Kr*),
        A'  = gamma_f u(z) w^T - sigma A       (f_hat' = gamma_f K_N(., z) w - sigma f_hat)

    outside the dead zone (inside, nothing adapts), pulling the gains towards the design
    model's ideal gains (14) and f_hat towards 0. In the Lyapunov function (18) the leakage adds
    ``-2 sigma (<dKx, Kx - Kx*>_{M^-1} + ... + <f_tilde, f_hat>_H / gamma_f)
    <= -sigma ||theta_tilde||^2 + sigma ||theta* - theta_0||^2`` (theta_0 the point the
    leakage pulls towards), so outside the dead zone

        V' <= -lambda_min(Q) ||e||^2 + 2 ||PB|| C ||e|| - sigma ||theta_tilde||^2 + sigma D^2,

    D = ||theta* - theta_0|| in the metric of (18): the parameters stay bounded without
    persistent excitation or projection, at the price of a larger ultimate bound on ||e||,
    ``(||PB|| C + sqrt(||PB||^2 C^2 + lambda_min(Q) sigma D^2)) / lambda_min(Q)``, which is
    (16) at sigma = 0. The RKHS-norm projection and the gain box stay as backstops.

    **Fin rate limit** (``fin_rate_limit_dps`` R, deg/s; ``from_env`` reads the env's). A
    servo that moves each physical fin at most R deg/s is design knowledge like the fin limit.
    With it, the hedge ``u_applied - u_cmd`` models the servo: each mixed and clipped physical
    fin is clamped to within ``R dt / fin_limit`` of the fin mixed from the previous applied
    virtual commands (observation entries 15-17), and the applied command is reconstructed
    from those fins as the env does (exact while the previous fins are the mix of the previous
    applied commands, i.e. except after a step where the fin clip left them off it). The
    command sent is not changed: the env's servo does the limiting, so no authority is lost,
    and the adaptation does not wind up on errors the servos cannot remove in one step
    (``"freeze"`` also freezes on steps where it binds). The strict-paper law does not use it.
    Without it (None) the law is unchanged, bit for bit.
    """

    kind: ClassVar[str] = "RKHSMRAC"

    @classmethod
    def from_env(
        cls,
        env: Any,
        n_centers: int = 1458,
        centers: Any = "grid",
        candidates: ArrayLike | None = None,
        sensor_noise: float = 0.0,
        strict_paper: bool = False,
        **settings: Any,
    ) -> RKHSMRAC:
        """Build the controller from an env's design model and observation names.

        :param env: gym env (wrapped or not) or a VecEnv.
        :param n_centers: number of centres for ``centers="grid"`` (layout from grid_counts;
            paper: 1458) or ``"p-greedy"``: at most :data:`MAX_CENTERS` for the dense radial
            kernels, :data:`MAX_PRODUCT_CENTERS` for ``kernel="product"`` (the tensor-product
            Matern-5/2 on the same grid, O(N) per step; :class:`MRACSettings`).
        :param centers: ``"grid"``, ``"p-greedy"`` (with ``candidates``) or an (N, 9) array
            (for ``kernel="product"``: ``"grid"`` or a full tensor grid).
        :param candidates: candidate points for P-greedy, (M, 9) kernel-input units.
        :param sensor_noise: the env's ``sensor_noise`` the controller is designed for (0:
            exact measurements, the paper's setting); > 0 sizes the dead zone above the noise
            and adds the leakage (:func:`noise_aware_settings`, class docstring).
        :param strict_paper: only what the paper has: no RKHS-norm projection, no gain box,
            no saturation hedging, no leakage, no knowledge of the fin rate limit
            (:data:`STRICT_PAPER`; the env's ``fin_rate_limit_dps`` is ignored); with
            ``sensor_noise`` only the dead zone grows. Settings that contradict it are an error.
        :param settings: :class:`MRACSettings` fields (unknown names are an error);
            ``fin_rate_limit_dps`` defaults to the env's (:func:`env_fin_rate_limit`).
        """
        settings = strict_paper_settings(strict_paper, settings)
        settings.setdefault("fin_rate_limit_dps", env_fin_rate_limit(env))
        settings = noise_aware_settings(env, sensor_noise, settings)
        opts = MRACSettings.from_dict({"use_kernel": True, **settings})
        cls.check_kind_settings(opts)
        return cls(opts, env_design(env), basis=basis_for(opts, centers, n_centers, candidates))

    @classmethod
    def check_kind_settings(cls, settings: MRACSettings) -> None:
        if not settings.use_kernel:
            raise ValueError("RKHSMRAC needs use_kernel=True; use ClassicMRAC for no kernel term")


_WARNED: set[str] = set()


def _renamed(old: str, new: str) -> None:
    """One DeprecationWarning per old name and process: ``old`` is now ``new``."""
    if old not in _WARNED:
        _WARNED.add(old)
        warnings.warn(
            f"MRACPolicy.{old} is now MRACPolicy.{new} (one spelling, 'center', in identifiers); "
            f"the old name keeps working",
            DeprecationWarning,
            stacklevel=3,
        )
