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
  ``w = B^T P e`` (docs/controller.md, "Kronecker reduction"); otherwise nothing adapts;
* ``f_hat(z) = Bk A^T k(z)`` (eq. (3) with the separable kernel (29)), A in R^{N x 3}.

Kernel input. ``z = [phi, theta, psi - psi_cmd, phi_dot, theta_dot, psi_dot, u, v, w]`` (paper
sec IV-A's 9-vector; velocities in m/s, angles in rad, rates in rad/s). The heading enters
relative to the command, wrapped to [-pi, pi): ``z_psi = wrap(psi_unwrapped -
psi_cmd_unwrapped)`` (the law (8) and the regressors of (10), (11) use the unwrapped difference;
see Heading frame), to rounding the value the stateless diagnostic :meth:`MRACPolicy.kernel_input`
computes from one observation. The dynamics (22)-(27) do not depend on the absolute heading;
the wrapped coordinate keeps z in the centre box whatever the initial heading and however far
the accumulated command runs ahead of the vehicle (unwrapped, two +150 deg steps 3 s apart
give -284 deg, outside the box, where k(z) ~ 0 switches the kernel term off); with the single
centre of the default heading axis k(z) is even in z_psi, so the wrap is continuous (a layout
with several heading centres would need a periodic kernel on that axis). A function of z is
still a function of the state and the command, so the theory is unchanged. Each axis is
divided by ``box_halfwidth / normalised_halfwidth`` before the kernel's length scale l = 0.3, so
the centre box maps to ``[-0.15, 0.15]`` per axis by default: neighbouring centres of a
3-point axis are l/2 apart (cond(Ks) = 1.8e5 for the 1458-centre grid, inside the
well-conditioned range h >= l/3 of docs/controller.md, "Conditioning, spacing and jitter").
The default box, the operating envelope of the paper's manoeuvres around the cruise point, is
roll +-10 deg, pitch +-20 deg (the command limit of sec IV-B), heading error +-180 deg (the
heading axis gets a single centre and a wide scale: f does not depend on it), roll rate
+-3 deg/s, pitch and yaw rates +-5 deg/s, u = 1.5 +- 0.2 m/s, v and w +-0.1 m/s. The grid layout
(``grid_counts``) fills the axes in the order pitch, roll, w, pitch rate, yaw rate, v, roll rate,
u, heading (the paper's 1458 = 2 * 3^6 centres give 3 points on the first six axes, 2 on the roll
rate, 1 on u and heading).

Heading frame. The observation's heading (wrapped to [-pi, pi)) and heading command are
unwrapped inside the state by accumulating wrapped differences, relative to the heading at the
episode start, so ``e = x - x_r`` has no 2 pi jumps. The unwrapped command and the reference
model's heading are kept within +-pi of the vehicle's: a command that runs further ahead (turns
commanded faster than the vehicle makes them) moves by a whole turn, so the vehicle takes the
short way round and ``|psi - psi_cmd| <= pi``. The law (8) and the regressors of (10),
(11) use the heading *relative to the current command* (``x_psi = psi - psi_cmd``,
``r_psi = 0``). This is exact for the ideal gains, because (27) and (7) are invariant to a
common heading offset (``A c e_psi = 0``, ``A_r c e_psi + B_r c e_psi = 0``), and it keeps the
regressors bounded: with the absolute heading in x, Kx would adapt on the heading itself, and
after a few large turns the sampled-data gain ``dt M_x ||x||^2 ||B^T P B||`` exceeds 1.

Sampled-data implementation (docs/controller.md, "Sampled-data implementation"). One ``predict``
call is one control period ``dt`` (0.1 s): measure ``x_k``, form ``e_k = x_k - x_r[k]``, compute
``u_k`` with the current parameters and hold it (ZOH; the env integrates the plant); propagate the
reference model exactly, ``x_r[k+1] = expm(A_r dt) x_r[k] + ...`` (Van Loan, computed once); then
update the parameters by one explicit Euler step of (10)-(12) from ``(x_k, e_k)``.

Sampled-data stability limit (measured: scripts/sampled_data_limit.py, located by
tests/test_sampled_data_limit.py). The loop has a limit that the continuous-time argument
(18)-(21) does not see. Linearised around a kernel input z, one step moves f_hat(z) by
``dt gamma_f (k^T u) Bk B^T P e_k`` (``k^T u = k(z)^T Ks^{-1} k(z) <= k(0)``), and e responds
only through the held control of the next period. For the VT 690 at 1.5 m/s and a fresh
controller (f_hat = 0), a roll-yaw mode (coupled by the off-diagonal entries of Bk) loses
stability at gamma_f = 119 with k^T u = k(0), i.e. ``dt * adaptation_bandwidth = 1.745`` (1.94
at the k^T u = 0.9 k(0) of the default grid's operating point); measured growth factors agree
with the linearisation to 5e-4. Settings at or above :data:`MAX_SAMPLED_GAIN` (1.74) are
rejected; stay well below it (gamma_f = 80, at 1.18, has spectral radius 0.981). This is not the
explicit-Euler bound ``dt lambda < 2`` of a first-order mode, which this loop does not have, and
it is not universal: it comes from the vehicle's own damping (the undamped design model (27)
gives 0.45; the VT 690 about 0.7 at 0.75 m/s and 3.9 at 3 m/s). Larger gains can look stable
in manoeuvre-rich runs (paper-exp2 chatters only from ``dt * adaptation_bandwidth`` ~ 7)
because the gradient that f_hat learns in the first seconds damps the mode. Nothing guarantees
that gradient: at gamma_f = 320 the start of paper-exp2 has a 9 deg roll-fin burst (1.2 deg at
gamma_f = 80), and a pitch-only mission, which never excites the lateral channel, grows the mode
from round-off to a 9.6 deg burst after 262 s. The Kx, Kr laws (10), (11) enter the same loop
with Bk replaced by I and the rate ``phi^T M phi``
(:meth:`MRACPolicy.gain_adaptation_bandwidth`): with the kernel law in the loop they are
unstable from ``phi^T M phi`` = 14 1/s at gamma_f = 20, i.e. a heading error relative to the
command of about 124 deg with M_x = 3; with the rudder saturated the gradient makes Kx rattle
the rudder between its limits already from about 90 deg. So on steps whose heading error
exceeds ``heading_bound_deg`` (default 90 deg; the ``random`` scenario's errors stay below
60 deg) the gain laws do not integrate their gradient but relax Kx, Kr towards the ideal gains
(at :data:`~controllers.mrac.settings.HEADING_RELAXATION`); the rudder is then held at its limit
through the turn.

Fin saturation. The +-20 deg limits are hard. The controller reproduces the env's action
pipeline (clip the normalised action to [-1, 1], mix to the four fins, clip each fin, and
reconstruct the applied virtual commands; the cruciform geometry and the limit are public design
knowledge, not hydrodynamic parameters) and so knows ``u_applied``. ``saturation`` selects:

* ``"hedge"`` (default): pseudo-control hedging of the reference model,
  ``x_r_dot = A_r x_r + B_r r + B (u_applied - u_cmd)``; the saturation deficit then cancels in
  the error dynamics (15), so the adaptation does not wind up on errors the fins cannot remove;
* ``"freeze"``: no adaptation on steps where any fin saturates;
* ``"none"``: the saturation is ignored (classic MRAC; parameters may wind up).

With ``fin_rate_limit_dps`` (the servos' rate limit R, design knowledge too) the reproduced
pipeline also clamps each clipped virtual command to within ``(R / 2) dt`` of the previous
applied one (observation entries 15-17) before mixing, so ``u_applied`` and the hedge include
the rate limit (:class:`RKHSMRAC` docstring).

Parameter bounds. Optional RKHS-norm projection of f_hat (docs/controller.md, "RKHS norm and
projection" and "Projection in discrete time"): the squared norm
``S = ||f_hat||_H^2 = trace(Bk A^T Ks A)`` (with the factorised Ks) is tracked exactly in O(1),
the Lavretsky-Gibson projection (Gamma-weighted, i.e. radial in the RKHS norm) acts in the
annulus ``S > rkhs_norm_bound^2 / (1 + eps)``, and a hard backstop rescales A after each step if
``S > rkhs_norm_bound^2``. Kx and Kr are clipped element-wise to a box around the ideal gains
(``gain_box`` times the largest ideal gain of each control channel); since the adaptation rates
M_x, M_r are diagonal, element-wise clipping is the projection in the ``M^{-1}`` metric of the
Lyapunov function (18), which keeps its Lyapunov property.

State and purity. The adaptive state is the frozen :class:`MRACState` (batched over envs),
carried through ``predict``'s ``state``; predict is a pure function ``(obs, state) ->
(action, new_state)``. It never writes into the passed state: the arrays of a state are
read-only and shared copy-on-write (an array that does not change during a step, e.g. A inside
the dead zone, is reused by the new state; a changed one is a new array), so no N x 3 array is
copied beyond the one new coefficient matrix an adaptation step creates. The controller uses the
observation only, never the env's true parameters, buoyancy or ``info``.

Modules. :mod:`~controllers.mrac.settings` (:class:`MRACSettings`, the constants, noise-aware
and strict-paper settings), :mod:`~controllers.mrac.design` (what the controller may know of an
env, the fin mixing), :mod:`~controllers.mrac.state` (:class:`MRACState`),
:mod:`~controllers.mrac.law` (the law above, compiled: one env, and a batch env after env),
:mod:`~controllers.mrac.step` (one ``predict`` step around it: k(z) and u(z) from the basis,
copy-on-write state, :class:`NonFiniteError`), :mod:`~controllers.mrac.kernel_space` (centres
and basis from the settings; the basis interface is :mod:`controllers.basis`),
:mod:`~controllers.mrac.bounds` (:class:`UltimateBound`, (16), the ultimate bound),
:mod:`~controllers.mrac.files` (save / load, checksums) and :mod:`~controllers.mrac.policy`
(:class:`MRACPolicy`, :class:`RKHSMRAC`).
"""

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
from controllers.mrac.bounds import UltimateBound
from controllers.mrac.design import (
    EnvDesign,
    applied_virtual_fins,
    env_design,
    env_fin_rate_limit,
)
from controllers.mrac.files import FILE_FORMAT, PolicyFileError
from controllers.mrac.policy import RKHSMRAC, MRACPolicy
from controllers.mrac.settings import (
    COMMAND_NAMES,
    KERNEL_CHOICES,
    KERNEL_FAMILIES,
    KERNEL_INPUT_NAMES,
    MAX_CENTERS,
    MAX_PRODUCT_CENTERS,
    MAX_SAMPLED_GAIN,
    NOISE_LEAKAGE,
    NOISE_QUANTILE,
    PREVIOUS_ACTION_NAMES,
    PRODUCT_KERNEL,
    SATURATION_MODES,
    STATE_NAMES,
    STRICT_PAPER,
    VELOCITY_NAMES,
    Array,
    MRACSettings,
    noise_aware_settings,
    noise_dead_zone,
    strict_paper_settings,
)
from controllers.mrac.state import SIGNAL_COLUMNS, MRACState
from controllers.mrac.step import NonFiniteError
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
    "env_fin_rate_limit",
    "noise_aware_settings",
    "strict_paper_settings",
    "noise_dead_zone",
]

#: Public names of the former single module ``controllers.mrac``, still importable from here
#: (the private ones live in the submodules that define them: ``controllers.mrac.files``,
#: ``.design``, ``.step``, ...).
_FORMER_MODULE_NAMES = (
    KERNEL_CHOICES,
    MAX_PRODUCT_CENTERS,
    PRODUCT_KERNEL,
    COMMAND_NAMES,
    DiscreteReferenceModel,
    EnvDesign,
    FILE_FORMAT,
    Gaussian,
    KERNEL_FAMILIES,
    KernelBasis,
    MAX_CENTERS,
    MAX_SAMPLED_GAIN,
    Matern12,
    Matern32,
    Matern52,
    NOISE_LEAKAGE,
    NOISE_QUANTILE,
    PAPER_OUTPUT_MATRIX,
    PREVIOUS_ACTION_NAMES,
    ReferenceModel,
    SIGNAL_COLUMNS,
    STATE_NAMES,
    ScalarKernel,
    SeparableKernel,
    VELOCITY_NAMES,
    Array,
    discretise_reference_model,
    grid_centers,
    grid_counts,
    ideal_gains,
    lyapunov_matrix,
    natural_frequency_for_fin_authority,
    p_greedy,
    second_order_reference_model,
)


def __getattr__(name: str):
    """The old names of renamed constants (``MAX_CENTRES``, ...), with a DeprecationWarning."""
    from controllers.mrac import settings

    if name in settings._OLD_NAMES:
        return getattr(settings, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
