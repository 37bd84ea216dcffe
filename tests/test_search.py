"""auv_bench.search (scripts/search.py): every target scored with the benchmark score on the
tuning episodes, argument checks, the stopping rule, the PPO and SAC settings' round trip
through a zoo file, and tiny MRAC, PPO and SAC searches on a local Ray of 1 CPU (Ray Tune with
the Optuna sampler; the RL targets under ASHA)."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from auv_bench import search
from auv_bench import training as train_rl
from auv_env.rl import LinearSchedule, incremental_max_step, load_hyperparams, zoo_to_sb3

ROOT = Path(__file__).resolve().parent.parent

PPO_YML = ROOT / "hyperparams" / "ppo.yml"
SAC_YML = ROOT / "hyperparams" / "sac.yml"


def test_trials_run_the_protocols_tuning_episodes_and_none_of_its_test_episodes():
    from auv_bench.protocol import TUNING_EPISODES, purpose_of

    assert search.parse_args([]).rescore_seeds == [1, 2]  # --rescore's defaults, unused here

    settings = search.trial_settings(search.parse_args([]))
    assert settings["episodes"] == TUNING_EPISODES.as_dict()
    seeds = [s for e in settings["episodes"] for s in e["seeds"]]
    assert seeds and all(purpose_of(s) == "tuning" for s in seeds)
    short = search.trial_settings(search.parse_args(["--tuning-duration-s", "30"]))
    assert all(e["options"] == {"duration_s": 30.0} for e in short["episodes"])


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--trials", "0"], "--trials must be >= 1, got 0"),
        (["--tuning-duration-s", "-5"], "--tuning-duration-s must be > 0 seconds, got -5.0"),
        (["--concurrent", "0"], "--concurrent must be >= 1, got 0"),
        (["--plateau-trials", "-1"], "--plateau-trials must be >= 0 (0: no plateau rule), got -1"),
        (["--plateau-delta", "nan"], "--plateau-delta must be a finite number >= 0, got nan"),
        (["--grace-steps", "1000"],
         "--grace-steps only apply to the RL targets ['ppo', 'sac', 'ppo_adaptive', "),
        (["--target", "sac", "--grace-steps", "100000", "--timesteps", "50000"],
         "sac needs --report-every <= --grace-steps <= --timesteps"),
        (["--target", "ppo", "--reduction-factor", "1"], "--reduction-factor must be an integer >= 2, got 1"),
        (["--target", "ppo", "--n-envs", "0"], "--n-envs must be an integer >= 1, got 0"),
        (["--target", "ppo", "--grace-steps", "2000000"],
         "--report-every <= --grace-steps <= --timesteps (a report at every rung), got 50000, 2000000, 900000"),
        (["--target", "ppo", "--timesteps", "5000", "--report-every", "6000", "--grace-steps", "6000"],
         "got 6000, 6000, 5000"),
        (["--target", "ppo", "--hyperparams", "missing.yml"], "--hyperparams missing.yml: no such file"),
        (["--redraw", "missing.json"], "--redraw missing.json: no such report"),
        # without --rescore they would be ignored
        (["--target", "ppo", "--rescore-top", "2"],
         "--rescore-top 2 is a setting of --rescore, which was not given"),
        (["--rescore-seeds", "3"], "--rescore-seeds [3] is a setting of --rescore"),
    ],
)  # fmt: skip
def test_bad_arguments_are_errors_that_name_them(argv, message, capsys):
    with pytest.raises(SystemExit):
        search.parse_args(argv)
    assert message in capsys.readouterr().err


def test_ppo_defaults_are_the_zoo_files_envs_and_a_plateau_rule():
    args = search.parse_args(["--target", "ppo"])
    assert args.n_envs is None and args.hyperparams == PPO_YML and args.plateau_trials == 20
    assert search.parse_args([]).plateau_trials == 0  # mrac: its trials or its budget
    asha = search.scheduler_settings(args)
    assert asha["rungs"] == [100_000, 300_000] and asha["max_t"] == 900_000
    assert asha["time_attr"] == "timesteps"


def test_sac_defaults_are_its_own_file_and_a_later_first_rung():
    args = search.parse_args(["--target", "sac"])
    assert args.hyperparams == SAC_YML and args.plateau_trials == 20
    asha = search.scheduler_settings(args)
    assert asha["rungs"] == [150_000, 450_000] and asha["max_t"] == 900_000
    settings = search.trial_settings(args)
    assert settings["target"] == "sac" and settings["base_entry"] == load_hyperparams(SAC_YML)


@pytest.mark.parametrize("target", ["ppo_adaptive", "ppo_history", "ppo_oracle", "recurrent_ppo"])
def test_adaptive_targets_search_on_their_randomised_distribution_too(target):
    """The adaptive agents train on randomised buoyancy and hydrodynamics: their trials score
    on the common tuning episodes and as many of that distribution, none a test episode; their
    first point is their own file's setting."""
    from auv_bench.protocol import ADAPTIVE_TUNING_EPISODES, TUNING_EPISODES, purpose_of

    args = search.parse_args(["--target", target])
    assert args.hyperparams == ROOT / "hyperparams" / f"{target}.yml"
    settings = search.trial_settings(args)
    assert settings["episodes"] == ADAPTIVE_TUNING_EPISODES.as_dict()
    assert settings["episodes"][: len(TUNING_EPISODES.entries)] == TUNING_EPISODES.as_dict()
    assert all(purpose_of(s) == "tuning" for e in settings["episodes"] for s in e["seeds"])
    base = settings["base_entry"]
    point = search.rl_point(target, base)
    assert list(point) == list(search.space_of(target, base))
    entry = search.rl_entry(
        target, base, point, int(base["n_envs"]), int(float(base["n_timesteps"]))
    )
    assert zoo_to_sb3(entry) == zoo_to_sb3(base)
    if target == "recurrent_ppo":
        wider = search.rl_entry(target, base, {**point, "lstm_hidden_size": 128}, 32, 10_000)
        assert zoo_to_sb3(wider).algo_kwargs["policy_kwargs"]["lstm_hidden_size"] == 128


