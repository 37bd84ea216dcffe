"""Diagnostic: how much of the shipped RMA student's score comes from its 5 s of history.

Every seed of ``agents/ppo_rma`` is scored on its tuning episodes (the benchmark's tuning
score, auv_bench.tuning.tuning_score) twice: as shipped, and without its memory: the columns
of its head's first layer that read the adaptation module's latent are zeroed, so the policy
acts on its newest observation alone (the latent the teacher's gate lets through, removed).
Run from the repository root:

    python results/diagnostics/rma_ablation/ablate.py

It writes ``ablation.json`` beside itself; ``--teacher`` also scores, on the same episodes,
the teacher's seed each student seed learned from (its record's), as shipped: told the true
parameters.
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import time
from dataclasses import replace
from pathlib import Path

from auv_bench.controllers import ControllerSpec, _Agent
from auv_bench.protocol import tuning_episodes_for
from auv_env.rl import RLPolicy, agents_dir, load_metadata


def memoryless(policy: RLPolicy) -> RLPolicy:
    """A copy of a student whose head ignores the adaptation module's latent."""
    inner = copy.copy(policy.policy)
    assert inner.adaptation is not None, "not an RMA student"
    first = inner.layers[0]
    weight = first.weight.copy()
    weight[:, inner.obs_dim :] = 0.0  # [newest observation, latent]: the latent's columns
    inner.layers = [replace(first, weight=weight), *inner.layers[1:]]
    return RLPolicy(inner, policy.algo)


def main() -> None:
    from auv_bench.tuning import tuning_score

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("folder", nargs="?", type=Path, default=agents_dir() / "ppo_rma")
    parser.add_argument("--out", type=Path, default=Path(__file__).with_name("ablation.json"))
    parser.add_argument(
        "--teacher", action="store_true", help="score each student's teacher seed too"
    )
    args = parser.parse_args()
    meta = load_metadata(args.folder)
    agent = _Agent("ppo_rma", args.folder)
    episodes = tuning_episodes_for(meta["hyperparameters"]["env_kwargs"])
    specs = {
        "shipped": ControllerSpec("ppo-rma", agent),
        "memoryless": ControllerSpec(
            "ppo-rma (memoryless)", lambda env, run: memoryless(agent(env, run))
        ),
    }
    teacher = _Agent("ppo_oracle", agents_dir() / "ppo_oracle")
    told = ControllerSpec("ppo-oracle", teacher, env_kwargs=teacher.env_kwargs())
    taught_by = {
        int(s["seed"]): s["distillation"]["teacher"]["seed"] for s in meta["training_seeds"]
    }
    out = {
        "what": __doc__.split("\n\n")[1].replace("\n", " "),
        "agent": os.path.relpath(args.folder),
    }
    out["seeds"] = {}
    start = time.perf_counter()
    for seed in agent.seeds():
        row = {}
        for key, spec in specs.items():
            result = tuning_score(spec, run=seed, episodes=episodes)
            row[key] = {
                k: result[k] for k in ("score", "saturated_fraction", "terminated_fraction")
            }
        row["recorded_shipped"] = meta["selection_scores"][str(seed)]
        if args.teacher:
            taught = taught_by[seed]
            row["teacher"] = {
                "seed": taught,
                "score": tuning_score(told, run=taught, episodes=episodes)["score"],
            }
        out["seeds"][str(seed)] = row
        print(seed, {k: round(v["score"], 4) for k, v in row.items() if isinstance(v, dict)})
    out["wall_s"] = round(time.perf_counter() - start, 1)
    out["episodes"] = episodes.as_dict()
    args.out.write_text(json.dumps(out, indent=2) + "\n", encoding="utf-8")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
