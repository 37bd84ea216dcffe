"""RKHSMRAC.from_env(strict_paper=True): only the paper's law, every added safeguard off."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import auv_env  # noqa: F401
from controllers import RKHSMRAC
from controllers.mrac import STRICT_PAPER


def _env():
    return gym.make("AUVAttitude-v0", scenario="paper-exp2")


def test_strict_paper_switches_off_every_modification():
    policy = RKHSMRAC.from_env(_env(), n_centers=27, strict_paper=True)
    opts = policy.settings
    assert opts.rkhs_norm_bound is None and opts.gain_box is None
    assert opts.saturation == "none" and opts.leakage == 0.0
    default = RKHSMRAC.from_env(_env(), n_centers=27).settings
    assert default.rkhs_norm_bound is not None and default.gain_box is not None
    assert default.saturation == "hedge"
    # the paper's own design quantities are untouched
    assert (opts.gamma_f, opts.dead_zone, opts.length_scale) == (
        default.gamma_f,
        default.dead_zone,
        default.length_scale,
    )


def test_strict_paper_with_sensor_noise_only_grows_the_dead_zone():
    noisy = RKHSMRAC.from_env(_env(), n_centers=27, strict_paper=True, sensor_noise=2.0).settings
    assert noisy.dead_zone > RKHSMRAC.from_env(_env(), n_centers=27).settings.dead_zone
    assert noisy.leakage == 0.0 and noisy.rkhs_norm_bound is None


@pytest.mark.parametrize("key", list(STRICT_PAPER))
def test_strict_paper_rejects_a_contradicting_setting(key):
    value = {
        "rkhs_norm_bound": 5.0,
        "gain_box": 1.0,
        "saturation": "hedge",
        "leakage": 0.1,
        "heading_bound_deg": 90.0,
        "fin_rate_limit_dps": 40.0,
    }[key]
    with pytest.raises(ValueError, match=f"strict_paper=True .*{key}"):
        RKHSMRAC.from_env(_env(), n_centers=27, strict_paper=True, **{key: value})
    with pytest.raises(ValueError, match="strict_paper must be True or False"):
        RKHSMRAC.from_env(_env(), n_centers=27, strict_paper="yes")


def test_strict_paper_and_defaults_agree_where_the_safeguards_stay_inactive():
    """On a short paper-exp1 run none of the safeguards acts (no saturation, norms far below
    their bounds), so both controllers give the same actions."""
    env = _env()
    strict = RKHSMRAC.from_env(env, n_centers=243, strict_paper=True)
    default = RKHSMRAC.from_env(env, n_centers=243)
    obs, _ = env.reset(seed=0, options={"scenario": "paper-exp1", "duration_s": 30.0})
    s1 = s2 = None
    for _ in range(300):
        a1, s1 = strict.predict(obs, s1)
        a2, s2 = default.predict(obs, s2)
        np.testing.assert_allclose(a1, a2, atol=1e-9)
        obs, *_ = env.step(a1)
