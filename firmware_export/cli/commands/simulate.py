"""``hexaplan simulate``: physics check of the exported frames in MuJoCo."""

from __future__ import annotations

import argparse

from firmware_export.cli import library_commands
from firmware_export.cli.common import (
    is_library,
    library_report,
    plan_spec,
    progress_report,
    said,
    wants_progress,
)

__all__ = ["run"]


def run(args: argparse.Namespace) -> int:
    """Run ``hexaplan simulate``; returns the exit code."""
    if is_library(args):
        return said(library_commands.cmd_simulate(args, library_report(args)))
    from firmware_export.cli.simulate_command import run_simulation
    from firmware_export.export import export_walk

    plan = plan_spec(args.spec, wants_progress(args), args.nearest_reachable)
    report = progress_report(wants_progress(args))
    export = export_walk(plan, ("pic18",), args.rounding,
                         allow_quantisation=args.rounding != "limits", progress=report)
    return said(run_simulation(args, export.plan, export.manifest,
                                export.files["frames.bin"], export.plan.walk.spec.name, report))
