"""What the ``hexaplan`` commands share: printing, progress, library detection, planning."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from firmware_export.cli import library_commands
from gaits.infra.errors import HexaplanError

if TYPE_CHECKING:
    from planner.plan import Plan

__all__ = ["print_lines", "said", "library_report", "is_library", "progress_report",
           "plan_spec"]


def print_lines(lines: list[str]) -> None:
    for line in lines:
        print(line)


def said(said: tuple[int, list[str]]) -> int:
    """Print a command's lines and return its exit code."""
    code, lines = said
    print_lines(lines)
    return code


def library_report(args: argparse.Namespace) -> Callable[[str], None]:
    """Progress of a library command: on stderr when asked, or on a terminal."""
    return progress_report(args.progress or sys.stderr.isatty())


def is_library(args: argparse.Namespace) -> bool:
    """Whether the command's input is a motion library (``--sequence`` needs one)."""
    if library_commands.is_library_file(args.spec):
        if getattr(args, "nearest_reachable", False):
            raise HexaplanError(f"--nearest-reachable: {args.spec} is a motion library, whose "
                                "moves and transitions must reach every target; expected it "
                                "without --nearest-reachable (or plan a move's gait spec)")
        return True
    for flag, value in (("--sequence", getattr(args, "sequence", None)),
                        ("--jobs", getattr(args, "jobs", None))):
        if value is not None:
            raise HexaplanError(f"{flag}: got {value!r} for {args.spec}, a gait spec; "
                                "expected a motion library (a file with moves)")
    return False


def progress_report(enabled: bool) -> Callable[[str], None]:
    def report(message: str) -> None:
        if enabled:
            print(f"hexaplan: {message}", file=sys.stderr, flush=True)
    return report


def plan_spec(spec: Path, progress: bool, nearest: bool = False) -> Plan:
    """Plan a gait spec (progress on stderr when asked, for long plans or on a tty)."""
    from planner.plan import plan_walk
    from planner.plan_files import is_long_plan
    from planner.walk import load_walk

    walk = load_walk(spec)
    parts = 1 + (walk.feet.start is not None) + (walk.feet.stop is not None)
    long_plan = is_long_plan(walk.spec.samples_per_cycle, parts, walk.spec.cycles)
    return plan_walk(walk, progress_report(progress or long_plan or sys.stderr.isatty()), nearest)
