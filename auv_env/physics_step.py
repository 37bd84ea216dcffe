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
    A_SLOWED,
    I_STUCK,
    I_STUCK_ANGLE,
    LANES,
    PARAM_DIM,
    STATE_DIM,
    new_block,
    pack_lane,
    pack_row_inputs,
    rk4_block,
    state_derivative_block,
    unpack_lane,
    virtual_from_physical,
)
from auv_env.task.observation import OBS_DIM, measure, measure_row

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
# The batched step takes its arrays in four named bundles, so that no two arrays of the same
# shape can be swapped by position. Rows are vehicles. A caller builds each bundle by keyword
# and passes it as a plain tuple (``tuple(Vehicles(states=..., ...))``): numba types a plain
# tuple in C at each call, a namedtuple through Python (about 2.3 us for 20 arrays, and 9 % of
# a 64-vehicle step when measured); the step rebuilds the named bundles inside. The single
# env's step, control_step_one, keeps one flat argument list for the same reason and builds the
# same bundles inside.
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


# Reference counting: the per-vehicle functions of the batched step index the batch's (n, k)
# arrays by row (``array[i, k]``) instead of taking row views (``array[i]``): numba counts the
# references of every view it creates, two atomic library calls per view, and with a dozen
# views per vehicle those made up much of the step's per-vehicle rest (about 0.1 us of 0.35
# at 1024 vehicles). The 1-D forms (write_observation, diagnostics) are the row forms on a
# batch of one.
@njit(cache=True, inline=_INLINE)
def _mix_clip(actions, i, limit, fins):
    """Fins (top, bottom, port, starboard) of the normalised action ``actions[i]`` (first
    clipped to [-1, 1]), each clipped to +-limit."""
    roll = min(1.0, max(-1.0, actions[i, 0])) * limit
    elev = min(1.0, max(-1.0, actions[i, 1])) * limit
    rud = min(1.0, max(-1.0, actions[i, 2])) * limit
    fins[0], fins[1] = roll - rud, roll + rud
    fins[2], fins[3] = roll + elev, roll - elev
    for k in range(4):
        fins[k] = min(limit, max(-limit, fins[k]))


@njit(cache=True, inline=_INLINE)
def write_observation(meas, command, noise, prev_action, obs_low, obs_high, obs):
    """Observation vector (float32) from the measurement, the command and the noise draw."""
    _observation_row(
        meas[None, :],
        command[None, :],
        noise[None, :],
        prev_action[None, :],
        obs_low,
        obs_high,
        obs[None, :],
        0,
    )


@njit(cache=True, inline=_INLINE)
def _observation_row(meas, commands, noises, prev_actions, obs_low, obs_high, obs, i):
    """:func:`write_observation` of row i of the batch's arrays."""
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
    _diagnostics_row(
        state[None, :],
        meas[None, :],
        command[None, :],
        applied[0],
        applied[1],
        applied[2],
        limit,
        design_b[None, :],
        info[None, :],
        0,
    )


@njit(cache=True, inline=_INLINE)
def _diagnostics_row(states, meas, commands, roll, elevator, rudder, limit, design_bs, info, i):
    """:func:`diagnostics` of row i of the batch's arrays, the applied virtual fins given."""
    e0 = meas[i, 0] - commands[i, 0]
    e1 = meas[i, 1] - commands[i, 1]
    e2 = _wrap(meas[i, 2] - commands[i, 2])
    info[i, 0], info[i, 1], info[i, 2] = e0, e1, e2
    info[i, 3] = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
    sat = 0.0
    for k in range(4):
        info[i, 4 + k] = states[i, 13 + k]
        if abs(states[i, 13 + k]) >= limit - 1e-12:
            sat = 1.0
    info[i, 8], info[i, 9], info[i, 10] = roll, elevator, rudder
    info[i, 11] = sat
    info[i, 12], info[i, 13] = states[i, 2], states[i, 7]
    # matched uncertainty of (27): x_ddot = B2 (delta + f)  =>  f = B2^-1 x_ddot - delta
    info[i, 14] = meas[i, 9] / design_bs[i, 0] - roll
    info[i, 15] = meas[i, 10] / design_bs[i, 1] - elevator
    info[i, 16] = meas[i, 11] / design_bs[i, 2] - rudder


