"""Benchmark AUVAttitude-v0 against baselines measured in the same run; prints Markdown tables.

The benchmark is :mod:`auv_bench.analysis.env_speed` (its docstring says what is timed and
how); this file is its command line. Run it before anything imports numpy, so that BLAS keeps
to one thread.

    python scripts/bench_env.py            # full (about two minutes)
    python scripts/bench_env.py --quick    # a few seconds per figure, smaller sizes
"""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

from auv_bench.analysis.env_speed import main  # noqa: E402

if __name__ == "__main__":
    main()
