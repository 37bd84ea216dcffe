"""Run controllers through the protocol's episodes: every episode of a scenario as one batch.

One job is one (scenario, controller, run): the scenario's test episodes (their seeds from
:func:`auv_bench.protocol.episode_seeds`) are the sub-envs of one native batched env
(:class:`auv_env.AUVAttitudeVectorEnv`, bit for bit the single env's episodes), and the policy
steps them together through its batched ``predict`` (one numpy forward pass for the RL agents,
the compiled MRAC law env after env). Each sub-env's time series is recorded until its episode
ends and scored with :func:`auv_bench.evaluation.episode_metrics`, the metrics every controller
shares. Jobs run in this process or as Ray tasks (``auv_bench.parallel.run_in_order``); a job
carries names and settings and builds its env and controller itself, so both ways give the same
rows (apart from the timing columns).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from auv_bench.controllers import ControllerSpec
from auv_bench.protocol import (
    FIN_RATE_LIMIT_DPS,
    SUITE,
    BenchScenario,
    episode_seeds,
    quick_options,
    scenario_named,
)

__all__ = ["Job", "design_env", "reference_matrices", "run_episodes", "run_job", "run_jobs"]

#: every time series recorded per step, from the batched env's info dict
_RECORDED = (
    "time_s",
    "euler_rates",
    "command",
    "tracking_error",
    "fins_rad",
    "applied_virtual_rad",
    "saturated",
    "buoyancy_fraction",
    "f_true",
)


@dataclass(frozen=True)
class Job:
    """One (scenario, controller, run) of the benchmark: all of the scenario's episodes."""

    scenario: str
    controller: ControllerSpec
    run: Any = None
    quick: bool = False
    keep_traces: tuple[int, ...] = ()  # episode seeds whose trace comes back (figures)

    def label(self) -> str:
        run = "" if self.run is None else f" (training seed {self.run})"
        return f"{self.scenario} / {self.controller.name}{run}"


_REFERENCE: dict[str, np.ndarray] = {}


def reference_matrices() -> tuple[np.ndarray, np.ndarray]:
    """(A_d, B_d) of the common reference model every controller is measured against (the
    MRAC's default reference model (7), exactly discretised over the 0.1 s step)."""
    if not _REFERENCE:
        import gymnasium as gym

        import auv_env  # noqa: F401
        import controllers

        env = gym.make("AUVAttitude-v0")
        reference = controllers.FixedGain.from_env(env).discrete_reference
        env.close()
        _REFERENCE.update(a_d=reference.a_d, b_d=reference.b_d_r)
    return _REFERENCE["a_d"], _REFERENCE["b_d"]


def design_env(scenario: BenchScenario, extra: Mapping[str, Any] | None = None) -> Any:
    """The env a factory gets (:mod:`auv_bench.controllers`): the scenario's, with the
    benchmark's fin servo, on the nominal vehicle when the scenario's vehicle is another, and
    the controller's own observation arguments ``extra`` (``ControllerSpec.env_kwargs``)."""
    import gymnasium as gym

    import auv_env  # noqa: F401

    kwargs = scenario.env_kwargs_with_servo()
    if scenario.design_env_kwargs is not None:
        kwargs = {**scenario.design_env_kwargs, "fin_rate_limit_dps": FIN_RATE_LIMIT_DPS}
    if scenario.design_vehicle:
        kwargs["vehicle"] = scenario.design_vehicle
    return gym.make("AUVAttitude-v0", **kwargs, **dict(extra or {}))


def _f_hat_batch(policy: Any, state: Any, obs: np.ndarray) -> np.ndarray:
    """f_hat(z) of every env of the batch at its current kernel input (zeros before the first
    step, as the coefficients start at zero)."""
    if state is None:
        return np.zeros((obs.shape[0], 3))
    z = policy.kernel_input(obs)
    k = policy.basis.kernel_matrix(z)  # (n, N)
    coef = np.asarray(state.coefficients_t)  # (n, 3, N): A^T
    ka = np.einsum("ijk,ik->ij", coef, k)
    return ka @ np.asarray(policy.basis.kernel.output_matrix).T


def run_job(job: Job) -> tuple[list[dict], dict[int, Any]]:
    """Every test episode of ``job``: one metrics row per episode seed (in seed order) and the
    traces of ``job.keep_traces``."""
    scenario = SUITE[job.scenario]
    seeds = episode_seeds(scenario, job.quick)
    options = quick_options(scenario) if job.quick else None
    return run_episodes(job.controller, job.run, job.scenario, seeds, options, job.keep_traces)


