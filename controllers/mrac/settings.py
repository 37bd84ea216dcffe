"""Design settings of the (RKHS-)MRAC and the constants they refer to.

* :class:`MRACSettings`: every design choice of the controller (reference model, adaptation
  gains, dead zone, saturation handling, parameter bounds, kernel and centre box), validated
  and JSON-serialisable (it is stored in saved policy files);
* :func:`noise_aware_settings` and :func:`noise_dead_zone`: the dead zone (and leakage) for
  noisy measurements; :func:`strict_paper_settings` and :data:`STRICT_PAPER`: only what the
  paper has;
* the observation names the controller reads, the kernel-input layout and the limits
  (:data:`MAX_CENTERS`, :data:`MAX_SAMPLED_GAIN`).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, fields
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from controllers.kernels import (
    PAPER_OUTPUT_MATRIX,
    Gaussian,
    Matern12,
    Matern32,
    Matern52,
    ScalarKernel,
)

__all__ = [
    "COMMAND_NAMES",
    "KERNEL_FAMILIES",
    "KERNEL_INPUT_NAMES",
    "KERNEL_CHOICES",
    "MAX_CENTERS",
    "MAX_PRODUCT_CENTERS",
    "PRODUCT_KERNEL",
    "MAX_SAMPLED_GAIN",
    "MRACSettings",
    "NOISE_LEAKAGE",
    "HEADING_RELAXATION",
    "NOISE_QUANTILE",
    "PREVIOUS_ACTION_NAMES",
    "SATURATION_MODES",
    "STATE_NAMES",
    "STRICT_PAPER",
    "VELOCITY_NAMES",
    "noise_aware_settings",
    "noise_dead_zone",
    "strict_paper_settings",
]

Array = NDArray[np.float64]

SATURATION_MODES = ("hedge", "freeze", "none")
KERNEL_FAMILIES: dict[str, type[ScalarKernel]] = {
    "matern12": Matern12,
    "matern32": Matern32,
    "matern52": Matern52,
    "gaussian": Gaussian,
}
#: Values of the ``kernel`` setting: the radial families and the tensor-product Matern-5/2.
PRODUCT_KERNEL = "product"
KERNEL_CHOICES = (*KERNEL_FAMILIES, PRODUCT_KERNEL)
#: Observation names the controller reads (auv_env's layout; any order is accepted).
STATE_NAMES = ("roll", "pitch", "yaw", "roll_rate", "pitch_rate", "yaw_rate")
COMMAND_NAMES = ("roll_cmd", "pitch_cmd", "yaw_cmd")
VELOCITY_NAMES = ("u", "v", "w")
#: The previous applied (roll, elevator, rudder), normalised by the fin limit (read only with
#: ``fin_rate_limit_dps``).
PREVIOUS_ACTION_NAMES = ("roll_fin_prev", "elevator_prev", "rudder_prev")
#: Kernel input z of paper sec IV-A, heading relative to the command (module docstring).
KERNEL_INPUT_NAMES = (
    "roll",
    "pitch",
    "yaw_minus_cmd",
    "roll_rate",
    "pitch_rate",
    "yaw_rate",
    "u",
    "v",
    "w",
)

#: Largest number of kernel centres: the Gram matrix and its inverse take 16 N^2 bytes
#: (6.4 GB at N = 20,000).
MAX_CENTERS = 20_000
#: Largest number of centres of the tensor-product kernel (``kernel="product"``): nothing is
#: N x N, but a state holds 3 N coefficients per env (24 MB at N = 10^6) and an adapting step
#: writes a new copy.
MAX_PRODUCT_CENTERS = 1_000_000
#: The least-squares comparison of :meth:`MRACPolicy.ultimate_bound` solves an N x N system.
MAX_LEAST_SQUARES_CENTERS = MAX_CENTERS
#: Largest accepted sampled-data gain dt * adaptation_bandwidth of the kernel law: where the
#: linearised loop of a fresh controller (f_hat = 0; ZOH plant, one explicit Euler step of (28)
#: per period, k^T u = k(0)) reaches spectral radius 1, 1.745 for the VT 690 at 1.5 m/s and
#: +1 % buoyancy (1.81 at -1 %), rounded down. Measured growth factors agree with the
#: linearisation to 5e-4 (scripts/sampled_data_limit.py, tests/test_sampled_data_limit.py). The
#: limit comes from the vehicle's own damping, not from the Euler bound dt * rate < 2 of a
#: first-order mode (this loop has none): about 0.7 at 0.75 m/s, 2.3 at 2 m/s, 3.9 at 3 m/s and
#: 0.45 for the undamped design model (27); rerun the script for another vehicle or speed.
MAX_SAMPLED_GAIN = 1.74
#: 1/s, rate at which Kx, Kr relax towards the ideal gains on steps beyond the heading bound
#: (``heading_bound_deg``): a 170 deg turn spends about 20 s there, enough to undo most of the
#: drift that the turns before it left in the gains.
HEADING_RELAXATION = 0.1
#: Quantile of ||n|| (chi distribution, 6 degrees of freedom) the noise-aware dead zone covers.
NOISE_QUANTILE = 0.999


def _tuple_of(value: Any, length: int, name: str, positive: bool = True) -> tuple[float, ...]:
    kind = "positive finite" if positive else "finite"
    try:
        arr = np.broadcast_to(np.asarray(value, dtype=float), (length,))
    except (TypeError, ValueError):
        raise ValueError(
            f"{name} must be {kind} (a scalar or {length} values), got {value!r}"
        ) from None
    if not np.all(np.isfinite(arr)) or (positive and np.any(arr <= 0.0)):
        raise ValueError(f"{name} must be {kind} (a scalar or {length} values), got {value!r}")
    return tuple(float(a) for a in arr)


_FLOAT_FIELDS = (
    "usable_fraction",
    "gamma_f",
    "dead_zone",
    "projection_tolerance",
    "amplitude",
    "length_scale",
    "normalised_halfwidth",
    "jitter",
    "max_condition",
    "leakage",
)
_OPTIONAL_FLOAT_FIELDS = ("gain_box", "rkhs_norm_bound", "heading_bound_deg")


def _default_halfwidth() -> tuple[float, ...]:
    deg = math.radians
    return (deg(10.0), deg(20.0), deg(180.0), deg(3.0), deg(5.0), deg(5.0), 0.2, 0.1, 0.1)


@dataclass(frozen=True)
class MRACSettings:
    """Design settings of the (RKHS-)MRAC; every field is JSON-serialisable.

    :param natural_frequency: rad/s per axis (roll, pitch, yaw) of the reference model (7), or
        None to size them from the fin authority (``usable_fraction``, ``command_step_deg``).
    :param damping_ratio: per-axis damping ratio of (7).
    :param usable_fraction: fraction of the fin limit a command step may use (reference_model).
    :param command_step_deg: deg, per-axis command step the reference model is sized for.
    :param q_diagonal: diagonal of Q in the Lyapunov equation (13) (6 values, > 0).
    :param gamma_f: adaptation gain gamma_f of (12)/(28), 1/s (per unit kernel), >= 0.
    :param m_x: diagonal of M_x in (10) (scalar or 6 values, >= 0).
    :param m_r: diagonal of M_r in (11) (scalar or 3 values, >= 0).
    :param dead_zone: dead zone eps of (10)-(12) on ||e|| (mixed rad and rad/s units), >= 0.
    :param use_kernel: include the kernel term f_hat (False: classic MRAC / fixed gain).
    :param adapt_gains: adapt Kx and Kr by (10), (11).
    :param saturation: ``"hedge"``, ``"freeze"`` or ``"none"`` (module docstring).
    :param gain_box: half-width of the Kx, Kr box around the ideal gains, relative to the
        largest ideal gain of each control channel; None for no bound.
    :param rkhs_norm_bound: theta_max of the RKHS-norm projection; None for no projection.
    :param projection_tolerance: eps of the Lavretsky-Gibson projection function, > 0.
    :param kernel: scalar kernel: a radial family (``matern12``, ``matern32``, ``matern52``,
        ``gaussian``; dense basis, any centres, N <= :data:`MAX_CENTERS`) or ``"product"``, the
        tensor product of 1-D Matern-5/2 kernels (:mod:`controllers.product_basis`; centres on a
        full tensor grid, k(z) and u(z) exact in O(N), N <= :data:`MAX_PRODUCT_CENTERS`). The
        product kernel spans another function class than the isotropic Matern-5/2 of the paper
        (a deviation from it, not an acceleration).
    :param amplitude: k(x, x) of the scalar kernel (paper: 0.1).
    :param length_scale: length scale in normalised coordinates (paper: 0.3).
    :param output_matrix: Bk of the separable kernel (29).
    :param box_center: centre of the centre box in kernel-input units (KERNEL_INPUT_NAMES).
    :param box_halfwidth: half-widths of the centre box, physical units (rad, rad/s, m/s).
    :param normalised_halfwidth: the half-width each box axis maps to before the length scale.
    :param dims_priority: kernel-input axes from most to least important (grid layout).
    :param jitter: Gram jitter relative to k(0).
    :param max_condition: largest accepted cond(Ks).
    :param heading_bound_deg: deg, in (0, 180], or None (the paper's law): on steps whose
        heading error relative to the command ``|x_psi| = |psi - psi_cmd|`` exceeds it, the
        gain laws (10), (11) do not integrate their gradient but relax Kx, Kr towards the
        ideal gains (14) at :data:`HEADING_RELAXATION`; the kernel law (28) and the control law
        (8) are unchanged.
    :param leakage: sigma of the sigma-modification, 1/s, >= 0 (0: none; see
        :class:`RKHSMRAC`): outside the dead zone ``Kx' = -M_x x w^T - sigma (Kx - Kx*)``,
        ``Kr' = -M_r r w^T - sigma (Kr - Kr*)`` and ``A' = gamma_f u w^T - sigma A``.
    :param fin_rate_limit_dps: deg/s, the rate limit R of each physical fin's servo, finite and
        > 0, or None (no rate limit known). When set, the hedge (``saturation="hedge"``)
        models the servo: each physical fin of the mixed, clipped command is clamped to within
        ``R dt`` of the fin mixed from the previous applied virtual commands (observation
        entries :data:`PREVIOUS_ACTION_NAMES`), and the reference model is hedged with the
        command reconstructed from those fins, so the adaptation does not wind up on the rate
        limit (exact while the previous fins are the mix of the previous applied commands;
        after a step where the fin clip left them off it, a little of the limit is missed).
        The command sent is unchanged: the env's servo limits it; ``"freeze"`` also freezes on steps where the rate limit binds. The
        strict-paper law (:data:`STRICT_PAPER`) does not use it. ``from_env`` takes it from
        the env (``fin_rate_limit_dps`` of the unwrapped env) unless given.

    Defaults (tuned on paper-exp1 shortened to 300 s, checked on the full paper-exp1,
    paper-exp2 and the random scenario):

    * ``gamma_f = 20``: kernel adaptation bandwidth ``gamma_f k(0) lambda_max(Bk) ||B^T P B||``
      = 2.9 1/s = 0.3 / dt with the VT 690 design (||B^T P B|| = 0.98 for Q = I); larger gains
      lower the error a little more but approach the sampled-data limit (docs/controller.md,
      "Sampled-data implementation").
    * ``m_x = 3``, ``m_r = 10``: Kx, Kr bandwidths ``M ||regressor||^2 ||B^T P B||`` of about
      0.4 and 0.07 1/s for the paper's manoeuvres (heading error up to 20 deg, pitch command
      5 deg); Kx, Kr then stay within 25 % of the ideal gains and f_hat carries the uncertainty.
      Much larger M lets Kx, Kr absorb the state-dependent f into fast gain changes.
    * ``dead_zone = 0.002`` (about 0.1 deg in ||e||, mixed rad and rad/s): for noise-free
      observations. With ``sensor_noise = 1`` (0.2 deg, 0.2 deg/s) ||e|| has a noise floor of
      about 0.009; use 0.01-0.02 there. The bound (16) itself is much larger (see
      :meth:`MRACPolicy.ultimate_bound`): it is sufficient, not necessary.
    * ``rkhs_norm_bound = 10``: above the norms (5-10) of least-squares fits in H_N of the true
      f sampled on paper-exp1 (residual C = 0.01-0.02), so the ideal element stays admissible;
      the projection acts only against drift (sensor noise). The learnt norm is about 0.5-1.
    * ``gain_box = 1``: Kx, Kr within +-100 % of the largest ideal gain of their channel.
    * ``heading_bound_deg = 90``: the gain laws' sampled-data loop gain grows as
      ``dt M_x x_psi^2 ||B^T P B||`` and passes its limit near 124 deg of heading error
      (:mod:`controllers.mrac`); with the rudder saturated the gradient already makes Kx
      rattle the rudder between its limits below it (a 170 deg step: 39 deg/s of mean fin
      rate over 20-60 s unbounded, 21 deg/s with the regressor's heading entry clipped at
      90 deg, 1.4 deg/s with the relaxation). The ``random`` scenario's heading steps are
      within +-60 deg and its heading errors stay below 90 deg, so ordinary episodes are
      unchanged bit for bit.
    * Q = I, zeta = 0.9, natural frequencies from the fin authority (reference_model).
    """

    natural_frequency: tuple[float, float, float] | None = None
    damping_ratio: tuple[float, float, float] = (0.9, 0.9, 0.9)
    usable_fraction: float = 0.4
    command_step_deg: tuple[float, float, float] = (10.0, 10.0, 20.0)
    q_diagonal: tuple[float, ...] = (1.0, 1.0, 1.0, 1.0, 1.0, 1.0)
    gamma_f: float = 20.0
    m_x: tuple[float, ...] = (3.0,) * 6
    m_r: tuple[float, ...] = (10.0,) * 3
    dead_zone: float = 0.002
    use_kernel: bool = True
    adapt_gains: bool = True
    saturation: str = "hedge"
    gain_box: float | None = 1.0
    rkhs_norm_bound: float | None = 10.0
    projection_tolerance: float = 0.1
    kernel: str = "matern52"
    amplitude: float = 0.1
    length_scale: float = 0.3
    output_matrix: tuple[tuple[float, ...], ...] = PAPER_OUTPUT_MATRIX
    box_center: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.5, 0.0, 0.0)
    box_halfwidth: tuple[float, ...] = field(default_factory=_default_halfwidth)
    normalised_halfwidth: float = 0.15
    dims_priority: tuple[int, ...] = (1, 0, 8, 4, 5, 7, 3, 6, 2)
    jitter: float = 1e-10
    max_condition: float = 1e10
    leakage: float = 0.0
    heading_bound_deg: float | None = 90.0
    fin_rate_limit_dps: float | None = None

    def __post_init__(self) -> None:
        """Normalise scalars to tuples and validate every field."""
        put = object.__setattr__
        rate = self.fin_rate_limit_dps
        if rate is not None:
            if (
                isinstance(rate, bool)
                or not isinstance(rate, (int, float, np.integer, np.floating))
                or not (math.isfinite(rate) and rate > 0.0)
            ):
                raise ValueError(
                    f"fin_rate_limit_dps must be None (no fin rate limit) or a finite number "
                    f"> 0 (deg/s), got {rate!r}"
                )
            put(self, "fin_rate_limit_dps", float(rate))
        for name in _FLOAT_FIELDS + _OPTIONAL_FLOAT_FIELDS:
            value = getattr(self, name)
            if value is None and name in _OPTIONAL_FLOAT_FIELDS:
                continue
            if isinstance(value, bool) or not isinstance(
                value, (int, float, np.integer, np.floating)
            ):
                raise ValueError(f"{name} must be a real number, got {value!r}")
            if not math.isfinite(value):
                raise ValueError(f"{name} must be finite, got {value!r}")
            put(self, name, float(value))
        if self.natural_frequency is not None:
            put(
                self, "natural_frequency", _tuple_of(self.natural_frequency, 3, "natural_frequency")
            )
        put(self, "damping_ratio", _tuple_of(self.damping_ratio, 3, "damping_ratio"))
        put(self, "command_step_deg", _tuple_of(self.command_step_deg, 3, "command_step_deg"))
        put(self, "q_diagonal", _tuple_of(self.q_diagonal, 6, "q_diagonal"))
        for name, length in (("m_x", 6), ("m_r", 3)):
            values = _tuple_of(getattr(self, name), length, name, positive=False)
            if min(values) < 0.0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)!r}")
            put(self, name, values)
        put(self, "box_center", _tuple_of(self.box_center, 9, "box_center", positive=False))
        put(self, "box_halfwidth", _tuple_of(self.box_halfwidth, 9, "box_halfwidth"))
        put(
            self, "output_matrix", tuple(tuple(float(v) for v in row) for row in self.output_matrix)
        )
        put(self, "dims_priority", tuple(int(i) for i in self.dims_priority))
        if sorted(self.dims_priority) != list(range(9)):
            raise ValueError(
                f"dims_priority must be a permutation of 0..8, got {self.dims_priority}"
            )
        self._check_scalars()

    def _check_scalars(self) -> None:
        checks = (
            ("usable_fraction", 0.0 < self.usable_fraction <= 1.0, "in (0, 1]"),
            ("gamma_f", math.isfinite(self.gamma_f) and self.gamma_f >= 0.0, ">= 0"),
            ("dead_zone", math.isfinite(self.dead_zone) and self.dead_zone >= 0.0, ">= 0"),
            ("leakage", self.leakage >= 0.0, ">= 0 (1/s)"),
            ("saturation", self.saturation in SATURATION_MODES, f"one of {SATURATION_MODES}"),
            ("gain_box", self.gain_box is None or self.gain_box > 0.0, "None or > 0"),
            (
                "heading_bound_deg",
                self.heading_bound_deg is None or 0.0 < self.heading_bound_deg <= 180.0,
                "None or in (0, 180]",
            ),
            (
                "rkhs_norm_bound",
                self.rkhs_norm_bound is None or self.rkhs_norm_bound > 0.0,
                "None or > 0",
            ),
            ("projection_tolerance", self.projection_tolerance > 0.0, "> 0"),
            ("kernel", self.kernel in KERNEL_CHOICES, f"one of {KERNEL_CHOICES}"),
            ("amplitude", self.amplitude > 0.0, "> 0"),
            ("length_scale", self.length_scale > 0.0, "> 0"),
            ("normalised_halfwidth", self.normalised_halfwidth > 0.0, "> 0"),
            ("jitter", self.jitter >= 0.0, ">= 0"),
            ("max_condition", self.max_condition > 1.0, "> 1"),
            ("use_kernel", isinstance(self.use_kernel, bool), "a bool"),
            ("adapt_gains", isinstance(self.adapt_gains, bool), "a bool"),
        )
        for name, ok, allowed in checks:
            if not ok:
                raise ValueError(f"{name} must be {allowed}, got {getattr(self, name)!r}")

    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> MRACSettings:
        """Build settings from a mapping; an unknown key is an error listing the valid ones.

        :param values: field name -> value.
        """
        valid = {f.name for f in fields(cls)}
        unknown = sorted(set(values) - valid)
        if unknown:
            raise ValueError(f"unknown MRAC setting(s) {unknown}; valid: {sorted(valid)}")
        return cls(**dict(values))

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON form (tuples become lists)."""
        return json.loads(json.dumps(asdict(self)))

    def input_scale(self) -> tuple[float, ...]:
        """Per-axis divisors of the kernel input (physical box half-width -> normalised)."""
        return tuple(h / self.normalised_halfwidth for h in self.box_halfwidth)

    def box(self) -> tuple[Array, Array]:
        """(low, high) corners of the centre box in kernel-input units."""
        c, h = np.asarray(self.box_center), np.asarray(self.box_halfwidth)
        return c - h, c + h


