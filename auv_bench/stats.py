"""Interval estimates for benchmark scores, computed as deep-RL papers now report them
(Agarwal et al., "Deep Reinforcement Learning at the Edge of the Statistical Precipice",
NeurIPS 2021, and its ``rliable`` library), with percentile bootstrap intervals (Efron &
Tibshirani, "An Introduction to the Bootstrap", 1993, ch. 13). Plain numpy and scipy.

Data
----
A controller's scores on one task are an array ``(n_runs, n_episodes)``: row ``i`` is run
``i`` (an independent training seed; a controller without training seeds has one row) and
column ``j`` is episode ``j``, the same episode seed for every run and every controller. Over
tasks a controller's scores are a ``dict[str, ndarray]`` with the same ``n_runs`` in every
task (run ``i`` is the same trained agent on every task); ``n_episodes`` may differ by task.
Tasks are always taken in sorted key order, so results do not depend on dict order.

Estimators
----------
``mean_interval``
    Mean of the run means of one task (with equally many episodes per run, the mean of all
    scores).
``aggregate_interval``
    Average the episodes within each run per task, giving the ``(n_runs, n_tasks)`` matrix of
    rliable, then the interquartile mean (``scipy.stats.trim_mean(., 0.25)`` over all its
    entries, rliable's ``aggregate_iqm``) or the mean of all its entries.
``probability_of_improvement``
    P(X > Y): per task, the mean over runs ``i`` of X, runs ``j`` of Y and episodes ``e`` of
    ``1{X_ie > Y_je} + 0.5 * 1{X_ie == Y_je}``, then the mean over tasks. rliable compares the
    per-run task scores (a Mann-Whitney statistic over runs); here the comparison is made
    episode by episode, on the same episode for both, which uses the pairing: it is the
    probability that on a random test episode a random run of X scores higher than a random
    run of Y (ties count one half).
``performance_profile``
    For each threshold ``tau``, the fraction of (run, episode) scores above ``tau`` (strictly,
    as rliable's score distribution), averaged over tasks so that each task weighs the same.
``iqm``
    The interquartile mean of all entries of an array.

The two-level bootstrap
-----------------------
Both the training seeds and the test episodes are random samples: another set of seeds would
give other agents, another set of episode seeds other initial conditions and disturbances. An
interval that resamples only runs (rliable) ignores the second source, one that resamples only
episodes ignores the first. (rliable's stratified bootstrap also resamples the runs of each
task independently, as if a seed's results on different tasks were unrelated.) Each bootstrap
replicate therefore draws, with replacement,

1. ``n_runs`` run indices, once for all tasks (run ``i`` is the same agent on every task, so a
   good seed stays good on every task of a replicate);
2. for each task independently (stratified by task), ``n_episodes`` episode indices, the same
   column indices for every run of the replicate (and for both controllers in
   ``probability_of_improvement``).

Runs and episodes are crossed, not nested: episode ``j`` is the same episode for every run, so
its difficulty is shared by all runs and does not average out over runs. Resampling the same
columns for every run keeps that shared episode effect in each replicate (the "pigeonhole"
bootstrap for crossed random effects, Owen, Ann. Appl. Stat. 1(2), 2007); resampling episodes
independently within each run would average it out over the runs and give too narrow an
interval. The pigeonhole bootstrap is slightly conservative for the run-by-episode
interaction; with few runs the percentile interval still under-covers, as any bootstrap of a
handful of values does. In simulations of ``mean_interval`` (run effect, shared episode effect
and noise, all normal) the 95 % interval covered the mean 93-97 % of the time with 8-30 runs
or 1 run and 20-50 episodes, but with a dominant run effect (sd 1 against episode sd 0.3 and
noise sd 1, 30 episodes) only about 79 % with 3 runs, 87 % with 5 and 92 % with 10: report
the number of runs with every interval.

With ``n_runs = 1`` step 1 is trivial and the bootstrap reduces to an episode bootstrap; the
interval then describes that one trained agent (or a controller without training seeds) over
the episode distribution, not a training procedure.

The interval is the percentile interval of the replicates (``numpy.percentile`` with linear
interpolation at ``(1 - confidence) / 2`` and ``(1 + confidence) / 2``); the point estimate is
always computed on the original data. ``performance_profile``'s band is pointwise in ``tau``.

The resampling is vectorised: a replicate is a vector of resampling counts per run and per
episode, and each statistic that is linear in the scores (means, fractions, the paired
comparison) is a weighted sum computed for all replicates at once; the IQM is taken per
replicate on the rebuilt run-by-task matrix (``trim_mean`` along an axis).
"""

