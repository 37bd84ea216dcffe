"""The adaptive and episode state of the controller, :class:`MRACState` (batched over envs).

Its arrays are read-only and shared copy-on-write between successive states (the
``controllers.mrac`` docstring, "State and purity").
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

__all__ = ["SIGNAL_COLUMNS", "MRACState"]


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

    def validate(self, n_centers: int | None = None) -> MRACState:
        """Check that the shapes agree (and N, if given); return self.

        :param n_centers: expected N, or None.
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
            or (n_centers is not None and coef.shape[2] != n_centers)
        )
        if bad:
            raise ValueError(
                f"inconsistent MRACState: gains {self.gains.shape}, coefficients "
                f"{self.coefficients.shape}, signals {self.signals.shape}, counters "
                f"{self.counters.shape} (expected (n, 9, 3), (n, {n_centers or 'N'}, 3), (n, 10), "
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
