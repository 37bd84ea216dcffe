"""auv_bench: the benchmark protocol of AUVAttitude-v0, as a library and the ``auv-bench`` command.

It sits above ``auv_env`` (the environment) and ``controllers`` (the MRACs) and imports both;
neither imports it. :mod:`auv_bench.protocol` declares the suite, the seed ranges, the shared
actuator and the score; :mod:`auv_bench.controllers` the reference controllers and how yours
joins them; :mod:`auv_bench.runner` runs episodes in batches (in-process or on Ray);
:mod:`auv_bench.stats` and :mod:`auv_bench.report` turn rows into intervals and tables.

    from auv_bench import evaluate
    result = evaluate(my_factory, quick=True)      # your rows beside the committed reference
    print(result.summary["aggregate"])
"""

from auv_bench.api import BenchResult, evaluate, main, reference_rows
from auv_bench.protocol import FIN_RATE_LIMIT_DPS, SEED_RANGES, SUITE, normalised_score

__all__ = [
    "BenchResult",
    "FIN_RATE_LIMIT_DPS",
    "SEED_RANGES",
    "SUITE",
    "evaluate",
    "main",
    "normalised_score",
    "reference_rows",
]
