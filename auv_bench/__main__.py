"""``python -m auv_bench``: the same as the ``auv-bench`` command."""

from auv_bench.api import main

raise SystemExit(main())
