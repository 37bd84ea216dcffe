"""Hyperparameter search on Ray Tune with the Optuna sampler: the RKHS-MRAC or an RL agent.

The search itself is :mod:`auv_bench.search` (its docstring, or ``--help``, says what it does
and how to run it); this file is its command line.

    python scripts/search.py --time-budget-s 1800                 # the MRAC search
    python scripts/search.py --target ppo --concurrent 1 --time-budget-s 3400
    python scripts/search.py --target sac --concurrent 2
    python scripts/search.py --target ppo_rma --concurrent 2 --time-budget-s 4800  # RMA student
    python scripts/search.py --redraw results/search/ppo.json    # .md, figure, yml again
"""

from auv_bench.search import main

if __name__ == "__main__":
    raise SystemExit(main())
