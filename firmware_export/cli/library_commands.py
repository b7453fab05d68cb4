"""The ``hexaplan`` commands on a motion library (or one of its sequences).

``plan``, ``export``, ``plot`` and ``simulate`` hand a file whose YAML has ``moves`` here;
``--sequence NAME`` plans that sequence as one continuous walk. Each returns its exit code
and the lines to print (:mod:`firmware_export.cli.commands` prints them).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from gaits.infra.errors import HexaplanError

if TYPE_CHECKING:
    from gaits.infra.disk_cache import DiskCache
    from planner.library.library_plan import LibraryPlan
    from planner.library.sequence import SequencePlan

Progress = Callable[[str], None]
#: A command's exit code and the lines it prints.
Said = tuple[int, list[str]]

__all__ = ["is_library_file", "library_plan", "cmd_validate", "cmd_plan", "cmd_export",
           "cmd_plot", "library_lines", "sequence_of", "bank_lines"]


def is_library_file(path: Path) -> bool:
    """Whether ``path`` is a motion library (its YAML has ``moves`` or ``drive``).

    Raises:
        SpecError: an unreadable file.
    """
    from gaits.infra.yaml_source import read_yaml

    data = read_yaml(path).data
    return isinstance(data, dict) and ("moves" in data or "drive" in data)


def cache_of(args: argparse.Namespace) -> DiskCache | None:
    """The planning cache in the user's cache folder, or none with ``--no-cache``."""
    from gaits.infra.disk_cache import DiskCache

    return None if getattr(args, "no_cache", False) else DiskCache()


def library_plan(path: Path, report: Progress, jobs: int | None = None,
                 sequence: str | None = None, cache: DiskCache | None = None) -> LibraryPlan:
    """Load, lay out, IK and time a library (``report`` gets a line per stage).

    ``sequence``, when given, must be one of the library's sequences: checked before any
    planning. ``cache``: what an earlier run planned from the same content is taken from
    it (:mod:`gaits.infra.disk_cache`).
    """
    from gaits.infra.parallel import default_jobs
    from gaits.library.library_file import load_library
    from planner.library.library_paths import MANY_TRANSITIONS, library_paths, planning_estimate_s
    from planner.library.library_plan import time_library
    from planner.library.sequence import require_sequence

    lib = load_library(path)
    if sequence is not None:
        require_sequence(lib, sequence)
    if len(lib.pairs) > MANY_TRANSITIONS:
        workers = jobs or default_jobs()
        print(f"hexaplan: {path}: {len(lib.pairs)} transitions to plan, about "
              f"{planning_estimate_s(lib, workers) / 60:.1f} min on {workers} worker(s) "
              "(list fewer pairs under transitions.pairs to plan less)", file=sys.stderr,
              flush=True)
    return time_library(library_paths(lib, report, jobs=jobs, cache=cache), progress=report,
                        jobs=jobs, cache=cache)


def sequence_of(args: argparse.Namespace, report: Progress) -> SequencePlan:
    from planner.library.sequence import sequence_plan

    return sequence_plan(library_plan(args.spec, report, args.jobs, args.sequence,
                                      cache_of(args)), args.sequence)


def library_lines(plan: LibraryPlan) -> list[str]:
    """A library plan's figures: segments, frames, transitions and unplanned pairs."""
    s = plan.summary()
    segs = s["segments"]
    trans = [g for g in segs if g["kind"] == "transition"]
    out = [f"{s['library']}: {len(segs)} segments, {s['frame_count']} frames of "
           f"{s['frame_period_s'] * 1000:g} ms ({len(trans)} transitions, acceleration share "
           f"{s['acceleration_share']:g})"]
    for g in trans:
        out.append(f"  {g['name']}: {g['frames']} frames ({g['duration_s']:g} s), blend "
                   f"{g['blend_cycles']:.3f} cycles, body speed >= "
                   f"{g['min_body_speed_mm_s']:.2f} mm/s, margin >= "
                   f"{g['min_stability_margin_mm']:.2f} mm")
    for u in s["unplanned_pairs"]:
        out.append(f"  not planned: {u['from']} -> {u['to']}: {u['reason']}")
    for u in s["through_standing"]:
        out.append(f"  through standing: {u['from']} -> {u['to']} (stop, then start)")
    return out


def cmd_validate(args: argparse.Namespace) -> Said:
    from firmware_export.targets import check_configured_controllers
    from gaits.infra.parallel import default_jobs
    from gaits.library.library_file import load_library
    from planner.library.drive_bank import with_bank
    from planner.library.library_paths import library_robot, planning_estimate_s
    from planner.library.move_paths import move_paths

    lib = load_library(args.spec)
    robot = library_robot(lib)        # the robot file, and its controllers' sections
    check_configured_controllers(robot)
    lib = with_bank(lib, robot)       # a drive section's moves and transitions
    move_paths(lib, robot, lambda _m: None)   # every move stable and reachable
    workers = args.jobs or default_jobs()
    out = [f"{args.spec}: valid motion library '{lib.name}': {len(lib.moves)} walking moves "
           f"({', '.join(lib.moves)}), poses {', '.join(lib.poses)}",
           f"  {len(lib.pairs)} transition pairs (blend {lib.blend_cycles:g} to "
           f"{lib.max_blend_cycles:g} cycles), through standing "
           f"{'allowed' if lib.through_standing else 'not allowed'}; planning them takes "
           f"about {planning_estimate_s(lib, workers):.1f} s on {workers} worker(s)"]
    if lib.bank is not None:
        out += bank_lines(lib.bank, lib, robot)
    for name, steps in lib.sequences.items():
        out.append(f"  sequence {name}: " + ", ".join(
            f"{s.move} x{s.cycles}" if s.cycles else f"{s.move} {s.hold_s:g} s" for s in steps))
    return 0, out


