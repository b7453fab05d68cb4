"""Plan a walk end to end: foot trajectories -> IK -> timing -> frames -> servo checks."""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from gaits.infra.errors import HexaplanError
from gaits.spec import SimulationModel, errors_name
from planner.checks.check import Motion
from planner.checks.safety import SafetyReport, check_safety, safety_summary
from planner.checks.servo_limits import CheckReport, check_frames
from planner.errors import ServoLimitError
from planner.ik.joint_path import JointPath
from planner.model.kinematics import fk_body, link_points
from planner.model.robot import Robot
from planner.reach_hint import walk_ik
from planner.timing import parameterisation as timing_mod
from planner.timing.parameterisation import Timing, time_parameterise
from planner.timing.servo_frames import MAX_FRAMES, SEGMENTS, Frames, sample_frames
from planner.walk import Walk

Array = npt.NDArray[np.float64]
Progress = Callable[[str], None]


class LimitClamp(NamedTuple):
    """A frame value the spline carried past a joint limit, set to the limit (listed)."""

    frame: int
    joint: str
    by_deg: float


@dataclass(frozen=True)
class Plan:
    """A planned walk: every stage's result.

    Attributes:
        walk: spec, robot and foot trajectories.
        joints: the IK'd joint path.
        timing: the time parameterisation.
        frames: the frames, every ``period_s``.
        check: servo-limit check of the frames.
        clamped: where, with ``nearest``, a frame's spline value overshot a joint limit and
            was set to the limit.
        accel_share: the share of every acceleration limit the timing was planned for.
        safety: clearances and quasi-static torques (:mod:`planner.checks.safety`).
        lenient: planned with ``nearest``: unreachable targets, limit overshoots and
            safety findings are listed deviations, not errors.
    """

    walk: Walk
    joints: JointPath
    timing: Timing
    frames: Frames
    check: CheckReport
    clamped: tuple[LimitClamp, ...] = ()
    accel_share: float = timing_mod.ACCELERATION_SHARE
    safety: SafetyReport | None = None
    lenient: bool = False

    @property
    def robot(self) -> Robot:
        """The robot."""
        return self.walk.robot

    @functools.cached_property
    def foot_error_mm(self) -> Array:
        """(n, 6) |FK(frame angles) - foot target at the frame's phase| [mm].

        Computed when first asked for (a re-timing that is only probed never needs it).
        """
        return frame_foot_error(self.walk, self.frames)

    @property
    def period_s(self) -> float:
        """Frame period [s]."""
        return self.frames.period_s

    @property
    def height_mm(self) -> float:
        """Body height above the ground [mm]."""
        return float(self.walk.feet.geometry.height_mm)

    @property
    def thresholds(self) -> SimulationModel:
        """Pass/fail thresholds of ``hexaplan simulate`` (the spec's)."""
        return self.walk.spec.simulation

    @property
    def title(self) -> str:
        """The spec's name."""
        return self.walk.spec.name

    def with_safety(self) -> Plan:
        """Return the plan with its clearance and torque checked (errors name the spec)."""
        if self.safety is not None:
            return self
        with errors_name(self.walk.spec):
            return replace(self, safety=plan_safety(self.walk, self.frames, self.lenient))

    def _safety_summary(self) -> dict[str, Any]:
        if self.safety is None:
            return {}
        return safety_summary(self.safety)

    def contacts(self) -> npt.NDArray[np.bool_]:
        """(n, 6) planned foot contact at each frame (legs in robot-file order)."""
        return frame_contacts(self.walk, self.frames)

    def stances_per_leg(self) -> npt.NDArray[np.int64]:
        """(6,) planned stance phases of each leg.

        Its touch-downs, plus one for the leg being down at the first frame (every leg
        is, when the walk starts standing, even one whose swing begins at that frame).
        """
        c = self.contacts()
        first = c[0] | self.walk.spec.start_from_standing
        counts: npt.NDArray[np.int64] = first.astype(np.int64) + np.sum(c[1:] & ~c[:-1],
                                                                         axis=0)
        return counts

    def planned_travel(self) -> tuple[float, float, float]:
        """(x_mm, y_mm, heading_deg) the body moves from the first frame to the last.

        In the first frame's walking frame: x forward, y left, heading counter-clockwise.
        """
        pose = self.walk.feet.body_pose(self.frames.phase[[0, -1]])
        d = pose[1] - pose[0]
        c, s = math.cos(pose[0, 2]), math.sin(pose[0, 2])
        return (float(c * d[0] + s * d[1]), float(-s * d[0] + c * d[1]),
                math.degrees(float(d[2])))

    def summary(self) -> dict[str, Any]:
        """The plan's figures as plain data (``summary.json``)."""
        robot = self.walk.robot
        f = self.frames
        t = self.timing
        joint, quantity, phase = t.binding
        return {
            "spec": self.walk.spec.name,
            "robot": robot.name,
            "mode": t.mode,
            "cycle_time_s": round(t.cycle_time_s, 9),
            "frames_per_cycle": t.frames_per_cycle,
            "time_optimal_cycle_s": (round(t.optimal_cycle_s, 6)
                                     if math.isfinite(t.optimal_cycle_s) else None),
            "uniform_min_cycle_s": round(t.uniform_min_cycle_s, 6),
            "uniform_binding": {"joint": joint, "quantity": quantity, "phase": round(phase, 6)},
            "frame_period_s": f.period_s,
            "acceleration_share": round(self.accel_share, 6),
            "frame_count": int(f.times_s.shape[0]),
            "cycles": self.walk.spec.cycles,
            "loop_start_frame": f.loop_start,
            "loop_end_frame": f.loop_end,
            "start_transition_s": round(t.start.duration_s, 6) if t.start else 0.0,
            "stop_transition_s": round(t.stop.duration_s, 6) if t.stop else 0.0,
            "duration_s": round(float(f.times_s[-1]), 6),
            "planned_travel": dict(zip(("x_mm", "y_mm", "heading_deg"),
                                       (round(v, 6) + 0.0 for v in self.planned_travel()),
                                       strict=True)),
            "peak_speed_fraction": {j.label: round(float(r), 6)
                                    for j, r in zip(robot.joints, self.check.peak_speed_ratio,
                                                    strict=True)},
            "peak_accel_fraction": {j.label: round(float(r), 6)
                                    for j, r in zip(robot.joints, self.check.peak_accel_ratio,
                                                    strict=True)},
            "min_stability_margin_mm": round(self.walk.feet.min_margin_mm, 6),
            "min_stability_margin_at": {"segment": self.walk.feet.min_margin_segment,
                                        "phase": round(self.walk.feet.min_margin_phase, 6)},
            "max_ik_residual_mm": float(f"{self.joints.max_residual_mm:.3e}"),
            "ik_deviations": [{"segment": seg, "leg": leg, "sample": k,
                               "residual_mm": round(r, 6)}
                              for seg, leg, k, r in self.joints.deviations],
            "limit_clamps": [{"frame": k, "joint": lab, "by_deg": round(by, 6)}
                             for k, lab, by in self.clamped],
            "max_frame_foot_error_mm": round(float(np.max(self.foot_error_mm)), 6),
            "warnings": list(self.walk.feet.warnings),
            **self._safety_summary(),
        }


