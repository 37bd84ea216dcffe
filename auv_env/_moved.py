"""Former module paths that forward to a module's new home, with a DeprecationWarning."""

from __future__ import annotations

import importlib
import warnings
from collections.abc import Callable
from typing import Any


def forwarder(old: str, new: str) -> Callable[[str], Any]:
    """A module ``__getattr__`` (PEP 562) for the former path ``old`` of module ``new``: each
    name asked for is looked up in ``new``, imported then (not when ``old`` is imported), and
    warns once per call site; a name ``new`` lacks is an AttributeError as usual."""

    def __getattr__(name: str) -> Any:
        value = getattr(importlib.import_module(new), name)
        warnings.warn(f"{old} is now {new} ({old}.{name})", DeprecationWarning, stacklevel=2)
        return value

    return __getattr__
