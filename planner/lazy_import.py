"""Defer a module's import until first use (for a dependency's optional imports).

Inside :func:`deferred`, ``import name`` binds a stand-in module: the first attribute
looked up on it imports the real module (which then replaces the stand-in in
``sys.modules``) and answers from it. A module already imported is left as it is. Used
for ``matplotlib.pyplot``, which toppra imports at import time for optional plots only.
"""

from __future__ import annotations

import importlib
import importlib.machinery
import sys
import types
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

__all__ = ["deferred"]


class _StandIn(types.ModuleType):
    """A module whose attributes come from the real one, imported on first use."""

    def __getattr__(self, attr: str) -> Any:
        name = self.__name__
        if sys.modules.get(name) is self:
            del sys.modules[name]
        return getattr(importlib.import_module(name), attr)


@contextmanager
def deferred(name: str) -> Iterator[None]:
    """Within the block, ``name`` is imported as a stand-in (and stays so until used)."""
    if name not in sys.modules:
        stand_in = _StandIn(name)
        stand_in.__spec__ = importlib.machinery.ModuleSpec(name, None)
        sys.modules[name] = stand_in
    yield
