"""The robustness sweep (``auv-bench robustness``): its cells, score, margins and command."""

from __future__ import annotations

import csv
import json
import math
import shutil

import gymnasium as gym
import numpy as np
import pytest

import auv_env  # noqa: F401
from auv_bench import robustness as rb
from auv_bench.api import main
from auv_bench.controllers import reference_specs
from auv_bench.protocol import SEED_RANGES, purpose_of

STRESS_KEYS = {"action_delay_steps", "fin_effectiveness", "stuck_fin", "current"}


def test_the_sweep_spans_at_least_six_stressors_from_none_to_beyond_failure():
    assert len(rb.STRESSORS) >= 6
    worst = {s.name: s.levels[-1] for s in rb.STRESSORS.values()}
    assert worst["delay"] >= 5 and worst["fin-effectiveness"] <= 0.2
    assert worst["buoyancy"] >= 5 and worst["model-error"] >= 0.5 and worst["noise"] >= 5
    assert worst["current-across"] >= 1 and worst["current-along"] >= 1
    for s in rb.STRESSORS.values():
        assert len(s.levels) >= 5 and s.nominal in s.levels, s.name
        assert s.env(s.nominal) == {}, f"{s.name}: the nominal level is the unstressed env"
    grid = rb.cells()
    assert grid[0].stressor == "nominal"
    assert len(grid) == 1 + sum(len(s.levels) - 1 for s in rb.STRESSORS.values())
    for cell in grid:  # every cell makes a valid env; its design env knows no stressor
        gym.make("AUVAttitude-v0", **cell.scenario.env_kwargs).reset(seed=0, options=cell.options)
        assert not STRESS_KEYS & set(cell.scenario.design_env_kwargs)
        assert "hydro_perturbation" not in cell.scenario.design_env_kwargs
    noisy = [c for c in grid if c.stressor == "noise"]
    assert all(c.scenario.design_env_kwargs["sensor_noise"] == c.level for c in noisy)
    buoyancy = {c.level: c.options["buoyancy"] for c in grid if c.stressor == "buoyancy"}
    assert buoyancy[5.0] == [[0.0, 0.0], [100.0, 0.05], [250.0, -0.05]]


def test_episodes_are_test_seeds_and_quick_draws_its_own():
    full, quick = rb.episode_seeds(), rb.episode_seeds(quick=True)
    assert len(full) == rb.EPISODES and len(quick) == rb.QUICK_EPISODES
    assert {purpose_of(s) for s in full + quick} == {"test"}
    assert not set(full) & set(quick)
    assert full[0] == SEED_RANGES["test"][0]


def _rows(means: dict[float, float], stressor: str, controller: str, fail_at=(), spread=0.01):
    """Synthetic rows: 2 runs x 8 episodes per level, scores around ``means``."""
    rng = np.random.default_rng(0)
    nominal = rb.STRESSORS[stressor].nominal
    rows = []
    for level, mean in means.items():
        for run in (0, 1):
            for k in range(8):
                rows.append(
                    {
                        "stressor": "nominal" if level == nominal else stressor,
                        "level": 0.0 if level == nominal else level,
                        "controller": controller,
                        "training_seed": run,
                        "seed": 100_000 + k,
                        "score": mean + spread * rng.standard_normal(),
                        "terminated": 1.0 if (level in fail_at and k == 3) else 0.0,
                    }
                )
    return rows


def test_margin_is_the_last_level_within_the_tolerance_with_no_failure():
    levels = rb.STRESSORS["delay"].levels  # 0, 1, 2, 3, 5, 8
    drop = rb.MARGIN_TOLERANCE
    means = dict(
        zip(levels, [0.8, 0.79, 0.8 - 0.5 * drop, 0.8 - 1.5 * drop, 0.7, 0.75], strict=True)
    )
    out = rb.margins(_rows(means, "delay", "a"), n_boot=200)["delay"]["a"]
    assert out["margin"] == 2 and not out["unbroken"]  # 3 drops too far; later levels ignored
    assert out["margin_low"] <= 2 <= out["margin_high"]
    assert [lv["level"] for lv in out["levels"]] == list(levels)
    # a terminated episode at level 1 ends the margin at the nominal level
    failed = rb.margins(_rows(means, "delay", "b", fail_at=(1,)), n_boot=200)["delay"]["b"]
    assert failed["margin"] == 0 and failed["levels"][1]["terminated"] == 2  # episode 3, both runs
    # nothing breaks: the margin is the largest level, marked as unbroken
    flat = rb.margins(_rows(dict.fromkeys(levels, 0.5), "delay", "c"), n_boot=200)
    assert flat["delay"]["c"]["margin"] == 8 and flat["delay"]["c"]["unbroken"]
    assert "≥ 8" in "\n".join(rb.margin_table(flat))


