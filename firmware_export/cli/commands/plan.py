"""``hexaplan plan``: plan a gait: IK, timing, checks -> trajectory.csv."""

from __future__ import annotations

import argparse

from firmware_export.cli import library_commands, report
from firmware_export.cli.common import (
    is_library,
    library_report,
    plan_spec,
    print_lines,
    said,
    wants_progress,
)

__all__ = ["run"]


def run(args: argparse.Namespace) -> int:
    """Run ``hexaplan plan``; returns the exit code."""
    if is_library(args):
        return said(library_commands.cmd_plan(args, library_report(args)))
    from gaits.infra.output_folder import write_files
    from planner.plan_files import walk_plan_files

    plan = plan_spec(args.spec, wants_progress(args), args.nearest_reachable)
    written = write_files(args.output, walk_plan_files(plan))
    print_lines(report.plan_lines(plan))
    print("  wrote " + ", ".join(str(p) for p in written))
    return 0
