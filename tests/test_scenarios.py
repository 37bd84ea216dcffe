"""The scenarios: the paper-like ones' distributions and determinism, the old ones unchanged."""

from __future__ import annotations

import hashlib
import math

import gymnasium as gym
import numpy as np
import pytest

import auv_env  # noqa: F401  (registers AUVAttitude-v0)
from auv_env.env import AUVAttitudeEnv
from auv_env.task import scenarios as sc
from auv_env.task.scenarios import SCENARIOS, make_scenario
from auv_env.vector_env import AUVAttitudeVectorEnv

DEG = np.pi / 180
PAPER_LIKE = ("paper-like", "paper-like-2pct")
BUOYANCY_RANGE = {
    "paper-like": sc.PAPER_LIKE_BUOYANCY,
    "paper-like-2pct": sc.PAPER_LIKE_2PCT_BUOYANCY,
}
N_SEEDS = 1000


def _axis(scenario, axis: int) -> tuple[np.ndarray, np.ndarray]:
    """Switch times and values of one command axis (every switch of the alternating pitch and
    yaw commands changes the value, so the changes are the switches)."""
    times, values = scenario.commands.times, scenario.commands.values[:, axis]
    keep = np.concatenate([[True], values[1:] != values[:-1]])
    return times[keep], values[keep]


def _mean_tolerance(low: float, high: float, n: int) -> float:
    """Four standard errors of the mean of n draws of U(low, high)."""
    return 4.0 * (high - low) / math.sqrt(12.0 * n)


@pytest.fixture(scope="module", params=PAPER_LIKE)
def drawn(request):
    """The parameters of N_SEEDS episodes, read back from their schedules."""
    name = request.param
    out = {key: [] for key in ("a_pitch", "a_yaw", "d_pitch", "d_yaw", "s_pitch", "s_yaw")}
    out.update(t_s=[], b0=[], b1=[])
    # the first k dwells of an axis always end inside the 1300 s (k x longest dwell < 1300 s):
    # an unbiased i.i.d. sample (the dwell that straddles the end is longer on average)
    k_pitch = math.floor(sc.PAPER_DURATION_S / sc.PAPER_LIKE_PITCH_DWELL_S[1])
    k_yaw = math.floor(sc.PAPER_DURATION_S / sc.PAPER_LIKE_YAW_DWELL_S[1])
    for seed in range(N_SEEDS):
        scen = make_scenario(name, np.random.default_rng(seed))
        assert scen.name == name and scen.duration_s == sc.PAPER_DURATION_S
        assert scen.initial_heading == 0.0 and scen.initial_attitude_offset == (0.0, 0.0)
        assert np.all(scen.commands.values[:, 0] == 0.0)  # roll command 0
        for axis, key, dwell, k in (
            (1, "pitch", sc.PAPER_LIKE_PITCH_DWELL_S, k_pitch),
            (2, "yaw", sc.PAPER_LIKE_YAW_DWELL_S, k_yaw),
        ):
            times, values = _axis(scen, axis)
            assert times[0] == 0.0
            amplitude = abs(values[0])
            assert np.all(np.abs(values) == amplitude)  # one amplitude per episode
            assert np.all(values[1:] == -values[:-1])  # signs alternate (about heading 0)
            dwells = np.diff(times)
            assert np.all((dwells >= dwell[0]) & (dwells <= dwell[1])), dwells
            assert 0.0 < sc.PAPER_DURATION_S - times[-1] <= dwell[1]  # the last one, cut
            assert dwells.size >= k
            out[f"a_{key}"].append(amplitude / DEG)
            out[f"d_{key}"].extend(dwells[:k])
            out[f"s_{key}"].append(np.sign(values[0]))
        assert scen.buoyancy.times.size == 2 and scen.buoyancy.times[0] == 0.0
        out["t_s"].append(scen.buoyancy.times[1])
        out["b0"].append(scen.buoyancy.values[0, 0])
        out["b1"].append(-scen.buoyancy.values[1, 0])
    return name, {key: np.array(value) for key, value in out.items()}


