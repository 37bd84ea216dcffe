"""The compiled control step shared by the single env and the batched vector env.

A step advances each vehicle by one control period: fin mixing and clipping, RK4 substeps
(with the optional fin lag and fin rate limit), measurement, envelope and divergence checks,
observation and reward. Vehicles are processed in lane blocks
(:data:`auv_env.dynamics.model.LANES` at a time): the RK4 substeps and the right-hand side run
vectorised across the vehicles of a block, the cheap per-vehicle rest runs one vehicle after the
other. The single env is a block of one (:func:`control_step`); the batched env loops
over blocks inside compiled code (:func:`control_step_batch`), so a batch pays no per-vehicle
Python overhead and both envs run the same code and produce the same numbers, bit for bit.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit, prange

from auv_env.dynamics.model import (
    _INLINE,
    A_BETA,
    A_FIN,
    A_RATE,
    A_SLOWED,
    A_TAU,
    A_THRUST,
    I_STUCK,
    I_STUCK_ANGLE,
    LANES,
    PARAM_DIM,
    STATE_DIM,
    new_block,
    rk4_block,
    state_derivative_block,
    virtual_from_physical,
)
from auv_env.task.observation import OBS_DIM, measure, measurement

__all__ = [
    "INFO_DIM",
    "INFO_SLICES",
    "Vehicles",
    "StepInputs",
    "StepConstants",
    "StepOutputs",
    "Episodes",
    "StepResults",
    "RESULT_FLAGS",
    "BATCH_BUNDLES",
    "control_step",
    "control_step_batch",
    "copy_results",
    "control_step_one",
    "pack_param_blocks",
    "pack_reward",
]

# a schedule switch is "due" within this margin of the step's end (_advance_episodes)
_DUE_MARGIN_S = 1e-6

# layout of the per-step diagnostics vector
INFO_SLICES = {
    "tracking_error": slice(0, 3),
    "error_norm": 3,
    "fins_rad": slice(4, 8),
    "applied_virtual_rad": slice(8, 11),
    "saturated": 11,
    "depth_m": 12,
    "speed_mps": 13,
    "f_true": slice(14, 17),
    "reward_tracking": 17,
    "reward_effort": 18,
    "reward_smoothness": 19,
    "reward": 20,
    "numerical_ok": 21,
    "envelope_ok": 22,
    "rate_limited": 23,
}
INFO_DIM = 24


# ---------------------------------------------------------------------- the step's bundles
# The batched step's arrays form six named bundles, so that no two arrays of the same shape
# can be swapped by position. Rows are vehicles. A caller builds each bundle by keyword and
# passes its fields one by one (``control_step_batch(*Vehicles(states=..., ...), ...)``), and
# the step rebuilds the named bundles inside: numba's dispatcher types a single array in C at
# each call, a namedtuple through Python (about 2.3 us for 20 arrays, 9 % of a 64-vehicle step
# when measured) and, on numba 0.58, some plain tuples of arrays through Python too (about
# 0.1 ms each). The single env's step, control_step_one, takes one flat argument list for the
# same reason and builds the same bundles inside.
class Vehicles(NamedTuple):
    """The vehicles of a batch: what stays with a vehicle from step to step."""

    states: np.ndarray  # (n, STATE_DIM), advanced in place
    pvs: np.ndarray  # (n, PARAM_DIM) parameter vectors (pack_params)
    thrusts: np.ndarray  # (n,) propeller thrust, N
    limits: np.ndarray  # (n,) fin limit, rad
    fin_taus: np.ndarray  # (n,) first-order fin lag, s (0: ideal fins)
    fin_rates: np.ndarray  # (n,) fin rate (slew) limit, rad/s (0: none)
    design_bs: np.ndarray  # (n, 3) diagonal of the design model's B (for f_true)
    pblocks: np.ndarray  # (blocks, PARAM_DIM * LANES) packed parameters, or (0, ...)


class StepInputs(NamedTuple):
    """What drives this step."""

    betas: np.ndarray  # (n,) buoyancy fraction during the step
    actions: np.ndarray  # (n, 3) normalised virtual fin commands
    commands: np.ndarray  # (n, 3) attitude commands (roll, pitch, yaw), rad
    noises: np.ndarray  # (n, 9) sensor noise of the new observation
    prev_actions: np.ndarray  # (n, 3) read for the smoothness term, then the applied fins


class StepConstants(NamedTuple):
    """What every vehicle of the batch shares."""

    dt: float  # RK4 step, s
    n_sub: int  # RK4 steps per control period
    max_att: float  # roll and pitch envelope, rad
    rw: np.ndarray  # packed reward weights (pack_reward)
    obs_low: np.ndarray  # (OBS_DIM,) observation bounds
    obs_high: np.ndarray  # (OBS_DIM,)


class StepOutputs(NamedTuple):
    """What the step writes."""

    meas: np.ndarray  # (n, 12) measurement of the new state
    obs: np.ndarray  # (n, OBS_DIM) float32 observation
    info: np.ndarray  # (n, INFO_DIM) diagnostics (INFO_SLICES)
    valid: np.ndarray  # (n,) bool: finite, within bounds and envelope


class Episodes(NamedTuple):
    """Where each vehicle of the batched env is in its episode: its clock and its command and
    buoyancy schedules, advanced by :func:`control_step_batch` (the single env advances its
    own in Python). A schedule is row i of padded arrays: ``*_len[i]`` segments, segment k
    starting at ``*_times[i, k]`` with value ``cmd_values[i, k]`` (roll, pitch, yaw) or
    ``buoy_values[i, k]`` (a buoyancy fraction)."""

    elapsed: np.ndarray  # (n,) int64 control steps of the episode so far
    time: np.ndarray  # (n,) elapsed * control_dt, s
    episode_steps: np.ndarray  # (n,) int64 steps of the scenario's duration
    needs_reset: np.ndarray  # (n,) bool: read as "ended last step", then set to "ends now"
    # (n,) buoyancy fraction in force after this step's switch (the step first copies the one
    # in force during it to StepInputs.betas)
    betas: np.ndarray
    command_changed: np.ndarray  # (n,) bool, written
    buoyancy_event: np.ndarray  # (n,) bool, written
    cmd_times: np.ndarray  # (n, capacity)
    cmd_values: np.ndarray  # (n, capacity, 3)
    cmd_len: np.ndarray  # (n,) int64
    cmd_index: np.ndarray  # (n,) int64 segment in force
    next_cmd_time: np.ndarray  # (n,) start of the next segment, s (inf: none)
    buoy_times: np.ndarray  # (n, capacity)
    buoy_values: np.ndarray  # (n, capacity)
    buoy_len: np.ndarray  # (n,) int64
    buoy_index: np.ndarray  # (n,) int64
    next_buoy_time: np.ndarray  # (n,)
    control_dt: float  # control period, s
    max_steps: int  # truncate at this many steps (max_episode_steps, or the int64 maximum)


class StepResults(NamedTuple):
    """What a batched step returns, in new arrays each step (so that what a caller kept of an
    earlier step never changes), written by :func:`control_step_batch` while each block's
    values are in the cache. Each row of a 2-D array is one returned array."""

    obs: np.ndarray  # (n, OBS_DIM) float32 copy of the observation
    info: np.ndarray  # (n, INFO_DIM) copy of the diagnostics
    # (8, n) bool: terminated, truncated, buoyancy_event, command_changed, saturated,
    # attitude_envelope_exceeded, numerical_failure, rate_limited (RESULT_FLAGS)
    flags: np.ndarray
    scalars: np.ndarray  # (3, n): reward, time_s, buoyancy_fraction
    triples: np.ndarray  # (3, n, 3): command, attitude_rad, euler_rates


#: the rows of :attr:`StepResults.flags`
RESULT_FLAGS = (
    "terminated",
    "truncated",
    "buoyancy_event",
    "command_changed",
    "saturated",
    "attitude_envelope_exceeded",
    "numerical_failure",
    "rate_limited",
)


def pack_reward(weights) -> np.ndarray:
    """Reward weights as the float64 vector the kernel reads."""
    return np.array(
        [
            weights.roll,
            weights.pitch,
            weights.yaw,
            weights.sigma_rad,
            weights.effort,
            weights.smoothness,
        ]
    )


@njit(cache=True, inline=_INLINE)
def _wrap(angle):
    """``angle`` wrapped to [-pi, pi), in float64 (compiled code promotes a float32 argument;
    the explicit conversion makes plain Python, where NumPy would keep float32, agree)."""
    angle = float(angle)
    shifted = angle + math.pi
    if 0.0 <= shifted < 2.0 * math.pi:  # already in range: the modulo would return it as is
        return shifted - math.pi
    return shifted % (2.0 * math.pi) - math.pi


# Reference counting: in the per-vehicle loops of the batched step, no function that takes an
# array is called, and no row view (``array[i]``) is taken: numba counts the references of
# every array it binds to a function's argument (inlined or not) and of every view it creates,
# two atomic library calls per array. Written with helpers of a dozen arrays called once per
# vehicle (about 40 count changes per vehicle), those calls took an eighth of a batched step.
# So the per-vehicle work is a few passes, each a function called once per lane block (the
# integration and the measurement) or once per range of blocks (the rest; _batch_range), whose
# loop calls only functions of scalars; the 1-D forms (write_observation, diagnostics) are the
# passes on a batch of one.
@njit(cache=True, inline=_INLINE)
def _mixed_fins(roll_action, elevator_action, rudder_action, limit):
    """Fins (top, bottom, port, starboard) of a normalised action (each entry first clipped to
    [-1, 1]), each clipped to +-limit."""
    roll = min(1.0, max(-1.0, roll_action)) * limit
    elev = min(1.0, max(-1.0, elevator_action)) * limit
    rud = min(1.0, max(-1.0, rudder_action)) * limit
    return (
        min(limit, max(-limit, roll - rud)),
        min(limit, max(-limit, roll + rud)),
        min(limit, max(-limit, roll + elev)),
        min(limit, max(-limit, roll - elev)),
    )


@njit(cache=True, inline=_INLINE)
def write_observation(meas, command, noise, prev_action, obs_low, obs_high, obs):
    """Observation vector (float32) from the measurement, the command and the noise draw."""
    _observation_rows(
        0,
        1,
        np.ones(1),
        meas[None, :],
        command[None, :],
        noise[None, :],
        prev_action[None, :],
        obs_low,
        obs_high,
        obs[None, :],
    )


@njit(cache=True, inline=_INLINE)
def _observation_rows(start, n, oks, meas, commands, noises, prev_actions, obs_low, obs_high, obs):
    """:func:`write_observation` of the rows i = ``start .. start + n - 1`` of the batch's
    arrays with ``oks[i]`` != 0 (the other rows are left as they were)."""
    for i in range(start, start + n):
        if oks[i] == 0.0:
            continue
        for k in range(9):
            obs[i, k] = meas[i, k] + noises[i, k]
        obs[i, 2] = _wrap(meas[i, 2] + noises[i, 2])
        obs[i, 9], obs[i, 10], obs[i, 11] = commands[i, 0], commands[i, 1], _wrap(commands[i, 2])
        obs[i, 12] = obs[i, 0] - obs[i, 9]
        obs[i, 13] = obs[i, 1] - obs[i, 10]
        obs[i, 14] = _wrap(obs[i, 2] - obs[i, 11])
        for k in range(3):
            obs[i, 15 + k] = prev_actions[i, k]
        for k in range(OBS_DIM):
            obs[i, k] = min(obs_high[k], max(obs_low[k], obs[i, k]))


@njit(cache=True, inline=_INLINE)
def diagnostics(state, meas, command, applied, limit, design_b, info):
    """Fill the tracking error, fin and f_true entries of ``info`` (see :data:`INFO_SLICES`)."""
    info[8], info[9], info[10] = applied[0], applied[1], applied[2]
    _diagnostics_rows(
        0,
        1,
        state[None, :],
        meas[None, :],
        command[None, :],
        np.full(1, limit),
        design_b[None, :],
        info[None, :],
    )


@njit(cache=True, inline=_INLINE)
def _diagnostics_rows(start, n, states, meas, commands, limits, design_bs, info):
    """:func:`diagnostics` of rows ``start .. start + n - 1`` of the batch's arrays, the applied
    virtual fins already in their ``info[i, 8:11]``."""
    for i in range(start, start + n):
        e0 = meas[i, 0] - commands[i, 0]
        e1 = meas[i, 1] - commands[i, 1]
        e2 = _wrap(meas[i, 2] - commands[i, 2])
        info[i, 0], info[i, 1], info[i, 2] = e0, e1, e2
        info[i, 3] = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
        sat = 0.0
        limit = limits[i]
        for k in range(4):
            info[i, 4 + k] = states[i, 13 + k]
            if abs(states[i, 13 + k]) >= limit - 1e-12:
                sat = 1.0
        info[i, 11] = sat
        info[i, 12], info[i, 13] = states[i, 2], states[i, 7]
        # matched uncertainty of (27): x_ddot = B2 (delta + f)  =>  f = B2^-1 x_ddot - delta
        for k in range(3):
            info[i, 14 + k] = meas[i, 9 + k] / design_bs[i, k] - info[i, 8 + k]


@njit(cache=True)
def new_workspace():
    """Scratch arrays of :func:`_control_block`: a block's (:func:`new_block`). A caller
    stepping block after block reuses them (allocating them per block cost about 2 % of a
    batched step)."""
    return new_block()


@njit(cache=True, inline=_INLINE)
def _pack_block(start, n, veh, inp, packed, sb, pb, ab):
    """Lanes 0..n-1 of the block from vehicles ``start ..`` (the layout of :func:`pack_lane`):
    their parameters (unless ``packed``: ``pb`` holds them already), states and inputs, and
    their fin commands, mixed and clipped from the actions, a stuck fin commanded to where it
    is stuck whatever the action."""
    L = LANES
    states, pvs, thrusts, limits = veh.states, veh.pvs, veh.thrusts, veh.limits
    fin_taus, fin_rates, betas, actions = veh.fin_taus, veh.fin_rates, inp.betas, inp.actions
    for b in range(n):
        i = start + b
        if not packed:
            for k in range(PARAM_DIM):
                pb[k * L + b] = pvs[i, k]
        fins = _mixed_fins(actions[i, 0], actions[i, 1], actions[i, 2], limits[i])
        for k in range(4):
            fin = fins[k]
            if pb[(I_STUCK + k) * L + b] > 0.5:
                fin = pb[(I_STUCK_ANGLE + k) * L + b]
            ab[(A_FIN + k) * L + b] = fin
        for k in range(STATE_DIM):
            sb[k * L + b] = states[i, k]
        ab[A_BETA * L + b] = betas[i]
        ab[A_THRUST * L + b] = thrusts[i]
        ab[A_TAU * L + b] = fin_taus[i]
        ab[A_RATE * L + b] = fin_rates[i]


@njit(cache=True, inline=_INLINE)
def _measure_block(start, n, veh, inp, obs_high, sb, dsb, meas, info):
    """The new states of lanes 0..n-1 (``sb``, their right-hand side ``dsb``) checked and
    measured: vehicle i = ``start + b``'s step is numerically valid (``info[i, 21]`` = 1) when
    the state is finite and its measurement within the bounds; then it becomes the vehicle's
    state, else the vehicle keeps its start state (the last valid one) and ``meas`` its
    measurement (``info[i, 21]`` = 0)."""
    L = LANES
    states, pvs, thrusts, betas = veh.states, veh.pvs, veh.thrusts, inp.betas
    for b in range(n):
        i = start + b
        ok = True
        for k in range(STATE_DIM):
            if not math.isfinite(sb[k * L + b]):
                ok = False
        if ok:
            ok, values = measurement(
                sb[3 * L + b],
                sb[4 * L + b],
                sb[5 * L + b],
                sb[6 * L + b],
                sb[7 * L + b],
                sb[8 * L + b],
                sb[9 * L + b],
                sb[10 * L + b],
                sb[11 * L + b],
                sb[12 * L + b],
                dsb[10 * L + b],
                dsb[11 * L + b],
                dsb[12 * L + b],
            )
            for k in range(12):
                meas[i, k] = values[k]
        if ok:  # rates and velocities within the observation bounds, accelerations finite
            for k in range(3, 9):
                if not (abs(meas[i, k]) < obs_high[k] and math.isfinite(meas[i, k])):
                    ok = False
            for k in range(9, 12):
                if not math.isfinite(meas[i, k]):
                    ok = False
        if ok:
            for k in range(STATE_DIM):
                states[i, k] = sb[k * L + b]
        else:  # rare: the row views' reference counts do not matter
            measure(states[i], pvs[i], betas[i], thrusts[i], meas[i])
        info[i, 21] = 1.0 if ok else 0.0


@njit(cache=True, inline=_INLINE)
def _finish_block(start, n, veh, inp, cst, out):
    """Envelope check, diagnostics, reward and observation of vehicles ``start .. start + n -
    1`` after their step (``out.info[i, 21]``: vehicle i's step was numerically valid, as
    :func:`_measure_block` wrote); ``out.valid`` receives each vehicle's flag."""
    states, limits, design_bs = veh.states, veh.limits, veh.design_bs
    commands, noises, prev_actions = inp.commands, inp.noises, inp.prev_actions
    meas, info, valid, rw = out.meas, out.info, out.valid, cst.rw
    for i in range(start, start + n):
        info[i, 8], info[i, 9], info[i, 10] = virtual_from_physical(
            states[i, 13], states[i, 14], states[i, 15], states[i, 16]
        )
    _diagnostics_rows(start, n, states, meas, commands, limits, design_bs, info)
    # reward (auv_env.task.reward): tracking - effort - smoothness
    s = rw[3]
    for i in range(start, start + n):
        track = (
            rw[0] * math.exp(-abs(info[i, 0]) / s)
            + rw[1] * math.exp(-abs(info[i, 1]) / s)
            + rw[2] * math.exp(-abs(info[i, 2]) / s)
        )
        effort = 0.0
        smooth = 0.0
        for k in range(3):
            a = info[i, 8 + k] / limits[i]  # the applied virtual fins
            effort += a * a
            smooth += (a - prev_actions[i, k]) * (a - prev_actions[i, k])
            prev_actions[i, k] = a
        effort *= rw[4] / 3.0
        smooth *= rw[5] / 3.0
        info[i, 17], info[i, 18], info[i, 19] = track, effort, smooth
        info[i, 20] = track - effort - smooth
        ok_env = abs(meas[i, 0]) <= cst.max_att and abs(meas[i, 1]) <= cst.max_att
        info[i, 22] = 1.0 if ok_env else 0.0
        valid[i] = info[i, 21] != 0.0 and ok_env
    _observation_rows(
        start,
        n,
        info[:, 21],
        meas,
        commands,
        noises,
        prev_actions,
        cst.obs_low,
        cst.obs_high,
        out.obs,
    )


