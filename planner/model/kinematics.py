"""Forward kinematics of a 3-DOF leg and the body <-> leg frame transforms.

Joint conventions (README "Frames and conventions"):

- coxa ``q0``: rotation about the leg frame's z axis, positive counter-clockwise seen from
  above; zero points the leg along the leg frame's x axis.
- femur ``q1``: elevation of the femur above the horizontal, positive up.
- tibia ``q2``: zero when the tibia is perpendicular to the femur (pointing down when the
  femur is level); positive opens the knee (the foot swings outward).

So the tibia's elevation is ``q1 + q2 - pi/2`` and, with ``L1, L2, L3`` the coxa, femur and
tibia lengths (mm)::

    r = L1 + L2 cos(q1) + L3 sin(q1 + q2)        # horizontal reach from the coxa axis
    z =      L2 sin(q1) - L3 cos(q1 + q2)
    foot_leg = (r cos q0, r sin q0, z)
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

from planner.model.robot import Leg, Robot

Array = npt.NDArray[np.float64]
_TWO_PI = 2.0 * np.pi


def cos_sin(angle_rad: Any) -> tuple[Array, Array]:
    """``(cos q, sin q)`` of a numpy array from one tangent of the half angle.

    With ``t = tan(q / 2)`` and ``u = 2 / (1 + t^2)``: ``cos q = u - 1``, ``sin q = t u``
    (exact identities; within a few 1e-16 of ``np.cos``/``np.sin``). numpy's ``tan`` is
    vectorised where its float64 ``cos`` and ``sin`` are not, so this is about three times
    faster for the arrays the IK verifies.
    """
    t = np.tan(np.multiply(angle_rad, 0.5))
    u = t * t
    if not isinstance(u, np.ndarray):  # a scalar: no arrays to work in place
        u = 2.0 / (1.0 + u)
        return u - 1.0, t * u
    u += 1.0
    np.divide(2.0, u, out=u)
    t *= u
    u -= 1.0
    return u, t


def foot_terms(q0: Any, q1: Any, q2: Any, l1: Any, l2: Any, l3: Any,
               cos_sin_of: Callable[[Any], tuple[Any, Any]] = cos_sin
               ) -> tuple[Any, Any, Any]:
    """Foot (x, y, z) in the leg frame from joint angles; numpy (default) or CasADi values.

    ``cos_sin_of(q)`` returns ``(cos q, sin q)``.
    """
    c0, s0 = cos_sin_of(q0)
    c1, s1 = cos_sin_of(q1)
    c12, s12 = cos_sin_of(q1 + q2)
    r = l1 + l2 * c1 + l3 * s12
    return r * c0, r * s0, l2 * s1 - l3 * c12


def knee_terms(q0: Any, q1: Any, l1: Any, l2: Any,
               cos_sin_of: Callable[[Any], tuple[Any, Any]] = cos_sin
               ) -> tuple[Any, Any, Any]:
    """Knee (x, y, z) in the leg frame; numpy (default) or CasADi values."""
    c0, s0 = cos_sin_of(q0)
    c1, s1 = cos_sin_of(q1)
    r = l1 + l2 * c1
    return r * c0, r * s0, l2 * s1


def fk_leg(angles_rad: npt.ArrayLike, links_mm: tuple[float, float, float]) -> Array:
    """Foot positions in the leg frame.

    Args:
        angles_rad: (n, 3) or (3,) joint angles coxa, femur, tibia [rad].
        links_mm: (coxa, femur, tibia) lengths [mm].

    Returns:
        (n, 3) or (3,) foot positions [mm], leg frame.

    """
    q = np.asarray(angles_rad, dtype=float)
    x, y, z = foot_terms(q[..., 0], q[..., 1], q[..., 2], *links_mm)
    return np.stack([x, y, z], axis=-1)


def knee_leg(angles_rad: npt.ArrayLike, links_mm: tuple[float, float, float]) -> Array:
    """Knee positions (n, 3) in the leg frame [mm] for (n, 3) angles [rad]."""
    q = np.asarray(angles_rad, dtype=float)
    x, y, z = knee_terms(q[..., 0], q[..., 1], links_mm[0], links_mm[1])
    return np.stack([x, y, z], axis=-1)


def rot_z(angle_rad: float) -> Array:
    """(3, 3) rotation by ``angle_rad`` about z (counter-clockwise seen from above).

    Written out rather than through scipy's ``Rotation``, which rounds differently in the
    last bit: the hot leg-frame transforms keep their exact historical values.
    """
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotation_rpy(rpy_rad: npt.ArrayLike) -> Array:
    """(3, 3) rotation ``Rz(yaw) Ry(pitch) Rx(roll)`` for (roll, pitch, yaw) [rad]."""
    r, p, y = (float(v) for v in np.asarray(rpy_rad, dtype=float))
    cr, sr, cp, sp, cy, sy = (math.cos(r), math.sin(r), math.cos(p), math.sin(p),
                              math.cos(y), math.sin(y))
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    matrix: Array = rz @ ry @ rx
    return matrix


def yaw_roll_pitch(quat_wxyz: npt.ArrayLike) -> tuple[float, float, float]:
    """(yaw, roll, pitch) [rad] of a unit quaternion (w, x, y, z), as ``rotation_rpy``."""
    from scipy.spatial.transform import Rotation  # only the physics check needs it

    w, x, y, z = np.asarray(quat_wxyz, dtype=float)
    yaw, pitch, roll = Rotation.from_quat([x, y, z, w]).as_euler("ZYX")
    return float(yaw), float(roll), float(pitch)


def leg_to_body(points_leg_mm: npt.ArrayLike, leg: Leg) -> Array:
    """Points (..., 3) from ``leg``'s frame to the body frame [mm]."""
    p = np.asarray(points_leg_mm, dtype=float)
    return p @ rot_z(leg.mount_yaw_rad).T + leg.mount_mm