def test_paper_like_draws_lie_in_their_ranges_with_the_right_means(drawn):
    name, d = drawn
    ranges = {
        "a_pitch": sc.PAPER_LIKE_PITCH_DEG,
        "a_yaw": sc.PAPER_LIKE_YAW_DEG,
        "d_pitch": sc.PAPER_LIKE_PITCH_DWELL_S,
        "d_yaw": sc.PAPER_LIKE_YAW_DWELL_S,
        "t_s": sc.PAPER_LIKE_SWITCH_S,
        "b0": BUOYANCY_RANGE[name],
        "b1": BUOYANCY_RANGE[name],
    }
    for key, (low, high) in ranges.items():
        values = d[key]
        assert np.all((values >= low) & (values <= high)), key
        midpoint = 0.5 * (low + high)
        assert abs(values.mean() - midpoint) < _mean_tolerance(low, high, values.size), key
        # and they fill the range (not, e.g., a constant at the midpoint)
        assert values.std() == pytest.approx((high - low) / math.sqrt(12.0), rel=0.1), key
    for key in ("s_pitch", "s_yaw"):  # the first sign is +1 or -1 with probability 1/2
        positive = np.mean(d[key] > 0)
        assert set(np.unique(d[key])) == {-1.0, 1.0}
        assert abs(positive - 0.5) < 4.0 * 0.5 / math.sqrt(d[key].size), key


def test_paper_like_distribution_constants_surround_the_papers():
    assert np.mean(sc.PAPER_LIKE_PITCH_DEG) == sc.PAPER_PITCH_DEG
    assert np.mean(sc.PAPER_LIKE_YAW_DEG) == sc.PAPER_YAW_DEG
    assert np.mean(sc.PAPER_LIKE_PITCH_DWELL_S) == sc.PAPER_PITCH_HALF_PERIOD_S
    assert np.mean(sc.PAPER_LIKE_YAW_DWELL_S) == sc.PAPER_YAW_HALF_PERIOD_S
    assert np.mean(sc.PAPER_LIKE_SWITCH_S) == sc.PAPER_SWITCH_S
    assert np.mean(sc.PAPER_LIKE_BUOYANCY) == pytest.approx(sc.PAPER_BUOYANCY_BEFORE)
    assert np.mean(sc.PAPER_LIKE_2PCT_BUOYANCY) == pytest.approx(0.02)
    assert set(PAPER_LIKE) <= set(SCENARIOS)


def test_paper_like_2pct_is_paper_like_with_larger_buoyancy_changes():
    """The two draw in the same order: for a seed, the same commands and switch time."""
    for seed in range(20):
        a = make_scenario("paper-like", np.random.default_rng(seed))
        b = make_scenario("paper-like-2pct", np.random.default_rng(seed))
        assert np.array_equal(a.commands.times, b.commands.times)
        assert np.array_equal(a.commands.values, b.commands.values)
        assert np.array_equal(a.buoyancy.times, b.buoyancy.times)
        np.testing.assert_allclose(
            np.abs(b.buoyancy.values), np.abs(a.buoyancy.values) + 0.01, rtol=0, atol=1e-12
        )


def _episode(env, seed: int, steps: int = 30):
    obs, info = env.reset(seed=seed)
    scen = env.unwrapped._scenario
    rows = [obs]
    for _ in range(steps):
        rows.append(env.step(np.array([0.1, -0.2, 0.3], dtype=np.float32))[0])
    arrays = (scen.commands.times, scen.commands.values, scen.buoyancy.times, scen.buoyancy.values)
    return arrays, np.array(rows)


