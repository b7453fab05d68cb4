"""What the ``hexaplan`` commands share: printing, progress, library detection, planning."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from firmware_export.cli import library_commands
from gaits.infra.errors import HexaplanError
from gaits.infra.progress import Progress

if TYPE_CHECKING:
    from planner.plan import Plan

__all__ = ["print_lines", "said", "library_report", "is_library", "progress_report",
           "wants_progress", "plan_spec"]


def print_lines(lines: list[str]) -> None:
    """Print a command's lines, every option named in them shown as its flag."""
    from firmware_export.cli.flags import as_flags

    for line in lines:
        print(as_flags(line))


def said(said: tuple[int, list[str]]) -> int:
    """Print a command's lines and return its exit code."""
    code, lines = said
    print_lines(lines)
    return code


def wants_progress(args: argparse.Namespace) -> bool:
    """Progress on stderr: with ``--progress``, none with ``--quiet``, else on a terminal."""
    if getattr(args, "quiet", False):
        return False
    return bool(getattr(args, "progress", False)) or sys.stderr.isatty()


def library_report(args: argparse.Namespace) -> Progress:
    """Progress of a library command (:func:`wants_progress`)."""
    return progress_report(wants_progress(args))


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


def progress_report(enabled: bool) -> Progress:
    """Stage lines and counts on stderr when ``enabled`` (:mod:`gaits.infra.progress`)."""
    return Progress(enabled)


def plan_spec(spec: Path, progress: bool, nearest: bool = False) -> Plan:
    """Plan a gait spec (progress on stderr when ``progress``)."""
    from planner.plan import plan_walk
    from planner.walk import load_walk

    return plan_walk(load_walk(spec), progress_report(progress), nearest)
