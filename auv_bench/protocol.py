"""The benchmark protocol, declared once: the scenario suite, the episode seeds of every purpose,
the actuator every controller shares, and the one score that ranks them.

**Seed ranges.** Every reset seed that any part of the project uses belongs to exactly one of
:data:`SEED_RANGES`: RL training, checkpoint and training-seed selection, hyperparameter tuning
(every controller alike) and the test. They are disjoint (checked by a test and at import), and
every search and selection calls :func:`require_purpose`, which refuses a seed of another
purpose, so no test episode can take part in a choice.

**Scenarios.** :data:`SUITE` is the test suite. Every test scenario draws its episode from the
episode seed (the ``paper-like`` scenarios jitter the paper's amplitudes, switching times and
buoyancy event; ``random`` draws steps and events), so its episodes differ and its statistics
are replicated: at least 20 episodes each, 50 on ``random``. The exact paper schedules
(``paper-exp1``, ``paper-exp2``) are deterministic, so they are run once each as reproduction
rows and reported apart, never as replicated statistics.

**Actuator.** Every controller runs with the same fin servo: the env's ±20° position limit and a
rate limit of :data:`FIN_RATE_LIMIT_DPS` per physical fin (``fin_rate_limit_dps``). The value is
this benchmark's choice, not a vehicle specification: it is the largest rate a fin reaches under
the RL agents' rate-command parametrisation (20 °/s per virtual channel, a fin being the sum of
two channels), so the physical limit is one for every controller and clips none of the agents'
commands; the model-based controllers know it, as an engineer would know the servo.

**Score.** :func:`normalised_score`: per episode, 0 is the fixed-gain controller's env return on
the same episode and 1 is the reward's upper bound (every step at zero tracking error and zero
effort: ``steps x (w_roll + w_pitch + w_yaw)``); a terminated episode keeps the return it had, so
a failure scores low. The reference points depend on the episode only, never on the other rows.
The same score on the same tuning episodes drives every search and selection, and ranks the test.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

__all__ = [
    "FIN_RATE_LIMIT_DPS",
    "SEED_RANGES",
    "SUITE",
    "TEST_SCENARIOS",
    "REPRODUCTION_SCENARIOS",
    "TUNING_EPISODES",
    "ADAPTIVE_TUNING_EPISODES",
    "TUNING_SCENARIOS",
    "BenchScenario",
    "scenario_named",
    "tuning_episodes_for",
    "episode_seeds",
    "normalised_score",
    "require_purpose",
    "purpose_of",
    "quick_options",
    "reward_upper_bound_per_step",
]

#: Fin servo rate limit of every controller's env, degrees per second per physical fin.
FIN_RATE_LIMIT_DPS = 40.0

#: purpose -> half-open range of reset seeds ``(start, stop)``. The shipped RL agents were
#: trained from env seeds below 1000, selected their checkpoints on 20000-20007 and their shipped
#: seed on 10000-10009, all inside their ranges.
SEED_RANGES: Mapping[str, tuple[int, int]] = MappingProxyType(
    {
        "training": (0, 10_000),  # RL training envs (training seed x n_envs + i, and resets)
        "selection": (10_000, 30_000),  # checkpoint and training-seed selection
        "tuning": (30_000, 40_000),  # hyperparameter searches, every controller alike
        "test": (100_000, 200_000),  # the benchmark's test episodes, used by nothing else
    }
)


def _check_disjoint(ranges: Mapping[str, tuple[int, int]]) -> None:
    spans = sorted((start, stop, name) for name, (start, stop) in ranges.items())
    for (_, stop_a, name_a), (start_b, _, name_b) in zip(spans, spans[1:], strict=False):
        if start_b < stop_a:
            raise ValueError(f"seed ranges {name_a!r} and {name_b!r} overlap: {dict(ranges)}")


_check_disjoint(SEED_RANGES)


def purpose_of(seed: int) -> str | None:
    """The purpose whose range holds ``seed`` (None if it is in none of them)."""
    for name, (start, stop) in SEED_RANGES.items():
        if start <= seed < stop:
            return name
    return None


def require_purpose(seeds: Iterable[int], purpose: str, what: str = "seeds") -> list[int]:
    """``seeds`` as a list of ints, after checking that every one lies in the range of
    ``purpose``.

    :raises ValueError: a seed of another purpose (above all a test seed in a search or a
        selection), or an unknown purpose; the message names ``what``, the seed and the range.
    """
    if purpose not in SEED_RANGES:
        raise ValueError(f"purpose={purpose!r} is not one of {list(SEED_RANGES)}")
    start, stop = SEED_RANGES[purpose]
    out = []
    for seed in seeds:
        if isinstance(seed, bool) or not isinstance(seed, numbers.Integral):
            raise ValueError(f"{what}: {seed!r} is not an integer seed")
        seed = int(seed)
        if not start <= seed < stop:
            owner = purpose_of(seed)
            raise ValueError(
                f"{what}: seed {seed} is not a {purpose} seed (allowed: {start} <= seed < {stop})"
                + (f"; it belongs to the {owner!r} range" if owner else "")
            )
        out.append(seed)
    return out


@dataclass(frozen=True)
class BenchScenario:
    """One scenario of the suite.

    :param name: the benchmark's name (a row group of the tables)
    :param env_kwargs: keyword arguments of ``gym.make("AUVAttitude-v0", ...)``
    :param episodes: number of test episodes (seeds from the start of the test range)
    :param description: one line for the tables
    :param reproduction: a deterministic reproduction row of the paper, reported apart
    :param design_vehicle: the vehicle the model-based controllers design from, when the
        scenario's vehicle is not the nominal one the RL agents trained on
    :param quick_episodes: episodes in ``--quick``
    """

    name: str
    env_kwargs: Mapping[str, Any]
    episodes: int
    description: str
    reproduction: bool = False
    design_vehicle: str | None = None
    quick_episodes: int = 2
    seed_offset: int = 0  # where the scenario's seeds start inside the test range
    #: the env keyword arguments of the factory's design env when they are not ``env_kwargs``
    #: (the robustness sweep's stressors are unknown to the controllers)
    design_env_kwargs: Mapping[str, Any] | None = None

    def env_kwargs_with_servo(self) -> dict[str, Any]:
        """The env keyword arguments with the benchmark's fin servo."""
        return {**self.env_kwargs, "fin_rate_limit_dps": FIN_RATE_LIMIT_DPS}


