"""Each export target's own frame table: the planned angles rounded to its controller's grid.

The ``pic18`` table (the servo section's grid) is the export's primary one (``frames.bin``,
``frames.csv``, the manifest's pulse model); every other requested target gets its frames
rounded again from the planned angles to its own grid, with the same rounding mode
(``limits`` keeps every servo limit on that grid too), is checked against the limits, and
reports its own quantisation error and memory.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from firmware_export.rounding.quantise import LegQuantisation, Quantised
from firmware_export.table import FrameTable
from planner.checks.servo_limits import CheckReport
from planner.model.robot import Robot

if TYPE_CHECKING:
    from firmware_export.targets.base import Grid

__all__ = ["TargetTable", "Rounded", "error_rows", "merge_errors"]


@dataclass(frozen=True)
class Rounded:
    """A plan rounded on one grid: per-leg errors, limit findings, peaks and the table.

    The peaks (fractions of the speed and acceleration limits) are None for a library,
    whose segments are checked one by one and at every junction instead.
    """

    errors: tuple[LegQuantisation, ...]
    problems: tuple[str, ...]
    peak_speed_fraction: float | None
    peak_accel_fraction: float | None
    table: FrameTable

    @staticmethod
    def of(q: Quantised, check: CheckReport, table: FrameTable) -> Rounded:
        """From one rounding of a frame sequence and its check."""
        problems = (f"{len(check.violations)} servo limits, first: {check.first()}",) \
            if not check.ok else ()
        return Rounded(q.errors, problems, float(np.max(check.peak_speed_ratio)),
                       float(np.max(check.peak_accel_ratio)), table)


@dataclass(frozen=True)
class TargetTable:
    """One target's table: its grid, the robot on that grid and the rounding."""

    target: str
    grid: Grid
    robot: Robot
    rounded: Rounded

    @property
    def table(self) -> FrameTable:
        """The target's frame table (steps of its grid)."""
        return self.rounded.table

    def manifest(self) -> dict[str, Any]:
        """The target's grid, quantisation error and quantised check, for the manifest."""
        g, r = self.grid, self.rounded
        return {"grid": {"offset_us": round(g.offset_us, 9), "step_us": round(g.step_us, 9),
                         "steps": g.steps, "unit": g.unit, "unit_offset": g.unit_offset},
                "quantisation": error_rows(r.errors),
                "foot_worst_mm": round(max(e.foot_worst_mm for e in r.errors), 6),
                "peak_speed_fraction": _rounded(r.peak_speed_fraction),
                "peak_accel_fraction": _rounded(r.peak_accel_fraction)}


def _rounded(value: float | None) -> float | None:
    return None if value is None else round(value, 6)


def error_rows(errors: tuple[LegQuantisation, ...]) -> list[dict[str, Any]]:
    """Per-leg quantisation errors as manifest rows."""
    return [{"leg": e.leg, "joint_worst_deg": round(e.joint_worst_deg, 6),
             "joint_mean_deg": round(e.joint_mean_deg, 6),
             "foot_worst_mm": round(e.foot_worst_mm, 6),
             "foot_mean_mm": round(e.foot_mean_mm, 6)} for e in errors]


def merge_errors(parts: list[tuple[tuple[LegQuantisation, ...], int]]
                 ) -> tuple[LegQuantisation, ...]:
    """Per-leg errors over several runs of frames: worst of worsts, frame-weighted means.

    ``parts``: each run's errors and its frame count.
    """
    total = sum(n for _, n in parts)
    out = []
    for i, first in enumerate(parts[0][0]):
        rows = [(errs[i], n) for errs, n in parts]
        out.append(LegQuantisation(first.leg, max(e.joint_worst_deg for e, _ in rows),
                            sum(e.joint_mean_deg * n for e, n in rows) / total,
                            max(e.foot_worst_mm for e, _ in rows),
                            sum(e.foot_mean_mm * n for e, n in rows) / total))
    return tuple(out)
