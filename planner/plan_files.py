"""The files ``hexaplan plan`` writes: of a walk, a motion library, or one of its sequences.

- a walk or a sequence: ``trajectory.csv`` (``t_s`` and ``<leg>_<joint>_deg`` at every servo
  frame) and ``summary.json``;
- a library: ``segments.csv`` (every segment's frames: ``segment``, ``frame``, ``t_s`` and
  the 18 angles in degrees) and ``summary.json``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from gaits.infra.output_folder import json_file
from planner.frames_io import trajectory_csv

if TYPE_CHECKING:
    from planner.library.library_plan import LibraryPlan
    from planner.library.sequence import SequencePlan
    from planner.plan import Plan

__all__ = ["walk_plan_files", "sequence_plan_files", "library_plan_files", "segments_csv"]


def walk_plan_files(plan: Plan) -> dict[str, bytes]:
    """``trajectory.csv`` and ``summary.json`` of a planned walk."""
    csv_text = trajectory_csv(plan.frames.times_s, plan.frames.angles_rad, plan.walk.robot)
    return {"trajectory.csv": csv_text.encode(), "summary.json": json_file(plan.summary())}


def sequence_plan_files(seq: SequencePlan) -> dict[str, bytes]:
    """``trajectory.csv`` and ``summary.json`` of a sequence, frame after frame."""
    n = seq.angles_rad.shape[0]
    times = np.arange(n, dtype=np.float64) * seq.period_s
    return {"trajectory.csv": trajectory_csv(times, seq.angles_rad, seq.robot).encode(),
            "summary.json": json_file(seq.summary())}


def segments_csv(plan: LibraryPlan) -> str:
    """Every segment's frames: segment, frame, t_s and the angles [deg], robot-file order."""
    robot = plan.robot
    cols = [f"{j.label}_deg" for j in robot.joints]
    lines = [",".join(["segment", "frame", "t_s", *cols])]
    for name, seg in plan.segments.items():
        deg = np.degrees(seg.angles_rad)
        for k in range(seg.frames):
            lines.append(f"{name},{k},{k * seg.period_s:.3f},"
                         + ",".join(f"{v:.6f}" for v in deg[k]))
    return "\n".join(lines) + "\n"


def library_plan_files(plan: LibraryPlan) -> dict[str, bytes]:
    """``segments.csv`` and ``summary.json`` of a planned library."""
    return {"segments.csv": segments_csv(plan).encode(), "summary.json": json_file(plan.summary())}
