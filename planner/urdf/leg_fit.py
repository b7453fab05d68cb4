"""A URDF leg as hexaplan's coxa-femur-tibia leg: mount, links, and each joint's angle map.

hexaplan's leg (docs/conventions.md) turns its coxa about the body's z axis, and its femur
and tibia about one horizontal axis, perpendicular to the leg's vertical plane through the
coxa axis, with the foot in that plane. A URDF leg is that leg when, in the root link's
frame at the URDF's zero angles, its coxa axis is vertical, its femur and tibia axes are
horizontal and parallel, and its foot lies in the plane through the coxa axis
perpendicular to them; rpy chains, fixed joints between, negative axes and zero angles of
any kind then map to it, each hexaplan angle being ``sign * urdf_angle + offset``. The fit
is then proved: FK of the fitted leg equals the URDF chain's at random joint vectors
inside the limits (:data:`FIT_TOLERANCE_MM`), which also catches what no rule above names
(a mimic joint that moves the foot).

Lengths: metres in the URDF, mm here on; angles rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import numpy.typing as npt

from planner.model.kinematics import fk_leg, rot_z
from planner.urdf.leg_chains import LegChain
from planner.urdf.urdf_source import UrdfJoint, UrdfModel

__all__ = ["FittedLeg", "fit_leg", "chain_fk", "FIT_TOLERANCE_MM", "AXIS_TOLERANCE"]

Array = npt.NDArray[np.float64]
#: Largest foot difference [mm] between the URDF chain and the fitted leg, at any of
#: :data:`FIT_SAMPLES` random joint vectors inside the limits.
FIT_TOLERANCE_MM = 1e-3
FIT_SAMPLES = 256
#: Largest sine of an axis' tilt from where hexaplan's leg has it.
AXIS_TOLERANCE = 1e-6
#: Shortest femur and tibia a robot file takes [mm].
MIN_LINK_MM = 1.0
_Z = np.array([0.0, 0.0, 1.0])


def _rotations(axis: Array, angles: Array) -> Array:
    """(n, 4, 4) rotations by ``angles`` (n,) about the unit ``axis`` (Rodrigues)."""
    a = axis / np.linalg.norm(axis)
    k = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    c, s = np.cos(angles)[:, None, None], np.sin(angles)[:, None, None]
    out = np.tile(np.eye(4), (angles.shape[0], 1, 1))
    out[:, :3, :3] = c * np.eye(3) + s * k + (1 - c) * np.outer(a, a)
    return out


def _motion(joint: UrdfJoint, angles: Array) -> Array:
    """(n, 4, 4) the joint's motion at ``angles`` (n,) (a rotation, or a prismatic slide)."""
    if joint.kind == "prismatic":
        out = np.tile(np.eye(4), (angles.shape[0], 1, 1))
        out[:, :3, 3] = angles[:, None] * joint.axis / np.linalg.norm(joint.axis)
        return out
    return _rotations(joint.axis, angles)


def _frames(chain: LegChain, q: Array) -> tuple[Array, list[Array]]:
    """(n, 4, 4) the foot frame and each moving joint's frame, for URDF angles ``q`` (n, 3)."""
    n = q.shape[0]
    value = {j.name: q[:, k] for k, j in enumerate(chain.moving)}
    t = np.tile(np.eye(4), (n, 1, 1))
    at: list[Array] = []
    for j in chain.path:
        t = t @ j.origin
        if j.kind == "fixed":
            continue
        if j.mimic is not None:
            master, mult, off = j.mimic
            angle = mult * value[master] + off
        else:
            at.append(t.copy())
            angle = value[j.name]
        t = t @ _motion(j, angle)
    tip = np.eye(4)
    tip[:3, 3] = chain.tip_m
    return t @ tip, at


def chain_fk(chain: LegChain, q: npt.ArrayLike) -> Array:
    """(n, 3) the foot in the root link's frame [m] for URDF joint angles ``q`` (n, 3) [rad]."""
    foot, _ = _frames(chain, np.atleast_2d(np.asarray(q, dtype=float)))
    out: Array = foot[:, :3, 3]
    return out


