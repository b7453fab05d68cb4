"""Quasi-static joint torques: the weight shared by the ground feet, through each leg.

The weight acts at the centre of mass; the ground forces are the least-norm split that
balances it (frames with the same feet down are solved together), or, where that asks a
foot to pull or slip, the smallest split with non-negative normals inside the friction
pyramid (SLSQP). Each leg's joint torques are ``-J^T f`` for its foot force plus its own
links' weight at their midpoints (a fifth of the leg's mass on the coxa, two fifths on
femur and tibia).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from gaits.infra.errors import HexaplanError
from planner.model.kinematics import link_points, rot_z
from planner.model.robot import Robot

__all__ = ["G", "foot_forces", "joint_torques"]

Array = npt.NDArray[np.float64]
G = 9.81
_MASS_SHARE = (0.2, 0.4, 0.4)


def foot_forces(feet_mm: Array, contact: npt.NDArray[np.bool_], com_mm: Array,
                weight_n: Array, friction: float) -> Array:
    """(6, 3) ground forces [N] on the feet (body frame) holding ``weight_n`` (3,).

    The weight acts at the centre of mass: least norm, then (where that asks a foot to
    pull or slip) non-negative normals in the friction pyramid.
    """
    idx = np.flatnonzero(contact)
    out = np.zeros((6, 3))
    if idx.size == 0:
        return out
    rel = (feet_mm[idx] - com_mm) / 1000.0                             # m
    rows = []
    for axis in range(3):                                               # force balance
        row = np.zeros(3 * idx.size)
        row[axis::3] = 1.0
        rows.append(row)
    for axis in range(3):                                               # moment balance
        e = np.eye(3)[axis]
        row = np.zeros(3 * idx.size)
        for k, p in enumerate(rel):
            row[3 * k:3 * k + 3] = np.cross(e, p) * -1.0
        rows.append(row)
    a = np.array(rows)
    b = np.concatenate([-weight_n, np.zeros(3)])
    f = np.linalg.lstsq(a, b, rcond=None)[0].reshape(-1, 3)
    up = -weight_n / max(float(np.linalg.norm(weight_n)), 1e-12)
    normal = f @ up
    tangential = np.linalg.norm(f - normal[:, None] * up, axis=1)
    if np.all(normal >= -1e-9) and np.all(tangential <= friction * normal + 1e-9):
        out[idx] = f
        return out
    from scipy.optimize import minimize

    def cons(x: Array) -> Array:
        ff = x.reshape(-1, 3)
        nn = ff @ up
        tt = ff - nn[:, None] * up
        return np.concatenate([nn, friction * nn - np.abs(tt).sum(axis=1) / math.sqrt(2)])

    res = minimize(lambda x: float(x @ x), f.reshape(-1), method="SLSQP",
                   constraints=[{"type": "eq", "fun": lambda x: a @ x - b},
                                {"type": "ineq", "fun": cons}])
    if not res.success:
        raise HexaplanError("torque: no foot forces hold the robot at a frame (the centre "
                            "of mass is outside the support polygon or friction too low)")
    out[idx] = res.x.reshape(-1, 3)
    return out


def _least_norm_forces(feet_mm: Array, contact: npt.NDArray[np.bool_], com_mm: Array,
                       weight_n: Array) -> Array:
    """(n, 6, 3) least-norm ground forces [N] balancing ``weight_n`` (n, 3) at each frame.

    Frames with the same feet down are solved together: ``f = A^T (A A^T)^+ b`` with
    ``A`` (6, 3m) the force and moment balance of the m ground feet.
    """
    n = feet_mm.shape[0]
    out = np.zeros((n, 6, 3))
    b = np.concatenate([-weight_n, np.zeros((n, 3))], axis=1)              # (n, 6)
    for mask in np.unique(contact, axis=0):
        idx = np.flatnonzero(mask)
        if idx.size == 0:
            continue
        frames = np.flatnonzero(np.all(contact == mask, axis=1))
        rel = (feet_mm[frames][:, idx] - com_mm) / 1000.0              # (k, m, 3) m
        k, m = rel.shape[0], idx.size
        a = np.zeros((k, 6, 3 * m))
        for axis in range(3):
            a[:, axis, axis::3] = 1.0
            e = np.eye(3)[axis]
            a[:, 3 + axis, :] = -np.cross(e, rel).reshape(k, 3 * m)
        lam = np.einsum("kij,kj->ki", np.linalg.pinv(a @ a.transpose(0, 2, 1)), b[frames])
        f = np.einsum("kji,kj->ki", a, lam)
        out[frames[:, None], idx[None, :]] = f.reshape(k, m, 3)
    return out


def joint_torques(angles_rad: Array, contact: npt.NDArray[np.bool_], robot: Robot,
                  up_body: Array) -> Array:
    """(n, 18) quasi-static joint torques [N m].

    ``up_body``: "up" in the body frame, (3,) for every frame or (n, 3) one per frame.
    Signs: the torque each servo must apply, positive in its joint's positive direction.
    """
    n = angles_rad.shape[0]
    mass = robot.body_mass_kg + 6 * robot.leg_mass_kg
    ups = np.broadcast_to(np.asarray(up_body, dtype=float), (n, 3))
    weight = -mass * G * ups                                            # (n, 3) N

    feet = link_points(angles_rad, robot)[:, :, 3]
    com = np.asarray(robot.center_of_mass_mm, dtype=float)
    friction = robot.safety.friction
    forces = _least_norm_forces(feet, contact, com, weight)
    up = ups / np.maximum(np.linalg.norm(ups, axis=1, keepdims=True), 1e-12)
    normal = np.einsum("nlk,nk->nl", forces, up)                        # (n, 6)
    tangential = np.linalg.norm(forces - normal[..., None] * up[:, None, :], axis=-1)
    ok = np.all(~contact | ((normal >= -1e-9) & (tangential <= friction * normal + 1e-9)),
                axis=1)
    for k in np.flatnonzero(~ok):  # pulling or slipping feet: the constrained split
        forces[k] = foot_forces(feet[k], contact[k], com, weight[k], friction)
    out = np.zeros((n, 18))
    for i, leg in enumerate(robot.legs):
        q = angles_rad[:, 3 * i:3 * i + 3]
        to_leg = rot_z(leg.mount_yaw_rad).T
        f_leg = forces[:, i] @ to_leg.T                                 # (n, 3)
        tau = -np.einsum("nij,ni->nj", _jacobians(q, leg.links_mm),
                         f_leg) / 1000.0
        g_leg = (-G * ups) @ to_leg.T                                   # (n, 3)
        l1, l2, l3 = leg.links_mm
        for share, (a, b, c) in zip(_MASS_SHARE, ((0.5 * l1, 0.0, 0.0), (l1, 0.5 * l2, 0.0),
                                                  (l1, l2, 0.5 * l3)), strict=True):
            jac = _jacobians(q, (a, b, c))
            tau -= np.einsum("nij,ni->nj", jac, share * robot.leg_mass_kg * g_leg) / 1000.0
        out[:, 3 * i:3 * i + 3] = tau
    return out


def _jacobians(q: Array, lengths: tuple[float, float, float]) -> Array:
    """(n, 3, 3) d(point, leg frame)/dq [mm/rad] of a point along a leg at angles (n, 3).

    The point at ``lengths`` (a, b, c) has radius ``a + b cos q1 + c sin(q1 + q2)`` and
    height ``b sin q1 - c cos(q1 + q2)``: the foot at the link lengths, a link's midpoint
    at half of its own.
    """
    a, b, c = lengths
    c0, s0 = np.cos(q[:, 0]), np.sin(q[:, 0])
    r = a + b * np.cos(q[:, 1]) + c * np.sin(q[:, 1] + q[:, 2])
    r1 = -b * np.sin(q[:, 1]) + c * np.cos(q[:, 1] + q[:, 2])
    z1 = b * np.cos(q[:, 1]) + c * np.sin(q[:, 1] + q[:, 2])
    r2, z2 = c * np.cos(q[:, 1] + q[:, 2]), c * np.sin(q[:, 1] + q[:, 2])
    zero = np.zeros_like(r)
    return np.stack([np.stack([-r * s0, r1 * c0, r2 * c0], -1),
                     np.stack([r * c0, r1 * s0, r2 * s0], -1),
                     np.stack([zero, z1, z2], -1)], axis=1)
