"""Where the kernel law's sampled-data loop loses stability (``auv_bench.analysis.sampled_data``,
the engine of ``scripts/sampled_data_limit.py``).

Two limits, both located by runs on either side:

* small signal: a fresh controller (f_hat = 0) in level flight, the lateral channel seeded by a
  1e-7 rad roll command, no dead zone. The linearised ZOH loop (vehicle at the trim, explicit
  Euler step of (28)) predicts the growth factor per step of the roll-fin envelope and the gain
  where it reaches 1 (dt * adaptation_bandwidth = 1.745 at k^T u = k(0)).
* large signal: paper-exp2 with the default controller, chatter = mean physical fin rate over
  the last half of the run above 10 deg/s. Measured onset (script, N = 1458): gamma_f in
  (472.6, 493.5] over the first 60 s and 200 s, (477.7, 482.9] over 400 s, 452.5 stable and
  493.5 chattering over 800 s, i.e. dt * adaptation_bandwidth about 7, four times the
  small-signal limit (the gradient of the learnt f_hat damps the lateral loop).

The Kx law (10) acts through the same loop with Bk replaced by I and the rate phi^T M phi, in
which a large heading error (relative to the command) dominates: with the defaults (M_x = 3,
gamma_f = 20) the linearised loop is unstable above a 124 deg heading error, so a heading step
well below runs clean and one well above chatters while the error is large.
"""

from __future__ import annotations

import math

import pytest

from auv_bench.analysis import sampled_data as sdl
from auv_env.env import AUVAttitudeEnv

#: The controller's validation of dt * adaptation_bandwidth, lifted to measure above it.
VALIDATION_CONSTANT = "controllers.mrac.settings.MAX_SAMPLED_GAIN"
#: Centres of the small-signal runs (the limit depends on N only through k^T u).
SMALL_SIGNAL_CENTERS = 243
#: The paper's grid, on which the issue measured paper-exp2.
LARGE_SIGNAL_CENTERS = 1458
#: Just below and clearly above the measured paper-exp2 onset (about 480).
LARGE_SIGNAL_STABLE, LARGE_SIGNAL_CHATTER = 450.0, 540.0
LARGE_SIGNAL_DURATION_S = 60.0  # the onset is the same over 60, 200, 400 and 800 s
#: Agreement of the measured growth factor per step with the linearised spectral radius.
GROWTH_TOLERANCE = 2e-3
#: Heading steps (deg) below and above the Kx law's limit with the defaults (about 124 deg).
HEADING_STEP_CLEAN, HEADING_STEP_CHATTER = 100.0, 160.0


@pytest.fixture(scope="module")
def env() -> AUVAttitudeEnv:
    return AUVAttitudeEnv(scenario="paper-exp2")


@pytest.fixture(scope="module")
def probe(env):
    """A valid controller (gamma_f = 20) for the design quantities of the loop model."""
    return sdl.build_policy(env, 20.0, SMALL_SIGNAL_CENTERS)


@pytest.fixture(scope="module")
def model(env, probe) -> sdl.LoopModel:
    return sdl.loop_model(probe, env)


def test_small_signal_limit_is_the_linearised_loop_limit(monkeypatch, env, probe, model) -> None:
    monkeypatch.setattr(VALIDATION_CONSTANT, math.inf)
    k0 = model.k0
    worst = sdl.analytic_limit(model, k0)
    assert 1.6 < sdl.sampled_gain(probe, worst) < 1.9

    below = sdl.small_signal_run(env, 0.9 * worst, SMALL_SIGNAL_CENTERS)
    assert not below.unstable, below
    assert below.peak_rad < sdl.LINEAR_AMPLITUDE_RAD
    predicted = model.spectral_radius(below.gamma_f, below.kappa)
    assert below.growth == pytest.approx(predicted, abs=GROWTH_TOLERANCE)

    at_kappa = sdl.analytic_limit(model, below.kappa)  # the limit at this run's k^T u
    assert worst <= at_kappa < worst / 0.9
    above = sdl.small_signal_run(env, 1.1 * at_kappa, SMALL_SIGNAL_CENTERS)
    assert above.unstable, above
    assert above.peak_rad < sdl.LINEAR_AMPLITUDE_RAD  # still the linear regime
    predicted = model.spectral_radius(above.gamma_f, above.kappa)
    assert above.growth == pytest.approx(predicted, abs=GROWTH_TOLERANCE)
    # so the measured onset lies within a factor 1.1 of the analytical limit at its k^T u


def test_paper_exp2_onset_is_four_times_the_small_signal_limit(
    monkeypatch, env, probe, model
) -> None:
    monkeypatch.setattr(VALIDATION_CONSTANT, math.inf)
    stable = sdl.scenario_run(
        env, LARGE_SIGNAL_STABLE, LARGE_SIGNAL_CENTERS, LARGE_SIGNAL_DURATION_S
    )
    assert not stable.chatters(), stable
    assert stable.fin_rate_dps < 5.0 and stable.saturated == 0.0
    chatter = sdl.scenario_run(
        env, LARGE_SIGNAL_CHATTER, LARGE_SIGNAL_CENTERS, LARGE_SIGNAL_DURATION_S
    )
    assert chatter.chatters(), chatter
    assert chatter.fin_rate_dps > 30.0  # not a borderline case of the 10 deg/s criterion

    worst = sdl.analytic_limit(model, model.k0)
    assert 3.0 < LARGE_SIGNAL_STABLE / worst and LARGE_SIGNAL_CHATTER / worst < 5.0
    assert sdl.sampled_gain(probe, LARGE_SIGNAL_STABLE) > 6.0  # far above the Euler bound 2


def test_gain_law_limit_is_a_heading_error(env, probe, model) -> None:
    m_x = max(probe.settings.m_x)
    limit = math.degrees(sdl.heading_error_limit(model, m_x, probe.settings.gamma_f))
    assert HEADING_STEP_CLEAN < limit < HEADING_STEP_CHATTER
    runs = {}
    for step in (HEADING_STEP_CLEAN, HEADING_STEP_CHATTER):
        commands = [[0.0, 0.0, 0.0, 0.0], [5.0, 0.0, 0.0, math.radians(step)]]
        runs[step] = sdl.scenario_run(  # the gain laws without the heading bound
            env,
            probe.settings.gamma_f,
            SMALL_SIGNAL_CENTERS,
            60.0,
            commands,
            heading_bound_deg=None,
        )
    assert runs[HEADING_STEP_CLEAN].fin_rate_dps < 1.0, runs
    assert runs[HEADING_STEP_CHATTER].chatters(), runs
    # the default law relaxes its gains beyond the heading bound instead: no chatter
    bounded = sdl.scenario_run(env, probe.settings.gamma_f, SMALL_SIGNAL_CENTERS, 60.0, commands)
    assert not bounded.chatters(), bounded
