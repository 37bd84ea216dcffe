"""IQM and its stratified bootstrap interval, against their definitions and against rliable."""

from __future__ import annotations

import numpy as np
import pytest

from auv_env.stats import iqm, iqm_interval


def test_iqm_is_the_mean_of_the_middle_half():
    scores = np.arange(8.0).reshape(4, 2)  # 0..7: the middle half is 2, 3, 4, 5
    assert iqm(scores) == pytest.approx(3.5)
    scores[0, 0] = -1e9  # an outlier in the cut quarter does not move it
    assert iqm(scores) == pytest.approx(3.5)


def test_interval_brackets_the_estimate_and_shrinks_with_more_runs():
    rng = np.random.default_rng(0)
    small = rng.normal(size=(5, 4))
    large = rng.normal(size=(80, 4))
    a, b = iqm_interval(small, seed=1), iqm_interval(large, seed=1)
    for out in (a, b):
        assert out["low"] <= out["iqm"] <= out["high"]
    assert (b["high"] - b["low"]) < (a["high"] - a["low"])
    # identical runs: no spread, a point interval
    same = iqm_interval(np.ones((3, 7)) * 0.8)
    assert same["low"] == same["high"] == pytest.approx(0.8)


def test_stratified_resampling_keeps_each_task_column():
    """Task columns with disjoint value ranges: every bootstrap sample draws one value per
    (run, task) from that task's own column, so the interval stays inside the pooled range
    of the per-task IQMs' extremes."""
    scores = np.stack([np.linspace(0, 1, 6), np.linspace(10, 11, 6)], axis=1)
    out = iqm_interval(scores, n_boot=500)
    assert 0.0 < out["low"] <= out["high"] < 11.0


@pytest.mark.parametrize("bad", [np.zeros((0, 3)), np.array([1.0, 2.0]), np.array([[np.nan]])])
def test_bad_scores_are_errors(bad):
    with pytest.raises(ValueError, match="scores"):
        iqm_interval(bad)


def test_matches_rliable():
    try:  # rliable 1.2 imports arch, which fails to import with pandas 3 (TypeError)
        import rliable
        from rliable import library as rly
        from rliable import metrics
    except Exception as err:  # noqa: BLE001
        pytest.skip(f"rliable does not import here: {type(err).__name__}: {err}")

    rng = np.random.default_rng(3)
    scores = rng.gamma(2.0, size=(6, 5))
    assert iqm(scores) == pytest.approx(metrics.aggregate_iqm(scores), rel=1e-12)
    point, interval = rly.get_interval_estimates(
        {"x": scores}, lambda s: np.array([metrics.aggregate_iqm(s)]), reps=4000
    )
    ours = iqm_interval(scores, n_boot=4000, seed=0)
    assert ours["iqm"] == pytest.approx(point["x"][0], rel=1e-12)
    width = interval["x"][1, 0] - interval["x"][0, 0]
    assert ours["low"] == pytest.approx(interval["x"][0, 0], abs=0.1 * width)
    assert ours["high"] == pytest.approx(interval["x"][1, 0], abs=0.1 * width)
    assert rliable is not None
