"""rl-baselines3-zoo as a route: the zoo trains with the project's hyperparameter file as it is,
and its log folder exports to the safe policy format that RLPolicy.load reads."""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from auv_env.rl import RLPolicy, evaluate_tracking

# only look for the zoo: importing rl_zoo3 replaces gymnasium's TimeLimit process-wide
# (rl_zoo3.gym_patches adds "TimeLimit.truncated" to infos), which would change every later test
if importlib.util.find_spec("rl_zoo3") is None:
    pytest.skip("rl_zoo3 is not installed (extra [zoo])", allow_module_level=True)

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_zoo_trains_with_the_project_file_and_exports(tmp_path):
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    train = [
        sys.executable,
        "-m",
        "rl_zoo3.train",
        "--algo",
        "ppo",
        "--env",
        "AUVAttitude-v0",
        "--gym-packages",
        "auv_env",
        "--conf-file",
        str(ROOT / "hyperparams" / "ppo.yml"),
        "--num-threads",
        "1",
        "--seed",
        "0",
        "-n",
        "2048",
        "--eval-freq",
        "1024",
        "--eval-episodes",
        "1",
        "--log-folder",
        str(tmp_path / "logs"),
        "--vec-env",
        "dummy",
        "--hyperparams",
        "n_envs:2",
        "n_steps:64",
        "batch_size:64",
    ]
    proc = subprocess.run(train, capture_output=True, text=True, cwd=tmp_path, env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    log = tmp_path / "logs" / "ppo" / "AUVAttitude-v0_1"
    assert (log / "AUVAttitude-v0.zip").is_file()
    assert (log / "AUVAttitude-v0" / "vecnormalize.pkl").is_file()
    # the zoo's training evaluations use the Monitor's (unshaped) return: at most 1 per step
    evaluations = np.load(log / "evaluations.npz")
    assert np.all(evaluations["results"] <= evaluations["ep_lengths"])
    out = tmp_path / "exported"
    export = [
        sys.executable,
        str(ROOT / "scripts" / "export_agent.py"),
        "--zoo-log",
        str(log),
        "--algo",
        "ppo",
        "--out",
        str(out),
    ]
    proc = subprocess.run(export, capture_output=True, text=True, env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    spec = json.loads((out / "policy.json").read_text())
    # the chain of ppo.yml was read from the zoo's config.yml: rate commands of 0.1 per step
    assert spec["action_transform"] == "incremental" and spec["max_step"] == pytest.approx(0.1)
    policy = RLPolicy.load("ppo", out)
    metrics = evaluate_tracking(policy, [1], duration_s=5.0)
    assert np.isfinite(metrics.returns[0])
