"""What the 3-D viewer shows, as plain data: per clip, the robot's points at every frame.

A clip is a planned walk, one segment of a motion library or one of its sequences. Per
frame it holds, in the world (x forward at the start, z up, the ground at z = 0; mm):
the body outline (the six mounts), each leg's four points (mount, femur joint, knee,
foot), the feet with their contacts, the support polygon (the ground feet's convex hull,
in order) and the figures the page prints (time, segment, feet down, stability margin,
peak speed fraction); and the joint angles and speeds for the charts. Points come from
forward kinematics of the frames' angles; the world pose from the plan's body motion, the
height from the ground feet.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt
from scipy.spatial import ConvexHull, QhullError

from gaits.stability import support_margins
from planner.model.kinematics import link_points
from planner.model.robot import Robot

__all__ = ["clip_data", "view_data"]

Array = npt.NDArray[np.float64]


def _hull(points_xy: Array) -> list[int]:
    """Indices of the points on their convex hull, counter-clockwise (all if degenerate)."""
    if len(points_xy) < 3:
        return list(range(len(points_xy)))
    try:
        return [int(v) for v in ConvexHull(points_xy).vertices]
    except QhullError:
        return list(range(len(points_xy)))


def _r(a: npt.ArrayLike, digits: int = 1) -> Any:
    return np.round(np.asarray(a, dtype=float), digits).tolist()


def clip_data(name: str, robot: Robot, angles_rad: Array, contact: npt.NDArray[np.bool_],
              body_pose: Array, parts: list[tuple[str, int, int]],
              rotation: Array | None = None, offset_mm: Array | None = None) -> dict[str, Any]:
    """One clip's frames for the viewer.

    Args:
        name: shown in the selector.
        robot: the robot (limits and legs).
        angles_rad: (n, 18) frames [rad].
        contact: (n, 6) planned foot contact.
        body_pose: (n, 3) body x_mm, y_mm, yaw_rad in the world.
        parts: (segment name, first frame, frames) of the clip.
        rotation: (3, 3) the body's orientation in the walking frame (None: identity).
        offset_mm: (3,) the body's offset in the walking frame (None: zero).
    """
    n = angles_rad.shape[0]
    rot = np.eye(3) if rotation is None else np.asarray(rotation)
    off = np.zeros(3) if offset_mm is None else np.asarray(offset_mm)
    pts = link_points(angles_rad, robot) @ rot.T + off          # (n, 6, 4, 3) walking frame
    feet = pts[:, :, 3]
    ground = np.where(contact, feet[:, :, 2], np.inf).min(axis=1)
    ground = np.where(np.isfinite(ground), ground, feet[:, :, 2].min(axis=1))
    c, s = np.cos(body_pose[:, 2]), np.sin(body_pose[:, 2])
    world = np.empty_like(pts)
    world[..., 0] = body_pose[:, 0, None, None] + c[:, None, None] * pts[..., 0] \
        - s[:, None, None] * pts[..., 1]
    world[..., 1] = body_pose[:, 1, None, None] + s[:, None, None] * pts[..., 0] \
        + c[:, None, None] * pts[..., 1]
    world[..., 2] = pts[..., 2] - ground[:, None, None]
    com = rot @ np.asarray(robot.center_of_mass_mm) + off
    margin = support_margins(feet[:, :, :2], contact, com[:2])
    speed = np.zeros((n, 18))
    if n > 1:
        speed[1:] = np.abs(np.diff(np.degrees(angles_rad), axis=0)) / robot.frame_period_s
    v_max = np.degrees(np.asarray(robot.max_speed_rad_s))
    segment = np.zeros(n, dtype=int)
    for i, (_, first, count) in enumerate(parts):
        segment[first:first + count] = i
    hulls = [_hull(world[k, contact[k], 3, :2]) for k in range(n)]
    down = [np.flatnonzero(contact[k]).tolist() for k in range(n)]
    return {
        "name": name,
        "t": _r(np.arange(n) * robot.frame_period_s, 3),
        "legs": _r(world),                                       # (n, 6, 4, 3)
        "contact": contact.astype(int).tolist(),
        "support": [[d[i] for i in h] for d, h in zip(down, hulls, strict=True)],
        "margin": _r(margin, 2),
        "angles": _r(np.degrees(angles_rad), 2),
        "speed": _r(speed, 1),
        "peak_speed_fraction": _r(np.max(speed / v_max, axis=1), 3),
        "segment": segment.tolist(),
        "parts": [p[0] for p in parts],
    }


def view_data(title: str, robot: Robot, clips: list[dict[str, Any]]) -> dict[str, Any]:
    """The page's data: the clips and what every clip shares (joints, limits)."""
    return {
        "title": title,
        "period_s": robot.frame_period_s,
        "joints": [j.label for j in robot.joints],
        "legs": list(robot.leg_names),
        "lower_deg": _r(np.degrees(np.asarray(robot.lower_rad)), 3),
        "upper_deg": _r(np.degrees(np.asarray(robot.upper_rad)), 3),
        "speed_limit_deg_s": _r(np.degrees(np.asarray(robot.max_speed_rad_s)), 3),
        "clips": clips,
    }