@njit(cache=True, inline=_INLINE)
def _measurement_ok(meas, i, obs_high):
    """Rates and velocities of ``meas[i]`` within the observation bounds, accelerations
    finite."""
    for k in range(3, 9):
        if not (abs(meas[i, k]) < obs_high[k] and math.isfinite(meas[i, k])):
            return False
    for k in range(9, 12):
        if not math.isfinite(meas[i, k]):
            return False
    return True


@njit(cache=True, inline=_INLINE)
def _finish_vehicle(
    i,
    ok_num,
    limit,
    max_att,
    states,
    commands,
    noises,
    prev_actions,
    rw,
    design_bs,
    obs_low,
    obs_high,
    meas,
    obs,
    info,
):
    """Envelope check, diagnostics, reward and observation of vehicle ``i`` of the batch's
    arrays after its step; ``meas[i]`` is the measurement of ``states[i]``."""
    ok_env = abs(meas[i, 0]) <= max_att and abs(meas[i, 1]) <= max_att
    roll, elevator, rudder = virtual_from_physical(
        states[i, 13], states[i, 14], states[i, 15], states[i, 16]
    )
    _diagnostics_row(states, meas, commands, roll, elevator, rudder, limit, design_bs, info, i)
    # reward (auv_env.task.reward): tracking - effort - smoothness
    s = rw[3]
    track = (
        rw[0] * math.exp(-abs(info[i, 0]) / s)
        + rw[1] * math.exp(-abs(info[i, 1]) / s)
        + rw[2] * math.exp(-abs(info[i, 2]) / s)
    )
    effort = 0.0
    smooth = 0.0
    for k in range(3):
        a = info[i, 8 + k] / limit  # the applied virtual fins (diagnostics wrote them)
        effort += a * a
        smooth += (a - prev_actions[i, k]) * (a - prev_actions[i, k])
        prev_actions[i, k] = a
    effort *= rw[4] / 3.0
    smooth *= rw[5] / 3.0
    info[i, 17], info[i, 18], info[i, 19] = track, effort, smooth
    info[i, 20] = track - effort - smooth
    info[i, 21] = 1.0 if ok_num else 0.0
    info[i, 22] = 1.0 if ok_env else 0.0
    if ok_num:
        _observation_row(meas, commands, noises, prev_actions, obs_low, obs_high, obs, i)
    return ok_num and ok_env


@njit(cache=True)
def new_workspace():
    """Scratch arrays of :func:`_control_block`: a block's (:func:`new_block`), a vehicle's fins
    and its new state. A caller stepping block after block reuses one (allocating them per
    block cost about 2 % of a batched step)."""
    sb, pb, ab, dsb, work = new_block()
    return sb, pb, ab, dsb, work, np.empty(4), np.empty(STATE_DIM)


