"""RLlib smoke test: PPO (new API stack) on the native batched env, in one remote worker.

RLlib pins its own Gymnasium (1.2.2 for ray 2.x), so run this in a virtual environment of its
own, not in the one of the ``[rl]`` extra::

    python -m venv venv-rllib && . venv-rllib/bin/activate
    pip install -e . "ray[rllib]" "torch>=2.3,<2.14"
    python scripts/rllib_smoke.py

What it shows:

- the env id ``"auv_env:AUVAttitude-v0"``, which makes Gymnasium import ``auv_env`` (and so
  register the env) in the remote worker, a fresh process that never imported it;
- ``gym_env_vectorize_mode="vector_entry_point"``, which makes each worker build one
  :class:`~auv_env.vector_env.AUVAttitudeVectorEnv` of ``num_envs_per_env_runner`` vehicles
  (NEXT_STEP autoreset, as RLlib expects) instead of a ``SyncVectorEnv`` of single envs;
- ``env_config``: keyword arguments of the batched env.

It prints one line per training iteration and exits with status 1 if a check fails.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass


@dataclass
class Args:
    iterations: int = 2
    """PPO training iterations"""
    num_envs: int = 4
    """vehicles in the worker's batched env"""
    batch: int = 400
    """env steps per iteration"""


def parse_args() -> Args:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    for name, default in vars(Args()).items():
        parser.add_argument(f"--{name.replace('_', '-')}", type=int, default=default)
    return Args(**vars(parser.parse_args()))


def main(args: Args) -> int:
    import ray
    from ray.rllib.algorithms.ppo import PPOConfig

    start = time.perf_counter()
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    config = (
        PPOConfig()
        .environment(
            "auv_env:AUVAttitude-v0",  # the worker imports auv_env, which registers the id
            env_config={"scenario": "random", "max_episode_steps": 200},
        )
        .env_runners(
            num_env_runners=1,  # one remote worker process
            num_envs_per_env_runner=args.num_envs,
            gym_env_vectorize_mode="vector_entry_point",  # the native batched env
            rollout_fragment_length="auto",
        )
        .training(train_batch_size_per_learner=args.batch, minibatch_size=100, num_epochs=1)
        .debugging(seed=0)
    )
    algo = config.build_algo()
    ok = True
    try:
        for i in range(args.iterations):
            result = algo.train()
            runners = result["env_runners"]
            sampled = runners["num_env_steps_sampled_lifetime"]
            ret = runners.get("episode_return_mean", float("nan"))
            print(f"iteration {i + 1}: env steps sampled {sampled}, episode return mean {ret:.1f}")
            ok &= sampled >= (i + 1) * args.batch
        spaces = algo.env_runner_group.foreach_env_runner(
            lambda runner: (type(runner.env.unwrapped).__name__, runner.num_envs),
            local_env_runner=False,
        )
        print(f"remote worker env: {spaces[0][0]} with {spaces[0][1]} vehicles")
        ok &= spaces == [("AUVAttitudeVectorEnv", args.num_envs)]
    finally:
        algo.stop()
        ray.shutdown()
    print(f"{'ok' if ok else 'FAILED'} in {time.perf_counter() - start:.0f} s")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(parse_args()))
