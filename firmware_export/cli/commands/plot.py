"""``hexaplan plot``: plots of a plan: angles, speeds, feet, stability, torque, GIF."""

from __future__ import annotations

import argparse

from firmware_export.cli import library_commands
from firmware_export.cli.common import is_library, library_report, plan_spec, said
from gaits.infra.errors import HexaplanError

__all__ = ["run"]


def run(args: argparse.Namespace) -> int:
    """Run ``hexaplan plot``; returns the exit code."""
    if is_library(args):
        return said(library_commands.cmd_plot(args, library_report(args)))
    from gaits.infra.output_folder import write_files
    from planner.visual import plots

    plan = plan_spec(args.spec, args.progress, args.nearest_reachable)
    files = {
        "joint_angles.png": plots.joint_angles_png(plan),
        "joint_speed.png": plots.joint_speed_png(plan),
        "foot_paths.png": plots.foot_paths_png(plan),
        "stability.png": plots.stability_png(plan),
        "torque.png": plots.torque_png(plan),
    }
    if args.gif_frames > plan.frames.times_s.shape[0]:
        raise HexaplanError(f"--gif-frames: got {args.gif_frames}; expected at most the plan's "
                            f"{plan.frames.times_s.shape[0]} frames")
    if args.gif_frames > 0:
        files["walk.gif"] = plots.walk_gif(plan, args.gif_frames)
    written = write_files(args.output, files)
    print(f"{plan.walk.spec.name}: wrote " + ", ".join(str(p) for p in written))
    return 0
