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
from planner.model.kinematics import angle_distance_sq, foot_terms, wrap_angle
from planner.model.robot import Leg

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


@dataclass(frozen=True)
class _Branch:
    """One branch's angles (n,) each [rad] and where it exists / is inside the limits."""

    index: int
    q: tuple[Array, Array, Array]
    reachable: npt.NDArray[np.bool_] | None   # None when pruned (not needed to choose)
    inside: npt.NDArray[np.bool_]


def _within(q: Array, lo: float, hi: float) -> npt.NDArray[np.bool_]:
    """``lo <= q <= hi`` to 1e-12 rad (False where ``q`` is NaN); (n,) for (n,) ``q``."""
    inside = np.greater_equal(q, lo - 1e-12)
    inside &= q <= hi + 1e-12
    return inside


def _wrapped(q: Array) -> Array:
    """``q`` wrapped into [-pi, pi); as it is when it already lies there (NaN kept)."""
    if np.max(np.abs(q), initial=0.0) < np.pi:   # False with a NaN: wrapped, NaN kept
        return q
    return wrap_angle(q)


def _branches(p: Array, leg: Leg, prune: bool) -> tuple[Array, list[_Branch]]:
    """Targets (3, n) by coordinate, and their branches in :data:`BRANCHES` order (eqs. 1-8).

    With ``prune``, a coxa side or knee whose joint is outside the limits for every target
    is not worked out (it could not be chosen); otherwise all four are.
    """
    xyz = np.ascontiguousarray(p.T)
    with np.errstate(invalid="ignore", divide="ignore"):
        return xyz, _branches_of(xyz, leg, prune)


def _branches_of(xyz: Array, leg: Leg, prune: bool) -> list[_Branch]:
    lo, hi = leg.lower_rad.tolist(), leg.upper_rad.tolist()
    widest = [max(abs(a), abs(b)) + 1e-12 for a, b in zip(lo, hi, strict=True)]  # max |q|
    x, y, z = xyz
    a = x * x
    a += y * y
    np.sqrt(a, out=a)                                          # (1)
    on_axis = a <= 1e-9 if not a.min(initial=np.inf) > 1e-9 else None
    q0_front = np.arctan2(y, x)                                # (5)
    abs_q0 = np.abs(q0_front)
    if not np.max(abs_q0, initial=0.0) < np.pi:               # (a NaN, or exactly pi)
        q0_front = wrap_angle(q0_front)
        abs_q0 = np.abs(q0_front)
    out: list[_Branch] = []
    for side in (0, 1):
        # The back coxa angle has |q0| = pi - |front q0|: often beyond the limits for all.
        if side == 1 and prune and np.pi - np.max(abs_q0, initial=0.0) > widest[0]:
            continue
        q0 = q0_front if side == 0 else wrap_angle(q0_front + np.pi)
        coxa_ok = _within(q0, lo[0], hi[0])
        if prune and not coxa_ok.any():
            continue
        r = a - leg.links_mm[0] if side == 0 else -a - leg.links_mm[0]
        out += _knee_branches(side, q0, coxa_ok, r, z, on_axis, leg, prune,
                              widest[2] < np.pi / 2)
    return out


