"""The former path of :mod:`auv_env.rl.sb3_wrappers` (the RL wing, ``auv_env/rl/``): importing it gives
that module itself, so old imports, zoo files and pickles that name ``auv_env.sb3_wrappers`` keep working."""

import sys

from auv_env.rl import sb3_wrappers as _module

sys.modules[__name__] = _module
