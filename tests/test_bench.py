"""The benchmark protocol (auv_bench): seed ranges, suite, score, runner and bring-your-own."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import auv_env  # noqa: F401
from auv_bench import protocol
from auv_bench.controllers import ControllerSpec, from_factory, load_factory, reference_specs
from auv_bench.protocol import (
    SEED_RANGES,
    SUITE,
    TEST_SCENARIOS,
    TUNING_EPISODES,
    normalised_score,
    require_purpose,
)

ROOT = Path(__file__).resolve().parent.parent


# ------------------------------------------------------------------ seed ranges
def test_seed_ranges_are_disjoint_and_the_check_catches_an_overlap():
    spans = sorted(SEED_RANGES.values())
    for (a0, a1), (b0, b1) in zip(spans, spans[1:], strict=False):
        assert a0 < a1 <= b0 < b1
    with pytest.raises(ValueError, match="overlap"):
        protocol._check_disjoint({"a": (0, 10), "b": (5, 20)})


def test_every_declared_episode_lies_in_its_purpose():
    for scen in SUITE.values():
        seeds = protocol.episode_seeds(scen)
        assert all(protocol.purpose_of(s) == "test" for s in seeds)
        assert len(seeds) == scen.episodes
    for _, seeds, _ in TUNING_EPISODES.entries:
        assert all(protocol.purpose_of(s) == "tuning" for s in seeds)


def test_adaptive_agents_tune_on_their_distribution_and_the_common_episodes():
    """An RL agent trained on randomised buoyancy or hydrodynamics is searched and selected on
    the common tuning episodes plus as many of its distribution, from seeds of their own; its
    tuning-only scenarios are not test scenarios and its seeds overlap no other episode."""
    adaptive = protocol.ADAPTIVE_TUNING_EPISODES
    assert adaptive.entries[: len(TUNING_EPISODES.entries)] == TUNING_EPISODES.entries
    own = adaptive.entries[len(TUNING_EPISODES.entries) :]
    assert {s for s, _, _ in own} == set(protocol.TUNING_SCENARIOS)
    assert not set(protocol.TUNING_SCENARIOS) & set(SUITE)
    seeds = [seed for _, group, _ in adaptive.entries for seed in group]
    assert len(seeds) == len(set(seeds)) and all(protocol.purpose_of(s) == "tuning" for s in seeds)
    for name in protocol.TUNING_SCENARIOS:
        kwargs = protocol.scenario_named(name).env_kwargs
        assert kwargs["hydro_perturbation"] == 0.3 and kwargs["scenario"].endswith("2pct")
    assert protocol.tuning_episodes_for({"scenario": "random-2pct"}) is adaptive
    assert protocol.tuning_episodes_for({"hydro_perturbation": 0.3}) is adaptive
    assert protocol.tuning_episodes_for({}) is TUNING_EPISODES
    assert protocol.tuning_episodes_for(None) is TUNING_EPISODES
    with pytest.raises(ValueError, match="scenario 'nope' is not one of the suite's"):
        protocol.scenario_named("nope")


def test_a_search_or_selection_refuses_test_seeds():
    test_seed = SEED_RANGES["test"][0]
    with pytest.raises(ValueError, match=rf"seed {test_seed} is not a tuning seed.*'test'"):
        require_purpose([30_000, test_seed], "tuning", "search episodes")
    with pytest.raises(ValueError, match="not an integer"):
        require_purpose([True], "tuning")
    with pytest.raises(ValueError, match="purpose"):
        require_purpose([1], "testing")
    with pytest.raises(ValueError, match="is not a tuning seed"):
        protocol.TuningEpisodes(entries=(("random", (SEED_RANGES["test"][0],), {}),))


def test_suite_replicates_every_test_scenario_and_keeps_the_paper_rows_apart():
    assert set(protocol.REPRODUCTION_SCENARIOS) == {"paper-exp1", "paper-exp2"}
    for name in TEST_SCENARIOS:
        assert SUITE[name].episodes >= (50 if name == "random" else 20), name
    for name in protocol.REPRODUCTION_SCENARIOS:
        assert SUITE[name].episodes == 1


# ------------------------------------------------------------------ score
def test_score_is_zero_at_the_reference_and_one_at_the_upper_bound():
    upper = protocol.reward_upper_bound_per_step()
    assert upper == pytest.approx(1.0)
    assert normalised_score(500.0, 500.0, 2000) == 0.0
    assert normalised_score(2000.0, 500.0, 2000) == 1.0
    assert normalised_score(1250.0, 500.0, 2000) == pytest.approx(0.5)
    assert normalised_score(-100.0, 500.0, 2000) < 0
    with pytest.raises(ValueError, match="episode_return"):
        normalised_score(float("nan"), 500.0, 2000)
    with pytest.raises(ValueError, match="upper bound"):
        normalised_score(10.0, 2000.0, 2000)


def test_add_scores_needs_a_fixed_gain_row_of_the_same_episode():
    from auv_bench.report import add_scores

    rows = [{"scenario": "random", "controller": "mine", "seed": 7, "episode_return": 1.0,
             "full_steps": 2000}]  # fmt: skip
    with pytest.raises(ValueError, match="no fixed-gain return for scenario 'random', seed 7"):
        add_scores(rows)
    ref = [{"scenario": "random", "controller": "fixed-gain", "seed": 7, "episode_return": 0.0}]
    add_scores(rows, ref)
    assert rows[0]["score"] == pytest.approx(1.0 / 2000.0)


# ------------------------------------------------------------------ runner
def test_batched_runner_gives_the_single_env_episodes():
    """The runner steps a scenario's episodes as one batch; each row equals the single env's
    run of that episode through auv_bench.evaluation.run_episode (the same metrics)."""
    from auv_bench.evaluation import episode_metrics, run_episode
    from auv_bench.runner import reference_matrices, run_episodes

    spec = reference_specs(["classic-mrac"])[0]
    seeds = [SEED_RANGES["test"][0], SEED_RANGES["test"][0] + 1]
    options = {"duration_s": 30.0}
    rows, _ = run_episodes(spec, None, "random", seeds, options)
    env = gym.make("AUVAttitude-v0", **SUITE["random"].env_kwargs_with_servo())
    policy = spec.build(env, None)
    for row, seed in zip(rows, seeds, strict=True):
        single = episode_metrics(run_episode(env, policy, seed, options), *reference_matrices())
        for key, value in single.items():
            if key == "compute_us_per_step":
                continue
            assert row[key] == value or (math.isnan(row[key]) and math.isnan(value)), key
    assert rows[0]["episode_return"] != rows[1]["episode_return"]


def test_a_terminated_episode_is_kept_and_counted():
    """A controller that drives the vehicle out of its envelope: the episode ends, its row says
    terminated, and its score is measured against the whole episode."""
    from auv_bench.report import add_scores
    from auv_bench.runner import run_episodes

    class FullDive:
        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            action = np.zeros((np.atleast_2d(obs).shape[0], 3), np.float32)
            action[:, 1] = -1.0  # elevator at its limit: the pitch leaves the envelope
            action[:, 0] = 1.0
            return action, state

    seeds = [SEED_RANGES["test"][0]]
    rows, _ = run_episodes(ControllerSpec("dive", lambda env, run: FullDive()), None, "random",
                           seeds, {"duration_s": 200.0})  # fmt: skip
    fixed, _ = run_episodes(reference_specs(["fixed-gain"])[0], None, "random", seeds,
                            {"duration_s": 200.0})  # fmt: skip
    assert rows[0]["terminated"] == 1.0 and rows[0]["steps"] < rows[0]["full_steps"] == 2000
    add_scores(rows, fixed)
    assert rows[0]["score"] < 0


# ------------------------------------------------------------------ bring your own controller
class _Hold:
    """A user's controller defined here: the ideal fixed gains (the score's own 0)."""

    def __init__(self, env):
        import controllers

        self.inner = controllers.FixedGain.from_env(env)

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return self.inner.predict(obs, state, episode_start, deterministic)


def _reference_available(quick: bool) -> bool:
    from auv_bench.api import reference_dir

    return (reference_dir(quick) / "metrics.csv").is_file()


@pytest.mark.slow
def test_a_users_controller_runs_beside_the_committed_reference_rows():
    from auv_bench import evaluate

    if not _reference_available(quick=True):
        pytest.skip("no committed quick reference")
    result = evaluate(_Hold, name="my-fixed-gain", quick=True, scenarios=["random"],
                      progress=False, n_boot=200)  # fmt: skip
    mine = [r for r in result.rows if r["controller"] == "my-fixed-gain"]
    assert len(mine) == SUITE["random"].quick_episodes
    # the same controller as the reference's 0: it reproduces the committed returns
    for row in mine:
        assert row["score"] == pytest.approx(0.0, abs=1e-6)
    names = {r["controller"] for r in result.rows}
    assert {"fixed-gain", "rkhs-mrac (defaults)", "ppo"} <= names  # read, not re-run
    assert "my-fixed-gain" in result.summary["per_scenario"]["random"]


def test_factories_are_loaded_and_checked():
    spec = from_factory("examples.pd_controller:make_policy", name="pd")
    assert spec.name == "pd" and spec.runs == (None,)
    env = gym.make("AUVAttitude-v0")
    action, _ = spec.build(env, None).predict(np.zeros((2, 18), np.float32))
    assert action.shape == (2, 3)
    for bad, match in (("nocolon", "MODULE:FACTORY"), ("no_such_module_x:f", "cannot import"),
                       ("examples.pd_controller:nope", "no attribute")):  # fmt: skip
        with pytest.raises(ValueError, match=match):
            load_factory(bad)
    with pytest.raises(ValueError, match="reference controller"):
        from_factory(_Hold, name="fixed-gain")
    with pytest.raises(TypeError, match="no predict"):
        from_factory(lambda env: object()).build(env, None)
    with pytest.raises(ValueError, match="factory\\(env, run\\)"):
        from_factory(_Hold, runs=[0, 1])


@pytest.mark.slow
def test_auv_bench_command_with_a_policy_from_the_current_folder(tmp_path):
    if not _reference_available(quick=True):
        pytest.skip("no committed quick reference")
    (tmp_path / "my_ctrl.py").write_text((ROOT / "examples" / "pd_controller.py").read_text())
    proc = subprocess.run(
        [sys.executable, "-m", "auv_bench", "--quick", "--policy", "pd=my_ctrl:make_policy",
         "--scenarios", "random", "paper-exp1", "--out", "out", "--no-progress", "--n-boot", "200"],
        cwd=tmp_path, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "| pd |" in proc.stdout
    table = (tmp_path / "out" / "table.md").read_text()
    from auv_bench.api import reference_dir
    from auv_bench.report import read_rows

    rows = read_rows(reference_dir(True) / "metrics.csv")
    ppo_seeds = {r["training_seed"] for r in rows if r["controller"] == "ppo"}
    assert "| metric | " in table and "pd" in table and f"ppo ({len(ppo_seeds)} seeds)" in table
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["run"]["controllers_run"] == ["pd"]


# ------------------------------------------------------------------ the committed results
def test_committed_results_replicate_every_test_scenario():
    from auv_bench.api import reference_dir
    from auv_bench.report import read_rows

    path = reference_dir() / "metrics.csv"
    if not path.is_file():
        pytest.skip("no committed reference results")
    rows = read_rows(path)
    for scen in TEST_SCENARIOS:
        for ctrl in {r["controller"] for r in rows}:
            mine = [r for r in rows if r["scenario"] == scen and r["controller"] == ctrl]
            runs = {r["training_seed"] for r in mine}
            assert len(mine) == SUITE[scen].episodes * len(runs), (scen, ctrl)
            returns = [r["episode_return"] for r in mine if r["training_seed"] == min(runs)]
            assert len(set(returns)) == len(returns), (scen, ctrl)  # episodes differ


def test_search_budget_names_the_episodes_each_search_ran_on():
    """The budgets table says what each search was scored on: the common tuning episodes, and
    for an agent searched on its randomised distribution too, how many of those it added."""
    from auv_bench import report
    from auv_bench.protocol import ADAPTIVE_TUNING_EPISODES, TUNING_EPISODES

    base = {"trials_finished": 3, "trials_requested": 3, "trial_cpu_s": 7200.0,
            "wall_time_s": 3600.0, "cluster_cpus": 2, "stopping_rule": {"stopped_by": "plateau: x"}}  # fmt: skip
    common = {**base, "trial_settings": {"episodes": TUNING_EPISODES.as_dict()}}
    text = report._search_budget(common)
    assert text == (
        "3 search trials on the tuning episodes, 2.00 CPU-h (60 min on 2 CPUs), "
        "stopped by its plateau"
    )
    adaptive = {**base, "trial_settings": {"episodes": ADAPTIVE_TUNING_EPISODES.as_dict()}}
    extra = sum(len(s) for _, s, _ in ADAPTIVE_TUNING_EPISODES.entries) - sum(
        len(s) for _, s, _ in TUNING_EPISODES.entries
    )
    assert extra > 0
    assert report._search_budget(adaptive).startswith(
        f"3 search trials on the tuning episodes and {extra} of its randomised distribution, "
    )
    # runs on different numbers of CPUs (a search resumed on more of them) say so
    runs = [{"concurrent": 1, "wall_time_s": 2700.0}, {"concurrent": 2, "wall_time_s": 900.0}]
    assert "(60 min on 1-2 CPUs, 2 runs)" in report._search_budget({**common, "runs": runs})
    same = [{**r, "concurrent": 2} for r in runs]
    assert "(60 min on 2 CPUs, 2 runs)" in report._search_budget({**common, "runs": same})
    alone = {**common, "cluster_cpus": 1, "runs": [{"concurrent": 1, "wall_time_s": 3600.0}]}
    assert "(60 min on 1 CPU)" in report._search_budget(alone)


def test_budgets_say_when_an_agent_ships_another_searchs_setting():
    """An agent shipped with another target's searched setting (``setting_from``) says so in its
    tuning cell, and, when its own search was re-scored, compares the two on the re-scoring's
    seeds as the re-scoring scores its finalists: each seed's final tuning score."""
    from auv_bench import report
    from auv_bench.controllers import search_result_path

    def seed(k, final):
        return {"seed": k, "eval_history": [{"tuning_score": -1.0}, {"tuning_score": final}]}

    meta = {"training_seeds": [seed(0, 0.5), seed(1, 0.7), seed(2, 0.3), seed(3, -2.0)]}
    finalists = [{"mean_score": 0.40}, {"mean_score": 0.45}, {"mean_score": 0.20}]
    own = {"rescoring": {"seeds": [0, 1, 2], "finalists": finalists}}
    assert report._setting_from(meta, own) == ""  # its own search's setting: nothing to add
    meta["setting_from"] = "ppo"
    ppo = json.loads(search_result_path("ppo").read_text())["trials_finished"]
    head = f"; ships instead a setting built on ppo's searched one (its search: {ppo} trials)"
    # seeds 0-2 average 0.5 (seed 3 is not a re-scoring seed); the re-scored best is 0.45
    assert report._setting_from(meta, own) == (
        f"{head}, whose seeds 0-2 score 0.500 on average against 0.450 for the re-scored best"
    )
    assert report._setting_from(meta, None) == head  # no re-scoring: no comparison
    own["rescoring"]["seeds"] = [0, 4]  # a re-scoring seed the agent was not trained on
    assert report._setting_from(meta, own) == head
    # its own search (not re-scored) kept its file's setting, the first trial: it is both
    kept = {"first_points": [{"lr": 1e-4}], "best": {"config": {"lr": 1e-4}}}
    assert report._setting_from(meta, kept) == (
        "; its best is its file's setting, built on ppo's searched one"
    )
    kept["best"]["config"] = {"lr": 2e-4}
    assert report._setting_from(meta, kept) == head


