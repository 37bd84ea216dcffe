"""The controllers of the benchmark, and how any user's controller joins them.

A controller is a :class:`ControllerSpec`: a name, its runs (an RL agent's training seeds; one
run for a controller that is not trained) and a factory ``build(env, run) -> policy``. The
policy has the stable-baselines3 contract ``predict(observation, state=None,
episode_start=None, deterministic=True) -> (action, state)`` on a batch of observations
``(n, 18)`` (the benchmark steps the episodes of a scenario as one batch), with ``state`` the
policy's own (adaptive or recurrent) state, reset per env where ``episode_start`` is true.

**What a factory gets.** The design env of the scenario, the same for every controller: a
``gym.make("AUVAttitude-v0", ...)`` env with the scenario's spaces, ``control_dt``, sensor noise
(``env.unwrapped.sensor_noise``: the sensor's published noise), fin servo
(``env.unwrapped.fin_rate_limit_dps``) and design model (``env.unwrapped.design_model()``), but
the nominal vehicle where the scenario's vehicle is another one (``vt690-avl``): what an engineer
knows before the dive. The RL agents ignore it; the model-based controllers design from it.

**Your own controller.** ``auv-bench --policy MODULE:FACTORY`` or
``auv_bench.evaluate(factory)``: ``factory(env)`` returns the policy (``factory(env, run)``
with ``runs=[...]`` for several trained seeds).
"""

from __future__ import annotations

import importlib
import inspect
import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

__all__ = [
    "ControllerSpec",
    "REFERENCE_CONTROLLERS",
    "RL_AGENTS",
    "SEARCH_RESULT",
    "from_factory",
    "load_factory",
    "reference_specs",
]

#: The benchmark's RL rows -> their folder of shipped agents (``auv_env/agents/<folder>``).
RL_AGENTS = {
    "ppo": "ppo",
    "sac": "sac",
    "ppo-history": "ppo_history",
    "ppo-oracle": "ppo_oracle",
    "ppo-rma": "ppo_rma",
}


def search_result_path(target: str = "mrac") -> Path:
    """The committed search result of ``target`` (package data: ``auv_bench/data/search``)."""
    return Path(str(resources.files("auv_bench") / "data" / "search" / f"{target}.json"))


SEARCH_RESULT = search_result_path("mrac")


@dataclass(frozen=True)
class ControllerSpec:
    """A controller of the benchmark.

    :param name: its row label
    :param build: ``build(env, run) -> policy`` (``run`` is an item of ``runs``)
    :param runs: the independent runs (training seeds); ``(None,)`` when not trained
    :param family: "reference" rows are read from the committed results when a user's rows are
        added; "user" rows are run
    :param env_kwargs: what this controller's episodes add to the scenario's env: only the
        observation may change (``privileged_obs``: an oracle's true parameters), never the
        physics, so every controller still runs the same episodes
    """

    name: str
    build: Callable[[Any, Any], Any]
    runs: tuple[Any, ...] = (None,)
    family: str = "user"
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip():
            raise ValueError(f"controller name must be a non-empty string, got {self.name!r}")
        if not callable(self.build):
            raise ValueError(
                f"controller {self.name!r}: build must be callable, got {self.build!r}"
            )
        if len(self.runs) == 0:
            raise ValueError(f"controller {self.name!r}: runs must name at least one run")
        other = sorted(set(self.env_kwargs) - OBSERVATION_KWARGS)
        if other:
            raise ValueError(
                f"controller {self.name!r}: env_kwargs may only change the observation "
                f"({sorted(OBSERVATION_KWARGS)}), got {other}"
            )


#: the env keyword arguments a controller may add to its episodes: observation only
OBSERVATION_KWARGS = frozenset({"privileged_obs"})


def observation_kwargs(train_env_kwargs: Mapping[str, Any] | None) -> dict[str, Any]:
    """The observation arguments of an RL agent's training env (``privileged_obs`` of an
    oracle) that its evaluation episodes need too."""
    kwargs = dict(train_env_kwargs or {})
    return {k: kwargs[k] for k in sorted(OBSERVATION_KWARGS) if kwargs.get(k)}