_PAPER_LIKE = (
    "paper experiment 2 jittered: pitch ±U(3°, 7°) every U(40, 60) s, yaw ±U(7°, 13°) every "
    "U(60, 90) s, buoyancy +U(0.5, 1.5) % -> -U(0.5, 1.5) % at U(550, 750) s, 1300 s"
)
#: The test suite, in table order: the replicated scenarios, then the two reproduction rows.
SUITE: Mapping[str, BenchScenario] = MappingProxyType(
    {
        s.name: s
        for s in (
            BenchScenario("paper-like", {"scenario": "paper-like"}, 20, _PAPER_LIKE),
            BenchScenario(
                "random",
                {"scenario": "random"},
                50,
                "the RL training distribution: random steps (pitch ±20°, heading steps ±60°, "
                "dwell 10-40 s), buoyancy within ±1 % with random events, 200 s",
                quick_episodes=3,
            ),
            BenchScenario(
                "buoyancy-2pct",
                {"scenario": "paper-like-2pct"},
                20,
                "OOD: paper-like with a ±U(1.5, 2.5) % buoyancy change",
            ),
            BenchScenario(
                "vt690-avl",
                {"scenario": "paper-like", "vehicle": "vt690_avl"},
                20,
                "OOD: paper-like on the AVL coefficient set, a different vehicle",
                design_vehicle="vt690_rev12",
            ),
            BenchScenario(
                "hydro-30pct",
                {"scenario": "paper-like", "hydro_perturbation": 0.3},
                20,
                "OOD: paper-like, every hydrodynamic coefficient x U(0.7, 1.3) per episode",
            ),
            BenchScenario(
                "sensor-noise",
                {"scenario": "paper-like", "sensor_noise": 2.0},
                20,
                "OOD: paper-like with sensor noise 0.4°, 0.4 °/s, 0.02 m/s (1 sigma)",
            ),
            BenchScenario(
                "paper-exp1",
                {"scenario": "paper-exp1"},
                1,
                "reproduction: the paper's experiment 1 (±5° pitch, ±10° yaw, +1 %), 1300 s",
                reproduction=True,
                quick_episodes=1,
            ),
            BenchScenario(
                "paper-exp2",
                {"scenario": "paper-exp2"},
                1,
                "reproduction: the paper's experiment 2 (+1 % -> -1 % at 650 s), 1300 s",
                reproduction=True,
                quick_episodes=1,
            ),
        )
    }
)
TEST_SCENARIOS = tuple(name for name, s in SUITE.items() if not s.reproduction)