@dataclass(frozen=True)
class FittedLeg:
    """A URDF leg as hexaplan's: ``hexaplan_angle = signs * urdf_angle + offsets_rad``.

    Attributes:
        chain: the URDF leg.
        mount_mm: (3,) the coxa axis at the femur axis' height, body frame [mm].
        yaw_rad: the leg's direction at coxa angle zero (the URDF's zero).
        links_mm: (coxa, femur, tibia) lengths [mm].
        signs: (3,) +1 or -1 per joint.
        offsets_rad: (3,) per joint [rad].
        limits_rad: (3, 2) each joint's (lower, upper) in hexaplan's angles [rad].
        worst_mm: the largest foot difference the fit's proof found [mm].
    """

    chain: LegChain
    mount_mm: Array
    yaw_rad: float
    links_mm: tuple[float, float, float]
    signs: tuple[int, int, int]
    offsets_rad: tuple[float, float, float]
    limits_rad: Array
    worst_mm: float

    def hexaplan_angles(self, urdf_q: npt.ArrayLike) -> Array:
        """(n, 3) hexaplan's angles [rad] of URDF angles (n, 3) [rad]."""
        q: Array = np.asarray(urdf_q, dtype=float) * np.array(self.signs) + np.array(
            self.offsets_rad)
        return q

    def foot_body_mm(self, hexaplan_q: npt.ArrayLike) -> Array:
        """(n, 3) the fitted leg's foot in the body frame [mm] (docs/conventions.md FK)."""
        leg = fk_leg(np.atleast_2d(np.asarray(hexaplan_q, dtype=float)), self.links_mm)
        out: Array = leg @ rot_z(self.yaw_rad).T + self.mount_mm
        return out


def _tilt(model: UrdfModel, joint: UrdfJoint, axis: Array, want: str) -> None:
    raise model.error(joint.line, f"joint {joint.name}.axis", [round(float(v), 6) for v in axis],
                      want, problem=f"its axis in the root link's frame is "
                                    f"({', '.join(f'{v:.4g}' for v in axis)})")


