"""Clearance: neighbouring legs, each tibia and the body, a swinging foot and the ground.

Robot file ``safety``: every link is a capsule of ``link_radius_mm`` around its segment
(coxa: mount to femur joint, femur: to the knee, tibia: to the foot). Checked at every
frame and at 3 points between frames (joint angles interpolated linearly, so a fast swing
cannot pass through):

- :class:`LegClearance` (``clearance``): each pair of neighbouring legs (LF-LM, LM-LR,
  RF-RM, RM-RR, LF-RF, LR-RR; all 9 link pairs) and each tibia against the body box. It
  needs the angles only, so an export folder is checked too.
- :class:`GroundClearance` (``ground clearance``): each swinging foot against the ground
  (except the first and last fifth of a swing's frames, where it leaves and meets the
  ground); it needs the contacts, the feet's heights and timed frames (the fifths are of
  a swing's duration, so IK samples, spaced by phase, are not checked by it).

The least is ``safety.min_clearance_mm``.
"""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np
import numpy.typing as npt

from planner.checks.check import Check, CheckError, CheckResult, Motion
from planner.model.kinematics import link_points
from planner.model.robot import Robot

__all__ = ["NEIGHBOURS", "ClearanceError", "LegClearance", "GroundClearance",
           "segment_distance", "box_distance", "body_half_mm"]

Array = npt.NDArray[np.float64]
NEIGHBOURS = (("LF", "LM"), ("LM", "LR"), ("RF", "RM"), ("RM", "RR"), ("LF", "RF"),
              ("LR", "RR"))
LINKS = ("coxa", "femur", "tibia")
_SUBSTEPS = 4


class ClearanceError(CheckError):
    """Two links, a tibia and the body, or a swinging foot and the ground come too close.

    Attributes: ``what`` (e.g. ``LF tibia - LM femur``), ``frame`` (servo frame index, a
    fraction between frames), ``distance_mm``, ``minimum_mm``.
    """

    def __init__(self, what: str, frame: float, distance_mm: float, minimum_mm: float,
                 segment: str, index_name: str = "frame") -> None:
        self.what, self.frame, self.distance_mm, self.minimum_mm = (
            what, frame, distance_mm, minimum_mm)
        ground = what.endswith("ground")
        self.check = "ground clearance" if ground else "clearance"
        self.constraint = "swing-foot ground clearance" if ground else f"clearance {what}"
        super().__init__(f"clearance: {what} {distance_mm:.2f} mm apart at {index_name} {frame:g} "
                         f"({segment}); expected at least {minimum_mm:g} mm "
                         f"(safety.min_clearance_mm)")


def segment_distance(p1: Array, q1: Array, p2: Array, q2: Array) -> Array:
    """Distance between segments p1-q1 and p2-q2 (..., 3) [mm] (closest points, clamped)."""
    return _distance(*(np.moveaxis(np.asarray(v, dtype=float), -1, 0)
                       for v in (p1, q1, p2, q2)))


