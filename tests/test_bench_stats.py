"""auv_bench.stats: point estimates against their formulas, the vectorised bootstrap against a
literal loop over replicates, the interval's coverage on data with a known mean, invariances,
input checks, and rliable where it imports."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest
from scipy.stats import trim_mean

from auv_bench.stats import (
    aggregate_interval,
    iqm,
    mean_interval,
    performance_profile,
    probability_of_improvement,
)


def _crossed(rng, n_runs, n_episodes, s_run, s_episode, s_noise, mu=0.0):
    """Scores with a run effect, an episode effect shared by all runs (the same episode seed
    for every run) and run-by-episode noise: the population mean is ``mu``."""
    return (
        mu
        + s_run * rng.normal(size=(n_runs, 1))
        + s_episode * rng.normal(size=(1, n_episodes))
        + s_noise * rng.normal(size=(n_runs, n_episodes))
    )


def _tasks(rng, n_runs, episodes_per_task, offset=0.0):
    return {
        f"task{m}": offset + m + rng.normal(size=(n_runs, e))
        for m, e in enumerate(episodes_per_task)
    }


def _percentile(boot, confidence=0.95):
    tail = 100 * (1 - confidence) / 2
    return np.percentile(boot, [tail, 100 - tail])


# ------------------------------------------------------------------ point estimates


def test_iqm_is_the_mean_of_the_middle_half():
    values = np.arange(8.0).reshape(4, 2)  # the middle half is 2, 3, 4, 5
    assert iqm(values) == pytest.approx(3.5)
    values[0, 0] = -1e9
    assert iqm(values) == pytest.approx(3.5)


def test_point_estimates_match_their_formulas():
    rng = np.random.default_rng(0)
    scores = _tasks(rng, 4, [7, 12, 9])
    x = scores["task1"]
    out = mean_interval(x)
    assert out["mean"] == pytest.approx(np.mean([row.mean() for row in x]), rel=1e-14)
    assert (out["n_runs"], out["n_episodes"]) == (4, 12)
    matrix = np.stack([scores[t].mean(axis=1) for t in sorted(scores)], axis=1)
    agg = aggregate_interval(scores)
    assert agg["estimate"] == pytest.approx(trim_mean(matrix.ravel(), 0.25), rel=1e-14)
    assert (agg["statistic"], agg["n_runs"], agg["n_tasks"]) == ("iqm", 4, 3)
    assert aggregate_interval(scores, statistic="mean")["estimate"] == pytest.approx(
        matrix.mean(), rel=1e-14
    )


def test_probability_of_improvement_matches_a_double_loop():
    rng = np.random.default_rng(1)
    # integer scores so that ties occur and count one half
    xs = {t: rng.integers(0, 4, size=(3, e)).astype(float) for t, e in [("a", 6), ("b", 9)]}
    ys = {t: rng.integers(0, 4, size=(2, e)).astype(float) for t, e in [("a", 6), ("b", 9)]}
    per_task = []
    for t in ("a", "b"):
        total, count = 0.0, 0
        for i in range(3):
            for j in range(2):
                for e in range(xs[t].shape[1]):
                    a, b = xs[t][i, e], ys[t][j, e]
                    total += 1.0 if a > b else 0.5 if a == b else 0.0
                    count += 1
        per_task.append(total / count)
    out = probability_of_improvement(xs, ys)
    assert out["estimate"] == pytest.approx(np.mean(per_task), rel=1e-14)
    reverse = probability_of_improvement(ys, xs)
    assert out["estimate"] + reverse["estimate"] == pytest.approx(1.0, abs=1e-14)


def test_probability_of_improvement_limits():
    rng = np.random.default_rng(2)
    xs = _tasks(rng, 3, [10, 20])
    same = probability_of_improvement(xs, xs)
    assert same["estimate"] == pytest.approx(0.5, abs=1e-14)
    assert same["low"] <= 0.5 <= same["high"]
    better = {t: v + 100.0 for t, v in xs.items()}
    top = probability_of_improvement(better, xs)
    assert top["estimate"] == top["low"] == top["high"] == 1.0
    bottom = probability_of_improvement(xs, better)
    assert bottom["estimate"] == bottom["low"] == bottom["high"] == 0.0


def test_performance_profile_matches_a_direct_count():
    rng = np.random.default_rng(3)
    scores = _tasks(rng, 3, [5, 40])
    scores["task0"][0, 0] = 0.5  # a score equal to a threshold is not above it
    taus = np.linspace(-2.0, 4.0, 13)
    out = performance_profile(scores, taus)
    direct = [np.mean([np.mean(scores[t] > tau) for t in scores]) for tau in taus]
    np.testing.assert_allclose(out["fraction"], direct, rtol=0, atol=1e-14)
    assert out["taus"] == pytest.approx(list(taus))
    assert np.all(np.diff(out["fraction"]) <= 0)
    assert np.all(np.array(out["low"]) <= np.array(out["high"]))


# ------------------------------------------------------------------ the resampling itself


def test_the_vectorised_bootstrap_is_the_documented_resampling():
    """A literal loop over replicates, drawing in the documented order (runs, then for each
    task in sorted order its episode columns), gives the same replicates."""
    rng = np.random.default_rng(4)
    scores = _tasks(rng, 4, [6, 11, 8])
    tasks = sorted(scores)
    n_boot, seed = 150, 9

    draw = np.random.default_rng(seed)
    runs = draw.integers(0, 4, size=(n_boot, 4))
    cols = {
        t: draw.integers(0, scores[t].shape[1], size=(n_boot, scores[t].shape[1])) for t in tasks
    }
    iqms, means = [], []
    for b in range(n_boot):
        matrix = np.stack(
            [scores[t][np.ix_(runs[b], cols[t][b])].mean(axis=1) for t in tasks], axis=1
        )
        iqms.append(trim_mean(matrix.ravel(), 0.25))
        means.append(matrix.mean())
    for statistic, boot in (("iqm", iqms), ("mean", means)):
        out = aggregate_interval(scores, statistic=statistic, n_boot=n_boot, seed=seed)
        np.testing.assert_allclose([out["low"], out["high"]], _percentile(boot), rtol=1e-12)

    x = scores["task1"]
    draw = np.random.default_rng(seed)
    runs = draw.integers(0, 4, size=(n_boot, 4))
    cols = draw.integers(0, x.shape[1], size=(n_boot, x.shape[1]))
    boot = [x[np.ix_(runs[b], cols[b])].mean() for b in range(n_boot)]
    out = mean_interval(x, n_boot=n_boot, seed=seed)
    np.testing.assert_allclose([out["low"], out["high"]], _percentile(boot), rtol=1e-12)

    for ny in (2, 4):  # X's and Y's runs are drawn independently, also when as many
        ys = {t: v - 0.3 for t, v in _tasks(rng, ny, [6, 11, 8]).items()}
        draw = np.random.default_rng(seed)
        rx = draw.integers(0, 4, size=(n_boot, 4))
        ry = draw.integers(0, ny, size=(n_boot, ny))
        cols = {
            t: draw.integers(0, scores[t].shape[1], size=(n_boot, scores[t].shape[1]))
            for t in tasks
        }
        boot = []
        for b in range(n_boot):
            p = []
            for t in tasks:
                xb = scores[t][np.ix_(rx[b], cols[t][b])]
                yb = ys[t][np.ix_(ry[b], cols[t][b])]
                p.append(np.mean((xb[:, None] > yb[None]) + 0.5 * (xb[:, None] == yb[None])))
            boot.append(np.mean(p))
        out = probability_of_improvement(scores, ys, n_boot=n_boot, seed=seed)
        np.testing.assert_allclose([out["low"], out["high"]], _percentile(boot), rtol=1e-12)

    taus = np.array([-0.5, 0.5, 1.5])
    draw = np.random.default_rng(seed)
    runs = draw.integers(0, 4, size=(n_boot, 4))
    cols = {
        t: draw.integers(0, scores[t].shape[1], size=(n_boot, scores[t].shape[1])) for t in tasks
    }
    boot = [
        [
            np.mean([np.mean(scores[t][np.ix_(runs[b], cols[t][b])] > tau) for t in tasks])
            for tau in taus
        ]
        for b in range(n_boot)
    ]
    out = performance_profile(scores, taus, n_boot=n_boot, seed=seed)
    low, high = np.percentile(boot, [2.5, 97.5], axis=0)
    np.testing.assert_allclose(out["low"], low, rtol=1e-12)
    np.testing.assert_allclose(out["high"], high, rtol=1e-12)


def test_one_run_is_an_episode_bootstrap_and_one_task_is_mean_interval():
    rng = np.random.default_rng(5)
    x = rng.normal(size=(1, 25))
    n_boot = 400
    draw = np.random.default_rng(3)
    draw.integers(0, 1, size=(n_boot, 1))  # the (trivial) run draw comes first
    cols = draw.integers(0, 25, size=(n_boot, 25))
    out = mean_interval(x, n_boot=n_boot, seed=3)
    np.testing.assert_allclose([out["low"], out["high"]], _percentile(x[0, cols].mean(axis=1)))
    x = rng.normal(size=(4, 25))
    one = mean_interval(x, n_boot=n_boot, seed=3)
    agg = aggregate_interval({"only": x}, statistic="mean", n_boot=n_boot, seed=3)
    assert [agg["estimate"], agg["low"], agg["high"]] == pytest.approx(
        [one["mean"], one["low"], one["high"]], rel=1e-12
    )


def test_an_episode_effect_shared_by_all_runs_is_not_averaged_out():
    """Ten identical runs carry no more information than one: the same episode columns for
    every run keep the interval as wide as the one-run episode bootstrap (resampling the
    episodes of each run separately would shrink it by about sqrt(10))."""
    rng = np.random.default_rng(6)
    row = rng.normal(size=(1, 40))
    one = mean_interval(row)
    ten = mean_interval(np.repeat(row, 10, axis=0))
    ratio = (ten["high"] - ten["low"]) / (one["high"] - one["low"])
    assert 0.9 < ratio < 1.1


def test_run_indices_are_shared_across_tasks():
    """Run i is the same agent on every task: a run offset common to all tasks stays as
    uncertain over eight tasks as on one (resampling runs per task would shrink the interval
    by about sqrt(8))."""
    rng = np.random.default_rng(7)
    offsets = rng.normal(size=(10, 1))
    scores = {f"t{m}": offsets + 1e-3 * rng.normal(size=(10, 30)) for m in range(8)}
    one = mean_interval(scores["t0"])
    agg = aggregate_interval(scores, statistic="mean")
    ratio = (agg["high"] - agg["low"]) / (one["high"] - one["low"])
    assert 0.9 < ratio < 1.1


# ------------------------------------------------------------------ coverage


def _coverage(n_runs, n_episodes, s_run, s_episode, s_noise, n_sim=300, seed=0):
    rng = np.random.default_rng(seed)
    hits = 0
    for k in range(n_sim):
        x = _crossed(rng, n_runs, n_episodes, s_run, s_episode, s_noise, mu=0.7)
        out = mean_interval(x, n_boot=500, seed=k)
        hits += out["low"] <= 0.7 <= out["high"]
    return hits / n_sim


@pytest.mark.parametrize(
    ("n_runs", "n_episodes", "s_run", "s_episode"),
    [
        (1, 50, 0.0, 1.0),  # a controller without training seeds: episodes only
        (8, 30, 0.3, 0.6),
        (10, 40, 0.5, 1.0),  # a strong shared episode effect: fails if episodes are nested
        (20, 30, 0.5, 0.5),
    ],
)
def test_mean_interval_covers_the_true_mean(n_runs, n_episodes, s_run, s_episode):
    """300 datasets: binomial sd about 0.013 at 0.95."""
    coverage = _coverage(n_runs, n_episodes, s_run, s_episode, 1.0)
    assert 0.90 <= coverage <= 0.99


def test_three_runs_under_cover():
    """With the run effect dominant, a percentile interval over 3 seeds covers far less than
    95 % (about 0.79 here; 10 seeds about 0.92): report the number of runs with the interval."""
    three = _coverage(3, 30, 1.0, 0.3, 1.0, seed=1)
    ten = _coverage(10, 30, 1.0, 0.3, 1.0, seed=1)
    assert three < 0.88
    assert three < ten - 0.05


# ------------------------------------------------------------------ invariances


def test_a_constant_shift_moves_the_estimates_by_that_constant():
    rng = np.random.default_rng(8)
    scores = _tasks(rng, 3, [10, 15])
    shifted = {t: v + 2.5 for t, v in scores.items()}
    a, b = mean_interval(scores["task0"]), mean_interval(shifted["task0"])
    for key in ("mean", "low", "high"):
        assert b[key] == pytest.approx(a[key] + 2.5, abs=1e-12)
    for statistic in ("iqm", "mean"):
        a, b = aggregate_interval(scores, statistic), aggregate_interval(shifted, statistic)
        for key in ("estimate", "low", "high"):
            assert b[key] == pytest.approx(a[key] + 2.5, abs=1e-12)
    ys = _tasks(rng, 2, [10, 15])
    ys_shifted = {t: v + 2.5 for t, v in ys.items()}
    assert probability_of_improvement(shifted, ys_shifted) == probability_of_improvement(scores, ys)
    taus = np.array([-1.0, 0.0, 1.5])
    p, q = performance_profile(scores, taus), performance_profile(shifted, taus + 2.5)
    assert [p["fraction"], p["low"], p["high"]] == [q["fraction"], q["low"], q["high"]]


def test_results_are_reproducible_and_json_ready():
    rng = np.random.default_rng(9)
    scores = _tasks(rng, 3, [10, 15])
    ys = _tasks(rng, 3, [10, 15])
    calls = [
        lambda s: mean_interval(scores["task0"], seed=s),
        lambda s: aggregate_interval(scores, seed=s),
        lambda s: probability_of_improvement(scores, ys, seed=s),
        lambda s: performance_profile(scores, [0.0, 1.0], seed=s),
    ]
    for call in calls:
        first = call(0)
        assert call(0) == first
        assert call(1) != first
        json.dumps(first)
        for value in first.values():
            assert type(value) in (float, int, str) or all(type(v) is float for v in value)
    # tasks are taken in sorted order, not dict order
    assert aggregate_interval(dict(reversed(list(scores.items())))) == aggregate_interval(scores)


def test_intervals_narrow_with_more_episodes_and_runs():
    rng = np.random.default_rng(10)
    small = mean_interval(_crossed(rng, 3, 10, 0.5, 0.5, 1.0))
    large = mean_interval(_crossed(rng, 30, 100, 0.5, 0.5, 1.0))
    assert large["high"] - large["low"] < 0.5 * (small["high"] - small["low"])


def test_speed_on_a_benchmark_sized_comparison():
    """8 controllers x 8 tasks x 3 runs x 50 episodes, n_boot = 2000: well under 1 s a call."""
    rng = np.random.default_rng(11)
    controllers = [_tasks(rng, 3, [50] * 8) for _ in range(8)]
    taus = np.linspace(-2, 10, 121)
    calls = [
        lambda: aggregate_interval(controllers[0], "iqm"),
        lambda: probability_of_improvement(controllers[0], controllers[1]),
        lambda: performance_profile(controllers[0], taus),
        lambda: mean_interval(controllers[0]["task0"]),
    ]
    for call in calls:
        best = np.inf
        for _ in range(2):
            start = time.perf_counter()
            call()
            best = min(best, time.perf_counter() - start)
        assert best < 1.0


# ------------------------------------------------------------------ input checks


def _good():
    return {"a": np.zeros((2, 5)), "b": np.ones((2, 7))}


@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda: mean_interval(np.zeros(5)), "x"),
        (lambda: mean_interval(np.zeros((0, 5))), "x"),
        (lambda: mean_interval(np.zeros((2, 3, 4))), "x"),
        (lambda: mean_interval(np.array([[0.0, np.nan]])), "x"),
        (lambda: mean_interval(np.array([[0.0, np.inf]])), "x"),
        (lambda: mean_interval([["a", "b"]]), "x"),
        (lambda: mean_interval(np.zeros((2, 5)), confidence=0.0), "confidence"),
        (lambda: mean_interval(np.zeros((2, 5)), confidence=1.0), "confidence"),
        (lambda: mean_interval(np.zeros((2, 5)), confidence=95), "confidence"),
        (lambda: mean_interval(np.zeros((2, 5)), n_boot=0), "n_boot"),
        (lambda: mean_interval(np.zeros((2, 5)), n_boot=10.5), "n_boot"),
        (lambda: mean_interval(np.zeros((2, 5)), seed=-1), "seed"),
        (lambda: aggregate_interval([np.zeros((2, 5))]), "scores"),
        (lambda: aggregate_interval({}), "scores"),
        (lambda: aggregate_interval({"a": np.zeros((2, 5)), "b": np.zeros((3, 5))}), "n_runs"),
        (lambda: aggregate_interval({"a": np.zeros((2, 5)), "b": np.zeros(5)}), r"scores\['b'\]"),
        (lambda: aggregate_interval({"a": np.full((2, 5), np.nan)}), r"scores\['a'\]"),
        (lambda: aggregate_interval(_good(), statistic="median"), "statistic"),
        (lambda: aggregate_interval(_good(), confidence=-0.5), "confidence"),
        (lambda: aggregate_interval(_good(), n_boot=0), "n_boot"),
        (lambda: probability_of_improvement(_good(), {"a": np.zeros((2, 5))}), "same tasks"),
        (
            lambda: probability_of_improvement(
                _good(), {"a": np.zeros((3, 5)), "b": np.zeros((3, 6))}
            ),
            "n_episodes",
        ),
        (
            lambda: probability_of_improvement(
                _good(), {"a": np.zeros((2, 5)), "b": np.zeros((3, 7))}
            ),
            "y_scores",
        ),
        (lambda: probability_of_improvement(_good(), _good(), confidence=1.5), "confidence"),
        (lambda: probability_of_improvement(_good(), _good(), n_boot=-3), "n_boot"),
        (lambda: performance_profile(_good(), []), "taus"),
        (lambda: performance_profile(_good(), [0.0, np.nan]), "taus"),
        (lambda: performance_profile(_good(), [[0.0, 1.0]]), "taus"),
        (
            lambda: performance_profile({"a": np.zeros((1, 5)), "b": np.zeros((2, 5))}, [0.0]),
            "n_runs",
        ),
        (lambda: performance_profile(_good(), [0.0], n_boot=0), "n_boot"),
        (lambda: iqm([]), "values"),
        (lambda: iqm([1.0, np.nan]), "values"),
    ],
)
def test_bad_inputs_are_value_errors_naming_the_argument(call, name):
    with pytest.raises(ValueError, match=name):
        call()


# ------------------------------------------------------------------ rliable


def test_iqm_agrees_with_rliable():
    try:  # rliable may be absent, or fail to import with a newer pandas (through arch)
        from rliable import library as rly
        from rliable import metrics
    except Exception as err:  # noqa: BLE001
        pytest.skip(f"rliable does not import here: {type(err).__name__}: {err}")
    rng = np.random.default_rng(12)
    scores = {
        f"t{m}": rng.gamma(2.0, size=(6, 1)) + 0.05 * rng.normal(size=(6, 20)) for m in range(5)
    }
    matrix = np.stack([scores[t].mean(axis=1) for t in sorted(scores)], axis=1)
    ours = aggregate_interval(scores, n_boot=2000)
    assert ours["estimate"] == pytest.approx(metrics.aggregate_iqm(matrix), rel=1e-12)
    _, interval = rly.get_interval_estimates(
        {"x": matrix}, lambda s: np.array([metrics.aggregate_iqm(s)]), reps=2000
    )
    theirs = interval["x"][1, 0] - interval["x"][0, 0]
    # rliable resamples runs per task and no episodes; with small episode noise and run
    # effects independent across tasks the widths are of the same order
    assert 0.33 < (ours["high"] - ours["low"]) / theirs < 3.0