def _knee_branches(side: int, q0: Array, coxa_ok: npt.NDArray[np.bool_], r: Array, z: Array,
                   on_axis: npt.NDArray[np.bool_] | None, leg: Leg, prune: bool,
                   knee_down_out: bool) -> list[_Branch]:
    """One coxa side's knee-up and knee-down branches (eqs. 2-4, 6-8).

    ``r`` (n,): the foot's distance from the femur axis along the leg [mm]; ``z`` (n,) its
    height. ``knee_down_out``: the knee's limits leave out every knee-down angle.
    """
    _, l2, l3 = leg.links_mm
    lo, hi = leg.lower_rad.tolist(), leg.upper_rad.tolist()
    b2 = r * r
    b2 += z * z                                                # B^2 (2)
    # NaN exactly where eq. (8) fails: |cos gamma| > 1 iff B is outside [|L2-L3|, L2+L3].
    gamma = np.arccos((l2 * l2 + l3 * l3 - b2) * (0.5 / (l2 * l3)))  # (7)
    reach = None
    if not prune:
        reach = ~np.isnan(gamma) & (b2 > 0)
        if on_axis is not None:
            reach &= ~on_axis
    coxa_ok = coxa_ok if on_axis is None else coxa_ok & ~on_axis
    phi: tuple[Array, Array] | None = None
    out: list[_Branch] = []
    for knee in (0, 1):
        # Knee down has |q2| >= 90 deg (gamma <= 180 deg): often beyond the limits.
        if knee == 1 and prune and knee_down_out:
            continue
        q2 = gamma - np.pi / 2 if knee == 0 else _wrapped(1.5 * np.pi - gamma)
        # (gamma in [0, pi]: q2 = gamma - 90 deg needs no wrapping)
        ok = coxa_ok & _within(q2, lo[2], hi[2])             # False where gamma is NaN
        if prune and not ok.any():
            continue
        if phi is None:
            phi = (np.arctan2(r, -z),                          # (3)
                   np.arccos(np.minimum(np.maximum(
                       (l2 * l2 - l3 * l3 + b2) / (2 * l2 * np.sqrt(b2)), -1.0), 1.0)))  # (4)
        q1 = _wrapped(phi[0] + phi[1] - np.pi / 2 if knee == 0
                      else phi[0] - phi[1] - np.pi / 2)        # (6)
        out.append(_Branch(2 * side + knee, (q0, q1, q2), reach,
                           ok & _within(q1, lo[1], hi[1])))        # NaN q1: False too
    return out


def candidates(targets_leg_mm: npt.ArrayLike, leg: Leg) -> Candidates:
    """Every geometric solution of (n, 3) leg-frame targets [mm] (eqs. 1-8)."""
    p = np.atleast_2d(np.asarray(targets_leg_mm, dtype=float))
    n = p.shape[0]
    out = np.full((n, 4, 3), np.nan)
    reach = np.zeros((n, 4), dtype=bool)
    inside = np.zeros((n, 4), dtype=bool)
    for br in _branches(p, leg, prune=False)[1]:
        if br.reachable is None:  # pragma: no cover - never pruned here
            raise RuntimeError("pruned branch")
        out[:, br.index] = np.where(br.reachable[:, None], np.stack(br.q, axis=-1), np.nan)
        reach[:, br.index] = br.reachable
        inside[:, br.index] = br.inside
    l1, _, _ = leg.links_mm
    a = np.hypot(p[:, 0], p[:, 1])
    dist = np.stack([np.hypot(a - l1, p[:, 2]), np.hypot(-a - l1, p[:, 2])], axis=1)
    _freeze(out, reach, inside, dist)
    return Candidates(out, reach, inside, dist)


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


