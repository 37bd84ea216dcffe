"""``AUVAttitude-v0``: attitude tracking of the Virginia Tech 690 AUV with buoyancy changes."""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from auv_env.config import MAX_SPEED, MAX_SUBSTEPS, EnvConfig  # noqa: F401  (the limits: re-exported)
from auv_env.dynamics.analysis import design_model, trim
from auv_env.dynamics.model import STATE_DIM, make_state, pack_params
from auv_env.dynamics.params import VehicleParams
from auv_env.fins import mix_and_clip, unmix
from auv_env.physics_step import (
    INFO_DIM,
    INFO_SLICES,
    StepResults,
    announce_compile_once,
    control_step_one,
    diagnostics,
    pack_reward,
    write_observation,
)
from auv_env.task.observation import (
    NOISE_STD,
    OBS_DIM,
    OBS_NAMES,
    PRIVILEGED_NAMES,
    measure,
    observation_bounds,
    privileged_block,
    privileged_bounds,
)
from auv_env.task.reward import RewardWeights
from auv_env.task.scenarios import Scenario, make_scenario
from auv_env.task.schedules import PiecewiseConstant
from auv_env.task.stressors import current_in_body

__all__ = ["AUVAttitudeEnv", "check_seed", "episode_steps"]

INITIAL_DEPTH_M = 100.0
_FLOAT32 = np.dtype(np.float32)
_FLOAT64 = np.dtype(np.float64)
#: the config's defaults: what a keyword argument of the env is when not given
_CONFIG_DEFAULTS = {f.name: f.default for f in dataclasses.fields(EnvConfig)}


def _differs(value: Any, default: Any) -> bool:
    """Whether a keyword argument was given another value than its default (an env made from a
    config takes no other argument of the task)."""
    if value is default:
        return False
    try:
        return bool(value != default)
    except (TypeError, ValueError):  # e.g. an array: given
        return True


def _bad_render_mode(render_mode: Any, modes: Sequence[str]) -> None:
    raise ValueError(
        f"render_mode={render_mode!r} is not supported; use one of {list(modes)} or None"
    )


@dataclass(frozen=True)
class Episode:
    """What :meth:`AUVAttitudeEnv.new_episode` draws: everything needed to start an episode."""

    scenario: Scenario
    params: VehicleParams
    param_vector: np.ndarray
    thrust: float
    state: np.ndarray
    beta: float
    command: np.ndarray
    prev_action: np.ndarray
    #: the current's generator of its speed variation (None: constant or no current)
    current_rng: np.random.Generator | None = None


