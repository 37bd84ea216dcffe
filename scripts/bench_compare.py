"""Speed-up of ``auv-bench --ray`` over the in-process benchmark, measured in the same run.

Runs one fixed subset of the benchmark (``--quick``; the four MRAC controllers and fixed gain
on four scenarios: 20 jobs) in-process, then on Ray,
checks that both wrote the same metrics apart from the timing columns, and prints the two wall
times and their ratio. The Ray time includes starting one actor per CPU and its warm-up, not ``ray.init``
(printed separately).

    python scripts/bench_compare.py               # a local Ray with this machine's CPUs
    python scripts/bench_compare.py --cpus 2      # a local Ray of 2 CPUs
    python scripts/bench_compare.py --ray auto    # a running cluster (ray start ...)
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import io
import os
import tempfile
import time
from pathlib import Path

SUBSET = [
    "--quick",
    "--controllers",
    "rkhs-mrac (paper)",
    "rkhs-mrac (tuned)",
    "classic-mrac",
    "fixed-gain",
    "--scenarios",
    "paper-exp1",
    "paper-like",
    "random",
    "buoyancy-2pct",
    "--no-progress",
]
TIMING_COLUMNS = ("compute_us_per_step",)


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--cpus", type=int, default=None, help="CPUs of the local Ray (default: all)")
    p.add_argument("--ray", default=None, metavar="ADDRESS", help="use this cluster instead")
    ns = p.parse_args(argv)
    if ns.cpus is not None and ns.cpus < 1:
        p.error(f"--cpus must be >= 1, got {ns.cpus}")
    if ns.cpus is not None and ns.ray is not None:
        p.error(f"--cpus {ns.cpus} sets up a local Ray; it cannot be combined with --ray {ns.ray}")
    return ns


def timed_compare(argv: list[str]) -> float:
    """Wall time of ``auv_bench.main(argv)``, its output kept out of the way."""
    from auv_bench import main as bench

    start = time.perf_counter()
    with contextlib.redirect_stdout(io.StringIO()):
        assert bench(argv) == 0
    return time.perf_counter() - start


def same_metrics(a: Path, b: Path) -> bool:
    """True if the two metrics.csv files agree in every column but the timing ones."""
    rows = []
    for path in (a, b):
        with open(path, newline="") as handle:
            rows.append(
                [
                    {k: v for k, v in r.items() if k not in TIMING_COLUMNS}
                    for r in csv.DictReader(handle)
                ]
            )
    return rows[0] == rows[1] and len(rows[0]) > 0


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    import ray

    load = os.getloadavg()[0]  # other jobs on the machine slow both runs
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        serial = timed_compare([*SUBSET, "--out", str(out / "serial")])
        start = time.perf_counter()
        ray.init(address=args.ray, num_cpus=args.cpus, include_dashboard=False, log_to_driver=False)
        init = time.perf_counter() - start
        cpus = int(ray.cluster_resources().get("CPU", 0))
        on_ray = timed_compare([*SUBSET, "--out", str(out / "ray"), "--ray"])
        ray.shutdown()
        same = same_metrics(out / "serial" / "metrics.csv", out / "ray" / "metrics.csv")
    print(f"subset: {' '.join(SUBSET)}")
    print(
        f"in-process {serial:.1f} s; Ray {on_ray:.1f} s on {cpus} CPUs (ray.init {init:.1f} s); "
        f"speed-up {serial / on_ray:.2f}x; metrics identical: {same} "
        f"(1-min load average at the start: {load:.1f})"
    )
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
