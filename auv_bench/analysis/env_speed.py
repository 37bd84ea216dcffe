"""Benchmark AUVAttitude-v0 against baselines measured in the same run; prints Markdown tables.

1. microseconds per ``step`` of ``gym.make("AUVAttitude-v0")`` and of ``gym.make("CartPole-v1")``;
1b. microseconds per episode start (``reset``) of the single env and, per sub-env, of a batched
   env;
2. the compiled RK4 control period per vehicle, a block of 16 vehicles (SIMD across them) against
   blocks of one (the scalar code path), one thread;
3. env-steps per second of the batched env (``gym.make_vec("AUVAttitude-v0", n)``) next to
   Gymnasium's ``SyncVectorEnv`` over the same env and CartPole's own vector env;
3b. where a batched step's time goes at the largest size, one thread: the whole ``step``, its
   compiled call alone (so the rest is the step's Python), and the RK4 substeps of the same
   blocks alone (so the rest of the compiled call is the measurement, checks, reward,
   observation and diagnostics), timed in windows alternating with those of 2's full-block
   limit, so that the target's share of that limit compares two figures taken under the same
   load (3's env-steps per second are timed in windows of their own, minutes apart on a shared
   machine);
4. stable-baselines3 PPO training throughput with ``DummyVecEnv`` of single envs and with the
   batched adapter (``auv_env.rl.sb3_vec``), one torch thread, CPU.

Random actions (drawn before timing), JIT warm-up excluded, each figure the best of
``--repeats`` timed windows (the machine may be shared: compare the ratios, which are measured
in the same run, rather than the absolute figures).

    python scripts/bench_env.py            # full (about two minutes)
    python scripts/bench_env.py --quick    # a few seconds per figure, smaller sizes
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np

import auv_env  # noqa: F401  (registers AUVAttitude-v0)

ENV_ID = "AUVAttitude-v0"


@dataclass(frozen=True)
class Settings:
    """Sizes and time budgets of one run."""

    window_s: float  # length of one timed window
    repeats: int  # timed windows per figure (the best is reported)
    sizes: tuple[int, ...]  # numbers of envs of the vector-env table
    sb3_sizes: tuple[int, ...]  # numbers of envs of the SB3 table
    sb3_timesteps: int  # env steps per PPO learn() run


FULL = Settings(
    window_s=1.0, repeats=3, sizes=(1, 64, 256, 1024), sb3_sizes=(8, 64), sb3_timesteps=32_768
)
QUICK = Settings(
    window_s=0.2, repeats=1, sizes=(1, 64, 256), sb3_sizes=(8, 64), sb3_timesteps=4_096
)


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="short windows, fewer sizes")
    parser.add_argument(
        "--sizes",
        type=int,
        nargs="+",
        default=None,
        help="numbers of envs of the vector-env table (default 1 64 256 1024)",
    )
    parser.add_argument("--no-sb3", action="store_true", help="skip the SB3 training table")
    parser.add_argument(
        "--out",
        type=Path,
        default=None,
        help="also write the printed tables to this Markdown file (docs/performance.md "
        "includes results/bench_env.md)",
    )
    parser.add_argument(
        "--runs",
        type=int,
        default=1,
        help="measure this many times (the tables are the last "
        "run's; a table gives every run's three target ratios and their medians)",
    )
    args = parser.parse_args(argv)
    if args.runs < 1:
        parser.error(f"--runs must be >= 1, got {args.runs}")
    if args.sizes is not None and not all(n >= 1 for n in args.sizes):
        parser.error(f"--sizes must be positive numbers of envs, got {args.sizes}")
    if args.out is not None and not args.out.parent.is_dir():
        parser.error(f"--out {args.out}: the folder {args.out.parent} does not exist")
    return args


# ---------------------------------------------------------------------- timing
def best_rate(step: Callable[[int], None], settings: Settings, min_calls: int = 3) -> float:
    """Calls per second of ``step(k)`` (k = call counter), best of the timed windows."""
    return interleaved_rates([step], settings, min_calls)[0]


def _single_env_stepper(env_id: str) -> tuple[Callable[[int], None], Callable[[], None]]:
    """(step(k), close) of gym.make(env_id) under fixed random actions, resetting at episode
    ends, warmed up (JIT, first-step checks)."""
    env = gym.make(env_id)
    env.reset(seed=0)
    env.action_space.seed(0)
    actions = [env.action_space.sample() for _ in range(1024)]

    def step(k: int) -> None:
        _, _, terminated, truncated, _ = env.step(actions[k % 1024])
        if terminated or truncated:
            env.reset()

    for k in range(20):
        step(k)
    return step, env.close


def interleaved_rates(
    steps: list[Callable[[int], None]],
    settings: Settings,
    min_calls: int = 3,
    before: list[Callable[[], None]] | None = None,
) -> list[float]:
    """Calls per second of each ``step(k)``, best of ``settings.repeats`` windows each, the
    windows of the different steps taken in turn (so that a change of the machine's load
    between them hits all of them alike); ``before[j]()`` runs ahead of each window of step j."""
    best = [0.0] * len(steps)
    for _ in range(settings.repeats):
        for j, step in enumerate(steps):
            if before is not None:
                before[j]()
            calls, start = 0, time.perf_counter()
            while True:
                step(calls)
                calls += 1
                elapsed = time.perf_counter() - start
                if elapsed >= settings.window_s and calls >= min_calls:
                    break
            best[j] = max(best[j], calls / elapsed)
    return best


def single_env_step_us(env_id: str, settings: Settings) -> float:
    """Microseconds per step of gym.make(env_id), resetting at episode ends."""
    step, close = _single_env_stepper(env_id)
    rate = best_rate(step, settings, min_calls=100)
    close()
    return 1e6 / rate


def vector_env_steps_per_s(make: Callable[[], gym.vector.VectorEnv], settings: Settings) -> float:
    """Env-steps per second (vector steps x num_envs) of a vector env under random actions."""
    envs = make()
    envs.reset(seed=0)
    envs.action_space.seed(0)
    actions = [envs.action_space.sample() for _ in range(16)]
    for k in range(3):  # warm-up
        envs.step(actions[k])
    rate = best_rate(lambda k: envs.step(actions[k % 16]), settings)
    n = envs.num_envs
    envs.close()
    return rate * n


# ---------------------------------------------------------------------- tables
def single_env_table(settings: Settings, results: dict[str, float]) -> list[str]:
    auv_step, auv_close = _single_env_stepper(ENV_ID)
    cart_step, cart_close = _single_env_stepper("CartPole-v1")
    auv_rate, cart_rate = interleaved_rates([auv_step, cart_step], settings, min_calls=100)
    auv_close()
    cart_close()
    auv, cartpole = 1e6 / auv_rate, 1e6 / cart_rate
    results["single_ratio"] = auv / cartpole
    return [
        "| single env, gym.make | us per step | ratio to CartPole-v1 |",
        "|---|---:|---:|",
        f"| {ENV_ID} (10 RK4 substeps of a 6-DOF model) | {auv:.1f} | {auv / cartpole:.2f}x |",
        f"| CartPole-v1 | {cartpole:.1f} | 1.00x |",
    ]


def _rk4_block_driver():
    """A compiled loop of RK4 control periods over one block, so that the timing excludes
    Python's call overhead; the block is restored before every period."""
    from numba import njit

    from auv_env.dynamics.model import rk4_block

    @njit
    def periods(start, sb, pb, ab, work, n, dt, n_sub, repeats):
        for _ in range(repeats):
            sb[:] = start
            rk4_block(sb, pb, ab, n, dt, n_sub, work)

    return periods


