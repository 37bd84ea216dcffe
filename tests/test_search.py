"""scripts/search.py: held-out episodes, argument checks, and tiny MRAC and PPO searches on a
local Ray of 2 CPUs (Ray Tune with the Optuna sampler)."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "scripts"))

import search  # noqa: E402


def test_held_out_episodes_are_not_the_comparisons():
    import compare

    runs = search.Episodes().runs()
    assert all(seed >= 100 for *_, seed in runs)  # the comparison uses reset seeds 0, 1, 2
    for label, env_kwargs, options, _ in runs:
        for scen, (kwargs, scen_options, _) in compare.SCENARIOS.items():
            assert (env_kwargs, options) != (kwargs, scen_options), (label, scen)
    options = search.exp2_like(400.0)
    times = np.array([row[0] for row in options["commands"]])
    pitch = np.rad2deg([row[2] for row in options["commands"]])
    # re-timed: the pitch command flips every 40 s (the paper scenarios: 50 s)
    flips = times[1:][np.diff(np.sign(pitch)) != 0]
    assert np.allclose(np.diff(flips), 40.0) and options["buoyancy"][1] == [200.0, -0.01]


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--seeds", "1", "100"], "--seeds"),
        (["--eval-seeds", "0"], "--eval-seeds"),
        (["--trials", "0"], "--trials"),
        (["--random-duration-s", "-5"], "--random-duration-s"),
        (["--saturation-weight", "nan"], "--saturation-weight"),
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
def test_mrac_search_reports_its_best_trial_and_the_comparison_reads_it(local_ray, tmp_path):
    import compare
    import gymnasium as gym

    argv = ["--trials", "3", "--time-budget-s", "0", "--seeds", "100", "--out", str(tmp_path)]
    argv += ["--exp2-duration-s", "20", "--random-duration-s", "10"]
    assert search.main(argv) == 0
    report = json.loads((tmp_path / "mrac.json").read_text())
    assert set(report["space"]) == set(search.MRAC_SPACE)
    assert report["trials_finished"] == 3 and report["wall_time_s"] > 0
    scores = [t["score"] for t in report["trials"]]
    assert report["best"]["score"] == min(scores) and all(math.isfinite(s) for s in scores)
    for trial in report["trials"]:  # the objective is what the report says it is
        expected = trial["mean_error_norm_ref"] + 0.05 * trial["saturated_fraction"]
        assert trial["score"] == pytest.approx(expected + trial["terminated_fraction"])
    assert all(p in [t["config"] for t in report["trials"]] for p in search.MRAC_POINTS)
    assert "| gamma_f" in (tmp_path / "mrac.md").read_text()

    policy = compare._searched_mrac(tmp_path / "mrac.json")(gym.make("AUVAttitude-v0"), None)
    assert policy.n_centres == report["best"]["config"]["n_centers"]
    assert policy.settings.gamma_f == pytest.approx(report["best"]["config"]["gamma_f"])
    with pytest.raises(FileNotFoundError, match="scripts/search.py"):
        compare._searched_mrac(tmp_path / "missing.json")(gym.make("AUVAttitude-v0"), None)


@pytest.mark.slow
def test_ppo_search_trains_and_scores_on_held_out_seeds(local_ray, tmp_path):
    pytest.importorskip("stable_baselines3")
    argv = ["--target", "ppo", "--trials", "2", "--time-budget-s", "0", "--out", str(tmp_path)]
    argv += ["--timesteps", "1024", "--n-envs", "2", "--eval-seeds", "20000"]
    argv += ["--eval-duration-s", "20"]
    assert search.main(argv) == 0
    report = json.loads((tmp_path / "ppo.json").read_text())
    assert report["trials_finished"] == 2 and set(report["space"]) == set(search.PPO_SPACE)
    for trial in report["trials"]:
        assert trial["timesteps"] >= 1024
        assert trial["score"] >= 0.5 * (
            trial["mean_abs_pitch_error_deg"] + trial["mean_abs_yaw_error_deg"]
        )
    assert report["best"]["score"] == min(t["score"] for t in report["trials"])


def test_a_setting_the_controller_rejects_scores_as_the_worst_trial():
    """gamma_f = 300 is above the sampled-data limit (controllers.mrac.MAX_SAMPLED_GAIN): the
    trial is not an error that stops the search but the worst score, with the reason."""
    from dataclasses import asdict

    config = dict(search.MRAC_POINTS[1], gamma_f=300.0)
    settings = {"episodes": asdict(search.Episodes()), "saturation_weight": 0.05,
                "termination_weight": 1.0}  # fmt: skip
    out = search.score_mrac(config, settings)
    assert "gamma_f=300.0" in out["rejected"]
    assert out["score"] == pytest.approx(2.05)
    good = search.score_mrac(search.MRAC_POINTS[1], dict(settings, episodes=asdict(
        search.Episodes(seeds=[100], exp2_duration_s=60.0, random_duration_s=30.0))))  # fmt: skip
    assert "rejected" not in good and good["score"] < out["score"]
