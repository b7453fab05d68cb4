"""Export a motion library: every segment once, with the segment table, for every target.

The table stores the segments back to back in the plan's order (holds, each move's
loop, start and stop, the pose blends, the transitions). ``limits`` rounding rounds each
loop around its own seam first, then every other segment between the already rounded
frames of its predecessor and successor, so every junction a firmware can take keeps the
servo limits in integer steps; where no such rounding exists, the moves (or poses) of the
segments that failed are timed again at 97 % of their share (down to half), the rest of
the library and its rounding kept, so the cost grows with what failed. The table's
``loop_start_frame``/``loop_end_frame`` mark no loop (the segment table tells what
loops); flash is checked per target with the segment table, and ``memory_per_segment``
gives each segment's bytes.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from firmware_export.codegen.segment_table import rows_from
from firmware_export.errors import QuantisedLimitError, RoundingInfeasibleError
from firmware_export.export import DEFAULT_FLASH_RESERVE, hexaplan_version
from firmware_export.manifest import quantisation_rows, sha256_hex, table_manifest
from firmware_export.rounding.library_rounding import (
    RoundCache,
    retime_failed,
    retimed,
    round_library,
)
from firmware_export.rounding.modes import SEQUENCE_ROUNDING
from firmware_export.rounding.quantise import Quantised, quantise
from firmware_export.routes import routes_for
from firmware_export.share_ladder import MIN_ACCEL_SHARE, REPLAN_FACTOR
from firmware_export.table import FrameTable, SegmentRow, frame_table
from firmware_export.target_run import TargetRun, resolve_targets
from firmware_export.target_tables import Rounded, TargetTable, merge_errors
from firmware_export.targets.base import PlannedFrames
from gaits.infra.disk_cache import DiskCache
from gaits.infra.errors import HexaplanError, option
from gaits.infra.output_folder import json_file
from gaits.library.library_file import LibrarySpec
from planner.checks.servo_limits import check_frames, quantisation_allowance
from planner.library.library_plan import LibraryPlan, only_segments, without_transitions
from planner.library.library_safety import played_safety, sequence_safety
from planner.library.segments import junction_checks
from planner.library.sequence import SequencePlan, sequence_plan
from planner.model.robot import Robot

__all__ = ["LibraryExport", "SequenceExport", "export_library", "export_sequence",
           "round_library", "MIN_ACCEL_SHARE", "REPLAN_FACTOR"]



class _UnsafeTransitions(HexaplanError):
    """Transitions whose rounded steps break a safety check (name -> reason)."""

    def __init__(self, reasons: dict[str, str]) -> None:
        self.reasons = reasons
        super().__init__(f"{len(reasons)} transitions break a safety check as rounded")


@dataclass(frozen=True)
class LibraryExport:
    """A library export ready to write.

    Attributes:
        files: file name -> bytes.
        table: the frame table with its segment table.
        manifest: the manifest as plain data.
        plan: the library plan exported (re-timed when rounding needed room).
        steps: segment name -> (n, 18) steps, robot-file order.
    """

    files: dict[str, bytes]
    table: FrameTable
    manifest: dict[str, Any]
    plan: LibraryPlan
    steps: dict[str, np.ndarray]


def export_library(plan: LibraryPlan, targets: tuple[str, ...] = ("pic18",),
                   rounding: str = "limits", flash_reserve_bytes: int = DEFAULT_FLASH_RESERVE,
                   source_label: str | None = None, allow_quantisation: bool = False,
                   progress: Callable[[str], None] | None = None,
                   jobs: int | None = None, disk: DiskCache | None = None,
                   compress: bool = True, segments: tuple[str, ...] | None = None
                   ) -> LibraryExport:
    """Quantise, check and render a library; re-time it when ``limits`` rounding needs it.

    ``compress``: players keep their tables compressed where that takes less flash.
    ``segments``: export only these (:func:`~planner.library.library_plan.only_segments`:
    each with its successors among them, less a transition left out as unsafe, which is
    listed as always); a re-timing still re-times the whole plan.

    ``disk`` keeps each segment's rounding on each grid across runs (and a re-timing's
    timings): the same files, to the byte, as without it.

    Raises:
        HexaplanError: an unknown target or rounding, or ``pic18-player`` (it plays one
            walk); RoundingInfeasibleError, QuantisedLimitError, FlashBudgetError as for a
            walk (naming the library file).
    """
    report = progress or (lambda _m: None)
    run = _resolve(targets, rounding, plan.robot, "a library", compress)
    lib = plan.paths.library
    cache: RoundCache = {}
    current = plan
    dropped: set[str] = set()                  # transitions left out as unsafe
    while True:
        try:
            cut = current if segments is None else only_segments(
                current, tuple(n for n in segments if n not in dropped))
            return _export(cut, run, rounding, flash_reserve_bytes, source_label,
                           allow_quantisation, plan.accel_share, jobs, cache, progress, disk)
        except RoundingInfeasibleError as err:
            current = retime_failed(current, err, report, progress, jobs, disk)
        except _UnsafeTransitions as unsafe:
            report(f"safety: {len(unsafe.reasons)} transitions as rounded break a check "
                   f"(first {next(iter(unsafe.reasons))}); exported without them, listed "
                   "in unplanned_pairs")
            current = without_transitions(current, unsafe.reasons)
            dropped |= set(unsafe.reasons)
        except HexaplanError as err:
            raise err.at(lib.source, lib.key_positions) from None


def _export(plan: LibraryPlan, run: TargetRun, rounding: str, reserve: int,
            source_label: str | None, allow: bool, first_share: float,
            jobs: int | None, cache: RoundCache | None = None,
            progress: Callable[[str], None] | None = None,
            disk: DiskCache | None = None) -> LibraryExport:
    robot = plan.robot
    lib = plan.paths.library
    names = list(plan.segments)
    segs = [plan.segments[n] for n in names]
    moves = tuple(dict.fromkeys([*plan.paths.poses, *plan.paths.moves]))
    rows = rows_from(names, [s.frames for s in segs], [s.kind for s in segs],
                     [s.source for s in segs], [s.target for s in segs],
                     [s.next for s in segs])
    total = sum(s.frames for s in segs)
    # the budgets depend on the frame count only: refuse before rounding
    commands = tuple(lib.commands.items())
    blank = frame_table(lib.name, np.zeros((total, 18), dtype=np.int64), robot, 0, total,
                        rows, moves, commands, lib.watchdog_s)
    run.budgets(run.jobs(blank, {}, robot, "", ""), reserve, total)
    def round_on(on_grid: Robot) -> tuple[Rounded, dict[str, Quantised]]:
        quantised = round_library(plan, rounding, on_grid, jobs,
                                  cache if on_grid is robot else None, progress, disk)
        as_played = {n: replace(s, angles_rad=quantised[n].angles_rad)
                     for n, s in plan.segments.items()}
        tol = quantisation_allowance(on_grid) if allow else {}
        bad = junction_checks(as_played, {}, on_grid, **tol)
        if not bad:      # the steps as played: every segment's clearance and torque
            unsafe = played_safety(plan, as_played, "" if on_grid is robot else
                                   f" to the {on_grid.joints[0].servo.step_us:g} us grid")
            if unsafe:
                raise _UnsafeTransitions(unsafe)
        steps = np.concatenate([quantised[n].steps for n in names])
        table = frame_table(lib.name, steps, on_grid, 0, total, rows, moves, commands,
                            lib.watchdog_s)
        errors = merge_errors([(quantised[n].errors, plan.segments[n].frames) for n in names])
        return Rounded(errors, tuple(bad), None, None, table), quantised

    rounded, quantised = round_on(robot)
    if rounded.problems:
        hint = "" if allow else f"; {option('rounding')} limits (the default) keeps the limits"
        raise QuantisedLimitError(f"{lib.name}: quantised ({rounding}) frames break servo "
                                  f"limits, first: {rounded.problems[0]}{hint}")
    table = rounded.table
    tables = run.tables(robot, lambda r: round_on(r)[0], lib.name, allow, rounded)
    planned = PlannedFrames(np.concatenate([plan.segments[n].angles_rad for n in names]),
                            np.concatenate([plan.segments[n].velocities_rad_s for n in names]))
    files, manifest = _rendered(lib, robot, table, tables, run, rounding, reserve,
                                source_label, min(plan.accel_share, *plan.start_shares.values()),
                                first_share, planned)
    manifest["acceleration_shares"] = plan.summary()["acceleration_shares"]
    manifest["quantisation"] = {n: {"foot_worst_mm": round(max(e.foot_worst_mm
                                                                for e in q.errors), 6),
                                    "joint_worst_deg": round(max(e.joint_worst_deg
                                                                 for e in q.errors), 6)}
                                for n, q in quantised.items()}
    manifest["quantised_check"] = {"allowance": allow, "junctions_checked": sum(
        len(s.next) for s in segs)}
    manifest["unplanned_pairs"] = [{"from": a, "to": b, "reason": why}
                                   for (a, b), why in plan.unplanned.items()]
    manifest["through_standing"] = [{"from": a, "to": b} for a, b in plan.through_standing]
    files["manifest.json"] = json_file(manifest)
    return LibraryExport(files, table, manifest, plan,
                         {n: np.asarray(quantised[n].steps) for n in names})


def export_sequence(seq: SequencePlan, targets: tuple[str, ...] = ("pic18",),
                    rounding: str = "limits", flash_reserve_bytes: int = DEFAULT_FLASH_RESERVE,
                    source_label: str | None = None, allow_quantisation: bool = False,
                    progress: Callable[[str], None] | None = None,
                    compress: bool = True) -> SequenceExport:
    """Export a sequence as one linear table whose segment table is the played chain.

    ``compress``: players keep their tables compressed where that takes less flash.

    ``limits`` rounding runs over the whole sequence at once; without a solution the
    library is timed again at 97 % of its share (down to half) and the sequence rebuilt.
    """
    report = progress or (lambda _m: None)
    run = _resolve(targets, rounding, seq.robot, "a sequence", compress)

    def attempt(plan: LibraryPlan) -> SequenceExport:
        played = seq if plan is seq.library else sequence_plan(plan, seq.name)
        return _export_sequence(played, run, rounding, flash_reserve_bytes, source_label,
                                allow_quantisation, seq.library.accel_share)

    return retimed(seq.library, attempt, report, progress)


@dataclass(frozen=True)
class SequenceExport:
    """A sequence export ready to write (``sequence``: the one exported, maybe re-timed)."""

    files: dict[str, bytes]
    table: FrameTable
    manifest: dict[str, Any]
    sequence: SequencePlan
    quantised: Quantised


def _export_sequence(seq: SequencePlan, run: TargetRun, rounding: str,
                     reserve: int, source_label: str | None, allow: bool,
                     first_share: float) -> SequenceExport:
    robot = seq.robot
    lib = seq.library.paths.library
    q = quantise(seq.angles_rad, robot, rounding)
    allowance = quantisation_allowance(robot) if allow else {}
    check = check_frames(q.angles_rad, robot, loop=None, pulses_us=q.pulses_us, **allowance)
    if not check.ok:
        raise QuantisedLimitError(f"{lib.name}/{seq.name}: quantised ({rounding}) frames "
                                  f"break {len(check.violations)} servo limits, first: "
                                  f"{check.first()}")
    sequence_safety(seq, q.angles_rad)
    kinds = {n: s.kind for n, s in seq.library.segments.items()}
    parts = seq.parts
    rows = tuple(SegmentRow(f"{n}@{i}", kinds[n], seq.library.segments[n].source,
                            seq.library.segments[n].target, a, k,
                            (i + 1,) if i + 1 < len(parts) else ())
                 for i, (n, a, k) in enumerate(parts))
    moves = tuple(dict.fromkeys([*seq.library.paths.poses, *seq.library.paths.moves]))
    n = int(q.steps.shape[0])
    name = f"{lib.name}_{seq.name}"
    table = frame_table(name, q.steps, robot, 0, n, rows, moves)

    def round_on(on_grid: Robot) -> Rounded:
        qt = quantise(seq.angles_rad, on_grid, rounding)
        tol = quantisation_allowance(on_grid) if allow else {}
        ct = check_frames(qt.angles_rad, on_grid, loop=None, pulses_us=qt.pulses_us, **tol)
        if ct.ok:
            sequence_safety(seq, qt.angles_rad)
        return Rounded.of(qt, ct, frame_table(name, qt.steps, on_grid, 0, n, rows, moves))

    tables = run.tables(robot, round_on, seq.title, allow)
    files, manifest = _rendered(lib, robot, table, tables, run, rounding, reserve,
                                source_label, seq.library.accel_share, first_share,
                                PlannedFrames(seq.angles_rad, seq.velocities_rad_s))
    manifest["sequence"] = seq.summary()
    manifest["quantisation"] = quantisation_rows(q)
    manifest["quantised_check"] = {
        "allowance": allow,
        "peak_speed_fraction": round(float(np.max(check.peak_speed_ratio)), 6),
        "peak_accel_fraction": round(float(np.max(check.peak_accel_ratio)), 6)}
    files["manifest.json"] = json_file(manifest)
    return SequenceExport(files, table, manifest, seq, q)


def _rendered(lib: LibrarySpec, robot: Robot, table: FrameTable,
              tables: dict[str, TargetTable], run: TargetRun, rounding: str,
              reserve: int, source_label: str | None, share: float,
              first_share: float, planned: PlannedFrames
              ) -> tuple[dict[str, bytes], dict[str, Any]]:
    """Every target's files and the manifest keys a library or sequence export shares."""
    version = hexaplan_version()
    source = source_label or (lib.source.name if lib.source else lib.name)
    jobs = run.jobs(table, tables, robot, source, version, None, planned)
    memory = run.budgets(jobs, reserve, table.frames)
    files = run.render(table, jobs, tables)
    extra = run.finish(jobs, files, reserve, memory, table.frames)
    manifest = table_manifest(robot, table, run.names, rounding, memory, version, files,
                              tables)
    manifest.update(extra)
    # the keys and command bytes of every protocol: the library's commands, with defaults
    manifest["commands"] = dict(routes_for(table.segments, table.name, dict(table.commands),
                                           None, False).commands)
    lib_bytes = lib.source.read_bytes() if lib.source and lib.source.is_file() else b""
    manifest["library"] = {"name": lib.name, "file": source, "sha256": sha256_hex(lib_bytes)}
    if lib.bank is not None:
        manifest["drive"] = lib.bank.manifest()
    manifest["acceleration_share"] = round(share, 6)
    manifest["replanned"] = None if share == first_share else {
        "from_acceleration_share": round(first_share, 6),
        "to_acceleration_share": round(share, 6),
        "reason": "no rounding to integer steps kept every servo limit at the first share"}
    return files, manifest


def _resolve(targets: tuple[str, ...], rounding: str, robot: Robot, what: str,
             compress: bool) -> TargetRun:
    run = resolve_targets(targets, robot, what, compress)
    if rounding not in SEQUENCE_ROUNDING:
        raise HexaplanError(f"{option('rounding')}: got {rounding!r}; expected one of "
                            f"{', '.join(SEQUENCE_ROUNDING)}")
    return run