def test_budgets_add_the_training_a_warm_started_agent_started_from():
    """A warm-started agent's training cell names the agent whose seeds it started from and
    what those seeds were trained on before, from that agent's metadata."""
    from auv_bench import report
    from auv_env.rl import agents_dir, load_metadata

    assert report._started_from({"hyperparameters": {}}) == ""
    steps = np.mean([s["timesteps"] for s in load_metadata(agents_dir() / "ppo")["training_seeds"]])
    meta = {"hyperparameters": {"warm_start": {"policy": "agents/ppo"}}}
    assert report._started_from(meta) == (
        f", each started from ppo's seed of its number (trained {steps / 1e6:.1f}M env steps "
        "before)"
    )
    gone = {"hyperparameters": {"warm_start": {"policy": "agents/no-such-agent"}}}
    assert report._started_from(gone) == ", each started from no-such-agent's seed of its number"


def test_budgets_name_the_teacher_a_distilled_agent_learned_from():
    """A distilled agent's (an RMA student's) training cell names its teacher's seed and the
    teacher's own training, itself after the seeds the teacher started from."""
    from auv_bench import report
    from auv_env.rl import agents_dir, load_metadata

    def seeds_of(name):
        return load_metadata(agents_dir() / name)["training_seeds"]

    def steps(name):
        return np.mean([s["timesteps"] for s in seeds_of(name)]) / 1e6

    def student(*taught):
        return {
            "hyperparameters": {"distill": "rma", "teacher": "agents/ppo_oracle"},
            "training_seeds": [
                {"seed": 5 + i, "distillation": {"teacher": {"seed": k}}}
                for i, k in enumerate(taught)
            ],
        }

    assert "warm_start" in load_metadata(agents_dir() / "ppo_oracle")["hyperparameters"]
    assert report._distilled_from(student(3, 3)) == (
        f", each distilled from ppo-oracle's seed 3 (trained {steps('ppo_oracle'):.1f}M env "
        f"steps after ppo's seed of its number, itself {steps('ppo'):.1f}M)"
    )
    assert report._distilled_from(student(1, 2)).startswith(
        ", each distilled from ppo-oracle's seeds (trained"
    )
    own = student(0, 1)
    for entry, k in zip(own["training_seeds"], (0, 1), strict=True):
        entry["seed"] = k  # student seed k from teacher seed k (teacher_seed: own)
    assert report._distilled_from(own).startswith(
        ", each distilled from ppo-oracle's seed of its number (trained"
    )
    gone = student(0)
    gone["hyperparameters"]["teacher"] = "agents/no-such-agent"
    assert report._distilled_from(gone) == ", each distilled from no-such-agent's seed 0"


