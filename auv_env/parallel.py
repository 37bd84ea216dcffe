"""Deprecated path of :mod:`auv_bench.parallel`, which moved to the benchmark wing with the other
code that runs and scores episodes. Every name still resolves here, with a DeprecationWarning;
``auv_bench`` is imported only when a name is asked for, so that the env package imports
nothing from the benchmark."""

from auv_env._moved import forwarder

__getattr__ = forwarder("auv_env.parallel", "auv_bench.parallel")