#: RK4 control periods per call of the full-block driver (:func:`_full_block`)
_BLOCK_REPEATS = 50


def _full_block():
    """``(periods, per_call)``: ``periods(n)`` runs :data:`_BLOCK_REPEATS` control periods of
    lanes 0..n-1 of one block of 16 randomised vehicles (the full-block limit when n = 16), and
    ``per_call`` is the vehicle-periods of a full-block call."""
    from auv_env.dynamics.model import LANES, new_block, pack_lane

    env = gym.make(ENV_ID, hydro_perturbation=0.2).unwrapped
    rng = np.random.default_rng(0)
    sb, pb, ab, _, work = new_block()
    for lane in range(LANES):
        env.reset(seed=lane)
        fins = rng.uniform(-0.3, 0.3, 4)
        pack_lane(lane, env._state, env._pv, env._beta, env._thrust, fins, 0.0, sb, pb, ab)
    start = sb.copy()
    driver = _rk4_block_driver()
    dt, n_sub = env.physics_dt, env.n_substeps
    driver(start, sb, pb, ab, work, LANES, dt, n_sub, 1)  # compile

    def periods(n: int) -> None:
        driver(start, sb, pb, ab, work, n, dt, n_sub, _BLOCK_REPEATS)

    return periods, LANES * _BLOCK_REPEATS