def _distance(p1: Array, q1: Array, p2: Array, q2: Array) -> Array:
    """:func:`segment_distance` of points given component first: (3, ...) each [mm]."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2

    def dot(u: Array, v: Array) -> Array:
        out: Array = u[0] * v[0] + u[1] * v[1] + u[2] * v[2]
        return out

    a, e, f, c, b = dot(d1, d1), dot(d2, d2), dot(d2, r), dot(d1, r), dot(d1, d2)
    denom = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(denom > 1e-12, np.clip((b * f - c * e) / denom, 0.0, 1.0), 0.0)
        t = np.where(e > 1e-12, (b * s + f) / e, 0.0)
        s = np.where(t < 0, np.where(a > 1e-12, np.clip(-c / a, 0, 1), 0.0), s)
        s = np.where(t > 1, np.where(a > 1e-12, np.clip((b - c) / a, 0, 1), 0.0), s)
    t = np.clip(t, 0.0, 1.0)
    gap = (p1 + s * d1) - (p2 + t * d2)
    dist: Array = np.sqrt(dot(gap, gap))
    return dist


def _pair_distances(pts: Array, first: npt.NDArray[np.intp], second: npt.NDArray[np.intp]
                    ) -> Array:
    """Distances [mm] (pairs, points) between links ``first[k]`` and ``second[k]``.

    A link is ``3 leg + link`` of ``pts`` (points, 6, 4, 3).
    """
    n = pts.shape[0]
    # component first, then link, then point: each end set is one take of whole rows
    start = np.ascontiguousarray(np.moveaxis(pts[:, :, :3].reshape(n, 18, 3), 0, -1)
                                 .transpose(1, 0, 2))                  # (3, links, points)
    end = np.ascontiguousarray(np.moveaxis(pts[:, :, 1:].reshape(n, 18, 3), 0, -1)
                               .transpose(1, 0, 2))
    return _distance(np.take(start, first, axis=1), np.take(end, first, axis=1),
                     np.take(start, second, axis=1), np.take(end, second, axis=1))


def box_distance(points: Array, half: Array) -> Array:
    """Distance (...) [mm] of points (..., 3) from a centred box of half-extents (3,)."""
    outside = np.maximum(np.abs(points) - half, 0.0)
    dist: Array = np.linalg.norm(outside, axis=-1)
    return dist


def body_half_mm(robot: Robot) -> Array:
    """The body box (3,) [mm]: the robot file's, or the MuJoCo model's from the mounts."""
    if robot.safety.body_half_mm is not None:
        return np.array(robot.safety.body_half_mm, dtype=float)
    xs = [abs(float(leg.mount_mm[0])) for leg in robot.legs]
    ys = [abs(float(leg.mount_mm[1])) for leg in robot.legs]
    return np.array([max(xs), max(min(ys), 20.0), 20.0])


def _dense(angles: Array) -> tuple[Array, Array]:
    """Angles at every frame and _SUBSTEPS-1 points between, with their frame numbers."""
    n = angles.shape[0]
    if n < 2:
        return angles, np.zeros(n)
    u = np.linspace(0.0, 1.0, _SUBSTEPS, endpoint=False)
    a, b = angles[:-1, None, :], angles[1:, None, :]
    mid = (a + (b - a) * u[None, :, None]).reshape(-1, angles.shape[1])
    frames = (np.arange(n - 1)[:, None] + u[None, :]).reshape(-1)
    return np.vstack([mid, angles[-1:]]), np.append(frames, n - 1)


def _findings(motion: Motion, found: list[tuple[str, float, float, str]]
              ) -> tuple[CheckError, ...]:
    minimum = motion.robot.safety.min_clearance_mm
    return tuple(ClearanceError(what, round(frame, 2), dist, minimum,
                                motion.segment_at(frame) + " segment", motion.index_name)
                 for _name, dist, frame, what in found if dist < minimum)


class LegClearance(Check):
    """Neighbouring legs' capsules and each tibia against the body box (angles only)."""

    name: ClassVar[str] = "clearance"

    def run(self, motion: Motion) -> CheckResult:
        """Least distance [mm] per leg pair (``LF-LM``) and per tibia (``LF-body``)."""
        robot = motion.robot
        angles = np.asarray(motion.angles_rad)
        if motion.loop is not None:      # the loop's seam: its last frame, then its first
            angles = np.vstack([angles, angles[motion.loop[0]:motion.loop[0] + 1]])
        q, frames = _dense(angles)
        frames = np.minimum(frames, motion.frames - 1)
        pts = link_points(q, robot)
        r = robot.safety.link_radius_mm
        names = robot.leg_names
        found: list[tuple[str, float, float, str]] = []
        # every link of each neighbouring pair against every link of the other, at once
        pairs = [(names.index(a), names.index(b)) for a, b in NEIGHBOURS]
        ii, jj, la, lb = (np.array(v, dtype=np.intp) for v in zip(*[(i, j, x, y) for i, j in pairs
                                                     for x in range(3) for y in range(3)],
                                                   strict=True))
        d = _pair_distances(pts, 3 * ii + la, 3 * jj + lb) - 2 * r      # (54, points)
        ks = np.argmin(d, axis=1)
        best_d = d[np.arange(d.shape[0]), ks]
        for n, (a, b) in enumerate(NEIGHBOURS):
            part = slice(9 * n, 9 * n + 9)
            m = 9 * n + int(np.argmin(best_d[part]))
            found.append((f"{a}-{b}", float(best_d[m]), float(frames[ks[m]]),
                          f"{a} {LINKS[la[m]]} - {b} {LINKS[lb[m]]}"))
        half = body_half_mm(robot)
        u = np.linspace(0.0, 1.0, 9)
        knee, foot = pts[:, :, 2], pts[:, :, 3]                        # (points, 6, 3)
        along = knee[:, :, None] + (foot - knee)[:, :, None] * u[None, None, :, None]
        body = box_distance(along, half).min(axis=2) - r               # (points, 6)
        for i, name in enumerate(names):
            k = int(np.argmin(body[:, i]))
            found.append((f"{name}-body", float(body[k, i]), float(frames[k]),
                          f"{name} tibia - body"))
        return CheckResult(self.name, {name: dist for name, dist, _, _ in found},
                           _findings(motion, found))


def _mid_swing(contact: npt.NDArray[np.bool_]) -> npt.NDArray[np.bool_]:
    """(n, 6) frames in the middle three fifths of each swing (contact False runs)."""
    out = np.zeros_like(contact)
    for i in range(contact.shape[1]):
        k = 0
        n = contact.shape[0]
        while k < n:
            if contact[k, i]:
                k += 1
                continue
            end = k
            while end < n and not contact[end, i]:
                end += 1
            length = end - k
            lo, hi = k + int(math.ceil(0.2 * length)), end - int(math.ceil(0.2 * length))
            out[lo:hi, i] = True
            k = end
    return out


class GroundClearance(Check):
    """Each swinging foot above the ground, in the middle three fifths of its swing."""

    name: ClassVar[str] = "ground clearance"
    needs: ClassVar[frozenset[str]] = frozenset({"contact", "foot_height_mm", "period_s"})

    def run(self, motion: Motion) -> CheckResult:
        """Least height [mm] of each leg's swinging foot (``LF-ground``; inf: never swings)."""
        swing = _mid_swing(np.asarray(motion.known("contact")))
        heights = np.asarray(motion.known("foot_height_mm"))
        found: list[tuple[str, float, float, str]] = []
        for i, name in enumerate(motion.robot.leg_names):
            h = np.where(swing[:, i], heights[:, i], np.inf)
            k = int(np.argmin(h))
            found.append((f"{name}-ground", float(h[k]) if np.isfinite(h[k]) else math.inf,
                          float(k), f"{name} swinging foot - ground"))
        return CheckResult(self.name, {name: dist for name, dist, _, _ in found},
                           _findings(motion, found))
