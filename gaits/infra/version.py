"""The installed hexaplan's version (written into every generated file and manifest)."""

from __future__ import annotations

from importlib import metadata

__all__ = ["hexaplan_version"]


def hexaplan_version() -> str:
    """The installed hexaplan version."""
    try:
        return metadata.version("hexaplan")
    except metadata.PackageNotFoundError:  # pragma: no cover - running from a checkout
        return "0+unknown"