def _chain_links(cand: Array, valid: npt.NDArray[np.bool_], good: npt.NDArray[np.bool_],
                 prev: Array) -> npt.NDArray[np.int64]:
    """Branch column chosen at each sample of a chained sequence (-1 where not ``good``).

    ``cand`` (m, 3, n) and ``valid`` (n, m) are m branches' angles and validity. Each good
    sample's choice is the valid column nearest the last good sample's choice (``prev`` for
    the first): a map from the earlier column to this one, worked out only where more than
    one column is valid. The maps are composed with a parallel prefix scan (log2 n steps),
    so the chain is followed without a Python loop.
    """
    n, m = valid.shape
    nvalid = valid.sum(axis=1)
    link = np.tile(np.arange(m), (n, 1))                     # not good: carry through
    single = good & (nvalid == 1)
    link[single] = np.argmax(valid[single], axis=1)[:, None]
    amb = np.flatnonzero(good & (nvalid > 1))
    if amb.size:
        last = np.maximum.accumulate(np.where(good, np.arange(n), -1))
        earlier = np.concatenate([[-1], last[:-1]])[amb]     # last good sample before each
        ref = cand[:, :, np.maximum(earlier, 0)]             # (m, 3, k): by earlier column
        first = earlier < 0
        if first.any():
            ref[:, :, first] = prev[None, :, None]
        ref = ref.transpose(1, 0, 2)                          # (3, m, k)
        now = cand[:, :, amb]                                 # (m, 3, k): by column now
        valid_now = valid[amb].T                              # (m, k)
        best = np.full((m, amb.size), np.inf)                 # (earlier column, k)
        choice = np.zeros((m, amb.size), dtype=np.int64)
        work = np.empty(ref.shape)
        for j in range(m):                                    # the column chosen now
            d = angle_distance_sq(now[j][:, None, :], ref, axis=0, work=work)
            closer = (d < best) & valid_now[j]
            np.copyto(best, d, where=closer)
            np.copyto(choice, j, where=closer)
        link[amb] = choice.T
    rows = np.arange(n)[:, None] * m                          # flat index of each row's start
    step = 1
    while step < n:
        nxt = link.copy()
        nxt[step:] = link.ravel()[rows[step:] + link[:-step]]   # link[i] after link[i-step]
        link, step = nxt, 2 * step
    return np.where(good, link[:, 0], -1)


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
        The chosen solutions (see :class:`IKSolution`); every one verified by forward
        kinematics (``residual_mm``).

    Branches whose coxa side or knee is outside the limits for every target are not
    worked out; when one branch is left it is the answer wherever it is valid.
    """
    p = np.atleast_2d(np.asarray(targets_leg_mm, dtype=float))
    n = p.shape[0]
    prev = np.zeros(3) if previous_rad is None else np.asarray(previous_rad, dtype=float)
    xyz, live = _branches(p, leg, prune=True)
    good = np.zeros(n, dtype=bool)
    for br in live:
        good |= br.inside
    bad: npt.NDArray[np.bool_] = np.logical_not(good)
    if strict and bad.any():
        i = int(np.argmax(bad))
        raise unreachable_error(p[i], leg, i)
    if len(live) == 1:
        qs = np.stack(live[0].q)                               # (3, n)
        branch = np.full(n, live[0].index, dtype=np.int64)
    elif live:
        cand = np.stack([np.stack(br.q) for br in live])      # (m, 3, n)
        if chain:
            valid = np.stack([br.inside for br in live], axis=1)
            col = _chain_links(cand, valid, good, prev)
        else:
            col = np.full(n, -1)
            best = np.full(n, np.inf)
            for k, br in enumerate(live):
                d = angle_distance_sq(cand[k], prev[:, None], axis=0)
                closer = br.inside & (d < best)
                np.copyto(best, d, where=closer)
                np.copyto(col, k, where=closer)
        qs = np.ascontiguousarray(cand[np.maximum(col, 0), :, np.arange(n)].T)   # (3, n)
        branch = np.array([br.index for br in live])[np.maximum(col, 0)]
    else:
        qs = np.full((3, n), np.nan)
        branch = np.full(n, -1, dtype=np.int64)
    if bad.any():
        qs[:, bad] = np.nan
        branch[bad] = -1
    q = (qs[0], qs[1], qs[2])
    fx, fy, fz = foot_terms(q[0], q[1], q[2], *leg.links_mm)
    x, y, z = xyz
    fx -= x
    fy -= y
    fz -= z
    residual = np.sqrt(fx * fx + fy * fy + fz * fz)
    angles = qs.T                                              # (n, 3), a view of (3, n)
    ok: npt.NDArray[np.bool_] = good
    _freeze(angles, branch, ok, residual)
    return IKSolution(angles, branch, ok, residual)