class AUVAttitudeEnv(gym.Env):
    r"""Track roll, pitch and yaw commands with the four tail fins of a torpedo AUV at 1.5 m/s.

    The vehicle is the 6-DOF nonlinear model of the Virginia Tech 690 AUV (default preset
    ``vt690_rev12``; ``docs/vehicle.md``), integrated with classical RK4 at
    ``physics_dt`` = 0.01 s, with the fin command held for each ``control_dt`` = 0.1 s step
    (10 Hz, the VT 690 autopilot rate). Thrust is speed-commanded, T = -X_uu U|U|. Attitude is
    integrated as a unit quaternion and reported as zyx Euler angles.

    ## Action space

    ``Box(-1, 1, (3,), float32)``: virtual fin commands divided by the fin limit (20 deg).

    | index | name     | effect of a positive value              |
    |-------|----------|-----------------------------------------|
    | 0     | roll     | all four fins +: negative roll moment     |
    | 1     | elevator | port +, starboard -: nose up              |
    | 2     | rudder   | bottom +, top -: nose to port (yaw < 0)  |

    Each physical fin (top = -rudder + roll, bottom = rudder + roll, port = elevator + roll,
    starboard = -elevator + roll) is clipped to +-20 deg and the virtual commands actually
    produced are reconstructed from the clipped fins. Actions outside [-1, 1] are clipped to
    [-1, 1]; a NaN/inf action, one of the wrong shape or one that is not real (complex, bool,
    string) raises ``ValueError``. Optionally the
    fins follow their clipped commands with a lag and/or at a limited rate (see "Fin servo").

    ## Fin servo

    By default the fins are ideal: each fin takes its clipped command at the start of the control
    period and holds it. ``fin_time_constant`` = tau > 0 adds a first-order lag
    fin' = (cmd - fin) / tau, integrated exactly. ``fin_rate_limit_dps`` = R adds a servo rate
    (slew) limit on each of the four physical fins, applied in every RK4 substep of length
    h = ``physics_dt``:

    * without a lag, at the start of each substep every fin moves towards its clipped command by
      clamp(cmd - fin, -R h, +R h) and is held for the substep, so a step command is followed
      as a ramp at R (40 deg/s: 4 deg per 0.1 s control period) without overshoot;
    * with a lag, at the RK4 stage times t = h/2 and h of a substep the fin is the exact lag
      solution from the substep's start fin f0, moved from f0 by at most R t:
      f0 + clamp(lag(t) - f0, -R t, +R t) (a discrete form of fin' = clamp((cmd - fin) / tau,
      -R, R)); the lag acts on the fin's actual position.

    Either way no fin moves by more than R h in a substep (R x ``control_dt`` in a control
    period). The value of the rate limit is the user's choice, not a specification of the VT
    690 (40 deg/s, the comparison benchmark's value, is such a choice); ``None`` (default)
    leaves the fins exactly as without it. With a lag or a rate limit, ``info["fins_rad"]``, ``info["applied_virtual_rad"]`` and the
    observation's previous applied entries (15-17) are the fin positions reached at the end of
    the control period, i.e. what was really applied.

    ## Stressors

    Off by default (each off setting gives the env without it, bit for bit); the robustness
    sweep (``auv-bench robustness``) grows them from none to failure.

    * ``action_delay_steps`` = d (int >= 0): a transport delay. The fins receive the command of
      d control periods earlier; until d commands have arrived they hold the episode's initial
      (trim) command. The observation's previous-applied entries (15-17) and
      ``info["applied_virtual_rad"]`` report what was applied, not what was commanded.
    * ``fin_effectiveness`` (a number or one per fin, top, bottom, port, starboard, each in
      [0, 1]): scales each fin's force and moment, lift and drag (a damaged fin; 0: lost).
    * ``stuck_fin`` = ``{"fin": "top", "angle_deg": 10.0, "at_s": 50.0}``: from the first step
      that ends at or after ``at_s`` the fin is commanded to ``angle_deg`` (within the fin
      limit) whatever the action; it gets there as the servo allows (at once with ideal fins).
    * ``current`` = ``{"speed_mps": 0.5, "direction_deg": 90.0}``: a horizontal current in NED
      flowing towards ``direction_deg`` (from north, positive towards east), irrotational and
      constant, or with the speed varying as a first-order Gauss-Markov process
      (``"variation_std_mps"``: its stationary standard deviation, ``"time_constant_s"``: its
      correlation time; one value per control period, from a generator of the episode). The
      hydrodynamics act on the velocity relative to the water and the kinematics use the velocity
      over ground (Fossen 2011, Handbook of Marine Craft Hydrodynamics and Motion Control, ch. 8):
      for a constant current the state's body velocities (relative to the water) and attitude
      are those of still water and the position drifts by the current times time. Observation
      entries 6-8 are then the velocity over ground (a Doppler velocity log in bottom track),
      ``nu_r + R(q)^T V_c``; ``info["speed_mps"]`` stays the speed through the water.

    ``sensor_noise``, ``hydro_perturbation``, the scenario's buoyancy (``reset(options=
    {"buoyancy": ...})``) and ``speed`` are the other stress axes.

    ## Observation space

    ``Box(float32, (18,))`` with finite bounds; ``env.unwrapped.obs_names`` names every entry.

    | index | name            | unit  | bound     |
    |-------|-----------------|-------|-----------|
    | 0-2   | roll, pitch, yaw (yaw wrapped to [-pi, pi)) | rad | pi, pi/2, pi |
    | 3-5   | roll_rate, pitch_rate, yaw_rate (Euler-angle rates) | rad/s | 5 |
    | 6-8   | u, v, w (body velocities) | m/s | 5 (2 ``speed`` above 2.5 m/s) |
    | 9-11  | roll_cmd, pitch_cmd, yaw_cmd | rad | pi, pi/2, pi |
    | 12-14 | roll_error, pitch_error, yaw_error = attitude - command (yaw wrapped) | rad | 2 pi, pi, pi |
    | 15-17 | previous applied (roll, elevator, rudder), normalised | - | 1 |

    With ``sensor_noise`` > 0, Gaussian noise (per unit: 0.2 deg, 0.2 deg/s, 0.01 m/s) is added
    to entries 0-8 (the errors use the noisy attitude).

    ## Reward

    .. math:: r = \sum_i w_i e^{-|e_i|/\sigma} - c_a \overline{a^2} - c_s \overline{(a - a_{prev})^2}

    with tracking errors e = (roll, pitch, yaw) error, weights w = (0.2, 0.4, 0.4),
    sigma = 0.1 rad, c_a = 0.05, c_s = 0.1 (``reward_weights`` changes them). Each term is in
    ``info`` (``reward_tracking``, ``reward_effort``, ``reward_smoothness``). A step's reward
    lies in [-0.15, 1].

    ## Episode end

    * ``terminated``: attitude outside the envelope (|roll| or |pitch| > ``max_attitude_deg``,
      default 60 deg; ``info["attitude_envelope_exceeded"]``) or a numerical failure (a state that
      is not finite or a rate/velocity beyond the observation bounds;
      ``info["numerical_failure"]``). The returned observation then is the last valid one.
    * ``truncated``: the scenario's duration is over (1300 s for the paper and paper-like
      scenarios, 200 s for ``random``; ``reset(options={"duration_s": ...})`` changes it).

    Depth is not controlled and there is no free surface: the vehicle starts 100 m deep and the
    water is modelled as unbounded (with +-1 % buoyancy it climbs or sinks by tens of metres over
    1300 s; ``info["depth_m"]`` reports it, negative values mean above the starting reference
    surface, which is not modelled).

    ## Scenarios (``scenario=`` or ``reset(options={"scenario": ...})``)

    Every random draw comes from the env's ``np_random``: the same reset seed gives the same
    episode, bit for bit (``auv_env.task.scenarios`` gives the exact distributions).

    | name | what |
    |------|------|
    | ``paper-exp1`` | pitch commands alternating +-5 deg (every 50 s), yaw +-10 deg (every 75 s), buoyancy +1 %, 1300 s (paper sec IV-C, experiment 1) |
    | ``paper-exp2`` | the same, buoyancy switching from +1 % to -1 % at 650 s (experiment 2) |
    | ``paper-like`` | experiment 2 with jitter, 1300 s: pitch +-A_theta, A_theta ~ U(3, 7) deg per episode, alternating (first sign random), each dwell U(40, 60) s; yaw +-A_psi about heading 0, A_psi ~ U(7, 13) deg, alternating (first sign random), each dwell U(60, 90) s; roll 0; buoyancy +b0 until t_s ~ U(550, 750) s, then -b1, with b0, b1 ~ U(0.5 %, 1.5 %) |
    | ``paper-like-2pct`` | the same with b0, b1 ~ U(1.5 %, 2.5 %) (the out-of-distribution +-2 % change; the same seed gives the same commands and t_s as ``paper-like``) |
    | ``random`` (default) | seeded random step commands (pitch within +-20 deg, heading steps within +-60 deg, dwell 10-40 s), random initial heading, buoyancy in +-1 % with random events, 200 s |
    | ``random-2pct`` | the same commands with buoyancy in +-2 % and twice the event rate (one change per 100 s on average): the domain-randomised training task of the adaptive RL agent (with ``hydro_perturbation=0.3``) |

    The paper and paper-like scenarios start trimmed at heading 0 with no attitude offset.

    Scripted episodes: ``reset(options={"commands": [[t, roll, pitch, yaw], ...],
    "buoyancy": [[t, fraction], ...], "duration_s": T, "initial_heading": psi0})``. Roll and
    pitch commands must lie within the observation bounds (|roll| <= pi, |pitch| <= pi/2),
    buoyancy fractions in (-0.5, 0.5); the first buoyancy fraction must admit a level trim at
    the commanded speed (about +-3.5 % for the VT 690 at 1.5 m/s), since episodes start trimmed.
    An episode lasts ``ceil(duration_s / control_dt)`` steps (time is counted in whole steps:
    ``time_s`` = steps x ``control_dt``), and a switch at time t takes effect at the first step
    whose end time is >= t.

    ## Arguments

    | argument | default | meaning |
    |----------|---------|---------|
    | vehicle | "vt690_rev12" | preset name (``auv_env.VEHICLE_PRESETS``) or ``VehicleParams`` |
    | scenario | "random" | see above |
    | render_mode | None | "rgb_array" or "human" |
    | speed | 1.5 | commanded speed, m/s, in (0, 10] (the vehicle must trim at it) |
    | control_dt | 0.1 | control period, s |
    | physics_dt | 0.01 | RK4 step, s (must divide control_dt) |
    | fin_time_constant | 0.0 | first-order fin lag, s (0: ideal fins; integrated exactly) |
    | fin_rate_limit_dps | None | fin rate (slew) limit, deg/s, > 0, or None (none; see "Fin servo"): the value is the user's choice, not a vehicle specification |
    | sensor_noise | 0.0 | multiplier of the sensor-noise standard deviations |
    | hydro_perturbation | 0.0 | each reset multiplies every hydrodynamic coefficient by U(1 - p, 1 + p) |
    | max_attitude_deg | 60.0 | roll/pitch envelope for termination |
    | reward_weights | None | dict overriding fields of ``RewardWeights`` |
    | action_delay_steps | 0 | transport delay of the fin commands, control periods (see "Stressors") |
    | fin_effectiveness | 1.0 | factor of each fin's force and moment, in [0, 1]: one number or four |
    | stuck_fin | None | ``{"fin", "angle_deg", "at_s"}``: a fin stuck from a time on |
    | current | None | ``{"speed_mps", "direction_deg"}`` (optional ``"variation_std_mps"``, ``"time_constant_s"``): a horizontal ocean current |
    | privileged_obs | False | append the true buoyancy fraction and each hydrodynamic coefficient's relative change (``auv_env.task.observation.PRIVILEGED_NAMES``, 61 entries) to the observation: the input of an oracle, the upper reference of what adaptation can buy |
    | config | None | an ``auv_env.config.EnvConfig`` holding every argument above but ``render_mode`` (then give none of them): one validated configuration for the single and the batched env |

    Every numeric argument must be a real number (not a bool or a string); an invalid argument
    raises ``ValueError`` naming it, its value and what is allowed. Seeds are ``None`` or an
    int >= 0 (Python or NumPy integer, not bool), as in the batched env.

    ## Info

    ``time_s``, ``command`` (rad), ``tracking_error`` (attitude - command, rad), ``error_norm``,
    ``fins_rad`` (top, bottom, port, starboard, at the end of the step), ``applied_virtual_rad``
    (reconstructed from them), ``saturated`` (a fin at its position limit), ``rate_limited`` (the
    rate limit slowed some fin during the step, at any integration sub-step, even when the fin
    still reaches its command by the step's end; always False without ``fin_rate_limit_dps``),
    ``buoyancy_fraction``, ``buoyancy_event`` (a change at this step), ``command_changed``,
    ``depth_m``, ``f_true`` (the true matched uncertainty f of the paper's eq. (26)/(27) at the
    current state, in rad of fin; diagnostics only), the true ``attitude_rad`` and
    ``euler_rates`` (noise-free, diagnostics only), the reward terms and the termination flags.

    ## Version history

    * v0: initial release. Added since, with the defaults unchanged: ``fin_rate_limit_dps``
      (with ``info["rate_limited"]``), the ``paper-like`` / ``paper-like-2pct`` scenarios and the
      stressors ``action_delay_steps``, ``fin_effectiveness``, ``stuck_fin`` and ``current``.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 10}

    def __init__(
        self,
        vehicle: str | VehicleParams = "vt690_rev12",
        scenario: str = "random",
        render_mode: str | None = None,
        *,
        speed: float = 1.5,
        control_dt: float = 0.1,
        physics_dt: float = 0.01,
        fin_time_constant: float = 0.0,
        fin_rate_limit_dps: float | None = None,
        sensor_noise: float = 0.0,
        hydro_perturbation: float = 0.0,
        max_attitude_deg: float = 60.0,
        reward_weights: dict[str, float] | None = None,
        action_delay_steps: int = 0,
        fin_effectiveness: float | Sequence[float] = 1.0,
        stuck_fin: Mapping[str, Any] | None = None,
        current: Mapping[str, Any] | None = None,
        privileged_obs: bool = False,
        config: EnvConfig | None = None,
    ) -> None:
        announce_compile_once()
        super().__init__()
        given = {
            "vehicle": vehicle,
            "scenario": scenario,
            "speed": speed,
            "control_dt": control_dt,
            "physics_dt": physics_dt,
            "fin_time_constant": fin_time_constant,
            "fin_rate_limit_dps": fin_rate_limit_dps,
            "sensor_noise": sensor_noise,
            "hydro_perturbation": hydro_perturbation,
            "max_attitude_deg": max_attitude_deg,
            "reward_weights": reward_weights,
            "action_delay_steps": action_delay_steps,
            "fin_effectiveness": fin_effectiveness,
            "stuck_fin": stuck_fin,
            "current": current,
            "privileged_obs": privileged_obs,
        }
        if config is None:
            config = EnvConfig(**given)
        else:
            if not isinstance(config, EnvConfig):
                raise ValueError(
                    f"config must be an auv_env.config.EnvConfig, got {type(config).__name__}"
                )
            also = [k for k, v in given.items() if _differs(v, _CONFIG_DEFAULTS[k])]
            if also:
                raise ValueError(
                    f"give config or the env's keyword arguments, not both: got config and {also}"
                )
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            _bad_render_mode(render_mode, self.metadata["render_modes"])
        #: the validated configuration (:class:`auv_env.config.EnvConfig`), shared with the
        #: batched env
        self.config = config
        self.nominal_params = config.params
        scenario, speed = config.scenario, config.speed
        control_dt, physics_dt = config.control_dt, config.physics_dt
        fin_time_constant, sensor_noise = config.fin_time_constant, config.sensor_noise
        fin_rate_limit_dps = config.fin_rate_limit_dps
        hydro_perturbation, max_attitude_deg = config.hydro_perturbation, config.max_attitude_deg
        reward_weights, stuck_fin, current = config.reward_weights, config.stuck_fin, config.current
        #: the validated stressors (``auv_env.task.stressors``)
        self.stressors = config.stressors
        self.action_delay_steps = self.stressors.action_delay_steps
        self.fin_effectiveness = self.stressors.fin_effectiveness
        self.stuck_fin = None if stuck_fin is None else dict(stuck_fin)
        self.current = None if current is None else dict(current)
        st = self.stressors
        # a stressor that acts at the steps (fin damage acts through the parameters alone)
        self._stressed = bool(
            st.action_delay_steps or st.stuck_fin is not None or st.current is not None
        )

        self.scenario_name = scenario
        self.render_mode = render_mode
        self.speed = float(speed)
        self.control_dt = float(control_dt)
        self.physics_dt = float(physics_dt)
        self.n_substeps = config.n_substeps
        self.fin_time_constant = float(fin_time_constant)
        #: the fins' rate (slew) limit, deg/s, or None: no limit
        self.fin_rate_limit_dps = fin_rate_limit_dps
        # the kernel's form of it: rad/s, 0.0 for none
        self._fin_rate_rad = 0.0 if fin_rate_limit_dps is None else math.radians(fin_rate_limit_dps)
        self.sensor_noise = float(sensor_noise)
        self.hydro_perturbation = float(hydro_perturbation)
        self.max_attitude_rad = float(np.deg2rad(max_attitude_deg))
        self.reward_weights = RewardWeights.from_dict(reward_weights)
        self._reward_vec = pack_reward(self.reward_weights)
        self._zero_noise = np.zeros(9)
        self.fin_limit_rad = self.nominal_params.fin_limit_rad
        self.obs_names = OBS_NAMES

        low, high = observation_bounds(self.speed)
        self._obs_low, self._obs_high = low, high
        #: the oracle's input: the true buoyancy fraction and hydrodynamic factors appended
        #: (``PRIVILEGED_NAMES``); off, the observation is the 18 sensor entries alone
        self.privileged_obs = config.privileged_obs
        self._privileged = np.zeros(len(PRIVILEGED_NAMES) - 1)
        if self.privileged_obs:
            plow, phigh = privileged_bounds()
            low, high = np.concatenate([low, plow]), np.concatenate([high, phigh])
            self.obs_names = (*self.obs_names, *PRIVILEGED_NAMES)
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)

        self._design_b = np.diag(design_model(self.nominal_params, self.speed)[1][3:6])
        self.params = self.nominal_params
        self._pv = pack_params(self.params)
        # the episodes without hydro_perturbation (with the fin damage, if any)
        self._pv_nominal = self.stressors.apply_damage(self._pv.copy())
        self._delay_buffer = np.zeros((self.action_delay_steps, 3))
        self._delay_pos = 0
        self._stuck_due_s = math.inf
        self._current_speed = 0.0
        self._current_rng: np.random.Generator | None = None
        self._thrust = self.params.thrust(self.speed)
        self._state = np.zeros(STATE_DIM)
        self._meas = np.zeros(12)
        self._obs = np.zeros(OBS_DIM, dtype=np.float32)
        self._scenario: Scenario | None = None
        self._steps = 0
        self._episode_steps = 0
        self._renderer = None
        self._history: list[np.ndarray] = []

    # ------------------------------------------------------------------ public helpers
    def design_model(self) -> tuple[np.ndarray, np.ndarray]:
        """(A, B) of the paper's form (27) for the nominal vehicle at the commanded speed."""
        return design_model(self.nominal_params, self.speed)

    @property
    def _time(self) -> float:
        """Episode time, s: whole steps times the control period (no accumulated round-off)."""
        return self._steps * self.control_dt

    @property
    def noise_std_per_unit(self) -> dict[str, float]:
        """1-sigma sensor noise of each noisy observation entry per unit of ``sensor_noise``
        (rad, rad/s, m/s); the public sensor specification a noise-aware controller may use."""
        return dict(zip(OBS_NAMES[:9], (float(v) for v in NOISE_STD), strict=True))

    @property
    def state(self) -> np.ndarray:
        """A copy of the full simulator state (see :mod:`auv_env.dynamics.model`)."""
        return self._state.copy()

    # ------------------------------------------------------------------ gymnasium API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=check_seed(seed))
        episode = self.new_episode(self.np_random, options)
        self._scenario, self.params = episode.scenario, episode.params
        self._pv, self._thrust = episode.param_vector, episode.thrust
        self._state, self._beta = episode.state, episode.beta
        self._command, self._prev_action = episode.command, episode.prev_action
        if self.privileged_obs:
            self._privileged = privileged_block(self.params, self.nominal_params)
        self._steps = 0
        self._episode_steps = episode_steps(self._scenario.duration_s, self.control_dt)
        self._cmd_index = self._buoy_index = 0
        self._next_switch_s = self._next_switch()
        if not measure(self._state, self._pv, self._beta, self._thrust, self._meas):
            raise RuntimeError("initial attitude is singular (|pitch| > 89 deg)")
        self._obs = np.empty(OBS_DIM, dtype=np.float32)
        noise = self._draw_noise()
        write_observation(
            self._meas,
            self._command,
            noise,
            self._prev_action,
            self._obs_low,
            self._obs_high,
            self._obs,
        )
        if self._stressed:
            self._start_stressors(episode, noise)
        diag = np.zeros(INFO_DIM)
        diagnostics(
            self._state,
            self._meas,
            self._command,
            unmix(self._state[13:17]),
            self.fin_limit_rad,
            self._design_b,
            diag,
        )
        diag[INFO_SLICES["numerical_ok"]] = diag[INFO_SLICES["envelope_ok"]] = 1.0
        self._history = []
        info = self._info(diag, buoyancy_event=False, command_changed=False)
        if self.render_mode == "human":
            self.render()
        return self._observation(), info

    def step(self, action):
        if self._scenario is None:
            raise RuntimeError("step() called before reset()")
        roll, elevator, rudder = self._validate_action(action)
        steps = self._steps + 1
        t_next = steps * self.control_dt
        if self._stressed:
            roll, elevator, rudder = self._stress_before_step(roll, elevator, rudder, t_next)
        beta_during = self._beta
        if self._next_switch_s > t_next + 1e-9:  # the common case: no schedule switches
            command_changed = buoyancy_event = False
        else:
            command_changed = self._advance_schedule("commands", t_next)
            buoyancy_event = self._advance_schedule("buoyancy", t_next)
            self._next_switch_s = self._next_switch()
        diag = np.empty(INFO_DIM)
        noise = self._draw_noise()
        valid = control_step_one(
            self._state,
            self._pv,
            beta_during,
            self._thrust,
            roll,
            elevator,
            rudder,
            self.fin_limit_rad,
            self.fin_time_constant,
            self._fin_rate_rad,
            self.physics_dt,
            self.n_substeps,
            self.max_attitude_rad,
            self._command,
            noise,
            self._prev_action,
            self._reward_vec,
            self._design_b,
            self._obs_low,
            self._obs_high,
            self._meas,
            self._obs,
            diag,
        )
        self._steps = steps
        # (the common case, no stressor, costs one attribute test)
        if self._stressed and self.stressors.current is not None:
            if diag[INFO_SLICES["numerical_ok"]] != 0.0:
                self._drift_with_current(noise)
        terminated = not valid
        truncated = (not terminated) and steps >= self._episode_steps
        values = diag.tolist()
        info = _single_info(
            diag,
            values,
            self._meas,
            t_next,
            self._command,
            self._beta,
            buoyancy_event,
            command_changed,
        )
        if self.render_mode is not None:
            self._history.append(np.concatenate([[self._time], self._meas[0:3], self._command]))
            if self.render_mode == "human":
                self.render()
        return self._observation(), values[20], terminated, truncated, info

    def render(self):
        if self.render_mode is None:
            gym.logger.warn(
                "render() called without a render_mode; pass render_mode='rgb_array' or 'human'"
            )
            return None
        from auv_env.render import AttitudeRenderer

        if self._renderer is None:
            self._renderer = AttitudeRenderer(self.render_mode, self.metadata["render_fps"])
        return self._renderer.draw(
            self._meas[0:3], self._command, self._history, self._prev_action, self._time
        )

    def _observation(self) -> np.ndarray:
        """What ``reset`` and ``step`` return: a copy of the sensor observation, with the
        privileged entries appended when ``privileged_obs``."""
        if not self.privileged_obs:
            return self._obs.copy()
        return np.concatenate(
            [self._obs, np.array([self._beta]), self._privileged], dtype=np.float32
        )

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def new_episode(
        self, rng: np.random.Generator, options: dict[str, Any] | None = None
    ) -> Episode:
        """Draw one episode's scenario, vehicle and initial state from ``rng`` (used by ``reset``
        and by the batched vector env, so that both start episodes identically)."""
        scenario = make_scenario(self.scenario_name, rng, options)
        if self.hydro_perturbation > 0:
            params = self.nominal_params.perturbed(rng, self.hydro_perturbation)
        else:
            params = self.nominal_params
        beta = float(scenario.buoyancy.at(0.0)[0])
        state = self._initial_state(params, scenario, beta, options)
        current = self.stressors.current
        return Episode(
            scenario=scenario,
            params=params,
            param_vector=(
                self._pv_nominal.copy()
                if params is self.nominal_params
                else self.stressors.apply_damage(pack_params(params))
            ),
            thrust=params.thrust(self.speed),
            state=state,
            beta=beta,
            command=scenario.commands.at(0.0).copy(),
            prev_action=unmix(state[13:17]) / self.fin_limit_rad,
            current_rng=(
                np.random.default_rng(int(rng.integers(0, 2**62)))
                if current is not None and current.varies
                else None
            ),
        )

    # ------------------------------------------------------------------ internals: stressors
    def _start_stressors(self, episode: Episode, noise: np.ndarray) -> None:
        """Episode start: the delay line holds the initial (trim) command, the stuck fin is
        free until its time, the current starts at its mean speed."""
        self._delay_buffer[:] = episode.prev_action
        fin = self.stressors.stuck_fin
        self._stuck_due_s = math.inf if fin is None else fin.at_s
        current = self.stressors.current
        if current is not None:
            self._current_speed, self._current_rng = current.speed_mps, episode.current_rng
            self._observe_current(noise)

    def _stress_before_step(
        self, roll: float, elevator: float, rudder: float, t_next: float
    ) -> tuple[float, float, float]:
        """The command the fins receive (the one of ``action_delay_steps`` periods earlier),
        after sticking the stuck fin if its time has come (by the end of this step)."""
        if self._stuck_due_s <= t_next + 1e-9:
            self.stressors.stick(self._pv)
            self._stuck_due_s = math.inf
        if self.action_delay_steps:
            pos = self._delay_pos
            delayed = self._delay_buffer[pos].tolist()
            self._delay_buffer[pos] = (roll, elevator, rudder)
            self._delay_pos = (pos + 1) % self.action_delay_steps
            roll, elevator, rudder = delayed
        return roll, elevator, rudder

    def _drift_with_current(self, noise: np.ndarray) -> None:
        """After a valid step: the position moves with the current held over the period, the
        current's speed takes its next value, the observed velocities are over ground."""
        current = self.stressors.current
        north, east = current.ned(self._current_speed)
        self._state[0] += north * self.control_dt
        self._state[1] += east * self.control_dt
        if current.varies:
            draw = float(self._current_rng.standard_normal())
            self._current_speed = current.next_speed(self._current_speed, draw, self.control_dt)
        self._observe_current(noise)

    def _observe_current(self, noise: np.ndarray) -> None:
        """Observation entries 6-8: the velocity over ground, nu_r + R(q)^T V_c (+ noise)."""
        north, east = self.stressors.current.ned(self._current_speed)
        ground = self._meas[6:9] + noise[6:9] + current_in_body(self._state[3:7], north, east)
        self._obs[6:9] = np.clip(ground.astype(np.float32), self._obs_low[6:9], self._obs_high[6:9])

    # ------------------------------------------------------------------ internals
    def _validate_action(self, action) -> tuple[float, float, float]:
        """(roll, elevator, rudder) of a valid action as Python floats (float64); clipping to
        [-1, 1] happens in the compiled step."""
        if (
            type(action) is np.ndarray
            and (action.dtype is _FLOAT32 or action.dtype is _FLOAT64)
            and action.shape == (3,)
        ):  # the common case (float32 or float64 array of three): no conversion of the array
            x, y, z = action.tolist()
            total = x + y + z
            if total - total == 0.0:  # finite sum: every entry is finite
                return x, y, z
        arr = real_array(action, "action")
        if arr.shape != (3,):
            raise ValueError(
                f"action must have shape (3,) (roll, elevator, rudder), got shape {arr.shape}"
            )
        x, y, z = arr.tolist()
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
            raise ValueError(f"action must be finite, got {arr.tolist()}")
        return x, y, z

    def _initial_state(
        self, params: VehicleParams, scenario: Scenario, beta: float, options: Any = None
    ) -> np.ndarray:
        try:
            point = trim(params, self.speed, beta)
        except RuntimeError:
            source = (
                "options['buoyancy'] starts at"
                if options and "buoyancy" in options
                else f"scenario {scenario.name!r} starts with buoyancy"
            )
            limit = trimmable_buoyancy(params, self.speed, beta)
            raise ValueError(
                f"{source} {beta!r}: vehicle {params.name!r} has no level trim with it at "
                f"{self.speed} m/s, and episodes start trimmed; starting fractions must lie "
                f"within about +-{limit:.3g} (later fractions may use all of (-0.5, 0.5))"
            ) from None
        roll = point.roll + scenario.initial_attitude_offset[0]
        pitch = point.pitch + scenario.initial_attitude_offset[1]
        physical, _ = mix_and_clip(point.virtual_fins, self.fin_limit_rad)
        return make_state(
            position=(0.0, 0.0, INITIAL_DEPTH_M),
            euler=(roll, pitch, scenario.initial_heading),
            velocity=(point.u, point.v, point.w, 0.0, 0.0, 0.0),
            fins=tuple(physical),
        )

    def _advance_schedule(self, which: str, t_next: float) -> bool:
        """Move the commands or buoyancy schedule to ``t_next``; True if its value changed."""
        schedule = self._scenario.commands if which == "commands" else self._scenario.buoyancy
        index = self._cmd_index if which == "commands" else self._buoy_index
        new_index, changed = advance_schedule(schedule, index, t_next)
        if new_index == index:
            return False
        if which == "commands":
            self._cmd_index, self._command = new_index, schedule.values[new_index].copy()
        else:
            self._buoy_index, self._beta = new_index, float(schedule.values[new_index, 0])
        return changed

    def _next_switch(self) -> float:
        """Time of the next switch of either schedule (inf if none): no switch is due while it
        is beyond ``t_next + 1e-9`` (the test of :func:`advance_schedule`)."""
        out = math.inf
        for schedule, index in (
            (self._scenario.commands, self._cmd_index),
            (self._scenario.buoyancy, self._buoy_index),
        ):
            if index + 1 < schedule.times.size:
                out = min(out, float(schedule.times[index + 1]))
        return out

    def _draw_noise(self) -> np.ndarray:
        if self.sensor_noise > 0:
            return self.sensor_noise * NOISE_STD * self.np_random.standard_normal(9)
        return self._zero_noise

    def _info(
        self, diag: np.ndarray, buoyancy_event: bool, command_changed: bool
    ) -> dict[str, Any]:
        return step_info(
            diag, self._meas, self._time, self._command, self._beta, buoyancy_event, command_changed
        )