def run_episodes(
    controller: ControllerSpec,
    run: Any,
    scenario_name: str | BenchScenario,
    seeds: Sequence[int],
    options: dict[str, Any] | None = None,
    keep_traces: Sequence[int] = (),
) -> tuple[list[dict], dict[int, Any]]:
    """The episodes ``seeds`` of the suite's scenario ``scenario_name`` (or of a scenario
    given as a :class:`~auv_bench.protocol.BenchScenario`; reset ``options`` applied to each),
    stepped as one batch: one metrics row per seed and the kept traces. The seeds' purpose is
    the caller's to check (:func:`auv_bench.protocol.require_purpose`)."""
    from auv_bench.evaluation import Trace, episode_metrics
    from auv_env.vector_env import AUVAttitudeVectorEnv

    scenario = scenario_named(scenario_name) if isinstance(scenario_name, str) else scenario_name
    scenario_name = scenario.name
    n = len(seeds)
    if n == 0:
        raise ValueError("seeds must name at least one episode")
    design = design_env(scenario, controller.env_kwargs)
    try:
        policy = controller.build(design, run)
    finally:
        design.close()
    if hasattr(policy, "batch_matmul"):  # an MRAC: the whole batch's u(z) in one matrix product
        policy.batch_matmul = True
    estimates_f = getattr(policy, "basis", None) is not None and hasattr(policy, "kernel_input")
    env = AUVAttitudeVectorEnv(n, **scenario.env_kwargs_with_servo(), **controller.env_kwargs)
    try:
        obs, info = env.reset(seed=list(seeds), options=options)
        full_steps = np.array(env._episode_steps, dtype=int)  # the scenario's whole length
        records: dict[str, list[np.ndarray]] = {k: [np.array(info[k])] for k in _RECORDED}
        rewards = [np.zeros(n)]
        f_hats = [np.zeros((n, 3))] if estimates_f else []
        compute: list[float] = []
        running = np.ones(n, dtype=bool)
        length = np.zeros(n, dtype=int)  # steps taken by each episode
        terminated_at = np.zeros(n, dtype=bool)
        state, start = None, np.ones(n, dtype=bool)
        while running.any():
            t0 = time.perf_counter()
            action, state = policy.predict(
                obs, state=state, episode_start=start, deterministic=True
            )
            compute.append(time.perf_counter() - t0)
            start = ~running  # an ended sub-env is autoreset: its state starts afresh
            action = np.asarray(action, dtype=np.float32).reshape(n, -1)
            obs, reward, terminated, truncated, info = env.step(action)
            length += running
            for k in _RECORDED:
                records[k].append(np.array(info[k]))
            rewards.append(np.where(running, reward, 0.0))
            if estimates_f:
                f_hats.append(_f_hat_batch(policy, state, obs))
            terminated_at |= running & terminated
            running &= ~(terminated | truncated)
    finally:
        env.close()
    per_step_s = np.asarray(compute) / n  # the batch's predict time, per episode
    stacked = {k: np.stack(v, axis=0) for k, v in records.items()}
    reward_arr = np.stack(rewards, axis=0)
    f_arr = np.stack(f_hats, axis=0) if estimates_f else None
    a_d, b_d = reference_matrices()
    rows, traces = [], {}
    for i, seed in enumerate(seeds):
        t = int(length[i]) + 1  # rows 0..T: after reset, after each step
        command = np.unwrap(stacked["command"][:t, i], axis=0)
        trace = Trace(
            time_s=stacked["time_s"][:t, i]
            if stacked["time_s"].ndim == 2
            else stacked["time_s"][:t],
            attitude=command + stacked["tracking_error"][:t, i],
            rates=stacked["euler_rates"][:t, i],
            command=command,
            fins_rad=stacked["fins_rad"][:t, i],
            applied_rad=stacked["applied_virtual_rad"][:t, i],
            saturated=stacked["saturated"][:t, i],
            buoyancy=stacked["buoyancy_fraction"][:t, i],
            f_true=stacked["f_true"][:t, i],
            f_hat=None if f_arr is None else f_arr[:t, i],
            reward=reward_arr[:t, i],
            compute_s=per_step_s[: t - 1],
            terminated=bool(terminated_at[i]),
        )
        metrics = episode_metrics(trace, a_d, b_d)
        rows.append(
            {
                "scenario": scenario_name,
                "controller": controller.name,
                "seed": int(seed),
                "training_seed": "" if run is None else run,
                "full_steps": int(full_steps[i]),
                **metrics,
            }
        )
        if seed in keep_traces:
            traces[int(seed)] = trace
    return rows, traces


def _warm_up() -> None:
    """Load (or compile) the numba steps of the env and the MRAC once per Ray worker."""
    import gymnasium as gym

    import auv_env  # noqa: F401
    import controllers

    env = gym.make("AUVAttitude-v0")
    policy = controllers.RKHSMRAC.from_env(env, n_centers=27)
    obs, _ = env.reset(seed=0)
    state = None
    for _ in range(3):
        action, state = policy.predict(obs, state=state)
        obs, *_ = env.step(action)
    env.close()
    reference_matrices()


def _guarded(job: Job) -> tuple[list[dict], dict[int, Any]] | tuple[None, str]:
    try:
        return run_job(job)
    except FileNotFoundError as err:  # a reference controller's files are missing
        return None, str(err)


def run_jobs(
    jobs: Sequence[Job], ray_address: str | None = None, progress: bool = True
) -> tuple[list[dict], dict[tuple[str, str, Any, int], Any]]:
    """Every job, in order (in-process, or on Ray with ``ray_address``; see
    :func:`auv_bench.parallel.run_in_order`): all rows, and the kept traces keyed by
    (scenario, controller, run, seed). A progress bar on stderr counts episodes."""
    from auv_bench.parallel import run_in_order

    calls = [(_guarded, (job,)) for job in jobs]
    results = run_in_order(calls, ray_address=ray_address, warm_up=_warm_up)
    total = sum(len(episode_seeds(job.scenario, job.quick)) for job in jobs)
    bar = _progress(total, progress)
    rows, traces = [], {}
    try:
        for job, (job_rows, job_traces) in zip(jobs, results, strict=True):
            if job_rows is None:
                print(f"  skip {job.label()}: {job_traces}", file=sys.stderr)
                continue
            rows += job_rows
            for seed, trace in job_traces.items():
                traces[(job.scenario, job.controller.name, job.run, seed)] = trace
            mean = np.mean([r["episode_return"] for r in job_rows])
            bar.set_postfix_str(f"{job.label()}: mean return {mean:.0f}", refresh=False)
            bar.update(len(job_rows))
    finally:
        bar.close()
    return rows, traces


def _progress(total: int, enabled: bool) -> Any:
    from tqdm.auto import tqdm

    return tqdm(total=total, unit="episode", disable=not enabled, file=sys.stderr, leave=True)