#: sub-envs of the batched env whose episode starts the episode-start table times
START_BATCH = 64


def episode_start_table(settings: Settings, results: dict[str, float]) -> list[str]:
    """Microseconds per episode start (scenario draw, trim solve, initial state and the first
    observation) of the default task: the single env's ``reset()``, and the batched env's
    ``reset()`` of :data:`START_BATCH` sub-envs per sub-env, in alternating windows. A start is
    Python; at 1024 envs and 200 s episodes (2000 steps) its cost per vehicle-step is a start
    divided by 2000, beside the step's microsecond."""
    single = gym.make(ENV_ID)
    single.reset(seed=0)
    batched = gym.make_vec(ENV_ID, num_envs=START_BATCH)
    batched.reset(seed=0)
    single_rate, batched_rate = interleaved_rates(
        [lambda k: single.reset(), lambda k: batched.reset()], settings, min_calls=5
    )
    single.close()
    batched.close()
    single_us, batched_us = 1e6 / single_rate, 1e6 / (batched_rate * START_BATCH)
    results.update(start_single_us=single_us, start_batched_us=batched_us)
    return [
        "| episode start (`reset`), default task | us per sub-env |",
        "|---|---:|",
        f"| single env, `env.reset()` | {single_us:.0f} |",
        f"| batched env of {START_BATCH}, `envs.reset()` | {batched_us:.0f} |",
    ]


def simd_table(settings: Settings, results: dict[str, float]) -> list[str]:
    """Microseconds of one control period (the env's RK4 substeps) per vehicle: lanes 0..15 of
    a block at once against the same block one lane at a time (n = 1 is the scalar path)."""
    from auv_env.dynamics.model import LANES

    periods, per_call = _full_block()
    n_sub = gym.make(ENV_ID).unwrapped.n_substeps
    block = best_rate(lambda k: periods(LANES), settings)
    single = best_rate(lambda k: periods(1), settings)
    block_us = 1e6 / (block * per_call)
    single_us = 1e6 / (single * _BLOCK_REPEATS)
    results["block_us"] = block_us
    return [
        f"| one control period ({n_sub} RK4 substeps), 1 thread | us per vehicle | speed-up |",
        "|---|---:|---:|",
        f"| block of {LANES} vehicles (SIMD across vehicles) | {block_us:.2f} | "
        f"{single_us / block_us:.1f}x |",
        f"| block of 1 (the scalar path; the single env) | {single_us:.2f} | 1.0x |",
    ]


def _batched_rates(n: int, threads: tuple[int, ...], settings: Settings) -> list[float]:
    """Env-steps per second of one batched env of n vehicles on each numba thread count, the
    windows of the thread counts taken in turn."""
    import numba

    previous = numba.get_num_threads()
    envs = gym.make_vec(ENV_ID, num_envs=n)
    envs.reset(seed=0)
    envs.action_space.seed(0)
    actions = [envs.action_space.sample() for _ in range(16)]

    def step(k: int) -> None:
        envs.step(actions[k % 16])

    def on(count: int) -> Callable[[], None]:
        return lambda: numba.set_num_threads(count)

    try:
        for count in threads:  # warm-up, and the first launch of the thread pool
            on(count)()
            for k in range(3):
                step(k)
        rates = interleaved_rates(
            [step] * len(threads), settings, before=[on(count) for count in threads]
        )
    finally:
        numba.set_num_threads(previous)
        envs.close()
    return [rate * n for rate in rates]