@njit(cache=True, inline=_INLINE)
def _control_block(start, n, veh, inp, cst, out, ws):
    """Vehicles ``start .. start + n - 1`` (n <= LANES) of the batch arrays as one lane block:
    fin mixing per vehicle, the RK4 substeps and the measurement's right-hand side for the
    whole block (:func:`auv_env.dynamics.model.rk4_block`), then checks, reward and observation
    per vehicle. The single env is a batch of one, so both envs run this code.

    ``pblocks`` (blocks, PARAM_DIM * LANES) holds every block's parameters already packed (block
    ``start // LANES``: the rows of ``pvs`` in lane layout), or is empty: then they are packed
    from ``pvs`` here. The stuck-fin entries and the fin effectiveness are read from the
    packed block (a caller that sticks a fin during an episode repacks the vehicle's row).
    ``ws``: the scratch arrays (:func:`new_workspace`)."""
    states, pvs, thrusts, limits = veh.states, veh.pvs, veh.thrusts, veh.limits
    fin_taus, fin_rates, design_bs, pblocks = (
        veh.fin_taus,
        veh.fin_rates,
        veh.design_bs,
        veh.pblocks,
    )
    betas, actions, commands, noises = inp.betas, inp.actions, inp.commands, inp.noises
    prev_actions = inp.prev_actions
    meas, obs, info, valid = out.meas, out.obs, out.info, out.valid
    obs_low, obs_high = cst.obs_low, cst.obs_high
    sb, pb, ab, dsb, work, fins, new_state = ws
    packed = pblocks.shape[0] > 0
    if packed:
        pb = pblocks[start // LANES]
    for b in range(n):
        i = start + b
        _mix_clip(actions, i, limits[i], fins)
        for k in range(4):  # a stuck fin is commanded to where it is stuck, whatever the action
            if packed:  # the block's rows are in the cache (for RK4); pvs would be read cold
                if pb[(I_STUCK + k) * LANES + b] > 0.5:
                    fins[k] = pb[(I_STUCK_ANGLE + k) * LANES + b]
            elif pvs[i, I_STUCK + k] > 0.5:
                fins[k] = pvs[i, I_STUCK_ANGLE + k]
        if packed:
            pack_row_inputs(
                b, states, i, betas[i], thrusts[i], fins, fin_taus[i], sb, ab, fin_rates[i]
            )
        else:
            pack_lane(
                b,
                states[i],
                pvs[i],
                betas[i],
                thrusts[i],
                fins,
                fin_taus[i],
                sb,
                pb,
                ab,
                fin_rates[i],
            )
    rk4_block(sb, pb, ab, n, cst.dt, cst.n_sub, work)
    # the accelerations of the new states for the measurement: the fins held in the state
    # (with the fin lag on, only the fin rows of the derivative would differ; they are not used)
    state_derivative_block(sb, pb, ab, dsb, n)
    for b in range(n):
        i = start + b
        unpack_lane(b, sb, new_state)
        ok_num = True
        for k in range(STATE_DIM):
            if not math.isfinite(new_state[k]):
                ok_num = False
        if ok_num:
            ok_num = measure_row(
                new_state, dsb[10 * LANES + b], dsb[11 * LANES + b], dsb[12 * LANES + b], meas, i
            )
        if ok_num:
            ok_num = _measurement_ok(meas, i, obs_high)
        if ok_num:
            for k in range(STATE_DIM):
                states[i, k] = new_state[k]
        else:  # states[i] keeps the start state, the last valid one (rare: views are fine)
            measure(states[i], pvs[i], betas[i], thrusts[i], meas[i])
        valid[i] = _finish_vehicle(
            i,
            ok_num,
            limits[i],
            cst.max_att,
            states,
            commands,
            noises,
            prev_actions,
            cst.rw,
            design_bs,
            obs_low,
            obs_high,
            meas,
            obs,
            info,
        )
        info[i, 23] = ab[A_SLOWED * LANES + b]  # rate_limited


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
def _copy_out(i, ep, commands, out, res):
    """Row ``i`` of the :class:`StepResults`, but for the diagnostics (``res.info``, read
    here), the reward, terminated and truncated: the vehicle's observation and the info
    entries derived from the diagnostics and from its episode."""
    flags, scalars, triples, info = res.flags, res.scalars, res.triples, res.info
    flags[2, i], flags[3, i] = ep.buoyancy_event[i], ep.command_changed[i]
    flags[4, i] = info[i, 11] != 0.0  # saturated
    flags[5, i] = info[i, 22] == 0.0  # attitude_envelope_exceeded
    flags[6, i] = info[i, 21] == 0.0  # numerical_failure
    flags[7, i] = info[i, 23] != 0.0  # rate_limited
    scalars[1, i], scalars[2, i] = ep.time[i], ep.betas[i]
    for k in range(3):
        triples[0, i, k] = commands[i, k]
        triples[1, i, k] = out.meas[i, k]  # attitude
        triples[2, i, k] = out.meas[i, 3 + k]  # Euler rates
    for k in range(OBS_DIM):
        res.obs[i, k] = out.obs[i, k]


@njit(cache=True, inline=_INLINE)
def _write_results(start, n, ep, inp, out, res):
    """Termination and truncation of vehicles ``start .. start + n - 1`` after their step, and
    their rows of what the step returns (:class:`StepResults`)."""
    for b in range(n):
        i = start + b
        valid, elapsed = out.valid[i], ep.elapsed[i]
        terminated = not valid
        truncated = (valid and elapsed >= ep.episode_steps[i]) or elapsed >= ep.max_steps
        ep.needs_reset[i] = terminated or truncated
        res.flags[0, i], res.flags[1, i] = terminated, truncated
        res.scalars[0, i] = res.info[i, 20]  # the reward
        _copy_out(i, ep, inp.commands, out, res)


@njit(cache=True)
def copy_results(rows, commands, outputs, episodes, results):
    """Rows ``rows`` of the :class:`StepResults` (but for the reward, terminated and
    truncated: a step's stay as they were) from the batch arrays, for vehicles whose episode
    the env started outside the step (a reset): their diagnostics are ``outputs.info``."""
    out, ep, res = StepOutputs(*outputs), Episodes(*episodes), StepResults(*results)
    for i in rows:
        for k in range(INFO_DIM):
            res.info[i, k] = out.info[i, k]
        _copy_out(i, ep, commands, out, res)


@njit(cache=True, inline=_INLINE)
def _batch_block(start, n, veh, inp, cst, out, ep, res, ws):
    """One lane block of the batched env's step: clocks and schedules, the control step
    (:func:`_control_block`), then termination and the returned copies, each pass over the
    block's vehicles while their rows are in the cache."""
    _advance_episodes(start, n, ep, inp)
    # the diagnostics go straight into the returned array (outputs.info is left as it was)
    _control_block(start, n, veh, inp, cst, StepOutputs(out.meas, out.obs, res.info, out.valid), ws)
    _write_results(start, n, ep, inp, out, res)


# a call, not inlined: inlined into control_step_batch's prange loop, _batch_block gave wrong
# outputs on two threads (1024 vehicles, numba 0.68), as if the threads' blocks shared a
# temporary
@njit(cache=True)
def _batch_block_call(start, n, veh, inp, cst, out, ep, res, ws):
    """:func:`_batch_block` as a function call, for the loop over blocks of
    :func:`control_step_batch`."""
    _batch_block(start, n, veh, inp, cst, out, ep, res, ws)


@njit(cache=True, parallel=True)
def control_step_batch(vehicles, inputs, constants, outputs, episodes, results):
    """The batched env's step: :func:`control_step` for every vehicle of the batch, with the
    episode bookkeeping around it. The :class:`Vehicles`, :class:`StepInputs` and
    :class:`StepConstants` in, the :class:`StepOutputs` written (``valid[i]`` receives the
    flag; the diagnostics go to ``results.info`` instead of ``outputs.info``, which keeps
    those of the episodes' starts), the :class:`Episodes` advanced (clock, schedules,
    ``inputs.betas`` and ``inputs.commands`` set from them first) and the
    :class:`StepResults` (new arrays) filled; each bundle as
    ``tuple(Bundle(field=..., ...))``.

    ``veh.pblocks``: the parameters packed per block (:func:`pack_param_blocks`), or an empty
    (0, PARAM_DIM * LANES) array to pack them from ``veh.pvs`` at every step.

    The batch is cut into blocks of :data:`~auv_env.dynamics.model.LANES` vehicles, advanced
    with SIMD across the vehicles of a block; blocks are spread over numba's threads
    (``prange``). Every vehicle's arithmetic is the same whichever block, lane or thread it
    lands in, so results do not depend on the batch size or on ``numba.set_num_threads``.
    """
    veh, inp = Vehicles(*vehicles), StepInputs(*inputs)
    cst, out = StepConstants(*constants), StepOutputs(*outputs)
    ep, res = Episodes(*episodes), StepResults(*results)
    n_total = veh.states.shape[0]
    n_blocks = (n_total + LANES - 1) // LANES
    for blk in prange(n_blocks):
        start = blk * LANES
        n = min(LANES, n_total - start)
        _batch_block_call(start, n, veh, inp, cst, out, ep, res, new_workspace())


@njit(cache=True)
def control_step_batch_serial(vehicles, inputs, constants, outputs, episodes, results):
    """:func:`control_step_batch` on the calling thread alone, block after block: the same
    arithmetic for every vehicle, without a launch of numba's thread pool (the fork-safe
    workqueue layer costs about 0.2 ms per launch, more than a step of 256 vehicles gains)."""
    veh, inp = Vehicles(*vehicles), StepInputs(*inputs)
    cst, out = StepConstants(*constants), StepOutputs(*outputs)
    ep, res = Episodes(*episodes), StepResults(*results)
    n_total = veh.states.shape[0]
    ws = new_workspace()
    for start in range(0, n_total, LANES):
        n = min(LANES, n_total - start)
        # inlined: a call per block would pass its ~45 arrays, each reference counted
        _batch_block(start, n, veh, inp, cst, out, ep, res, ws)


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