from __future__ import annotations

from collections.abc import Mapping
from numbers import Integral, Real

import numpy as np
from scipy.stats import trim_mean

__all__ = [
    "aggregate_interval",
    "iqm",
    "mean_interval",
    "performance_profile",
    "probability_of_improvement",
]

_STATISTICS = ("iqm", "mean")


# --------------------------------------------------------------------------- validation


def _check_options(n_boot, seed, confidence) -> np.random.Generator:
    """Check the options shared by every interval and return the resampling generator."""
    if isinstance(n_boot, bool) or not isinstance(n_boot, Integral) or n_boot < 1:
        raise ValueError(f"n_boot must be an integer >= 1, got {n_boot!r}")
    if (
        isinstance(confidence, bool)
        or not isinstance(confidence, Real)
        or not 0.0 < float(confidence) < 1.0
    ):
        raise ValueError(f"confidence must be a number in (0, 1), got {confidence!r}")
    try:
        return np.random.default_rng(seed)
    except (TypeError, ValueError) as err:
        raise ValueError(
            f"seed must be a non-negative integer, a sequence of them, a SeedSequence or a "
            f"Generator (numpy.random.default_rng), got {seed!r}: {err}"
        ) from None


def _check_scores(x, name: str) -> np.ndarray:
    """One task's scores as a float ``(n_runs, n_episodes)`` array, non-empty and finite."""
    try:
        arr = np.asarray(x, dtype=float)
    except (TypeError, ValueError) as err:
        raise ValueError(f"{name} must be a numeric (n_runs, n_episodes) array: {err}") from None
    if arr.ndim != 2 or 0 in arr.shape:
        raise ValueError(
            f"{name} must be a non-empty 2-D (n_runs, n_episodes) array, got shape {arr.shape}"
        )
    bad = ~np.isfinite(arr)
    if bad.any():
        run, episode = np.argwhere(bad)[0]
        raise ValueError(
            f"{name} must be finite, got {int(bad.sum())} non-finite value(s), the first "
            f"{arr[run, episode]!r} at (run {run}, episode {episode})"
        )
    return arr


def _check_tasks(scores, name: str) -> tuple[list[str], list[np.ndarray]]:
    """A controller's scores over tasks: sorted task names and their checked arrays, with
    the same ``n_runs`` in every task."""
    if not isinstance(scores, Mapping) or len(scores) == 0:
        raise ValueError(
            f"{name} must be a non-empty dict of task name -> (n_runs, n_episodes) array, "
            f"got {type(scores).__name__}" + (" of length 0" if isinstance(scores, Mapping) else "")
        )
    if not all(isinstance(k, str) for k in scores):
        raise ValueError(f"{name} task names must be str, got {sorted(map(repr, scores))}")
    tasks = sorted(scores)
    arrays = [_check_scores(scores[t], f"{name}[{t!r}]") for t in tasks]
    runs = {t: a.shape[0] for t, a in zip(tasks, arrays, strict=True)}
    if len(set(runs.values())) != 1:
        raise ValueError(
            f"{name} must have the same n_runs in every task (run i is the same agent on every "
            f"task), got n_runs per task {runs}"
        )
    return tasks, arrays


