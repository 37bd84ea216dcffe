"""Where the shipped agents live, and how a file names one: no torch, no other import of
:mod:`auv_env.rl` (its submodules import from here without an import cycle)."""

from __future__ import annotations

from pathlib import Path

__all__ = ["agents_dir", "resolve_agent_path"]


def agents_dir() -> Path:
    """The folder of the shipped agents, package data of ``auv_env`` (``auv_env/agents``; in a
    checkout ``agents/`` links to it): ``agents_dir() / "ppo"`` holds the shipped PPO."""
    from importlib import resources

    return Path(str(resources.files("auv_env") / "agents"))


def resolve_agent_path(path: str | Path) -> Path:
    """``agents/<name>`` is the package's shipped agent ``<name>`` (in
    :func:`auv_env.rl.agents_dir`, which a checkout's ``agents/`` links to); any other path is
    taken as given (a relative one from the current directory)."""
    given = Path(path)
    if not given.is_absolute() and len(given.parts) > 1 and given.parts[0] == "agents":
        return agents_dir().joinpath(*given.parts[1:])
    return given
