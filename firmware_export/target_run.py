"""The targets of one export, run together: resolved, rounded, budgeted, rendered.

Shared by the export of a walk, of a motion library and of a sequence. Every step asks the
targets themselves (:class:`~firmware_export.targets.base.Target`); nothing here knows a
target by name.
"""

from __future__ import annotations

import io
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from firmware_export.codegen.comments import comment_text
from firmware_export.codegen.segment_table import segments_csv
from firmware_export.errors import QuantisedLimitError
from firmware_export.memory import TargetMemory, require_fit
from firmware_export.target_tables import Rounded, TargetTable
from firmware_export.targets import controller_configs, get_target
from firmware_export.targets.base import (
    Grid,
    PlannedFrames,
    Target,
    TargetJob,
    robot_on_grid,
)
from gaits.infra.errors import HexaplanError, option

if TYPE_CHECKING:
    from pydantic import BaseModel

    from firmware_export.table import FrameTable
    from planner.model.robot import Robot
    from planner.plan import Plan

__all__ = ["TargetRun", "resolve_targets", "on_target_grid", "frames_csv", "target_csv"]


def frames_csv(table: FrameTable, period_s: float) -> str:
    """The table as CSV: frame, t_s (its index times the period) and one step per servo."""
    buf = io.StringIO()
    buf.write(",".join(["frame", "t_s"] + [f"{lab}_step" for lab in table.labels]) + "\n")
    for k in range(table.frames):
        buf.write(f"{k},{k * period_s:.3f}," + ",".join(str(int(v)) for v in table.steps[k])
                  + "\n")
    return buf.getvalue()


def target_csv(table: FrameTable, grid: Grid, period_s: float) -> str:
    """A target's own values as CSV: frame, t_s and ``<leg>_<joint>_<unit>`` per servo."""
    buf = io.StringIO()
    buf.write(",".join(["frame", "t_s"] + [f"{lab}_{grid.unit}" for lab in table.labels])
              + "\n")
    vals = np.asarray(table.steps, dtype=np.int64) + grid.unit_offset
    for k in range(table.frames):
        buf.write(f"{k},{k * period_s:.3f}," + ",".join(str(int(v)) for v in vals[k]) + "\n")
    return buf.getvalue()


def resolve_targets(names: Sequence[str], robot: Robot, what: str | None = None,
                    compress: bool = True) -> TargetRun:
    """The targets called ``names`` with their validated robot file sections.

    ``compress``: players may keep their tables compressed (False: ``--no-compress``).

    ``what`` (``a library``, ``a sequence``): the export is not of one walk, so a target
    that plays one walk is refused.

    Raises:
        UnknownTargetError: a name no target has.
        SpecError: a ``controllers`` section that is not valid.
        HexaplanError: a target that needs one walk, for a library or a sequence.
    """
    targets = tuple(get_target(n) for n in names)
    sections: dict[str, str] = {}
    for target in targets:
        section = target.manifest_section
        if section is not None and sections.setdefault(section, target.name) != target.name:
            raise HexaplanError(f"{option('targets')}: got {sections[section]!r} and "
                                f"{target.name!r}: both describe the manifest's {section!r} "
                                "section; expected one of them an export (export the other "
                                "to its own folder)")
        if what is not None and target.needs_walk is not None:
            raise HexaplanError(f"{option('targets')}: got {target.name!r} for {what}; "
                                f"{target.needs_walk}")
        if what is None and target.needs_segments is not None:
            raise HexaplanError(f"{option('targets')}: got {target.name!r} for one walk; "
                                f"{target.needs_segments}")
    return TargetRun(targets, controller_configs(robot), compress)


def on_target_grid(robot: Robot, target: str) -> Robot:
    """``robot`` with its servos on ``target``'s pulse grid.

    The robot itself for a target that plays the robot's own grid. Exported as this
    robot, the export's table is the one that target plays, rounded once.
    """
    run = resolve_targets((target,), robot)
    own = run.targets[0]
    if not own.own_grid:
        return robot
    return robot_on_grid(robot, own.grid(robot, own.config(run.configs)))


