"""Time one RKHS-MRAC ``predict`` against the floor of the exact law, and a paper-exp2 run.

The benchmark is :mod:`auv_bench.analysis.mrac_speed` (its docstring says what is timed and
against what); this file is its command line.

    python scripts/bench_mrac.py [--quick] [--repeats R] [--json PATH]
"""

from auv_bench.analysis.mrac_speed import main

if __name__ == "__main__":
    main()
