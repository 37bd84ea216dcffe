"""One ``predict`` step around the compiled law (:mod:`controllers.mrac.law`): one env or a batch.

:class:`LawStep` feeds the compiled law what it does not compute itself, the kernel vector
k(z) and, on steps where the coefficients adapt, the cardinal vector u(z) = Ks^{-1} k(z),
both from the policy's basis (:mod:`controllers.basis`); it allocates the outputs, builds the
new :class:`MRACState` copy-on-write (a parameter array no env changed is shared with the old
state) and turns a non-finite result into :class:`NonFiniteError`. A batch of n runs the same
compiled per-env law env after env, so it gives bit for bit the results of n single-env steps.
"""

from __future__ import annotations

import threading
from typing import Any

import numpy as np
from numpy.typing import NDArray

from controllers.basis import KernelBasisLike
from controllers.mrac import law as _law
from controllers.mrac.state import MRACState, _readonly

__all__ = ["LawStep", "NonFiniteError"]

Array = NDArray[np.float64]

_new_object = object.__new__
_FLOAT32 = np.dtype(np.float32)  # float32 observations convert exactly (compiled path)
_FLOAT64 = np.dtype(np.float64)
_SIGNALS_SHAPE = (1, 10)
_COUNTERS_SHAPE = (1, 2)
_GAINS_SHAPE = (1, 9, 3)
_OUTSIDE_DEAD_ZONE = _law.OUTSIDE_DEAD_ZONE
_GAINS_UPDATED = _law.GAINS_UPDATED
_COEFFICIENTS_UPDATED = _law.COEFFICIENTS_UPDATED
_NON_FINITE = _law.NON_FINITE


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


