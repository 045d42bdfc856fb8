"""Deprecated aliases: a module's attribute served from the module that defines it, with a warning (PEP 562)."""

from __future__ import annotations

import importlib
import warnings
from collections.abc import Callable, Iterable

__all__ = ["moved_names"]


def moved_names(module: str, names: Iterable[str], target: str) -> Callable[[str], object]:
    """A module-level ``__getattr__`` for ``module`` that gives each of ``names`` from ``target``, with a
    ``DeprecationWarning`` naming where it is defined."""
    moved = frozenset(names)

    def __getattr__(name: str):
        if name not in moved:
            raise AttributeError(f"module {module!r} has no attribute {name!r}")
        warnings.warn(f"{module}.{name} moved to {target}.{name}; import it from there", DeprecationWarning,
                      stacklevel=2)
        return getattr(importlib.import_module(target), name)

    return __getattr__