def step_info(
    diag: np.ndarray,
    meas: np.ndarray,
    time_s: Any,
    command: np.ndarray,
    beta: Any,
    buoyancy_event: Any,
    command_changed: Any,
) -> dict[str, Any]:
    """The info dict of a reset or step, shared by the single and the batched env.

    :param diag: the kernel's diagnostics (:data:`auv_env.physics_step.INFO_SLICES`): (INFO_DIM,) for
        one vehicle (entries become Python scalars), (n, INFO_DIM) for a batch (arrays of n; the
        array entries are views of ``diag``, so pass a copy)
    :param meas: measurement (..., 12) of :func:`auv_env.task.observation.measure`
    """
    one = diag.ndim == 1
    real = float if one else _identity
    flag = bool if one else _identity
    return {
        "time_s": time_s,
        "command": command.copy(),
        "tracking_error": diag[..., 0:3],
        "error_norm": real(diag[..., 3]),
        "fins_rad": diag[..., 4:8],
        "applied_virtual_rad": diag[..., 8:11],
        "saturated": flag(diag[..., 11] != 0.0),
        "buoyancy_fraction": beta,
        "buoyancy_event": buoyancy_event,
        "command_changed": command_changed,
        "depth_m": real(diag[..., 12]),
        "speed_mps": real(diag[..., 13]),
        "f_true": diag[..., 14:17],
        "attitude_rad": meas[..., 0:3].copy(),
        "euler_rates": meas[..., 3:6].copy(),
        "reward_tracking": real(diag[..., 17]),
        "reward_effort": real(diag[..., 18]),
        "reward_smoothness": real(diag[..., 19]),
        "attitude_envelope_exceeded": flag(diag[..., 22] == 0.0),
        "numerical_failure": flag(diag[..., 21] == 0.0),
        "rate_limited": flag(diag[..., 23] != 0.0),
    }


