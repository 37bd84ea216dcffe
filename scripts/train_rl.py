"""Train the RL agents on AUVAttitude-v0 over several seeds, ship the best, or check shipped ones.

The training itself is :mod:`auv_bench.training` (its docstring, or ``--help``, says what it
does and where it writes); this file is its command line.

    python scripts/train_rl.py                                   # check the shipped agents
    python scripts/train_rl.py --train --agent ppo --seeds 0 1 2 3 4
    python scripts/train_rl.py --ship-from runs/ppo --agent ppo --ship-to agents/ppo
    python scripts/train_rl.py --train --agent ppo_rma --seeds 0 1 2 3 4   # RMA student
"""

from auv_bench.training import main

if __name__ == "__main__":
    raise SystemExit(main())
