"""What every benchmark shares: the bundled examples and best-of timing.

The benchmarks plan the bundled examples, so they need a source checkout (``examples/``
beside the packages); from an installed package :func:`examples_dir` says so.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from gaits.infra.errors import HexaplanError

__all__ = ["EXAMPLES", "examples_dir", "best_time", "load"]

#: Where the bundled examples are in a source checkout.
EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def examples_dir() -> Path:
    """The checkout's ``examples/`` folder.

    Raises:
        HexaplanError: hexaplan runs from an installed package without its examples.
    """
    if not (EXAMPLES / "gaits" / "tripod.yaml").is_file():
        raise HexaplanError(f"{EXAMPLES}: not found; the benchmarks plan the bundled "
                            "examples: expected a source checkout of hexaplan (run it there)")
    return EXAMPLES


def best_time(fn: Callable[[], Any], repeat: int) -> tuple[float, Any]:
    """The best wall time [s] of ``repeat`` runs of ``fn``, and its last result."""
    best = float("inf")
    out = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def load(path: Path) -> Any:
    """The walk of a gait spec (imported when used: ``bench startup`` times imports)."""
    from planner.walk import load_walk

    return load_walk(path)