def test_the_rma_student_is_searched_on_its_teachers_distribution_around_its_file(tmp_path):
    """The RMA student (a distillation, no SB3 algorithm) scores on the episodes of its
    teacher's randomised distribution, none a test episode; its first point is its file's
    setting and gives back the file's distillation settings; a searched point scales the
    module's layers and lands in a yml that train_rl reads as the same distillation."""
    pytest.importorskip("torch")
    from auv_bench.protocol import ADAPTIVE_TUNING_EPISODES, purpose_of
    from auv_env.rl.rma import DistillSettings

    args = search.parse_args(["--target", "ppo_rma"])
    assert args.hyperparams == ROOT / "hyperparams" / "ppo_rma.yml"
    assert (args.timesteps, args.grace_steps, args.plateau_trials) == (600_000, 150_000, 20)
    settings = search.trial_settings(args)
    assert settings["episodes"] == ADAPTIVE_TUNING_EPISODES.as_dict()
    assert all(purpose_of(s) == "tuning" for e in settings["episodes"] for s in e["seeds"])
    base = settings["base_entry"]
    assert base["distill"] == "rma" and "env_kwargs" not in base  # the teacher's distribution
    point = search.rl_point("ppo_rma", base)
    assert point == {"learning_rate": 5e-4, "n_epochs": 4, "batch_size": 1024,
                     "keep_rollouts": 1, "history": 50, "embed_width": 16,
                     "hidden_width": 128}  # fmt: skip
    same = search.rl_entry("ppo_rma", base, point, 32, 600_000)
    assert DistillSettings.from_entry(same) == DistillSettings.from_entry(base)

    config = {"learning_rate": 2e-3, "n_epochs": 8, "batch_size": 256, "keep_rollouts": 4,
              "history": 100, "embed_width": 32, "hidden_width": 256}  # fmt: skip
    entry = search.rl_entry("ppo_rma", base, config, 16, 300_000)
    search.write_zoo_yml(entry, tmp_path / "ppo_rma_searched.yml", "searched")
    train = train_rl.parse_args(
        ["--train", "--agent", "ppo_rma_searched", "--hyperparams", str(tmp_path)]
    )
    read = load_hyperparams(train_rl.settings_of(train, "ppo_rma_searched", 0)["hyperparams"])
    got = DistillSettings.from_entry(read)
    assert got.learning_rate == "lin_0.002" and got.learning_rate_at(0.5) == 1e-3
    assert (got.n_epochs, got.batch_size, got.keep_rollouts, got.history) == (8, 256, 4, 100)
    assert (got.embed, got.hidden) == ((32,), (256, 128))  # the file's [128, 64], scaled
    assert (got.n_envs, got.n_timesteps, got.teacher_seed) == (16, 300_000, "own")
    assert search.rl_point("ppo_rma", read) == config
    with pytest.raises(ValueError, match=r"keep_rollouts=3 is outside the ppo_rma search space"):
        search.rl_point("ppo_rma", {**base, "keep_rollouts": 3})


@pytest.mark.slow
def test_an_rma_search_distils_and_reports_under_asha(local_ray, tmp_path):
    """Two tiny RMA trials (4 envs, one 1024-step iteration each time, a report every 1024,
    budget 2048): each distils from the teacher seed of --seed and reports at every
    iteration; the file's setting is the first trial, whose score at the end is the score of
    its own student distilled again outside the search (the trial distils as train_rl does);
    the report's best yml reads back as that trial's distillation."""
    pytest.importorskip("torch")
    from auv_bench.controllers import ControllerSpec
    from auv_bench.tuning import tuning_score
    from auv_env.rl.rma import Distillation, DistillSettings, load_teacher

    argv = ["--target", "ppo_rma", "--trials", "2", "--time-budget-s", "0", "--out", str(tmp_path)]
    argv += ["--timesteps", "2048", "--grace-steps", "2048", "--report-every", "1024"]
    argv += ["--n-envs", "4", "--tuning-duration-s", "10", "--concurrent", "1", "--seed", "1"]
    assert search.main(argv) == 0
    report = json.loads((tmp_path / "ppo_rma.json").read_text())
    assert set(report["space"]) == set(search.RMA_SPACE)
    assert report["trials_finished"] == 2
    base = load_hyperparams(ROOT / "hyperparams" / "ppo_rma.yml")
    first = next(t for t in report["trials"] if t["finish_order"] == 1)
    assert first["config"] == search.rl_point("ppo_rma", base)
    for trial in report["trials"]:
        assert [r["timesteps"] for r in trial["curve"]] == [1024, 2048]
        assert trial["status"] == search.FULL and trial["cpu_s"] > 0

    entry = search.rl_entry("ppo_rma", base, first["config"], 4, 2048)
    distill = DistillSettings.from_entry(entry)
    teacher = load_teacher(distill.teacher, 1)  # teacher_seed: own, --seed 1
    run = Distillation(teacher, distill, 1, 4).learn()
    policy = run.student.to_numpy()
    run.close()
    episodes = search._episodes(report["trial_settings"])
    again = tuning_score(ControllerSpec("again", lambda env, r: policy), episodes=episodes)
    assert again["score"] == pytest.approx(first["score"], abs=1e-12)
    best = report["best"]
    read = load_hyperparams(tmp_path / "ppo_rma_searched.yml")
    assert DistillSettings.from_entry(read) == DistillSettings.from_entry(best["hyperparams"])
    assert search.rl_point("ppo_rma", read) == best["config"]


def test_a_warm_started_file_is_searched_without_what_its_source_fixes():
    """The shipped oracle's file starts from PPO's seeds (``warm_start``): its space drops the
    widths and the rate step that the copied actor fixes and gains the critic-only phase; its
    first point is the file's setting and trains as the file does; a searched phase lands in
    the entry's warm_start."""
    base = load_hyperparams(ROOT / "hyperparams" / "ppo_oracle.yml")
    assert base["warm_start"]["policy"] == "agents/ppo"
    space = search.space_of("ppo_oracle", base)
    assert (
        not set(search.WARM_START_FIXED) & set(space)
        and space["critic_steps"] == search.CRITIC_STEPS
    )
    assert set(space) - {"critic_steps"} < set(search.PPO_SPACE)
    assert search.space_of("ppo_oracle", {**base, "warm_start": None}) == search.PPO_SPACE
    point = search.rl_point("ppo_oracle", base)
    assert point == {"learning_rate": 1e-4, "n_steps": 256, "n_minibatches": 8,
                     "log_std_init": -2.0, "coarse_weight": 1.0, "extra_effort": 4.0,
                     "rate_weight": 0.3, "critic_steps": 200_000}  # fmt: skip
    same = search.rl_entry("ppo_oracle", base, point, 32, int(float(base["n_timesteps"])))
    assert zoo_to_sb3(same) == zoo_to_sb3(base)
    longer = search.rl_entry("ppo_oracle", base, {**point, "critic_steps": 400_000}, 32, 10_000)
    trained = zoo_to_sb3(longer)
    assert trained.warm_start.critic_steps == 400_000
    assert trained.warm_start.policy == "agents/ppo"  # the rest of the warm start is the file's
    assert trained.algo_kwargs["policy_kwargs"]["net_arch"] == {"pi": [128, 128], "vf": [128, 128]}
    assert incremental_max_step(trained.vec_env_wrapper) == 0.1
    with pytest.raises(ValueError, match=r"critic_steps=50000 is outside the ppo_oracle search"):
        search.rl_point(
            "ppo_oracle", {**base, "warm_start": {**base["warm_start"], "critic_steps": 50_000}}
        )


