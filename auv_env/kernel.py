"""Deprecated name of :mod:`auv_env.physics_step` (the compiled control step): ``kernel`` said
nothing next to the controllers' RKHS kernels. Every name still resolves here, with a
DeprecationWarning."""

from auv_env._moved import forwarder

__getattr__ = forwarder("auv_env.kernel", "auv_env.physics_step")
