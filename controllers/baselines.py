"""Baselines on the interface of :class:`controllers.mrac.RKHSMRAC` (one shared implementation).

* :class:`FixedGain`: the ideal gains of the matching conditions (14), u = Kx^T x + Kr^T r, no
  adaptation and no kernel term. The reference model, saturation handling and heading
  unwrapping are those of the MRAC, so ``e = x - x_r`` is measured the same way.
* :class:`ClassicMRAC`: the same MRAC without the kernel term: Kx, Kr adapted by (10), (11) with
  the dead zone.
"""

from __future__ import annotations

from typing import Any, ClassVar

from controllers.mrac import (
    MRACPolicy,
    MRACSettings,
    env_design,
    env_fin_rate_limit,
    noise_aware_settings,
)

__all__ = ["ClassicMRAC", "FixedGain"]


class FixedGain(MRACPolicy):
    """Ideal matching-condition gains (14), no adaptation, no kernel term."""

    kind: ClassVar[str] = "FixedGain"

    @classmethod
    def from_env(cls, env: Any, **settings: Any) -> FixedGain:
        """Build from an env's design model.

        :param env: gym env (wrapped or not) or a VecEnv.
        :param settings: :class:`MRACSettings` fields (``use_kernel`` and ``adapt_gains`` are
            fixed to False; unknown names are an error); ``fin_rate_limit_dps`` defaults to
            the env's, as in :meth:`controllers.mrac.RKHSMRAC.from_env`.
        """
        for name in ("use_kernel", "adapt_gains"):
            if settings.get(name, False):
                raise ValueError(f"FixedGain has {name}=False; got {settings[name]!r}")
        settings.setdefault("fin_rate_limit_dps", env_fin_rate_limit(env))
        opts = MRACSettings.from_dict({**settings, "use_kernel": False, "adapt_gains": False})
        return cls(opts, env_design(env))

    @classmethod
    def check_kind_settings(cls, settings: MRACSettings) -> None:
        if settings.use_kernel or settings.adapt_gains:
            raise ValueError("FixedGain has use_kernel=False and adapt_gains=False")


class ClassicMRAC(MRACPolicy):
    """MRAC with Kx, Kr adaptation (10), (11) and the dead zone, without the kernel term."""

    kind: ClassVar[str] = "ClassicMRAC"

    @classmethod
    def from_env(cls, env: Any, sensor_noise: float = 0.0, **settings: Any) -> ClassicMRAC:
        """Build from an env's design model.

        :param env: gym env (wrapped or not) or a VecEnv.
        :param sensor_noise: the env's ``sensor_noise`` to design the dead zone (and leakage)
            for, as :meth:`controllers.mrac.RKHSMRAC.from_env`.
        :param settings: :class:`MRACSettings` fields (``use_kernel`` is fixed to False);
            ``fin_rate_limit_dps`` defaults to the env's, as in
            :meth:`controllers.mrac.RKHSMRAC.from_env`.
        """
        if settings.get("use_kernel", False):
            raise ValueError("ClassicMRAC has no kernel term; got use_kernel=True")
        settings.setdefault("fin_rate_limit_dps", env_fin_rate_limit(env))
        settings = noise_aware_settings(env, sensor_noise, settings)
        opts = MRACSettings.from_dict({**settings, "use_kernel": False})
        return cls(opts, env_design(env))

    @classmethod
    def check_kind_settings(cls, settings: MRACSettings) -> None:
        if settings.use_kernel:
            raise ValueError("ClassicMRAC has no kernel term (use_kernel=False)")