def body_to_leg(points_body_mm: npt.ArrayLike, leg: Leg) -> Array:
    """Points (..., 3) from the body frame to ``leg``'s frame [mm]."""
    p = np.asarray(points_body_mm, dtype=float)
    return (p - leg.mount_mm) @ rot_z(leg.mount_yaw_rad)


def fk_body(angles_rad: npt.ArrayLike, leg: Leg) -> Array:
    """Foot positions (n, 3) in the body frame [mm] for (n, 3) joint angles [rad]."""
    return leg_to_body(fk_leg(angles_rad, leg.links_mm), leg)


def wrap_angle(angle_rad: npt.ArrayLike) -> Array:
    """Angles wrapped into [-pi, pi) (to round-off)."""
    a = np.asarray(angle_rad, dtype=float)
    return a - _TWO_PI * np.floor((a + np.pi) * (1.0 / _TWO_PI))


def link_points(angles_rad: npt.ArrayLike, robot: Robot) -> Array:
    """(n, 6, 4, 3) body-frame points [mm]: mount, femur joint, knee, foot of each leg."""
    q = np.asarray(angles_rad, dtype=float).reshape(-1, 6, 3)
    out = np.empty(q.shape[:2] + (4, 3))
    for i, leg in enumerate(robot.legs):
        l1, l2, l3 = leg.links_mm
        q0, q1, q2 = q[:, i, 0], q[:, i, 1], q[:, i, 2]
        c0, s0 = np.cos(q0), np.sin(q0)
        r_knee = l1 + l2 * np.cos(q1)
        r_foot = r_knee + l3 * np.sin(q1 + q2)
        z_knee = l2 * np.sin(q1)
        z_foot = z_knee - l3 * np.cos(q1 + q2)
        zero = np.zeros_like(q0)
        pts = np.stack([np.stack([zero, zero, zero], -1),
                        np.stack([l1 * c0, l1 * s0, zero], -1),
                        np.stack([r_knee * c0, r_knee * s0, z_knee], -1),
                        np.stack([r_foot * c0, r_foot * s0, z_foot], -1)], axis=1)
        out[:, i] = pts @ rot_z(leg.mount_yaw_rad).T + leg.mount_mm
    return out


def angle_distance_sq(a: npt.ArrayLike, b: npt.ArrayLike, axis: int = -1,
                      work: Array | None = None) -> Array:
    """Sum over ``axis`` (the joints) of squared wrapped differences [rad^2].

    The paper's nearness of two poses; ``a`` and ``b`` broadcast, and each difference is
    taken the short way round the circle. ``work``, when given, is a float array of the
    broadcast shape used for the intermediate values (no large temporaries).
    """
    d = np.subtract(a, b, out=work)
    np.abs(d, out=d)
    if not np.fmax.reduce(d, axis=None, initial=0.0) <= 2 * np.pi:   # NaN ignored here
        np.fmod(d, 2 * np.pi, out=d)
    np.minimum(d, np.subtract(2 * np.pi, d), out=d)
    d *= d
    d = np.moveaxis(d, axis, 0)
    total = d[0].copy()
    for k in range(1, d.shape[0]):
        total += d[k]
    return total