def noise_dead_zone(noise_std: ArrayLike, quantile: float = NOISE_QUANTILE) -> float:
    """Dead zone that the measurement noise alone crosses with probability ``1 - quantile``.

    The dead zone acts on the measured ``e = x - x_r + n``, n the noise on the six entries of
    x (the reference state is noise-free). With independent Gaussian n_i of standard deviation
    s_i, ||n|| <= max(s) chi_6, so ``eps = max(s) sqrt(chi2_6^-1(quantile))`` (4.74 max(s) at
    0.999). With e = n alone, i.e. once the tracking error itself has converged, the law then
    adapts on a fraction ``1 - quantile`` of the steps instead of on nearly all of them: the
    noise-driven parameter drift (the correlation of the noisy regressor with the noisy error)
    is cut by that factor.

    :param noise_std: (6,) 1-sigma noise of (roll, pitch, yaw, roll rate, pitch rate, yaw rate)
        in rad and rad/s.
    :param quantile: in (0, 1).
    """
    from scipy.stats import chi2

    std = np.asarray(noise_std, dtype=float)
    if std.shape != (6,) or not np.all(np.isfinite(std)) or np.any(std < 0.0):
        raise ValueError(f"noise_std must be 6 finite values >= 0, got {noise_std!r}")
    if not 0.0 < quantile < 1.0:
        raise ValueError(f"quantile must be in (0, 1), got {quantile!r}")
    return float(np.max(std) * math.sqrt(chi2.ppf(quantile, df=6)))