def agent_observation_kwargs(meta: Mapping[str, Any]) -> dict[str, Any]:
    """:func:`observation_kwargs` of a shipped agent, from its ``metadata.json``."""
    return observation_kwargs(meta.get("hyperparameters", {}).get("env_kwargs"))


# ------------------------------------------------------------------ the reference controllers
class _MRAC:
    """A model-based reference controller, picklable by value (Ray ships it)."""

    def __init__(self, kind: str, noise_aware: bool, **settings: Any) -> None:
        self.kind, self.noise_aware, self.settings = kind, noise_aware, settings

    def __call__(self, env: Any, run: Any = None) -> Any:
        import controllers

        cls = {
            "rkhs": controllers.RKHSMRAC,
            "classic": controllers.ClassicMRAC,
            "fixed": controllers.FixedGain,
        }[self.kind]
        extra = {}
        noise = float(getattr(env.unwrapped, "sensor_noise", 0.0))
        if self.noise_aware and noise > 0:
            extra["sensor_noise"] = noise  # the dead zone sized from the sensor's noise
        return cls.from_env(env, **self.settings, **extra)


class _Searched:
    """RKHSMRAC.from_env with the best settings of the committed search (read when built, so
    a task carries the settings, not the file)."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        data = json.loads(self.path.read_text()) if self.path.is_file() else None
        self.kwargs = data["best"]["controller_kwargs"] if data else None

    def __call__(self, env: Any, run: Any = None) -> Any:
        if self.kwargs is None:
            raise FileNotFoundError(
                f"no search result {self.path}; regenerate it with: python scripts/search.py "
                "--target mrac"
            )
        return _MRAC("rkhs", True, **self.kwargs)(env, run)


class _Agent:
    """A shipped RL agent's training seed ``run`` (numpy policy, no torch)."""

    def __init__(self, folder: str, directory: Path | None = None) -> None:
        self.folder, self.directory = folder, directory

    def root(self) -> Path:
        from auv_env.rl import agents_dir

        return Path(self.directory) if self.directory else agents_dir() / self.folder

    def __call__(self, env: Any, run: Any = None) -> Any:
        from auv_env.rl import RLPolicy, load_metadata

        root = self.root()
        directory = root if run is None else root / "seeds" / f"seed{run}"
        return RLPolicy.load(load_metadata(root)["algo"], directory)

    def env_kwargs(self) -> dict[str, Any]:
        """The observation arguments the agent trained with (an oracle's ``privileged_obs``)."""
        from auv_env.rl import load_metadata

        return agent_observation_kwargs(load_metadata(self.root()))

    def seeds(self) -> tuple[Any, ...]:
        found = sorted(
            int(p.parent.name[len("seed") :]) for p in self.root().glob("seeds/seed*/policy.json")
        )
        return tuple(found) or (None,)


#: name -> factory of the model-based reference rows
_MODEL_BASED = {
    # the paper's law only (no projection, gain box, hedging, leakage or servo knowledge)
    "rkhs-mrac (paper)": _MRAC("rkhs", True, n_centers=1458, strict_paper=True),
    # the paper's settings with this package's safeguards (the RKHSMRAC defaults)
    "rkhs-mrac (defaults)": _MRAC("rkhs", True, n_centers=1458),
    # the best of the search on the tuning episodes with the benchmark score
    "rkhs-mrac (tuned)": None,  # built from the search result in reference_specs
    "classic-mrac": _MRAC("classic", True),
    "fixed-gain": _MRAC("fixed", False),
}
MODEL_BASED = tuple(_MODEL_BASED)
REFERENCE_CONTROLLERS = (*MODEL_BASED, *RL_AGENTS)
#: the controller whose return on each episode is the score's 0
SCORE_REFERENCE = "fixed-gain"


