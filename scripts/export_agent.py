"""Export a trained SB3 agent to the safe policy format (policy.json + policy.npz).

Reads either an rl-baselines3-zoo log folder or SB3 files, and writes a folder that
``auv_env.rl.RLPolicy.load(algo, folder)`` reads without torch or pickle:

    python scripts/export_agent.py --zoo-log logs/ppo/AUVAttitude-v0_1 --algo ppo --out my_agents/ppo
    python scripts/export_agent.py --model runs/ppo/seed0/best/model.zip \\
        --vecnormalize runs/ppo/seed0/best/vecnormalize.pkl --algo ppo \\
        --hyperparams hyperparams/ppo.yml --out my_agents/ppo

The training chain's frame stack and rate-command transform are read from the zoo folder's
``AUVAttitude-v0/config.yml`` or from ``--hyperparams``. **The SB3 files are unpickled to read
them, which can run code: export only files you trained yourself.**
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import yaml

ENV_ID = "AUVAttitude-v0"
_ORDERED_DICT_TAG = "tag:yaml.org,2002:python/object/apply:collections.OrderedDict"


class _ZooConfigLoader(yaml.SafeLoader):
    """SafeLoader plus the one tag rl-zoo3's config.yml uses (an OrderedDict of pairs)."""


def _ordered_dict(loader: yaml.SafeLoader, node: yaml.Node) -> dict[str, Any]:
    (pairs,) = loader.construct_sequence(node, deep=True)
    return {key: value for key, value in pairs}


_ZooConfigLoader.add_constructor(_ORDERED_DICT_TAG, _ordered_dict)


def read_zoo_config(path: Path) -> dict[str, Any]:
    """rl-zoo3's saved hyperparameters (``<log>/<env_id>/config.yml``) without UnsafeLoader."""
    with open(path, encoding="utf-8") as stream:
        content = yaml.load(stream, Loader=_ZooConfigLoader)  # noqa: S506 (safe subclass)
    if not isinstance(content, dict):
        raise ValueError(f"{path}: expected a mapping of hyperparameters, got {type(content)}")
    return content


def zoo_files(log: Path, which: str) -> tuple[Path, Path | None, dict[str, Any]]:
    """(model, vecnormalize or None, hyperparameters) of a zoo log folder."""
    params = log / ENV_ID
    config = read_zoo_config(params / "config.yml") if (params / "config.yml").is_file() else {}
    names = {"best": "best_model.zip", "final": f"{ENV_ID}.zip"}
    model = log / names[which]
    if not model.is_file():
        raise FileNotFoundError(
            f"--zoo-log {log}: no {model.name} (files: {sorted(p.name for p in log.iterdir())})"
        )
    stats = params / "vecnormalize.pkl"
    return model, (stats if stats.is_file() else None), config


def export(
    algo: str, model_path: Path, stats_path: Path | None, entry: dict[str, Any], out: Path
) -> Path:
    from auv_env.rl import incremental_max_step, load_sb3_files_unsafe
    from auv_env.rl.policy_file import export_sb3

    model, vec_normalize = load_sb3_files_unsafe(algo, model_path, stats_path)
    max_step = incremental_max_step(entry.get("vec_env_wrapper"))
    policy = export_sb3(
        model,
        vec_normalize,
        frame_stack=int(entry.get("frame_stack") or 0),
        action_transform="none" if max_step is None else "incremental",
        max_step=max_step,
    )
    path = policy.save(out)
    meta = {
        "algo": algo,
        "env_id": ENV_ID,
        "exported_from": str(model_path),
        "hyperparameters": {k: v for k, v in entry.items() if _plain(v)},
    }
    (out / "metadata.json").write_text(json.dumps(meta, indent=2, default=str) + "\n")
    return path


def _plain(value: Any) -> bool:
    try:
        json.dumps(value)
    except TypeError:
        return False
    return True


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--algo", required=True, choices=("ppo", "sac"))
    parser.add_argument("--out", type=Path, required=True, help="folder to write")
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("--zoo-log", type=Path, help="an rl-zoo3 log folder")
    source.add_argument("--model", type=Path, help="an SB3 model.zip")
    parser.add_argument(
        "--which",
        choices=("best", "final"),
        default="best",
        help="zoo: best_model.zip (falls back to final, said aloud) or final",
    )
    parser.add_argument("--vecnormalize", type=Path, help="with --model: its vecnormalize.pkl")
    parser.add_argument("--hyperparams", type=Path, help="with --model: the zoo yml it used")
    args = parser.parse_args(argv)
    from auv_env.rl import load_hyperparams

    if args.zoo_log is not None:
        if args.vecnormalize or args.hyperparams:
            parser.error("--vecnormalize and --hyperparams go with --model; a zoo log has both")
        which = args.which
        if which == "best" and not (args.zoo_log / "best_model.zip").is_file():
            print(
                f"{args.zoo_log}: no best_model.zip (no evaluation ran); exporting the final model",
                file=sys.stderr,
            )
            which = "final"
        model, stats, entry = zoo_files(args.zoo_log, which)
    else:
        model, stats = args.model, args.vecnormalize
        entry = load_hyperparams(args.hyperparams, ENV_ID) if args.hyperparams else {}
    path = export(args.algo, model, stats, entry, args.out)
    print(f"wrote {path}, {path.with_name('policy.npz')} and {args.out / 'metadata.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
