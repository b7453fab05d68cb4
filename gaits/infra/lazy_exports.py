"""Public names of a package, imported from their modules on first use (PEP 562).

A package's ``__init__`` lists its public API without importing it: ``import planner``
or ``hexaplan --help`` must not pay for toppra, CasADi or MuJoCo.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from typing import Any

__all__ = ["lazy_exports"]


def lazy_exports(package: str, modules: Mapping[str, tuple[str, ...]]
                 ) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """``__getattr__`` and ``__dir__`` for ``package``: module -> its public names.

    A module name that starts with a dot is relative to ``package`` (``.model.robot``);
    any other is absolute (a name re-exported from a lower stage).
    """
    names = {name: module for module, listed in modules.items() for name in listed}

    def __getattr__(name: str) -> Any:
        module = names.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(module, package), name)
        globals_of(package)[name] = value
        return value

    def __dir__() -> list[str]:
        return sorted(names)

    return __getattr__, __dir__


def globals_of(package: str) -> dict[str, Any]:
    """The namespace of an imported package."""
    return vars(importlib.import_module(package))
