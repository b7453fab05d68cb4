"""Segments: runs of servo frames a firmware plays back to back, and their junctions.

A :class:`Segment` holds its frames (every ``period_s`` from its start), the planned feet
and contacts at those frames, the body's planar pose from the segment's start, and the
segments that may follow it. :func:`junction_checks` checks a segment with two frames of
what precedes it and two of what follows, so every speed and acceleration a firmware can
meet at a junction is checked once.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from gaits.stability import support_margin
from planner.checks.safety import SafetyReport
from planner.checks.servo_limits import check_frames
from planner.model.robot import Robot
from planner.timing.path_profile import SegmentTiming

__all__ = ["Segment", "SegmentKind", "sample_segment", "junction_checks", "compose_se2",
           "body_speed", "neighbours", "edge_frames"]

Array = npt.NDArray[np.float64]
SegmentKind = Literal["hold", "start", "loop", "transition", "stop", "pose"]


def compose_se2(a: Array, b: Array) -> Array:
    """Planar poses (x_mm, y_mm, yaw_rad): ``a * b`` for a (3,) and b (n, 3) -> (n, 3)."""
    b = np.atleast_2d(b)
    c, s = math.cos(a[2]), math.sin(a[2])
    return np.column_stack([a[0] + c * b[:, 0] - s * b[:, 1],
                            a[1] + s * b[:, 0] + c * b[:, 1], a[2] + b[:, 2]])


def _relative(p0: Array, p: Array) -> Array:
    """Poses (n, 3) expressed in the frame of pose p0 (3,)."""
    c, s = math.cos(p0[2]), math.sin(p0[2])
    d = p[:, :2] - p0[:2]
    return np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1],
                            p[:, 2] - p0[2]])


def body_speed(poses: Array, end: Array, points_xy: Array, period_s: float) -> Array:
    """(n,) body speed [mm/s] at each frame: RMS speed of body points above the feet.

    From the pose at each frame to the next (``end`` after the last): the distance each
    of the (m, 2) body-frame ``points_xy`` moves over one frame, RMS over the points,
    divided by the period. Zero only when the body stands still (for m >= 2 points
    not all at one place).
    """
    nxt = np.vstack([poses[1:], end[None]])
    out = np.empty(poses.shape[0])
    for k in range(poses.shape[0]):
        rel = _relative(poses[k], nxt[k:k + 1])[0]
        moved = compose_se2(rel, np.column_stack([points_xy, np.zeros(len(points_xy))]))
        out[k] = math.sqrt(float(np.mean(np.sum((moved[:, :2] - points_xy) ** 2, axis=1))))
    return out / period_s


@dataclass(frozen=True)
class Segment:
    """A run of frames the firmware plays from its first frame.

    Attributes:
        name: ``loop:forward``, ``forward->turn_left``, ``hold:stand``, ...
        kind: hold, start, loop, transition, stop or pose.
        source, target: the moves (or poses) it leaves and reaches.
        angles_rad: (n, 18) joint angles [rad], robot-file order.
        velocities_rad_s: (n, 18) joint velocities [rad/s].
        feet_mm: (n, 6, 3) planned feet in the body frame at each frame [mm].
        contact: (n, 6) planned foot contact at each frame.
        body_pose: (n, 3) body x_mm, y_mm, yaw_rad at each frame, from the segment's start.
        end_pose: (3,) the body pose where the segment ends (the next one's start).
        period_s: frame period [s].
        min_margin_mm: smallest planned stability margin along its foot path [mm].
        blend_cycles: a transition's blend window [cycles] (0 otherwise).
        next: the segments that may follow it.
        safety: its clearances and torques, once checked
            (:mod:`planner.library.library_safety`).
    """

    name: str
    kind: SegmentKind
    source: str
    target: str
    angles_rad: Array
    velocities_rad_s: Array
    feet_mm: Array
    contact: npt.NDArray[np.bool_]
    body_pose: Array
    end_pose: Array
    period_s: float
    min_margin_mm: float
    blend_cycles: float = 0.0
    next: tuple[str, ...] = ()
    safety: SafetyReport | None = None

    @property
    def frames(self) -> int:
        """Number of frames."""
        return int(self.angles_rad.shape[0])

    @property
    def duration_s(self) -> float:
        """How long it plays [s]: frames times the period."""
        return self.frames * self.period_s

    def body_speed_mm_s(self) -> Array:
        """(n,) body speed at each frame [mm/s] (see :func:`body_speed`)."""
        pts = np.asarray(self.feet_mm[0, :, :2])
        return body_speed(np.asarray(self.body_pose), np.asarray(self.end_pose), pts,
                          self.period_s)

    def with_next(self, nxt: tuple[str, ...]) -> Segment:
        """The segment with its successors set."""
        return replace(self, next=nxt)

    def then(self, other: Segment) -> Segment:
        """The frames of self, then those of ``other`` (both at rest where they meet).

        Keeps the identity of whichever is not a pose blend.
        """
        keep = other if self.kind == "pose" else self
        poses = np.vstack([self.body_pose, compose_se2(self.end_pose, other.body_pose)])
        end = compose_se2(self.end_pose, other.end_pose[None])[0]
        arrays = [np.concatenate([getattr(self, f), getattr(other, f)])
                  for f in ("angles_rad", "velocities_rad_s", "feet_mm", "contact")]
        for a in (*arrays, poses, end):
            a.setflags(write=False)
        return replace(keep, source=self.source, target=other.target, angles_rad=arrays[0],
                       velocities_rad_s=arrays[1], feet_mm=arrays[2], contact=arrays[3],
                       body_pose=poses, end_pose=end,
                       min_margin_mm=min(self.min_margin_mm, other.min_margin_mm),
                       safety=None)

    @staticmethod
    def hold(name: str, pose: str, held: Any, angles_rad: Array, period_s: float) -> Segment:
        """One frame of a held pose (``held``: a :class:`~gaits.library.pose_blend.Pose`)."""
        feet = np.concatenate([held.stance_xy_mm, np.full((6, 1), -held.height_mm)], axis=1)
        body = (feet - np.asarray(held.offset_mm)) @ np.asarray(held.rotation)
        contact = np.ones((1, 6), dtype=bool)
        arrays: list[Array] = [np.array(angles_rad, dtype=float)[None], np.zeros((1, 18)),
                               np.asarray(body, dtype=float)[None], np.zeros((1, 3)),
                               np.zeros(3)]
        for a in (*arrays, contact):
            a.setflags(write=False)
        com = np.asarray(held.rotation) @ np.asarray(held.com_body_mm) + held.offset_mm
        margin = support_margin(np.asarray(held.stance_xy_mm), com[:2])
        return Segment(name, "hold", pose, pose, arrays[0], arrays[1], arrays[2], contact,
                       arrays[3], arrays[4], period_s, float(margin))

    def as_dict(self) -> dict[str, Any]:
        """Its figures as plain data."""
        out: dict[str, Any] = {
            "name": self.name, "kind": self.kind, "from": self.source, "to": self.target,
            "frames": self.frames, "duration_s": round(self.duration_s, 9),
            "next": list(self.next),
            "min_stability_margin_mm": round(self.min_margin_mm, 6),
            "travel": {k: round(float(v), 6) + 0.0 for k, v in zip(
                ("x_mm", "y_mm", "heading_deg"),
                (self.end_pose[0], self.end_pose[1], math.degrees(self.end_pose[2])),
                strict=True)},
        }
        safety = self.safety
        if safety is not None:
            out["min_clearance_mm"] = {k: round(v, 3) if math.isfinite(v) else None
                                       for k, v in safety.clearance_mm.items()}
            if safety.peak:
                joint = max(safety.peak, key=lambda lab: safety.peak[lab][2])
                k, tau, frac = safety.peak[joint]
                out["peak_torque"] = {"joint": joint, "frame": k, "torque_nm": round(tau, 6),
                                      "fraction_of_allowed": round(frac, 6)}
        if self.kind == "transition":
            out["blend_cycles"] = round(self.blend_cycles, 6)
            out["min_body_speed_mm_s"] = round(float(np.min(self.body_speed_mm_s())), 6)
        return out


def sample_segment(name: str, kind: SegmentKind, source: str, target: str, path: Any,
                   timing: SegmentTiming, frames: int, period_s: float,
                   part: str | None = None) -> Segment:
    """Sample ``timing`` at ``k * period_s`` for ``k < frames`` into a :class:`Segment`.

    ``path`` is the foot path the timing's joint path was solved from: a walk's
    :class:`~gaits.trajectory.FootTrajectory` (``part``: start, cycle or stop), a
    transition or a pose blend.
    """
    t = np.arange(frames, dtype=float) * period_s
    s, sd = timing.phase_at(t)
    q = timing.path(s, 0)
    qd = timing.path(s, 1) * sd[:, None]
    ends = np.array([timing.grid[0], timing.grid[-1]])
    if part is not None:
        feet, contact = path.evaluate(part, s)
        poses_all = path.body_pose(np.concatenate([s, ends]))
        margin = float(np.min(getattr(path, part).margin_mm))
    else:
        feet, contact = path.evaluate(s)
        blend = getattr(path, "pose_blend", None)
        both = np.concatenate([s, ends])
        poses_all = blend.body_pose(both) if blend is not None else np.zeros((both.size, 3))
        margin = float(np.min(path.path.margin_mm))
    rel = _relative(poses_all[-2], poses_all)
    poses, end = rel[:-2], rel[-1]
    window = getattr(path, "window", (0.0, 0.0))
    contact_b: npt.NDArray[np.bool_] = np.asarray(contact, dtype=bool)
    arrays: list[Array] = [np.asarray(a, dtype=float) for a in (q, qd, feet, poses, end)]
    for a in (*arrays, contact_b):
        a.setflags(write=False)
    return Segment(name, kind, source, target, arrays[0], arrays[1], arrays[2], contact_b,
                   arrays[3], arrays[4], period_s, margin, float(window[1] - window[0]))


def edge_frames(values: npt.ArrayLike, at_end: bool) -> Array:
    """Two frames of a segment's (n, k) values as played next to a neighbour.

    Its last two (``at_end``) or first two; a one-frame segment (a held pose) plays its
    frame twice.
    """
    q = np.asarray(values)
    if q.shape[0] == 1:
        return np.repeat(q, 2, axis=0)
    return q[-2:] if at_end else q[:2]


def neighbours(seg: Segment) -> tuple[str | None, str | None]:
    """The segments a segment is played between (its predecessor and successor)."""
    if seg.kind == "start":
        return "hold:stand", f"loop:{seg.target}"
    if seg.kind == "stop":
        return f"loop:{seg.source}", "hold:stand"
    if seg.kind == "transition":
        return f"loop:{seg.source}", f"loop:{seg.target}"
    if seg.kind == "pose":
        return f"hold:{seg.source}", f"hold:{seg.target}"
    return None, None


def junction_checks(new: Mapping[str, Segment], known: Mapping[str, Segment],
                    robot: Robot, **tolerances: Any) -> list[str]:
    """Servo-limit findings (one line each) of ``new`` segments with their junctions.

    Loops are checked around their seam; other segments with two frames of their
    predecessor and successor (looked up in ``new``, then ``known``). ``tolerances``
    go to :func:`~planner.checks.servo_limits.check_frames` (the quantisation allowance).
    """
    out: list[str] = []
    for name, seg in new.items():
        if seg.kind == "hold":
            continue
        if seg.kind == "loop":
            check = check_frames(seg.angles_rad, robot, loop=(0, seg.frames - 1),
                                 **tolerances)
            if not check.ok:
                out.append(f"{name}: {check.first()}")
            continue
        before, after = neighbours(seg)
        parts = []
        for other, at_end in ((before, True), (after, False)):
            ref = new.get(other or "") or known.get(other or "")
            parts.append(edge_frames(ref.angles_rad, at_end) if ref is not None
                         else np.zeros((0, 18)))
        q = np.concatenate([parts[0], np.asarray(seg.angles_rad), parts[1]])
        check = check_frames(q, robot, **tolerances)
        if not check.ok:
            out.append(f"{name}: {check.first()} (frames counted from "
                       f"{parts[0].shape[0]} before the segment)")
    return out
