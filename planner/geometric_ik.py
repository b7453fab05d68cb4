"""The paper's geometric inverse kinematics (eqs. 1-8), vectorised over targets.

For a target ``(x, y, z)`` in the leg frame (the paper's frame: its ``y`` is our ``x``, the
outward reach, its ``x`` our ``y``, its ``z`` our ``-z``)::

    A  = sqrt(x^2 + y^2)                         (1)  horizontal distance from the coxa axis
    r  = A - L1                                       horizontal distance from the femur joint
    B  = sqrt(r^2 + z^2)                         (2)  femur joint to foot
    phi1 = atan2(r, -z)                          (3)  between the downward vertical and B
    phi2 = acos((L2^2 + B^2 - L3^2) / (2 L2 B))  (4)  between the femur and B
    q0 = atan2(y, x)                             (5)
    q1 = phi1 + s * phi2 - 90 deg                (6)  s = +1 knee up, -1 knee down
    gamma = acos((L2^2 + L3^2 - B^2) / (2 L2 L3))(7)  inner knee angle
    q2 = s * (gamma - 90 deg) + (1 - s) * 90 deg      (so q2 = 0 at a right-angled knee)
    |L2 - L3| <= B <= L2 + L3                    (8)  reachability (too close / too far)

Each target has up to four solutions: coxa pointing at the foot (``front``) or away from it
(``back``, ``A`` negative), each knee up or knee down. The joint-limit filter keeps those
inside the limits, and the paper's rule picks the one closest to the previous solution.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from planner.errors import UnreachableTargetError
from planner.kinematics import fk_leg, wrap_angle
from planner.robot import Leg

Array = npt.NDArray[np.float64]

#: Solution branches in candidate order: (coxa side, knee).
BRANCHES: tuple[tuple[str, str], ...] = (
    ("front", "knee up"), ("front", "knee down"), ("back", "knee up"), ("back", "knee down"))


@dataclass(frozen=True)
class Candidates:
    """All geometric IK solutions of n targets.

    Attributes:
        angles_rad: (n, 4, 3) joint angles per branch (NaN where the branch does not exist).
        reachable: (n, 4) the branch exists (eq. 8 holds and the target is off the axis).
        within_limits: (n, 4) the branch exists and all three joints are inside the limits.
        distance_mm: (n, 2) femur-joint-to-foot distance B for the front and back coxa.

    """

    angles_rad: Array
    reachable: npt.NDArray[np.bool_]
    within_limits: npt.NDArray[np.bool_]
    distance_mm: Array


@dataclass(frozen=True)
class IKSolution:
    """Chosen solutions of a target sequence.

    Attributes:
        angles_rad: (n, 3) joint angles [rad]; NaN where ``ok`` is False.
        branch: (n,) index into :data:`BRANCHES`; -1 where ``ok`` is False.
        ok: (n,) a solution inside the limits exists.
        residual_mm: (n,) |FK(angles) - target| [mm]; NaN where ``ok`` is False.

    """

    angles_rad: Array
    branch: npt.NDArray[np.int64]
    ok: npt.NDArray[np.bool_]
    residual_mm: Array


def _freeze(*arrays: np.ndarray) -> None:
    for a in arrays:
        a.setflags(write=False)


def candidates(targets_leg_mm: npt.ArrayLike, leg: Leg) -> Candidates:
    """Every geometric solution of (n, 3) leg-frame targets [mm] (eqs. 1-8)."""
    p = np.atleast_2d(np.asarray(targets_leg_mm, dtype=float))
    l1, l2, l3 = leg.links_mm
    x, y, z = p[:, 0], p[:, 1], p[:, 2]
    a = np.hypot(x, y)                                         # (1)
    out = np.full((p.shape[0], 4, 3), np.nan)
    reach = np.zeros((p.shape[0], 4), dtype=bool)
    dist = np.empty((p.shape[0], 2))
    off_axis = a > 1e-9
    for side, sign_a in enumerate((1.0, -1.0)):
        r = sign_a * a - l1
        b = np.hypot(r, z)                                     # (2)
        dist[:, side] = b
        ok = off_axis & (b <= l2 + l3) & (b >= abs(l2 - l3)) & (b > 0)   # (8)
        with np.errstate(invalid="ignore", divide="ignore"):
            phi1 = np.arctan2(r, -z)                           # (3)
            phi2 = np.arccos(np.clip((l2**2 + b**2 - l3**2) / (2 * l2 * b), -1, 1))  # (4)
            gamma = np.arccos(np.clip((l2**2 + l3**2 - b**2) / (2 * l2 * l3), -1, 1))  # (7)
        q0 = np.arctan2(y, x) + (0.0 if sign_a > 0 else np.pi)  # (5)
        for k, s in enumerate((1.0, -1.0)):
            q1 = phi1 + s * phi2 - np.pi / 2                   # (6)
            q2 = s * (gamma - np.pi / 2) + (1 - s) * np.pi / 2
            col = 2 * side + k
            q = np.stack([wrap_angle(q0), wrap_angle(q1), wrap_angle(q2)], axis=-1)
            out[:, col] = np.where(ok[:, None], q, np.nan)
            reach[:, col] = ok
    lo, hi = leg.lower_rad, leg.upper_rad
    with np.errstate(invalid="ignore"):
        inside = reach & np.all((out >= lo - 1e-12) & (out <= hi + 1e-12), axis=-1)
    _freeze(out, reach, inside, dist)
    return Candidates(out, reach, inside, dist)


def _angle_distance(a: Array, b: Array) -> Array:
    return np.sum(wrap_angle(a - b) ** 2, axis=-1)


def unreachable_error(target_leg_mm: npt.ArrayLike, leg: Leg, sample: int,
                      detail: str = "") -> UnreachableTargetError:
    """Explain why a target has no solution inside the limits (too far, too close, limits)."""
    p = np.asarray(target_leg_mm, dtype=float).reshape(3)
    c = candidates(p[None, :], leg)
    l1, l2, l3 = leg.links_mm
    lo_r, hi_r = abs(l2 - l3), l2 + l3
    b_front = float(c.distance_mm[0, 0])
    target = (float(p[0]), float(p[1]), float(p[2]))
    if not c.reachable[0].any():
        b = b_front
        if np.hypot(p[0], p[1]) <= 1e-9:
            return UnreachableTargetError(leg.name, sample, target, "on the coxa axis",
                                          (lo_r, hi_r), b, 0.0, detail)
        if b > hi_r:
            return UnreachableTargetError(leg.name, sample, target, "too far",
                                          (lo_r, hi_r), b, b - hi_r, detail)
        return UnreachableTargetError(leg.name, sample, target, "too close",
                                      (lo_r, hi_r), b, lo_r - b, detail)
    lo, hi = leg.lower_rad, leg.upper_rad
    q = c.angles_rad[0][c.reachable[0]]
    excess = np.max(np.maximum(lo - q, q - hi), axis=-1)
    best = int(np.argmin(excess))
    worst_joint = int(np.argmax(np.maximum(lo - q[best], q[best] - hi)))
    names = ("coxa", "femur", "tibia")
    msg = f"nearest branch needs {names[worst_joint]} {np.degrees(q[best, worst_joint]):.3f} deg"
    if detail:
        msg = f"{msg}; {detail}"
    return UnreachableTargetError(leg.name, sample, target, "outside joint limits",
                                  (lo_r, hi_r), b_front, float(np.degrees(excess[best])), msg)


def solve(targets_leg_mm: npt.ArrayLike, leg: Leg, previous_rad: npt.ArrayLike | None = None,
          *, chain: bool = True, strict: bool = True) -> IKSolution:
    """Geometric IK of (n, 3) leg-frame targets [mm], nearest the previous solution.

    Args:
        targets_leg_mm: (n, 3) targets in the leg frame [mm].
        leg: the leg.
        previous_rad: (3,) angles before the first target [rad]; default all zero.
        chain: True: each sample's previous is the sample before (a trajectory); False:
            every target is compared with ``previous_rad`` (independent targets).
        strict: raise :class:`UnreachableTargetError` on the first target without a
            solution inside the limits; False: mark it in ``ok`` and go on.

    Returns:
        The chosen solutions (see :class:`IKSolution`).

    """
    p = np.atleast_2d(np.asarray(targets_leg_mm, dtype=float))
    n = p.shape[0]
    c = candidates(p, leg)
    prev = np.zeros(3) if previous_rad is None else np.asarray(previous_rad, dtype=float)
    bad: npt.NDArray[np.bool_] = np.logical_not(c.within_limits.any(axis=1))
    if strict and bad.any():
        i = int(np.argmax(bad))
        raise unreachable_error(p[i], leg, i)
    angles = np.full((n, 3), np.nan)
    branch = np.full(n, -1, dtype=np.int64)
    if not chain:
        d = _angle_distance(c.angles_rad, prev[None, None, :])
        d = np.where(c.within_limits, d, np.inf)
        branch = np.where(bad, -1, np.argmin(d, axis=1))
        angles = np.where(bad[:, None], np.nan,
                          c.angles_rad[np.arange(n), np.maximum(branch, 0)])
    elif not bad.any():
        # Vectorised chain: for every sample and every branch of the sample before, the
        # nearest valid branch now; then follow those links from the first sample.
        cand = c.angles_rad
        valid = c.within_limits
        first = _angle_distance(cand[0], prev[None, :])
        first[~valid[0]] = np.inf
        link = np.zeros((n, 4), dtype=np.int64)
        if n > 1:
            d = np.sum(wrap_angle(cand[1:, None, :, :] - cand[:-1, :, None, :]) ** 2, axis=-1)
            d = np.where(valid[1:, None, :], d, np.inf)      # (n-1, previous, current)
            link[1:] = np.argmin(np.nan_to_num(d, nan=np.inf), axis=-1)
        k = int(np.argmin(first))
        chosen = [k]
        for i in range(1, n):
            k = int(link[i, k])
            chosen.append(k)
        branch = np.array(chosen, dtype=np.int64)
        angles = cand[np.arange(n), branch]
    else:
        cand = c.angles_rad
        valid = c.within_limits
        for i in range(n):
            if bad[i]:
                continue
            d = _angle_distance(cand[i], prev[None, :])
            d[~valid[i]] = np.inf
            k = int(np.argmin(d))
            branch[i] = k
            angles[i] = cand[i, k]
            prev = angles[i]
    residual = np.linalg.norm(fk_leg(angles, leg.links_mm) - p, axis=1)
    ok: npt.NDArray[np.bool_] = np.logical_not(bad)
    _freeze(angles, branch, ok, residual)
    return IKSolution(angles, branch, ok, residual)