#: Scenarios of the tuning range only, never tested: the randomised distribution the adaptive
#: RL agents train on (buoyancy within ±2 % with mid-episode changes, every hydrodynamic
#: coefficient x U(0.7, 1.3) per episode), on which they are searched and selected. Their
#: design env is made as that of the test suite's ``hydro-30pct``.
TUNING_SCENARIOS: Mapping[str, BenchScenario] = MappingProxyType(
    {
        s.name: s
        for s in (
            BenchScenario(
                "random-2pct-hydro",
                {"scenario": "random-2pct", "hydro_perturbation": 0.3},
                0,
                "tuning only: the adaptive agents' training distribution, random steps with "
                "buoyancy within ±2 % and hydrodynamic coefficients x U(0.7, 1.3)",
            ),
            BenchScenario(
                "paper-like-2pct-hydro",
                {"scenario": "paper-like-2pct", "hydro_perturbation": 0.3},
                0,
                "tuning only: paper-like with a ±U(1.5, 2.5) % buoyancy change and hydrodynamic "
                "coefficients x U(0.7, 1.3)",
            ),
        )
    }
)


def scenario_named(name: str) -> BenchScenario:
    """The scenario ``name`` of the test suite or of the tuning-only scenarios.

    :raises ValueError: neither has it
    """
    if name in SUITE:
        return SUITE[name]
    if name in TUNING_SCENARIOS:
        return TUNING_SCENARIOS[name]
    raise ValueError(
        f"scenario {name!r} is not one of the suite's {list(SUITE)} or the tuning-only "
        f"{list(TUNING_SCENARIOS)}"
    )


REPRODUCTION_SCENARIOS = tuple(name for name, s in SUITE.items() if s.reproduction)

#: Episode length of ``--quick`` (every scenario), s: a smoke test of everything. The paper-like
#: buoyancy change comes after 550 s, so the quick paper-like episodes have none (``random``'s
#: events and the reproduction rows' 650 s switch are likewise mostly cut).
QUICK_DURATION_S = 200.0


def quick_options(scenario: BenchScenario) -> dict[str, Any]:
    """Reset options of a ``--quick`` episode of ``scenario``: shortened to 200 s."""
    return {"duration_s": QUICK_DURATION_S}


#: ``--quick`` draws its episodes from this offset into the test range, so that a quick run
#: (a smoke test, run often) never shows an episode of the full test set
QUICK_SEED_OFFSET = 50_000


def episode_seeds(scenario: BenchScenario | str, quick: bool = False) -> list[int]:
    """The test seeds of ``scenario``: the first ``episodes`` seeds of the test range (with
    ``quick``, the first ``quick_episodes`` from :data:`QUICK_SEED_OFFSET` on). Every
    controller runs the same ones."""
    s = SUITE[scenario] if isinstance(scenario, str) else scenario
    start = SEED_RANGES["test"][0] + s.seed_offset + (QUICK_SEED_OFFSET if quick else 0)
    n = s.quick_episodes if quick else s.episodes
    return require_purpose(range(start, start + n), "test", f"scenario {s.name!r}")


