"""Defer a module's import until first use (for a dependency's import-time-only imports).

Inside :func:`deferred`, ``import name`` binds a stand-in module: the first attribute
looked up on it imports the real module and answers from it. A module already imported
is left as it is, and the stand-ins are withdrawn when the block ends, so nothing outside
it sees them. Used for what toppra and scipy import at import time but
planning never touches:

- ``matplotlib`` and ``matplotlib.pyplot``: toppra's optional plotting helpers (``import
  matplotlib.pyplot`` imports the ``matplotlib`` package first, so both are deferred);
- ``numpy.f2py`` and ``numpy.ma``: scipy's array-API layer copies every attribute of
  ``numpy``, which imports these lazily loaded submodules.
"""

from __future__ import annotations

import importlib
import importlib.machinery
import sys
import types
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

__all__ = ["deferred", "is_deferred"]


class _StandIn(types.ModuleType):
    """A module whose attributes come from the real one, imported on first use."""

    def __getattr__(self, attr: str) -> Any:
        if attr.startswith("__") and attr.endswith("__"):
            raise AttributeError(attr)  # copy, pickle and inspect probe these; no import
        return getattr(_materialise(self.__name__), attr)


def _materialise(name: str) -> types.ModuleType:
    """Import ``name`` for real, dropping the stand-ins of it and of its parents first."""
    parts = name.split(".")
    for k in range(1, len(parts) + 1):
        prefix = ".".join(parts[:k])
        module = sys.modules.get(prefix)
        if isinstance(module, _StandIn):
            del sys.modules[prefix]
            parent = sys.modules.get(".".join(parts[:k - 1])) if k > 1 else None
            if parent is not None and getattr(parent, parts[k - 1], None) is module:
                delattr(parent, parts[k - 1])
    return importlib.import_module(name)


def is_deferred(name: str) -> bool:
    """True while ``name`` is a stand-in (inside :func:`deferred`, not yet used)."""
    return isinstance(sys.modules.get(name), _StandIn)


@contextmanager
def deferred(*names: str) -> Iterator[None]:
    """Within the block, each of ``names`` (parents first) is imported as a stand-in.

    Each stand-in is also its parent's attribute, so ``import a.b as c`` and ``from a
    import b`` find it. At the end of the block the stand-ins nobody used are withdrawn
    from ``sys.modules`` and their parents: a later import is the real one. What the block
    bound to a stand-in keeps it, and it imports the real module on first use.
    """
    installed: list[tuple[str, _StandIn]] = []
    for name in names:
        if name in sys.modules:
            continue
        stand_in = _StandIn(name)
        stand_in.__spec__ = importlib.machinery.ModuleSpec(name, None)
        sys.modules[name] = stand_in
        installed.append((name, stand_in))
        parent_name, _, child = name.rpartition(".")
        parent = sys.modules.get(parent_name) if parent_name else None
        if parent is not None:
            setattr(parent, child, stand_in)
    try:
        yield
    finally:
        for name, stand_in in reversed(installed):
            if sys.modules.get(name) is stand_in:
                del sys.modules[name]
            parent_name, _, child = name.rpartition(".")
            parent = sys.modules.get(parent_name) if parent_name else None
            if parent is not None and getattr(parent, child, None) is stand_in:
                delattr(parent, child)
