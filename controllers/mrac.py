"""RKHS-MRAC with an operator-valued kernel (paper secs II-IV) as a stable-baselines3-style policy.

One implementation serves three controllers (the kernel term and the gain adaptation are
optional): :class:`RKHSMRAC` (the paper's controller), and in :mod:`controllers.baselines`
``FixedGain`` (ideal matching-condition gains, no adaptation) and ``ClassicMRAC`` (Kx, Kr
adaptation with the dead zone, no kernel term).

Plant and law. The design model is the paper's form (27), ``x_dot = A x + B (delta + f)``,
``x = [phi, theta, psi, phi_dot, theta_dot, psi_dot]`` and ``delta = [roll, elevator, rudder]``
(rad). With the reference model (7) ``x_r_dot = A_r x_r + B_r r`` and ``e = x - x_r`` (9):

* control (8): ``u = Kx^T x + Kr^T r - f_hat(z)``;
* dead-zone laws (10)-(12): when ``||e|| >= dead_zone``,
  ``Kx' = -M_x x w^T``, ``Kr' = -M_r r w^T`` and the Gram-weighted coefficient law (28) in its
  Kronecker-reduced form ``A' = gamma_f u(z) w^T`` with ``u(z) = Ks^{-1} k(z)`` and
  ``w = B^T P e`` (mrac_notes.md sec 3.1); otherwise nothing adapts;
* ``f_hat(z) = Bk A^T k(z)`` (eq. (3) with the separable kernel (29)), A in R^{N x 3}.

Kernel input. ``z = [phi, theta, psi - psi_cmd, phi_dot, theta_dot, psi_dot, u, v, w]`` (paper
sec IV-A's 9-vector; velocities in m/s, angles in rad, rates in rad/s). The heading enters
relative to the command (wrapped): the dynamics (22)-(27) do not depend on the absolute heading,
and a relative coordinate keeps z in the centre box whatever the initial heading (a function of
z is still a function of the state and the command, so the theory is unchanged). Each axis is
divided by ``box_halfwidth / normalised_halfwidth`` before the kernel's length scale l = 0.3, so
the centre box maps to ``[-0.15, 0.15]`` per axis by default: neighbouring centres of a
3-point axis are l/2 apart (cond(Ks) = 1.8e5 for the 1458-centre grid, inside the
well-conditioned range h >= l/3 of mrac_notes.md sec 4.4). The default box, the operating
envelope of the paper's manoeuvres around the cruise point, is roll +-10 deg, pitch +-20 deg
(the command limit of sec IV-B), heading error +-180 deg (the heading axis gets a single centre
and a wide scale: f does not depend on it), roll rate +-3 deg/s, pitch and yaw rates +-5 deg/s,
u = 1.5 +- 0.2 m/s, v and w +-0.1 m/s. The grid layout (``grid_counts``) fills the axes in
the order pitch, roll, w, pitch rate, yaw rate, v, roll rate, u, heading (the paper's 1458 =
2 * 3^6 centres give 3 points on the first six axes, 2 on the roll rate, 1 on u and heading).

Heading frame. The observation's heading (wrapped to [-pi, pi)) and heading command are
unwrapped inside the state by accumulating wrapped differences, relative to the heading at the
episode start, so ``e = x - x_r`` has no 2 pi jumps. The law (8) and the regressors of (10),
(11) use the heading *relative to the current command* (``x_psi = psi - psi_cmd``,
``r_psi = 0``). This is exact for the ideal gains, because (27) and (7) are invariant to a
common heading offset (``A c e_psi = 0``, ``A_r c e_psi + B_r c e_psi = 0``), and it keeps the
regressors bounded: with the absolute heading in x, Kx would adapt on the heading itself, and
after a few large turns the sampled-data gain ``dt M_x ||x||^2 ||B^T P B||`` exceeds 1.

Sampled-data implementation (mrac_notes.md sec 5.1). One ``predict`` call is one control
period ``dt`` (0.1 s): measure ``x_k``, form ``e_k = x_k - x_r[k]``, compute ``u_k`` with the
current parameters and hold it (ZOH; the env integrates the plant); propagate the reference
model exactly, ``x_r[k+1] = expm(A_r dt) x_r[k] + ...`` (Van Loan, computed once); then update
the parameters by one explicit Euler step of (10)-(12) from ``(x_k, e_k)``. The adaptation
bandwidth ``gamma_f k(0) lambda_max(Bk) ||B^T P B||`` must stay well below ``1/dt``
(:attr:`MRACPolicy.adaptation_bandwidth`).

Fin saturation. The +-20 deg limits are hard. The controller reproduces the env's action
pipeline (clip the normalised action to [-1, 1], mix to the four fins, clip each fin, and
reconstruct the applied virtual commands; the cruciform geometry and the limit are public design
knowledge, not hydrodynamic parameters) and so knows ``u_applied``. ``saturation`` selects:

* ``"hedge"`` (default): pseudo-control hedging of the reference model,
  ``x_r_dot = A_r x_r + B_r r + B (u_applied - u_cmd)``; the saturation deficit then cancels in
  the error dynamics (15), so the adaptation does not wind up on errors the fins cannot remove;
* ``"freeze"``: no adaptation on steps where any fin saturates;
* ``"none"``: the saturation is ignored (classic MRAC; parameters may wind up).

Parameter bounds. Optional RKHS-norm projection of f_hat (mrac_notes.md secs 3.6, 5.2): the
squared norm ``S = ||f_hat||_H^2 = trace(Bk A^T Ks A)`` (with the factorised Ks) is tracked
exactly in O(1), the Lavretsky-Gibson projection (Gamma-weighted, i.e. radial in the RKHS norm)
acts in the annulus ``S > rkhs_norm_bound^2 / (1 + eps)``, and a hard backstop rescales A
after each step if ``S > rkhs_norm_bound^2``. Kx and Kr are clipped element-wise to a box
around the ideal gains (``gain_box`` times the largest ideal gain of each control channel);
since the adaptation rates M_x, M_r are diagonal, element-wise clipping is the projection in the
``M^{-1}`` metric of the Lyapunov function (18), which keeps its Lyapunov property.

State and purity. The adaptive state is the frozen :class:`MRACState` (batched over envs),
carried through ``predict``'s ``state``; predict is a pure function ``(obs, state) ->
(action, new_state)``. It never writes into the passed state: the arrays of a state are
read-only and shared copy-on-write (an array that does not change during a step, e.g. A inside
the dead zone, is reused by the new state; a changed one is a new array), so no N x 3 array is
copied beyond the one new coefficient matrix an adaptation step creates. The controller uses the
observation only, never the env's true parameters, buoyancy or ``info``.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from controllers import _compiled
from controllers.basis import KernelBasisLike
from controllers.centers import KernelBasis, grid_centers, grid_counts, p_greedy
from controllers.kernels import (
    PAPER_OUTPUT_MATRIX,
    Gaussian,
    Matern12,
    Matern32,
    Matern52,
    ScalarKernel,
    SeparableKernel,
)
from controllers.reference_model import (
    DiscreteReferenceModel,
    ReferenceModel,
    discretise_reference_model,
    ideal_gains,
    lyapunov_matrix,
    natural_frequency_for_fin_authority,
    second_order_reference_model,
)

__all__ = [
    "KERNEL_INPUT_NAMES",
    "MRACPolicy",
    "MRACSettings",
    "MRACState",
    "NonFiniteError",
    "PolicyFileError",
    "RKHSMRAC",
    "SATURATION_MODES",
    "STRICT_PAPER",
    "UltimateBound",
    "applied_virtual_fins",
    "env_design",
    "noise_aware_settings",
    "strict_paper_settings",
    "noise_dead_zone",
]

Array = NDArray[np.float64]

SATURATION_MODES = ("hedge", "freeze", "none")
KERNEL_FAMILIES: dict[str, type[ScalarKernel]] = {
    "matern12": Matern12,
    "matern32": Matern32,
    "matern52": Matern52,
    "gaussian": Gaussian,
}
#: Observation names the controller reads (auv_env's layout; any order is accepted).
STATE_NAMES = ("roll", "pitch", "yaw", "roll_rate", "pitch_rate", "yaw_rate")
COMMAND_NAMES = ("roll_cmd", "pitch_cmd", "yaw_cmd")
VELOCITY_NAMES = ("u", "v", "w")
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
FILE_FORMAT = "controllers.mrac/2"

# cruciform tail (auv_dynamics.md sec 3): physical (top, bottom, port, starboard) = MIX @ virtual
# (roll, elevator, rudder); UNMIX reconstructs the applied virtual commands from the fins.
_MIX = np.array([[1.0, 0.0, -1.0], [1.0, 0.0, 1.0], [1.0, 1.0, 0.0], [1.0, -1.0, 0.0]])
_UNMIX = np.array([[0.25, 0.25, 0.25, 0.25], [0.0, 0.0, 0.5, -0.5], [-0.5, 0.5, 0.0, 0.0]])
_TWO_PI = 2.0 * math.pi
_new_object = object.__new__
_FLOAT32 = np.dtype(np.float32)  # float32 observations convert exactly (compiled path)
_FLOAT64 = np.dtype(np.float64)
_SIGNALS_SHAPE = (1, 10)
_COUNTERS_SHAPE = (1, 2)
_GAINS_SHAPE = (1, 9, 3)
_OUTSIDE_DEAD_ZONE = _compiled.OUTSIDE_DEAD_ZONE
_GAINS_UPDATED = _compiled.GAINS_UPDATED
_COEFFICIENTS_UPDATED = _compiled.COEFFICIENTS_UPDATED
_NON_FINITE = _compiled.NON_FINITE
#: Largest number of kernel centres: the Gram matrix and its inverse take 16 N^2 bytes
#: (6.4 GB at N = 20,000).
MAX_CENTRES = 20_000
#: The least-squares comparison of :meth:`MRACPolicy.ultimate_bound` solves an N x N system.
MAX_LEAST_SQUARES_CENTRES = MAX_CENTRES
#: Entries of one chunk of a kernel matrix (M, N) for f_hat and the bounds (32 MB).
_KERNEL_MATRIX_ENTRIES = 1 << 22
#: The kernel law's sampled-data gain dt * adaptation_bandwidth must stay below this (the
#: explicit Euler step of a mode with that rate is unstable above 2).
MAX_SAMPLED_GAIN = 2.0
#: Quantile of ||n|| (chi distribution, 6 degrees of freedom) the noise-aware dead zone covers.
NOISE_QUANTILE = 0.999


def applied_virtual_fins(virtual_rad: ArrayLike, fin_limit_rad: float) -> Array:
    """Virtual (roll, elevator, rudder) commands the four clipped fins actually apply.

    Mix to (top, bottom, port, starboard), clip each fin to +-``fin_limit_rad``, reconstruct
    (auv_dynamics.md sec 3). Same result as ``auv_env.fins.mix_and_clip(...)[1]``.

    :param virtual_rad: (..., 3) rad.
    :param fin_limit_rad: rad, > 0.
    :return: (..., 3) rad.
    """
    if not fin_limit_rad > 0.0:
        raise ValueError(f"fin_limit_rad must be positive, got {fin_limit_rad!r}")
    physical = np.clip(np.asarray(virtual_rad, dtype=float) @ _MIX.T, -fin_limit_rad, fin_limit_rad)
    return physical @ _UNMIX.T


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
_OPTIONAL_FLOAT_FIELDS = ("gain_box", "rkhs_norm_bound")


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
    :param kernel: scalar kernel family (``matern12``, ``matern32``, ``matern52``, ``gaussian``).
    :param amplitude: k(x, x) of the scalar kernel (paper: 0.1).
    :param length_scale: length scale in normalised coordinates (paper: 0.3).
    :param output_matrix: Bk of the separable kernel (29).
    :param box_center: centre of the centre box in kernel-input units (KERNEL_INPUT_NAMES).
    :param box_halfwidth: half-widths of the centre box, physical units (rad, rad/s, m/s).
    :param normalised_halfwidth: the half-width each box axis maps to before the length scale.
    :param dims_priority: kernel-input axes from most to least important (grid layout).
    :param jitter: Gram jitter relative to k(0).
    :param max_condition: largest accepted cond(Ks).
    :param leakage: sigma of the sigma-modification, 1/s, >= 0 (0: none; see
        :class:`RKHSMRAC`): outside the dead zone ``Kx' = -M_x x w^T - sigma (Kx - Kx*)``,
        ``Kr' = -M_r r w^T - sigma (Kr - Kr*)`` and ``A' = gamma_f u w^T - sigma A``.

    Defaults (tuned on paper-exp1 shortened to 300 s, checked on the full paper-exp1,
    paper-exp2 and the random scenario):

    * ``gamma_f = 20``: kernel adaptation bandwidth ``gamma_f k(0) lambda_max(Bk) ||B^T P B||``
      = 2.9 1/s = 0.3 / dt with the VT 690 design (||B^T P B|| = 0.98 for Q = I); larger gains
      lower the error a little more but approach the sampled-data limit (mrac_notes.md sec 5.1).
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

    def __post_init__(self) -> None:
        """Normalise scalars to tuples and validate every field."""
        put = object.__setattr__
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
                "rkhs_norm_bound",
                self.rkhs_norm_bound is None or self.rkhs_norm_bound > 0.0,
                "None or > 0",
            ),
            ("projection_tolerance", self.projection_tolerance > 0.0, "> 0"),
            ("kernel", self.kernel in KERNEL_FAMILIES, f"one of {tuple(KERNEL_FAMILIES)}"),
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


def _readonly(array: np.ndarray) -> np.ndarray:
    array.flags.writeable = False
    return array


#: Columns of :attr:`MRACState.signals`.
SIGNAL_COLUMNS = (
    "x_r_roll",
    "x_r_pitch",
    "x_r_yaw",
    "x_r_roll_rate",
    "x_r_pitch_rate",
    "x_r_yaw_rate",
    "heading_origin",
    "yaw_unwrapped",
    "yaw_cmd_unwrapped",
    "rkhs_norm_sq",
)


@dataclass(frozen=True)
class MRACState:
    """Adaptive and episode state of the controller, batched over ``n_envs`` environments.

    Three arrays (read-only; :meth:`copy` gives independent copies), with named views:

    :param gains: (n, 9, 3) stacked ``[Kx; Kr]`` (views :attr:`kx` (n, 6, 3), :attr:`kr`
        (n, 3, 3)); the control law (8) uses ``Kx^T x + Kr^T r``.
    :param coefficients_t: (n, 3, N) the transposed coefficient matrix A^T of
        ``f_hat = Bk A^T k`` (N = 0 without the kernel term); :attr:`coefficients` is the
        (n, N, 3) view A. (Stored transposed so that the rank-one update ``A^T += c w u^T`` and
        ``A^T k`` run along contiguous rows of length N.)
    :param signals: (n, 10) float, columns :data:`SIGNAL_COLUMNS`: the reference-model state
        x_r (6, heading relative to ``heading_origin``, unwrapped), ``heading_origin`` (rad, the
        observed wrapped heading at the episode start), ``yaw_unwrapped`` and
        ``yaw_cmd_unwrapped`` (rad, heading and heading command unwrapped by accumulating
        wrapped differences, relative to ``heading_origin``) and ``rkhs_norm_sq``
        (S = ||f_hat||_H^2 with the factorised Gram, tracked in O(1)).
    :param counters: (n, 2) int64: control steps since the episode start, and the steps on
        which the parameters adapted (outside the dead zone).
    """

    gains: np.ndarray
    coefficients_t: np.ndarray
    signals: np.ndarray
    counters: np.ndarray

    ARRAY_FIELDS: ClassVar[tuple[str, ...]] = ("gains", "coefficients_t", "signals", "counters")

    def validate(self, n_centres: int | None = None) -> MRACState:
        """Check that the shapes agree (and N, if given); return self.

        :param n_centres: expected N, or None.
        :raises ValueError: naming the inconsistent shapes.
        """
        n = self.gains.shape[0]
        coef = self.coefficients_t
        bad = (
            self.gains.shape[1:] != (9, 3)
            or coef.ndim != 3
            or coef.shape[0] != n
            or coef.shape[1] != 3
            or self.signals.shape != (n, 10)
            or self.counters.shape != (n, 2)
            or (n_centres is not None and coef.shape[2] != n_centres)
        )
        if bad:
            raise ValueError(
                f"inconsistent MRACState: gains {self.gains.shape}, coefficients "
                f"{self.coefficients.shape}, signals {self.signals.shape}, counters "
                f"{self.counters.shape} (expected (n, 9, 3), (n, {n_centres or 'N'}, 3), (n, 10), "
                f"(n, 2))"
            )
        return self

    @property
    def coefficients(self) -> np.ndarray:
        """(n, N, 3) coefficient matrix A (a view of :attr:`coefficients_t`)."""
        return self.coefficients_t.transpose(0, 2, 1)

    @property
    def n_envs(self) -> int:
        """Batch size."""
        return int(self.gains.shape[0])

    @property
    def kx(self) -> np.ndarray:
        """(n, 6, 3) Kx."""
        return self.gains[:, :6]

    @property
    def kr(self) -> np.ndarray:
        """(n, 3, 3) Kr."""
        return self.gains[:, 6:]

    @property
    def reference_state(self) -> np.ndarray:
        """(n, 6) reference-model state x_r (heading relative to ``heading_origin``)."""
        return self.signals[:, :6]

    @property
    def heading_origin(self) -> np.ndarray:
        """(n,) rad, observed heading at the episode start."""
        return self.signals[:, 6]

    @property
    def yaw_unwrapped(self) -> np.ndarray:
        """(n,) rad, unwrapped heading relative to ``heading_origin``."""
        return self.signals[:, 7]

    @property
    def yaw_cmd_unwrapped(self) -> np.ndarray:
        """(n,) rad, unwrapped heading command relative to ``heading_origin``."""
        return self.signals[:, 8]

    @property
    def rkhs_norm_sq(self) -> np.ndarray:
        """(n,) S = ||f_hat||_H^2."""
        return self.signals[:, 9]

    @property
    def steps(self) -> np.ndarray:
        """(n,) control steps since the episode start."""
        return self.counters[:, 0]

    @property
    def adapting_steps(self) -> np.ndarray:
        """(n,) steps on which the parameters adapted."""
        return self.counters[:, 1]

    def copy(self) -> MRACState:
        """Deep copy (read-only arrays)."""
        return MRACState(**{n: _readonly(np.array(getattr(self, n))) for n in self.ARRAY_FIELDS})

    def select(self, index: int) -> MRACState:
        """The state of env ``index`` as a batch of one (shares memory).

        :param index: 0 <= index < n_envs.
        """
        if not 0 <= index < self.n_envs:
            raise ValueError(f"index must be in [0, {self.n_envs}), got {index!r}")
        return MRACState(**{n: getattr(self, n)[index : index + 1] for n in self.ARRAY_FIELDS})

    @staticmethod
    def stack(states: Sequence[MRACState]) -> MRACState:
        """Concatenate states along the batch axis.

        :param states: one or more states with the same N.
        """
        if not states:
            raise ValueError("states must be a non-empty sequence of MRACState")
        return MRACState(
            **{
                n: _readonly(np.concatenate([getattr(s, n) for s in states]))
                for n in MRACState.ARRAY_FIELDS
            }
        )


@dataclass(frozen=True)
class UltimateBound:
    """Dead-zone lower bounds (16) and the ultimate bound on ||e|| (paper sec III, notes sec 4.3).

    :param pb_norm: ||P B||_2.
    :param lambda_min_q: lambda_min(Q).
    :param level_set_factor: sqrt(lambda_max(P) / lambda_min(P)) (notes sec 3.3).
    :param n_samples: number of sample points used for the suprema.
    :param sup_power_function: max over the samples of the scalar power function P_s.
    :param sup_operator_power_function: sqrt(lambda_max(Bk)) * sup P_s (Corollary 1).
    :param rkhs_norm_bound: R of the uncertainty class B_R (None if not given).
    :param c_apriori: C = R sqrt(lambda_max(Bk)) sup P_s of Corollary 1 (None without R).
    :param dead_zone_apriori: 2 ||PB|| C / lambda_min(Q) from c_apriori (16).
    :param c_empirical: max over the samples of ||f(x) - f_N*(x)|| (None without f samples).
    :param comparison: how f_N* was built: ``"interpolant"`` (Pi_N f, from a callable f) or
        ``"least-squares"`` (fit of the samples in H_N; any fixed element of H_N is a valid
        comparison element in the proof of Prop. 1, notes sec 3.3), or None.
    :param comparison_rkhs_norm: ||f_N*||_H (a lower bound for ||f||_H if f_N* = Pi_N f).
    :param dead_zone_empirical: 2 ||PB|| c_empirical / lambda_min(Q) (16).
    :param dead_zone: the controller's dead zone.
    :param ultimate_bound_apriori: max(dead_zone, dead_zone_apriori) * level_set_factor.
    :param ultimate_bound_empirical: max(dead_zone, dead_zone_empirical) * level_set_factor.
    """

    pb_norm: float
    lambda_min_q: float
    level_set_factor: float
    n_samples: int
    sup_power_function: float
    sup_operator_power_function: float
    rkhs_norm_bound: float | None
    c_apriori: float | None
    dead_zone_apriori: float | None
    c_empirical: float | None
    comparison: str | None
    comparison_rkhs_norm: float | None
    dead_zone_empirical: float | None
    dead_zone: float
    ultimate_bound_apriori: float | None
    ultimate_bound_empirical: float | None


class PolicyFileError(ValueError):
    """A saved policy file is corrupt, of another kind, or does not match what is expected."""


@dataclass(frozen=True)
class EnvDesign:
    """What a controller may know about an env: names, timing, fin limit, design model.

    :param obs_names: observation names.
    :param control_dt: s, control period.
    :param fin_limit_rad: rad, per-fin deflection limit.
    :param design_a: (6, 6) design A of (27).
    :param design_b: (6, 3) design B of (27).
    """

    obs_names: tuple[str, ...]
    control_dt: float
    fin_limit_rad: float
    design_a: Array
    design_b: Array


def env_design(env: Any) -> EnvDesign:
    """Read the public design information of a gym env, a wrapped env or an SB3-style VecEnv.

    Reads only ``obs_names``, ``control_dt``, ``fin_limit_rad`` and ``design_model()``.

    :param env: ``gymnasium.Env`` (wrapped or not) or a VecEnv (``get_attr``/``env_method``).
    """
    if hasattr(env, "get_attr") and hasattr(env, "env_method"):
        obs_names = env.get_attr("obs_names", indices=[0])[0]
        control_dt = env.get_attr("control_dt", indices=[0])[0]
        fin_limit = env.get_attr("fin_limit_rad", indices=[0])[0]
        a, b = env.env_method("design_model", indices=[0])[0]
    else:
        base = getattr(env, "unwrapped", env)
        missing = [
            n
            for n in ("obs_names", "control_dt", "fin_limit_rad", "design_model")
            if not hasattr(base, n)
        ]
        if missing:
            raise ValueError(f"env {env!r} lacks {missing}; an AUVAttitude-v0 env is expected")
        obs_names, control_dt, fin_limit = base.obs_names, base.control_dt, base.fin_limit_rad
        a, b = base.design_model()
    return EnvDesign(
        tuple(str(n) for n in obs_names),
        float(control_dt),
        float(fin_limit),
        np.array(a, dtype=float),
        np.array(b, dtype=float),
    )


@dataclass(frozen=True)
class _Layout:
    """Observation indices the hot path gathers."""

    gather: np.ndarray  # (12,) -> [x(6), r(3), u, v, w]
    n_obs: int


def _layout(obs_names: Sequence[str]) -> _Layout:
    names = list(obs_names)
    wanted = STATE_NAMES + COMMAND_NAMES + VELOCITY_NAMES
    missing = [n for n in wanted if n not in names]
    if missing:
        raise ValueError(f"obs_names lacks {missing}; got {tuple(names)}")
    return _Layout(
        gather=np.array([names.index(n) for n in wanted], dtype=np.intp), n_obs=len(names)
    )


class MRACPolicy:
    """Model-reference adaptive controller with an optional RKHS kernel term (module docstring).

    Use the ``from_env`` constructors of :class:`RKHSMRAC`, ``FixedGain`` or ``ClassicMRAC``.

    :param settings: design settings.
    :param design: env design information (:func:`env_design`).
    :param centres: (N, 9) kernel centres in kernel-input units (required iff use_kernel).
    """

    #: Name stored in saved files; subclasses override.
    kind: ClassVar[str] = "MRACPolicy"

    def __init__(
        self, settings: MRACSettings, design: EnvDesign, centres: ArrayLike | None = None
    ) -> None:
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
        self._layout = _layout(design.obs_names)
        self._dead_zone = settings.dead_zone
        self._hedge = settings.saturation == "hedge"
        self._freeze = settings.saturation == "freeze"
        self._norm_bound = settings.rkhs_norm_bound
        self._proj_eps = settings.projection_tolerance
        self._build_reference(settings, design)
        self._build_gains(settings)
        self._build_kernel(settings, centres)
        self._check_sampled_gain()
        self._build_compiled()

    def _check_sampled_gain(self) -> None:
        gain = self.adaptation_bandwidth * self.design.control_dt
        if gain >= MAX_SAMPLED_GAIN:
            limit = self.settings.gamma_f * MAX_SAMPLED_GAIN / gain
            raise ValueError(
                f"gamma_f={self.settings.gamma_f!r}: the kernel law's sampled-data gain "
                f"dt * gamma_f k(0) lambda_max(Bk) ||B^T P B|| = {gain:.3g} must be below "
                f"{MAX_SAMPLED_GAIN:g} (explicit Euler at the control rate diverges above it); "
                f"use gamma_f < {limit:.4g} (well below for a margin)"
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

    def _build_kernel(self, s: MRACSettings, centres: ArrayLike | None) -> None:
        self.kernel: SeparableKernel | None = None
        self.basis: KernelBasisLike | None = None
        self._coef_rate = 0.0
        self._coef_keep = 1.0
        if not s.use_kernel:
            if centres is not None and np.size(centres) > 0:
                raise ValueError("centres given but use_kernel is False")
            self.centres = _readonly(np.zeros((0, 9)))
            return
        if centres is None:
            raise ValueError("use_kernel=True needs centres (N, 9) in kernel-input units")
        scalar = KERNEL_FAMILIES[s.kernel](
            amplitude=s.amplitude, length_scale=s.length_scale, input_scale=s.input_scale()
        )
        kernel = SeparableKernel(scalar=scalar, output_matrix=np.array(s.output_matrix))
        self.basis = KernelBasis(kernel, centres, jitter=s.jitter, max_condition=s.max_condition)
        self.kernel = self.basis.kernel
        self.centres = self.basis.centers
        # hot path (controllers.basis): k(z), and (k(z), u(z) = Ks^{-1} k(z)) while adapting
        self._kernel_vector = self.basis.kernel_vector
        self._kernel_vector_and_cardinal = self.basis.kernel_vector_and_cardinal
        self._bk = self.kernel.output_matrix
        self._coef_rate = s.gamma_f * self.design.control_dt
        self._coef_keep = 1.0 - s.leakage * self.design.control_dt

    def _build_compiled(self) -> None:
        """Constants of the compiled single-env step (controllers._compiled)."""
        n = self.n_centres
        self._n = n
        self._obs_shape = (self._layout.n_obs,)
        self._coef_shape = (1, 3, n)
        # empty stand-ins for unused arguments and outputs (nothing is ever written to them)
        self._no_kvec = np.zeros(0)
        self._no_gains = np.zeros((0, 9, 3))
        self._no_coef = np.zeros((0, 3, n))
        self._consts = _compiled.pack_constants(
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
        )

    # ------------------------------------------------------------------ properties
    @property
    def n_centres(self) -> int:
        """Number of kernel centres N (0 without kernel term)."""
        return int(self.centres.shape[0])

    @property
    def ideal_gains(self) -> np.ndarray:
        """(9, 3) stacked ideal ``[Kx; Kr]`` of the matching conditions (14)."""
        return self._ideal_gains

    @property
    def adaptation_bandwidth(self) -> float:
        """Kernel-law bandwidth gamma_f k(0) lambda_max(Bk) ||B^T P B||, 1/s (notes sec 5.1).

        An upper bound (the function update is gamma_f K_N(z, z) w with K_N <= k(0) Bk); keep it
        well below 1/dt.
        """
        if self.kernel is None:
            return 0.0
        btpb = np.linalg.norm(self.design.design_b.T @ self.pb, 2)
        return self.settings.gamma_f * self.kernel.scalar.diag_value * self.kernel.lambda_max * btpb

    def gain_adaptation_bandwidth(
        self, state_norm: float, command_norm: float
    ) -> tuple[float, float]:
        """Bandwidths ``max(M) ||phi||^2 ||B^T P B||`` (1/s) of the Kx and Kr laws (10), (11).

        The sampled-data step is stable only while ``dt`` times these stays well below 1.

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
            coefficients_t=_readonly(np.zeros((n, 3, self.n_centres))),
            signals=_readonly(signals),
            counters=_readonly(np.zeros((n, 2), dtype=np.int64)),
        )

    def _reset_where(self, obs: Array, state: MRACState | None, episode_start: Any) -> MRACState:
        n = obs.shape[0]
        if state is None:
            return self.initial_state(obs)
        if type(state) is not MRACState:
            raise ValueError(f"state must be None or an MRACState, got {type(state).__name__}")
        if state.gains.shape[0] != n or state.coefficients_t.shape[2] != self.n_centres:
            raise ValueError(
                f"state has n_envs={state.n_envs} and N={state.coefficients.shape[1]}; the "
                f"observation batch has n={n} and the policy N={self.n_centres}"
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
        if (
            episode_start is None
            and type(state) is MRACState
            and type(observation) is np.ndarray
            and (observation.dtype is _FLOAT32 or observation.dtype is _FLOAT64)
            and observation.shape == self._obs_shape
            and self._compiled_shapes(state)
        ):  # fast path: one env, one observation, no reset; validated by kernel_input
            z = np.empty(9)
            outside = _compiled.kernel_input(
                observation, self._layout.gather, state.signals, self._consts, z, True
            )
            if outside:  # all entries finite and far from overflow: nothing to reject
                return self._step_compiled(observation, state, z, outside)
        obs = self._check_obs(observation)
        st = self._reset_where(obs, state, episode_start)
        if obs.shape[0] == 1:
            action, new = self._step_one(obs[0], st)
            return (action if np.ndim(observation) == 1 else action[None]), new
        return self._step_batch(obs, st)

    def _compiled_shapes(self, st: MRACState) -> bool:
        """Whether a state has the shapes of a batch of one for this policy."""
        return (
            st.gains.shape == _GAINS_SHAPE
            and st.coefficients_t.shape == self._coef_shape
            and st.signals.shape == _SIGNALS_SHAPE
            and st.counters.shape == _COUNTERS_SHAPE
        )

    def _step_one(self, obs: Array, st: MRACState) -> tuple[np.ndarray, MRACState]:
        """Step for a batch of one (the compiled law, controllers._compiled).

        :param obs: (n_obs,) validated observation.
        :param st: state of one env.
        """
        if not self._compiled_shapes(st):
            st.validate(self.n_centres)
        z = np.empty(9)
        outside = _compiled.kernel_input(
            obs, self._layout.gather, st.signals, self._consts, z, False
        )
        return self._step_compiled(obs, st, z, outside)

    def _step_compiled(
        self, obs: Array, st: MRACState, z: Array, outside: int
    ) -> tuple[np.ndarray, MRACState]:
        """k(z) and u(z) = Ks^{-1} k(z) from the basis, then the rest of the step compiled.

        :param obs: (n_obs,) validated observation.
        :param st: state of one env (shapes checked).
        :param z: kernel input.
        :param outside: dead-zone code of ``_compiled.kernel_input``.
        """
        if self.basis is not None:
            if outside == _OUTSIDE_DEAD_ZONE and self._coef_rate > 0.0:
                # u(z) = Ks^{-1} k(z); unused if "freeze" stops the step
                kvec, card = self._kernel_vector_and_cardinal(z)
            else:
                kvec, card = self._kernel_vector(z), self._no_kvec
        else:
            kvec = card = self._no_kvec
        action = np.empty(3, np.float32)
        signals = np.empty(_SIGNALS_SHAPE)
        counters = np.empty(_COUNTERS_SHAPE, np.int64)
        if outside == _OUTSIDE_DEAD_ZONE:  # outputs of the parameter step
            gains = np.empty(_GAINS_SHAPE)
            coef = np.empty(self._coef_shape) if self._coef_rate > 0.0 else self._no_coef
        else:
            gains, coef = self._no_gains, self._no_coef
        code = _compiled.step_one(
            obs,
            self._layout.gather,
            st.signals,
            st.counters,
            st.gains,
            st.coefficients_t,
            kvec,
            card,
            outside,
            self._consts,
            action,
            signals,
            counters,
            gains,
            coef,
        )
        if code & _NON_FINITE:
            _raise_non_finite(obs, action, signals, gains, coef, code)
        signals.setflags(write=False)
        counters.setflags(write=False)
        if code & _GAINS_UPDATED:
            gains.setflags(write=False)
        else:
            gains = st.gains
        if code & _COEFFICIENTS_UPDATED:
            coef.setflags(write=False)
        else:
            coef = st.coefficients_t
        new = _new_object(MRACState)  # what the dataclass __init__ does, without its overhead
        fields_ = new.__dict__
        fields_["gains"] = gains
        fields_["coefficients_t"] = coef
        fields_["signals"] = signals
        fields_["counters"] = counters
        return action, new

    def _step_batch(self, obs: Array, st: MRACState) -> tuple[np.ndarray, MRACState]:
        """Step for a batch of n > 1 envs: the compiled law of :meth:`_step_one`, env after env.

        k(z) (and u(z) for envs outside the dead zone whose coefficients adapt) come from the
        basis for each env, as in the single-env step; then one compiled call steps every env
        (``_compiled.step_batch``). A new parameter array is made only if some env updated it
        (the rows of the others are copied); otherwise the state's array is shared.

        :param obs: (n, n_obs) validated observations.
        :param st: state of the n envs (n and N checked).
        """
        st.validate(self.n_centres)
        n = obs.shape[0]
        obs = np.ascontiguousarray(obs)
        z = np.empty((n, 9))
        outside = np.empty(n, np.int64)
        _compiled.kernel_inputs(obs, self._layout.gather, st.signals, self._consts, z, outside)
        any_outside = bool(np.any(outside == _OUTSIDE_DEAD_ZONE))
        adapt_coef = self._coef_rate > 0.0
        n_centres = self._n
        if self.basis is not None:
            kvecs = np.empty((n, n_centres))
            need_card = outside == _OUTSIDE_DEAD_ZONE if adapt_coef else np.zeros(n, bool)
            cards = np.empty((n, n_centres if need_card.any() else 0))
            for i in range(n):
                if need_card[i]:
                    kvecs[i], cards[i] = self._kernel_vector_and_cardinal(z[i])
                else:
                    kvecs[i] = self._kernel_vector(z[i])
        else:
            kvecs = cards = np.empty((n, 0))
        action = np.empty((n, 3), np.float32)
        signals = np.empty((n, 10))
        counters = np.empty((n, 2), np.int64)
        adapt_gains = any_outside and self._gain_rate is not None
        gains = np.empty((n if adapt_gains else 0, 9, 3))
        coef = np.empty((n if any_outside and adapt_coef else 0, 3, n_centres))
        codes = np.empty(n, np.int64)
        code = _compiled.step_batch(
            obs,
            self._layout.gather,
            st.signals,
            st.counters,
            st.gains,
            st.coefficients_t,
            kvecs,
            cards,
            outside,
            self._consts,
            action,
            signals,
            counters,
            gains,
            coef,
            codes,
        )
        if code & _NON_FINITE:
            _raise_non_finite(obs, action, signals, gains, coef, code)
        gains = _readonly(gains) if code & _GAINS_UPDATED else st.gains
        coef = _readonly(coef) if code & _COEFFICIENTS_UPDATED else st.coefficients_t
        return action, MRACState(gains, coef, _readonly(signals), _readonly(counters))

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
        out = _kernel_expansion(basis, points, coef) @ basis.kernel.output_matrix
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
        """Right-hand side of (16), 2 ||PB|| C / lambda_min(Q).

        :param c: the constant C (>= 0).
        """
        if not c >= 0.0:
            raise ValueError(f"c must be >= 0, got {c!r}")
        return (
            2.0 * float(np.linalg.norm(self.pb, 2)) * c / float(np.min(np.linalg.eigvalsh(self.q)))
        )

    def ultimate_bound(
        self,
        samples: ArrayLike,
        f_samples: Any = None,
        rkhs_norm_bound: float | None = None,
        ridge: float = 1e-8,
    ) -> UltimateBound:
        """Dead-zone lower bounds (16) over a sample set Omega and the resulting ultimate bounds.

        :param samples: (M, 9) kernel inputs standing for the set Omega of Prop. 1.
        :param f_samples: the true f, either a callable ``f(z (M, 9)) -> (M, 3)`` (then
            f_N* = Pi_N f, the interpolant at the centres) or an (M, 3) array of f at the
            samples (then f_N* is the ridge-regularised least-squares fit in H_N); or None.
        :param rkhs_norm_bound: R of the class B_R for Corollary 1 (None: the projection bound
            of the settings, if any).
        :param ridge: ridge parameter (relative to k(0)) of the least-squares comparison.
        """
        basis = self._require_kernel()
        pts = np.atleast_2d(np.asarray(samples, dtype=float))
        if pts.ndim != 2 or pts.shape[1] != 9 or not np.all(np.isfinite(pts)):
            raise ValueError(f"samples must be finite with shape (M, 9), got {np.shape(samples)}")
        pb_norm = float(np.linalg.norm(self.pb, 2))
        lam_q = float(np.min(np.linalg.eigvalsh(self.q)))
        eig_p = np.linalg.eigvalsh(self.p)
        factor = math.sqrt(eig_p[-1] / eig_p[0])
        sup_p = float(np.max(basis.power_function_many(pts)))
        sup_op = math.sqrt(basis.kernel.lambda_max) * sup_p
        radius = (
            self.settings.rkhs_norm_bound if rkhs_norm_bound is None else float(rkhs_norm_bound)
        )
        c_apriori = None if radius is None else radius * sup_op
        c_emp, comparison, comp_norm = self._empirical_c(basis, pts, f_samples, ridge)
        dz = self.settings.dead_zone
        dz_a = None if c_apriori is None else self.dead_zone_lower_bound(c_apriori)
        dz_e = None if c_emp is None else self.dead_zone_lower_bound(c_emp)
        return UltimateBound(
            pb_norm=pb_norm,
            lambda_min_q=lam_q,
            level_set_factor=factor,
            n_samples=int(pts.shape[0]),
            sup_power_function=sup_p,
            sup_operator_power_function=sup_op,
            rkhs_norm_bound=radius,
            c_apriori=c_apriori,
            dead_zone_apriori=dz_a,
            c_empirical=c_emp,
            comparison=comparison,
            comparison_rkhs_norm=comp_norm,
            dead_zone_empirical=dz_e,
            dead_zone=dz,
            ultimate_bound_apriori=None if dz_a is None else max(dz, dz_a) * factor,
            ultimate_bound_empirical=None if dz_e is None else max(dz, dz_e) * factor,
        )

    @staticmethod
    def _empirical_c(
        basis: KernelBasisLike, pts: Array, f_samples: Any, ridge: float
    ) -> tuple[float | None, str | None, float | None]:
        if f_samples is None:
            return None, None, None
        bk = basis.kernel.output_matrix
        if callable(f_samples):
            values_c = np.asarray(f_samples(basis.centers), dtype=float)
            values_s = np.asarray(f_samples(pts), dtype=float)
            coef = basis.interpolate(values_c)
            comparison = "interpolant"
        else:
            values_s = np.asarray(f_samples, dtype=float)
            if values_s.shape != (pts.shape[0], 3):
                raise ValueError(
                    f"f_samples must have shape ({pts.shape[0]}, 3), got {values_s.shape}"
                )
            n = basis.n_centers
            if n > MAX_LEAST_SQUARES_CENTRES:
                raise ValueError(
                    f"the least-squares comparison (f_samples an array) solves an N x N system: "
                    f"it is limited to N <= {MAX_LEAST_SQUARES_CENTRES}, the basis has N = {n}; "
                    f"pass f_samples as a callable (the interpolant Pi_N f, O(N) memory)"
                )
            kmat = basis.kernel_matrix(pts)  # (M, N)
            k0 = basis.kernel.scalar.diag_value
            gram = kmat.T @ kmat + ridge * k0 * basis.kernel_matrix(basis.centers)  # + ridge Ks
            coef = np.linalg.solve(gram, kmat.T @ values_s) @ np.linalg.inv(bk)
            comparison = "least-squares"
        fit = _kernel_expansion(basis, pts, coef) @ bk
        c_emp = float(np.max(np.linalg.norm(values_s - fit, axis=1)))
        return c_emp, comparison, math.sqrt(basis.rkhs_norm_sq(coef))

    def with_dead_zone(self, dead_zone: float) -> MRACPolicy:
        """A copy of this policy with another dead zone, e.g. from (16).

        Typical use: ``policy.with_dead_zone(policy.ultimate_bound(...).dead_zone_apriori)``.

        :param dead_zone: >= 0.
        """
        return type(self)(
            replace(self.settings, dead_zone=float(dead_zone)),
            self.design,
            self.centres if self.settings.use_kernel else None,
        )

    # ------------------------------------------------------------------ save / load
    def save(self, path: str | Path, state: MRACState | None = None) -> Path:
        """Write settings, design, centres and (optionally) a state to one ``.npz`` file.

        The file holds the arrays and a JSON metadata record (kind, format, settings, obs
        names, timing, fin limit, a SHA-256 checksum of every array and one of the metadata
        itself, so that every byte that matters is checksummed).

        :param path: target path (``.npz`` is appended by numpy if missing).
        :param state: state to store (``RKHSMRAC.load(path).saved_state``), or None.
        """
        arrays: dict[str, np.ndarray] = {
            "centres": np.asarray(self.centres),
            "design_a": self.design.design_a,
            "design_b": self.design.design_b,
        }
        if state is not None:
            if state.coefficients_t.shape[2] != self.n_centres:
                raise ValueError(
                    f"state has N={state.coefficients_t.shape[2]}, policy N={self.n_centres}"
                )
            arrays.update(
                {f"state.{n}": np.asarray(getattr(state, n)) for n in MRACState.ARRAY_FIELDS}
            )
        meta = {
            "format": FILE_FORMAT,
            "kind": self.kind,
            "settings": self.settings.to_dict(),
            "obs_names": list(self.design.obs_names),
            "control_dt": self.design.control_dt,
            "fin_limit_rad": self.design.fin_limit_rad,
            "has_state": state is not None,
            "checksums": {k: _checksum(v) for k, v in arrays.items()},
        }
        meta["metadata_checksum"] = _metadata_checksum(meta)
        path = Path(path)
        np.savez(path, metadata=np.array(json.dumps(meta)), **arrays)
        return path if path.suffix == ".npz" else path.with_name(path.name + ".npz")

    @classmethod
    def load(cls, path: str | Path, env: Any = None) -> MRACPolicy:
        """Load a policy written by :meth:`save`; the stored state is ``policy.saved_state``.

        :param path: file path.
        :param env: optional env; if given, its obs names, timing, fin limit and design model
            must match the file's (the error names what differs).
        :raises PolicyFileError: corrupt file, another policy kind, or a mismatch with ``env``.
        """
        meta, arrays = _read_policy_file(Path(path))
        if meta["kind"] != cls.kind:
            raise PolicyFileError(f"{path} holds a {meta['kind']!r} policy, not {cls.kind!r}")
        for name in ("design_a", "design_b", "centres"):
            if name not in arrays:
                raise PolicyFileError(f"{path}: array {name!r} is missing")
        try:
            design = EnvDesign(
                tuple(meta["obs_names"]),
                float(meta["control_dt"]),
                float(meta["fin_limit_rad"]),
                _finite_float_array(arrays["design_a"], "design_a"),
                _finite_float_array(arrays["design_b"], "design_b"),
            )
            settings = MRACSettings.from_dict(meta["settings"])
            cls.check_kind_settings(settings)
        except (TypeError, ValueError) as exc:
            raise PolicyFileError(f"{path}: invalid design or settings: {exc}") from None
        if env is not None:
            _compare_design(design, env_design(env), path)
        try:
            centres = (
                _finite_float_array(arrays["centres"], "centres") if settings.use_kernel else None
            )
            policy = cls(settings, design, centres)
        except (TypeError, ValueError, np.linalg.LinAlgError) as exc:
            raise PolicyFileError(f"{path}: the stored policy cannot be built: {exc}") from None
        if meta["has_state"]:
            policy.saved_state = _stored_state(arrays, policy.n_centres, path)
        return policy

    @classmethod
    def check_kind_settings(cls, settings: MRACSettings) -> None:
        """Raise ValueError if ``settings`` do not describe a policy of this kind (subclasses
        fix some switches, e.g. ClassicMRAC has no kernel term)."""

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(N={self.n_centres}, gamma_f={self.settings.gamma_f}, "
            f"dead_zone={self.settings.dead_zone}, saturation={self.settings.saturation!r})"
        )


def _kernel_expansion(basis: KernelBasisLike, points: Array, coef: Array) -> Array:
    """A^T k(x) at M points, (M, m), in chunks of the (M, N) kernel matrix (bounded memory).

    :param basis: the basis.
    :param points: (M, d).
    :param coef: A, (N, m).
    """
    rows = max(1, _KERNEL_MATRIX_ENTRIES // max(basis.n_centers, 1))
    if points.shape[0] <= rows:
        return basis.kernel_matrix(points) @ coef
    return np.concatenate(
        [basis.kernel_matrix(points[i : i + rows]) @ coef for i in range(0, points.shape[0], rows)]
    )


def _wrap_array(angle: Array) -> Array:
    return (angle + math.pi) % _TWO_PI - math.pi


class NonFiniteError(FloatingPointError):
    """A control step would return or store a non-finite action or state."""


def _raise_non_finite(obs: Array, action: Any, signals: Any, gains: Any, coef: Any, code: int):
    """Raise :class:`NonFiniteError` naming the outputs of a step that are not finite."""
    parts = [("action", action), ("reference state / heading / RKHS norm (signals)", signals)]
    if code & _GAINS_UPDATED:
        parts.append(("gains Kx, Kr", gains))
    if code & _COEFFICIENTS_UPDATED:
        parts.append(("kernel coefficients A", coef))
    bad = [name for name, arr in parts if np.size(arr) and not np.all(np.isfinite(arr))]
    peak = float(np.max(np.abs(obs)))
    raise NonFiniteError(
        f"the MRAC step produced non-finite {', '.join(bad) or 'values'} (largest |observation| "
        f"entry {peak:.3g}); the state was not updated. Too large an observation or adaptation "
        f"gain (gamma_f, m_x, m_r without gain_box / rkhs_norm_bound) makes the law overflow"
    )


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


def _checksum(array: np.ndarray) -> str:
    arr = np.ascontiguousarray(array)
    return hashlib.sha256(
        str(arr.dtype).encode() + str(arr.shape).encode() + arr.tobytes()
    ).hexdigest()


def _metadata_checksum(meta: Mapping[str, Any]) -> str:
    """SHA-256 of the metadata record without its own checksum (canonical JSON)."""
    body = {k: v for k, v in meta.items() if k != "metadata_checksum"}
    return hashlib.sha256(json.dumps(body, sort_keys=True).encode()).hexdigest()


#: metadata key -> (accepted types, description), checked before anything is used
_META_FIELDS: dict[str, tuple[tuple[type, ...], str]] = {
    "format": ((str,), "a string"),
    "kind": ((str,), "a string"),
    "settings": ((dict,), "a mapping"),
    "obs_names": ((list,), "a list of names"),
    "control_dt": ((int, float), "a number"),
    "fin_limit_rad": ((int, float), "a number"),
    "has_state": ((bool,), "a bool"),
    "checksums": ((dict,), "a mapping"),
    "metadata_checksum": ((str,), "a string"),
}


def _read_policy_file(path: Path) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """Metadata and arrays of a policy file, all checksums verified.

    :raises PolicyFileError: for anything that is not an intact file written by
        :meth:`MRACPolicy.save` (unreadable, truncated, not an ``.npz`` archive, malformed or
        edited metadata, an array that does not match its checksum).
    """
    try:
        data = np.load(path, allow_pickle=False)
    except Exception as exc:  # any failure to open or parse is a bad file (zip, npy, OS errors)
        raise PolicyFileError(f"{path} is not a readable policy file: {exc!r}") from None
    if not isinstance(data, np.lib.npyio.NpzFile):
        raise PolicyFileError(
            f"{path} is not a readable policy file: it holds a single array, not the .npz "
            f"archive MRACPolicy.save writes"
        )
    try:
        with data:
            arrays = {k: data[k] for k in data.files}
    except Exception as exc:  # truncated or bit-flipped members: zlib, zip, format errors
        raise PolicyFileError(f"{path} is not a readable policy file: {exc!r}") from None
    meta = _read_metadata(arrays.pop("metadata", None), path)
    if set(meta["checksums"]) != set(arrays):
        raise PolicyFileError(
            f"{path}: arrays {sorted(arrays)} differ from the recorded {sorted(meta['checksums'])}"
        )
    for name, digest in meta["checksums"].items():
        if _checksum(arrays[name]) != digest:
            raise PolicyFileError(
                f"{path}: array {name!r} does not match its checksum (corrupt file)"
            )
    return meta, arrays


def _read_metadata(record: np.ndarray | None, path: Path) -> dict[str, Any]:
    if record is None:
        raise PolicyFileError(f"{path} has no 'metadata' record; not written by MRACPolicy.save")
    if record.shape != () or record.dtype.kind != "U":
        raise PolicyFileError(f"{path}: the metadata record is not a JSON string")
    try:
        meta = json.loads(str(record))
    except json.JSONDecodeError as exc:
        raise PolicyFileError(f"{path}: metadata is not valid JSON ({exc})") from None
    if not isinstance(meta, dict):
        raise PolicyFileError(
            f"{path}: metadata must be a JSON object, got a {type(meta).__name__}"
        )
    if meta.get("format") != FILE_FORMAT:
        raise PolicyFileError(f"{path}: format {meta.get('format')!r}, expected {FILE_FORMAT!r}")
    for key, (types, what) in _META_FIELDS.items():
        value = meta.get(key)
        if not isinstance(value, types) or (types == (int, float) and isinstance(value, bool)):
            raise PolicyFileError(f"{path}: metadata {key!r} must be {what}, got {value!r}")
    if meta["metadata_checksum"] != _metadata_checksum(meta):
        raise PolicyFileError(
            f"{path}: the metadata (settings, kind, design) does not match its checksum "
            f"(edited or corrupt file)"
        )
    return meta


def _finite_float_array(array: np.ndarray, name: str) -> Array:
    if array.dtype.kind != "f" or not np.all(np.isfinite(array)):
        raise ValueError(f"array {name!r} must be finite floats")
    return np.asarray(array, dtype=np.float64)


def _stored_state(arrays: dict[str, np.ndarray], n_centres: int, path: Any) -> MRACState:
    """The MRACState of a file, checked: present, of the right dtypes and shapes, finite."""
    parts = {}
    for name in MRACState.ARRAY_FIELDS:
        key = f"state.{name}"
        if key not in arrays:
            raise PolicyFileError(f"{path}: the stored state lacks {key!r}")
        arr = arrays[key]
        kind = "i" if name == "counters" else "f"
        if arr.dtype.kind != kind:
            raise PolicyFileError(f"{path}: stored {key} has dtype {arr.dtype}")
        if kind == "f" and not np.all(np.isfinite(arr)):
            raise PolicyFileError(f"{path}: stored {key} has non-finite entries")
        parts[name] = _readonly(np.array(arr, dtype=np.int64 if kind == "i" else np.float64))
    state = MRACState(**parts)
    try:
        state.validate(n_centres)
    except ValueError as exc:
        raise PolicyFileError(f"{path}: {exc}") from None
    return state


def _compare_design(stored: EnvDesign, actual: EnvDesign, path: Any) -> None:
    diffs = []
    if stored.obs_names != actual.obs_names:
        diffs.append(f"obs_names {stored.obs_names} != {actual.obs_names}")
    for name in ("control_dt", "fin_limit_rad"):
        if not math.isclose(getattr(stored, name), getattr(actual, name), rel_tol=1e-12):
            diffs.append(f"{name} {getattr(stored, name)} != {getattr(actual, name)}")
    for name in ("design_a", "design_b"):
        if not np.allclose(getattr(stored, name), getattr(actual, name), rtol=1e-12, atol=0.0):
            diffs.append(
                f"{name} differs (max |diff| "
                f"{np.max(np.abs(getattr(stored, name) - getattr(actual, name))):.3e})"
            )
    if diffs:
        raise PolicyFileError(f"{path} does not match the env: " + "; ".join(diffs))


def _centres_for(
    settings: MRACSettings, kernel_centres: Any, n_centers: int, candidates: ArrayLike | None
) -> Array:
    low, high = settings.box()
    if isinstance(kernel_centres, str):
        if isinstance(n_centers, bool) or not isinstance(n_centers, (int, np.integer)):
            raise ValueError(f"n_centers must be an int, got {n_centers!r}")
        if not 1 <= n_centers <= MAX_CENTRES:
            raise ValueError(
                f"n_centers must be in [1, {MAX_CENTRES}] (the Gram matrix and its inverse take "
                f"16 N^2 bytes: {16 * float(n_centers) ** 2 / 1e9:.3g} GB here), got {n_centers!r}"
            )
        if kernel_centres == "grid":
            return grid_centers(low, high, grid_counts(n_centers, settings.dims_priority))
        if kernel_centres == "p-greedy":
            if candidates is None:
                raise ValueError("centers='p-greedy' needs candidates (M, 9) in kernel-input units")
            scalar = KERNEL_FAMILIES[settings.kernel](
                amplitude=settings.amplitude,
                length_scale=settings.length_scale,
                input_scale=settings.input_scale(),
            )
            cand = np.asarray(candidates, dtype=float)
            index, _ = p_greedy(scalar, cand, n_centers)
            return cand[index]
        raise ValueError(
            f"centers must be 'grid', 'p-greedy' or an (N, 9) array, got {kernel_centres!r}"
        )
    arr = np.asarray(kernel_centres, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 9 or not 1 <= arr.shape[0] <= MAX_CENTRES:
        raise ValueError(
            f"centers array must have shape (N, 9) with 1 <= N <= {MAX_CENTRES}, got {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise ValueError("centers array must be finite")
    return arr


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
#: projection, the gain box, saturation hedging and the sigma-modification (leakage).
STRICT_PAPER = {"rkhs_norm_bound": None, "gain_box": None, "saturation": "none", "leakage": 0.0}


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
            paper: 1458) or ``"p-greedy"``.
        :param centers: ``"grid"``, ``"p-greedy"`` (with ``candidates``) or an (N, 9) array.
        :param candidates: candidate points for P-greedy, (M, 9) kernel-input units.
        :param sensor_noise: the env's ``sensor_noise`` the controller is designed for (0:
            exact measurements, the paper's setting); > 0 sizes the dead zone above the noise
            and adds the leakage (:func:`noise_aware_settings`, class docstring).
        :param strict_paper: only what the paper has: no RKHS-norm projection, no gain box,
            no saturation hedging, no leakage (:data:`STRICT_PAPER`); with ``sensor_noise``
            only the dead zone grows. Settings that contradict it are an error.
        :param settings: :class:`MRACSettings` fields (unknown names are an error).
        """
        settings = strict_paper_settings(strict_paper, settings)
        settings = noise_aware_settings(env, sensor_noise, settings)
        opts = MRACSettings.from_dict({"use_kernel": True, **settings})
        cls.check_kind_settings(opts)
        return cls(opts, env_design(env), _centres_for(opts, centers, n_centers, candidates))

    @classmethod
    def check_kind_settings(cls, settings: MRACSettings) -> None:
        if not settings.use_kernel:
            raise ValueError("RKHSMRAC needs use_kernel=True; use ClassicMRAC for no kernel term")