@dataclass(frozen=True)
class TuningEpisodes:
    """The tuning episodes every controller's search and selection runs on: nominal scenarios
    only (the out-of-distribution conditions are test-only for everyone), from the tuning
    range. ``(scenario, seeds, reset options)`` per entry."""

    entries: tuple[tuple[str, tuple[int, ...], Mapping[str, Any]], ...] = field(
        default_factory=lambda: (
            ("paper-like", (30_000, 30_001), {}),
            ("random", (30_100, 30_101, 30_102, 30_103, 30_104, 30_105), {}),
        )
    )

    def __post_init__(self) -> None:
        for scenario, seeds, _ in self.entries:
            if scenario not in SUITE and scenario not in TUNING_SCENARIOS:
                raise ValueError(
                    f"tuning scenario {scenario!r} is not one of {list(SUITE)} or "
                    f"{list(TUNING_SCENARIOS)}"
                )
            require_purpose(seeds, "tuning", f"tuning episodes of {scenario!r}")

    def shortened(self, duration_s: float) -> TuningEpisodes:
        """The same episodes cut to ``duration_s`` seconds (smoke tests of a search or of a
        training run; a real choice uses the episodes as they are)."""
        if not (isinstance(duration_s, int | float) and duration_s > 0):
            raise ValueError(f"duration_s must be a positive number of seconds, got {duration_s!r}")
        return TuningEpisodes(
            tuple(
                (s, seeds, {**o, "duration_s": float(duration_s)}) for s, seeds, o in self.entries
            )
        )

    def as_dict(self) -> list[dict[str, Any]]:
        return [
            {"scenario": s, "seeds": list(seeds), "options": dict(opts)}
            for s, seeds, opts in self.entries
        ]


TUNING_EPISODES = TuningEpisodes()
#: The tuning episodes of an agent that trains on a randomised distribution (the adaptive
#: agents): every episode of :data:`TUNING_EPISODES`, which every controller is tuned on, and
#: as many again from that distribution (:data:`TUNING_SCENARIOS`, seeds of their own), so that
#: the agent is chosen on what it was trained for without leaving the common tuning set.
ADAPTIVE_TUNING_EPISODES = TuningEpisodes(
    (
        *TUNING_EPISODES.entries,
        ("paper-like-2pct-hydro", (30_200, 30_201), {}),
        ("random-2pct-hydro", (30_300, 30_301, 30_302, 30_303, 30_304, 30_305), {}),
    )
)


def tuning_episodes_for(train_env_kwargs: Mapping[str, Any] | None) -> TuningEpisodes:
    """The tuning episodes an RL agent is searched and selected on, from its training env's
    keyword arguments: :data:`ADAPTIVE_TUNING_EPISODES` when it trains on randomised buoyancy
    (``random-2pct``) or hydrodynamics (``hydro_perturbation`` > 0), else
    :data:`TUNING_EPISODES`, the episodes of every other controller."""
    kwargs = dict(train_env_kwargs or {})
    randomised = (
        kwargs.get("scenario", "random") != "random"
        or float(kwargs.get("hydro_perturbation", 0.0) or 0.0) > 0.0
    )
    return ADAPTIVE_TUNING_EPISODES if randomised else TUNING_EPISODES


def reward_upper_bound_per_step(reward_weights: Mapping[str, float] | None = None) -> float:
    """The largest reward of one step: every attitude error and every action zero."""
    from auv_env.task.reward import RewardWeights

    w = RewardWeights.from_dict(dict(reward_weights) if reward_weights else None)
    return w.roll + w.pitch + w.yaw


def normalised_score(
    episode_return: float, reference_return: float, full_steps: int, upper_per_step: float = 1.0
) -> float:
    """The benchmark score of one episode: ``(R - R_ref) / (R_max - R_ref)`` with ``R_ref`` the
    fixed-gain controller's return on the same episode and ``R_max = full_steps x
    upper_per_step`` (``full_steps``: the scenario's steps, so an episode that terminated early
    is measured against the whole episode).

    :raises ValueError: non-finite inputs, or a reference at or above the upper bound
    """
    values = {"episode_return": episode_return, "reference_return": reference_return}
    for name, value in values.items():
        if not math.isfinite(value):
            raise ValueError(f"{name} must be finite, got {value!r}")
    upper = full_steps * upper_per_step
    if not reference_return < upper:
        raise ValueError(
            f"reference_return {reference_return!r} must be below the upper bound {upper!r}"
        )
    return (episode_return - reference_return) / (upper - reference_return)