def vector_env_table(settings: Settings, results: dict[str, float]) -> list[str]:
    """Batched env with one numba thread (like-for-like with the single-threaded sync env) and
    with all of numba's threads (the vehicles are independent, so the batch spreads over cores)."""
    import numba

    cores = numba.config.NUMBA_NUM_THREADS
    lines = [
        f"| num_envs | batched, 1 thread (env-steps/s) | batched, {cores} threads | "
        f"SyncVectorEnv of {ENV_ID} | batched / sync (1 thread) | batched / sync ({cores} threads) "
        "| CartPole-v1 vector env |",
        "|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for n in settings.sizes:
        one, many = _batched_rates(n, (1, cores), settings)
        sync = vector_env_steps_per_s(
            lambda n=n: gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="sync"), settings
        )
        cartpole = vector_env_steps_per_s(
            lambda n=n: gym.make_vec(
                "CartPole-v1", num_envs=n, vectorization_mode="vector_entry_point"
            ),
            settings,
        )
        results[f"batched_1_{n}"], results[f"batched_many_{n}"] = one, many
        lines.append(
            f"| {n} | {one:,.0f} | {many:,.0f} | {sync:,.0f} | {one / sync:.1f}x | "
            f"{many / sync:.1f}x | {cartpole:,.0f} |"
        )
    return lines


def _blocks_rk4_driver():
    """A compiled loop of one control period's RK4 over every block of a batch (each restored
    first), so that the timing is the RK4 of those blocks alone."""
    from numba import njit

    from auv_env.dynamics.model import rk4_block

    @njit
    def periods(starts, sbs, pbs, abs_, work, counts, dt, n_sub):
        for blk in range(starts.shape[0]):
            sbs[blk, :] = starts[blk]
            rk4_block(sbs[blk], pbs[blk], abs_[blk], counts[blk], dt, n_sub, work)

    return periods


def breakdown_table(settings: Settings, results: dict[str, float]) -> list[str]:
    """Microseconds per vehicle of one batched step at the largest size, one thread, three
    ways in alternating windows: ``step``; the compiled call it makes, on the same arrays; the
    RK4 substeps of the same blocks alone (from the vehicles' states and fins at the start)."""
    import numba

    from auv_env.dynamics.model import LANES, new_block, pack_lane
    from auv_env.physics_step import StepInputs, control_step_batch

    n = max(settings.sizes)
    previous = numba.get_num_threads()
    numba.set_num_threads(1)
    envs = gym.make_vec(ENV_ID, num_envs=n)
    try:
        envs.reset(seed=0)
        envs.action_space.seed(0)
        actions = [envs.action_space.sample() for _ in range(16)]
        for k in range(3):
            envs.step(actions[k])
        env = envs.unwrapped
        inputs = tuple(
            StepInputs(
                betas=env._betas_during,
                actions=np.asarray(actions[0], dtype=np.float64),
                commands=env._commands,
                noises=env._noise,
                prev_actions=env._prev_actions,
            )
        )
        blocks = (n + LANES - 1) // LANES
        sbs, pbs, abs_ = (np.empty((blocks, a.size)) for a in new_block()[:3])
        work = new_block()[4]
        counts = np.array([min(LANES, n - b * LANES) for b in range(blocks)], dtype=np.int64)
        for i in range(n):
            b, lane = divmod(i, LANES)
            pack_lane(lane, env._states[i], env._pvs[i], env._betas[i], env._thrusts[i],
                      env._states[i, 13:17], env._fin_taus[i], sbs[b], pbs[b], abs_[b],
                      env._fin_rates[i])  # fmt: skip
        starts = sbs.copy()
        periods = _blocks_rk4_driver()
        dt, n_sub = env._template.physics_dt, env._template.n_substeps
        periods(starts, sbs, pbs, abs_, work, counts, dt, n_sub)  # compile
        # the compiled call on copies of the env's arrays, so that the env's own vehicles
        # (stepped in the other windows) do not move between its steps; the results' new
        # arrays are the step's Python (one set is refilled here)
        args = (
            *(np.array(a) for a in env._step_vehicles),
            *(np.array(a) for a in inputs),
            *env._step_constants,
            *(np.array(a) for a in env._step_outputs),
            *(np.array(a) if isinstance(a, np.ndarray) else a for a in env._step_episodes),
            *env._new_results(),
            True,  # serial
        )
        full_block, per_call = _full_block()
        rates = interleaved_rates(
            [
                lambda k: envs.step(actions[k % 16]),
                lambda k: control_step_batch(*args),
                lambda k: periods(starts, sbs, pbs, abs_, work, counts, dt, n_sub),
                lambda k: full_block(LANES),
            ],
            settings,
        )
    finally:
        envs.close()
        numba.set_num_threads(previous)
    step_us, call_us, rk4_us = (1e6 / (rate * n) for rate in rates[:3])
    limit = 1e6 / (rates[3] * per_call)
    results.update(step_us=step_us, call_us=call_us, rk4_us=rk4_us, limit_us=limit)
    return [
        f"| batched step, {n} envs, 1 thread | us per vehicle | share of the step |",
        "|---|---:|---:|",
        f"| the full-block limit (the RK4 substeps of a block of {LANES}, as above) | "
        f"{limit:.3f} | {limit / step_us:.0%} |",
        f"| `step` | {step_us:.3f} | 100% |",
        f"| its Python (`step` minus the compiled call) | {step_us - call_us:.3f} | "
        f"{1 - call_us / step_us:.0%} |",
        f"| the compiled call | {call_us:.3f} | {call_us / step_us:.0%} |",
        f"| of which the RK4 substeps of its blocks alone ({rk4_us / limit:.2f}x the full-block "
        f"limit) | {rk4_us:.3f} | "
        f"{rk4_us / step_us:.0%} |",
        f"| of which the rest (measurement, checks, reward, observation, diagnostics) | "
        f"{call_us - rk4_us:.3f} | {(call_us - rk4_us) / step_us:.0%} |",
    ]


