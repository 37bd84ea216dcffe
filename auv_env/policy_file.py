"""The former path of :mod:`auv_env.rl.policy_file` (the RL wing, ``auv_env/rl/``): importing it gives
that module itself, so old imports, zoo files and pickles that name ``auv_env.policy_file`` keep working."""

import sys

from auv_env.rl import policy_file as _module

sys.modules[__name__] = _module