def fit_leg(model: UrdfModel, chain: LegChain) -> FittedLeg:
    """Hexaplan's leg for ``chain``, proved by FK at random joint vectors in the limits.

    Raises:
        UrdfError: an axis where hexaplan's leg has none, a foot out of the leg's plane,
            or a chain whose FK the fitted leg does not reproduce; naming the joint.
    """
    coxa, femur, tibia = chain.moving
    _, at = _frames(chain, np.zeros((1, 3)))
    frames = [f[0] for f in at]
    foot = chain_fk(chain, np.zeros((1, 3)))[0] * 1000.0
    axes = [frames[k][:3, :3] @ (j.axis / np.linalg.norm(j.axis))
            for k, j in enumerate(chain.moving)]
    points = [frames[k][:3, 3] * 1000.0 for k in range(3)]
    if abs(abs(float(axes[0] @ _Z)) - 1.0) > AXIS_TOLERANCE:
        _tilt(model, coxa, axes[0], "a vertical coxa axis (hexaplan's coxa turns about the "
              "body's z axis)")
    if abs(float(axes[1] @ _Z)) > AXIS_TOLERANCE:
        _tilt(model, femur, axes[1], "a horizontal femur axis at the URDF's zero angles")
    a1 = axes[1] / np.linalg.norm(axes[1])
    if abs(abs(float(axes[2] @ a1)) - 1.0) > AXIS_TOLERANCE:
        _tilt(model, tibia, axes[2], "a tibia axis parallel to the femur's")
    c = points[0]
    u = np.cross(a1, _Z)
    u /= np.linalg.norm(u)
    p1 = points[1] - ((points[1] - c) @ a1) * a1
    p2 = points[2] - ((points[2] - c) @ a1) * a1
    reach = float((p1 - c) @ u)
    if reach < 0 or (abs(reach) < 1e-9 and float((foot - c) @ u) < 0):
        u, reach = -u, -reach
    lateral = float((foot - c) @ a1)
    if abs(lateral) > FIT_TOLERANCE_MM and chain.tip_from != "the link's origin" \
            and "moved" not in chain.tip_from:
        # a geometry's end beside the leg's plane: taken in the plane, and said
        tip_frame, _ = _frames(chain, np.zeros((1, 3)))
        along = tip_frame[0, :3, :3].T @ a1
        moved = replace(chain, tip_m=chain.tip_m - lateral / 1000.0 * along,
                        tip_from=f"{chain.tip_from}, moved {abs(lateral):.4g} mm into the "
                                 "leg's plane")
        return fit_leg(model, moved)
    if abs(lateral) > FIT_TOLERANCE_MM:
        raise model.error(tibia.line, f"joint {tibia.name}", round(lateral, 6),
                          "the foot in the plane of the coxa axis and the leg (hexaplan's "
                          "legs have no sideways offset)",
                          problem=f"the foot (link {chain.foot}) is {lateral:.4g} mm beside "
                                  "that plane")
    n = np.cross(u, _Z)                 # the axis about which hexaplan's femur angle rises
    def r_of(p: Array) -> float:
        return float((p - c) @ u)
    def z_of(p: Array) -> float:
        return float(p[2] - p1[2])
    femur_r, femur_z = r_of(p2) - reach, z_of(p2)
    tibia_r, tibia_z = r_of(foot) - r_of(p2), z_of(foot) - z_of(p2)
    rise = math.atan2(femur_z, femur_r)                # femur elevation at the URDF's zero
    swing = math.atan2(tibia_r, -tibia_z)              # tibia from straight down, ditto
    signs = (round(float(axes[0] @ _Z)), round(float(a1 @ n)),
             round(float(axes[2] @ n)))
    offsets = (0.0, rise, swing - rise)
    for joint, length, part in ((femur, math.hypot(femur_r, femur_z), "femur"),
                                (tibia, math.hypot(tibia_r, tibia_z), "tibia")):
        if length < MIN_LINK_MM:
            raise model.error(joint.line, f"joint {joint.name}", round(length, 6),
                              f"a {part} of at least {MIN_LINK_MM:g} mm to the next joint or "
                              "the foot (a foot link below the tibia, or name one)",
                              problem=f"its {part} is {length:.3g} mm long (foot: link "
                                      f"{chain.foot})")
    limits = np.array([sorted((s * j.lower + o, s * j.upper + o))  # type: ignore[operator]
                       for s, o, j in zip(signs, offsets, chain.moving, strict=True)])
    limits.setflags(write=False)
    mount = np.array([c[0], c[1], p1[2]])
    mount.setflags(write=False)
    fitted = FittedLeg(chain, mount, math.atan2(u[1], u[0]),
                       (reach, math.hypot(femur_r, femur_z), math.hypot(tibia_r, tibia_z)),
                       signs, offsets, limits, 0.0)
    return _proved(model, fitted)


def _proved(model: UrdfModel, fitted: FittedLeg) -> FittedLeg:
    chain = fitted.chain
    rng = np.random.default_rng(0)
    lo = np.array([j.lower for j in chain.moving], dtype=float)
    hi = np.array([j.upper for j in chain.moving], dtype=float)
    q = np.vstack([lo, hi, rng.uniform(lo, hi, size=(FIT_SAMPLES, 3))])
    urdf_mm = chain_fk(chain, q) * 1000.0
    ours = fitted.foot_body_mm(fitted.hexaplan_angles(q))
    gap = np.linalg.norm(urdf_mm - ours, axis=1)
    k = int(np.argmax(gap))
    if gap[k] > FIT_TOLERANCE_MM:
        last = chain.path[-1]
        raise model.error(last.line, f"joint {last.name}", [round(float(v), 4) for v in q[k]],
                          f"a coxa-femur-tibia leg (within {FIT_TOLERANCE_MM:g} mm)",
                          problem=f"the leg to link {chain.foot} is no coxa-femur-tibia "
                                  f"chain: its foot is {gap[k]:.4g} mm from the fitted leg's "
                                  f"at joint angles ({', '.join(f'{v:.4g}' for v in q[k])}) "
                                  "rad (a mimic joint that moves the foot?)")
    return FittedLeg(chain, fitted.mount_mm, fitted.yaw_rad, fitted.links_mm, fitted.signs,
                     fitted.offsets_rad, fitted.limits_rad, float(np.max(gap)))
