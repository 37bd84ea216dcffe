"""Deprecated path of :mod:`auv_bench.evaluation`, which moved to the benchmark wing with the other
code that runs and scores episodes. Every name still resolves here, with a DeprecationWarning;
the module is imported only when a name is asked for, so that the env package imports nothing
from the benchmark."""

import warnings


def __getattr__(name: str):
    import importlib

    module = importlib.import_module("auv_bench.evaluation")
    value = getattr(module, name)  # AttributeError as usual for a name the module lacks
    warnings.warn(
        f"auv_env.evaluation is now auv_bench.evaluation (auv_env.evaluation.{name})",
        DeprecationWarning,
        stacklevel=2,
    )
    return value
