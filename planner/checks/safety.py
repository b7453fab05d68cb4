"""Safety of a plan: clearance between legs, body and ground, and quasi-static torques.

Clearance (robot file ``safety``): every link is a capsule of ``link_radius_mm`` around
its segment (coxa: mount to femur joint, femur: to the knee, tibia: to the foot). Checked
at every frame and at 3 points between frames (joint angles interpolated linearly, so a
fast swing cannot pass through): each pair of neighbouring legs (LF-LM, LM-LR, RF-RM,
RM-RR, LF-RF, LR-RR; all 9 link pairs), each tibia against the body box, and each
swinging foot against the ground (except the first and last fifth of a swing, where it
leaves and meets the ground).

Torque: the robot's weight (body and legs, ``g`` = 9.81 m/s²) is shared among the feet on
the ground by the least-norm force split that balances force and moment about the centre
of mass; where that asks a foot to pull or to slip beyond ``friction``, the split is
solved again with non-negative normal forces inside the friction pyramid (SLSQP). Each
joint's torque is ``J^T f`` of its foot force plus its links' own weight (coxa 20 %, femur
and tibia 40 % of the leg mass, at the link midpoints), in N m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from gaits.infra.errors import HexaplanError
from planner.checks.torques import joint_torques
from planner.model.kinematics import link_points
from planner.model.robot import Robot

__all__ = ["NEIGHBOURS", "ClearanceError", "TorqueError", "SafetyReport",
           "segment_distance", "box_distance", "check_safety"]

Array = npt.NDArray[np.float64]
NEIGHBOURS = (("LF", "LM"), ("LM", "LR"), ("RF", "RM"), ("RM", "RR"), ("LF", "RF"),
              ("LR", "RR"))
LINKS = ("coxa", "femur", "tibia")
_SUBSTEPS = 4


class ClearanceError(HexaplanError):
    """Two links, a tibia and the body, or a swinging foot and the ground come too close.

    Attributes: ``what`` (e.g. ``LF tibia - LM femur``), ``frame`` (servo frame index, a
    fraction between frames), ``distance_mm``, ``minimum_mm``.
    """

    def __init__(self, what: str, frame: float, distance_mm: float, minimum_mm: float,
                 segment: str) -> None:
        self.what, self.frame, self.distance_mm, self.minimum_mm = (
            what, frame, distance_mm, minimum_mm)
        super().__init__(f"clearance: {what} {distance_mm:.2f} mm apart at frame {frame:g} "
                         f"({segment}); expected at least {minimum_mm:g} mm "
                         f"(safety.min_clearance_mm)")


class TorqueError(HexaplanError):
    """A quasi-static pose asks a servo for more than its stall torque x safety factor."""

    def __init__(self, joint: str, frame: int, torque_nm: float, limit_nm: float) -> None:
        self.joint, self.frame, self.torque_nm, self.limit_nm = joint, frame, torque_nm, limit_nm
        super().__init__(f"torque: {joint} needs {torque_nm:.3f} N m at frame {frame}; "
                         f"expected at most {limit_nm:.3f} N m (stall torque x "
                         f"safety.torque_safety_factor)")


def segment_distance(p1: Array, q1: Array, p2: Array, q2: Array) -> Array:
    """Distance between segments p1-q1 and p2-q2 (..., 3) [mm] (closest points, clamped)."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a = np.einsum("...i,...i", d1, d1)
    e = np.einsum("...i,...i", d2, d2)
    f = np.einsum("...i,...i", d2, r)
    c = np.einsum("...i,...i", d1, r)
    b = np.einsum("...i,...i", d1, d2)
    denom = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(denom > 1e-12, np.clip((b * f - c * e) / denom, 0.0, 1.0), 0.0)
        t = np.where(e > 1e-12, (b * s + f) / e, 0.0)
        s = np.where(t < 0, np.where(a > 1e-12, np.clip(-c / a, 0, 1), 0.0), s)
        s = np.where(t > 1, np.where(a > 1e-12, np.clip((b - c) / a, 0, 1), 0.0), s)
    t = np.clip(t, 0.0, 1.0)
    gap = (p1 + s[..., None] * d1) - (p2 + t[..., None] * d2)
    dist: Array = np.linalg.norm(gap, axis=-1)
    return dist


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