class LawStep:
    """The control step of one policy: its packed constants, observation layout and basis.

    :param consts: packed constants (:func:`controllers.mrac.law.pack_constants`).
    :param gather: (12,) observation indices of [x(6), r(3), u, v, w].
    :param n_obs: observation length.
    :param basis: the kernel basis, or None without the kernel term.
    :param adapt_coefficients: whether the coefficient law (28) runs (gamma_f > 0).
    :param adapt_gains: whether the gain laws (10), (11) run.
    """

    def __init__(
        self,
        consts: Array,
        gather: np.ndarray,
        n_obs: int,
        basis: KernelBasisLike | None,
        adapt_coefficients: bool,
        adapt_gains: bool,
    ) -> None:
        n = 0 if basis is None else int(basis.n_centers)
        self.consts = consts
        self.gather = gather
        self.n_centers = n
        self.obs_shape = (n_obs,)
        self.coef_shape = (1, 3, n)
        self.has_kernel = basis is not None
        # hot path (controllers.basis): k(z), and (k(z), u(z) = Ks^{-1} k(z)) while adapting
        self.kernel_vector = None if basis is None else basis.kernel_vector
        self.kernel_vector_and_cardinal = (
            None if basis is None else basis.kernel_vector_and_cardinal
        )
        # a basis that fills preallocated vectors (the tensor-product basis): k(z) and u(z) go
        # into buffers of this step, one pair per thread, instead of two new N-vectors a step
        self.fill_kernel_vector = getattr(basis, "fill_kernel_vector", None)
        self._buffers = threading.local()
        # batches: k(z) and u(z) of all envs at once (one kernel matrix and one matrix product),
        # when the basis offers it and ``batch_matmul`` is set (see :meth:`batch`)
        self.kernel_vectors_and_cardinals = getattr(basis, "kernel_vectors_and_cardinals", None)
        self.batch_matmul = False
        self.adapt_coefficients = bool(adapt_coefficients)
        self.adapt_gains = bool(adapt_gains)
        # empty stand-ins for unused arguments and outputs (nothing is ever written to them)
        self.no_kvec = np.zeros(0)
        self.no_gains = np.zeros((0, 9, 3))
        self.no_coef = np.zeros((0, 3, n))

    def shapes_of_one(self, st: MRACState) -> bool:
        """Whether a state has the shapes of a batch of one for this policy."""
        return (
            st.gains.shape == _GAINS_SHAPE
            and st.coefficients_t.shape == self.coef_shape
            and st.signals.shape == _SIGNALS_SHAPE
            and st.counters.shape == _COUNTERS_SHAPE
        )

    def fast(self, observation: Any, state: MRACState) -> tuple[np.ndarray, MRACState] | None:
        """The step of one env without any numpy validation, or None if it does not apply.

        Applies to one float32 / float64 observation of the policy's shape and a state of one
        env whose observation entries are all within +-1e300 (validated by the compiled
        kernel_input: then nothing is left to reject); otherwise the caller validates.
        """
        if (
            type(observation) is np.ndarray
            and (observation.dtype is _FLOAT32 or observation.dtype is _FLOAT64)
            and observation.shape == self.obs_shape
            and self.shapes_of_one(state)
        ):
            z = np.empty(9)
            outside = _law.kernel_input(
                observation, self.gather, state.signals, self.consts, z, True
            )
            if outside:  # all entries finite and far from overflow: nothing to reject
                return self._compiled(observation, state, z, outside)
        return None

    def one(self, obs: Array, st: MRACState) -> tuple[np.ndarray, MRACState]:
        """Step for a batch of one.

        :param obs: (n_obs,) validated observation.
        :param st: state of one env.
        """
        if not self.shapes_of_one(st):
            st.validate(self.n_centers)
        z = np.empty(9)
        outside = _law.kernel_input(obs, self.gather, st.signals, self.consts, z, False)
        return self._compiled(obs, st, z, outside)

    def _compiled(
        self, obs: Array, st: MRACState, z: Array, outside: int
    ) -> tuple[np.ndarray, MRACState]:
        """k(z) and u(z) = Ks^{-1} k(z) from the basis, then the rest of the step compiled.

        :param obs: (n_obs,) validated observation.
        :param st: state of one env (shapes checked).
        :param z: kernel input.
        :param outside: dead-zone code of ``law.kernel_input``.
        """
        adapt_coef = self.adapt_coefficients
        if self.fill_kernel_vector is not None:
            kvec, card = self._vectors()
            if not (outside == _OUTSIDE_DEAD_ZONE and adapt_coef):
                card = self.no_kvec
            self.fill_kernel_vector(z, kvec, card)
        elif self.has_kernel:
            if outside == _OUTSIDE_DEAD_ZONE and adapt_coef:
                # u(z) = Ks^{-1} k(z); unused if "freeze" stops the step
                kvec, card = self.kernel_vector_and_cardinal(z)
            else:
                kvec, card = self.kernel_vector(z), self.no_kvec
        else:
            kvec = card = self.no_kvec
        action = np.empty(3, np.float32)
        signals = np.empty(_SIGNALS_SHAPE)
        counters = np.empty(_COUNTERS_SHAPE, np.int64)
        if outside == _OUTSIDE_DEAD_ZONE:  # outputs of the parameter step
            gains = np.empty(_GAINS_SHAPE)
            coef = np.empty(self.coef_shape) if adapt_coef else self.no_coef
        else:
            gains, coef = self.no_gains, self.no_coef
        code = _law.step_one(
            obs,
            self.gather,
            st.signals,
            st.counters,
            st.gains,
            st.coefficients_t,
            kvec,
            card,
            outside,
            self.consts,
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

    def _vectors(self) -> tuple[Array, Array]:
        """This thread's k(z) and u(z) buffers (N,) (only read by the step that fills them)."""
        try:
            return self._buffers.pair
        except AttributeError:
            self._buffers.pair = (np.empty(self.n_centers), np.empty(self.n_centers))
            return self._buffers.pair

    def batch(self, obs: Array, st: MRACState) -> tuple[np.ndarray, MRACState]:
        """Step for a batch of n envs: the compiled law of :meth:`one`, env after env.

        With ``batch_matmul`` (``MRACPolicy.batch_matmul``) and a basis that offers
        ``kernel_vectors_and_cardinals``, k(z) and u(z) of the whole batch come from one kernel
        matrix and one (n, N) x (N, N) matrix product instead of n matrix-vector products: the
        same law, several times faster for large N and n, but not bit for bit the n single-env
        steps (BLAS sums a matrix product in another order; rounding-level differences).

        k(z) (and u(z) for envs outside the dead zone whose coefficients adapt) come from the
        basis for each env, as in the single-env step; then one compiled call steps every env
        (``law.step_batch``). A new parameter array is made only if some env updated it (the
        rows of the others are copied); otherwise the state's array is shared.

        :param obs: (n, n_obs) validated observations.
        :param st: state of the n envs.
        """
        st.validate(self.n_centers)
        n = obs.shape[0]
        obs = np.ascontiguousarray(obs)
        z = np.empty((n, 9))
        outside = np.empty(n, np.int64)
        _law.kernel_inputs(obs, self.gather, st.signals, self.consts, z, outside)
        any_outside = bool(np.any(outside == _OUTSIDE_DEAD_ZONE))
        adapt_coef = self.adapt_coefficients
        n_centers = self.n_centers
        if self.has_kernel and self.batch_matmul and self.kernel_vectors_and_cardinals:
            need_card = outside == _OUTSIDE_DEAD_ZONE if adapt_coef else np.zeros(n, bool)
            kvecs, cards = self.kernel_vectors_and_cardinals(z, bool(need_card.any()))
        elif self.has_kernel:
            kvecs = np.empty((n, n_centers))
            need_card = outside == _OUTSIDE_DEAD_ZONE if adapt_coef else np.zeros(n, bool)
            cards = np.empty((n, n_centers if need_card.any() else 0))
            for i in range(n):
                if need_card[i]:
                    kvecs[i], cards[i] = self.kernel_vector_and_cardinal(z[i])
                else:
                    kvecs[i] = self.kernel_vector(z[i])
        else:
            kvecs = cards = np.empty((n, 0))
        action = np.empty((n, 3), np.float32)
        signals = np.empty((n, 10))
        counters = np.empty((n, 2), np.int64)
        gains = np.empty((n if any_outside and self.adapt_gains else 0, 9, 3))
        coef = np.empty((n if any_outside and adapt_coef else 0, 3, n_centers))
        codes = np.empty(n, np.int64)
        code = _law.step_batch(
            obs,
            self.gather,
            st.signals,
            st.counters,
            st.gains,
            st.coefficients_t,
            kvecs,
            cards,
            outside,
            self.consts,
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
