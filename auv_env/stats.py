"""Aggregate scores as RL papers now report them: the interquartile mean (IQM) with a
stratified bootstrap confidence interval (Agarwal et al., "Deep Reinforcement Learning at the
Edge of the Statistical Precipice", NeurIPS 2021; the ``rliable`` library).

The IQM is the mean of the middle 50 % of all (run, task) scores (``scipy.stats.trim_mean``
with 25 % cut at each end, rliable's ``aggregate_iqm``). The stratified bootstrap resamples
runs with replacement independently within each task, recomputes the IQM, and takes the
percentile interval (rliable's ``get_interval_estimates`` with its default percentile method).
Plain numpy and scipy, so the comparison needs no extra package; a test checks it against
rliable where rliable is installed.
"""

from __future__ import annotations

import numpy as np
from scipy.stats import trim_mean

__all__ = ["iqm", "iqm_interval"]


def iqm(scores: np.ndarray) -> float:
    """Interquartile mean of all entries of ``scores`` (runs, tasks)."""
    return float(trim_mean(np.ravel(np.asarray(scores, dtype=float)), proportiontocut=0.25))


def iqm_interval(
    scores: np.ndarray, n_boot: int = 2000, seed: int = 0, confidence: float = 0.95
) -> dict[str, float]:
    """IQM of ``scores`` (runs, tasks) and its stratified-bootstrap percentile interval.

    :param scores: one row per run, one column per task; finite values
    :param n_boot: bootstrap replications
    :param seed: seed of the resampling
    :param confidence: coverage of the interval, in (0, 1)
    :returns: ``{"iqm", "low", "high"}``
    """
    scores = np.asarray(scores, dtype=float)
    if scores.ndim != 2 or 0 in scores.shape:
        raise ValueError(f"scores must be a non-empty (runs, tasks) array, got {scores.shape}")
    if not np.all(np.isfinite(scores)):
        raise ValueError("scores must be finite")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence!r}")
    if n_boot < 1:
        raise ValueError(f"n_boot must be >= 1, got {n_boot!r}")
    n_runs, n_tasks = scores.shape
    rng = np.random.default_rng(seed)
    rows = rng.integers(0, n_runs, size=(n_boot, n_runs, n_tasks))
    resampled = scores[rows, np.arange(n_tasks)]
    stats = trim_mean(resampled.reshape(n_boot, -1), proportiontocut=0.25, axis=1)
    tail = 100.0 * (1.0 - confidence) / 2.0
    low, high = np.percentile(stats, [tail, 100.0 - tail])
    return {"iqm": iqm(scores), "low": float(low), "high": float(high)}
