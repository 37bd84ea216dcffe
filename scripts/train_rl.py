"""Train PPO and SAC on AUVAttitude-v0 (``random`` scenario), or check the shipped agents.

Without ``--train`` this script only loads the agents shipped in ``--out`` (default
``agents/``), evaluates them on seeded ``random``-scenario episodes next to the zero-action and
random-action baselines, and prints the metrics together with the ones recorded at training
time. With ``--train`` it (re)trains from ``hyperparams/<algo>.yml`` (rl-baselines3-zoo format,
keyed by the env id), then copies the best model of the periodic evaluation (``--ship best``,
default) or the final one (``--ship final``) with its VecNormalize statistics and a
``metadata.json`` into ``<out>/<algo>/``. TensorBoard logs, evaluations and checkpoints go to
``<run-dir>/<algo>_s<seed>/`` (not shipped).

    python scripts/train_rl.py                        # evaluate the shipped PPO and SAC agents
    python scripts/train_rl.py --train --algo ppo     # retrain PPO with hyperparams/ppo.yml
    python scripts/train_rl.py --train --algo sac --timesteps 20000 --out my_agents

Runs on the CPU with one torch thread (the env is cheap; the networks are small).
"""

from __future__ import annotations

import argparse
import json
import platform
import shutil
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--algo",
        choices=("ppo", "sac", "both"),
        default="both",
        help="which agent(s) to train or check",
    )
    parser.add_argument(
        "--train",
        action="store_true",
        help="(re)train; without it only the shipped agents are evaluated",
    )
    parser.add_argument(
        "--timesteps",
        type=int,
        default=None,
        help="override the yml's n_timesteps (env steps over all envs)",
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of the model and train envs")
    parser.add_argument("--n-envs", type=int, default=None, help="override the yml's n_envs")
    parser.add_argument(
        "--out",
        type=Path,
        default=ROOT / "agents",
        help="directory of the shipped agents (<out>/<algo>/model.zip ...)",
    )
    parser.add_argument(
        "--hyperparams",
        type=Path,
        default=ROOT / "hyperparams",
        help="directory holding ppo.yml and sac.yml",
    )
    parser.add_argument(
        "--run-dir",
        type=Path,
        default=ROOT / "runs",
        help="TensorBoard logs, evaluations and checkpoints (not shipped)",
    )
    parser.add_argument(
        "--eval-freq",
        type=int,
        default=25_000,
        help="env steps (over all envs) between periodic evaluations",
    )
    parser.add_argument(
        "--eval-episodes", type=int, default=4, help="episodes per periodic evaluation"
    )
    parser.add_argument(
        "--checkpoint-freq",
        type=int,
        default=100_000,
        help="env steps (over all envs) between checkpoints",
    )
    parser.add_argument(
        "--ship",
        choices=("best", "final"),
        default="best",
        help="which model to copy into --out after training",
    )
    parser.add_argument(
        "--report-seeds",
        type=int,
        nargs="+",
        default=list(range(10_000, 10_005)),
        help="reset seeds of the final evaluation episodes (200 s each)",
    )
    parser.add_argument(
        "--vec",
        choices=vec_choices(),
        default="dummy",
        help="training vector env: 'dummy' (make_vec_env + DummyVecEnv) or "
        "'batched' (auv_env.sb3_vec, one batched env of n_envs vehicles; PPO's learn() "
        "is 1.3-1.7x faster with it at 8-64 envs, see scripts/bench_env.py)",
    )
    parser.add_argument("--verbose", type=int, default=0, help="SB3 verbosity")
    return parser.parse_args(argv)


def vec_choices() -> tuple[str, ...]:
    """('dummy', 'batched') when the package's batched SB3 adapter is importable."""
    try:
        from auv_env import sb3_vec  # noqa: F401
    except ImportError:
        return ("dummy",)
    return ("dummy", "batched")


# ---------------------------------------------------------------------- building blocks
def make_train_env(args: argparse.Namespace, config, n_envs: int, seed: int, env_id: str):
    """Monitor-wrapped training envs (optionally shaped, after Monitor), with VecNormalize."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecNormalize

    from auv_env.rl import make_env_wrapper

    env_kwargs = {"scenario": "random", **config.env_kwargs}
    wrapper = make_env_wrapper(config.env_wrapper)
    if args.vec == "batched":
        from auv_env.sb3_vec import make_sb3_vec_env

        venv = make_sb3_vec_env(n_envs, seed=seed, env_kwargs=env_kwargs, wrapper_class=wrapper)
    else:
        venv = make_vec_env(
            env_id, n_envs=n_envs, seed=seed, env_kwargs=env_kwargs, wrapper_class=wrapper
        )
    return VecNormalize(venv, **config.normalize) if config.normalize else venv


def make_eval_env(args: argparse.Namespace, config, seed: int, env_id: str):
    """One unshaped env whose VecNormalize is synced from the training env, never updated.

    Built by the training env's builder (SB3's EvalCallback syncs VecNormalize by walking the
    training and the evaluation wrapper chains in step, so they must have the same shape)."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecNormalize

    env_kwargs = {"scenario": "random"}
    if args.vec == "batched":
        from auv_env.sb3_vec import make_sb3_vec_env

        venv = make_sb3_vec_env(1, seed=seed, env_kwargs=env_kwargs)
    else:
        venv = make_vec_env(env_id, n_envs=1, seed=seed, env_kwargs=env_kwargs)
    if not config.normalize:
        return venv
    return VecNormalize(
        venv,
        training=False,
        norm_obs=config.normalize.get("norm_obs", True),
        norm_reward=False,
        gamma=config.normalize.get("gamma", 0.99),
    )


