"""Run independent calls in order, in this process or on a Ray cluster (optional extra ``[ray]``).

:func:`run_in_order` takes a list of ``(function, args)`` calls and yields ``function(*args)``
for each, in the list's order, whichever way they run:

* ``ray_address=None`` (the default): one after the other in this process;
* otherwise on Ray, one actor per CPU of the cluster. Each actor runs ``warm_up()`` once when it
  starts (e.g. loading the numba-compiled steps from the cache, or compiling them on a node that
  has no cache yet), then takes calls as they come; results are put back in the calls' order.

Calls should carry plain settings (names, numbers, small dicts) and build their env and
controller themselves, so that nothing large crosses the network; each distinct function is sent
to the object store once. Worker nodes need this package installed, not the calling script:
functions of a script module imported by name (a module outside any package, e.g.
``scripts/compare.py`` imported by a test) travel by value, as ``__main__`` functions already do.

This module lives in the package, not in ``scripts/``, because the actor class must be importable
on every worker node, and the package is what each node installs.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Iterator, Sequence
from typing import Any

__all__ = ["run_in_order", "connect", "ship_scripts_by_value"]

Call = tuple[Callable[..., Any], tuple]


def run_in_order(
    calls: Sequence[Call],
    ray_address: str | None = None,
    warm_up: Callable[[], Any] | None = None,
) -> Iterator[Any]:
    """Yield ``function(*args)`` for every ``(function, args)`` of ``calls``, in order.

    :param calls: the calls; their functions and arguments must be picklable for Ray.
    :param ray_address: None runs in this process; ``""`` uses Ray's default (the cluster in
        ``RAY_ADDRESS`` if set, else a new local Ray on this machine's CPUs); any other string is
        passed to ``ray.init(address=...)`` (``"auto"``, ``"HOST:6379"``, ``"ray://HOST:10001"``).
        An already initialised Ray (``ray.init`` called by the caller) is used as it is.
    :param warm_up: run once per Ray worker before its first call (not used in-process, where the
        first call warms up the process by itself).
    """
    for function, args in calls:
        if not callable(function) or not isinstance(args, tuple):
            raise TypeError(
                f"calls must be (function, args tuple) pairs, got ({function!r}, {args!r})"
            )
    if ray_address is None:
        return (function(*args) for function, args in calls)
    return _run_on_ray(list(calls), ray_address, warm_up)


def connect(ray_address: str, num_cpus: int | None = None) -> Any:
    """Initialise Ray once (see :func:`run_in_order` for ``ray_address``) and return the module.

    :param num_cpus: the CPUs of a new local Ray (None: all of this machine's); a running
        cluster keeps its own
    """
    try:
        import ray
    except ImportError as err:
        raise ImportError(
            "running on Ray needs the optional extra: pip install 'auv-rkhs-mrac[ray]'"
        ) from err
    if not isinstance(ray_address, str):
        raise TypeError(f"ray_address must be a string or None, got {ray_address!r}")
    if not ray.is_initialized():
        local = not (ray_address or os.environ.get("RAY_ADDRESS"))
        ray.init(
            address=ray_address or None,
            num_cpus=num_cpus if local else None,
            include_dashboard=False,
            log_to_driver=True,
        )
    return ray


class _Worker:
    """One Ray actor per CPU: warms up once, then runs calls (a plain class; made remote below)."""

    def __init__(self, warm_up: Callable[[], Any] | None) -> None:
        if warm_up is not None:
            warm_up()

    def run(self, function: Callable[..., Any], args: tuple) -> Any:
        return function(*args)


def _run_on_ray(calls: list[Call], ray_address: str, warm_up: Callable | None) -> Iterator[Any]:
    ray = connect(ray_address)
    from ray.util import ActorPool

    functions = {id(function): function for function, _ in calls}
    ship_scripts_by_value(*functions.values(), *([warm_up] if warm_up else []))
    refs = {key: ray.put(function) for key, function in functions.items()}
    cpus = int(ray.cluster_resources().get("CPU", 1))
    worker = ray.remote(num_cpus=1)(_Worker)
    actors = [worker.remote(warm_up) for _ in range(max(1, min(cpus, len(calls))))]
    pool = ActorPool(actors)
    try:
        yield from pool.map(lambda actor, call: actor.run.remote(refs[id(call[0])], call[1]), calls)
    finally:
        for actor in actors:
            ray.kill(actor)


def ship_scripts_by_value(*functions: Callable) -> None:
    """Pickle the modules of ``functions`` by value when they are scripts (a module outside any
    package, imported by name): worker nodes have the package installed, not the scripts."""
    import ray

    for function in functions:
        module = sys.modules.get(getattr(function, "__module__", None) or "")
        if module is None or module.__name__ == "__main__" or module.__package__:
            continue
        if str(getattr(module, "__file__", "")).endswith(".py"):
            ray.cloudpickle.register_pickle_by_value(module)
