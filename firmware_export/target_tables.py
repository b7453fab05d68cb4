"""Each export target's own frame table: the planned angles rounded to its controller's grid.

The ``pic18`` table (the servo section's grid) is the export's primary one (``frames.bin``,
``frames.csv``, the manifest's pulse model); every other requested target gets its frames
rounded again from the planned angles to its own grid, with the same rounding mode
(``limits`` keeps every servo limit on that grid too), is checked against the limits, and
reports its own quantisation error and memory.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from firmware_export.errors import QuantisedLimitError
from firmware_export.render import error_rows
from firmware_export.rounding.quantise import LegError, Quantised
from firmware_export.table import FrameTable
from firmware_export.targets.controllers import Grid, check_controller, target_grid, target_robot
from planner.checks.servo_limits import CheckReport
from planner.model.robot import Robot

__all__ = ["TargetTable", "Rounded", "target_tables", "OWN_GRID", "merge_errors"]

#: Targets rounded to their own grid (``pic18`` and the player use the primary table).
OWN_GRID = ("pca9685", "arduino", "ssc32", "maestro")


@dataclass(frozen=True)
class Rounded:
    """A plan rounded on one grid: per-leg errors, limit findings, peaks and the table."""

    errors: tuple[LegError, ...]
    problems: tuple[str, ...]
    peak_speed_fraction: float
    peak_accel_fraction: float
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
                "peak_speed_fraction": round(r.peak_speed_fraction, 6),
                "peak_accel_fraction": round(r.peak_accel_fraction, 6)}


Rounder = Callable[[Robot], Rounded]


def target_tables(robot: Robot, targets: tuple[str, ...], round_on: Rounder, title: str,
                  allow: bool) -> dict[str, TargetTable]:
    """The table of every requested target with its own grid.

    ``round_on(robot_on_grid)`` rounds the plan on that robot (a :class:`Rounded`); a
    limit finding is an error naming the target.

    Raises:
        ControllerError: the target's controller cannot drive the robot.
        QuantisedLimitError: its rounded frames break a servo limit.
        RoundingInfeasibleError: ``limits`` found no rounding on its grid.
    """
    out: dict[str, TargetTable] = {}
    for target in targets:
        if target not in OWN_GRID:
            continue
        check_controller(robot, target)
        grid = target_grid(robot, target)
        on_grid = target_robot(robot, grid)
        rounded = round_on(on_grid)
        if rounded.problems:
            beyond = " beyond the quantisation allowance" if allow else ""
            raise QuantisedLimitError(
                f"{title}: {target} frames rounded to its {grid.step_us:g} µs grid break "
                f"{rounded.problems[0]}{beyond}")
        out[target] = TargetTable(target, grid, on_grid, rounded)
    return out


def merge_errors(parts: list[tuple[tuple[LegError, ...], int]]) -> tuple[LegError, ...]:
    """Per-leg errors over several runs of frames: worst of worsts, frame-weighted means.

    ``parts``: each run's errors and its frame count.
    """
    total = sum(n for _, n in parts)
    out = []
    for i, first in enumerate(parts[0][0]):
        rows = [(errs[i], n) for errs, n in parts]
        out.append(LegError(first.leg, max(e.joint_worst_deg for e, _ in rows),
                            sum(e.joint_mean_deg * n for e, n in rows) / total,
                            max(e.foot_worst_mm for e, _ in rows),
                            sum(e.foot_mean_mm * n for e, n in rows) / total))
    return tuple(out)
