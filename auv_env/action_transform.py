"""The former path of :mod:`auv_env.rl.action_transform` (the RL wing, ``auv_env/rl/``): importing it gives
that module itself, so old imports, zoo files and pickles that name ``auv_env.action_transform`` keep working."""

import sys

from auv_env.rl import action_transform as _module

sys.modules[__name__] = _module
