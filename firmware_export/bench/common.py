"""What every benchmark shares: the bundled examples and best-of timing.

The benchmarks plan the bundled examples, so they need a source checkout (``examples/``
beside the packages); from an installed package :func:`examples_dir` says so.
"""

from __future__ import annotations

import os
import re
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gaits.infra.errors import HexaplanError

__all__ = ["EXAMPLES", "examples_dir", "best_time", "load", "Size", "FULL", "SMOKE",
           "example_text", "cold_cache"]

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


@dataclass(frozen=True)
class Size:
    """How much a benchmark does: its full figures, or a smoke run.

    A smoke run (``hexaplan bench --smoke``, what CI runs) takes every path of every
    benchmark on the smallest inputs and repeats nothing: it shows that the benchmark
    completes, and its figures mean nothing.
    """

    smoke: bool = False

    def n(self, full: int, small: int) -> int:
        """``full`` for the figures, ``small`` for a smoke run."""
        return small if self.smoke else full


FULL, SMOKE = Size(False), Size(True)
_REFERENCE = re.compile(r"^(\s*(?:robot|envelope):\s*)(\S+)", re.MULTILINE)


def example_text(path: Path) -> str:
    """A bundled example's YAML with the files it refers to made absolute.

    ``robot:`` and ``envelope:``: a copy of it elsewhere (a temporary folder) reads the
    same files.
    """
    folder = path.resolve().parent

    def absolute(m: re.Match[str]) -> str:
        ref = m.group(2)
        return m.group(1) + (ref if Path(ref).is_absolute() else str((folder / ref).resolve()))

    return _REFERENCE.sub(absolute, path.read_text())


@contextmanager
def cold_cache(folder: Path) -> Iterator[None]:
    """Plan in this process with ``folder`` as the planning cache (its own, empty one)."""
    old = os.environ.get("HEXAPLAN_CACHE_DIR")
    os.environ["HEXAPLAN_CACHE_DIR"] = str(folder)
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("HEXAPLAN_CACHE_DIR", None)
        else:
            os.environ["HEXAPLAN_CACHE_DIR"] = old