@dataclass(frozen=True)
class TargetRun:
    """The requested targets of one export (in the order asked) and their configs.

    ``compress``: players may keep their tables compressed (False: ``--no-compress``).
    """

    targets: tuple[Target, ...]
    configs: dict[str, BaseModel]
    compress: bool = True

    @property
    def names(self) -> tuple[str, ...]:
        """The targets' names, in the order asked."""
        return tuple(t.name for t in self.targets)

    def check_controllers(self, robot: Robot) -> None:
        """Every requested controller can drive ``robot`` (channels, pulses, pins, grid).

        Raises:
            ControllerError: naming the robot file's key, line and column.
        """
        for target in self.targets:
            target.check_servo_unit(robot)
            target.check_controller(robot, target.config(self.configs))

    def tables(self, robot: Robot, round_on: Callable[[Robot], Rounded], title: str,
               allow: bool, primary: Rounded | None = None) -> dict[str, TargetTable]:
        """Check every controller; round for every target with its own grid.

        ``round_on(robot_on_grid)`` rounds the export's frames on that robot; a target
        whose grid is ``robot``'s own takes ``primary`` (the frames rounded on ``robot``),
        when given, instead of rounding them again.

        Raises:
            ControllerError: a controller that cannot drive the robot.
            QuantisedLimitError: a target's rounded frames break a servo limit.
            RoundingInfeasibleError: ``limits`` found no rounding on a target's grid.
        """
        self.check_controllers(robot)
        out: dict[str, TargetTable] = {}
        for target in self.targets:
            config = target.config(self.configs)
            if not target.own_grid:
                continue
            grid = target.grid(robot, config)
            on_grid = robot_on_grid(robot, grid)
            own = all(a.servo == b.servo for a, b in zip(on_grid.joints, robot.joints,
                                                         strict=True))
            rounded = primary if primary is not None and own else round_on(on_grid)
            if rounded.problems:
                beyond = " beyond the quantisation allowance" if allow else ""
                raise QuantisedLimitError(
                    f"{title}: {target.name} frames rounded to its {grid.step_us:g} µs grid "
                    f"break {rounded.problems[0]}{beyond}")
            out[target.name] = TargetTable(target.name, grid, on_grid, rounded)
        return out

    def jobs(self, table: FrameTable, tables: dict[str, TargetTable], robot: Robot,
             source: str, version: str, plan: Plan | None = None,
             planned: PlannedFrames | None = None) -> dict[str, TargetJob]:
        """What each target renders from: its own table, or the primary ``table``.

        ``planned``: the primary table's frames before rounding (for a target that writes
        the plan itself, ``ros2``).
        """
        out = {}
        for target in self.targets:
            config = target.config(self.configs)
            own = tables.get(target.name)
            grid = own.grid if own else target.grid(robot, config)
            out[target.name] = TargetJob(own.table if own else table, grid,
                                         own.robot if own else robot, config,
                                         comment_text(source), version,
                                         robot.frame_period_s, plan, planned, self.compress)
        return out

    def budgets(self, jobs: dict[str, TargetJob], reserve_bytes: int,
                frames: int) -> dict[str, TargetMemory]:
        """Each target's memory known before rendering; raises for a table that does not fit.

        Raises:
            FlashBudgetError: the first target (in the order asked) whose table does not fit.
        """
        out = {}
        for target in sorted(self.targets, key=lambda t: t.program):  # programs last
            mem = target.memory(jobs[target.name], None, reserve_bytes)
            if mem is not None:
                out[target.name] = mem
        require_fit(out.values(), frames)
        return out

    def render(self, table: FrameTable, jobs: dict[str, TargetJob],
               tables: dict[str, TargetTable]) -> dict[str, bytes]:
        """``frames.bin``, ``frames.csv`` and every target's files.

        The targets' files come in their order; then each own-grid table's values as
        ``<name>_<target>.csv``; then ``<name>.segments.csv`` when a streamed target has no
        room for the segment table; then the files of the firmware programs.
        """
        period = next(iter(jobs.values())).period_s if jobs else 0.0
        ordered = sorted(self.targets, key=lambda t: (t.order, t.name))
        files: dict[str, bytes] = {"frames.bin": table.data,
                                   "frames.csv": frames_csv(table, period).encode()}
        for target in ordered:
            if not target.program:
                files.update(target.render(jobs[target.name]))
        for name, t in tables.items():
            files[f"{table.name}_{name}.csv"] = target_csv(t.table, t.grid, period).encode()
        if table.segments and any(t.streamed for t in self.targets):
            files[f"{table.name}.segments.csv"] = segments_csv(table).encode()
        for target in ordered:
            if target.program:
                files.update(target.render(jobs[target.name]))
        return files

    def finish(self, jobs: dict[str, TargetJob], files: dict[str, bytes], reserve_bytes: int,
               memory: dict[str, TargetMemory], frames: int) -> dict[str, Any]:
        """Memory figures from the rendered files (into ``memory``); the targets' manifest keys.

        Raises:
            FlashBudgetError: a rendered program and its table do not fit.
        """
        extra: dict[str, Any] = {}
        for target in self.targets:
            mem = target.memory(jobs[target.name], files, reserve_bytes)
            if mem is not None:
                memory[target.name] = mem
            extra.update(target.manifest(jobs[target.name], files))
        require_fit(memory.values(), frames)
        return extra
