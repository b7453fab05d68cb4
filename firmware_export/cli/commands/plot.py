"""``hexaplan plot``: plots of a plan: angles, speeds, feet, stability, torque, GIF."""

from __future__ import annotations

import argparse

from firmware_export.cli import library_commands
from firmware_export.cli.common import is_library, library_report, plan_spec, said, wants_progress

__all__ = ["run"]


def run(args: argparse.Namespace) -> int:
    """Run ``hexaplan plot``; returns the exit code."""
    if is_library(args):
        return said(library_commands.cmd_plot(args, library_report(args)))
    from gaits.infra.output_folder import write_files
    from planner.visual import plots

    plan = plan_spec(args.spec, wants_progress(args), args.nearest_reachable)
    files = plots.walk_plot_files(plan, args.gif_frames)
    written = write_files(args.output, files)
    print(f"{plan.walk.spec.name}: wrote " + ", ".join(str(p) for p in written))
    return 0
