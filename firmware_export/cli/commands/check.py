"""``hexaplan check``: any frames file, or an export folder, against the servo limits.

An export folder with a segment table and no single loop (a motion library) is checked
segment by segment and junction by junction, as a firmware may chain them. The lines to
print are returned (:mod:`firmware_export.cli.commands` prints them).
"""

from __future__ import annotations

import argparse
from typing import Any

from firmware_export.cli.common import said
from gaits.infra.errors import HexaplanError

__all__ = ["run", "check"]


def check(args: argparse.Namespace) -> tuple[int, list[str]]:
    """``hexaplan check``: the exit code (0 ok, 1 violations) and the lines to print."""
    from firmware_export.frame_limits import frame_findings
    from firmware_export.verified_export import read_export_segments
    from planner.checks.servo_limits import quantisation_allowance
    from planner.frames_io import read_frames_csv
    from planner.model.robot import load_robot

    robot = load_robot(args.robot)
    loop = (args.loop[0], args.loop[1]) if args.loop else None
    allowance = quantisation_allowance(robot) if args.allow_quantisation else {}
    segments: tuple[tuple[str, int, int, tuple[int, ...]], ...] = ()
    if args.frames.is_dir():
        frames, decoded = read_export_segments(args.frames, robot)
        if decoded.loop is None and loop is None:
            segments = decoded.segments
        loop = loop or decoded.loop
    else:
        frames = read_frames_csv(args.frames, robot, args.units)
    n = frames.angles_rad.shape[0]
    if loop is not None and not 0 <= loop[0] <= loop[1] < n:
        raise HexaplanError(f"--loop: got {loop[0]} {loop[1]}; expected 0 <= FIRST <= LAST < "
                            f"{n}, the frames of {args.frames}")
    found = frame_findings(frames.angles_rad, robot, frames.pulses_us, segments, loop,
                           **allowance)
    return _verdict(args, found, frames.unit, n, len(segments))


def _verdict(args: argparse.Namespace, found: Any, unit: str, n: int, segments: int
             ) -> tuple[int, list[str]]:
    """The exit code and the lines that say what the check found."""
    extra = " (with the quantisation allowance)" if args.allow_quantisation else ""
    if found.ok and segments:
        packed = _compressed(args.frames)
        said = (f"; {', '.join(packed)}: each compressed table decoded to these frames"
                if packed else "")
        return 0, [f"{args.frames}: {segments} segments and {found.junctions} junctions "
                   f"({n} frames) within every servo's speed, acceleration, joint and pulse "
                   f"limits and the robot's clearances{extra}{said}"]
    if found.ok and found.report is not None:
        report = found.report
        return 0, [f"{args.frames}: {report.frames} frames ({unit}) within every "
                   f"servo's speed, acceleration, joint and pulse limits and the robot's "
                   f"clearances{extra}; peak speed {report.peak_speed_ratio.max() * 100:.1f} "
                   f"%, peak acceleration {report.peak_accel_ratio.max() * 100:.1f} % of the "
                   "limits"]
    if segments:
        return 1, [f"{args.frames}: {len(found.lines)} segments, junctions or clearances "
                   "break a limit", *(f"  {line}" for line in found.lines[:50])]
    checked = found.report
    head = [f"{args.frames}: {len(checked.violations) if checked else 0} violations in {n} "
            "frames"]
    table = [checked.table()] if checked is not None and not checked.ok else []
    clearance = [f"  {line}" for line in found.lines if line.startswith("clearance")]
    return 1, head + table + clearance


def _compressed(folder: Any) -> list[str]:
    """The compressed tables a verified export folder's manifest lists (each decoded)."""
    import json

    if not folder.is_dir():
        return []
    files = json.loads((folder / "manifest.json").read_text()).get("files") or {}
    return sorted(name for name in files if name.endswith(".hxz"))


def run(args: argparse.Namespace) -> int:
    """Run ``hexaplan check``; returns the exit code."""
    return said(check(args))
