"""``hexaplan check``: any frames file, or an export folder, against the servo limits.

An export folder with a segment table and no single loop (a motion library) is checked
segment by segment and junction by junction, as a firmware may chain them. The lines to
print are returned (:mod:`firmware_export.cli.commands` prints them).
"""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING, Any

from firmware_export.cli.common import said
from gaits.infra.errors import HexaplanError

if TYPE_CHECKING:
    from planner.frames_io import FrameFile
    from planner.model.robot import Robot

__all__ = ["run", "check"]


def check(args: argparse.Namespace) -> tuple[int, list[str]]:
    """``hexaplan check``: the exit code (0 ok, 1 violations) and the lines to print."""
    from firmware_export.readback import read_export_segments
    from planner.checks.servo_limits import check_frames, quantisation_allowance
    from planner.frames_io import read_frames_csv
    from planner.model.robot import load_robot

    robot = load_robot(args.robot)
    loop = (args.loop[0], args.loop[1]) if args.loop else None
    allowance = quantisation_allowance(robot) if args.allow_quantisation else {}
    if args.frames.is_dir():
        frames, decoded = read_export_segments(args.frames, robot)
        if decoded.loop is None and decoded.segments and loop is None:
            return _check_segments(args, frames, decoded.segments, robot, allowance)
        loop = loop or decoded.loop
    else:
        frames = read_frames_csv(args.frames, robot, args.units)
    n = frames.angles_rad.shape[0]
    if loop is not None and not 0 <= loop[0] <= loop[1] < n:
        raise HexaplanError(f"--loop: got {loop[0]} {loop[1]}; expected 0 <= FIRST <= LAST < "
                            f"{n}, the frames of {args.frames}")
    report = check_frames(frames.angles_rad, robot, loop=loop, pulses_us=frames.pulses_us,
                          **allowance)
    if report.ok:
        extra = " (with the quantisation allowance)" if args.allow_quantisation else ""
        return 0, [f"{args.frames}: {report.frames} frames ({frames.unit}) within every "
                   f"servo's speed, acceleration, joint and pulse limits{extra}; peak speed "
                   f"{report.peak_speed_ratio.max() * 100:.1f} %, peak acceleration "
                   f"{report.peak_accel_ratio.max() * 100:.1f} % of the limits"]
    return 1, [f"{args.frames}: {len(report.violations)} violations in {report.frames} frames",
               report.table()]


def _check_segments(args: argparse.Namespace, frames: FrameFile,
                    segments: tuple[tuple[str, int, int, tuple[int, ...]], ...], robot: Robot,
                    allowance: dict[str, Any]) -> tuple[int, list[str]]:
    """``check`` of an export whose segment table says what follows what (a library)."""
    from planner.checks.servo_limits import check_segments

    found, junctions = check_segments(frames.angles_rad, segments, robot, frames.pulses_us,
                                      **allowance)
    if not found:
        return 0, [f"{args.frames}: {len(segments)} segments and {junctions} junctions "
                   f"({frames.angles_rad.shape[0]} frames) within every servo's speed, "
                   "acceleration, joint and pulse limits"]
    return 1, [f"{args.frames}: {len(found)} segments or junctions break a servo limit",
               *(f"  {line}" for line in found[:50])]


def run(args: argparse.Namespace) -> int:
    """Run ``hexaplan check``; returns the exit code."""
    return said(check(args))
