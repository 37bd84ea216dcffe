"""Model-reference adaptive controllers for AUVAttitude-v0 (numpy/scipy only).

* :class:`RKHSMRAC`: the paper's MRAC with an operator-valued-kernel RKHS estimate of the matched
  uncertainty (eqs. (7)-(13), (28), (29));
* :class:`FixedGain` and :class:`ClassicMRAC`: baselines sharing the same implementation;
* kernels, centres and the power function live in :mod:`controllers.kernels` and
  :mod:`controllers.centers`; the interface through which the policy uses a kernel basis in
  :mod:`controllers.basis`; the reference model, (13) and (14) in
  :mod:`controllers.reference_model`; the controller itself in the package
  :mod:`controllers.mrac` (settings, state, the compiled law, bounds, files).

All policies follow the stable-baselines3 ``predict(observation, state, episode_start,
deterministic) -> (action, state)`` protocol and carry their adaptive state in
:class:`MRACState`.
"""

from controllers.baselines import ClassicMRAC, FixedGain
from controllers.mrac import (
    KERNEL_INPUT_NAMES,
    RKHSMRAC,
    MRACPolicy,
    MRACSettings,
    MRACState,
    NonFiniteError,
    PolicyFileError,
    UltimateBound,
    applied_virtual_fins,
    env_design,
    noise_aware_settings,
    noise_dead_zone,
)
from controllers.reference_model import MatchingError

__all__ = [
    "KERNEL_INPUT_NAMES",
    "ClassicMRAC",
    "FixedGain",
    "MRACPolicy",
    "MRACSettings",
    "MRACState",
    "MatchingError",
    "NonFiniteError",
    "PolicyFileError",
    "RKHSMRAC",
    "UltimateBound",
    "applied_virtual_fins",
    "env_design",
    "noise_aware_settings",
    "noise_dead_zone",
]