def _identity(value: Any) -> Any:
    return value


def batch_step_info(results: StepResults) -> dict[str, Any]:
    """:func:`step_info` for a batch, from a :class:`auv_env.physics_step.StepResults` of n
    vehicles (the arrays the batched step fills, new each step): the same keys in the same
    order, each an array of n (or (n, k)), a view of ``results`` (so a caller's arrays of an
    earlier step never change)."""
    diag, flags, scalars, triples = results.info, results.flags, results.scalars, results.triples
    # the rows of flags, scalars and triples: auv_env.physics_step.RESULT_FLAGS, StepResults
    return {
        "time_s": scalars[1],
        "command": triples[0],
        "tracking_error": diag[:, 0:3],
        "error_norm": diag[:, 3],
        "fins_rad": diag[:, 4:8],
        "applied_virtual_rad": diag[:, 8:11],
        "saturated": flags[4],
        "buoyancy_fraction": scalars[2],
        "buoyancy_event": flags[2],
        "command_changed": flags[3],
        "depth_m": diag[:, 12],
        "speed_mps": diag[:, 13],
        "f_true": diag[:, 14:17],
        "attitude_rad": triples[1],
        "euler_rates": triples[2],
        "reward_tracking": diag[:, 17],
        "reward_effort": diag[:, 18],
        "reward_smoothness": diag[:, 19],
        "attitude_envelope_exceeded": flags[5],
        "numerical_failure": flags[6],
        "rate_limited": flags[7],
    }