def test_every_searched_rl_agent_shows_its_own_search_in_the_budgets(monkeypatch, tmp_path):
    """The tuning cell of every RL row whose agent has a committed search is that search's
    budget, a distilled agent (the RMA student) included; without a search a distilled
    agent's cell says that its settings were set by hand."""
    from auv_bench import report
    from auv_bench.controllers import RL_AGENTS, search_result_path

    summary = json.loads((ROOT / "results" / "summary.json").read_text(encoding="utf-8"))
    cells = {
        line.split(" | ")[0].removeprefix("| "): line.split(" | ")[1]
        for line in report.budget_table(summary)[2:-1]
    }
    searched = [
        row for row in RL_AGENTS if row in cells and search_result_path(RL_AGENTS[row]).is_file()
    ]
    assert "ppo-rma" in searched
    for row in searched:
        own = json.loads(search_result_path(RL_AGENTS[row]).read_text(encoding="utf-8"))
        assert cells[row].startswith(report._search_budget(own)), row
    from auv_bench import controllers

    found = controllers.search_result_path
    monkeypatch.setattr(
        controllers,
        "search_result_path",
        lambda target: tmp_path / "none.json" if target == "ppo_rma" else found(target),
    )
    unsearched = {
        line.split(" | ")[0].removeprefix("| "): line.split(" | ")[1]
        for line in report.budget_table(summary)[2:-1]
    }
    assert unsearched["ppo-rma"] == "none: a distillation, its settings set by hand (not searched)"
    assert unsearched["ppo-oracle"] == cells["ppo-oracle"]


