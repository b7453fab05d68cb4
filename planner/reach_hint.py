"""Which key of a gait spec puts a foot out of reach, and the largest value that keeps it in.

When a walk's IK finds a target no pose reaches, the error names the spec key that caused
it: the swing height when the walk is reachable with a flat swing, else the stride (or
velocity) when it is reachable standing still, else the body height or stance. For the
first two it also gives the largest value that keeps every target reachable, found by
bisection on the geometric IK's closed-form candidates (every sample of every leg inside
the joint limits; the plan's own IK may still take another branch, so the figure is an
upper bound that almost always plans).
"""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from gaits.spec import GaitSpec
from gaits.trajectory import foot_trajectory
from planner.errors import UnreachableTargetError
from planner.ik.geometric_ik import candidates
from planner.ik.joint_path import JointPath, Progress, joint_path
from planner.model.kinematics import body_to_leg
from planner.model.robot import Robot

if TYPE_CHECKING:
    from planner.walk import Walk

__all__ = ["reach_hint", "reachable", "walk_ik"]

#: Bisection steps (a value to 1/4096 of its range).
STEPS = 12


def reachable(spec: GaitSpec, robot: Robot) -> bool:
    """Whether every foot sample of ``spec`` has a pose inside the joint limits."""
    from planner.walk import geometry

    feet = foot_trajectory(geometry(spec, robot), spec.samples_per_cycle, False, spec.name)
    for path in feet.segments:
        for i, leg in enumerate(robot.legs):
            targets = body_to_leg(path.feet_mm[:, i, :], leg)
            if not candidates(targets, leg).within_limits.any(axis=1).all():
                return False
    return True


def _largest(ok: object, lo: float, hi: float) -> float:
    """The largest x in [lo, hi] with ``ok(x)`` (``ok(lo)`` holds, ``ok(hi)`` does not)."""
    for _ in range(STEPS):
        mid = 0.5 * (lo + hi)
        if ok(mid):  # type: ignore[operator]
            lo = mid
        else:
            hi = mid
    return lo


def _stride_key(spec: GaitSpec) -> str:
    for key in ("body.stride", "body.velocity"):
        if key in spec.key_positions:
            return key
    return "body.stride"


def reach_hint(spec: GaitSpec, robot: Robot) -> tuple[str, str]:
    """(key, clause): the spec key that puts a foot out of reach, and what keeps it in."""
    try:
        flat = replace(spec, step_height_mm=1.0)
        if reachable(flat, robot):
            best = _largest(lambda h: reachable(replace(spec, step_height_mm=h), robot),
                            1.0, spec.step_height_mm)
            return ("swing.step_height_mm",
                    f"swing.step_height_mm {spec.step_height_mm:g} lifts a foot out of reach; "
                    f"at most {np.floor(best * 10) / 10:g} mm keeps every foot in reach")
        still = replace(spec, twist_per_cycle=spec.twist_per_cycle * 0.0)
        if reachable(still, robot):
            scale = _largest(lambda k: reachable(
                replace(spec, twist_per_cycle=spec.twist_per_cycle * k), robot), 0.0, 1.0)
            key = _stride_key(spec)
            dx, dy, dyaw = spec.twist_per_cycle * scale
            parts = [f"x_mm {dx:.1f}" if dx else "", f"y_mm {dy:.1f}" if dy else "",
                     f"yaw_deg {np.degrees(dyaw):.1f}" if dyaw else ""]
            per = " per cycle" if key == "body.stride" else " per cycle at this cycle time"
            return (key, f"{key} reaches too far; at most {np.floor(scale * 1000) / 10:g} % of it "
                    f"keeps every foot in reach ({', '.join(p for p in parts if p)}{per})")
    except Exception:  # noqa: BLE001 - a hint is a courtesy: never hide the IK error
        return "", ""
    return "body.height_mm", "body.height_mm or the stance puts the standing feet out of reach"


def walk_ik(walk: Walk, progress: Progress | None = None, nearest: bool = False,
            hint: bool = True) -> JointPath:
    """The walk's joint path (:func:`~planner.ik.joint_path.joint_path`), with a hint.

    An unreachable target's error also names the spec key that caused it and what would
    plan (unless ``hint`` is False: a tune's candidate, whose error only says which leg,
    spares the hint's bisection, a dozen foot trajectories).

    Raises:
        UnreachableTargetError: as ``joint_path``, its detail ending with the hint.
    """
    try:
        return joint_path(walk.robot, walk.feet, progress, nearest)
    except UnreachableTargetError as err:
        if not hint:
            raise
        key, clause = reach_hint(walk.spec, walk.robot)
        if not clause:
            raise
        out = UnreachableTargetError(err.leg, err.sample, err.target_mm, err.reason,
                                     err.reach_mm, err.distance_mm, err.off_by,
                                     f"{err.detail}; {clause}" if err.detail else clause)
        out.key = key
        raise out from err
