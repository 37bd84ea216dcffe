"""``AUVAttitude-v0`` as a native batched Gymnasium vector env: n vehicles in one process.

``gym.make_vec("AUVAttitude-v0", num_envs=n)`` returns :class:`AUVAttitudeVectorEnv`. It runs the
same code as the single env: episodes are drawn by :meth:`AUVAttitudeEnv.new_episode`, schedules
advance as :func:`auv_env.env.advance_schedule` does, and every control step of all n vehicles
is one call of the compiled :func:`auv_env.physics_step.control_step_batch`. That call cuts the
batch into blocks of 16 vehicles, advances their clocks and schedules, integrates each block
with SIMD across its vehicles, checks the new states and fills the arrays the step returns (new
ones each step), and spreads the blocks over numba's threads; the single env's
:func:`auv_env.physics_step.control_step` is the same control-step code run on a block of one
vehicle. The only per-vehicle Python work in a step is for vehicles whose episode starts (reset)
and the sensor-noise draw when ``sensor_noise`` > 0 (each vehicle has its own generator).
"""

from __future__ import annotations

import os
import sys
import threading
from typing import Any

import numba
import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from auv_env.config import EnvConfig
from auv_env.dynamics.model import LANES, PARAM_DIM, STATE_DIM
from auv_env.env import (
    AUVAttitudeEnv,
    batch_step_info,
    check_seed,
    episode_steps,
    real_array,
)
from auv_env.fins import unmix
from auv_env.physics_step import (
    INFO_DIM,
    INFO_SLICES,
    RESULT_FLAGS,
    Episodes,
    StepConstants,
    StepInputs,
    StepOutputs,
    StepResults,
    Vehicles,
    control_step_batch,
    copy_results,
    diagnostics,
    pack_param_blocks,
    probe_threading_layer,
    write_observation,
)
from auv_env.task.observation import (
    NOISE_STD,
    OBS_DIM,
    PRIVILEGED_NAMES,
    measure,
    privileged_block,
)
from auv_env.task.scenarios import Scenario
from auv_env.task.stressors import current_in_body

__all__ = ["AUVAttitudeVectorEnv"]

_NUMERICAL_OK = INFO_SLICES["numerical_ok"]
_ENVELOPE_OK = INFO_SLICES["envelope_ok"]
# the schedules' padded arrays hold this many segments at first (grown when an episode needs)
_SCHEDULE_CAPACITY = 8
# _new_results keeps this many sets of returned arrays for reuse (a caller that keeps the last
# step's outputs while it steps again needs two)
_RESULTS_POOL = 3


def _refcounts(arrays: tuple) -> list[int]:
    """The reference count of each array of ``arrays``, as this function sees it."""
    return [sys.getrefcount(array) for array in arrays]


# what _refcounts gives for an array that only its tuple refers to (measured rather than
# assumed: CPython 3.14 counts the references of the interpreter's own stack differently)
_UNHELD = _refcounts((np.empty(0),))[0]
# Episodes.max_steps without max_episode_steps: a step count never reached
_NO_LIMIT = np.iinfo(np.int64).max
# numba's parallel launch releases the GIL, and its workqueue threading layer (the fork-safe one
# auv_env selects, see auv_env/__init__.py) aborts the process on concurrent launches: batched
# steps from several Python threads take turns (each uses all of numba's threads anyway)
_KERNEL_LOCK = threading.Lock()
# set in a child forked from a process that ran parallel code on GNU OpenMP, where a parallel
# launch gets the child killed (SIGTERM); the batched env raises instead
_FORKED_AFTER_GNU_OMP = False


