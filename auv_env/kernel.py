"""Deprecated name of :mod:`auv_env.physics_step` (the compiled control step): ``kernel`` said
nothing next to the controllers' RKHS kernels. Every name still resolves here, with a
DeprecationWarning."""

import warnings


def __getattr__(name: str):
    from auv_env import physics_step

    warnings.warn(
        f"auv_env.kernel is now auv_env.physics_step (auv_env.kernel.{name})",
        DeprecationWarning,
        stacklevel=2,
    )
    return getattr(physics_step, name)