def target_lines(results: dict[str, float]) -> list[str]:
    """The three same-run ratios the env is held to (docs/performance.md)."""
    import numba

    cores = numba.config.NUMBA_NUM_THREADS
    lines = [
        f"single env / CartPole-v1 time per step: {results['single_ratio']:.2f}x (target <= 2)"
    ]
    n = max(int(key.rsplit("_", 1)[1]) for key in results if key.startswith("batched_1_"))
    one, many = results[f"batched_1_{n}"], results[f"batched_many_{n}"]
    step, limit = 1e6 / results["step_us"], 1e6 / results["limit_us"]
    lines.append(
        f"batched, {n} envs, 1 thread: {step:,.0f} env-steps/s = {step / limit:.0%} of the "
        f"full-block limit {limit:,.0f}/s (1 / {results['limit_us']:.2f} us), the two timed in "
        "alternating windows (target >= 80%)"
    )
    lines.append(
        f"batched, {n} envs, {cores} threads / 1 thread: {many / one:.2f}x "
        f"(layer {numba.threading_layer()}; target >= 1.7)"
    )
    return lines


def ppo_throughput(
    make_env: Callable[[], object], n_envs: int, timesteps: int
) -> tuple[float, float]:
    """(env-steps/s over the whole learn(), env-steps/s while collecting rollouts) of PPO."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback

    class RolloutTimer(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.rollout_s, self._start = 0.0, 0.0

        def _on_rollout_start(self) -> None:
            self._start = time.perf_counter()

        def _on_rollout_end(self) -> None:
            self.rollout_s += time.perf_counter() - self._start

        def _on_step(self) -> bool:
            return True

    env = make_env()
    n_steps = max(2048 // n_envs, 16)  # 2048 samples per rollout
    model = PPO(
        "MlpPolicy",
        env,
        n_steps=n_steps,
        batch_size=256,
        n_epochs=4,
        device="cpu",
        seed=0,
        verbose=0,
    )
    model.learn(n_steps * n_envs)  # warm-up: JIT, torch kernels
    timer = RolloutTimer()
    start = time.perf_counter()
    model.learn(timesteps, callback=timer, reset_num_timesteps=True)
    total_s = time.perf_counter() - start
    steps = model.num_timesteps
    env.close()
    return steps / total_s, steps / timer.rollout_s


def sb3_table(settings: Settings) -> list[str]:
    import torch
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv

    from auv_env.rl.sb3_vec import make_sb3_vec_env

    torch.set_num_threads(1)
    lines = [
        "| PPO, n_envs | DummyVecEnv learn() env-steps/s | batched learn() | speed-up | "
        "DummyVecEnv rollout env-steps/s | batched rollout | speed-up |",
        "|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for n in settings.sb3_sizes:
        dummy = ppo_throughput(
            lambda n=n: make_vec_env(ENV_ID, n_envs=n, seed=0, vec_env_cls=DummyVecEnv),
            n,
            settings.sb3_timesteps,
        )
        batched = ppo_throughput(lambda n=n: make_sb3_vec_env(n, seed=0), n, settings.sb3_timesteps)
        lines.append(
            f"| {n} | {dummy[0]:,.0f} | {batched[0]:,.0f} | {batched[0] / dummy[0]:.1f}x"
            f" | {dummy[1]:,.0f} | {batched[1]:,.0f} | {batched[1] / dummy[1]:.1f}x |"
        )
    return lines


def header() -> list[str]:
    import numba

    return [
        f"python {platform.python_version()}, numpy {np.__version__}, numba "
        f"{numba.__version__}, gymnasium {gym.__version__}, {platform.machine()}, "
        f"{os.cpu_count()} logical CPUs; one process; torch and BLAS 1 thread; numba threads "
        "as stated per column"
    ]


def main(argv: list[str] | None = None) -> None:
    """``scripts/bench_env.py``."""
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    args = parse_args(argv)
    settings = QUICK if args.quick else FULL
    if args.sizes:
        settings = Settings(
            settings.window_s,
            settings.repeats,
            tuple(args.sizes),
            settings.sb3_sizes,
            settings.sb3_timesteps,
        )
    blocks = [header()]

    def show(lines: list[str]) -> None:
        blocks.append(lines)
        print("\n".join(lines) + "\n", flush=True)

    print("\n".join(header()) + "\n", flush=True)
    runs: list[dict[str, float]] = []
    for k in range(args.runs):
        results: dict[str, float] = {}
        tables = [
            t(settings, results)
            for t in (single_env_table, episode_start_table, simd_table, vector_env_table)
        ]
        tables.append(breakdown_table(settings, results))
        runs.append(results)
        if k == args.runs - 1:  # the tables of the last run
            for lines in tables:
                show(lines)
    show([f"- {line}" for line in target_lines(runs[-1])])
    if args.runs > 1:
        show(runs_table(runs))
    if not args.no_sb3:
        show(sb3_table(settings))
    if args.out is not None:
        command = "python scripts/bench_env.py " + " ".join(sys.argv[1:] if argv is None else argv)
        text = "\n\n".join("\n".join(b) for b in blocks)
        args.out.write_text(f"Command: `{command.strip()}`\n\n{text}\n", encoding="utf-8")


def runs_table(runs: list[dict[str, float]]) -> list[str]:
    """The three same-run ratios of every run (``--runs``) and their medians."""
    import numba

    n = max(int(key.rsplit("_", 1)[1]) for key in runs[0] if key.startswith("batched_1_"))
    cores = numba.config.NUMBA_NUM_THREADS
    rows = [
        ("single env / CartPole-v1 time per step (<= 2x)", "{:.2f}x",
         [r["single_ratio"] for r in runs]),
        (f"batched, {n} envs, 1 thread, share of the full-block limit (>= 80 %)", "{:.0%}",
         [r["limit_us"] / r["step_us"] for r in runs]),
        (f"batched, {n} envs, {cores} threads / 1 thread (>= 1.7x)", "{:.2f}x",
         [r[f"batched_many_{n}"] / r[f"batched_1_{n}"] for r in runs]),
    ]  # fmt: skip
    head = " | ".join(f"run {k + 1}" for k in range(len(runs)))
    lines = [
        f"| same-run ratio (target) | {head} | median |",
        "|---|" + "---:|" * (len(runs) + 1),
    ]
    for label, fmt, values in rows:
        cells = " | ".join(fmt.format(v) for v in values)
        lines.append(f"| {label} | {cells} | {fmt.format(float(np.median(values)))} |")
    return lines


if __name__ == "__main__":
    main()