@pytest.mark.parametrize("name", PAPER_LIKE)
def test_paper_like_episodes_are_determined_by_the_seed(name):
    env = gym.make("AUVAttitude-v0", scenario=name)
    first, obs_first = _episode(env, 4)
    again, obs_again = _episode(gym.make("AUVAttitude-v0", scenario=name), 4)
    for x, y in zip(first, again, strict=True):
        assert np.array_equal(x, y)
    assert np.array_equal(obs_first, obs_again)
    seen = set()
    for seed in range(10):
        arrays, _ = _episode(env, seed, steps=0)
        seen.add(b"".join(a.tobytes() for a in arrays))
    assert len(seen) == 10, "different seeds must give different episodes"


@pytest.mark.parametrize("name", PAPER_LIKE)
def test_reset_options_work_with_the_paper_like_scenarios(name):
    env = gym.make("AUVAttitude-v0")  # built with the default scenario, switched by options
    obs, info = env.reset(seed=0, options={"scenario": name, "duration_s": 2.0})
    assert env.unwrapped._scenario.name == name
    assert info["buoyancy_fraction"] > 0 and obs[11] != 0.0  # drawn: +b0, yaw +-A_psi
    steps, truncated = 0, False
    while not truncated:
        *_, truncated, _ = env.step(np.zeros(3, dtype=np.float32))
        steps += 1
    assert steps == 20
    commands = [[0.0, 0.0, 0.05, 0.1], [1.0, 0.0, -0.05, -0.1]]
    options = {
        "scenario": name,
        "commands": commands,
        "buoyancy": [[0.0, 0.0], [0.5, 0.02]],
        "initial_heading": 0.3,
        "duration_s": 1.5,
    }
    obs, info = env.reset(seed=0, options=options)
    assert obs[2] == pytest.approx(0.3, abs=1e-6) and obs[10] == pytest.approx(0.05)
    assert info["buoyancy_fraction"] == 0.0
    for _ in range(15):
        obs, _, _, truncated, info = env.step(np.zeros(3, dtype=np.float32))
    assert truncated and obs[10] == pytest.approx(-0.05) and info["buoyancy_fraction"] == 0.02
    # the scenario as constructor argument, for the whole env
    assert gym.make("AUVAttitude-v0", scenario=name).reset(seed=1)[1]["time_s"] == 0.0


@pytest.mark.parametrize("name", PAPER_LIKE)
def test_batched_env_draws_the_single_envs_scenarios(name):
    n, seed = 4, 21
    batched = AUVAttitudeVectorEnv(n, scenario=name)
    obs, _ = batched.reset(seed=seed)
    for i in range(n):
        single = AUVAttitudeEnv(scenario=name)
        single_obs, _ = single.reset(seed=seed + i)
        assert np.array_equal(obs[i], single_obs)
        mine, theirs = batched._scenarios[i], single._scenario
        assert np.array_equal(mine.commands.times, theirs.commands.times)
        assert np.array_equal(mine.commands.values, theirs.commands.values)
        assert np.array_equal(mine.buoyancy.times, theirs.buoyancy.times)
        assert np.array_equal(mine.buoyancy.values, theirs.buoyancy.values)
    assert len({s.buoyancy.times[1] for s in batched._scenarios}) == n


def _scenario_digest(name: str, seeds: range) -> str:
    h = hashlib.sha256()
    for seed in seeds:
        s = make_scenario(name, np.random.default_rng(seed))
        for arr in (
            np.array([s.duration_s]),
            s.commands.times,
            s.commands.values,
            s.buoyancy.times,
            s.buoyancy.values,
            np.array([s.initial_heading]),
            np.array(s.initial_attitude_offset),
        ):
            h.update(np.ascontiguousarray(arr, dtype=np.float64).tobytes())
    return h.hexdigest()


#: SHA-256 of every schedule and initial condition of seeds 0-19, recorded with the code before
#: the paper-like scenarios were added: the existing scenarios must not change, bit for bit.
RECORDED_SCENARIOS = {
    "paper-exp1": "7d89b8666fda67c39154c10bf6855ea794c9388397e9c8ddf50962b64fa57fe8",
    "paper-exp2": "c839c85d5bbc7598cb846657659d94cac2f724b0c459b4c1b9aa57fbcf482e1c",
    "random": "c974479d934d39fed4c6e8b003b781140e7289312cffa455ddfa119a5b65f4eb",
    "random-2pct": "e1fa952d3c5415055397edb03f51803be6239787139648f9d890e39d73404342",
}