def bank_lines(bank: Any, lib: Any, robot: Any) -> list[str]:
    """What a drive bank is: its moves and speeds, its transitions, and its flash, about.

    The flash is estimated from each move's cycle (a start and a stop of about 1.9 cycles
    each, and the loop) and 1.55 cycles a transition, as planned on a 4-heading bank,
    at the bytes a frame the players' compressed tables took on the example library
    (``hexaplan bench compression``); the export gives the real figures.
    """
    from planner.library.drive_bank import bank_pairs

    s = bank.spec
    walks = [m for m in bank.moves if m.heading_deg is not None]
    spins = [m for m in bank.moves if m.heading_deg is None]
    out = [f"  drive bank: {len(walks)} walks ({s.headings} headings every {s.step_deg} deg "
           f"x speeds {', '.join(f'{f:g}' for f in s.speeds)} of the envelope's) and "
           f"{len(spins)} turns on the spot; {len(bank_pairs(s))} transitions between "
           "neighbours"]
    for level, f in enumerate(s.speeds, 1):
        row = [m for m in walks if m.level == level]
        out.append(f"    speed {level} ({f:g}): " + ", ".join(
            f"{m.heading_deg} deg {m.speed_mm_s:.1f} mm/s" for m in row))
    for m in spins:
        out.append(f"    {m.name}: {m.yaw_deg_s:+.1f} deg/s")
    out.append(f"    continuous mode (a streamed controller): walks up to {s.top_walk:g} of the "
               "envelope's speed at any heading" + (f", turns up to {s.top_turn:g} of its turn"
                                                    if s.top_turn else ""))
    period = robot.frame_period_s
    frames = 0.0
    cycles = {name: spec.cycle_time_s for name, spec in lib.moves.items()}
    for m in bank.moves:
        frames += 4.8 * (cycles[m.name] or 1.0) / period
    mean = sum(cycles[m.name] or 1.0 for m in bank.moves) / len(bank.moves)
    frames += 1.55 * len(bank_pairs(s)) * mean / period
    figures = {"pic18-player": (4.7, 65536 - 2048), "avr-player": (7.9, 253952 - 4096),
               "pca9685-player": (4.8, 32256 - 3072)}
    out.append(f"    about {frames:,.0f} frames; compressed about " + ", ".join(
        f"{frames * b / 1000:.0f} KB for {t} ({'fits' if frames * b <= room else 'over'} "
        f"its {room / 1000:.0f} KB)" for t, (b, room) in figures.items()))
    return out


def cmd_plan(args: argparse.Namespace, report: Progress) -> Said:
    from gaits.infra.output_folder import write_files
    from planner.plan_files import library_plan_files, sequence_plan_files

    if args.sequence:
        seq = sequence_of(args, report)
        n = seq.angles_rad.shape[0]
        written = write_files(args.output, sequence_plan_files(seq))
        x, y, h = seq.planned_travel()
        out = [f"{seq.title}: {n} frames ({n * seq.period_s:g} s) in {len(seq.parts)} "
               f"segments; planned travel x {x:.1f} mm, y {y:.1f} mm, heading {h:.2f} deg"]
    else:
        plan = library_plan(args.spec, report, args.jobs, cache=cache_of(args))
        written = write_files(args.output, library_plan_files(plan))
        out = library_lines(plan)
    return 0, [*out, "  wrote " + ", ".join(str(p) for p in written)]


def cmd_export(args: argparse.Namespace, report: Progress) -> Said:
    from firmware_export.cli.report import target_lines
    from firmware_export.library_export import export_library, export_sequence
    from gaits.infra.output_folder import write_files

    targets = tuple(dict.fromkeys(args.target or ["pic18"]))
    kwargs = {"rounding": args.rounding, "flash_reserve_bytes": args.flash_reserve_bytes,
              "source_label": str(args.spec), "allow_quantisation": args.allow_quantisation,
              "progress": report, "compress": not args.no_compress}
    out: list[str] = []
    if args.sequence:
        export = export_sequence(sequence_of(args, report), targets, **kwargs)
        title = export.sequence.title
    else:
        cache = cache_of(args)
        lib_export = export_library(library_plan(args.spec, report, args.jobs, cache=cache),
                                    targets, **kwargs, jobs=args.jobs, disk=cache)
        out += library_lines(lib_export.plan)
        export = lib_export  # type: ignore[assignment]
        title = lib_export.plan.paths.library.name
    written = write_files(args.output, export.files)
    m = export.manifest
    out.append(f"{title}: {m['frames']} frames x {m['channels']} servos in "
               f"{len(m['segments'])} segments, rounding {m['rounding']}, checksum "
               f"{m['checksum']['value']}")
    for target, mem in m["memory"].items():
        if mem["budget_bytes"] is None:
            out.append(f"  {target}: {mem['table_bytes']} bytes streamed from the host")
        else:
            out.append(f"  {target}: {mem['table_bytes']} of {mem['budget_bytes']} bytes of "
                       f"{mem['part']} {mem['storage']} ({mem['reserve_bytes']} kept for the "
                       "firmware)")
    out += target_lines(m)
    out.append(f"  wrote {len(written)} files to {args.output}: "
               + ", ".join(p.name for p in written))
    return 0, out


def cmd_plot(args: argparse.Namespace, report: Progress) -> Said:
    from gaits.infra.output_folder import write_files
    from planner.visual import plots

    if not args.sequence:
        raise HexaplanError(f"{args.spec}: a motion library; expected --sequence NAME to plot "
                            "one of its sequences")
    seq = sequence_of(args, report)
    written = write_files(args.output, plots.sequence_plot_files(seq))
    return 0, [f"{seq.title}: wrote " + ", ".join(str(p) for p in written)]
