"""``hexaplan export``: plan a gait and export firmware frame arrays."""

from __future__ import annotations

import argparse

from firmware_export.cli import library_commands, report
from firmware_export.cli.common import (
    is_library,
    library_report,
    print_lines,
    progress_report,
    said,
    wants_progress,
)

__all__ = ["run"]


def run(args: argparse.Namespace) -> int:
    """Run ``hexaplan export``; returns the exit code."""
    if is_library(args):
        return said(library_commands.cmd_export(args, library_report(args)))
    from firmware_export.export import check_targets, export_walk
    from gaits.infra.output_folder import write_files
    from planner.plan import plan_walk
    from planner.walk import load_walk

    walk = load_walk(args.spec)
    targets = tuple(dict.fromkeys(args.target or ["pic18"]))
    check_targets(walk, targets)             # before planning: a refusal costs nothing
    plan = plan_walk(walk, progress_report(wants_progress(args)), args.nearest_reachable)
    export = export_walk(plan, targets, args.rounding, args.flash_reserve_bytes,
                         spec_label=str(args.spec), allow_quantisation=args.allow_quantisation,
                         progress=progress_report(wants_progress(args)))
    written = write_files(args.output, export.files)
    m = export.manifest
    print(f"{plan.walk.spec.name}: {m['frames']} frames x {m['channels']} servos, loop frames "
          f"{m['loop_start_frame']}-{m['loop_end_frame']}, rounding {m['rounding']}, "
          f"checksum {m['checksum']['value']}")
    print_lines(report.rounding_lines(m))
    for target, mem in m["memory"].items():
        if mem["budget_bytes"] is None:
            print(f"  {target}: {mem['table_bytes']} bytes, {mem['storage']} (no on-device "
                  f"table)")
            continue
        share = mem["table_bytes"] / mem["capacity_bytes"] * 100
        print(f"  {target}: table {mem['table_bytes']} of {mem['capacity_bytes']} bytes of "
              f"{mem['part']} {mem['storage']} ({share:.1f} %; budget {mem['budget_bytes']} "
              f"bytes with {mem['reserve_bytes']} kept for the firmware, room for "
              f"{mem['frames_that_fit']} frames)")
    print_lines(report.target_lines(m))
    print_lines(report.deviation_lines(m["plan_deviations"], "manifest.json plan_deviations:"))
    for e in m["rounding_comparison"][m["rounding"]]:
        print(f"  {e['leg']}: joint error worst {e['joint_worst_deg']:.4f} deg (mean "
              f"{e['joint_mean_deg']:.4f}), foot error worst {e['foot_worst_mm']:.3f} mm "
              f"(mean {e['foot_mean_mm']:.3f}), peak speed "
              f"{e['peak_speed_fraction'] * 100:.1f} %, acceleration "
              f"{e['peak_accel_fraction'] * 100:.1f} % of the limits")
    print(f"  wrote {len(written)} files to {args.output}: "
          + ", ".join(p.name for p in written))
    return 0