def _check_taus(taus) -> np.ndarray:
    try:
        arr = np.asarray(taus, dtype=float)
    except (TypeError, ValueError) as err:
        raise ValueError(f"taus must be a 1-D array of numbers: {err}") from None
    if arr.ndim == 0:
        arr = arr[None]
    if arr.ndim != 1 or arr.size == 0 or not np.all(np.isfinite(arr)):
        raise ValueError(
            f"taus must be a non-empty 1-D array of finite thresholds, got shape {arr.shape}"
            + ("" if arr.size == 0 or np.all(np.isfinite(arr)) else " with non-finite values")
        )
    return arr


# --------------------------------------------------------------------------- resampling


def _indices(rng: np.random.Generator, n: int, n_boot: int) -> np.ndarray:
    """``(n_boot, n)`` indices drawn with replacement from ``range(n)``."""
    return rng.integers(0, n, size=(n_boot, n))


def _counts(idx: np.ndarray, n: int) -> np.ndarray:
    """How often each of ``range(n)`` occurs in each row of ``idx``: ``(n_boot, n)``."""
    n_boot = idx.shape[0]
    flat = idx + n * np.arange(n_boot)[:, None]
    return np.bincount(flat.ravel(), minlength=n_boot * n).reshape(n_boot, n).astype(float)


def _percentile(stats: np.ndarray, confidence: float) -> tuple[np.ndarray, np.ndarray]:
    """Percentile interval over axis 0 of the replicates."""
    tail = 100.0 * (1.0 - float(confidence)) / 2.0
    low, high = np.percentile(stats, [tail, 100.0 - tail], axis=0)
    return low, high


def _run_means_boot(x: np.ndarray, episode_counts: np.ndarray) -> np.ndarray:
    """Mean over the resampled episodes of every original run: ``(n_boot, n_runs)``."""
    return (x @ episode_counts.T).T / x.shape[1]


# --------------------------------------------------------------------------- estimators


def iqm(values) -> float:
    """Interquartile mean of all entries of ``values``: ``scipy.stats.trim_mean`` with 25 %
    cut at each end of the flattened array (rliable's ``aggregate_iqm``).

    :param values: any non-empty array of finite numbers
    :returns: the IQM as a float
    """
    try:
        arr = np.ravel(np.asarray(values, dtype=float))
    except (TypeError, ValueError) as err:
        raise ValueError(f"values must be an array of numbers: {err}") from None
    if arr.size == 0 or not np.all(np.isfinite(arr)):
        raise ValueError(
            f"values must be non-empty and finite, got {arr.size} value(s), "
            f"{int(np.sum(~np.isfinite(arr)))} non-finite"
        )
    return float(trim_mean(arr, proportiontocut=0.25))


def mean_interval(
    x, n_boot: int = 2000, seed=0, confidence: float = 0.95
) -> dict[str, float | int]:
    """Mean score of one controller on one task and its two-level bootstrap interval.

    Each replicate resamples the runs with replacement and the episodes with replacement,
    the same episode columns for every resampled run (runs and episodes are crossed; see the
    module docstring), and takes the mean of the resampled run means.

    :param x: scores ``(n_runs, n_episodes)``, finite
    :param n_boot: bootstrap replicates, >= 1
    :param seed: seed of the resampling (anything ``numpy.random.default_rng`` accepts)
    :param confidence: coverage of the percentile interval, in (0, 1)
    :returns: ``{"mean", "low", "high", "n_runs", "n_episodes"}``
    """
    rng = _check_options(n_boot, seed, confidence)
    x = _check_scores(x, "x")
    n_runs, n_episodes = x.shape
    run_counts = _counts(_indices(rng, n_runs, n_boot), n_runs)
    episode_counts = _counts(_indices(rng, n_episodes, n_boot), n_episodes)
    boot = np.einsum("br,br->b", run_counts, _run_means_boot(x, episode_counts)) / n_runs
    low, high = _percentile(boot, confidence)
    return {
        "mean": float(x.mean(axis=1).mean()),
        "low": float(low),
        "high": float(high),
        "n_runs": int(n_runs),
        "n_episodes": int(n_episodes),
    }


