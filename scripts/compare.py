"""The comparison, as before: a thin wrapper of the benchmark's entry point, ``auv-bench``.

    python scripts/compare.py --quick          # the same as: auv-bench --quick
    python scripts/compare.py                  # the full benchmark (results/)
    python scripts/compare.py --ray [ADDRESS]  # its jobs as Ray tasks

Every option is ``auv-bench``'s (``auv-bench --help``).
"""

from __future__ import annotations

import sys

from auv_bench.api import main

if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