def _noise_std_per_unit(env: Any) -> Array:
    """(6,) 1-sigma noise per unit of the env's ``sensor_noise`` of the states the MRAC reads
    (the env's public ``noise_std_per_unit``)."""
    if hasattr(env, "get_attr") and hasattr(env, "env_method"):
        table = env.get_attr("noise_std_per_unit", indices=[0])[0]
    else:
        table = getattr(getattr(env, "unwrapped", env), "noise_std_per_unit", None)
    if not isinstance(table, Mapping) or any(n not in table for n in STATE_NAMES):
        raise ValueError(
            f"sensor_noise needs an env that publishes noise_std_per_unit (the 1-sigma noise of "
            f"{list(STATE_NAMES)} per unit of sensor_noise); {env!r} does not, so size "
            f"dead_zone directly (noise_dead_zone)"
        )
    return np.array([float(table[n]) for n in STATE_NAMES])


def noise_aware_settings(
    env: Any, sensor_noise: float, settings: Mapping[str, Any]
) -> dict[str, Any]:
    """Settings for measurements with the env's noise times ``sensor_noise``.

    * dead zone: ``max(dead_zone, noise_dead_zone(sensor_noise * std))`` (the given or
      default dead zone is kept when it is larger);
    * leakage (sigma-modification) :data:`NOISE_LEAKAGE` unless ``leakage`` is given.

    :param env: an env with ``noise_std_per_unit`` (AUVAttitude-v0, its vector env, a VecEnv).
    :param sensor_noise: the env's ``sensor_noise`` (multiplier of the per-unit noise), >= 0;
        0 returns ``settings`` unchanged.
    :param settings: the other MRACSettings fields.
    """
    if isinstance(sensor_noise, bool) or not isinstance(sensor_noise, (int, float, np.number)):
        raise ValueError(f"sensor_noise must be a real number >= 0, got {sensor_noise!r}")
    if not (math.isfinite(sensor_noise) and sensor_noise >= 0.0):
        raise ValueError(f"sensor_noise must be a finite number >= 0, got {sensor_noise!r}")
    out = dict(settings)
    if sensor_noise == 0.0:
        return out
    noise_zone = noise_dead_zone(float(sensor_noise) * _noise_std_per_unit(env))
    given = out.get("dead_zone", MRACSettings.dead_zone)
    out["dead_zone"] = max(float(given), noise_zone)
    out.setdefault("leakage", NOISE_LEAKAGE)
    return out