def frame_foot_error(walk: Walk, frames: Frames) -> Array:
    """(n, 6) distance [mm] of each frame's feet (FK) from the foot targets at its phase."""
    feet = walk.feet
    out = np.empty((frames.times_s.shape[0], 6))
    for idx, name in enumerate(SEGMENTS):
        m = frames.segment == idx
        if not m.any():
            continue
        target, _ = feet.evaluate(name, frames.phase[m])
        for i, leg in enumerate(walk.robot.legs):
            got = fk_body(frames.angles_rad[m, 3 * i:3 * i + 3], leg)
            out[m, i] = np.linalg.norm(got - target[:, i], axis=1)
    out.setflags(write=False)
    return out


def frame_contacts(walk: Walk, frames: Frames) -> npt.NDArray[np.bool_]:
    """(n, 6) planned foot contact at each frame, legs in robot-file order."""
    out = np.zeros((frames.times_s.shape[0], 6), dtype=bool)
    for idx, name in enumerate(SEGMENTS):
        m = frames.segment == idx
        if m.any():
            out[m] = walk.feet.evaluate(name, frames.phase[m])[1]
    out.setflags(write=False)
    return out


def plan_safety(walk: Walk, frames: Frames, lenient: bool = False) -> SafetyReport:
    """Clearance and quasi-static torque of a walk's frames (see :mod:`planner.checks.safety`)."""
    geom = walk.feet.geometry
    angles = np.asarray(frames.angles_rad)
    contact = frame_contacts(walk, frames)
    feet = link_points(angles, walk.robot)[:, :, 3]
    walking = feet @ np.asarray(geom.pose_rotation).T + np.asarray(geom.pose_offset_mm)
    height = walking[..., 2] + geom.height_mm
    up_body = np.asarray(geom.pose_rotation).T @ np.array([0.0, 0.0, 1.0])
    n = angles.shape[0]
    labels = tuple(SEGMENTS[int(k)] for k in frames.segment)
    motion = Motion(walk.robot, angles, labels, contact, height, np.tile(up_body, (n, 1)),
                    period_s=walk.robot.frame_period_s)
    return check_safety(motion, lenient)


def loop_frames(frames: Frames) -> tuple[int, int] | None:
    """(first, last) frame of the loop, or None when the sequence holds no whole cycle."""
    if frames.loop_end < frames.times_s.shape[0]:
        return (frames.loop_start, frames.loop_end)
    return None