def test_margin_follows_the_severity_order_of_decreasing_and_two_sided_axes():
    eff = rb.STRESSORS["fin-effectiveness"].levels  # 1.0 (nominal) down to 0.2
    means = dict(zip(eff, [0.8, 0.8, 0.78, 0.6, 0.5, 0.4], strict=True))
    assert rb.margins(_rows(means, "fin-effectiveness", "a"), n_boot=50)["fin-effectiveness"]["a"][
        "margin"
    ] == pytest.approx(0.6)
    # buoyancy: the level below the nominal (0 %) is milder and is not part of the margin
    buoy = rb.STRESSORS["buoyancy"].levels
    means = dict(zip(buoy, [0.1, 0.8, 0.79, 0.6, 0.6, 0.6], strict=True))
    assert rb.margins(_rows(means, "buoyancy", "a"), n_boot=50)["buoyancy"]["a"]["margin"] == 2


def test_scores_use_the_fixed_gain_nominal_return_of_the_same_episode():
    rows = [
        {"stressor": "nominal", "level": 0.0, "controller": "fixed-gain", "seed": 1,
         "episode_return": 100.0, "full_steps": 1000},
        {"stressor": "delay", "level": 2.0, "controller": "fixed-gain", "seed": 1,
         "episode_return": 50.0, "full_steps": 1000},
        {"stressor": "delay", "level": 2.0, "controller": "x", "seed": 1,
         "episode_return": 550.0, "full_steps": 1000},
    ]  # fmt: skip
    rb.score_rows(rows)
    assert rows[0]["score"] == 0.0
    assert rows[1]["score"] == pytest.approx(-50.0 / 900.0)
    assert rows[2]["score"] == pytest.approx(0.5)
    with pytest.raises(ValueError, match="no nominal fixed-gain return for episode seed 2"):
        rb.score_rows([{**rows[2], "seed": 2}])


