"""``hexaplan bench``: run the chosen benchmarks and return their report."""

from __future__ import annotations

from firmware_export.bench.bench import bench_ik, bench_plan, bench_rounding
from firmware_export.bench.bench_compression import bench_compression
from firmware_export.bench.bench_drive import bench_drive
from firmware_export.bench.bench_play import bench_play
from firmware_export.bench.bench_process import bench_startup, bench_watch
from firmware_export.bench.bench_scale import bench_library, bench_scale
from firmware_export.bench.bench_tune import bench_tune
from firmware_export.bench.common import FULL, SMOKE, examples_dir

__all__ = ["run", "BENCHMARKS"]

#: Each benchmark by name, in the order ``all`` runs them.
BENCHMARKS = {"ik": bench_ik, "plan": bench_plan, "rounding": bench_rounding,
              "library": bench_library, "scale": bench_scale, "startup": bench_startup,
              "watch": bench_watch, "play": bench_play, "tune": bench_tune,
              "compression": bench_compression, "drive": bench_drive}


def run(what: str = "all", smoke: bool = False) -> str:
    """Run benchmark ``what`` (or ``all``) and return its report.

    ``smoke``: every path on the smallest inputs, nothing repeated (it completes; its
    figures mean nothing: :class:`~firmware_export.bench.common.Size`).

    Raises:
        HexaplanError: not in a source checkout (the benchmarks plan the bundled examples).
    """
    examples_dir()
    lines: list[str] = []
    for name, bench in BENCHMARKS.items():
        if what in ("all", name):
            bench(lines, SMOKE if smoke else FULL)
    return "\n".join(lines)
