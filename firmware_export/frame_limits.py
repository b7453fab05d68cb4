"""Every frame of an export against its robot: servo limits and leg clearance, as played.

What ``check`` reports of an export folder (or any frames file) and what ``play``
requires before its first byte: the servo limits (speed, acceleration, joint limits and
pulse range; :mod:`planner.checks.servo_limits`) and the checks of
:data:`~planner.checks.safety.SAFETY_CHECKS` that frames without contacts have what they
need for (leg and body clearance; :mod:`planner.checks.clearance`). A table with segments
(a library) is checked segment by segment and junction by junction, as a firmware may
chain them; a walk around its loop.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from gaits.infra.errors import HexaplanError
from planner.checks.check import CheckError, Motion
from planner.checks.safety import check_safety
from planner.checks.servo_limits import CheckReport, check_frames, check_segments
from planner.model.robot import Robot

__all__ = ["FrameFindings", "frame_findings"]

Array = npt.NDArray[np.float64]
Row = tuple[str, int, int, tuple[int, ...]]


@dataclass(frozen=True)
class FrameFindings:
    """What :func:`frame_findings` found.

    Attributes:
        lines: one line per finding (empty: every frame within every limit).
        report: the servo-limit report of a table without segments (peaks), else None.
        junctions: junctions checked (a table with segments).
        skipped: safety checks the frames had not what they need for (e.g. ``torque``:
            an export holds no contacts).
    """

    lines: tuple[str, ...]
    report: CheckReport | None
    junctions: int
    skipped: tuple[str, ...]

    @property
    def ok(self) -> bool:
        """No finding."""
        return not self.lines


def _safety_lines(robot: Robot, q: Array, label: str, loop: tuple[int, int] | None
                  ) -> tuple[list[str], tuple[str, ...]]:
    try:
        report = check_safety(Motion.from_angles(robot, q, label, loop), lenient=True)
    except CheckError as err:  # pragma: no cover - lenient lists every finding
        return [str(err)], ()
    return list(report.deviations), report.skipped


def frame_findings(angles_rad: Array, robot: Robot, pulses_us: Array | None = None,
                   segments: Sequence[Row] = (), loop: tuple[int, int] | None = None,
                   **allowance: Any) -> FrameFindings:
    """The findings of (n, 18) frames [rad] (robot-file order) against ``robot``.

    ``segments`` (name, first frame, frames, next indices): check each and each junction
    (a library); otherwise the frames as one run with ``loop`` (first, last) played again.
    ``allowance`` goes to the servo-limit check (the quantisation allowance).
    """
    q = np.asarray(angles_rad, dtype=float)
    if q.ndim != 2 or q.shape[0] == 0:
        raise HexaplanError("frames: expected one frame at least")
    lines: list[str] = []
    skipped: tuple[str, ...] = ()
    if segments:
        found, junctions = check_segments(q, segments, robot, pulses_us, **allowance)
        lines += found
        for i, (name, first, count, nxt) in enumerate(segments):
            seam = (0, count - 1) if i in nxt and count > 1 else None
            got, skipped = _safety_lines(robot, q[first:first + count], name, seam)
            lines += got
            for k in nxt:
                if k == i:
                    continue
                pair = np.vstack([q[first + count - 1], q[segments[k][1]]])
                got, _ = _safety_lines(robot, pair, f"{name} -> {segments[k][0]}", None)
                lines += got
        return FrameFindings(tuple(lines), None, junctions, skipped)
    report = check_frames(q, robot, loop=loop, pulses_us=pulses_us, **allowance)
    if not report.ok:
        lines += [f"{len(report.violations)} servo-limit violations, first: {report.first()}"]
    got, skipped = _safety_lines(robot, q, "frames", loop)
    lines += got
    return FrameFindings(tuple(lines), report, 0, skipped)
