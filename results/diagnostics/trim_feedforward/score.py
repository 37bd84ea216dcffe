"""Diagnostic: what knowing the buoyancy is worth to the simplest controller.

The fixed-gain controller (the ideal gains (14), no adaptation; the score's 0) is given the
episode's true buoyancy fraction (the first privileged entry, ``privileged_obs=True``) and adds
the trim fins of the nominal vehicle at that buoyancy (``auv_env.dynamics.analysis.trim``) to
its command (the neutral vehicle's trim fins are zero, so this is also the trim's change). It
is scored on the adaptive agents' sixteen tuning episodes (the benchmark's
tuning score, auv_bench.tuning.tuning_score), as the oracle is, beside the default RKHS-MRAC
(which learns the buoyancy's effect online) and plain PPO's shipped seed (``--context``). Run
from the repository root:

    python results/diagnostics/trim_feedforward/score.py --context

It writes ``scores.json`` beside itself.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import auv_env  # noqa: F401  (registers the env)
from auv_bench.controllers import ControllerSpec
from auv_bench.protocol import ADAPTIVE_TUNING_EPISODES
from auv_env.dynamics.analysis import trim
from auv_env.task.observation import OBS_DIM, PRIVILEGED_NAMES


class TrimFeedforward:
    """FixedGain on the sensor entries, plus the trim fins at the observed true buoyancy."""

    def __init__(self, env):
        import controllers

        plain = gym.make("AUVAttitude-v0")  # the design information of the sensor-only env
        self.base = controllers.FixedGain.from_env(plain)
        self.limit = float(env.unwrapped.fin_limit_rad)
        self.cache: dict[float, np.ndarray] = {}

    def _feedforward(self, beta: float) -> np.ndarray:
        if beta not in self.cache:
            self.cache[beta] = trim(buoyancy_fraction=beta).virtual_fins / self.limit
        return self.cache[beta]

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        obs = np.asarray(observation)
        assert obs.shape[-1] == OBS_DIM + len(PRIVILEGED_NAMES), obs.shape
        assert PRIVILEGED_NAMES[0].startswith("buoyancy"), PRIVILEGED_NAMES[0]
        action, state = self.base.predict(obs[..., :OBS_DIM], state, episode_start, deterministic)
        betas = np.atleast_1d(obs[..., OBS_DIM]).astype(np.float64)
        ff = np.stack([self._feedforward(round(float(b), 6)) for b in betas])
        ff = ff.reshape(np.shape(action))
        return np.clip(action + ff, -1.0, 1.0).astype(np.float32), state


def _shipped_seed(row: str) -> int:
    from auv_bench.controllers import RL_AGENTS
    from auv_env.rl import agents_dir, load_metadata

    return int(load_metadata(agents_dir() / RL_AGENTS[row])["shipped_seed"])


def main() -> None:
    import argparse

    from auv_bench.controllers import reference_specs
    from auv_bench.tuning import tuning_score

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--context", action="store_true", help="score the MRAC and PPO too")
    args = parser.parse_args()

    kwargs = {"privileged_obs": True}
    specs = {
        "trim": ControllerSpec(
            "fixed-gain + trim", lambda env, run: TrimFeedforward(env), env_kwargs=kwargs
        ),
    }
    if args.context:
        for spec in reference_specs(["rkhs-mrac (defaults)", "ppo"]):
            specs[spec.name] = spec
    out = {"what": __doc__.split("\n\n")[1].replace("\n", " "), "scores": {}}
    start = time.perf_counter()
    for key, spec in specs.items():
        run = None if spec.runs == (None,) else _shipped_seed(spec.name)
        result = tuning_score(spec, run=run, episodes=ADAPTIVE_TUNING_EPISODES)
        out["scores"][key] = {
            k: result[k] for k in ("score", "saturated_fraction", "terminated_fraction")
        }
        out["scores"][key]["run"] = run
        print(key, out["scores"][key], flush=True)
    out["wall_s"] = round(time.perf_counter() - start, 1)
    out["episodes"] = ADAPTIVE_TUNING_EPISODES.as_dict()
    path = Path(__file__).with_name("scores.json")
    path.write_text(json.dumps(out, indent=2) + "\n", encoding="utf-8")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