@pytest.mark.slow
def test_the_command_writes_rows_margins_tables_and_figures_and_ray_agrees(tmp_path):
    ray = pytest.importorskip("ray")
    argv = ["robustness", "--quick", "--controllers", "fixed-gain", "classic-mrac"]
    argv += ["--stressors", "stuck-fin", "--no-progress", "--n-boot", "100"]
    assert main([*argv, "--out", str(tmp_path / "local")]) == 0
    with open(tmp_path / "local" / "robustness.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert {"stressor", "level", "controller", "training_seed", "seed", "score"} <= set(rows[0])
    cells = {(r["stressor"], float(r["level"])) for r in rows}
    assert cells == {("nominal", 0.0), ("stuck-fin", 20.0)}
    assert len(rows) == 2 * len(cells) * rb.QUICK_EPISODES
    fixed = [r for r in rows if r["controller"] == "fixed-gain" and r["stressor"] == "nominal"]
    assert all(float(r["score"]) == 0.0 for r in fixed)
    result = json.loads((tmp_path / "local" / "robustness.json").read_text())
    assert set(result["margins"]) == {"stuck-fin"}
    table = (tmp_path / "local" / "robustness.md").read_text()
    assert "| classic-mrac |" in table and "top fin stuck" in table
    assert (tmp_path / "local" / "fig_robustness_stuck-fin.png").stat().st_size > 10_000
    # the same rows on Ray (apart from nothing: the rows carry no timing)
    specs = reference_specs(["fixed-gain", "classic-mrac"])
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        on_ray = rb.run_sweep(specs, ["stuck-fin"], quick=True, ray="", progress=False)
    finally:
        ray.shutdown()
    assert len(on_ray) == len(rows)
    for a, b in zip(on_ray, rows, strict=True):
        for key, value in b.items():
            got = a[key]
            if isinstance(got, float) and math.isnan(got):
                assert value == "nan"
            else:
                assert str(got) == value, key
    # a policy reused across the cells of one design env acts as a freshly built one
    rb._POLICIES.clear()
    stuck = next(c for c in rb.cells(["stuck-fin"], quick=True) if c.stressor == "stuck-fin")
    fresh = rb._run_cell(specs[1], None, stuck, rb.episode_seeds(quick=True))
    ran = [r for r in rows if r["controller"] == "classic-mrac" and r["stressor"] == "stuck-fin"]
    assert [float(r["episode_return"]) for r in ran] == [r["episode_return"] for r in fresh]
    # the tables again from the rows alone
    again = main(["robustness", "--from-rows", str(tmp_path / "local" / "robustness.csv"),
                  "--out", str(tmp_path / "again"), "--n-boot", "100"])  # fmt: skip
    assert again == 0
    assert (tmp_path / "again" / "robustness.md").read_text() == table


@pytest.mark.slow
def test_a_users_controller_joins_the_committed_rows(tmp_path):
    """``--policy``: the user's controller runs every quick cell and its margins sit beside the
    committed reference rows, which are read, not re-run."""
    argv = ["robustness", "--quick", "--policy", "pd=examples.pd_controller:make_policy"]
    argv += ["--out", str(tmp_path), "--no-progress", "--n-boot", "50"]
    assert main(argv) == 0
    rows = rb.read_rows(tmp_path / "robustness.csv")
    mine = [r for r in rows if r["controller"] == "pd"]
    assert len(mine) == len(rb.cells(quick=True)) * rb.QUICK_EPISODES
    committed = rb.read_rows(rb.reference_path(quick=True))
    others = [r for r in rows if r["controller"] not in ("pd", "fixed-gain")]
    assert len(others) == len([r for r in committed if r["controller"] != "fixed-gain"])
    result = json.loads((tmp_path / "robustness.json").read_text())["margins"]
    assert {"pd", "rkhs-mrac (paper)", "ppo", "fixed-gain"} <= set(result["delay"])


@pytest.mark.slow
def test_keep_rows_runs_one_controller_and_keeps_the_others_rows(tmp_path, capsys):
    """``--keep-rows``: a new agent's rows join a full run's without re-running the others; the
    merged rows are the full run's, and the wall time adds that run's."""
    base = ["robustness", "--quick", "--stressors", "stuck-fin", "--no-progress", "--n-boot", "50"]
    full = tmp_path / "full"
    assert main([*base, "--controllers", "fixed-gain", "classic-mrac", "--out", str(full)]) == 0
    argv = [*base, "--controllers", "classic-mrac", "--keep-rows", str(full / "robustness.csv")]
    assert main([*argv, "--out", str(tmp_path / "merged")]) == 0

    def key(r):
        return (r["controller"], r["stressor"], r["level"], r["seed"])

    before = sorted(rb.read_rows(full / "robustness.csv"), key=key)
    after = sorted(rb.read_rows(tmp_path / "merged" / "robustness.csv"), key=key)
    assert len(after) == len(before)
    for a, b in zip(after, before, strict=True):
        assert a.keys() == b.keys()
        for name in a:
            same = a[name] == b[name] or (
                isinstance(a[name], float) and math.isnan(a[name]) and math.isnan(b[name])
            )
            assert same, (key(a), name, a[name], b[name])

    def kept_lines(path):  # the kept controller's rows as written (ints stay ints)
        return sorted(x for x in path.read_text().splitlines() if ",fixed-gain," in x)

    assert kept_lines(tmp_path / "merged" / "robustness.csv") == kept_lines(full / "robustness.csv")
    wall = [json.loads((d / "robustness.json").read_text())["run"]["wall_time_s"]
            for d in (full, tmp_path / "merged")]  # fmt: skip
    assert wall[1] > wall[0]
    # a CSV without its robustness.json: the wall time is this run's alone, and it says so
    alone = tmp_path / "alone"
    alone.mkdir()
    shutil.copy(full / "robustness.csv", alone / "robustness.csv")
    capsys.readouterr()
    argv_alone = [*argv[:-1], str(alone / "robustness.csv"), "--out", str(tmp_path / "m2")]
    assert main(argv_alone) == 0
    assert "the recorded wall time counts this run only" in capsys.readouterr().err
    again = json.loads((tmp_path / "m2" / "robustness.json").read_text())["run"]["wall_time_s"]
    assert again < wall[1]
    # rows of other cells are refused before anything runs
    wrong = [*argv[:3], "delay", *argv[4:], "--out", str(tmp_path / "wrong")]
    assert main(wrong) == 2
    assert not (tmp_path / "wrong" / "robustness.csv").exists()