@pytest.mark.slow
def test_a_warm_started_trial_starts_from_the_source_and_trains_its_critic_first():
    """A trial of the warm-started oracle starts from PPO's seed of its number, as train_rl
    does: with the critic-only phase over the whole budget its score is the PPO seed's on the
    same episodes (the copied statistics move by a small weight), and without the phase the
    actor trains away from it."""
    pytest.importorskip("stable_baselines3")
    from auv_bench.controllers import ControllerSpec
    from auv_bench.tuning import tuning_score
    from auv_env.rl import agents_dir
    from auv_env.rl.policy_file import load_policy_file

    argv = ["--target", "ppo_oracle", "--tuning-duration-s", "20", "--n-envs", "2"]
    argv += ["--timesteps", "1024", "--report-every", "256", "--grace-steps", "256"]
    settings = search.trial_settings(search.parse_args(argv))
    point = search.rl_point("ppo_oracle", settings["base_entry"])
    fast = {**point, "learning_rate": 2e-3}
    frozen = search.score_rl({**fast, "critic_steps": 400_000}, settings, lambda out: None)
    source = load_policy_file(agents_dir() / "ppo" / "seeds" / "seed0")
    spec = ControllerSpec("source", lambda env, run: source)
    own = tuning_score(spec, episodes=search._episodes(settings))["score"]
    assert frozen["score"] == pytest.approx(own, rel=5e-4)
    moved = search.score_rl({**fast, "critic_steps": 0}, settings, lambda out: None)
    assert abs(moved["score"] - own) > 0.01


def test_the_first_sac_point_is_the_zoo_file_and_trains_as_the_file_does():
    base = load_hyperparams(SAC_YML)
    point = search.rl_point("sac", base)
    assert point == {"learning_rate": 7.3e-4, "batch_size": 512, "gradient_steps": 2,
                     "tau": 0.01, "net_width": 128, "log_std_init": -3.0, "coarse_weight": 1.0,
                     "extra_effort": 4.0, "rate_weight": 0.3, "max_step": 0.1}  # fmt: skip
    assert list(point) == list(search.SAC_SPACE)
    entry = search.rl_entry(
        "sac", base, point, int(base["n_envs"]), int(float(base["n_timesteps"]))
    )
    assert zoo_to_sb3(entry) == zoo_to_sb3(base)
    with pytest.raises(ValueError, match="gradient_steps=8 is outside the sac search space"):
        search.rl_point("sac", {**base, "gradient_steps": 8})


def test_a_searched_sac_setting_lands_where_sb3_reads_it(tmp_path):
    base = load_hyperparams(SAC_YML)
    config = {"learning_rate": 2.5e-4, "batch_size": 1024, "gradient_steps": 4, "tau": 0.004,
              "net_width": 256, "log_std_init": -1.5, "coarse_weight": 0.5,
              "extra_effort": 2.0, "rate_weight": 0.75, "max_step": 0.06}  # fmt: skip
    entry = search.rl_entry("sac", base, config, 16, 900_000)
    search.write_zoo_yml(entry, tmp_path / "sac_searched.yml", "sac")
    args = train_rl.parse_args(
        ["--train", "--agent", "sac_searched", "--hyperparams", str(tmp_path)]
    )
    assert train_rl.algo_of("sac_searched") == "sac"
    trained = zoo_to_sb3(
        load_hyperparams(train_rl.settings_of(args, "sac_searched", 0)["hyperparams"])
    )
    kwargs = trained.algo_kwargs
    assert kwargs["learning_rate"] == LinearSchedule(2.5e-4)  # the file's lin_ schedule
    assert (kwargs["batch_size"], kwargs["gradient_steps"], kwargs["tau"]) == (1024, 4, 0.004)
    assert kwargs["policy_kwargs"] == {"log_std_init": -1.5, "net_arch": [256, 256]}
    assert kwargs["buffer_size"] == 300_000 and kwargs["ent_coef"] == "auto"  # the file's
    shaping = trained.env_wrapper[0]["auv_env.rl.TrackingRewardShaping"]
    assert (shaping["coarse_weight"], shaping["extra_effort"], shaping["rate_weight"]) == (
        0.5, 2.0, 0.75)  # fmt: skip
    assert incremental_max_step(trained.vec_env_wrapper) == 0.06


# ---------------------------------------------------------------------- the PPO setting
def test_the_first_ppo_point_is_the_zoo_file_and_trains_as_the_file_does():
    base = load_hyperparams(PPO_YML)
    point = search.ppo_point(base)
    assert point == {"learning_rate": 3e-4, "n_steps": 256, "n_minibatches": 8, "net_width": 128,
                     "log_std_init": -2.0, "coarse_weight": 1.0, "extra_effort": 4.0,
                     "rate_weight": 0.3, "max_step": 0.1}  # fmt: skip
    assert set(point) == set(search.PPO_SPACE)
    entry = search.ppo_entry(base, point, int(base["n_envs"]), int(float(base["n_timesteps"])))
    assert zoo_to_sb3(entry) == zoo_to_sb3(base)  # the same model, wrappers and budget


