"""Train the RL agents on AUVAttitude-v0 over several seeds, ship the best, or check shipped ones.

Agents are named by their hyperparameter file, ``hyperparams/<agent>.yml`` (rl-baselines3-zoo
format, keyed by the env id); the algorithm is the name's first part (``ppo``, ``sac``,
``ppo_adaptive`` -> PPO).

    python scripts/train_rl.py                                   # check the shipped agents
    python scripts/train_rl.py --train --agent ppo --seeds 0 1 2 # three seeds, one after another
    python scripts/train_rl.py --train --agent ppo --seeds 0 1 2 --ray      # in parallel on Ray
    python scripts/train_rl.py --train --agent sac --seeds 0 1 2 --ship-to agents/sac
    python scripts/train_rl.py --ship-from runs/sac --agent sac --ship-to agents/sac

Training writes only under ``--run-dir`` (default ``runs/``): ``<run-dir>/<agent>/seed<k>/``
holds TensorBoard logs, checkpoints, the periodic evaluations (``eval/evaluations.npz``), the
best and final models in SB3's format and in the safe policy format, and ``record.json``.
Nothing is copied into ``agents/`` unless ``--ship-to DIR`` names the destination; shipping
picks the training seed whose model scores the highest mean return on held-out ``random``
episodes (``--report-seeds``, never the comparison's episodes) and writes the safe policy files
and a ``metadata.json`` with every seed's record. Periodic evaluations run on their own fixed
held-out seeds (``--eval-seeds``) with the env's unshaped reward, so learning curves of
different seeds and algorithms are comparable.

A file with ``distill: rma`` (``hyperparams/ppo_rma.yml``) is not an SB3 agent but the RMA
student of a privileged teacher (:mod:`auv_env.rl.rma`): ``--train`` distils it
(:func:`train_student`) into the same kind of run folder and record, so ``--ship-to``,
``--ship-from`` and ``--add-to`` treat it as any agent.

Runs on the CPU with one torch thread per training process (the env is cheap, the networks are
small, and more threads only contend on a small machine).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
#: Flags that only mean something when training; an error without --train.
TRAIN_ONLY = (
    "timesteps",
    "n_envs",
    "vec",
    "ray",
    "eval_freq",
    "checkpoint_freq",
    "seeds",
    "tuning_duration_s",
)
DEFAULT_EVAL_SEEDS = list(range(20_000, 20_008))
DEFAULT_REPORT_SEEDS = list(range(10_000, 10_010))


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=__doc__.split("\n\n", 1)[1],
    )
    add = parser.add_argument
    add("--agent", nargs="+", default=None, help="agent name(s): hyperparams/<agent>.yml")
    add("--train", action="store_true", help="train; without it the shipped agents are checked")
    add("--seeds", type=int, nargs="+", default=None, help="training seeds (default: 0)")
    add("--timesteps", type=int, default=None, help="override the yml's n_timesteps")
    add("--n-envs", type=int, default=None, help="override the yml's n_envs")
    add(
        "--vec",
        choices=("dummy", "batched"),
        default=None,
        help="training vector env "
        "(default batched: one process steps all vehicles, auv_env.rl.sb3_vec)",
    )
    add(
        "--ray",
        nargs="?",
        const="local",
        default=None,
        metavar="ADDRESS",
        help="train the seeds as Ray tasks, one CPU each (no ADDRESS: a local Ray)",
    )
    add("--eval-freq", type=int, default=None, help="env steps between evaluations (50000)")
    add("--checkpoint-freq", type=int, default=None, help="env steps between checkpoints")
    add("--run-dir", type=Path, default=ROOT / "runs", help="where training writes")
    add("--ship-to", type=Path, default=None, help="copy the best seed's agent into this folder")
    add(
        "--add-to",
        type=Path,
        default=None,
        help="add the trained seeds to the agent shipped in this folder (same hyperparameters, "
        "new seeds) and choose its shipped seed again",
    )
    add(
        "--ship-from",
        type=Path,
        default=None,
        help="ship from an existing <run-dir>/<agent> without training",
    )
    add(
        "--setting-from",
        default=None,
        metavar="TARGET",
        help="with --ship-to: the agent trained with a setting built on another search "
        "target's searched one (results/search/TARGET.json) rather than its own search's; "
        "recorded in metadata.json and said in the benchmark's budgets table",
    )
    add("--agents", type=Path, default=ROOT / "agents", help="shipped agents to check")
    add(
        "--table",
        type=Path,
        default=None,
        help="no evaluation: write the shipped agents' table (from their metadata) to this file",
    )
    add("--hyperparams", type=Path, default=ROOT / "hyperparams", help="folder of <agent>.yml")
    add(
        "--eval-seeds",
        type=int,
        nargs="+",
        default=DEFAULT_EVAL_SEEDS,
        help="reset seeds of the periodic evaluations (held out)",
    )
    add(
        "--report-seeds",
        type=int,
        nargs="+",
        default=DEFAULT_REPORT_SEEDS,
        help="reset seeds of each seed's final held-out evaluation (reported, not a choice)",
    )
    add(
        "--tuning-duration-s",
        type=float,
        default=None,
        help="shorten the tuning episodes of the checkpoint choice (smoke tests only; recorded)",
    )
    add("--verbose", type=int, default=0, help="SB3 verbosity")
    args = parser.parse_args(argv)
    if not args.train:
        given = [f"--{name.replace('_', '-')}" for name in TRAIN_ONLY if getattr(args, name)]
        if given:
            parser.error(f"{', '.join(given)} only apply with --train")
    if args.ship_from is not None and args.train:
        parser.error("--ship-from ships an existing run; it cannot be combined with --train")
    if (args.ship_from is not None or args.train) and not args.agent:
        parser.error("--train and --ship-from need --agent NAME")
    if args.ship_to is not None and args.add_to is not None:
        parser.error("--ship-to replaces an agent folder and --add-to adds to one: give one")
    for flag, value in (("--ship-to", args.ship_to), ("--add-to", args.add_to)):
        if value is not None and not (args.train or args.ship_from):
            parser.error(f"{flag} needs --train or --ship-from")
    if args.setting_from is not None:
        from auv_bench.controllers import search_result_path

        if args.ship_to is None:
            parser.error("--setting-from is recorded when an agent is shipped: give --ship-to")
        if not search_result_path(args.setting_from).is_file():
            known = sorted(p.stem for p in search_result_path().parent.glob("*.json"))
            parser.error(
                f"--setting-from {args.setting_from!r}: no committed search of that target; "
                f"known: {known}"
            )
    if args.add_to is not None and args.agent and len(args.agent) > 1:
        parser.error(f"--add-to names one folder, but --agent lists {args.agent}")
    if args.ship_to is not None and args.agent and len(args.agent) > 1:
        parser.error(f"--ship-to names one folder, but --agent lists {args.agent}")
    for name in args.agent or []:
        if not (args.hyperparams / f"{name}.yml").is_file():
            known = sorted(p.stem for p in args.hyperparams.glob("*.yml"))
            parser.error(
                f"--agent {name!r}: no {args.hyperparams / (name + '.yml')}; known: {known}"
            )
    for name in ("timesteps", "n_envs", "eval_freq", "checkpoint_freq"):
        value = getattr(args, name)
        if value is not None and value < 1:
            parser.error(f"--{name.replace('_', '-')} must be >= 1, got {value}")
    from auv_bench.protocol import require_purpose

    for name in ("eval_seeds", "report_seeds"):  # selection never sees a test episode
        try:
            require_purpose(getattr(args, name), "selection", f"--{name.replace('_', '-')}")
        except ValueError as err:
            parser.error(str(err))
    args.seeds = args.seeds or [0]
    try:  # a training seed k seeds the training envs k, k + 1, ...: all in the training range
        require_purpose([k + 999 for k in args.seeds], "training", "--seeds (+ envs)")
    except ValueError as err:
        parser.error(str(err))
    if len(set(args.seeds)) != len(args.seeds):
        parser.error(f"--seeds must be distinct, got {args.seeds}")
    return args


def algo_of(agent: str) -> str:
    """``ppo_adaptive`` -> ``ppo``: the algorithm is the agent name's first part
    (``recurrent_ppo...`` -> ``recurrent_ppo``, sb3-contrib's RecurrentPPO)."""
    from auv_env.rl import POLICY_ALGOS

    if agent == "recurrent_ppo" or agent.startswith("recurrent_ppo_"):
        return "recurrent_ppo"
    algo = agent.split("_")[0]
    if algo not in POLICY_ALGOS:
        raise ValueError(
            f"agent {agent!r}: its algorithm {algo!r} is not one of {list(POLICY_ALGOS)}"
        )
    return algo


# ---------------------------------------------------------------------- one training run
def settings_of(args: argparse.Namespace, agent: str, seed: int) -> dict[str, Any]:
    """Plain settings of one training run (what a Ray task receives)."""
    return {
        "agent": agent,
        "seed": seed,
        "hyperparams": str(args.hyperparams / f"{agent}.yml"),
        "run_dir": str(args.run_dir / agent / f"seed{seed}"),
        "timesteps": args.timesteps,
        "n_envs": args.n_envs,
        "vec": args.vec or "batched",
        "eval_freq": args.eval_freq or 50_000,
        "checkpoint_freq": args.checkpoint_freq or 500_000,
        "eval_seeds": list(args.eval_seeds),
        "tuning_duration_s": args.tuning_duration_s,
        "report_seeds": list(args.report_seeds),
        "verbose": args.verbose,
        "command": command_line(args, agent, seed),
    }


def command_line(args: argparse.Namespace, agent: str, seed: int) -> str:
    parts = ["python scripts/train_rl.py --train", f"--agent {agent}", f"--seeds {seed}"]
    folder = Path(args.hyperparams).resolve()
    if folder != (ROOT / "hyperparams").resolve():  # the file trained is not hyperparams/'s
        parts.append(f"--hyperparams {_repo_path(folder)}")
    if args.timesteps:
        parts.append(f"--timesteps {args.timesteps}")
    if args.n_envs:
        parts.append(f"--n-envs {args.n_envs}")
    if args.vec:
        parts.append(f"--vec {args.vec}")
    return " ".join(parts)


def _repo_path(path: Path) -> str:
    """``path`` relative to the repository when inside it (records name no local paths)."""
    try:
        return str(path.relative_to(ROOT.resolve()))
    except ValueError:
        return str(path)


def train_one(settings: dict[str, Any]) -> dict[str, Any]:
    """Train one (agent, seed) and return its record (also written to <run>/record.json)."""
    import torch

    import auv_env  # noqa: F401  (registers the env)
    from auv_env.rl import algo_class, load_hyperparams, zoo_to_sb3

    torch.set_num_threads(1)
    agent, seed = settings["agent"], settings["seed"]
    algo = algo_of(agent)
    entry = load_hyperparams(settings["hyperparams"], "AUVAttitude-v0")
    if entry.get("distill") is not None:  # an RMA student (hyperparams/ppo_rma.yml)
        return train_student(settings, entry)
    config = zoo_to_sb3(entry)
    n_envs = settings["n_envs"] or config.n_envs
    timesteps = settings["timesteps"] or config.n_timesteps
    run_dir = Path(settings["run_dir"])
    if run_dir.exists():
        shutil.rmtree(run_dir)
    run_dir.mkdir(parents=True)
    train_env, vec_normalize = make_train_env(config, n_envs, seed, settings["vec"])
    model = algo_class(algo)(
        config.policy,
        train_env,
        seed=seed,
        device="cpu",
        tensorboard_log=str(run_dir / "tb"),
        verbose=settings["verbose"],
        **config.algo_kwargs,
    )
    started = warm_start_model(model, vec_normalize, config, seed)
    evaluation = PeriodicEvaluation(
        model,
        vec_normalize,
        config,
        run_dir,
        settings["eval_seeds"],
        settings["eval_freq"],
        settings.get("tuning_duration_s"),
    )
    callbacks = make_callbacks(evaluation, run_dir, n_envs, settings["checkpoint_freq"])
    if started is not None:
        from stable_baselines3.common.callbacks import CallbackList

        from auv_env.rl.warm_start import freeze_actor

        callbacks = CallbackList([freeze_actor(config.warm_start.critic_steps), callbacks])
    print(
        f"[{agent} seed {seed}] training {timesteps} env steps on {n_envs} envs "
        f"({settings['vec']}); writing {run_dir}",
        flush=True,
    )
    start = time.perf_counter()
    model.learn(total_timesteps=timesteps, callback=callbacks, tb_log_name=agent)
    wall_time = time.perf_counter() - start
    evaluation.evaluate_now()  # the final model is always evaluated
    save_model(model, vec_normalize, config, run_dir / "final")
    train_env.close()
    best_dir = run_dir / "best"
    which = "best"
    if not (best_dir / "policy.json").is_file():
        print(
            f"[{agent} seed {seed}] no periodic evaluation ran: using the final model", flush=True
        )
        best_dir, which = run_dir / "final", "final"
    from auv_bench.controllers import observation_kwargs

    seen = observation_kwargs(config.env_kwargs)
    final_eval = evaluate_policy_dir(best_dir, settings["report_seeds"], seen)
    record = {
        "agent": agent,
        "algo": algo,
        "seed": seed,
        "n_envs": n_envs,
        "timesteps": int(model.num_timesteps),
        "wall_time_s": round(wall_time, 1),
        "vec_env": settings["vec"],
        "selected_model": {"which": which, **evaluation.best_row()},
        "eval_seeds": settings["eval_seeds"],
        "eval_history": evaluation.history,
        "plateau": plateau(evaluation.history, int(model.num_timesteps)),
        "final_eval": {"seeds": settings["report_seeds"], **final_eval},
        "hyperparameters": entry,
    }
    if started is not None:
        record["warm_start"] = started
    return _write_record(run_dir, record, settings, "")


def warm_start_model(model, vec_normalize, config, seed: int) -> dict[str, Any] | None:
    """Start ``model`` from the policy its file's ``warm_start`` names (training seed ``seed``
    from that agent's seed of the same number; :mod:`auv_env.rl.warm_start`), and return what
    the record keeps of it (None without one)."""
    spec = config.warm_start
    if spec is None:
        return None
    from auv_env.rl import resolve_agent_path
    from auv_env.rl.warm_start import source_for_seed, warm_start

    def found(path: str) -> Path:  # a checkout's relative path, from anywhere
        given = resolve_agent_path(path)
        return given if given.is_absolute() or given.exists() else ROOT / given

    source = source_for_seed(found(spec.policy), seed)
    stats = None if spec.privileged_stats is None else found(spec.privileged_stats)
    warm_start(
        model,
        vec_normalize,
        source,
        privileged_stats=stats,
        stats_count=spec.stats_count,
        max_step=max_step_of(config),
    )
    return {
        "policy": _repo_path(source.resolve()),
        "critic_steps": spec.critic_steps,
        "privileged_stats": None if stats is None else _repo_path(stats.resolve()),
    }


def make_train_env(config, n_envs: int, seed: int, vec: str):
    """The training chain: envs (shaped after the monitor) -> vec_env_wrapper -> VecNormalize ->
    VecFrameStack, the order rl-baselines3-zoo uses. Returns (env, its VecNormalize or None)."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecFrameStack, VecNormalize

    from auv_env.rl import make_env_wrapper, make_vec_env_wrapper

    env_kwargs = {"scenario": "random", **config.env_kwargs}
    wrapper = make_env_wrapper(config.env_wrapper)
    if vec == "batched":
        from auv_env.rl.sb3_vec import make_sb3_vec_env

        venv = make_sb3_vec_env(n_envs, seed=seed, env_kwargs=env_kwargs, wrapper_class=wrapper)
    else:
        venv = make_vec_env(
            "AUVAttitude-v0",
            n_envs=n_envs,
            seed=seed,
            env_kwargs=env_kwargs,
            wrapper_class=wrapper,
        )
    vec_wrapper = make_vec_env_wrapper(config.vec_env_wrapper)
    if vec_wrapper is not None:
        venv = vec_wrapper(venv)
    vec_normalize = VecNormalize(venv, **config.normalize) if config.normalize else None
    venv = vec_normalize or venv
    if config.frame_stack > 1:
        venv = VecFrameStack(venv, config.frame_stack)
    return venv, vec_normalize


def max_step_of(config) -> float | None:
    """The VecIncrementalAction max_step of a zoo config (None without the transform)."""
    from auv_env.rl import incremental_max_step

    return incremental_max_step(config.vec_env_wrapper)


def sb3_policy(model, vec_normalize, config):
    from auv_env.rl import SB3Policy

    return SB3Policy(model, vec_normalize, config.frame_stack, max_step_of(config))


def save_model(model, vec_normalize, config, directory: Path) -> None:
    """SB3's files (for resuming; they can run code when loaded) and the safe policy files."""
    from auv_env.rl.policy_file import export_sb3

    directory.mkdir(parents=True, exist_ok=True)
    model.save(directory / "model.zip")
    if vec_normalize is not None:
        vec_normalize.save(str(directory / "vecnormalize.pkl"))
    max_step = max_step_of(config)
    export_sb3(
        model,
        vec_normalize,
        frame_stack=config.frame_stack,
        action_transform="none" if max_step is None else "incremental",
        max_step=max_step,
    ).save(directory)


class PeriodicEvaluation:
    """Evaluate the current policy on fixed held-out ``random`` seeds (the env's own reward: the
    learning curve) and with the benchmark score on the tuning episodes
    (``auv_bench.tuning.tuning_score``: the checkpoint choice, as every choice of the
    benchmark), keep the best-scoring model, and write SB3's ``eval/evaluations.npz`` layout."""

    def __init__(
        self, model, vec_normalize, config, run_dir: Path, seeds, freq: int, tuning_s=None
    ) -> None:
        from auv_bench.protocol import tuning_episodes_for

        # an agent trained on randomised buoyancy or hydrodynamics is chosen on that too
        episodes = tuning_episodes_for(getattr(config, "env_kwargs", None))
        self.episodes = episodes.shortened(tuning_s) if tuning_s else episodes
        self.model, self.vec_normalize, self.config = model, vec_normalize, config
        self.run_dir, self.seeds, self.freq = run_dir, list(seeds), int(freq)
        self.history: list[dict[str, Any]] = []
        self._returns: list[np.ndarray] = []
        self._last = 0

    def maybe_evaluate(self, num_timesteps: int) -> None:
        if num_timesteps - self._last >= self.freq:
            self.evaluate_now()

    def _policy(self):
        """The policy to evaluate now (raw observations in, the SB3 ``predict`` interface)."""
        return sb3_policy(self.model, self.vec_normalize, self.config)

    def _save(self, policy, directory: Path) -> None:
        """Keep the current model in ``directory`` (a new best)."""
        save_model(self.model, self.vec_normalize, self.config, directory)

    def _extra(self, policy, steps: int) -> dict[str, Any]:
        """More entries of the evaluation's row (none here)."""
        return {}

    def evaluate_now(self) -> None:
        from auv_env.rl import evaluate_returns_batched

        steps = int(self.model.num_timesteps)
        if self.history and self.history[-1]["timesteps"] == steps:
            return
        self._last = steps
        policy = self._policy()
        from auv_bench.controllers import ControllerSpec, observation_kwargs
        from auv_bench.tuning import tuning_score

        # an oracle observes its privileged entries in every evaluation too
        seen = observation_kwargs(getattr(self.config, "env_kwargs", None))
        returns = evaluate_returns_batched(policy, self.seeds, env_kwargs=seen or None)
        spec = ControllerSpec("checkpoint", lambda env, run: policy, env_kwargs=seen)
        score = tuning_score(spec, episodes=self.episodes)["score"]
        row = {
            "timesteps": steps,
            "mean_reward": round(float(np.mean(returns)), 2),
            "std_reward": round(float(np.std(returns)), 2),
            "tuning_score": round(float(score), 6),
        }
        extra = self._extra(policy, steps)
        row.update(extra)
        if not self.history or row["tuning_score"] > max(r["tuning_score"] for r in self.history):
            self._save(policy, self.run_dir / "best")
        self.history.append(row)
        self._returns.append(returns)
        (self.run_dir / "eval").mkdir(exist_ok=True)
        np.savez(
            self.run_dir / "eval" / "evaluations.npz",
            timesteps=np.array([r["timesteps"] for r in self.history]),
            results=np.array(self._returns),
        )
        print(
            f"  eval at {steps}: {row['mean_reward']:.1f} +- {row['std_reward']:.1f}, tuning "
            f"score {row['tuning_score']:.4f}" + "".join(f", {k} {v}" for k, v in extra.items()),
            flush=True,
        )

    def best_row(self) -> dict[str, Any]:
        if not self.history:
            return {}
        best = max(self.history, key=lambda r: r["tuning_score"])
        return {
            "at_timesteps": best["timesteps"],
            "eval_mean_reward": best["mean_reward"],
            "tuning_score": best["tuning_score"],
        }


class StudentEvaluation(PeriodicEvaluation):
    """:class:`PeriodicEvaluation` of an RMA student (:class:`auv_env.rl.rma.Distillation`) in
    its safe form, the policy that ships: the same learning curve and checkpoint choice, and
    the latent error on held-out episodes of the teacher's distribution (``latent_mse``, on the
    evaluation seeds; :func:`auv_env.rl.rma.heldout_latent_error`)."""

    def __init__(self, distillation, config, run_dir: Path, seeds, freq: int, tuning_s=None):
        super().__init__(distillation, None, config, run_dir, seeds, freq, tuning_s)
        #: the held-out latent error at each evaluation's env steps
        self.heldout: dict[int, dict[str, float]] = {}

    def _policy(self):
        return self.model.student.to_numpy()

    def _save(self, policy, directory: Path) -> None:
        policy.save(directory)

    def _extra(self, policy, steps: int) -> dict[str, Any]:
        from auv_env.rl.rma import heldout_latent_error

        self.heldout[steps] = heldout_latent_error(policy, self.model.teacher, self.seeds)
        return {"latent_mse": round(self.heldout[steps]["latent_mse"], 8)}


def _teacher_checksums(config: Any, teacher: Any) -> str | dict[str, str]:
    """The checksum of the teacher's weights; with ``teacher_seed: own``, those of every seed
    of the teacher's folder (seed -> checksum), which every student seed shares."""
    from auv_env.rl.rma import OWN_SEED, load_teacher

    if config.teacher_seed != OWN_SEED:
        return teacher.weights_sha256
    from auv_env.rl import load_metadata, resolve_agent_path

    seeds = sorted(
        int(s["seed"]) for s in load_metadata(resolve_agent_path(config.teacher))["training_seeds"]
    )
    return {str(k): load_teacher(config.teacher, k).weights_sha256 for k in seeds}


def train_student(settings: dict[str, Any], entry: dict[str, Any]) -> dict[str, Any]:
    """Distil one seed of an RMA student (an entry with ``distill: rma``,
    ``hyperparams/ppo_rma.yml``; :class:`auv_env.rl.rma.Distillation`) and return its record,
    as :func:`train_one` does for an SB3 agent.

    The run folder holds the best student (the best tuning score on the agent's tuning
    episodes, as every agent's kept checkpoint) and the final one in the safe format,
    ``checkpoints/``, the periodic evaluations (``eval/evaluations.npz``), the loss curve as a
    TensorBoard and CSV log (``tb/``) and ``record.json``, whose ``distillation`` entry has the
    teacher, the loss curve and the kept student's held-out latent error. The student's
    ``hyperparameters`` are the entry plus the teacher's ``env_kwargs`` less the privileged
    entries (what it observes: its evaluations and the choice of its shipped seed give it the
    sensor entries alone, on the adaptive tuning episodes) and the checksum of the teacher's
    weights (``teacher_weights_sha256``).
    """
    from types import SimpleNamespace

    from auv_env.rl.policy_file import load_policy_file
    from auv_env.rl.rma import Distillation, DistillSettings

    agent, seed = settings["agent"], settings["seed"]
    if entry.get("distill") != "rma":
        raise ValueError(
            f"{settings['hyperparams']}: distill={entry.get('distill')!r} is not known; "
            "allowed: 'rma'"
        )
    if settings["vec"] != "batched":
        raise ValueError(
            f"--vec {settings['vec']}: the RMA distillation steps the batched env only; use "
            "--vec batched (the default)"
        )
    config = DistillSettings.from_entry(entry)
    teacher = config.teacher_for(seed)
    n_envs = settings["n_envs"] or config.n_envs
    timesteps = settings["timesteps"] or config.n_timesteps
    run_dir = Path(settings["run_dir"])
    if run_dir.exists():
        shutil.rmtree(run_dir)
    run_dir.mkdir(parents=True)
    distillation = Distillation(teacher, config, seed, n_envs)
    seen = SimpleNamespace(env_kwargs=teacher.student_env_kwargs)
    evaluation = StudentEvaluation(
        distillation,
        seen,
        run_dir,
        settings["eval_seeds"],
        settings["eval_freq"],
        settings.get("tuning_duration_s"),
    )
    logger = _distillation_logger(run_dir / "tb" / f"{agent}_1")
    checkpoints = {"last": 0}
    start = time.perf_counter()

    def after_iteration(run: Distillation) -> None:
        row = run.loss_curve[-1]
        for key in ("rollout_mse", "fit_mse", "learning_rate"):
            logger.record(f"distill/{key}", row[key])
        if row["mean_episode_return"] is not None:
            logger.record("rollout/ep_rew_mean", row["mean_episode_return"])
        logger.record("time/fps", int(run.num_timesteps / (time.perf_counter() - start)))
        logger.dump(run.num_timesteps)
        if settings["verbose"]:
            print(f"  iteration {row['iteration']}: {row}", flush=True)
        evaluation.maybe_evaluate(run.num_timesteps)
        if run.num_timesteps - checkpoints["last"] >= settings["checkpoint_freq"]:
            checkpoints["last"] = run.num_timesteps
            path = run_dir / "checkpoints" / f"student_{run.num_timesteps}_steps"
            run.student.to_numpy().save(path)

    print(
        f"[{agent} seed {seed}] distilling {timesteps} env steps on {n_envs} envs (batched) "
        f"from the teacher {teacher.source}; writing {run_dir}",
        flush=True,
    )
    distillation.learn(timesteps, callback=after_iteration)
    wall_time = time.perf_counter() - start
    evaluation.evaluate_now()  # the final student is always evaluated
    distillation.student.to_numpy().save(run_dir / "final")
    distillation.close()
    logger.close()
    best_dir, which = run_dir / "best", "best"
    if not (best_dir / "policy.json").is_file():
        best_dir, which = run_dir / "final", "final"
    final_eval = evaluate_policy_dir(best_dir, settings["report_seeds"], None)
    best = evaluation.best_row()
    kept = best.get("at_timesteps", distillation.num_timesteps)
    heldout = evaluation.heldout.get(kept)
    if heldout is None:  # no periodic evaluation: the final student
        from auv_env.rl.rma import heldout_latent_error

        heldout = heldout_latent_error(load_policy_file(best_dir), teacher, settings["eval_seeds"])
    record = {
        "agent": agent,
        "algo": teacher.policy.algo,
        "seed": seed,
        "n_envs": n_envs,
        "timesteps": int(distillation.num_timesteps),
        "wall_time_s": round(wall_time, 1),
        "vec_env": settings["vec"],
        "selected_model": {"which": which, **best},
        "eval_seeds": settings["eval_seeds"],
        "eval_history": evaluation.history,
        "plateau": plateau(evaluation.history, int(distillation.num_timesteps)),
        "final_eval": {"seeds": settings["report_seeds"], **final_eval},
        # the student observes its teacher's distribution less the privileged entries; the
        # teacher's checksum (every teacher seed's, when each student seed has its own teacher
        # seed) makes --add-to refuse seeds distilled from another teacher
        "hyperparameters": {
            **entry,
            "env_kwargs": teacher.student_env_kwargs,
            "teacher_weights_sha256": _teacher_checksums(config, teacher),
        },
        "distillation": {
            "method": "rma",
            "teacher": {"folder": str(config.teacher), **teacher.record()},
            "loss_curve": distillation.loss_curve,
            "heldout": {"seeds": settings["eval_seeds"], **heldout},
        },
    }
    return _write_record(
        run_dir, record, settings, f", held-out latent error {heldout['latent_mse']:.5f}"
    )


def _write_record(run_dir: Path, record: dict, settings: dict, more: str) -> dict[str, Any]:
    """``record`` with the machine, the versions and the command, written to
    ``<run_dir>/record.json``; prints the run's last line (``more`` after its held-out return)."""
    record.update(hardware=hardware(), versions=versions(), command=settings["command"])
    path = run_dir / "record.json"
    path.write_text(json.dumps(record, indent=2) + "\n", encoding="utf-8")
    print(
        f"[{record['agent']} seed {record['seed']}] done in {record['wall_time_s']:.0f} s: "
        f"held-out return {record['final_eval']['mean_reward']:.1f}{more}; record {path}",
        flush=True,
    )
    return record


def _distillation_logger(folder: Path):
    """SB3's logger writing TensorBoard (when installed) and CSV files into ``folder``."""
    from stable_baselines3.common.logger import configure

    formats = ["csv"]
    try:
        import tensorboard  # noqa: F401

        formats.append("tensorboard")
    except ImportError:
        pass
    return configure(str(folder), formats)


def make_callbacks(evaluation: PeriodicEvaluation, run_dir: Path, n_envs: int, ckpt_freq: int):
    from stable_baselines3.common.callbacks import BaseCallback, CallbackList, CheckpointCallback

    class Evaluate(BaseCallback):
        def _on_step(self) -> bool:
            evaluation.maybe_evaluate(self.num_timesteps)
            return True

    checkpoints = CheckpointCallback(
        save_freq=max(ckpt_freq // n_envs, 1),
        save_path=str(run_dir / "checkpoints"),
        name_prefix="model",
        save_vecnormalize=True,
    )
    return CallbackList([Evaluate(), checkpoints])


PLATEAU_TOLERANCE = 0.02


def plateau(history: list[dict[str, Any]], total: int) -> dict[str, Any]:
    """Relative change of the evaluation return over the last 20 % of the budget: the mean of
    the evaluations in the last 10 % against those in the 10 % before the 80 % mark (a window
    that holds no evaluation takes the curve's linear interpolation at its middle).

    Flat means flat both ways: |change| below ``PLATEAU_TOLERANCE``. A curve that still climbs
    is not done, and one that falls has not settled either (shipping keeps each seed's best
    checkpoint, but a falling curve says the budget or the setting is off)."""
    if len(history) < 3:
        return {"relative_improvement": None, "note": "fewer than 3 evaluations"}
    steps = np.array([r["timesteps"] for r in history], dtype=float)
    means = np.array([r["mean_reward"] for r in history], dtype=float)

    def window(lo: float, hi: float) -> float:
        inside = (steps >= lo * total) & (steps <= hi * total)
        if inside.any():
            return float(np.mean(means[inside]))
        return float(np.interp(0.5 * (lo + hi) * total, steps, means))

    early, late = window(0.7, 0.8), window(0.9, 1.0)
    improvement = (late - early) / abs(early)
    return {
        "relative_improvement": round(float(improvement), 4),
        "mean_return_70_80pct": round(early, 2),
        "mean_return_90_100pct": round(late, 2),
        "flat": bool(abs(improvement) < PLATEAU_TOLERANCE),
    }


def evaluate_policy_dir(
    directory: Path, seeds: list[int], env_kwargs: dict[str, Any] | None = None
) -> dict[str, float]:
    """The safe policy in ``directory`` on held-out ``random`` episodes (one per seed), with
    the observation arguments ``env_kwargs`` it trained with (an oracle's)."""
    from auv_env.rl import evaluate_tracking
    from auv_env.rl.policy_file import load_policy_file

    policy = load_policy_file(directory)
    return evaluate_tracking(policy, seeds, env_kwargs=env_kwargs or None).summary()


# ---------------------------------------------------------------------- several seeds
def train_seeds(args: argparse.Namespace, agent: str) -> list[dict[str, Any]]:
    settings = [settings_of(args, agent, seed) for seed in args.seeds]
    if args.ray is None:
        return [train_one(s) for s in settings]
    import ray

    address = None if args.ray == "local" else args.ray
    if not ray.is_initialized():
        ray.init(
            address=address,
            include_dashboard=False,
            runtime_env={"env_vars": {"OMP_NUM_THREADS": "1", "NUMBA_NUM_THREADS": "1"}},
        )
    task = ray.remote(num_cpus=1)(train_one)
    return ray.get([task.remote(s) for s in settings])


def ship(
    agent: str, source: Path, target: Path, add: bool = False, setting_from: str | None = None
) -> dict[str, Any]:
    """Copy the best seed's selected policy from ``source`` (<run-dir>/<agent>) to ``target``.

    :param add: keep the seeds already shipped in ``target`` and add those of ``source`` (more
        seeds of the same setting, trained in another session or on another machine): the
        hyperparameters must be the same and no seed may be in both; the shipped seed is then
        chosen again among all of them
    :param setting_from: the search target whose searched setting the seeds' setting is built
        on, when it is not the agent's own (``metadata.json``'s ``setting_from``; the budgets table of
        :mod:`auv_bench.report` names it beside the agent's own search)
    """
    records = []
    for path in sorted(source.glob("seed*/record.json")):
        records.append(json.loads(path.read_text(encoding="utf-8")))
    if not records:
        raise SystemExit(f"--ship: no seed*/record.json under {source}; train first")
    if add:
        return _add_seeds(agent, records, source, target)
    best = max(records, key=lambda r: r["final_eval"]["mean_reward"])
    policy_dir = source / f"seed{best['seed']}" / best["selected_model"]["which"]
    if target.exists():
        shutil.rmtree(target)
    target.mkdir(parents=True)
    for name in ("policy.json", "policy.npz"):
        shutil.copyfile(policy_dir / name, target / name)
    for record in records:  # every training seed, for the comparison's spread over seeds
        seed_dir = source / f"seed{record['seed']}" / record["selected_model"]["which"]
        (target / "seeds" / f"seed{record['seed']}").mkdir(parents=True)
        for name in ("policy.json", "policy.npz"):
            shutil.copyfile(seed_dir / name, target / "seeds" / f"seed{record['seed']}" / name)
    metadata = {
        "agent": agent,
        "algo": best["algo"],
        "env_id": "AUVAttitude-v0",
        "shipped_seed": best["seed"],
        "selection": "replaced by choose_shipped_seed below",
        "format": "policy.json + policy.npz (auv_env.rl.policy_file); no pickle, no torch; "
        "seeds/seed<k>/ holds every training seed's policy",
        "training_seeds": [_seed_summary(r) for r in records],
        "hyperparameters": best["hyperparameters"],
        **({"setting_from": setting_from} if setting_from else {}),
        "command": best["command"],
        "commands": [r["command"] for r in records],
        "hardware": best["hardware"],
        "versions": best["versions"],
    }
    (target / "metadata.json").write_text(json.dumps(metadata, indent=2) + "\n", encoding="utf-8")
    from auv_bench.tuning import choose_shipped_seed

    # the shipped seed is the one with the best benchmark score on the tuning episodes
    metadata = json.loads((target / "metadata.json").read_text(encoding="utf-8"))
    metadata["shipped_seed"] = choose_shipped_seed(target)["shipped_seed"]
    print(f"[{agent}] shipped seed {metadata['shipped_seed']} to {target}", flush=True)
    return metadata


def _add_seeds(
    agent: str, records: list[dict[str, Any]], source: Path, target: Path
) -> dict[str, Any]:
    """:func:`ship` with ``add``: the new seeds join the shipped agent in ``target``."""
    meta_path = target / "metadata.json"
    if not meta_path.is_file():
        raise SystemExit(f"--add-to {target}: no metadata.json there (ship with --ship-to first)")
    meta = json.loads(meta_path.read_text(encoding="utf-8"))
    shipped = {int(s["seed"]) for s in meta["training_seeds"]}
    for record in records:
        if record["seed"] in shipped:
            raise SystemExit(
                f"--add-to {target}: seed {record['seed']} is shipped already "
                f"(shipped seeds {sorted(shipped)}); train other seeds"
            )
        if record["hyperparameters"] != meta["hyperparameters"]:
            raise SystemExit(
                f"--add-to {target}: seed {record['seed']} was trained with other "
                "hyperparameters than the shipped seeds; ship it as its own agent"
            )
    for record in records:
        seed_dir = source / f"seed{record['seed']}" / record["selected_model"]["which"]
        (target / "seeds" / f"seed{record['seed']}").mkdir(parents=True)
        for name in ("policy.json", "policy.npz"):
            shutil.copyfile(seed_dir / name, target / "seeds" / f"seed{record['seed']}" / name)
    meta["training_seeds"] = sorted(
        meta["training_seeds"] + [_seed_summary(r) for r in records], key=lambda s: s["seed"]
    )
    meta["commands"] = meta.get("commands", []) + [r["command"] for r in records]
    meta_path.write_text(json.dumps(meta, indent=2) + "\n", encoding="utf-8")
    from auv_bench.tuning import choose_shipped_seed

    chosen = choose_shipped_seed(target)["shipped_seed"]
    print(
        f"[{agent}] added seeds {[r['seed'] for r in records]} to {target}; shipped seed {chosen}",
        flush=True,
    )
    return json.loads(meta_path.read_text(encoding="utf-8"))


def _seed_summary(record: dict[str, Any]) -> dict[str, Any]:
    record = {**record, "plateau": plateau(record["eval_history"], record["timesteps"])}
    keys = (
        "seed",
        "timesteps",
        "wall_time_s",
        "n_envs",
        "vec_env",
        "selected_model",
        "plateau",
        "final_eval",
        "eval_seeds",
        "eval_history",
        "command",
    )
    summary = {k: record[k] for k in keys}
    if "distillation" in record:  # an RMA student: its teacher, loss curve and latent error
        summary["distillation"] = record["distillation"]
    return summary


# ---------------------------------------------------------------------- checking
#: the agents' names in the table, in its order
AGENT_LABELS = {
    "ppo": "PPO",
    "sac": "SAC",
    "ppo_history": "PPO with 5 s of history",
    "ppo_oracle": "PPO oracle (true parameters observed)",
    "ppo_rma": "RMA student of the oracle (5 s of history)",
    "ppo_adaptive": "adaptive PPO",
}


def _warm_started(meta: dict[str, Any]) -> str:
    """`` after <agent>'s seed`` for an agent whose file starts each seed from another agent's
    (``warm_start``; :mod:`auv_env.rl.warm_start`), `` of distillation from <agent>'s seed k``
    for an RMA student, else nothing."""
    params = meta.get("hyperparameters") or {}
    if params.get("distill"):
        from auv_bench.report import _teacher_seeds  # report imports nothing of training

        name = Path(str(params.get("teacher", ""))).name
        label = AGENT_LABELS.get(name, name).split(" (")[0]
        return f" of distillation from {label}'s {_teacher_seeds(meta)}"
    spec = params.get("warm_start")
    if not spec:
        return ""
    name = Path(str(spec["policy"])).name
    return f" after {AGENT_LABELS.get(name, name)}'s seed of its number"


def agents_table(folder: Path, names: list[str] | None = None) -> str:
    """The shipped agents as a Markdown table, from their ``metadata.json``: seeds, env steps
    and wall time per seed, each seed's held-out return (``final_eval``), the shipped seed and
    each seed's plateau (change of the evaluation return over the last 20 % of its budget;
    flat means below 2 % either way)."""
    from auv_env.rl import load_metadata

    if names is None:
        found = sorted(p.parent.name for p in Path(folder).glob("*/metadata.json"))
        names = [n for n in AGENT_LABELS if n in found] + [
            n for n in found if n not in AGENT_LABELS
        ]
    lines = [
        "| agent | training seeds | env steps per seed | wall time per seed | held-out return "
        "per seed (10 episodes) | shipped (best tuning score) | last-20 % change of the eval "
        "return | flat both ways |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name in names:
        meta = load_metadata(Path(folder) / name)
        seeds = sorted(meta["training_seeds"], key=lambda s: s["seed"])
        steps = sorted({s["timesteps"] for s in seeds})
        walls = [s["wall_time_s"] / 60 for s in seeds]
        flat = [s["plateau"].get("flat") for s in seeds]
        lines.append(
            "| "
            + " | ".join(
                [
                    AGENT_LABELS.get(name, name),
                    f"{len(seeds)} ({', '.join(str(s['seed']) for s in seeds)})",
                    ", ".join(f"{t / 1e6:.2f}M" for t in steps) + _warm_started(meta),
                    f"{min(walls):.0f}-{max(walls):.0f} min"
                    if round(min(walls)) != round(max(walls))
                    else f"{walls[0]:.0f} min",
                    ", ".join(f"{s['final_eval']['mean_reward']:.0f}" for s in seeds),
                    f"seed {meta['shipped_seed']}",
                    ", ".join(
                        f"{100 * s['plateau']['relative_improvement']:+.1f} %" for s in seeds
                    ),
                    f"{sum(map(bool, flat))} of {len(flat)}",
                ]
            )
            + " |"
        )
    return "\n".join(lines) + "\n"


def check(args: argparse.Namespace) -> int:
    """Evaluate every shipped agent (or --agent) on the report seeds, next to zero action."""
    from auv_bench.controllers import agent_observation_kwargs
    from auv_env.rl import RLPolicy, ZeroPolicy, evaluate_tracking, load_metadata

    names = args.agent or sorted(p.parent.name for p in args.agents.glob("*/policy.json"))
    if not names:
        print(f"no shipped agents under {args.agents}", file=sys.stderr)
        return 1
    if args.table is not None:
        args.table.write_text(agents_table(args.agents, args.agent), encoding="utf-8")
        print(f"wrote {args.table}")
        return 0
    rows = {"zero_action": evaluate_tracking(ZeroPolicy(), args.report_seeds).summary()}
    for name in names:
        directory = args.agents / name
        meta = load_metadata(directory)
        policy = RLPolicy.load(meta["algo"], directory)
        seen = agent_observation_kwargs(meta)
        rows[name] = evaluate_tracking(policy, args.report_seeds, env_kwargs=seen or None).summary()
        recorded = next(s for s in meta["training_seeds"] if s["seed"] == meta["shipped_seed"])
        same = recorded["final_eval"]["seeds"] == list(args.report_seeds)
        note = f"recorded {recorded['final_eval']['mean_reward']:.1f}" if same else ""
        print(
            f"[{name}] {directory}: seed {meta['shipped_seed']} of "
            f"{[s['seed'] for s in meta['training_seeds']]}; {note}"
        )
    print(f"random scenario, seeds {args.report_seeds}, 200 s episodes:")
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
    return 0


def hardware() -> dict[str, Any]:
    """The machine as measured when the record is written."""
    import torch

    model = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {
        "machine": platform.machine(),
        "cpu_model": model,
        "logical_cpus": os.cpu_count(),
        "load_average_1min": round(os.getloadavg()[0], 2) if hasattr(os, "getloadavg") else None,
        "torch_threads": torch.get_num_threads(),
        "device": "cpu",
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


def main(argv: list[str] | None = None) -> int:
    """``scripts/train_rl.py``: train, ship, or check the shipped agents."""
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    args = parse_args(argv)
    if not (args.train or args.ship_from):
        return check(args)
    for agent in args.agent:
        algo_of(agent)
        if args.train:
            records = train_seeds(args, agent)
            for r in records:
                print(
                    f"[{agent} seed {r['seed']}] {r['timesteps']} steps, {r['wall_time_s']} s, "
                    f"held-out return {r['final_eval']['mean_reward']:.1f}, plateau "
                    f"{r['plateau'].get('relative_improvement')}"
                )
        if args.ship_to is not None or args.add_to is not None:
            folder = args.add_to if args.add_to is not None else args.ship_to
            ship(
                agent,
                args.ship_from or args.run_dir / agent,
                folder,
                add=args.add_to is not None,
                setting_from=args.setting_from,
            )
        print(f"[{agent}] runs: {(args.ship_from or args.run_dir / agent).resolve()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
