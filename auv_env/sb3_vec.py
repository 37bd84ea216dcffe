"""The former path of :mod:`auv_env.rl.sb3_vec` (the RL wing, ``auv_env/rl/``): importing it gives
that module itself, so old imports, zoo files and pickles that name ``auv_env.sb3_vec`` keep working."""

import sys

from auv_env.rl import sb3_vec as _module

sys.modules[__name__] = _module