def _single_info(
    diag: np.ndarray,
    values: list[float],
    meas: np.ndarray,
    time_s: float,
    command: np.ndarray,
    beta: float,
    buoyancy_event: bool,
    command_changed: bool,
) -> dict[str, Any]:
    """:func:`step_info` for one vehicle, with the scalars read from ``values`` =
    ``diag.tolist()`` (the same Python floats and bools, without an indexing call per entry)."""
    return {
        "time_s": time_s,
        "command": command.copy(),
        "tracking_error": diag[0:3],
        "error_norm": values[3],
        "fins_rad": diag[4:8],
        "applied_virtual_rad": diag[8:11],
        "saturated": values[11] != 0.0,
        "buoyancy_fraction": beta,
        "buoyancy_event": buoyancy_event,
        "command_changed": command_changed,
        "depth_m": values[12],
        "speed_mps": values[13],
        "f_true": diag[14:17],
        "attitude_rad": meas[0:3].copy(),
        "euler_rates": meas[3:6].copy(),
        "reward_tracking": values[17],
        "reward_effort": values[18],
        "reward_smoothness": values[19],
        "attitude_envelope_exceeded": values[22] == 0.0,
        "numerical_failure": values[21] == 0.0,
        "rate_limited": values[23] != 0.0,
    }


