"""The comparison on Ray gives the serial results; auv_bench.parallel keeps order and warms up once
per worker. Uses a local Ray of 2 CPUs."""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

ray = pytest.importorskip("ray")

from auv_bench.parallel import run_in_order  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
TIMING_COLUMNS = {"wall_s", "compute_us_per_step"}


@pytest.fixture(scope="module")
def local_ray():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray
    ray.shutdown()


def _warm_up() -> None:
    os.environ["TEST_RAY_WARM_UPS"] = str(int(os.environ.get("TEST_RAY_WARM_UPS", "0")) + 1)


def _slow_identity(index: int, delay_s: float) -> tuple[int, int, str]:
    time.sleep(delay_s)
    return index, os.getpid(), os.environ.get("TEST_RAY_WARM_UPS", "0")


def test_run_in_order_keeps_order_and_warms_up_once_per_worker(local_ray):
    # the early calls are the slow ones, so the later ones finish first on the other worker
    delays = [0.3, 0.2, 0.0, 0.0, 0.0, 0.0, 0.1, 0.0]
    calls = [(_slow_identity, (i, d)) for i, d in enumerate(delays)]
    results = list(run_in_order(calls, ray_address="", warm_up=_warm_up))
    assert [r[0] for r in results] == list(range(len(delays)))
    pids = {r[1] for r in results}
    assert 1 <= len(pids) <= 2 and os.getpid() not in pids
    assert {r[2] for r in results} == {"1"}  # one warm-up per worker process, not per call


def test_run_in_order_in_process_is_the_plain_loop():
    calls = [(divmod, (7, 2)), (pow, (2, 5))]
    assert list(run_in_order(calls)) == [(3, 1), 32]
    with pytest.raises(TypeError, match="calls must be"):
        run_in_order([(divmod, [7, 2])])


def _read_rows(path: Path) -> list[dict]:
    with open(path, newline="") as handle:
        return list(csv.DictReader(handle))


def _bench(*argv: str) -> None:
    """``auv-bench`` as a user runs it, with one BLAS thread: the MRAC's numpy products round
    differently with two threads than with one (Ray workers get one)."""
    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    proc = subprocess.run(
        [sys.executable, "-m", "auv_bench", "--no-progress", "--n-boot", "100", *argv],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env=env,
        timeout=900,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]


@pytest.mark.slow
def test_benchmark_on_ray_matches_serial(tmp_path):
    # the MRACs cover the builders, the search result and the compiled law; an RL agent covers
    # the training seeds; fixed gain is the score's reference
    controllers = ["rkhs-mrac (paper)", "rkhs-mrac (tuned)", "fixed-gain", "sac"]
    base = ["--quick", "--scenarios", "paper-exp2", "random", "--controllers", *controllers]
    _bench(*base, "--out", str(tmp_path / "serial"))
    _bench(*base, "--out", str(tmp_path / "ray"), "--ray")

    serial = _read_rows(tmp_path / "serial" / "metrics.csv")
    on_ray = _read_rows(tmp_path / "ray" / "metrics.csv")
    assert {(r["scenario"], r["controller"]) for r in serial} == {
        (s, c) for s in ("paper-exp2", "random") for c in controllers
    }
    assert len(serial) == len(on_ray) and list(serial[0]) == list(on_ray[0])
    for a, b in zip(serial, on_ray, strict=True):
        assert {k: v for k, v in a.items() if k not in TIMING_COLUMNS} == {
            k: v for k, v in b.items() if k not in TIMING_COLUMNS
        }
    summaries = [
        json.loads((tmp_path / name / "summary.json").read_text()) for name in ("serial", "ray")
    ]
    assert summaries[0]["aggregate"] == summaries[1]["aggregate"]