def test_a_zoo_setting_outside_the_space_is_refused_by_name():
    base = load_hyperparams(PPO_YML)
    with pytest.raises(
        ValueError, match="n_minibatches=2 is outside the ppo search space one of 4, 8"
    ):
        search.ppo_point({**base, "batch_size": 4096})
    with pytest.raises(
        ValueError, match=r"n_steps=80 is outside the ppo search space one of 64, 128"
    ):
        search.ppo_point({**base, "n_steps": 80})
    with pytest.raises(ValueError, match="has no auv_env.rl.TrackingRewardShaping"):
        search.ppo_point({**base, "env_wrapper": []})
    faster = [{"auv_env.sb3_wrappers.VecIncrementalAction": {"max_step": 0.132}}]
    with pytest.raises(ValueError, match=r"max_step=0\.132 is outside the ppo search space"):
        search.ppo_point({**base, "vec_env_wrapper": faster})  # faster than the servo passes


def test_a_searched_setting_round_trips_through_its_zoo_file_into_train_rl(tmp_path):
    """The yml written for a setting is read back by train_rl into the training config the
    trial used; batch_size divides the rollout; the searched keys land where SB3 reads them."""
    base = load_hyperparams(PPO_YML)
    config = {"learning_rate": 1.25e-3, "n_steps": 128, "n_minibatches": 32, "net_width": 64,
              "log_std_init": -1.5, "coarse_weight": 0.25, "extra_effort": 6.5,
              "rate_weight": 0.0, "max_step": 0.175}  # fmt: skip
    entry = search.ppo_entry(base, config, 32, 900_000)
    search.write_zoo_yml(entry, tmp_path / "ppo_searched.yml", "a test\nof two lines")
    assert (tmp_path / "ppo_searched.yml").read_text().startswith("# a test\n# of two lines\n")
    args = train_rl.parse_args(
        ["--train", "--agent", "ppo_searched", "--hyperparams", str(tmp_path), "--seeds", "0", "1"]
    )
    settings = train_rl.settings_of(args, "ppo_searched", 0)
    # the record's command trains the same file again (hyperparams/'s needs no --hyperparams)
    assert settings["command"].endswith(f"--seeds 0 --hyperparams {tmp_path}")
    plain = train_rl.parse_args(["--train", "--agent", "ppo", "--seeds", "0"])
    assert "--hyperparams" not in train_rl.settings_of(plain, "ppo", 0)["command"]
    assert train_rl.algo_of("ppo_searched") == "ppo"
    trained = zoo_to_sb3(load_hyperparams(settings["hyperparams"]))
    assert trained == zoo_to_sb3(entry)
    kwargs = trained.algo_kwargs
    assert (trained.n_envs, trained.n_timesteps) == (32, 900_000)
    assert kwargs["n_steps"] == 128 and kwargs["batch_size"] == 128 and 128 * 32 % 128 == 0
    assert kwargs["learning_rate"] == LinearSchedule(1.25e-3)
    policy = kwargs["policy_kwargs"]
    assert policy == {"log_std_init": -1.5, "squash_output": True,
                      "net_arch": {"pi": [64, 64], "vf": [64, 64]}}  # fmt: skip
    assert kwargs["use_sde"] is True and kwargs["n_epochs"] == 10  # the rest is the file's
    shaping = trained.env_wrapper[0]["auv_env.rl.TrackingRewardShaping"]
    assert shaping == {"coarse_weight": 0.25, "coarse_sigma_rad": 0.5, "extra_effort": 6.5,
                       "rate_weight": 0.0}  # fmt: skip
    assert incremental_max_step(trained.vec_env_wrapper) == 0.175


def test_an_oracle_with_the_gated_encoder_is_searched_with_its_encoder(tmp_path):
    """A zoo file whose policy names the privileged encoder (the gated oracle's diagnostic
    file) is a point of the oracle's space, and a searched setting keeps the encoder and its
    arguments through the written yml."""
    pytest.importorskip("torch")
    from auv_env.rl.encoder import PrivilegedEncoder

    path = ROOT / "results" / "diagnostics" / "oracle_gated" / "ppo_oraclegate.yml"
    base = load_hyperparams(path)
    point = search.rl_point("ppo_oracle", base)
    entry = search.rl_entry("ppo_oracle", base, {**point, "net_width": 128}, 32, 1_200_000)
    search.write_zoo_yml(entry, tmp_path / "ppo_oracle_searched.yml", "gated")
    kwargs = zoo_to_sb3(load_hyperparams(tmp_path / "ppo_oracle_searched.yml")).algo_kwargs
    policy = kwargs["policy_kwargs"]
    assert policy["features_extractor_class"] is PrivilegedEncoder
    assert policy["features_extractor_kwargs"] == {"latent_dim": 8, "hidden": [64], "gated": True}
    assert policy["net_arch"] == {"pi": [128, 128], "vf": [128, 128]}
    assert search.rl_point("ppo_oracle", entry) == {**point, "net_width": 128}


# ---------------------------------------------------------------------- stopping rule
class Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def test_stopping_rule_stops_on_a_plateau_and_not_before():
    rule = search.StoppingRule(window=3, min_delta=0.005, time_budget_s=None)
    # the best score's gain over the last 3 finished trials: 0.106 after the fourth, 0.006
    # after the fifth, 0.003 after the sixth: the rule fires there and not before
    for score in (0.1, 0.2, 0.203, 0.206):
        rule.finished(score)
        assert not rule.should_stop() and rule.reason is None
    rule.finished(0.1)
    assert not rule.should_stop()  # 0.206 - 0.1 over the last three (0.2 is in the window)
    rule.finished(0.2049)
    assert rule.should_stop() and rule.reason.startswith("plateau: the best score gained 0.00300")
    assert rule.best_so_far() == [0.1, 0.2, 0.203, 0.206, 0.206, 0.206]
    rule.finished(0.9)
    assert rule.should_stop()  # once fired it stays fired


def test_stopping_rule_improvements_above_delta_keep_it_going():
    rule = search.StoppingRule(window=2, min_delta=0.005, time_budget_s=None)
    for k in range(20):
        rule.finished(0.01 * k)  # +0.01 per trial: 0.02 over every window of two
        assert not rule.should_stop()
    off = search.StoppingRule(window=0, min_delta=1.0, time_budget_s=None)
    for _ in range(5):
        off.finished(0.5)
    assert not off.should_stop()


