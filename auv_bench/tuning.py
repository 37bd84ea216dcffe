"""The tuning objective every search and selection uses: the benchmark score on the tuning
episodes (:data:`auv_bench.protocol.TUNING_EPISODES`), never on a test episode.

:func:`tuning_score` runs a controller on every tuning episode (batched, as the benchmark runs
its test episodes), scores each episode against the fixed-gain controller on the same episode
(:func:`auv_bench.protocol.normalised_score`) and returns the mean: higher is better. The
fixed-gain returns are computed once per process.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from auv_bench.controllers import ControllerSpec, reference_specs
from auv_bench.protocol import (
    TUNING_EPISODES,
    TuningEpisodes,
    normalised_score,
    require_purpose,
    reward_upper_bound_per_step,
)

__all__ = ["OBJECTIVE", "tuning_score"]

OBJECTIVE = (
    "mean benchmark score (auv_bench.protocol.normalised_score: 0 = fixed gain on the same "
    "episode, 1 = the reward's upper bound) over the tuning episodes of trial_settings.episodes "
    "(auv_bench.protocol.TUNING_EPISODES, which every controller is tuned on; an agent trained "
    "on a randomised distribution adds episodes of that distribution, "
    "auv_bench.protocol.ADAPTIVE_TUNING_EPISODES); higher is better"
)

_FIXED: dict[tuple[str, int, tuple], float] = {}


def _options_key(options: Any) -> tuple:
    return tuple(sorted((k, repr(v)) for k, v in dict(options or {}).items()))


def _fixed_returns(scenario: str, seeds: tuple[int, ...], options: Any) -> dict[int, float]:
    from auv_bench.runner import run_episodes

    missing = [s for s in seeds if (scenario, s, _options_key(options)) not in _FIXED]
    if missing:
        spec = reference_specs(["fixed-gain"])[0]
        rows, _ = run_episodes(spec, None, scenario, missing, dict(options or {}) or None)
        for row in rows:
            _FIXED[(scenario, row["seed"], _options_key(options))] = row["episode_return"]
    return {s: _FIXED[(scenario, s, _options_key(options))] for s in seeds}


def tuning_score(
    controller: ControllerSpec, run: Any = None, episodes: TuningEpisodes = TUNING_EPISODES
) -> dict[str, Any]:
    """The tuning objective of one controller run: the mean score over ``episodes``, with the
    per-episode scores, the saturated and terminated fractions and the mean ‖e‖.

    :raises ValueError: an episode seed outside the tuning range
    """
    from auv_bench.runner import run_episodes

    upper = reward_upper_bound_per_step()
    scores, saturated, terminated, errors, per = [], [], [], [], []
    for scenario, seeds, options in episodes.entries:
        seeds = tuple(require_purpose(seeds, "tuning", f"tuning episodes of {scenario!r}"))
        fixed = _fixed_returns(scenario, seeds, options)
        rows, _ = run_episodes(controller, run, scenario, seeds, dict(options) or None)
        for row in rows:
            s = normalised_score(
                row["episode_return"], fixed[row["seed"]], row["full_steps"], upper
            )
            scores.append(s)
            saturated.append(row["saturated_fraction"])
            terminated.append(row["terminated"])
            errors.append(row["mean_error_norm_ref"])
            per.append({"scenario": scenario, "seed": row["seed"], "score": s})
    return {
        "score": float(np.mean(scores)),
        "saturated_fraction": float(np.mean(saturated)),
        "terminated_fraction": float(np.mean(terminated)),
        "mean_error_norm_ref": float(np.mean(errors)),
        "episodes": per,
    }


def choose_shipped_seed(folder: str | Path) -> dict[str, Any]:
    """Ship the training seed with the best tuning score: score every seed of an agent folder
    (``<folder>/seeds/seed<k>``) with :func:`tuning_score`, copy the best seed's policy files to
    ``<folder>`` and record the choice and every seed's score in ``metadata.json``. The tuning
    episodes are the agent's (:func:`auv_bench.protocol.tuning_episodes_for` of its training
    env: an agent trained on randomised buoyancy or hydrodynamics is chosen on that too).

    :return: ``{"shipped_seed": k, "scores": {k: score}}``
    """
    import json
    import shutil

    from auv_bench.controllers import _Agent
    from auv_bench.protocol import tuning_episodes_for

    folder = Path(folder)
    agent = _Agent(folder.name, folder)
    meta_path = folder / "metadata.json"
    meta = json.loads(meta_path.read_text(encoding="utf-8"))
    episodes = tuning_episodes_for(meta.get("hyperparameters", {}).get("env_kwargs"))
    seeds = [s for s in agent.seeds() if s is not None]
    if not seeds:
        raise ValueError(f"{folder} has no seeds/seed<k>/policy.json to choose from")
    scores = {
        int(s): tuning_score(
            ControllerSpec(folder.name, agent, env_kwargs=agent.env_kwargs()),
            run=s,
            episodes=episodes,
        )["score"]
        for s in seeds
    }
    best = max(scores, key=scores.get)
    for name in ("policy.json", "policy.npz"):
        shutil.copyfile(folder / "seeds" / f"seed{best}" / name, folder / name)
    meta["shipped_seed"] = best
    meta["selection"] = (
        "the training seed with the highest benchmark score on the tuning episodes "
        "(auv_bench.tuning.choose_shipped_seed)"
    )
    meta["selection_scores"] = {str(k): v for k, v in scores.items()}
    meta["selection_episodes"] = episodes.as_dict()
    meta_path.write_text(json.dumps(meta, indent=2) + "\n", encoding="utf-8")
    return {"shipped_seed": best, "scores": scores}


if __name__ == "__main__":  # python -m auv_bench.tuning FOLDER ...: choose every shipped seed
    import sys

    for arg in sys.argv[1:]:
        print(arg, choose_shipped_seed(arg))