class AUVAttitudeVectorEnv(VectorEnv):
    r"""``num_envs`` independent copies of :class:`~auv_env.env.AUVAttitudeEnv`, stepped together.

    Spaces, observations, rewards, termination and truncation of each sub-env are those of the
    single env (see its docstring); ``single_observation_space`` / ``single_action_space`` are
    the single env's spaces, ``observation_space`` is ``Box((n, 18))`` and ``action_space``
    ``Box(-1, 1, (n, 3))``.

    **Equivalence.** Sub-env i reset with seed s + i produces the same episodes (scenario,
    buoyancy events, initial state, sensor noise) and the same trajectory as
    ``gym.make("AUVAttitude-v0")`` reset with seed s + i under the same actions, and the same
    outputs as Gymnasium's ``SyncVectorEnv`` over single envs in the same autoreset mode.

    **Seeding.** ``reset(seed=s)`` seeds sub-env i with s + i; ``seed`` may also be a list of
    n ints or ``None`` entries. Each sub-env has its own generator (``np_random`` is a tuple).

    **Autoreset** (``autoreset_mode``, declared in ``metadata["autoreset_mode"]``):

    * ``NEXT_STEP`` (default, as Gymnasium 1.x): the step after a sub-env terminated or was
      truncated ignores its action and returns its reset observation, reward 0,
      ``terminated = truncated = False`` and its reset info.
    * ``SAME_STEP``: a sub-env that ends is reset in the same step; its observation is the reset
      one, the last observation and info are in ``info["final_obs"]`` (object array, ``None``
      for the others) and ``info["final_info"]``, masked by ``info["_final_obs"]``.
    * ``DISABLED``: ended sub-envs must be reset with ``reset(options={"reset_mask": mask})``
      before the next step (stepping one raises ``RuntimeError``).

    Autoresets start episodes with default options (as ``SyncVectorEnv``, which calls
    ``env.reset()``); for shorter training episodes pass ``max_episode_steps``.

    **Reset options**: those of the single env, applied to every sub-env being reset, plus
    ``"reset_mask"`` (bool array (n,)): reset only those sub-envs; the others keep their state
    and their last observation, and ``info`` then carries only the reset sub-envs' entries.

    **Info**: a dict of arrays with leading dimension n, one per key of the single env's info,
    each with a boolean ``"_key"`` mask (Gymnasium's vector convention).

    :param num_envs: number of vehicles n (>= 1)
    :param vehicle: as :class:`AUVAttitudeEnv` (every sub-env alike)
    :param scenario: as :class:`AUVAttitudeEnv`
    :param config: an :class:`auv_env.config.EnvConfig` (then give no other argument of the
        task)
    :param env_kwargs: every other keyword argument of :class:`AUVAttitudeEnv` (``speed``,
        ``control_dt``, ..., ``current``: the fields of :class:`auv_env.config.EnvConfig`),
        checked by the same config as the single env's; an unknown one is an error
    :param render_mode: ``None`` or ``"rgb_array"`` (``render()`` returns one frame per sub-env)
    :param autoreset_mode: an :class:`~gymnasium.vector.AutoresetMode` or its value string
    :param max_episode_steps: truncate each episode after this many steps (what ``TimeLimit``
        does for ``gym.make``); ``None``: only the scenario's duration truncates
    """

    metadata = {
        "render_modes": ["rgb_array"],
        "render_fps": AUVAttitudeEnv.metadata["render_fps"],
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    def __init__(
        self,
        num_envs: int = 1,
        vehicle: Any = "vt690_rev12",
        scenario: str = "random",
        render_mode: str | None = None,
        *,
        config: EnvConfig | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        max_episode_steps: int | None = None,
        **env_kwargs: Any,
    ) -> None:
        super().__init__()
        # first, so that close() (called by Gymnasium's __del__) works if a check below raises
        self._renderers: list[Any] | None = None
        if not (_is_int(num_envs) and num_envs >= 1):
            raise ValueError(f"num_envs must be an int >= 1, got {num_envs!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode={render_mode!r} is not supported by the vector env; "
                f"use one of {self.metadata['render_modes']} or None"
            )
        steps = max_episode_steps
        steps_ok = steps is None or (_is_int(steps) and steps >= 1)
        if not steps_ok:
            raise ValueError(
                f"max_episode_steps must be None or an int >= 1, got {max_episode_steps!r}"
            )
        # one validated configuration, shared with the template that draws the episodes
        if config is None:
            config = EnvConfig.from_kwargs(vehicle=vehicle, scenario=scenario, **env_kwargs)
        elif env_kwargs or vehicle != "vt690_rev12" or scenario != "random":
            given = [
                *(["vehicle"] if vehicle != "vt690_rev12" else []),
                *(["scenario"] if scenario != "random" else []),
                *sorted(env_kwargs),
            ]
            raise ValueError(
                f"give config or the env's keyword arguments, not both: got config and {given}"
            )
        self._template = AUVAttitudeEnv(config=config)
        #: the validated configuration (:class:`auv_env.config.EnvConfig`)
        self.config = config
        self.autoreset_mode = _autoreset_mode(autoreset_mode)
        self.metadata = {**type(self).metadata, "autoreset_mode": self.autoreset_mode}
        self.num_envs = int(num_envs)
        self.render_mode = render_mode
        self.max_episode_steps = None if max_episode_steps is None else int(max_episode_steps)
        self.single_observation_space = self._template.observation_space
        self.single_action_space = self._template.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._allocate()

    # ------------------------------------------------------------------ attributes
    @property
    def obs_names(self) -> tuple[str, ...]:
        """Names of the 18 observation entries (as the single env)."""
        return self._template.obs_names

    @property
    def control_dt(self) -> float:
        """Control period, s."""
        return self._template.control_dt

    @property
    def physics_dt(self) -> float:
        """RK4 step, s."""
        return self._template.physics_dt

    @property
    def fin_limit_rad(self) -> float:
        """Per-fin deflection limit, rad (the action unit)."""
        return self._template.fin_limit_rad

    @property
    def fin_time_constant(self) -> float:
        """First-order fin lag, s (0: ideal fins)."""
        return self._template.fin_time_constant

    @property
    def fin_rate_limit_dps(self) -> float | None:
        """The fins' rate (slew) limit, deg/s, or None: no limit."""
        return self._template.fin_rate_limit_dps

    @property
    def speed(self) -> float:
        """Commanded speed, m/s."""
        return self._template.speed

    @property
    def stressors(self) -> Any:
        """The validated stressors (:class:`auv_env.task.stressors.Stressors`), as the single
        env's."""
        return self._template.stressors

    @property
    def action_delay_steps(self) -> int:
        """Transport delay of the fin commands, control periods."""
        return self._template.action_delay_steps

    @property
    def fin_effectiveness(self) -> tuple[float, float, float, float]:
        """Factor of each fin's force and moment (top, bottom, port, starboard)."""
        return self._template.fin_effectiveness

    @property
    def stuck_fin(self) -> dict[str, Any] | None:
        """The stuck fin as given, or None."""
        return self._template.stuck_fin

    @property
    def current(self) -> dict[str, Any] | None:
        """The ocean current as given, or None."""
        return self._template.current

    @property
    def sensor_noise(self) -> float:
        """Multiplier of the sensor-noise standard deviations."""
        return self._template.sensor_noise

    @property
    def noise_std_per_unit(self) -> dict[str, float]:
        """1-sigma sensor noise per unit of ``sensor_noise`` (as the single env)."""
        return self._template.noise_std_per_unit

    @property
    def scenario_name(self) -> str:
        """Default scenario of every episode (``reset(options={"scenario": ...})`` overrides)."""
        return self._template.scenario_name

    def design_model(self) -> tuple[np.ndarray, np.ndarray]:
        """(A, B) of the paper's form (27) for the nominal vehicle (as the single env)."""
        return self._template.design_model()

    @property
    def states(self) -> np.ndarray:
        """A copy of the (n, 17) simulator states (layout of :mod:`auv_env.dynamics.model`)."""
        return self._states.copy()

    @property
    def np_random(self) -> tuple[np.random.Generator, ...]:
        """The sub-envs' generators (each created on first use if never seeded)."""
        return tuple(self._rng(i) for i in range(self.num_envs))

    @property
    def np_random_seed(self) -> tuple[int | None, ...]:
        """The seed of each sub-env's generator (-1 if it was set directly)."""
        for i in range(self.num_envs):
            self._rng(i)
        return tuple(self._seeds)

    # ------------------------------------------------------------------ gymnasium API
    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset all sub-envs (or those of ``options["reset_mask"]``); returns (obs, info)."""
        seeds = self._seed_list(seed)
        options = dict(options or {})
        mask = self._reset_mask(options.pop("reset_mask", None))
        if options:
            # validate before any sub-env changes (the draw uses a throwaway generator)
            self._template.new_episode(np.random.default_rng(0), options)
        rows = np.flatnonzero(mask)
        for i in rows:
            if seeds[i] is not None:
                self._rngs[i], self._seeds[i] = seeding.np_random(seeds[i])
        self._start_episodes(rows, options or None)
        self._needs_reset[rows] = False
        self._has_reset = True
        results = self._new_results()
        self._copy_results(np.arange(self.num_envs), results)
        info = _with_masks(batch_step_info(results), self.num_envs)
        if not mask.all():
            info = _masked_info(info, mask)
        return self._observation(results), info

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Advance every sub-env by one control period (autoresetting as ``autoreset_mode``)."""
        if not self._has_reset:
            raise RuntimeError("step() called before reset()")
        actions = self._validate_actions(actions)
        if self._template._stressed:
            actions = self._stress_before_step(actions)
        pending = None  # the sub-envs that ended last step (reset after this one: NEXT_STEP)
        if self._needs_reset.any():
            pending = self._needs_reset.copy()  # the compiled step overwrites _needs_reset
            if self.autoreset_mode == AutoresetMode.DISABLED:
                raise RuntimeError(
                    f"sub-envs {np.flatnonzero(pending).tolist()} ended; with "
                    "autoreset_mode=DISABLED reset them with "
                    "reset(options={'reset_mask': mask}) before stepping"
                )
        stepping = self._all_true if pending is None else ~pending  # _all_true: read only
        if self._template.sensor_noise > 0:
            self._draw_step_noise(np.flatnonzero(stepping))
        results = self._new_results()
        # clocks, schedules, the control step, termination and the returned arrays: one call
        _step_kernel(
            *self._step_vehicles,
            *StepInputs(
                betas=self._betas_during,
                actions=actions,
                commands=self._commands,
                noises=self._noise,
                prev_actions=self._prev_actions,
            ),
            *self._step_constants,
            *self._step_outputs,
            *self._step_episodes,
            *results,
        )
        if self._template.stressors.current is not None:
            self._drift_with_current(stepping & (results.info[:, _NUMERICAL_OK] != 0.0))
            results.obs[:, 6:9] = self._obs[:, 6:9]  # the drift's velocity over ground
        if self.render_mode is not None:
            self._record_history(np.flatnonzero(stepping))
        rewards, (terminated, truncated) = results.scalars[0], results.flags[0:2]
        if pending is not None:  # NEXT_STEP autoreset
            rows = np.flatnonzero(pending)
            self._start_episodes(rows, None)
            self._copy_results(rows, results)
            rewards[rows] = 0.0
            terminated[rows] = truncated[rows] = False
            self._needs_reset[rows] = False
        info = _with_masks(batch_step_info(results), self.num_envs)
        if self.autoreset_mode == AutoresetMode.SAME_STEP and self._needs_reset.any():
            info = self._same_step_reset(self._needs_reset.copy(), info, results)
            self._needs_reset[:] = False
        return self._observation(results), rewards, terminated, truncated, info

    def render(self) -> tuple[np.ndarray, ...] | None:
        """One rgb frame per sub-env (``render_mode="rgb_array"``), each drawn by its own
        renderer exactly as the single env draws it."""
        if self.render_mode is None:
            from gymnasium import logger

            logger.warn("render() called without a render_mode; pass render_mode='rgb_array'")
            return None
        from auv_env.render import AttitudeRenderer

        if self._renderers is None:
            fps = self.metadata["render_fps"]
            self._renderers = [
                AttitudeRenderer(self.render_mode, fps) for _ in range(self.num_envs)
            ]
        return tuple(
            renderer.draw(
                self._meas[i, 0:3],
                self._commands[i],
                self._history[i],
                self._prev_actions[i],
                float(self._time[i]),
            )
            for i, renderer in enumerate(self._renderers)
        )

    def close_extras(self, **kwargs: Any) -> None:
        for renderer in getattr(self, "_renderers", None) or ():
            renderer.close()
        self._renderers = None

    # ------------------------------------------------------------------ internals: setup
    def _allocate(self) -> None:
        """Per-sub-env arrays: row i belongs to sub-env i."""
        n, template = self.num_envs, self._template
        self._states = np.zeros((n, STATE_DIM))
        self._pvs = np.tile(template._pv, (n, 1))
        # the rows of _pvs in the compiled step's lane layout, repacked when an episode starts
        self._pblocks = np.zeros(((n + LANES - 1) // LANES, PARAM_DIM * LANES))
        pack_param_blocks(self._pvs, np.arange(n), self._pblocks)
        self._betas = np.zeros(n)
        self._betas_during = np.zeros(n)  # written by the compiled step
        self._thrusts = np.full(n, template._thrust)
        self._limits = np.full(n, template.fin_limit_rad)
        self._fin_taus = np.full(n, template.fin_time_constant)
        self._fin_rates = np.full(n, template._fin_rate_rad)
        self._design_bs = np.tile(template._design_b, (n, 1))
        self._commands = np.zeros((n, 3))
        self._noise = np.zeros((n, 9))
        self._noise_scale = template.sensor_noise * NOISE_STD
        self._prev_actions = np.zeros((n, 3))
        self._meas = np.zeros((n, 12))
        self._obs = np.zeros((n, OBS_DIM), dtype=np.float32)
        # the oracle's hydrodynamic entries per sub-env (privileged_obs), None without
        self._privileged = (
            np.zeros((n, len(PRIVILEGED_NAMES) - 1)) if self.config.privileged_obs else None
        )
        # the diagnostics of each sub-env's episode start (a step writes its own into the
        # StepResults it returns)
        self._diag = np.zeros((n, INFO_DIM))
        self._valid = np.ones(n, dtype=np.bool_)
        # the compiled step's bundles of the arrays above (allocated once, changed in place),
        # as plain tuples, passed field by field (physics_step); the inputs and the results are
        # made per step, the episodes' bundle again when the schedules grow (_store_schedules)
        self._step_vehicles = tuple(
            Vehicles(
                states=self._states,
                pvs=self._pvs,
                thrusts=self._thrusts,
                limits=self._limits,
                fin_taus=self._fin_taus,
                fin_rates=self._fin_rates,
                design_bs=self._design_bs,
                pblocks=self._pblocks,
            )
        )
        self._step_constants = tuple(
            StepConstants(
                dt=template.physics_dt,
                n_sub=template.n_substeps,
                max_att=template.max_attitude_rad,
                rw=template._reward_vec,
                obs_low=template._obs_low,
                obs_high=template._obs_high,
            )
        )
        self._step_outputs = tuple(
            StepOutputs(meas=self._meas, obs=self._obs, info=self._diag, valid=self._valid)
        )
        self._time = np.zeros(n)
        self._elapsed = np.zeros(n, dtype=np.int64)
        self._episode_steps = np.zeros(n, dtype=np.int64)
        self._cmd_index = np.zeros(n, dtype=np.int64)
        self._buoy_index = np.zeros(n, dtype=np.int64)
        self._next_cmd_time = np.full(n, np.inf)
        self._next_buoy_time = np.full(n, np.inf)
        self._command_changed = np.zeros(n, dtype=np.bool_)
        self._buoyancy_event = np.zeros(n, dtype=np.bool_)
        self._needs_reset = np.zeros(n, dtype=np.bool_)
        self._all_true = np.ones(n, dtype=np.bool_)
        self._has_reset = False
        self._results_pool: list[StepResults] = []  # _new_results
        self._scenarios: list[Scenario | None] = [None] * n
        # each sub-env's schedules as padded rows (physics_step.Episodes), for the compiled step
        self._cmd_times = np.zeros((n, _SCHEDULE_CAPACITY))
        self._cmd_values = np.zeros((n, _SCHEDULE_CAPACITY, 3))
        self._cmd_len = np.zeros(n, dtype=np.int64)
        self._buoy_times = np.zeros((n, _SCHEDULE_CAPACITY))
        self._buoy_values = np.zeros((n, _SCHEDULE_CAPACITY))
        self._buoy_len = np.zeros(n, dtype=np.int64)
        self._bundle_episodes()
        self._rngs: list[np.random.Generator | None] = [None] * n
        self._seeds: list[int | None] = [None] * n
        self._history: list[list[np.ndarray]] = [[] for _ in range(n)]
        # stressors (as the single env's): the delay line of every sub-env (one shared write
        # position), the time each stuck fin sticks, the current's speed and generator
        self._delay_buffer = np.zeros((n, template.action_delay_steps, 3))
        self._delay_pos = 0
        self._stuck_due_s = np.full(n, np.inf)
        self._current_speed = np.zeros(n)
        self._current_rngs: list[np.random.Generator | None] = [None] * n

    def _bundle_episodes(self) -> None:
        """The compiled step's :class:`Episodes` bundle (again when a schedule array grew)."""
        self._step_episodes = tuple(
            Episodes(
                elapsed=self._elapsed,
                time=self._time,
                episode_steps=self._episode_steps,
                needs_reset=self._needs_reset,
                betas=self._betas,
                command_changed=self._command_changed,
                buoyancy_event=self._buoyancy_event,
                cmd_times=self._cmd_times,
                cmd_values=self._cmd_values,
                cmd_len=self._cmd_len,
                cmd_index=self._cmd_index,
                next_cmd_time=self._next_cmd_time,
                buoy_times=self._buoy_times,
                buoy_values=self._buoy_values,
                buoy_len=self._buoy_len,
                buoy_index=self._buoy_index,
                next_buoy_time=self._next_buoy_time,
                control_dt=float(self._template.control_dt),
                max_steps=_NO_LIMIT if self.max_episode_steps is None else self.max_episode_steps,
            )
        )

    def _store_schedules(self, i: int, scenario: Scenario) -> None:
        """Sub-env i's command and buoyancy schedules into row i of the padded arrays (grown
        first if they are too short for them)."""
        commands, buoyancy = scenario.commands, scenario.buoyancy
        size = max(commands.times.size, buoyancy.times.size)
        if size > self._cmd_times.shape[1]:
            capacity = max(size, 2 * self._cmd_times.shape[1])
            self._cmd_times = _widen(self._cmd_times, capacity)
            self._cmd_values = _widen(self._cmd_values, capacity)
            self._buoy_times = _widen(self._buoy_times, capacity)
            self._buoy_values = _widen(self._buoy_values, capacity)
            self._bundle_episodes()
        k = commands.times.size
        self._cmd_times[i, :k], self._cmd_values[i, :k], self._cmd_len[i] = (
            commands.times,
            commands.values,
            k,
        )
        k = buoyancy.times.size
        self._buoy_times[i, :k], self._buoy_values[i, :k], self._buoy_len[i] = (
            buoyancy.times,
            buoyancy.values[:, 0],
            k,
        )

    def _rng(self, i: int) -> np.random.Generator:
        if self._rngs[i] is None:
            self._rngs[i], self._seeds[i] = seeding.np_random()
        return self._rngs[i]

    def _seed_list(self, seed: int | list[int | None] | None) -> list[int | None]:
        if isinstance(seed, (list, tuple)):
            if len(seed) != self.num_envs:
                raise ValueError(
                    f"seed as a list must have one entry per sub-env ({self.num_envs}), "
                    f"got {len(seed)}"
                )
            return [check_seed(s) for s in seed]  # the single env's check, per entry
        base = check_seed(seed)
        if base is None:
            return [None] * self.num_envs
        return [base + i for i in range(self.num_envs)]

    def _reset_mask(self, mask: Any) -> np.ndarray:
        if mask is None:
            return np.ones(self.num_envs, dtype=np.bool_)
        n = self.num_envs
        if not (isinstance(mask, np.ndarray) and mask.dtype == np.bool_ and mask.shape == (n,)):
            raise ValueError(
                f"options['reset_mask'] must be a bool numpy array of shape "
                f"({self.num_envs},), got {mask!r}"
            )
        if not mask.any():
            raise ValueError("options['reset_mask'] must select at least one sub-env, got none")
        return mask

    def _validate_actions(self, actions: Any) -> np.ndarray:
        """A float64 copy of valid actions; clipping to [-1, 1] happens in the compiled step
        (as in the single env)."""
        if type(actions) is np.ndarray and actions.dtype.kind == "f":  # the common case
            arr = np.array(actions, dtype=np.float64)
        else:
            arr = real_array(actions, "actions")
        if arr.shape != (self.num_envs, 3):
            raise ValueError(
                f"actions must have shape ({self.num_envs}, 3) (roll, elevator, "
                f"rudder per sub-env), got shape {arr.shape}"
            )
        total = arr.sum()
        if not total - total == 0.0 and not np.isfinite(arr).all():  # cheap test first
            bad = np.flatnonzero(~np.isfinite(arr).all(axis=1)).tolist()
            raise ValueError(f"actions must be finite; sub-envs {bad} got {arr[bad].tolist()}")
        return arr

    # ------------------------------------------------------------------ internals: episodes
    def _start_episodes(self, rows: np.ndarray, options: dict[str, Any] | None) -> None:
        """Reset the sub-envs ``rows``: the single env's reset, row by row (same RNG draws)."""
        for i in rows:
            self._start_episode(int(i), options)
        pack_param_blocks(self._pvs, np.asarray(rows, dtype=np.int64), self._pblocks)
        self._command_changed[rows] = False
        self._buoyancy_event[rows] = False
        self._time[rows] = 0.0
        self._elapsed[rows] = 0
        self._cmd_index[rows] = 0
        self._buoy_index[rows] = 0

    def _start_episode(self, i: int, options: dict[str, Any] | None) -> None:
        template = self._template
        episode = template.new_episode(self._rng(i), options)
        scenario = episode.scenario
        self._scenarios[i] = scenario
        self._pvs[i], self._thrusts[i] = episode.param_vector, episode.thrust
        self._states[i], self._betas[i] = episode.state, episode.beta
        self._commands[i], self._prev_actions[i] = episode.command, episode.prev_action
        if self._privileged is not None:
            self._privileged[i] = privileged_block(episode.params, template.nominal_params)
        self._episode_steps[i] = episode_steps(scenario.duration_s, template.control_dt)
        self._next_cmd_time[i] = _next_switch_time(scenario.commands.times, 0)
        self._next_buoy_time[i] = _next_switch_time(scenario.buoyancy.times, 0)
        self._store_schedules(i, scenario)
        state, meas = self._states[i], self._meas[i]
        if not measure(state, self._pvs[i], self._betas[i], self._thrusts[i], meas):
            raise RuntimeError(f"sub-env {i}: initial attitude is singular")
        noise = self._reset_noise(i)
        write_observation(
            meas,
            self._commands[i],
            noise,
            self._prev_actions[i],
            template._obs_low,
            template._obs_high,
            self._obs[i],
        )
        if template._stressed:
            self._start_stressors(i, episode, noise)
        diag = self._diag[i]
        diag[:] = 0.0
        diagnostics(
            state,
            meas,
            self._commands[i],
            unmix(state[13:17]),
            template.fin_limit_rad,
            self._design_bs[i],
            diag,
        )
        diag[_NUMERICAL_OK] = diag[_ENVELOPE_OK] = 1.0
        self._valid[i] = True
        self._history[i] = []

    def _start_stressors(self, i: int, episode: Any, noise: np.ndarray) -> None:
        """As the single env's: the delay line holds the initial command, the stuck fin is free
        until its time, the current starts at its mean speed."""
        stressors = self._template.stressors
        self._delay_buffer[i] = episode.prev_action
        fin = stressors.stuck_fin
        self._stuck_due_s[i] = np.inf if fin is None else fin.at_s
        if stressors.current is not None:
            self._current_speed[i] = stressors.current.speed_mps
            self._current_rngs[i] = episode.current_rng
            self._observe_current(np.array([i]), noise[None, :])

    def _stress_before_step(self, actions: np.ndarray) -> np.ndarray:
        """The commands the fins receive (each sub-env's of ``action_delay_steps`` periods
        earlier), after sticking the stuck fins whose time has come by the end of this step."""
        t_next = (self._elapsed + 1) * self.control_dt
        stuck = np.flatnonzero(self._stuck_due_s <= t_next + 1e-9)
        for i in stuck.tolist():
            self._template.stressors.stick(self._pvs[i])
            self._stuck_due_s[i] = np.inf
        if stuck.size:  # the compiled step reads the stuck fins from the packed rows
            pack_param_blocks(self._pvs, stuck, self._pblocks)
        d = self._template.action_delay_steps
        if d:
            pos = self._delay_pos
            delayed = self._delay_buffer[:, pos].copy()
            self._delay_buffer[:, pos] = actions
            self._delay_pos = (pos + 1) % d
            return delayed
        return actions

    def _drift_with_current(self, valid: np.ndarray) -> None:
        """As the single env's, for the sub-envs of ``valid``: those stepping whose step was
        numerically valid."""
        current = self._template.stressors.current
        rows = np.flatnonzero(valid)
        dt = self.control_dt
        for i in rows.tolist():
            north, east = current.ned(float(self._current_speed[i]))
            self._states[i, 0] += north * dt
            self._states[i, 1] += east * dt
            if current.varies:
                draw = float(self._current_rngs[i].standard_normal())
                speed = current.next_speed(float(self._current_speed[i]), draw, dt)
                self._current_speed[i] = speed
        self._observe_current(rows, self._noise[rows])

    def _observe_current(self, rows: np.ndarray, noise: np.ndarray) -> None:
        """Observation entries 6-8 of ``rows``: the velocity over ground (+ noise)."""
        if rows.size == 0:
            return
        current, template = self._template.stressors.current, self._template
        cos, sin = current.direction_cos_sin  # math.cos/sin, as the single env's current.ned
        north, east = self._current_speed[rows] * cos, self._current_speed[rows] * sin
        body = current_in_body(self._states[rows, 3:7], north, east)
        ground = self._meas[rows, 6:9] + noise[:, 6:9] + body
        self._obs[rows, 6:9] = np.clip(
            ground.astype(np.float32), template._obs_low[6:9], template._obs_high[6:9]
        )

    def _observation(self, results: StepResults) -> np.ndarray:
        """What ``reset`` and ``step`` return: the sensor observations of ``results`` (a new
        array), with the privileged entries appended when ``privileged_obs`` (as the single
        env)."""
        if self._privileged is None:
            return results.obs
        return np.concatenate(
            [results.obs, self._betas[:, None], self._privileged], axis=1, dtype=np.float32
        )

    def _new_results(self) -> StepResults:
        """Arrays for what a step (or a reset) returns, which :func:`copy_results` or the
        compiled step fill: those of an earlier step that nothing refers to any more (every
        returned array and info entry is one of them or a view of one, and a view refers to
        its base), else new ones. So what a caller kept of an earlier step never changes, and
        a caller that keeps nothing gets the same warm memory back: new arrays of ~0.4 MB at
        1024 envs cost the step about 0.18 us per vehicle in page faults and cache misses."""
        for results in self._results_pool:
            if all(count == _UNHELD for count in _refcounts(results)):
                return results
        n = self.num_envs
        results = StepResults(
            obs=np.empty((n, OBS_DIM), dtype=np.float32),
            info=np.empty((n, INFO_DIM)),
            flags=np.empty((len(RESULT_FLAGS), n), dtype=np.bool_),
            scalars=np.empty((3, n)),
            triples=np.empty((3, n, 3)),
        )
        if len(self._results_pool) < _RESULTS_POOL:
            self._results_pool.append(results)
        return results

    def _copy_results(self, rows: np.ndarray, results: StepResults) -> None:
        """Rows ``rows`` of ``results`` (but the reward, terminated and truncated) from the
        sub-envs' state, for sub-envs whose episode started after the compiled step filled
        them (or in reset)."""
        copy_results(
            rows,
            self._commands,
            self._meas,
            self._obs,
            self._diag,
            self._time,
            self._betas,
            self._command_changed,
            self._buoyancy_event,
            *results,
        )

    def _same_step_reset(
        self, done: np.ndarray, step_info: dict[str, Any], results: StepResults
    ) -> dict[str, Any]:
        """Reset the ended sub-envs now; their last obs and info go to final_obs / final_info
        (``results`` then holds the reset ones)."""
        rows = np.flatnonzero(done)
        final_obs = np.full(self.num_envs, None, dtype=object)
        observation = self._observation(results).copy()  # results' rows change below
        for i in rows:
            final_obs[i] = observation[i]
        final_info = _masked_info(step_info, done)  # new arrays: results changes below
        self._start_episodes(rows, None)
        self._copy_results(rows, results)
        info = _with_masks(batch_step_info(results), self.num_envs)
        info["final_obs"], info["_final_obs"] = final_obs, done.copy()
        info["final_info"], info["_final_info"] = final_info, done.copy()
        return info

    # ------------------------------------------------------------------ internals: stepping
    def _reset_noise(self, i: int) -> np.ndarray:
        if self._template.sensor_noise > 0:
            return self._noise_scale * self._rng(i).standard_normal(9)
        return self._template._zero_noise

    def _draw_step_noise(self, rows: np.ndarray) -> None:
        """One standard-normal draw of 9 per stepping sub-env, from its own generator."""
        if self._template.sensor_noise > 0 and rows.size:
            draws = np.stack([self._rngs[i].standard_normal(9) for i in rows])
            self._noise[rows] = self._noise_scale * draws

    def _record_history(self, rows: np.ndarray) -> None:
        for i in rows:
            self._history[i].append(
                np.concatenate([[self._time[i]], self._meas[i, 0:3], self._commands[i]])
            )


#: Batches of at least this many vehicles step on numba's threads, when there are several and
#: the layer is not workqueue; the others step on the calling thread. A launch of workqueue's
#: thread pool costs about 0.2 ms, and on 2 cores its parallel step was never faster than the
#: serial one (64-4096 vehicles). On TBB (a dependency of the default install) two threads
#: against one, measured on the shared 2-core machine: 0.75x at 64 vehicles, 0.98x at 128,
#: 1.03x at 256, 1.30x at 1024.
PARALLEL_MIN_ENVS = 256
_LAYER: list[str] = []


def _threading_layer() -> str:
    """The numba threading layer this process runs parallel code on (probed once)."""
    if not _LAYER:
        with _KERNEL_LOCK:  # a launch, so one thread at a time (workqueue aborts otherwise)
            if not _LAYER:
                probe_threading_layer(np.zeros(2))
                _LAYER.append(numba.threading_layer())
    return _LAYER[0]


def _step_kernel(*args: Any) -> None:
    # args: the fields of the bundles of physics_step.BATCH_BUNDLES, in order
    """:func:`auv_env.physics_step.control_step_batch` over numba's threads (one launch at a
    time, refused in a child forked after GNU OpenMP) for batches of at least
    :data:`PARALLEL_MIN_ENVS` vehicles with several numba threads on a layer other than
    workqueue; otherwise its serial form, the same arithmetic on this thread."""
    if (
        args[0].shape[0] < PARALLEL_MIN_ENVS  # Vehicles.states
        or numba.get_num_threads() == 1
        or _threading_layer() == "workqueue"
    ):
        control_step_batch(*args, True)
        return
    if _FORKED_AFTER_GNU_OMP:
        raise RuntimeError(
            "this process was forked from one that ran numba's parallel code on GNU OpenMP "
            f"(threading layer {numba.threading_layer()!r}), where a parallel step kills the "
            "child; start worker processes with the 'spawn' or 'forkserver' start method, or "
            "leave NUMBA_THREADING_LAYER unset so that auv_env selects a fork-safe layer"
        )
    # ranges handed out one at a time (numba's default splits them evenly between the threads
    # up front): a thread that falls behind, on a core other jobs share, leaves its remaining
    # ranges to the other (two threads against one at 1024 envs, the compiled call alone in
    # alternating windows, median of 30 pairs: 1.91x and 1.98x against 1.77x and 1.71x). Set
    # here rather than in the compiled step, which numba would then not cache.
    with _KERNEL_LOCK, numba.parallel_chunksize(1):
        control_step_batch(*args, False)


def _after_fork_in_child() -> None:
    global _KERNEL_LOCK, _FORKED_AFTER_GNU_OMP
    _KERNEL_LOCK = threading.Lock()  # a thread of the parent may have held it
    _FORKED_AFTER_GNU_OMP = _FORKED_AFTER_GNU_OMP or _uses_gnu_omp()


def _uses_gnu_omp() -> bool:
    try:
        layer = numba.threading_layer()
    except ValueError:  # no parallel launch yet: the layer is chosen in this process
        return False
    if layer != "omp":
        return False
    from numba.np.ufunc import omppool

    return getattr(omppool, "openmp_vendor", "GNU") == "GNU"


def _select_fork_safe_threading_layer() -> None:
    """numba's "forksafe" layer (TBB if installed, else workqueue) in the place of its default
    (GNU OpenMP on Linux), unless the user chose one; numba reads it at the first parallel
    launch, so it has no effect if one already happened."""
    if str(numba.config.THREADING_LAYER).lower() == "default":
        numba.config.THREADING_LAYER = "forksafe"


_select_fork_safe_threading_layer()
os.register_at_fork(after_in_child=_after_fork_in_child)


def _autoreset_mode(mode: AutoresetMode | str) -> AutoresetMode:
    try:
        return mode if isinstance(mode, AutoresetMode) else AutoresetMode(mode)
    except ValueError:
        valid = [m.value for m in AutoresetMode]
        raise ValueError(
            f"autoreset_mode={mode!r} is not known; use an AutoresetMode or one of {valid}"
        ) from None


def _is_int(value: Any) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool)


def _next_switch_time(times: np.ndarray, index: int) -> float:
    return float(times[index + 1]) if index + 1 < times.size else np.inf


def _widen(array: np.ndarray, capacity: int) -> np.ndarray:
    """``array`` (n, size, ...) padded with zeros to (n, capacity, ...)."""
    wider = np.zeros((array.shape[0], capacity, *array.shape[2:]))
    wider[:, : array.shape[1]] = array
    return wider


def _with_masks(info: dict[str, Any], n: int) -> dict[str, Any]:
    """``info`` with a ``_key`` mask per key (each a row of one new all-true array)."""
    keys = _MASK_KEYS.get(tuple(info))
    if keys is None:  # the mask names of these keys, made once (f-strings cost 2 us a step)
        keys = _MASK_KEYS[tuple(info)] = tuple(f"_{key}" for key in info)
    info.update(zip(keys, list(np.ones((len(keys), n), dtype=np.bool_)), strict=True))
    return info


# the "_key" names of an info dict's keys (_with_masks)
_MASK_KEYS: dict[tuple[str, ...], tuple[str, ...]] = {}


def _masked_info(info: dict[str, Any], mask: np.ndarray) -> dict[str, Any]:
    """Only the entries of the sub-envs in ``mask`` (zeros elsewhere), as Gymnasium's
    ``VectorEnv._add_info`` builds the info of a subset of sub-envs."""
    out: dict[str, Any] = {}
    for key, value in info.items():
        if key.startswith("_"):
            continue
        kept = np.zeros_like(value)
        kept[mask] = value[mask]
        out[key], out[f"_{key}"] = kept, mask.copy()
    return out
