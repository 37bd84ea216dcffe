"""scripts/search.py: every target scored with the benchmark score on the tuning episodes,
argument checks, and tiny MRAC and PPO searches on a local Ray of 2 CPUs (Ray Tune with the
Optuna sampler)."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "scripts"))

import search  # noqa: E402


def test_trials_run_the_protocols_tuning_episodes_and_none_of_its_test_episodes():
    from auv_bench.protocol import TUNING_EPISODES, purpose_of

    settings = search.trial_settings(search.parse_args([]))
    assert settings["episodes"] == TUNING_EPISODES.as_dict()
    seeds = [s for e in settings["episodes"] for s in e["seeds"]]
    assert seeds and all(purpose_of(s) == "tuning" for s in seeds)
    short = search.trial_settings(search.parse_args(["--tuning-duration-s", "30"]))
    assert all(e["options"] == {"duration_s": 30.0} for e in short["episodes"])


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--trials", "0"], "--trials"),
        (["--tuning-duration-s", "-5"], "--tuning-duration-s"),
        (["--concurrent", "0"], "--concurrent"),
    ],
)
def test_bad_arguments_are_errors_that_name_them(argv, message, capsys):
    with pytest.raises(SystemExit):
        search.parse_args(argv)
    assert message in capsys.readouterr().err


@pytest.fixture(scope="module")
def local_ray():
    ray = pytest.importorskip("ray")
    pytest.importorskip("optuna")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray
    ray.shutdown()


@pytest.mark.slow
def test_mrac_search_reports_its_best_trial_and_the_benchmark_reads_it(local_ray, tmp_path):
    import gymnasium as gym

    from auv_bench.controllers import _Searched
    from auv_bench.tuning import OBJECTIVE

    argv = ["--trials", "3", "--time-budget-s", "0", "--out", str(tmp_path)]
    argv += ["--tuning-duration-s", "15"]
    assert search.main(argv) == 0
    report = json.loads((tmp_path / "mrac.json").read_text())
    assert report["objective"] == OBJECTIVE
    assert set(report["space"]) == set(search.MRAC_SPACE)
    assert report["trials_finished"] == 3 and report["wall_time_s"] > 0
    scores = [t["score"] for t in report["trials"]]
    assert report["best"]["score"] == max(scores) and all(math.isfinite(s) for s in scores)
    assert all(p in [t["config"] for t in report["trials"]] for p in search.MRAC_POINTS)
    assert "| gamma_f" in (tmp_path / "mrac.md").read_text()

    policy = _Searched(tmp_path / "mrac.json")(gym.make("AUVAttitude-v0"), None)
    assert policy.n_centres == report["best"]["config"]["n_centers"]
    assert policy.settings.gamma_f == pytest.approx(report["best"]["config"]["gamma_f"])
    with pytest.raises(FileNotFoundError, match="scripts/search.py"):
        _Searched(tmp_path / "missing.json")(gym.make("AUVAttitude-v0"), None)


@pytest.mark.slow
def test_ppo_search_trains_and_scores_on_the_tuning_episodes(local_ray, tmp_path):
    pytest.importorskip("stable_baselines3")
    argv = ["--target", "ppo", "--trials", "2", "--time-budget-s", "0", "--out", str(tmp_path)]
    argv += ["--timesteps", "1024", "--n-envs", "2", "--tuning-duration-s", "15"]
    assert search.main(argv) == 0
    report = json.loads((tmp_path / "ppo.json").read_text())
    assert report["trials_finished"] == 2 and set(report["space"]) == set(search.PPO_SPACE)
    for trial in report["trials"]:
        assert trial["timesteps"] >= 1024 and math.isfinite(trial["score"])
    assert report["best"]["score"] == max(t["score"] for t in report["trials"])


def test_score_is_the_benchmark_score_and_a_rejected_setting_scores_below_any_trial():
    """A trial's score is the mean normalised score of its tuning episodes; gamma_f = 300 is
    above the sampled-data limit (controllers.mrac.MAX_SAMPLED_GAIN): not an error that stops
    the search but a score below any real trial, with the reason."""
    from auv_bench.controllers import _MRAC, ControllerSpec
    from auv_bench.tuning import tuning_score

    settings = search.trial_settings(search.parse_args(["--tuning-duration-s", "20"]))
    out = search.score_mrac(dict(search.MRAC_POINTS[1], gamma_f=300.0), settings)
    assert "gamma_f=300.0" in out["rejected"] and out["score"] == -10.0
    good = search.score_mrac(search.MRAC_POINTS[0], settings)
    assert "rejected" not in good and -1.0 < good["score"] <= 1.0
    # the fixed-gain controller is the score's 0 on every tuning episode
    fixed = tuning_score(
        ControllerSpec("fg", _MRAC("fixed", False)), episodes=search._episodes(settings)
    )
    assert all(e["score"] == 0.0 for e in fixed["episodes"])