def test_the_budgets_table_needs_no_torch():
    """The main job runs without torch (it is an extra): the budgets table, warm-started and
    setting_from agents included, is built with ``import torch`` failing."""
    code = (
        "import importlib.abc, json, sys\n"
        "class Block(importlib.abc.MetaPathFinder):\n"
        "    def find_spec(self, name, path, target=None):\n"
        "        if name.split('.')[0] == 'torch':\n"
        "            raise ImportError('torch is not installed here')\n"
        "sys.meta_path.insert(0, Block())\n"
        "from auv_bench import report\n"
        "summary = json.load(open(sys.argv[1], encoding='utf-8'))\n"
        "lines = report.budget_table(summary)\n"
        "assert any('started from' in line for line in lines), lines\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code, str(ROOT / "results" / "summary.json")],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 0, done.stderr


def test_readme_block_is_the_generated_headline(tmp_path):
    """``auv-bench --readme`` splices the headline (the aggregate table over the test scenarios
    with its caption) and the budgets table into the README, and ``table.md`` keeps every
    table: the committed README's block is the headline and budgets of the committed results,
    and the command puts those of its own run into a README's block, leaving the text around it
    as it was."""
    from auv_bench import report
    from auv_bench.api import main

    def block(text: str) -> str:
        return text.split(report.README_START, 1)[1].split(report.README_END, 1)[0].strip()

    summary = json.loads((ROOT / "results" / "summary.json").read_text(encoding="utf-8"))
    head = "\n".join(report.headline(summary)).strip()
    assert head.startswith("**All test scenarios**") and "| rkhs-mrac (paper) |" in head
    spent = "\n".join(report.budgets(summary)).strip()
    assert spent.startswith("**Budgets**") and "| ppo |" in spent
    assert block((ROOT / "README.md").read_text(encoding="utf-8")) == f"{head}\n\n{spent}"
    table = (ROOT / "results" / "table.md").read_text(encoding="utf-8")
    assert head in table and "**Probability of improvement**" in table and "**paper-exp2**" in table

    readme = tmp_path / "README.md"
    readme.write_text(f"intro\n\n{report.README_START}\nold\n{report.README_END}\n\noutro\n")
    out = tmp_path / "out"
    rows = ROOT / "results" / "metrics.csv"
    assert main(["--from-rows", str(rows), "--out", str(out), "--readme", str(readme),
                 "--n-boot", "50"]) == 0  # fmt: skip
    again = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    text = readme.read_text(encoding="utf-8")
    expected = "\n".join(report.headline(again)).strip() + "\n\n"
    expected += "\n".join(report.budgets(again)).strip()
    assert block(text) == expected
    assert text.startswith(f"intro\n\n{report.README_START}\n") and text.endswith("\n\noutro\n")
    assert "**Budgets**" in text and "**Budgets**" in (out / "table.md").read_text()
    assert "**paper-like**" not in text  # the per-scenario tables stay in table.md


def test_mrac_batch_matmul_is_the_same_law_to_rounding():
    """policy.batch_matmul: u(z) of the whole batch from one matrix product. Over 300 steps of
    4 envs its actions agree with the per-env (bit-for-bit) batch to 1e-9, and it changes
    nothing for one env."""
    import controllers
    from auv_env.vector_env import AUVAttitudeVectorEnv

    def actions(matmul: bool, n: int) -> np.ndarray:
        env = AUVAttitudeVectorEnv(n, scenario="random")
        policy = controllers.RKHSMRAC.from_env(gym.make("AUVAttitude-v0"), n_centers=243)
        policy.batch_matmul = matmul
        obs, _ = env.reset(seed=list(range(30_000, 30_000 + n)))
        state, out = None, []
        for _ in range(300):
            action, state = policy.predict(obs, state=state)
            out.append(action)
            obs, *_ = env.step(action)
        return np.array(out)

    exact, fast = actions(False, 4), actions(True, 4)
    assert np.max(np.abs(exact - fast)) < 1e-9
    assert np.max(np.abs(exact)) > 0.05  # the episodes do move the fins
    assert np.array_equal(actions(False, 1), actions(True, 1))
    with pytest.raises(ValueError, match="batch_matmul"):
        controllers.RKHSMRAC.from_env(gym.make("AUVAttitude-v0"), n_centers=27).batch_matmul = 1


def test_the_benchmark_sits_above_the_env_and_the_controllers():
    """auv_bench imports auv_env and controllers; neither imports auv_bench, and auv_env
    imports nothing from controllers (checked on the source, every module)."""
    import ast

    def imported(package: str) -> set[str]:
        names = set()
        for path in (ROOT / package).rglob("*.py"):
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                if isinstance(node, ast.Import):
                    names |= {a.name.split(".")[0] for a in node.names}
                elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                    names.add(node.module.split(".")[0])
        return names

    assert "auv_bench" not in imported("auv_env") | imported("controllers")
    assert "controllers" not in imported("auv_env")
    assert {"auv_env", "controllers"} <= imported("auv_bench")


def test_shipped_agents_load_by_name_from_the_package_and_from_the_checkout_path():
    from auv_env.rl import RLPolicy, agents_dir

    obs = np.zeros((2, 18), np.float32)
    by_name = RLPolicy.load("ppo").predict(obs)[0]
    assert (agents_dir() / "ppo" / "policy.json").is_file()
    assert np.array_equal(by_name, RLPolicy.load("ppo", agents_dir() / "ppo").predict(obs)[0])
    if (ROOT / "agents" / "ppo").exists():  # a checkout: agents/ links to the package data
        assert np.array_equal(
            by_name, RLPolicy.load("ppo", ROOT / "agents" / "ppo").predict(obs)[0]
        )
    with pytest.raises(ValueError, match="algo"):
        RLPolicy.load("dqn")


def test_learning_curves_draw_every_shipped_seed(tmp_path, monkeypatch):
    """The figure the full benchmark writes: one curve per agent, labelled with the number of
    training seeds whose evaluation history its metadata holds (all of them)."""
    import matplotlib.pyplot as plt

    from auv_bench import figures
    from auv_bench.controllers import RL_AGENTS
    from auv_env.rl import agents_dir, load_metadata

    saved = {}
    monkeypatch.setattr(figures, "_save", lambda fig, path: saved.update(fig=fig, path=path))
    out = tmp_path / "learning_curves.png"
    assert figures.learning_curves(agents_dir(), out, RL_AGENTS)
    labels = [t.get_text() for t in saved["fig"].axes[0].get_legend().get_texts()]
    for name, folder in RL_AGENTS.items():
        n = len(load_metadata(agents_dir() / folder)["training_seeds"])
        assert f"{name} ({n} seeds)" in labels
    plt.close(saved["fig"])
    assert not figures.learning_curves(tmp_path, out, RL_AGENTS)  # no agents there: nothing drawn


def test_a_reproduction_scenario_alone_is_summarised_without_an_aggregate():
    """The aggregate, P(X > Y) and profiles are over the test scenarios: with only a
    reproduction scenario there are none, and its own table is still made."""
    from auv_bench import report
    from auv_bench.api import reference_dir

    path = reference_dir() / "metrics.csv"
    if not path.is_file():
        pytest.skip("no committed reference results")
    rows = [r for r in report.read_rows(path) if r["scenario"] == "paper-exp1"]
    assert {r["controller"] for r in rows} >= {"fixed-gain", "ppo"}
    summary = report.summarise(rows, n_boot=20)
    assert summary["aggregate"] == {}
    assert summary["improvement"] == {}
    assert summary["profile"] == {}
    assert set(summary["per_scenario"]) == {"paper-exp1"}


def test_the_command_says_why_a_reproduction_run_has_no_aggregate(tmp_path, capsys):
    """``auv-bench`` on a reproduction scenario alone prints why there is no aggregate score
    instead of an empty table, and still writes that scenario's tables."""
    from auv_bench import report
    from auv_bench.api import main, reference_dir

    path = reference_dir() / "metrics.csv"
    if not path.is_file():
        pytest.skip("no committed reference results")
    rows = [r for r in report.read_rows(path) if r["scenario"] == "paper-exp1"]
    report.write_csv(rows, tmp_path / "rows.csv")
    out = tmp_path / "out"
    assert (
        main(["--from-rows", str(tmp_path / "rows.csv"), "--out", str(out), "--n-boot", "20"]) == 0
    )
    printed = capsys.readouterr().out
    assert "no aggregate score" in printed and "| controller | IQM" not in printed
    assert "**paper-exp1**" in (out / "table.md").read_text()