def test_stopping_rule_time_budget_whichever_first():
    clock = Clock()
    rule = search.StoppingRule(window=10, min_delta=0.005, time_budget_s=100.0, clock=clock)
    clock.now = 99.0
    assert not rule.should_stop()
    clock.now = 100.5
    assert rule.should_stop() and rule.reason == "time budget: 100 s >= 100 s"
    assert "whichever comes first" in rule.describe(200) and "100 s of wall time" in rule.describe(
        200
    )
    # a resumed run gets the budget afresh: the earlier run's wall time moves the records'
    # clock (the report's total), not the rule's
    clock.now = 0.0
    rule = search.StoppingRule(window=10, min_delta=0.005, time_budget_s=100.0, clock=clock)
    records = search.TrialRecords(rule, max_t=None)
    records.preload({"trials": [], "curve": [], "wall_time_s": 5000.0})
    clock.now = 99.0
    assert not rule.should_stop()
    clock.now = 100.5
    assert rule.should_stop()


def test_trial_records_status_and_the_best_so_far_curve():
    """Reaching max_t is the full budget; ending earlier is ASHA's stop until the rule fires,
    then the search's cut, which is not a finished trial."""
    rule = search.StoppingRule(window=1, min_delta=0.5, time_budget_s=None)
    records = search.TrialRecords(rule, max_t=100)
    for trial_id, steps, score in (("a", 100, 0.3), ("b", 50, 0.1), ("c", 100, 0.4)):
        records.result(
            trial_id, {"x": 1}, {"score": score - 0.1, "timesteps": steps // 2, "cpu_s": 1.0}
        )
        records.result(trial_id, {"x": 1}, {"score": score, "timesteps": steps, "cpu_s": 2.0})
        records.complete(trial_id)
    assert [records.trials[t]["status"] for t in "abc"] == [
        search.FULL,
        search.ASHA_STOPPED,
        search.FULL,
    ]
    assert rule.should_stop()  # 0.4 - 0.3 <= 0.5 over the last one
    records.result("d", {"x": 1}, {"score": 0.9, "timesteps": 10, "cpu_s": 0.5})
    records.complete("d")
    records.complete("e")  # cut before its first report: nothing recorded
    assert records.trials["d"]["status"] == search.CUT and "finish_order" not in records.trials["d"]
    assert set(records.trials) == set("abcd")
    curve = records.curve()
    assert [r["trial_id"] for r in curve] == ["a", "b", "c"]
    assert [r["best_score"] for r in curve] == [0.3, 0.3, 0.4]
    assert [r["cumulative_trial_cpu_s"] for r in curve] == [2.0, 4.0, 6.0]


# ---------------------------------------------------------------------- the searches
@pytest.fixture(scope="module")
def local_ray():
    ray = pytest.importorskip("ray")
    pytest.importorskip("optuna")
    ray.init(num_cpus=1, include_dashboard=False, log_to_driver=False)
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
    assert report["stopping_rule"]["stopped_by"] == "all 3 trials ran"
    scores = [t["score"] for t in report["trials"]]
    assert report["best"]["score"] == max(scores) and all(math.isfinite(s) for s in scores)
    assert all(p in [t["config"] for t in report["trials"]] for p in search.MRAC_POINTS)
    assert "| gamma_f" in (tmp_path / "mrac.md").read_text()
    assert [r["best_score"] for r in report["curve"]][-1] == max(scores)
    assert (tmp_path / "mrac_curve.png").stat().st_size > 0

    policy = _Searched(tmp_path / "mrac.json")(gym.make("AUVAttitude-v0"), None)
    assert policy.n_centers == report["best"]["config"]["n_centers"]
    assert policy.settings.gamma_f == pytest.approx(report["best"]["config"]["gamma_f"])
    with pytest.raises(FileNotFoundError, match="scripts/search.py"):
        _Searched(tmp_path / "missing.json")(gym.make("AUVAttitude-v0"), None)


def test_committed_searches_share_the_objective_and_the_common_tuning_episodes():
    """Every committed search (the MRAC's and each RL agent's) states the same objective and
    ran on the tuning episodes every controller is tuned on (an adaptive agent adds its own
    randomised ones); no episode of any of them is a test episode."""
    from auv_bench.controllers import search_result_path
    from auv_bench.protocol import TUNING_EPISODES, purpose_of
    from auv_bench.tuning import OBJECTIVE

    folder = search_result_path("mrac").parent
    reports = {f.stem: json.loads(f.read_text()) for f in sorted(folder.glob("*.json"))}
    assert {"mrac", "ppo", "sac"} <= set(reports)
    common = TUNING_EPISODES.as_dict()
    for target, report in reports.items():
        assert report["target"] == target and report["objective"] == OBJECTIVE, target
        episodes = report["trial_settings"]["episodes"]
        assert episodes[: len(common)] == common, target
        seeds = [s for entry in episodes for s in entry["seeds"]]
        assert seeds and {purpose_of(s) for s in seeds} == {"tuning"}, target
        # a trial cut by a run's stop (resumed afresh) is listed but not counted as finished
        finished = [t for t in report["trials"] if t.get("status") != "cut by the stop"]
        assert report["trials_finished"] == len(finished) > 0, target
        assert report["best"]["score"] == max(t["score"] for t in finished), target


def test_the_search_curve_marks_the_files_setting_not_the_first_trial_to_finish(
    monkeypatch, tmp_path
):
    """Under ASHA the first trial to finish is often an early stop; the dashed reference line of
    the committed RMA search's curve is its file's setting (the first trial to start)."""
    from auv_bench import figures

    report = json.loads((ROOT / "results" / "search" / "ppo_rma.json").read_text())
    file_score = report["first_points_scores"][0]["score"]
    assert report["curve"][0]["score"] != file_score  # it did not finish first
    drawn = []
    monkeypatch.setattr(figures, "_save", lambda fig, path: drawn.append(fig))
    assert figures.search_curve_figure(report, tmp_path / "curve.png")
    lines = [
        line
        for ax in drawn[0].axes
        for line in ax.get_lines()
        if line.get_label() == "the file's setting (the first trial)"
    ]
    assert len(lines) == 2 and all(list(line.get_ydata()) == [file_score] * 2 for line in lines)


def test_redraw_of_the_committed_mrac_search_says_its_order_was_not_recorded(tmp_path, capsys):
    """The committed MRAC report lists its trials by score only: --redraw rewrites its .md
    (unchanged but for that sentence) and draws no curve."""
    committed = ROOT / "auv_bench" / "data" / "search"
    shutil.copy(committed / "mrac.json", tmp_path / "mrac.json")
    assert search.main(["--redraw", str(tmp_path / "mrac.json")]) == 0
    assert "does not record the order of its trials" in capsys.readouterr().out
    assert not (tmp_path / "mrac_curve.png").exists()
    text = (tmp_path / "mrac.md").read_text()
    assert "Best-so-far curve: not available." in text
    assert text == (committed / "mrac.md").read_text()


@pytest.mark.slow
def test_ppo_search_reports_during_training_under_asha_and_stops_on_the_rule(local_ray, tmp_path):
    """Tiny trials (2 envs, 1536 steps, a report every 256, rungs 512 and 1536): every trial
    reports several times; the second trial goes on past the 512-step rung exactly when its
    score there is not below the first trial's (ASHA reads the timesteps); the plateau rule
    (window 1, any gain counts as none) ends the search after two finished trials of four; the
    best setting's yml trains in train_rl as the trial did."""
    pytest.importorskip("stable_baselines3")
    argv = ["--target", "ppo", "--trials", "4", "--time-budget-s", "0", "--out", str(tmp_path)]
    argv += ["--timesteps", "1536", "--grace-steps", "512", "--report-every", "256"]
    argv += ["--n-envs", "2", "--tuning-duration-s", "15", "--concurrent", "1"]
    argv += ["--plateau-trials", "1", "--plateau-delta", "10"]
    assert search.main(argv) == 0
    report = json.loads((tmp_path / "ppo.json").read_text())
    assert set(report["space"]) == set(search.PPO_SPACE)
    assert report["scheduler"]["rungs"] == [512] and report["scheduler"]["max_t"] == 1536
    assert report["trials_finished"] == 2 and report["stopping_rule"]["stopped_by"].startswith(
        "plateau"
    )
    first, second = sorted(
        (t for t in report["trials"] if t["finish_order"]), key=lambda t: t["finish_order"]
    )
    assert first["config"] == search.ppo_point(load_hyperparams(PPO_YML))  # the file's setting
    assert first["status"] == search.FULL and first["timesteps"] >= 1536
    for trial in (first, second):
        steps = [r["timesteps"] for r in trial["curve"]]
        assert len(steps) >= 2 and steps == sorted(set(steps)) and steps[0] >= 256
        assert trial["score"] == trial["curve"][-1]["score"] and trial["timesteps"] == steps[-1]
        assert all(math.isfinite(r["score"]) for r in trial["curve"]) and trial["cpu_s"] > 0

    def at_rung(trial):
        return next(r["score"] for r in trial["curve"] if r["timesteps"] >= 512)

    behind = at_rung(second) < at_rung(first)
    assert (second["status"] == search.ASHA_STOPPED) == behind
    assert (second["timesteps"] < 1536) == behind
    assert report["best"]["score"] == max(first["score"], second["score"])
    assert [r["trial_id"] for r in report["curve"]] == [first["trial_id"], second["trial_id"]]
    assert report["curve"][1]["cumulative_trial_cpu_s"] == pytest.approx(
        first["cpu_s"] + second["cpu_s"], abs=0.2
    )
    assert "Stopping rule: stop when" in (tmp_path / "ppo.md").read_text()
    assert (tmp_path / "ppo_curve.png").stat().st_size > 0

    args = train_rl.parse_args(
        ["--train", "--agent", "ppo_searched", "--hyperparams", str(tmp_path)]
    )
    trained = zoo_to_sb3(
        load_hyperparams(train_rl.settings_of(args, "ppo_searched", 0)["hyperparams"])
    )
    best_entry = search.ppo_entry(load_hyperparams(PPO_YML), report["best"]["config"], 2, 1536)
    assert trained == zoo_to_sb3(best_entry) == zoo_to_sb3(report["best"]["hyperparams"])
    assert str(ROOT) not in (tmp_path / "ppo.json").read_text()  # no local paths

    # resumed: the rungs start with the earlier trials' scores at the 512-step rung
    resume = [a for a in argv if a not in ("--trials", "4")] + ["--trials", "1"]
    resume[resume.index("--out") + 1] = str(tmp_path / "resumed")
    assert search.main([*resume, "--resume", str(tmp_path / "ppo.json")]) == 0
    resumed = json.loads((tmp_path / "resumed" / "ppo.json").read_text())
    reached = [t for t in report["trials"] if any(r["timesteps"] >= 512 for r in t["curve"])]
    assert resumed["scheduler"]["earlier_rung_entries"] == len(reached) >= 2


def test_sac_search_trains_sac_and_writes_its_own_yml(local_ray, tmp_path):
    """Two tiny SAC trials under ASHA (2 envs, 600 steps, a report every 200): they train SAC
    (the report's hyperparams are SAC's), report during training, and the best setting's yml
    trains in train_rl as SAC."""
    pytest.importorskip("stable_baselines3")
    argv = ["--target", "sac", "--trials", "2", "--time-budget-s", "0", "--out", str(tmp_path)]
    argv += ["--timesteps", "600", "--grace-steps", "200", "--report-every", "200"]
    argv += ["--n-envs", "2", "--tuning-duration-s", "10", "--concurrent", "1"]
    # a tiny buffer start, so that 600 steps train at all
    base = load_hyperparams(SAC_YML)
    (tmp_path / "sac.yml").write_text(
        SAC_YML.read_text().replace("learning_starts: 10000", "learning_starts: 100")
    )
    argv += ["--hyperparams", str(tmp_path / "sac.yml")]
    assert search.main(argv) == 0
    report = json.loads((tmp_path / "sac.json").read_text())
    assert report["target"] == "sac" and set(report["space"]) == set(search.SAC_SPACE)
    assert report["trials_finished"] == 2
    first = next(t for t in report["trials"] if t["finish_order"] == 1)
    assert first["config"] == search.rl_point("sac", base)
    assert len(first["curve"]) >= 2 and all(math.isfinite(r["score"]) for r in first["curve"])
    assert report["best"]["hyperparams"]["learning_starts"] == 100
    assert "tau" in report["best"]["hyperparams"] and "n_steps" not in report["best"]["hyperparams"]
    text = (tmp_path / "sac_searched.yml").read_text()
    assert text.startswith("# SAC for AUVAttitude-v0") and "--agent sac_searched" in text
    args = train_rl.parse_args(
        ["--train", "--agent", "sac_searched", "--hyperparams", str(tmp_path)]
    )
    assert train_rl.algo_of("sac_searched") == "sac"
    trained = zoo_to_sb3(
        load_hyperparams(train_rl.settings_of(args, "sac_searched", 0)["hyperparams"])
    )
    assert trained == zoo_to_sb3(report["best"]["hyperparams"])


def _asha_pair():
    from ray.tune.schedulers import ASHAScheduler

    kwargs = {"time_attr": "timesteps", "metric": "score", "mode": "max", "max_t": 900}
    ray_asha = ASHAScheduler(**kwargs, grace_period=100, reduction_factor=3)
    return ray_asha, search.asha_scheduler(**kwargs, rungs=[100, 300], reduction_factor=3)


def test_asha_decides_as_ray_tunes_and_a_resume_compares_with_the_earlier_trials():
    """The search's ASHA makes Ray Tune's ASHAScheduler decisions on 14 interleaved trials of
    random curves (reports every 50 steps, rungs 100 and 300, max 900); entered into a fresh
    scheduler, the earlier trials' curves fill its rungs as the first run had them, so that a
    new trial behind them at a rung is stopped, where an empty scheduler lets it go on."""
    pytest.importorskip("ray.tune")
    from types import SimpleNamespace

    import numpy as np

    ray_asha, mine = _asha_pair()
    rng = np.random.default_rng(7)
    trials = [SimpleNamespace(trial_id=f"t{i}") for i in range(14)]
    curves = {t.trial_id: np.cumsum(rng.normal(0.1, 1.0, 18)) for t in trials}
    for trial in trials:
        ray_asha.on_trial_add(None, trial)
    running, decisions, reports = list(trials), [], {t.trial_id: [] for t in trials}
    for _ in range(18):
        for trial in list(running):
            if rng.random() < 0.3:  # the trials run at different speeds
                continue
            k = len(reports[trial.trial_id])
            result = {"timesteps": 50 * (k + 1), "score": float(curves[trial.trial_id][k])}
            reports[trial.trial_id].append(result)
            theirs = ray_asha.on_trial_result(None, trial, dict(result))
            ours = mine.on_trial_result(None, trial, dict(result))
            decisions.append((theirs, ours))
            if ours == "STOP":
                running.remove(trial)
    assert all(theirs == ours for theirs, ours in decisions)
    stops = [ours for _, ours in decisions].count("STOP")
    assert 0 < stops < len(decisions) and any(len(r) > 6 for r in reports.values())

    _, resumed = _asha_pair()
    earlier = [{"trial_id": tid, "curve": r} for tid, r in reports.items()]
    entries = resumed.record_earlier(earlier)
    assert entries == sum(map(len, mine.rungs.values())) > 0
    for milestone, recorded in mine.rungs.items():
        assert resumed.rungs[milestone] == {f"earlier-{k}": v for k, v in recorded.items()}
    _, empty = _asha_pair()
    lowest = min(resumed.rungs[100.0].values())
    new = SimpleNamespace(trial_id="new")
    for scheduler, decision in ((resumed, "STOP"), (empty, "CONTINUE")):
        for t in (50, 100):
            action = scheduler.on_trial_result(None, new, {"timesteps": t, "score": lowest - 1})
        assert action == decision
    with pytest.raises(ValueError, match="mode must be 'max' or 'min', got 'best'"):
        search.asha_scheduler(
            time_attr="t", metric="s", mode="best", max_t=9, rungs=[3], reduction_factor=3
        )


def test_a_resumed_search_continues_the_same_trials_rule_and_curve(local_ray, tmp_path, capsys):
    """--resume: the earlier report's finished trials are not run again; they count for the
    stopping rule (a window of 2 over 2 earlier + 1 new trials), the curve keeps their order,
    and the report lists both runs; an earlier re-scoring is dropped, and said so; a report of
    another target or objective is refused."""
    first = tmp_path / "first"
    argv = ["--trials", "2", "--time-budget-s", "0", "--tuning-duration-s", "10"]
    assert search.main([*argv, "--out", str(first)]) == 0
    earlier = json.loads((first / "mrac.json").read_text())
    # as if re-scored: the new trials may change the finalists, so the selection is not kept
    (first / "mrac.json").write_text(json.dumps({**earlier, "rescoring": {"finalists": []}}))
    second = tmp_path / "second"
    resume = ["--trials", "1", "--time-budget-s", "0", "--tuning-duration-s", "10"]
    resume += ["--resume", str(first / "mrac.json"), "--out", str(second)]
    resume += ["--plateau-trials", "2", "--plateau-delta", "0"]
    capsys.readouterr()
    assert search.main(resume) == 0
    assert "its re-scoring is not carried over" in capsys.readouterr().err
    report = json.loads((second / "mrac.json").read_text())
    assert "rescoring" not in report
    assert report["trials_finished"] == 3 and report["trials_started"] == 3
    old = {t["trial_id"]: t for t in earlier["trials"]}
    by_order = sorted(report["trials"], key=lambda t: t["finish_order"])
    for trial in by_order[:2]:
        assert trial["earlier_run"] and trial["score"] == old[trial["trial_id"]]["score"]
        assert trial["config"] == old[trial["trial_id"]]["config"]
    new = by_order[2]
    assert "earlier_run" not in new and new["trial_id"] not in old
    assert new["config"] not in [t["config"] for t in earlier["trials"]]  # sampled, not re-run
    assert report["sampler"].endswith(f"seed {0 + len(earlier['trials'])}")  # a new sequence
    assert [r["trial_id"] for r in report["curve"]][:2] == [r["trial_id"] for r in earlier["curve"]]
    assert report["curve"][-1]["best_score"] == max(t["score"] for t in report["trials"])
    assert [r["trials_started"] for r in report["runs"]] == [2, 1]
    assert report["wall_time_s"] == pytest.approx(
        earlier["wall_time_s"] + report["runs"][1]["wall_time_s"], abs=0.2
    )
    assert report["trial_cpu_s"] >= earlier["trial_cpu_s"]
    # the stopping rule of a resumed run starts from the earlier finished trials
    rule = search.StoppingRule(2, 0.0, None)
    records = search.TrialRecords(rule, None)
    records.preload(earlier)
    assert rule.scores == [r["score"] for r in earlier["curve"]] and not rule.should_stop()
    for trial_id in ("new1", "new2"):  # two that gain nothing: the window of 2 has no gain
        records.result(trial_id, new["config"], {"score": min(rule.scores) - 1.0})
        records.complete(trial_id)
    assert rule.should_stop() and rule.reason.startswith("plateau")
    assert [r["trial_id"] for r in records.curve()][:2] == [r["trial_id"] for r in earlier["curve"]]

    other = json.loads((first / "mrac.json").read_text())
    other["objective"] = "something else"
    (tmp_path / "other.json").write_text(json.dumps(other))
    args = search.parse_args(["--resume", str(tmp_path / "other.json")])
    with pytest.raises(ValueError, match="its objective is 'something else'"):
        search.resumable(args, search.trial_settings(args))
    # the same keys over other ranges are another search too
    other = json.loads((first / "mrac.json").read_text())
    name = next(iter(other["space"]))
    other["space"][name]["arguments"] = [0.0, 1e9]
    (tmp_path / "other.json").write_text(json.dumps(other))
    with pytest.raises(ValueError, match="its space is"):
        search.resumable(args, search.trial_settings(args))
    with pytest.raises(SystemExit):
        search.parse_args(["--resume", str(tmp_path / "missing.json")])


def test_searched_rate_step_never_outruns_the_benchmark_servo():
    """Every RL search space keeps the rate-command step within what the benchmark's servo
    passes unclipped: a fin is driven by two virtual channels, each moving by at most
    max_step x the fin limit per control period, so 2 x max_step x 20 deg / 0.1 s <= 40 deg/s.
    The agents train without the servo, so a faster step would be clipped only in the test."""
    from auv_bench.protocol import FIN_RATE_LIMIT_DPS
    from auv_env.config import EnvConfig
    from auv_env.dynamics.params import vehicle_params

    fin_limit_deg, dt = vehicle_params().fin_limit_deg, EnvConfig().control_dt
    for target, space in search.SPACES.items():
        if "max_step" not in space:
            continue
        kind, (low, high), _ = space["max_step"]
        assert kind == "uniform" and 0 < low < high, target
        assert 2 * high * fin_limit_deg / dt <= FIN_RATE_LIMIT_DPS + 1e-9, target


@pytest.mark.slow
def test_rescoring_trains_the_finalists_on_more_seeds_and_selects_by_their_mean(
    local_ray, tmp_path, capsys
):
    """--rescore: the best full-budget trials of a tiny PPO search (2 trials, no rung, so both
    train to the full budget) are trained again on another seed; the search's own seed
    reproduces a trial's score exactly (the re-scoring trains as a trial does), the report
    selects the finalist with the best mean over both seeds, its yml trains that setting, and
    the .md and the benchmark's budget line show the re-scoring."""
    pytest.importorskip("stable_baselines3")
    from auv_bench.report import _search_budget

    argv = ["--target", "ppo", "--trials", "2", "--time-budget-s", "0", "--out", str(tmp_path)]
    argv += ["--timesteps", "512", "--grace-steps", "512", "--report-every", "256"]
    argv += ["--n-envs", "2", "--tuning-duration-s", "10", "--concurrent", "1"]
    assert search.main(argv) == 0
    report = json.loads((tmp_path / "ppo.json").read_text())
    assert [t["status"] for t in report["trials"]] == [search.FULL, search.FULL]
    first = report["trials"][0]  # the best trial
    again = search.rescore_trial(first["config"], "ppo", report["trial_settings"])
    assert again["score"] == first["score"] and again["timesteps"] == first["timesteps"]

    with pytest.raises(ValueError, match=r"seed 0 is the search's own"):
        search.rescore(report, 2, [0, 1], None)
    mrac = json.loads((ROOT / "auv_bench" / "data" / "search" / "mrac.json").read_text())
    with pytest.raises(ValueError, match="the report's target is 'mrac'"):
        search.rescore(mrac, 2, [1], None)

    rescore = ["--rescore", str(tmp_path / "ppo.json"), "--rescore-top", "2"]
    assert search.main([*rescore, "--rescore-seeds", "1", "--concurrent", "1"]) == 0
    assert "selected" in capsys.readouterr().out
    out = json.loads((tmp_path / "ppo.json").read_text())  # rewritten beside its search
    block = out["rescoring"]
    assert block["seeds"] == [0, 1] and block["top"] == 2 and len(block["finalists"]) == 2
    for row in block["finalists"]:
        trial = next(t for t in report["trials"] if t["trial_id"] == row["trial_id"])
        assert row["seed_scores"]["0"] == trial["score"] and row["config"] == trial["config"]
        assert math.isfinite(row["seed_scores"]["1"]) and row["cpu_s"] > 0
        assert row["mean_score"] == pytest.approx(np.mean(list(row["seed_scores"].values())))
        assert row["min_score"] == min(row["seed_scores"].values())
        assert row["runs"]["1"]["timesteps"] >= 512  # the full budget
    # another seed trains another policy
    assert any(r["seed_scores"]["1"] != r["seed_scores"]["0"] for r in block["finalists"])
    chosen = max(block["finalists"], key=lambda r: r["mean_score"])
    assert block["selected"] == out["best"]["trial_id"] == chosen["trial_id"]
    assert out["best"]["mean_score"] == chosen["mean_score"]
    assert block["search_best"] == {"trial_id": first["trial_id"], "score": first["score"]}
    assert out["trials"] == report["trials"]  # the search itself is unchanged
    trained = zoo_to_sb3(load_hyperparams(tmp_path / search.best_yml("ppo")))
    assert trained == zoo_to_sb3(
        search.ppo_entry(load_hyperparams(PPO_YML), chosen["config"], 2, 512)
    )
    yml = (tmp_path / search.best_yml("ppo")).read_text()
    assert "Selected by re-scoring" in yml
    assert f"--hyperparams {tmp_path} --seeds" in yml  # trains from where it was written
    assert f"Selected: {chosen['trial_id']}" in (tmp_path / "ppo.md").read_text()
    assert "then its best 2 re-scored on 1 more training seeds" in _search_budget(out)

    for bad, message in [
        (["--rescore-top", "0"], "--rescore-top must be an integer >= 1, got 0"),
        (["--rescore-seeds", "1", "1"], "--rescore-seeds must be distinct integers >= 0"),
        (["--resume", str(tmp_path / "ppo.json")], "--rescore runs no search"),
    ]:
        with pytest.raises(SystemExit):
            search.parse_args([*rescore, *bad])
        assert message in capsys.readouterr().err