def real_array(value: Any, name: str) -> np.ndarray:
    """``value`` as a float64 array, if it holds real numbers (int or float entries).

    :raises ValueError: for complex, bool, string, datetime or other non-real entries, which
        NumPy would otherwise convert (dropping an imaginary part with a warning, parsing a
        string, reading a bool as 0 or 1)
    """
    arr = np.asarray(value)
    kind = arr.dtype.kind
    if kind == "O":  # e.g. a list mixing Python numbers and other objects
        flat = arr.reshape(-1).tolist()
        if all(isinstance(v, numbers.Real) and not isinstance(v, (bool, np.bool_)) for v in flat):
            return np.array(arr, dtype=np.float64)
    elif kind in "fiu":
        return np.array(arr, dtype=np.float64)
    raise ValueError(
        f"{name} must hold real numbers (float or int), got dtype {arr.dtype}: {value!r}"
    )


def advance_schedule(schedule: PiecewiseConstant, index: int, t_next: float) -> tuple[int, bool]:
    """Move a schedule from its segment ``index`` to the one active at ``t_next`` (shared by the
    single and the batched env).

    :return: (new index, True if the value changed); ``(index, False)`` when no switch is due
    """
    if index + 1 >= schedule.times.size or schedule.times[index + 1] > t_next + 1e-9:
        return index, False
    new_index = schedule.index_at(t_next)
    return new_index, bool(np.any(schedule.values[new_index] != schedule.values[index]))