@pytest.mark.parametrize("name", list(RECORDED_SCENARIOS))
def test_existing_scenarios_are_unchanged(name):
    assert _scenario_digest(name, range(20)) == RECORDED_SCENARIOS[name]


@pytest.mark.parametrize("name", SCENARIOS)
def test_generated_schedules_pass_the_schedule_checks(name):
    """The generators build their schedules without PiecewiseConstant's checks
    (``_of_valid``): what they build must pass them unchanged (float64, times from 0 strictly
    increasing, one finite row per time)."""
    for seed in range(40):
        scenario = make_scenario(name, np.random.default_rng(seed))
        for schedule in (scenario.commands, scenario.buoyancy):
            checked = sc.PiecewiseConstant(schedule.times, schedule.values)
            assert checked.times.dtype == schedule.times.dtype == np.float64
            assert checked.values.dtype == schedule.values.dtype == np.float64
            assert checked.times.shape == schedule.times.shape
            assert checked.values.shape == schedule.values.shape
            assert np.array_equal(checked.times, schedule.times)
            assert np.array_equal(checked.values, schedule.values)


def _merge_commands_numpy(duration, columns):
    """The NumPy form _merge_commands had (np.unique of the switch times, np.searchsorted per
    axis), the reference for its list form."""
    times = np.unique(np.concatenate([c[0] for c in columns] + [np.array([0.0])]))
    times = times[times < duration]
    values = np.empty((times.size, len(columns)))
    for k, (t_axis, v_axis) in enumerate(columns):
        idx = np.searchsorted(t_axis, times + 1e-9, side="right") - 1
        values[:, k] = v_axis[np.maximum(idx, 0)]
    return times, values


def test_merge_commands_matches_its_numpy_form_bit_for_bit():
    """Random axes with shared switch times, switches 1e-10 s apart (within the 1e-9 s margin),
    axes whose first switch is after 0 and a duration that cuts switches off."""
    rng = np.random.default_rng(11)
    for case in range(300):
        columns = []
        for _ in range(3):
            k = int(rng.integers(1, 12))
            times = np.sort(rng.choice(np.arange(0.0, 100.0, 5.0), size=k, replace=False))
            if case % 3 == 0 and k > 1:
                times[1:] = np.unique(np.concatenate([times[1:], times[1:2] + 1e-10]))[: k - 1]
                times = np.unique(times)
            if case % 4 == 1:
                times = times + 2.5
            columns.append((times, rng.uniform(-1.0, 1.0, size=times.size)))
        duration = float(rng.choice([30.0, 77.5, 200.0]))
        merged = sc._merge_commands(duration, columns)
        times, values = _merge_commands_numpy(duration, columns)
        assert merged.times.tobytes() == times.tobytes()
        assert merged.values.tobytes() == values.tobytes()


def test_wrap_angle_of_a_float_gives_numpys_numbers_bit_for_bit():
    """wrap_angle wraps a Python float (the random scenario's headings) in floats: the numbers
    of its NumPy form."""
    from auv_env.task.schedules import wrap_angle

    rng = np.random.default_rng(2)
    angles = [0.0, -0.0, math.pi, -math.pi, 2 * math.pi, -2 * math.pi, 3 * math.pi, 1e-300]
    angles += [math.nextafter(math.pi, 0.0), math.nextafter(-math.pi, -4.0), 1e6, -1e6]
    angles += rng.uniform(-4 * math.pi, 4 * math.pi, size=5000).tolist()
    for angle in angles:
        expected = float(wrap_angle(np.float64(angle)))
        got = wrap_angle(angle)
        assert type(got) is float
        assert got.hex() == expected.hex(), angle