@dataclass(frozen=True)
class SafetyReport:
    """Clearances [mm] (name -> smallest over the walk) and torques of a plan.

    Attributes:
        clearance_mm: ``LF-LM``, ``LF-body``, ``LF-ground`` ... -> least distance.
        torque_nm: (n, 18) quasi-static joint torques [N m], robot-file order.
        peak: joint label -> (frame, torque [N m], fraction of the allowed torque).
        deviations: clearances or torques beyond the limits, listed (lenient plans).
    """

    clearance_mm: dict[str, float]
    torque_nm: Array
    peak: dict[str, tuple[int, float, float]]
    deviations: tuple[str, ...]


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


def _clearances(robot: Robot, angles: Array, swing: npt.NDArray[np.bool_],
                foot_height_mm: Array) -> list[tuple[str, float, float, str]]:
    """(name, least distance [mm], frame, what) per checked pair."""
    q, frames = _dense(angles)
    pts = link_points(q, robot)
    r = robot.safety.link_radius_mm
    names = robot.leg_names
    out = []
    for a, b in NEIGHBOURS:
        i, j = names.index(a), names.index(b)
        best = (math.inf, 0.0, "")
        for la in range(3):
            for lb in range(3):
                d = segment_distance(pts[:, i, la], pts[:, i, la + 1], pts[:, j, lb],
                                     pts[:, j, lb + 1]) - 2 * r
                k = int(np.argmin(d))
                if d[k] < best[0]:
                    best = (float(d[k]), float(frames[k]), f"{a} {LINKS[la]} - {b} {LINKS[lb]}")
        out.append((f"{a}-{b}", *best))
    half = body_half_mm(robot)
    u = np.linspace(0.0, 1.0, 9)
    for i, name in enumerate(names):
        knee, foot = pts[:, i, 2], pts[:, i, 3]
        along = knee[:, None] + (foot - knee)[:, None] * u[None, :, None]
        d = box_distance(along, half).min(axis=1) - r
        k = int(np.argmin(d))
        out.append((f"{name}-body", float(d[k]), float(frames[k]), f"{name} tibia - body"))
    for i, name in enumerate(names):
        h = np.where(swing[:, i], foot_height_mm[:, i], np.inf)
        k = int(np.argmin(h))
        out.append((f"{name}-ground", float(h[k]) if np.isfinite(h[k]) else math.inf,
                    float(k), f"{name} swinging foot - ground"))
    return out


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


def check_safety(robot: Robot, angles_rad: Array, contact: npt.NDArray[np.bool_],
                 foot_height_mm: Array, up_body: Array, segment_of: list[str],
                 lenient: bool = False) -> SafetyReport:
    """Clearance and torque of (n, 18) frames; beyond a limit: an error, or listed.

    ``foot_height_mm`` (n, 6): each foot's height above the ground; ``segment_of``: the
    segment name of each frame (for messages).
    """
    minimum = robot.safety.min_clearance_mm
    swing = _mid_swing(contact)
    found = _clearances(robot, angles_rad, swing, foot_height_mm)
    deviations = []
    for _name, dist, frame, what in found:
        if dist < minimum:
            seg = segment_of[min(int(frame), len(segment_of) - 1)] + " segment"
            err = ClearanceError(what, round(frame, 2), dist, minimum, seg)
            if not lenient:
                raise err
            deviations.append(str(err))
    torque = joint_torques(angles_rad, contact, robot, up_body)
    limit = np.array([j.servo.stall_torque_nm for j in robot.joints]) * \
        robot.safety.torque_safety_factor
    peak = {}
    for j, joint in enumerate(robot.joints):
        k = int(np.argmax(np.abs(torque[:, j])))
        peak[joint.label] = (k, float(abs(torque[k, j])), float(abs(torque[k, j]) / limit[j]))
    worst = max(peak, key=lambda lab: peak[lab][2])
    if peak[worst][2] > 1.0:
        k, tau, _ = peak[worst]
        err2 = TorqueError(worst, k, tau, float(limit[robot.joints.index(
            next(jt for jt in robot.joints if jt.label == worst))]))
        if not lenient:
            raise err2
        deviations.append(str(err2))
    return SafetyReport({name: dist for name, dist, _, _ in found}, torque, peak,
                        tuple(deviations))
