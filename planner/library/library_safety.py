"""The safety checks on a library's segments and sequences: the same list a walk runs.

Every segment a firmware can play (holds, a move's start, loop and stop, transitions,
pose blends) and every sequence is checked by :data:`~planner.checks.safety.SAFETY_CHECKS`
(:mod:`planner.checks.check`): clearance between legs and against the body, swing-foot
ground clearance and quasi-static torque. The ground at each frame is the plane through
the segment's planned ground feet (:meth:`~planner.checks.check.Motion.from_planned`), so
a pose that tilts the body is checked against the ground it stands on. A loop is checked
across its seam (its last frame, then its first).

A finding in a move's segments, a pose blend or a held pose is an error at that move's
(or pose's) key in the library file, worded as a walk's; a transition that fails is not
planned (``unplanned``), like one that breaks a servo limit.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from gaits.library.library_file import LibrarySpec
from gaits.trajectory import FootTrajectory
from planner.checks.check import CheckError, Motion
from planner.checks.safety import SafetyReport, check_safety
from planner.ik.joint_path import JointPath
from planner.library.segments import Segment
from planner.model.robot import Robot

if TYPE_CHECKING:
    from planner.library.library_plan import LibraryPlan
    from planner.library.sequence import SequencePlan

__all__ = ["segment_motion", "checked_safety", "ik_safety", "pose_key", "segment_key",
           "at_key", "played_safety", "sequence_safety"]


def segment_motion(seg: Segment, robot: Robot) -> Motion:
    """The :class:`Motion` the checks read of a segment (a loop's seam included)."""
    loop = (0, seg.frames - 1) if seg.kind == "loop" and seg.frames > 1 else None
    return Motion.from_planned(robot, np.asarray(seg.angles_rad), np.asarray(seg.feet_mm),
                               np.asarray(seg.contact), (seg.name,) * seg.frames, loop)


def checked_safety(seg: Segment, robot: Robot) -> Segment:
    """The segment with its :class:`SafetyReport`; raises the first finding (a CheckError)."""
    report: SafetyReport = check_safety(segment_motion(seg, robot))
    return replace(seg, safety=report)


def ik_safety(robot: Robot, feet: FootTrajectory, joints: JointPath) -> None:
    """The checks on a move's IK samples (start, cycle, stop), before any timing.

    What ``validate`` can see of a move's safety: its planned path, sample by sample
    (the checks that need timed frames, the swing-foot ground clearance, wait for the
    frames). Raises the first finding (a CheckError).
    """
    for seg in joints.segments:
        planned, contact = feet.evaluate(seg.segment, seg.phase)
        n = seg.angles_rad.shape[0]
        check_safety(Motion.from_planned(robot, np.asarray(seg.angles_rad), planned, contact,
                                         (seg.segment,) * n, index_name="IK sample",
                                         timed=False))


def pose_key(pose: str) -> str:
    """The library key a pose is defined at: ``stand``, ``rest`` or ``moves.<pose move>``."""
    return pose if pose in ("stand", "rest") else f"moves.{pose}"



def segment_key(seg: Segment) -> str:
    """The library key a segment comes from: its move's, its pose's, or the transitions'."""
    if seg.kind in ("start", "loop", "stop"):
        return f"moves.{seg.target if seg.kind == 'start' else seg.source}"
    if seg.kind == "transition":
        return "transitions.pairs"
    pose = seg.target if seg.target != "stand" else seg.source
    return pose_key(pose)


def at_key(err: CheckError, lib: LibrarySpec, key: str) -> CheckError:
    """``err`` placed at ``key``'s line and column in the library file (the same error)."""
    err.at(lib.source, lib.key_positions, key, lib.key_positions.get(key))
    return err


def played_safety(plan: LibraryPlan, played: Mapping[str, Segment], grid: str = ""
                  ) -> dict[str, str]:
    """The checks on every segment as played (its frames rounded to a target's steps).

    A finding in a move's segments, a pose blend or a hold is raised at its library key;
    a transition's is returned (name -> reason, ``grid`` naming the rounding), for the
    caller to leave that pair unplanned as a transition that cannot be timed is.
    """
    lib = plan.paths.library
    unsafe: dict[str, str] = {}
    for name, seg in played.items():
        try:
            check_safety(segment_motion(seg, plan.robot))
        except CheckError as err:
            if seg.kind == "transition":
                unsafe[name] = f"{Exception.__str__(err)} (its steps rounded{grid})"
                continue
            raise at_key(err, lib, segment_key(seg)) from None
    return unsafe


def sequence_safety(seq: SequencePlan, angles_rad: npt.NDArray[np.float64] | None = None
                    ) -> None:
    """The checks on a sequence as one chain; the first finding at ``sequences.<name>``.

    ``angles_rad``: its frames as played, (n, 18) [rad]; by default as planned.
    """
    labels = tuple(n for n, _, count in seq.parts for _ in range(count))
    q = np.asarray(seq.angles_rad if angles_rad is None else angles_rad)
    motion = Motion.from_planned(seq.robot, q, np.asarray(seq.feet_mm),
                                 np.asarray(seq.contact), labels)
    try:
        check_safety(motion)
    except CheckError as err:
        raise at_key(err, seq.library.paths.library, f"sequences.{seq.name}") from None
