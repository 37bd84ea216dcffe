"""The kernel law's sampled-data limit, located on the linearised loop and checked in runs.

What it computes and prints is :mod:`auv_bench.analysis.sampled_data`; this file is its command
line.

    python scripts/sampled_data_limit.py [--quick]
"""

from auv_bench.analysis.sampled_data import main

if __name__ == "__main__":
    raise SystemExit(main())