def aggregate_interval(
    scores: Mapping[str, np.ndarray],
    statistic: str = "iqm",
    n_boot: int = 2000,
    seed=0,
    confidence: float = 0.95,
) -> dict[str, float | int | str]:
    """IQM (or mean) of one controller over tasks and its stratified two-level interval.

    The run-by-task matrix holds the mean over episodes of each run on each task; the
    statistic is taken over all its entries. Each replicate resamples the run indices once
    for all tasks and the episode indices independently per task (the same columns for every
    run), rebuilds the matrix and recomputes the statistic.

    :param scores: task name -> ``(n_runs, n_episodes)`` scores, the same ``n_runs`` in every
        task
    :param statistic: ``"iqm"`` (interquartile mean, rliable's ``aggregate_iqm``) or ``"mean"``
    :param n_boot: bootstrap replicates, >= 1
    :param seed: seed of the resampling
    :param confidence: coverage of the percentile interval, in (0, 1)
    :returns: ``{"estimate", "low", "high", "statistic", "n_runs", "n_tasks"}``
    """
    if statistic not in _STATISTICS:
        raise ValueError(f"statistic must be one of {_STATISTICS}, got {statistic!r}")
    rng = _check_options(n_boot, seed, confidence)
    tasks, arrays = _check_tasks(scores, "scores")
    n_runs = arrays[0].shape[0]
    run_idx = _indices(rng, n_runs, n_boot)
    # (n_boot, n_runs, n_tasks): resampled-episode run means of every original run
    run_means = np.stack(
        [
            _run_means_boot(a, _counts(_indices(rng, a.shape[1], n_boot), a.shape[1]))
            for a in arrays
        ],
        axis=2,
    )
    matrix = np.take_along_axis(run_means, run_idx[:, :, None], axis=1).reshape(n_boot, -1)
    point_matrix = np.stack([a.mean(axis=1) for a in arrays], axis=1)
    if statistic == "iqm":
        boot = trim_mean(matrix, proportiontocut=0.25, axis=1)
        estimate = iqm(point_matrix)
    else:
        boot = matrix.mean(axis=1)
        estimate = float(point_matrix.mean())
    low, high = _percentile(boot, confidence)
    return {
        "estimate": float(estimate),
        "low": float(low),
        "high": float(high),
        "statistic": statistic,
        "n_runs": int(n_runs),
        "n_tasks": len(tasks),
    }


