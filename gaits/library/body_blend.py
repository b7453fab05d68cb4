"""The body's motion through a transition: twist, pose, height and stance, blended.

Between two walking moves the body twist per cycle blends from ``xi_A`` to ``xi_B`` with a
quintic smoothstep over the blend window, and so do the body height, orientation (along
the geodesic between the two), offset and neutral stance. The body's planar pose is the
integral of the twist: the yaw in closed form, the position by Simpson's rule on a fine
grid, joined by a Hermite spline with the exact rates; before the window the body moves
as in A's loop, after it as in B's.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from scipy.integrate import cumulative_simpson
from scipy.interpolate import CubicHermiteSpline
from scipy.spatial.transform import Rotation

from gaits.body_motion import exp_se2
from gaits.trajectory import GaitGeometry

__all__ = ["BodyBlend", "smoothstep"]

Array = npt.NDArray[np.float64]


def smoothstep(x: npt.ArrayLike) -> tuple[Array, Array, Array]:
    """Quintic smoothstep on [0, 1] and its first two derivatives, each (n,)."""
    t = np.clip(np.asarray(x, dtype=float), 0.0, 1.0)
    inside = (np.asarray(x) > 0) & (np.asarray(x) < 1)
    b = t**3 * (10 - 15 * t + 6 * t**2)
    db = np.where(inside, 30 * t**2 * (1 - t) ** 2, 0.0)
    ddb = np.where(inside, 60 * t * (1 - t) * (1 - 2 * t), 0.0)
    return b, db, ddb


class BodyBlend:
    """Body twist, pose, height and neutral stance blended over a window, and the pose."""

    def __init__(self, a: GaitGeometry, b: GaitGeometry, window: tuple[float, float]) -> None:
        self.a, self.b, self.window = a, b, window
        u0, u1 = window
        self._xi_a = np.asarray(a.twist_per_cycle, dtype=float)
        self._xi_b = np.asarray(b.twist_per_cycle, dtype=float)
        rel = Rotation.from_matrix(np.asarray(a.pose_rotation).T @ np.asarray(b.pose_rotation))
        self._rel_rotvec = rel.as_rotvec()
        # Body pose on the window: the yaw in closed form, the position by Simpson's rule
        # on a fine grid, then a Hermite spline through both with their exact rates.
        n = max(64, 2 * int((u1 - u0) * 2000))
        grid = np.linspace(u0, u1, n + 1)
        x = (grid - u0) / (u1 - u0)
        w_a, w_b = self._xi_a[2], self._xi_b[2]
        yaw = u0 * w_a + w_a * (grid - u0) + (w_b - w_a) * (u1 - u0) * (
            2.5 * x**4 - 3 * x**5 + x**6)
        xi = self.twist(grid)[0]
        c, s = np.cos(yaw), np.sin(yaw)
        rate = np.column_stack([c * xi[:, 0] - s * xi[:, 1], s * xi[:, 0] + c * xi[:, 1],
                                xi[:, 2]])
        start = exp_se2(np.array([u0]), self._xi_a, np.zeros(2))[0]
        state = np.column_stack([start[0] + cumulative_simpson(rate[:, 0], x=grid, initial=0),
                                 start[1] + cumulative_simpson(rate[:, 1], x=grid, initial=0),
                                 yaw])
        self._spline = CubicHermiteSpline(grid, state, rate, axis=0)
        self._end = state[-1]

    def _frac(self, u: Array) -> tuple[Array, Array]:
        u0, u1 = self.window
        b, db, _ = smoothstep((u - u0) / (u1 - u0))
        return b, db / (u1 - u0)

    def twist(self, u: Array) -> tuple[Array, Array]:
        """``xi(u)`` (n, 3) and ``d xi / du`` (n, 3), per cycle (mm, mm, rad)."""
        b, db = self._frac(np.asarray(u, dtype=float))
        d = self._xi_b - self._xi_a
        return self._xi_a + b[:, None] * d, db[:, None] * d

    def body_pose(self, u: Array) -> Array:
        """(n, 3) body x_mm, y_mm, yaw_rad in the world (A's seam frame)."""
        u = np.asarray(u, dtype=float)
        u0, u1 = self.window
        out = np.empty((u.shape[0], 3))
        before, after = u <= u0, u >= u1
        mid = ~before & ~after
        if before.any():
            out[before, :2] = exp_se2(u[before], self._xi_a, np.zeros(2))
            out[before, 2] = u[before] * self._xi_a[2]
        if mid.any():
            out[mid] = self._spline(u[mid])
        if after.any():
            rel = exp_se2(u[after] - u1, self._xi_b, np.zeros(2))
            c, s = math.cos(self._end[2]), math.sin(self._end[2])
            out[after, 0] = self._end[0] + c * rel[:, 0] - s * rel[:, 1]
            out[after, 1] = self._end[1] + s * rel[:, 0] + c * rel[:, 1]
            out[after, 2] = self._end[2] + (u[after] - u1) * self._xi_b[2]
        return out

    def to_world(self, u: Array, p: Array) -> Array:
        """Walking-frame points (n, 2) at phases u (n,) into the world [mm]."""
        pose = self.body_pose(u)
        c, s = np.cos(pose[:, 2]), np.sin(pose[:, 2])
        return np.column_stack([pose[:, 0] + c * p[:, 0] - s * p[:, 1],
                                pose[:, 1] + s * p[:, 0] + c * p[:, 1]])

    def to_body(self, u: Array, w: Array) -> Array:
        """World points (n, 2) at phases u (n,) into the walking frame [mm]."""
        pose = self.body_pose(u)
        c, s = np.cos(pose[:, 2]), np.sin(pose[:, 2])
        dx, dy = w[:, 0] - pose[:, 0], w[:, 1] - pose[:, 1]
        return np.column_stack([c * dx + s * dy, -s * dx + c * dy])

    def _lin(self, u: Array, va: Array, vb: Array) -> Array:
        b = self._frac(u)[0]
        shape = (-1,) + (1,) * np.ndim(va)
        return np.asarray(va) + b.reshape(shape) * (np.asarray(vb) - np.asarray(va))

    def stance(self, u: Array) -> Array:
        """(n, 6, 2) neutral feet in the walking frame [mm]."""
        return self._lin(u, self.a.stance_xy_mm, self.b.stance_xy_mm)

    def height(self, u: Array) -> Array:
        """(n,) body height above the ground [mm]."""
        return self._lin(u, np.array(self.a.height_mm), np.array(self.b.height_mm))

    def rotation(self, u: Array) -> Array:
        """(n, 3, 3) body orientation in the walking frame."""
        b = self._frac(u)[0]
        rel = Rotation.from_rotvec(b[:, None] * self._rel_rotvec).as_matrix()
        return np.einsum("ij,njk->nik", np.asarray(self.a.pose_rotation), rel)

    def offset(self, u: Array) -> Array:
        """(n, 3) body origin in the walking frame [mm]."""
        return self._lin(u, self.a.pose_offset_mm, self.b.pose_offset_mm)

    def walking_to_body(self, u: Array, feet_w: Array) -> Array:
        """Walking-frame feet (n, 6, 3) into the body frame [mm]."""
        rel = feet_w - self.offset(u)[:, None, :]
        return np.einsum("nlj,njk->nlk", rel, self.rotation(u))

    def com_walking(self, u: Array) -> Array:
        """(n, 3) centre of mass in the walking frame [mm]."""
        com = np.asarray(self.a.com_body_mm, dtype=float)
        return np.einsum("nij,j->ni", self.rotation(u), com) + self.offset(u)