@njit(cache=True, inline=_INLINE)
def _integrate_block(start, n, veh, inp, cst, out, ws):
    """Vehicles ``start .. start + n - 1`` (n <= LANES) of the batch arrays as one lane block:
    fin mixing and packing, the RK4 substeps and the measurement's right-hand side for the
    whole block (:func:`auv_env.dynamics.model.rk4_block`), then the checks and the
    measurement (:func:`_measure_block`) and the rate-limited flag.

    ``veh.pblocks`` (blocks, PARAM_DIM * LANES) holds every block's parameters already packed
    (block ``start // LANES``: the rows of ``pvs`` in lane layout), or is empty: then they are
    packed from ``pvs`` here. The stuck-fin entries and the fin effectiveness are read from the
    packed block (a caller that sticks a fin during an episode repacks the vehicle's row).
    ``ws``: the scratch arrays (:func:`new_workspace`)."""
    sb, pb, ab, dsb, work = ws
    packed = veh.pblocks.shape[0] > 0
    if packed:
        pb = veh.pblocks[start // LANES]
    _pack_block(start, n, veh, inp, packed, sb, pb, ab)
    rk4_block(sb, pb, ab, n, cst.dt, cst.n_sub, work)
    # the accelerations of the new states for the measurement: the fins held in the state
    # (with the fin lag on, only the fin rows of the derivative would differ; they are not used)
    state_derivative_block(sb, pb, ab, dsb, n)
    info = out.info
    _measure_block(start, n, veh, inp, cst.obs_high, sb, dsb, out.meas, info)
    for b in range(n):
        info[start + b, 23] = ab[A_SLOWED * LANES + b]  # rate_limited


@njit(cache=True, inline=_INLINE)
def _control_block(start, n, veh, inp, cst, out, ws):
    """The control step of vehicles ``start .. start + n - 1`` (n <= LANES): the block's
    integration and measurement (:func:`_integrate_block`), then the envelope check, reward
    and observation of its vehicles (:func:`_finish_block`). The single env is a batch of one,
    so both envs run this code."""
    _integrate_block(start, n, veh, inp, cst, out, ws)
    _finish_block(start, n, veh, inp, cst, out)


@njit(cache=True)
def control_step(
    state,
    pv,
    beta,
    thrust,
    action,
    limit,
    fin_tau,
    fin_rate,
    dt,
    n_sub,
    max_att,
    command,
    noise,
    prev_action,
    rw,
    design_b,
    obs_low,
    obs_high,
    meas,
    obs,
    info,
):
    """Advance one vehicle by one control period and fill ``obs`` and ``info``.

    ``fin_tau`` is the first-order fin lag, s, and ``fin_rate`` the fins' rate (slew) limit,
    rad/s (0 for none, each; see :func:`auv_env.dynamics.model.rk4_block`).

    ``prev_action`` (3,) is read for the smoothness term and then overwritten with the applied
    normalised fins. On a numerical failure the state is restored to its value at the start of
    the step, so that the returned observation is the last valid one; ``obs`` is then left as
    it was. Returns True when the step was valid (finite, within bounds and envelope).

    This is :func:`control_step_batch` for a batch of one (the same compiled block code).
    """
    return control_step_one(
        state,
        pv,
        beta,
        thrust,
        action[0],
        action[1],
        action[2],
        limit,
        fin_tau,
        fin_rate,
        dt,
        n_sub,
        max_att,
        command,
        noise,
        prev_action,
        rw,
        design_b,
        obs_low,
        obs_high,
        meas,
        obs,
        info,
    )


@njit(cache=True)
def control_step_one(
    state,
    pv,
    beta,
    thrust,
    roll,
    elevator,
    rudder,
    limit,
    fin_tau,
    fin_rate,
    dt,
    n_sub,
    max_att,
    command,
    noise,
    prev_action,
    rw,
    design_b,
    obs_low,
    obs_high,
    meas,
    obs,
    info,
):
    """:func:`control_step` with the action given as three floats (roll, elevator, rudder), the
    single env's step: the same compiled block code, without an action array to convert."""
    action = np.empty((1, 3))
    action[0, 0], action[0, 1], action[0, 2] = roll, elevator, rudder
    valid = np.empty(1, dtype=np.bool_)
    veh = Vehicles(
        state[None, :],
        pv[None, :],
        np.full(1, thrust),
        np.full(1, limit),
        np.full(1, fin_tau),
        np.full(1, fin_rate),
        design_b[None, :],
        np.empty((0, PARAM_DIM * LANES)),  # no packed parameters: packed from pv
    )
    inp = StepInputs(
        np.full(1, beta), action, command[None, :], noise[None, :], prev_action[None, :]
    )
    cst = StepConstants(dt, n_sub, max_att, rw, obs_low, obs_high)
    out = StepOutputs(meas[None, :], obs[None, :], info[None, :], valid)
    _control_block(0, 1, veh, inp, cst, out, new_workspace())
    return valid[0]


@njit(cache=True, inline=_INLINE)
def _last_segment(times, length, index, t_next):
    """The segment in force at ``t_next`` of a schedule in force from segment ``index`` on:
    the last whose start is <= t_next + 1e-9 (the comparisons of
    :func:`auv_env.env.advance_schedule`)."""
    limit = t_next + 1e-9
    last = length - 1
    if index >= last or times[index + 1] > limit:
        return index
    new = index + 1
    while new < last and times[new + 1] <= limit:
        new += 1
    return new


@njit(cache=True, inline=_INLINE)
def _advance_episodes(start, n, ep, inp):
    """The clocks and schedules of vehicles ``start .. start + n - 1`` at the start of their
    step (as the single env's step): the elapsed steps and time move on, ``inp.betas``
    receives the buoyancy fraction in force during the step, and the command and buoyancy
    switch where due (not for a vehicle that ended last step: it is reset after the step)."""
    for b in range(n):
        i = start + b
        ep.elapsed[i] += 1
        t_next = ep.elapsed[i] * ep.control_dt  # whole steps, as the single env
        ep.time[i] = t_next
        inp.betas[i] = ep.betas[i]
        ep.command_changed[i] = False
        ep.buoyancy_event[i] = False
        if ep.needs_reset[i]:
            continue
        # a switch is "due" within this margin; _last_segment then decides exactly
        due = t_next + _DUE_MARGIN_S
        if ep.next_cmd_time[i] <= due:
            index = ep.cmd_index[i]
            new = _last_segment(ep.cmd_times[i], ep.cmd_len[i], index, t_next)
            if new != index:
                ep.cmd_index[i] = new
                changed = False
                for k in range(3):
                    value = ep.cmd_values[i, new, k]
                    changed = changed or value != ep.cmd_values[i, index, k]
                    inp.commands[i, k] = value
                ep.command_changed[i] = changed
                ep.next_cmd_time[i] = (
                    ep.cmd_times[i, new + 1] if new + 1 < ep.cmd_len[i] else math.inf
                )
        if ep.next_buoy_time[i] <= due:
            index = ep.buoy_index[i]
            new = _last_segment(ep.buoy_times[i], ep.buoy_len[i], index, t_next)
            if new != index:
                ep.buoy_index[i] = new
                ep.betas[i] = ep.buoy_values[i, new]
                ep.buoyancy_event[i] = ep.buoy_values[i, new] != ep.buoy_values[i, index]
                ep.next_buoy_time[i] = (
                    ep.buoy_times[i, new + 1] if new + 1 < ep.buoy_len[i] else math.inf
                )


@njit(cache=True, inline=_INLINE)
def _copy_out(start, n, time, betas, command_changed, buoyancy_event, commands, meas, obs, res):
    """Rows ``start .. start + n - 1`` of the :class:`StepResults` ``res``, but for the
    diagnostics (``res.info``, read here), the reward, terminated and truncated: the vehicles'
    observations ``obs`` and the info entries derived from the diagnostics, from their
    measurements ``meas``, commands and episode clocks (the :class:`Episodes` fields of the
    same names)."""
    flags, scalars, triples, info, res_obs = res.flags, res.scalars, res.triples, res.info, res.obs
    for i in range(start, start + n):
        flags[2, i], flags[3, i] = buoyancy_event[i], command_changed[i]
        flags[4, i] = info[i, 11] != 0.0  # saturated
        flags[5, i] = info[i, 22] == 0.0  # attitude_envelope_exceeded
        flags[6, i] = info[i, 21] == 0.0  # numerical_failure
        flags[7, i] = info[i, 23] != 0.0  # rate_limited
        scalars[1, i], scalars[2, i] = time[i], betas[i]
        for k in range(3):
            triples[0, i, k] = commands[i, k]
            triples[1, i, k] = meas[i, k]  # attitude
            triples[2, i, k] = meas[i, 3 + k]  # Euler rates
        for k in range(OBS_DIM):
            res_obs[i, k] = obs[i, k]


@njit(cache=True, inline=_INLINE)
def _write_results(start, n, ep, inp, out, res):
    """Termination and truncation of vehicles ``start .. start + n - 1`` after their step, and
    their rows of what the step returns (:class:`StepResults`)."""
    valid, elapsed, episode_steps, needs_reset = (
        out.valid,
        ep.elapsed,
        ep.episode_steps,
        ep.needs_reset,
    )
    flags, scalars, info, max_steps = res.flags, res.scalars, res.info, ep.max_steps
    for i in range(start, start + n):
        terminated = not valid[i]
        truncated = (valid[i] and elapsed[i] >= episode_steps[i]) or elapsed[i] >= max_steps
        needs_reset[i] = terminated or truncated
        flags[0, i], flags[1, i] = terminated, truncated
        scalars[0, i] = info[i, 20]  # the reward
    _copy_out(
        start, n, ep.time, ep.betas, ep.command_changed, ep.buoyancy_event, inp.commands,
        out.meas, out.obs, res,
    )  # fmt: skip


@njit(cache=True)
def copy_results(
    rows, commands, meas, obs, info, time, betas, command_changed, buoyancy_event,
    res_obs, res_info, flags, scalars, triples,
):  # fmt: skip
    """Rows ``rows`` of the :class:`StepResults` (``res_obs`` .. ``triples``, but for the
    reward, terminated and truncated: a step's stay as they were) from the batch arrays, for
    vehicles whose episode the env started outside the step (a reset): their
    :class:`StepOutputs` (``meas``, ``obs`` and ``info``, their diagnostics) and the
    :class:`Episodes` fields of the same names. One array per argument, as
    :func:`control_step_batch`."""
    res = StepResults(res_obs, res_info, flags, scalars, triples)
    for i in rows:
        for k in range(INFO_DIM):
            res_info[i, k] = info[i, k]
        _copy_out(i, 1, time, betas, command_changed, buoyancy_event, commands, meas, obs, res)


#: vehicles per task of the parallel step (:func:`control_step_batch`): a multiple of LANES
#: large enough that a task's passes bind their arrays rarely, small enough to balance threads
CHUNK = 8 * LANES


@njit(cache=True, inline=_INLINE)
def _batch_range(start, n, veh, inp, cst, out, ep, res, ws):
    """The batched env's step of vehicles ``start .. start + n - 1`` (``start`` a multiple of
    LANES): clocks and schedules, the integration block after block, then the envelope check,
    reward, observation, termination and the returned copies. Only the integration runs per
    block: each of the other passes runs once over the range (a pass called per block binds
    its arrays each time, two atomic reference-count calls per array)."""
    _advance_episodes(start, n, ep, inp)
    # the diagnostics go straight into the returned array (outputs.info is left as it was)
    step_out = StepOutputs(out.meas, out.obs, res.info, out.valid)
    for first in range(start, start + n, LANES):
        _integrate_block(first, min(LANES, start + n - first), veh, inp, cst, step_out, ws)
    _finish_block(start, n, veh, inp, cst, step_out)
    _write_results(start, n, ep, inp, out, res)


# a call, not inlined: inlined into control_step_batch's prange loop, the step of a block gave
# wrong outputs on two threads (1024 vehicles, numba 0.68), as if the threads' blocks shared a
# temporary
@njit(cache=True)
def _batch_range_call(start, n, veh, inp, cst, out, ep, res):
    """:func:`_batch_range` as a function call with its own scratch arrays, for the parallel
    loop of :func:`control_step_batch`."""
    _batch_range(start, n, veh, inp, cst, out, ep, res, new_workspace())


@njit(cache=True, parallel=True)
def control_step_batch(
    # Vehicles
    states, pvs, thrusts, limits, fin_taus, fin_rates, design_bs, pblocks,
    # StepInputs
    betas, actions, commands, noises, prev_actions,
    # StepConstants
    dt, n_sub, max_att, rw, obs_low, obs_high,
    # StepOutputs
    meas, obs, info, valid,
    # Episodes
    elapsed, time, episode_steps, needs_reset, ep_betas, command_changed, buoyancy_event,
    cmd_times, cmd_values, cmd_len, cmd_index, next_cmd_time,
    buoy_times, buoy_values, buoy_len, buoy_index, next_buoy_time, control_dt, max_steps,
    # StepResults
    res_obs, res_info, flags, scalars, triples,
    serial,
):  # fmt: skip
    """The batched env's step: :func:`control_step` for every vehicle of the batch, with the
    episode bookkeeping around it. The fields of the :class:`Vehicles`, :class:`StepInputs`,
    :class:`StepConstants`, :class:`StepOutputs`, :class:`Episodes` and :class:`StepResults`
    bundles, in that order (:data:`BATCH_BUNDLES`; a caller passes
    ``*Vehicles(states=..., ...), *StepInputs(...), ...``), then ``serial``.

    The :class:`StepOutputs` are written (``valid[i]`` receives the flag; the diagnostics go
    to ``res_info`` instead of ``info``, which keeps those of the episodes' starts), the
    :class:`Episodes` advanced (clock, schedules, ``betas`` and ``commands`` of the inputs set
    from them first) and the :class:`StepResults` filled.

    ``pblocks``: the parameters packed per block (:func:`pack_param_blocks`), or an empty
    (0, PARAM_DIM * LANES) array to pack them from ``pvs`` at every step.

    The batch is cut into blocks of :data:`~auv_env.dynamics.model.LANES` vehicles, integrated
    with SIMD across the vehicles of a block. With ``serial`` the whole batch is one range on
    the calling thread (no launch of numba's thread pool: the fork-safe workqueue layer costs
    about 0.2 ms per launch, more than a step of 256 vehicles gains); otherwise ranges of
    :data:`CHUNK` vehicles are spread over numba's threads (``prange``). Every vehicle's
    arithmetic is the same whichever block, lane or thread it lands in, so results do not
    depend on the batch size, on ``serial`` or on ``numba.set_num_threads``.

    The arrays come one by one, not in tuples: numba 0.58's dispatcher types some tuples of
    arrays through Python at every call (about 0.1 ms each, measured), a single array in C.
    """
    veh = Vehicles(states, pvs, thrusts, limits, fin_taus, fin_rates, design_bs, pblocks)
    inp = StepInputs(betas, actions, commands, noises, prev_actions)
    cst = StepConstants(dt, n_sub, max_att, rw, obs_low, obs_high)
    out = StepOutputs(meas, obs, info, valid)
    ep = Episodes(
        elapsed, time, episode_steps, needs_reset, ep_betas, command_changed, buoyancy_event,
        cmd_times, cmd_values, cmd_len, cmd_index, next_cmd_time,
        buoy_times, buoy_values, buoy_len, buoy_index, next_buoy_time, control_dt, max_steps,
    )  # fmt: skip
    res = StepResults(res_obs, res_info, flags, scalars, triples)
    n_total = states.shape[0]
    if serial:
        # a call here too: _batch_range inlined into this function (parallel=True), even
        # outside the prange loop, gave wrong outputs on one thread (numba 0.68, checked)
        _batch_range_call(0, n_total, veh, inp, cst, out, ep, res)
        return
    for chunk in prange((n_total + CHUNK - 1) // CHUNK):
        start = chunk * CHUNK
        _batch_range_call(start, min(CHUNK, n_total - start), veh, inp, cst, out, ep, res)


#: the bundles whose fields are the leading arguments of :func:`control_step_batch`, in order
BATCH_BUNDLES = (Vehicles, StepInputs, StepConstants, StepOutputs, Episodes, StepResults)


@njit(cache=True)
def pack_param_blocks(pvs, rows, pblocks):
    """Copy the parameter vectors ``pvs[i]`` of the vehicles ``rows`` into lane ``i % LANES``
    of block ``i // LANES`` of ``pblocks`` (blocks, PARAM_DIM * LANES), the layout of
    :func:`auv_env.dynamics.model.pack_lane`."""
    for i in rows:
        block = pblocks[i // LANES]
        lane = i % LANES
        for k in range(PARAM_DIM):
            block[k * LANES + lane] = pvs[i, k]


@njit(cache=True, parallel=True)
def probe_threading_layer(out):
    """A trivial parallel loop: after it, ``numba.threading_layer()`` names the layer in use."""
    for i in prange(out.shape[0]):
        out[i] = i


_ANNOUNCED = []


def announce_compile_once() -> None:
    """Say once per process, on stderr, that numba is compiling when its cache is cold (the
    first env of a fresh install takes about 15 s before its first step)."""
    if _ANNOUNCED:
        return
    _ANNOUNCED.append(True)
    import os
    import sys
    from pathlib import Path

    import numba

    here = Path(__file__).resolve().parent
    # numba caches next to the module, or only under NUMBA_CACHE_DIR when that is set
    places = [Path(numba.config.CACHE_DIR)] if numba.config.CACHE_DIR else [here / "__pycache__"]
    if any(any(p.rglob(f"{__name__.rpartition('.')[2]}.*.nbi")) for p in places if p.is_dir()):
        return  # this module's kernels are cached (index files physics_step.<function>-....nbi)
    if os.environ.get("NUMBA_DISABLE_JIT") == "1":
        return
    print(
        "auv_env: compiling the vehicle model with numba (first use: about 15 s; "
        "cached afterwards)...",
        file=sys.stderr,
        flush=True,
    )