def make_callbacks(train_env, eval_env, run_dir: Path, n_envs: int, args: argparse.Namespace):
    """EvalCallback (best model + its VecNormalize) and CheckpointCallback, in env.step calls."""
    from stable_baselines3.common.callbacks import (
        BaseCallback,
        CallbackList,
        CheckpointCallback,
        EvalCallback,
    )

    class SaveVecNormalize(BaseCallback):
        """On a new best evaluation, save the training statistics next to best_model.zip."""

        def _on_step(self) -> bool:
            if hasattr(train_env, "obs_rms"):
                train_env.save(str(run_dir / "best" / "vecnormalize.pkl"))
            return True

    evaluation = EvalCallback(
        eval_env,
        callback_on_new_best=SaveVecNormalize(),
        n_eval_episodes=args.eval_episodes,
        eval_freq=max(args.eval_freq // n_envs, 1),
        best_model_save_path=str(run_dir / "best"),
        log_path=str(run_dir / "eval"),
        deterministic=True,
    )
    checkpoints = CheckpointCallback(
        save_freq=max(args.checkpoint_freq // n_envs, 1),
        save_path=str(run_dir / "checkpoints"),
        name_prefix="model",
        save_vecnormalize=True,
    )
    return CallbackList([evaluation, checkpoints]), evaluation


def train(algo: str, args: argparse.Namespace) -> dict[str, Any]:
    """Train one agent, copy the chosen model into <out>/<algo>/ and return the training record."""
    import stable_baselines3
    import torch

    from auv_env import ENV_ID
    from auv_env.rl import load_hyperparams, zoo_to_sb3

    torch.set_num_threads(1)
    entry = load_hyperparams(args.hyperparams / f"{algo}.yml", ENV_ID)
    config = zoo_to_sb3(entry)
    n_envs = args.n_envs or config.n_envs
    timesteps = args.timesteps or config.n_timesteps
    run_dir = args.run_dir / f"{algo}_s{args.seed}"
    if run_dir.exists():
        shutil.rmtree(run_dir)
    train_env = make_train_env(args, config, n_envs, args.seed, ENV_ID)
    eval_env = make_eval_env(args, config, args.seed + 1_000, ENV_ID)
    callbacks, evaluation = make_callbacks(train_env, eval_env, run_dir, n_envs, args)
    algo_class = getattr(stable_baselines3, algo.upper())
    model = algo_class(
        config.policy,
        train_env,
        seed=args.seed,
        device="cpu",
        tensorboard_log=str(run_dir / "tb"),
        verbose=args.verbose,
        **config.algo_kwargs,
    )
    print(f"[{algo}] training {timesteps} steps with {n_envs} envs ({args.vec}); logs in {run_dir}")
    start = time.perf_counter()
    model.learn(total_timesteps=timesteps, callback=callbacks, progress_bar=True, tb_log_name=algo)
    wall_time = time.perf_counter() - start
    (run_dir / "final").mkdir(parents=True, exist_ok=True)
    model.save(run_dir / "final" / "model.zip")
    if hasattr(train_env, "obs_rms"):
        train_env.save(str(run_dir / "final" / "vecnormalize.pkl"))
    shipped = ship(algo, run_dir, args)
    history = evaluation_history(run_dir / "eval" / "evaluations.npz")
    train_env.close()
    eval_env.close()
    return {
        "algo": algo,
        "env_id": ENV_ID,
        "scenario": "random",
        "seed": args.seed,
        "n_envs": n_envs,
        "timesteps": int(model.num_timesteps),
        "wall_time_s": round(wall_time, 1),
        "vec_env": args.vec,
        "shipped_model": shipped,
        "hyperparameters": entry,
        "eval_history": history,
        "hardware": hardware_note(),
        "versions": versions(),
        "command": (
            f"python scripts/train_rl.py --train --algo {algo} --seed {args.seed}"
            + (f" --timesteps {args.timesteps}" if args.timesteps else "")
            + (f" --n-envs {args.n_envs}" if args.n_envs else "")
        ),
    }


def ship(algo: str, run_dir: Path, args: argparse.Namespace) -> dict[str, Any]:
    """Copy best (if an evaluation produced one) or final model + statistics to <out>/<algo>/."""
    best = run_dir / "best" / "best_model.zip"
    use_best = args.ship == "best" and best.is_file()
    source_model = best if use_best else run_dir / "final" / "model.zip"
    source_dir = source_model.parent
    target = args.out / algo
    target.mkdir(parents=True, exist_ok=True)
    export_model(algo, source_model, target / "model.zip")
    stats = source_dir / "vecnormalize.pkl"
    if stats.is_file():
        shutil.copyfile(stats, target / "vecnormalize.pkl")
    note = {"which": "best" if use_best else "final"}
    if use_best:
        history = evaluation_history(run_dir / "eval" / "evaluations.npz")
        best_row = max(history, key=lambda row: row["mean_reward"])
        note.update(at_timesteps=best_row["timesteps"], eval_mean_reward=best_row["mean_reward"])
    return note


def export_model(algo: str, source: Path, target: Path) -> None:
    """Re-save a model for shipping, without the machine's TensorBoard log path."""
    import stable_baselines3

    model = getattr(stable_baselines3, algo.upper()).load(source, device="cpu")
    model.tensorboard_log = None
    model.save(target)


def evaluation_history(path: Path) -> list[dict[str, float]]:
    """(timesteps, mean and std of the eval return) of every periodic evaluation."""
    import numpy as np

    if not path.is_file():
        return []
    data = np.load(path)
    return [
        {
            "timesteps": int(t),
            "mean_reward": round(float(np.mean(r)), 2),
            "std_reward": round(float(np.std(r)), 2),
        }
        for t, r in zip(data["timesteps"], data["results"], strict=True)
    ]


# ---------------------------------------------------------------------- reporting
def report(algo: str, args: argparse.Namespace) -> dict[str, Any]:
    """Evaluate <out>/<algo> on the report seeds; raw obs through RLPolicy."""
    from auv_env.rl import RLPolicy, evaluate_tracking

    policy = RLPolicy.load(algo, args.out / algo)
    return evaluate_tracking(policy, args.report_seeds).summary()


def baselines(seeds: list[int]) -> dict[str, dict[str, float]]:
    """Zero-action and random-action metrics on the same seeds."""
    from auv_env.rl import RandomPolicy, ZeroPolicy, evaluate_tracking

    return {
        "zero_action": evaluate_tracking(ZeroPolicy(), seeds).summary(),
        "random_action": evaluate_tracking(RandomPolicy(seed=0), seeds).summary(),
    }


def hardware_note() -> dict[str, Any]:
    import os

    import torch

    return {
        "machine": platform.machine(),
        "processor": platform.processor() or "unknown",
        "logical_cpus": os.cpu_count(),
        "torch_threads": torch.get_num_threads(),
        "device": "cpu",
        "note": "CPU shared with other jobs during training",
    }


def versions() -> dict[str, str]:
    import gymnasium
    import numpy
    import stable_baselines3
    import torch

    import auv_env

    return {
        "auv_env": auv_env.__version__,
        "stable_baselines3": stable_baselines3.__version__,
        "torch": torch.__version__,
        "gymnasium": gymnasium.__version__,
        "numpy": numpy.__version__,
        "python": platform.python_version(),
    }


def print_table(rows: dict[str, dict[str, float]]) -> None:
    print(
        f"{'policy':<16}{'mean return':>14}{'std':>9}{'|pitch err| deg':>17}"
        f"{'|yaw err| deg':>15}{'terminated':>12}"
    )
    for name, m in rows.items():
        print(
            f"{name:<16}{m['mean_reward']:>14.1f}{m['std_reward']:>9.1f}"
            f"{m['mean_abs_pitch_error_deg']:>17.2f}{m['mean_abs_yaw_error_deg']:>15.2f}"
            f"{m['terminated_episodes']:>8d}/{m['episodes']}"
        )


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    import torch

    import auv_env  # noqa: F401  (registers AUVAttitude-v0)
    from auv_env.rl import METADATA_FILE, load_metadata

    torch.set_num_threads(1)
    algos = ("ppo", "sac") if args.algo == "both" else (args.algo,)
    seeds = list(args.report_seeds)
    rows = baselines(seeds)
    for algo in algos:
        record = train(algo, args) if args.train else None
        if not (args.out / algo / "model.zip").is_file():
            print(
                f"[{algo}] no shipped agent in {args.out / algo}; run with --train", file=sys.stderr
            )
            return 1
        rows[algo] = report(algo, args)
        if record is not None:
            record.update(
                final_eval={
                    "seeds": seeds,
                    "duration_s": 200.0,
                    algo: rows[algo],
                    **{k: rows[k] for k in ("zero_action", "random_action")},
                }
            )
            with open(args.out / algo / METADATA_FILE, "w", encoding="utf-8") as stream:
                json.dump(record, stream, indent=2)
        else:
            meta = load_metadata(args.out / algo)
            recorded = meta["final_eval"][algo]["mean_reward"]
            print(
                f"[{algo}] shipped: {meta['timesteps']} steps, seed {meta['seed']}, "
                f"{meta['wall_time_s']:.0f} s wall; recorded mean return {recorded:.1f}, "
                f"now {rows[algo]['mean_reward']:.1f}"
            )
    print(f"random scenario, seeds {seeds}, 200 s episodes:")
    print_table(rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
