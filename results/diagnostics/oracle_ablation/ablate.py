"""Diagnostic: how much of the shipped oracle's score comes from the true parameters.

Every seed of ``agents/ppo_oracle`` is scored on its tuning episodes (the benchmark's tuning
score, auv_bench.tuning.tuning_score) twice: as shipped, and with its 61 privileged entries
replaced by those of the nominal vehicle (buoyancy fraction 0, every coefficient's relative
change 0) before each ``predict``, so that the policy is told nothing about the episode's
vehicle and acts on its 18 sensor entries alone; and with only the buoyancy fraction, or only
the 60 hydrodynamic entries, made nominal. Run from the repository root:

    python results/diagnostics/oracle_ablation/ablate.py

It writes ``ablation.json`` beside itself. Another agent folder (one written by
``train_rl.py --ship-to``) is scored with ``ablate.py FOLDER --out JSON``; ``--baseline NAME``
scores a shipped agent without privileged entries (``ppo``) on the same episodes too, each
of its seeds as its own run.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

from auv_bench.controllers import ControllerSpec, _Agent
from auv_bench.protocol import tuning_episodes_for
from auv_env.rl import agents_dir, load_metadata
from auv_env.task.observation import OBS_DIM, PRIVILEGED_NAMES

SENSOR_DIM = OBS_DIM  # the sensor entries, before the privileged ones


#: the privileged entries each condition zeroes (the buoyancy fraction is the first of them)
HIDDEN = {
    "nominal": slice(SENSOR_DIM, None),
    "nominal_buoyancy": slice(SENSOR_DIM, SENSOR_DIM + 1),
    "nominal_hydro": slice(SENSOR_DIM + 1, None),
}


class NominalParameters:
    """A policy told the nominal vehicle: some of its privileged entries (``hidden``, all by
    default) are zeroed before predict."""

    def __init__(self, policy, hidden: slice = HIDDEN["nominal"]):
        self.policy, self.hidden = policy, hidden

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        obs = np.array(observation, copy=True)
        assert obs.shape[-1] == SENSOR_DIM + len(PRIVILEGED_NAMES), obs.shape
        assert PRIVILEGED_NAMES[0].startswith("buoyancy"), PRIVILEGED_NAMES[0]
        obs[..., self.hidden] = 0.0
        return self.policy.predict(
            obs, state=state, episode_start=episode_start, deterministic=deterministic
        )

    def __getattr__(self, name):
        return getattr(self.policy, name)


def main() -> None:
    from auv_bench.tuning import tuning_score

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("folder", nargs="?", type=Path, default=agents_dir() / "ppo_oracle")
    parser.add_argument("--out", type=Path, default=Path(__file__).with_name("ablation.json"))
    parser.add_argument("--baseline", default=None, help="a shipped agent told nothing (ppo)")
    args = parser.parse_args()
    folder = args.folder
    meta = load_metadata(folder)
    agent = _Agent("ppo_oracle", folder)
    episodes = tuning_episodes_for(meta["hyperparameters"]["env_kwargs"])
    kwargs = agent.env_kwargs()
    told = ControllerSpec("ppo-oracle", agent, env_kwargs=kwargs)
    specs = {"true": told}
    for key, hidden in HIDDEN.items():
        specs[key] = ControllerSpec(
            f"ppo-oracle ({key})",
            lambda env, run, hidden=hidden: NominalParameters(agent(env, run), hidden),
            env_kwargs=kwargs,
        )
    out = {"what": __doc__.split("\n\n")[1].replace("\n", " "), "agent": os.path.relpath(folder)}
    out["seeds"] = {}
    start = time.perf_counter()
    for seed in agent.seeds():
        row = {}
        for key, spec in specs.items():
            result = tuning_score(spec, run=seed, episodes=episodes)
            row[key] = {
                k: result[k] for k in ("score", "saturated_fraction", "terminated_fraction")
            }
        row["recorded_true"] = meta["selection_scores"][str(seed)]
        out["seeds"][str(seed)] = row
        print(seed, {k: round(v["score"], 4) for k, v in row.items() if k in specs}, flush=True)
    if args.baseline:
        plain = _Agent(args.baseline, agents_dir() / args.baseline)
        spec = ControllerSpec(args.baseline, plain, env_kwargs=plain.env_kwargs())
        out["baseline"] = {
            "agent": args.baseline,
            "seeds": {
                str(seed): tuning_score(spec, run=seed, episodes=episodes)["score"]
                for seed in plain.seeds()
            },
        }
        print(args.baseline, out["baseline"]["seeds"], flush=True)
    out["wall_s"] = round(time.perf_counter() - start, 1)
    out["episodes"] = episodes.as_dict()
    path = args.out
    path.write_text(json.dumps(out, indent=2) + "\n", encoding="utf-8")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
