"""The number of centres to 10⁶ with the tensor-product kernel: errors, power function, C.

The sweep is :mod:`auv_bench.analysis.center_sweep`; this file is its command line.

    python scripts/sweep_centers.py                    # full runs
    python scripts/sweep_centers.py --quick            # short runs, small N (under a minute)
    python scripts/sweep_centers.py --plot-only        # figure from the JSON
"""

from auv_bench.analysis.center_sweep import main

if __name__ == "__main__":
    raise SystemExit(main())