def reference_specs(
    names: Sequence[str] | None = None,
    agents: Path | None = None,
    search_result: Path | None = None,
) -> list[ControllerSpec]:
    """The reference controllers (all, or ``names``), in table order. A controller whose files
    are missing (agents, search result) is left out with a message on stderr.

    :param agents: a folder of shipped agents in place of the package's (``<agents>/<folder>``)
    :param search_result: a search result in place of the committed one
    """
    import sys

    chosen = list(REFERENCE_CONTROLLERS) if not names else list(names)
    for name in chosen:
        if name not in REFERENCE_CONTROLLERS:
            raise ValueError(
                f"controller {name!r} is not a reference controller; choose from "
                f"{list(REFERENCE_CONTROLLERS)}"
            )
    specs = []
    for name in chosen:
        if name in RL_AGENTS:
            agent = _Agent(RL_AGENTS[name], Path(agents) / RL_AGENTS[name] if agents else None)
            if not (agent.root() / "policy.json").is_file():
                print(f"skip {name}: no shipped agent in {agent.root()}", file=sys.stderr)
                continue
            specs.append(
                ControllerSpec(name, agent, agent.seeds(), "reference", agent.env_kwargs())
            )
        elif name == "rkhs-mrac (tuned)":
            searched = _Searched(search_result or SEARCH_RESULT)
            if searched.kwargs is None:
                print(f"skip {name}: no search result {searched.path}", file=sys.stderr)
                continue
            specs.append(ControllerSpec(name, searched, (None,), "reference"))
        else:
            specs.append(ControllerSpec(name, _MODEL_BASED[name], (None,), "reference"))
    return specs


# ------------------------------------------------------------------ a user's controllers
class _CallFactory:
    """``factory(env)`` or ``factory(env, run)``, as the factory's signature asks."""

    def __init__(self, factory: Callable[..., Any], takes_run: bool) -> None:
        self.factory, self.takes_run = factory, takes_run

    def __call__(self, env: Any, run: Any = None) -> Any:
        policy = self.factory(env, run) if self.takes_run else self.factory(env)
        if not callable(getattr(policy, "predict", None)):
            raise TypeError(
                f"the factory {self.factory!r} returned {policy!r}, which has no predict(obs, "
                "state, episode_start, deterministic) method"
            )
        return policy


def _takes_run(factory: Callable[..., Any]) -> bool:
    try:
        params = [
            p
            for p in inspect.signature(factory).parameters.values()
            if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)
        ]
    except (TypeError, ValueError):
        return False
    return len(params) >= 2


def from_factory(
    factory: Callable[..., Any] | str, name: str | None = None, runs: Sequence[Any] | None = None
) -> ControllerSpec:
    """A user's controller: ``factory(env)`` (or ``factory(env, run)`` when ``runs`` is given)
    returns a policy with the SB3 ``predict`` contract; a string ``"MODULE:FACTORY"`` is
    imported (:func:`load_factory`)."""
    label = name
    if isinstance(factory, str):
        label = label or factory.split(":", 1)[-1]
        factory = load_factory(factory)
    if not callable(factory):
        raise ValueError(f"factory must be callable or 'MODULE:FACTORY', got {factory!r}")
    label = label or getattr(factory, "__name__", type(factory).__name__)
    if label in REFERENCE_CONTROLLERS:
        raise ValueError(
            f"name={label!r} is a reference controller's; give your controller another name"
        )
    takes_run = runs is not None and _takes_run(factory)
    if runs is not None and not takes_run:
        raise ValueError(
            f"runs={list(runs)!r} needs a factory(env, run); {factory!r} takes one argument"
        )
    return ControllerSpec(label, _CallFactory(factory, takes_run), tuple(runs or (None,)), "user")


def load_factory(target: str) -> Callable[..., Any]:
    """Import ``"MODULE:FACTORY"`` (``FACTORY`` may be dotted, e.g. ``pkg.mod:Class.build``).

    :raises ValueError: not of that form, or the module or attribute cannot be found
    """
    if not isinstance(target, str) or target.count(":") != 1 or not all(target.split(":")):
        raise ValueError(f"--policy {target!r} must be of the form MODULE:FACTORY")
    module_name, attr = target.split(":")
    try:
        obj: Any = importlib.import_module(module_name)
    except ImportError as err:
        raise ValueError(
            f"--policy {target!r}: cannot import module {module_name!r}: {err}"
        ) from err
    for part in attr.split("."):
        if not hasattr(obj, part):
            raise ValueError(f"--policy {target!r}: {module_name!r} has no attribute {attr!r}")
        obj = getattr(obj, part)
    if not callable(obj):
        raise ValueError(f"--policy {target!r}: {attr!r} is not callable")
    return obj