#: sigma of the sigma-modification that ``from_env(sensor_noise=...)`` adds, 1/s
NOISE_LEAKAGE = 0.01

#: The settings of the modifications that are not in the paper, switched off: the RKHS-norm
#: projection, the gain box, saturation hedging, the sigma-modification (leakage), the
#: knowledge of the fin rate limit and the heading bound.
STRICT_PAPER = {
    "rkhs_norm_bound": None,
    "gain_box": None,
    "saturation": "none",
    "leakage": 0.0,
    "heading_bound_deg": None,
    "fin_rate_limit_dps": None,
}


def strict_paper_settings(strict_paper: Any, settings: Mapping[str, Any]) -> dict[str, Any]:
    """``settings`` with :data:`STRICT_PAPER` applied when ``strict_paper`` is True.

    :raises ValueError: ``strict_paper`` is not a bool, or a setting contradicts it
    """
    if not isinstance(strict_paper, (bool, np.bool_)):
        raise ValueError(f"strict_paper must be True or False, got {strict_paper!r}")
    out = dict(settings)
    if not strict_paper:
        return out
    clash = {k: out[k] for k in STRICT_PAPER if k in out and out[k] != STRICT_PAPER[k]}
    if clash:
        raise ValueError(
            f"strict_paper=True switches off the modifications that are not in the paper "
            f"({STRICT_PAPER}); it cannot be combined with {clash}"
        )
    out.update(STRICT_PAPER)
    return out


#: the names these constants had before the package spelt "center" in every identifier
_OLD_NAMES = {
    "MAX_CENTRES": "MAX_CENTERS",
    "MAX_PRODUCT_CENTRES": "MAX_PRODUCT_CENTERS",
    "MAX_LEAST_SQUARES_CENTRES": "MAX_LEAST_SQUARES_CENTERS",
}


def __getattr__(name: str):
    """The old names of the renamed constants, with a DeprecationWarning."""
    if name in _OLD_NAMES:
        import warnings

        warnings.warn(
            f"{__name__}.{name} is now {_OLD_NAMES[name]}", DeprecationWarning, stacklevel=2
        )
        return globals()[_OLD_NAMES[name]]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