def plan_walk(walk: Walk, progress: Progress | None = None, nearest: bool = False,
              safety: bool = True, hint: bool = True) -> Plan:
    """Plan ``walk``; every error names the spec file first (see :func:`_plan_walk`).

    With ``safety`` False the clearance and torque checks wait for
    :meth:`Plan.with_safety` (a caller that may drop the plan on its timing alone); with
    ``hint`` False an unreachable foot's error has no hint of the key to change
    (:func:`~planner.reach_hint.walk_ik`).
    """
    with errors_name(walk.spec):
        return _plan_walk(walk, progress, nearest, safety, hint)


def _frames_up_front(walk: Walk) -> None:
    """Refuse a fixed-cycle walk with too many frames before any IK or timing is done."""
    spec = walk.spec
    if spec.cycle_time_s is None:
        return  # fastest: bounded once the cycle time is known (sample_frames)
    frames = spec.cycles * spec.cycle_time_s / walk.robot.frame_period_s
    if frames > MAX_FRAMES:
        raise HexaplanError(
            f"cycle.count: {spec.cycles} cycles of {spec.cycle_time_s:g} s are {frames:.0f} "
            f"frames; expected at most {MAX_FRAMES} frames a walk")


def _plan_walk(walk: Walk, progress: Progress | None, nearest: bool,
               safety: bool = True, hint: bool = True) -> Plan:
    """Plan ``walk`` and check every frame against the servo limits.

    If a frame breaks an acceleration limit between toppra's grid points, the timing is
    redone with a smaller share of the acceleration limit (at most three times). With
    ``nearest``, unreachable foot targets get the nearest reachable pose and are listed in
    the summary's ``ik_deviations``.

    Raises:
        UnreachableTargetError, TimingError: from IK and timing.
        ServoLimitError: frames still break a servo limit.
    """
    report = progress or (lambda _msg: None)
    _frames_up_front(walk)
    jpath = walk_ik(walk, report, nearest, hint)
    return _timed(walk, jpath, timing_mod.ACCELERATION_SHARE, nearest, report, safety)


def retime(plan: Plan, accel_share: float, progress: Progress | None = None,
           safety: bool = True) -> Plan:
    """``plan`` timed again against ``accel_share`` of every acceleration limit.

    The IK is reused; only timing, frames and checks are redone. Used when the exported
    steps need more room than the plan left (see ``firmware_export``'s rounding). With
    ``safety`` False the clearance and torque checks wait for :meth:`Plan.with_safety`
    (a caller trying several shares checks only the one it keeps).
    """
    if not 0.05 <= accel_share <= 1.0:
        raise HexaplanError(f"acceleration share: got {accel_share:g}; expected 0.05 to 1")
    nearest = plan.lenient
    with errors_name(plan.walk.spec):
        return _timed(plan.walk, plan.joints, accel_share, nearest,
                      progress or (lambda _msg: None), safety)


def _timed(walk: Walk, jpath: JointPath, share: float, nearest: bool,
           report: Progress, safety_check: bool = True) -> Plan:
    """Time ``jpath`` with ``share`` of the acceleration limits, sample and check frames.

    A frame that breaks an acceleration limit between toppra's grid points makes the
    timing be redone with 85 % of the share (at most five times).
    """
    clamped: tuple[LimitClamp, ...] = ()
    for attempt in range(6):
        timing = time_parameterise(jpath, walk.robot, walk.spec.cycle_time_s, report, share,
                                   walk.spec.transition_pace)
        frames = sample_frames(timing, walk.spec.cycles)
        if nearest:
            frames, clamped = _clamp_to_limits(frames, walk)
        report(f"checking {frames.times_s.shape[0]} frames against the servo limits")
        check = check_frames(frames.angles_rad, walk.robot, loop=loop_frames(frames))
        if check.ok or attempt == 5:
            break
        share *= 0.85
    if not check.ok:
        raise ServoLimitError(
            f"{walk.spec.name}: {len(check.violations)} servo-limit violations, first: "
            f"{check.first()}")
    safety = None
    if safety_check:
        report("checking clearance and quasi-static torques")
        safety = plan_safety(walk, frames, nearest)
    return Plan(walk, jpath, timing, frames, check, clamped, share, safety, nearest)


def _clamp_to_limits(frames: Frames, walk: Walk) -> tuple[Frames, tuple[LimitClamp, ...]]:
    """Frames with angles past a joint limit set to it, and the list of those clamps."""
    lo, hi = np.asarray(walk.robot.lower_rad), np.asarray(walk.robot.upper_rad)
    q = np.asarray(frames.angles_rad)
    clipped = np.clip(q, lo, hi)
    labels = [j.label for j in walk.robot.joints]
    clamps = tuple(LimitClamp(int(k), labels[j], float(np.degrees(abs(q[k, j] - clipped[k, j]))))
                   for k, j in zip(*np.nonzero(clipped != q), strict=True))
    clipped.setflags(write=False)
    return replace(frames, angles_rad=clipped), clamps