def check_seed(seed: Any) -> int | None:
    """``seed`` as a Python int (or None); the one seed check of the single and the batched env.

    :raises ValueError: for anything but None or an integer >= 0 (Python int or NumPy integer;
        bool is rejected).
    """
    if seed is None:
        return None
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(
            f"seed must be None or an int >= 0 (a Python int or NumPy integer, not bool), "
            f"got {seed!r} ({type(seed).__name__})"
        )
    return int(seed)


def episode_steps(duration_s: float, control_dt: float) -> int:
    """Number of control steps of an episode of ``duration_s``: ``ceil(duration_s / control_dt)``,
    where a ratio within 1e-9 (relative) of a whole number counts as that number."""
    ratio = duration_s / control_dt
    nearest = round(ratio)
    if abs(ratio - nearest) <= 1e-9 * max(1.0, ratio):
        return max(1, int(nearest))
    return max(1, math.ceil(ratio))


def trimmable_buoyancy(params: VehicleParams, speed: float, beta: float) -> float:
    """About the largest |buoyancy fraction| (towards the sign of ``beta``) with a level trim at
    ``speed``, by bisection between 0 and |beta| (0 if even neutral buoyancy does not trim)."""
    sign = 1.0 if beta >= 0 else -1.0
    lo, hi = 0.0, abs(beta)
    for _ in range(12):
        mid = 0.5 * (lo + hi)
        try:
            trim(params, speed, sign * mid)
            lo = mid
        except RuntimeError:
            hi = mid
    return lo
