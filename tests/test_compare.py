"""Smoke test of the comparison command: ``scripts/compare.py --quick`` end to end."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.slow
def test_quick_comparison_writes_every_output(tmp_path):
    if not (ROOT / "agents" / "ppo" / "policy.json").exists():
        pytest.skip("no shipped agents")
    out = tmp_path / "results"
    proc = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "compare.py"), "--quick", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=ROOT,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    summary = json.loads((out / "summary.json").read_text())
    scenarios = summary["summary"]
    assert set(scenarios) == set(summary["scenarios"])
    for scen, controllers in scenarios.items():
        assert {
            "rkhs-mrac (paper)",
            "classic-mrac",
            "fixed-gain",
            "ppo",
            "sac",
            "ppo-adaptive",
        } <= set(controllers), scen
        for name, metrics in controllers.items():
            assert metrics["steps"]["mean"] > 0, (scen, name)
        # every RL row is a spread over the shipped training seeds
        for name in ("ppo", "sac", "ppo-adaptive"):
            meta = json.loads(
                (ROOT / "agents" / name.replace("-", "_") / "metadata.json").read_text()
            )
            assert controllers[name]["n_training_seeds"] == len(meta["training_seeds"]) >= 3
            assert controllers[name]["episode_return"]["n"] == len(meta["training_seeds"])
    # the function error is reported exactly for the controllers that estimate f
    exp1 = scenarios["paper-exp1"]
    assert exp1["rkhs-mrac (paper)"]["mean_function_error"]["mean"] > 0
    assert (
        exp1["ppo"]["mean_function_error"]["mean"] != exp1["ppo"]["mean_function_error"]["mean"]
    )  # NaN
    table = (out / "table.md").read_text()
    assert "Budgets" in table and "| ppo (3 seeds) |" in table
    # the aggregate over scenarios: an IQM inside its bootstrap interval for each controller
    for name, agg in summary["aggregate"].items():
        for score in ("return_per_step", "mean_error_norm_ref"):
            assert agg[score]["low"] <= agg[score]["iqm"] <= agg[score]["high"], (name, score)
    assert "Aggregate over scenarios" in table
    for fig in (
        "fig_pitch_paper-exp1.png",
        "fig_yaw_paper-exp2.png",
        "fig_errors_paper-exp2.png",
        "fig_event_paper-exp2.png",
        "fig_centers.png",
        "learning_curves.png",
    ):
        assert (out / fig).stat().st_size > 10_000, fig
    assert len(summary["centers_sweep"]) >= 2
    assert "wall time" in proc.stdout
