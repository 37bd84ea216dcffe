"""RL pipelines beyond one process: the registration form for worker processes, fork safety of
the batched env (numba's threading layer), concurrent use from threads, and the batched env's
close() after a failed constructor (Gymnasium 1.2's ``VectorEnv.__del__``).

The fork and thread checks run in a fresh interpreter each: the threading layer is chosen once
per process, and a failure there kills the process."""

from __future__ import annotations

import os
import platform
import subprocess
import sys
import tempfile
import textwrap

import numpy as np
import pytest

from auv_env import AUVAttitudeVectorEnv

TIMEOUT_S = 600  # generous: a fresh interpreter on a loaded machine; the limit is for hangs


def _run(script: str, *args: str, **env_vars: str) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_THREADING_LAYER"}
    env.update(env_vars)
    with tempfile.TemporaryDirectory() as folder:
        # a script file rather than -c, so that spawn and forkserver children can import it
        path = os.path.join(folder, "script.py")
        with open(path, "w", encoding="utf-8") as handle:
            handle.write(textwrap.dedent(script))
        return subprocess.run(
            [sys.executable, path, *args],
            capture_output=True,
            text=True,
            timeout=TIMEOUT_S,
            env=env,
        )


def test_fresh_process_needs_the_module_prefixed_id():
    # what a SubprocVecEnv / RLlib worker sees: gymnasium imported, auv_env never imported
    result = _run(
        """
        import gymnasium as gym
        try:
            gym.make("AUVAttitude-v0")
        except gym.error.NameNotFound:
            print("plain id: NameNotFound")
        env = gym.make("auv_env:AUVAttitude-v0")
        print("prefixed id:", type(env.unwrapped).__name__)
        """
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.split("\n")[:2] == [
        "plain id: NameNotFound",
        "prefixed id: AUVAttitudeEnv",
    ]


def test_subproc_vec_env_spawn_with_prefixed_id_matches_dummy():
    sb3 = pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.env_util import make_vec_env

    env_id = "auv_env:AUVAttitude-v0"
    kwargs = {"scenario": "random", "sensor_noise": 1.0}
    actions = np.random.default_rng(0).uniform(-1, 1, (5, 2, 3)).astype(np.float32)
    runs = []
    for vec_env_cls, vec_kwargs in (
        (sb3.common.vec_env.SubprocVecEnv, {"start_method": "spawn"}),
        (sb3.common.vec_env.DummyVecEnv, None),
    ):
        venv = make_vec_env(
            env_id, 2, seed=3, env_kwargs=kwargs, vec_env_cls=vec_env_cls, vec_env_kwargs=vec_kwargs
        )
        try:
            obs = [venv.reset()]
            obs += [venv.step(a)[0] for a in actions]
        finally:
            venv.close()
        runs.append(np.stack(obs))
    assert runs[0].shape == (6, 2, 18)
    assert not np.array_equal(runs[0][:, 0], runs[0][:, 1])  # seeds 3 and 4 differ
    np.testing.assert_array_equal(runs[0], runs[1])


FORK_SCRIPT = """
    import multiprocessing as mp
    import sys
    import numba
    import numpy as np
    import gymnasium as gym
    import auv_env

    # large enough for numba's threads (auv_env.vector_env.PARALLEL_MIN_ENVS)
    N = max(40, auv_env.vector_env.PARALLEL_MIN_ENVS + 8)

    def rollout():
        env = gym.make_vec("AUVAttitude-v0", num_envs=N, sensor_noise=1.0)
        env.reset(seed=7)
        actions = np.random.default_rng(1).uniform(-1, 1, (8, N, 3))
        for a in actions:
            obs = env.step(a)[0]
        return obs.astype(np.float64).sum()

    def child(queue):
        queue.put(rollout())

    if __name__ == "__main__":
        numba.set_num_threads(2)
        parent = rollout()
        ctx = mp.get_context(sys.argv[1] if len(sys.argv) > 1 else "fork")
        queue = ctx.Queue()
        proc = ctx.Process(target=child, args=(queue,))
        proc.start()
        proc.join(500)
        result = queue.get(timeout=10) if proc.exitcode == 0 else None
        print(numba.threading_layer(), proc.exitcode, result == parent)
"""


@pytest.mark.parametrize("start_method", ["fork", "spawn", "forkserver"])
def test_workers_after_stepping_the_batched_env_on_two_threads(start_method):
    # the parent steps the batched env on numba's threads, then starts a worker that does too
    result = _run(FORK_SCRIPT, start_method)
    assert result.returncode == 0, result.stderr
    layer, exitcode, same = result.stdout.split()
    assert layer in ("workqueue", "tbb"), result.stdout  # auv_env's fork-safe choice
    assert (exitcode, same) == ("0", "True"), result.stderr


def test_the_default_install_runs_the_batched_env_on_tbb():
    # TBB is a dependency wherever its wheel exists: numba's fork-safe layer that runs threads
    if platform.machine() not in ("x86_64", "AMD64"):
        pytest.skip("the tbb dependency has wheels for x86-64 only")
    result = _run(FORK_SCRIPT, "fork")
    assert result.returncode == 0, result.stderr
    assert result.stdout.split()[0] == "tbb", result.stdout


def _gnu_omp_available() -> bool:
    try:
        from numba.np.ufunc import omppool
    except ImportError:
        return False
    return getattr(omppool, "openmp_vendor", None) == "GNU"


@pytest.mark.skipif(not _gnu_omp_available(), reason="numba's GNU OpenMP layer is not available")
def test_fork_after_gnu_omp_raises_an_error_that_names_spawn():
    # a user who chose GNU OpenMP gets an exception in the child, not a SIGTERM
    result = _run(FORK_SCRIPT, NUMBA_THREADING_LAYER="omp")
    assert result.returncode == 0, result.stderr
    assert result.stdout.split() == ["omp", "1", "False"]
    assert "RuntimeError: this process was forked" in result.stderr
    assert "'spawn'" in result.stderr


def test_batched_envs_stepped_from_several_threads_take_turns():
    # numba releases the GIL in a parallel launch; workqueue aborts on concurrent launches
    result = _run(
        """
        import threading
        import numpy as np
        import gymnasium as gym
        import auv_env

        def run(out, k):
            env = gym.make_vec("AUVAttitude-v0", num_envs=48)
            env.reset(seed=0)
            for _ in range(200):
                obs = env.step(np.full((48, 3), 0.3))[0]
            out[k] = obs.astype(np.float64).sum()

        out = {}
        threads = [threading.Thread(target=run, args=(out, k)) for k in range(3)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        serial = {}
        run(serial, 0)
        print(len(out), len(set(out.values())), out[0] == serial[0])
        """
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.split() == ["3", "1", "True"]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [({"num_envs": 0}, "num_envs"), ({"num_envs": 2, "scenario": "nope"}, "scenario")],
)
def test_close_after_a_failed_constructor(kwargs, match):
    # Gymnasium 1.2's VectorEnv.__del__ calls close() on an object whose __init__ raised
    env = AUVAttitudeVectorEnv.__new__(AUVAttitudeVectorEnv)
    with pytest.raises(ValueError, match=match):
        env.__init__(**kwargs)
    env.close()
    assert env.closed