def _wins(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """``(n_runs_x, n_runs_y, n_episodes)``: 1 where X beats Y on the episode, 0.5 on a tie."""
    xe, ye = x[:, None, :], y[None, :, :]
    return (xe > ye) + 0.5 * (xe == ye)


def probability_of_improvement(
    x_scores: Mapping[str, np.ndarray],
    y_scores: Mapping[str, np.ndarray],
    n_boot: int = 2000,
    seed=0,
    confidence: float = 0.95,
) -> dict[str, float]:
    """P(X > Y), paired by episode, averaged over tasks, and its two-level interval.

    Per task ``m``: ``P_m = mean_{i, j, e} [1{X_ie > Y_je} + 0.5 * 1{X_ie == Y_je}]`` over
    runs ``i`` of X, runs ``j`` of Y and episodes ``e``; the estimate is the mean of ``P_m``
    over tasks. Each replicate resamples X's runs and Y's runs independently (each once for
    all tasks) and, per task, the episodes jointly for X and Y (they share the episodes).

    :param x_scores: task name -> X's ``(n_runs_x, n_episodes)`` scores
    :param y_scores: task name -> Y's ``(n_runs_y, n_episodes)`` scores, the same task names
        and the same ``n_episodes`` per task as ``x_scores`` (``n_runs`` may differ)
    :param n_boot: bootstrap replicates, >= 1
    :param seed: seed of the resampling
    :param confidence: coverage of the percentile interval, in (0, 1)
    :returns: ``{"estimate", "low", "high"}``
    """
    rng = _check_options(n_boot, seed, confidence)
    tasks, xs = _check_tasks(x_scores, "x_scores")
    y_tasks, ys = _check_tasks(y_scores, "y_scores")
    if tasks != y_tasks:
        raise ValueError(
            f"x_scores and y_scores must have the same tasks, got x_scores {tasks} and "
            f"y_scores {y_tasks}"
        )
    for t, a, b in zip(tasks, xs, ys, strict=True):
        if a.shape[1] != b.shape[1]:
            raise ValueError(
                f"x_scores[{t!r}] and y_scores[{t!r}] must have the same n_episodes (the same "
                f"episodes, paired), got shapes {a.shape} and {b.shape}"
            )
    nx, ny = xs[0].shape[0], ys[0].shape[0]
    wx = _counts(_indices(rng, nx, n_boot), nx)
    wy = _counts(_indices(rng, ny, n_boot), ny)
    point = np.empty(len(tasks))
    boot = np.zeros(n_boot)
    for m, (a, b) in enumerate(zip(xs, ys, strict=True)):
        wins = _wins(a, b)
        n_episodes = a.shape[1]
        point[m] = wins.mean()
        we = _counts(_indices(rng, n_episodes, n_boot), n_episodes)
        # resampled-episode win counts of every (X run, Y run) pair: (n_boot, nx, ny)
        per_pair = (wins.reshape(nx * ny, n_episodes) @ we.T).T.reshape(n_boot, nx, ny)
        boot += np.einsum("bi,bij,bj->b", wx, per_pair, wy) / (nx * ny * n_episodes)
    boot /= len(tasks)
    low, high = _percentile(boot, confidence)
    return {"estimate": float(point.mean()), "low": float(low), "high": float(high)}


def performance_profile(
    scores: Mapping[str, np.ndarray],
    taus,
    n_boot: int = 2000,
    seed=0,
    confidence: float = 0.95,
) -> dict[str, list[float]]:
    """Fraction of scores above each threshold, tasks weighted equally, with a pointwise band.

    ``fraction[k] = mean over tasks of mean_{i, e} 1{x_ie > taus[k]}`` (rliable's score
    distribution, with the episodes kept). The band is the pointwise percentile interval of
    the same two-level resampling as ``aggregate_interval``.

    :param scores: task name -> ``(n_runs, n_episodes)`` scores, the same ``n_runs`` in every
        task
    :param taus: 1-D finite thresholds
    :param n_boot: bootstrap replicates, >= 1
    :param seed: seed of the resampling
    :param confidence: coverage of the pointwise band, in (0, 1)
    :returns: ``{"taus", "fraction", "low", "high"}``, lists of floats as long as ``taus``
    """
    rng = _check_options(n_boot, seed, confidence)
    taus = _check_taus(taus)
    tasks, arrays = _check_tasks(scores, "scores")
    n_runs = arrays[0].shape[0]
    wr = _counts(_indices(rng, n_runs, n_boot), n_runs)
    point = np.zeros(taus.size)
    boot = np.zeros((n_boot, taus.size))
    for a in arrays:
        n_episodes = a.shape[1]
        above = (a[:, :, None] > taus).astype(float)  # (n_runs, n_episodes, n_taus)
        point += above.mean(axis=(0, 1))
        we = _counts(_indices(rng, n_episodes, n_boot), n_episodes)
        # weight of each (run, episode) score in each replicate: (n_boot, n_runs * n_episodes)
        weights = (wr[:, :, None] * we[:, None, :]).reshape(n_boot, -1)
        boot += weights @ above.reshape(-1, taus.size) / (n_runs * n_episodes)
    point /= len(tasks)
    boot /= len(tasks)
    low, high = _percentile(boot, confidence)
    return {
        "taus": [float(t) for t in taus],
        "fraction": [float(v) for v in point],
        "low": [float(v) for v in low],
        "high": [float(v) for v in high],
    }
