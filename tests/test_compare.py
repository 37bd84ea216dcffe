"""The whole quick benchmark end to end, as the README's first command runs it:
``scripts/compare.py --quick`` (the same entry point as ``auv-bench --quick``)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from auv_bench.controllers import REFERENCE_CONTROLLERS
from auv_bench.protocol import SUITE, episode_seeds

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.slow
def test_quick_benchmark_writes_every_output(tmp_path):
    out = tmp_path / "results"
    proc = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "compare.py"), "--quick", "--out", str(out),
         "--no-progress"],
        capture_output=True, text=True, timeout=900, cwd=ROOT,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    summary = json.loads((out / "summary.json").read_text())
    per = summary["per_scenario"]
    assert list(per) == list(SUITE)
    for scen, controllers in per.items():
        assert set(controllers) == set(REFERENCE_CONTROLLERS), scen
        for name, entry in controllers.items():
            assert entry["episodes"] == len(episode_seeds(scen, quick=True)), (scen, name)
            assert entry["score"]["mean"] is not None
        for name in ("ppo", "sac", "ppo-history", "ppo-oracle", "ppo-rma"):
            meta = json.loads(
                (ROOT / "auv_env" / "agents" / name.replace("-", "_") / "metadata.json").read_text()
            )
            assert len(controllers[name]["runs"]) == len(meta["training_seeds"]) >= 5
        assert controllers["fixed-gain"]["score"]["mean"] == 0.0
    # the function error exists exactly for the controllers that estimate f
    exp1 = per["paper-exp1"]
    assert exp1["rkhs-mrac (paper)"]["mean_function_error"]["mean"] > 0
    assert exp1["ppo"]["mean_function_error"]["mean"] is None
    for name, agg in summary["aggregate"].items():
        assert agg["iqm"]["n_tasks"] == len([s for s in SUITE.values() if not s.reproduction])
        assert agg["iqm"]["low"] <= agg["iqm"]["high"], name
    assert set(summary["improvement"]) == {"ppo", "sac", "ppo-history", "ppo-oracle", "ppo-rma"}
    table = (out / "table.md").read_text()
    ppo_seeds = len(
        json.loads((ROOT / "agents" / "ppo" / "metadata.json").read_text())["training_seeds"]
    )
    assert "| terminated |" in table and f"ppo ({ppo_seeds} seeds)" in table
    assert "RMS roll error" in table and "yaw settling" in table  # every metric, shown
    for figure in ("fig_profile.png", "fig_scores.png", "fig_pitch_paper-exp2.png"):
        assert (out / figure).stat().st_size > 10_000, figure
    rows = (out / "metrics.csv").read_text().splitlines()
    assert rows[0].startswith("scenario,controller,seed,training_seed,full_steps")
    # the tables are regenerated from the rows alone, to the same numbers
    from auv_bench.api import main

    again = tmp_path / "again"
    assert main(["--from-rows", str(out / "metrics.csv"), "--out", str(again)]) == 0
    redone = json.loads((again / "summary.json").read_text())
    assert redone["aggregate"] == summary["aggregate"]
    assert redone["per_scenario"] == summary["per_scenario"]
