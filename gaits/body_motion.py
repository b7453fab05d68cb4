"""Planar body motion over the gait phase: speed ramps and the SE(2) exponential.

The body moves by a constant twist ``xi = (dx_mm, dy_mm, dyaw_rad)`` per cycle, scaled by
a speed factor ``sigma(s)`` in [0, 1]: 0 standing, 1 steady walking, smooth (C1) ramps in
between. ``Sigma(s)`` is its integral, the distance walked in cycles. Because the twist's
direction never changes, the body pose after walking ``d`` cycles is exactly
``Exp(d * xi)`` (arcs about the turning centre when turning).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

Array = npt.NDArray[np.float64]


@dataclass(frozen=True)
class SpeedProfile:
    """Speed factor over the phase: optional ramp up over ``up`` and down over ``down``.

    ``up = (a, r)``: standing before ``a``, full speed from ``r``; ``down = (d, b)``: full
    speed until ``d``, standing from ``b``. ``None``: full speed on that side.
    """

    up: tuple[float, float] | None = None
    down: tuple[float, float] | None = None

    def parts(self, s: Array) -> tuple[Array, Array, Array]:
        """(sigma, d sigma / ds, Sigma) at phases ``s`` (n,), each (n,)."""
        s = np.asarray(s, dtype=float)
        sigma = np.ones_like(s)
        dsigma = np.zeros_like(s)
        big = np.zeros_like(s)  # Sigma
        origin = self.up[1] if self.up else 0.0
        base = 0.0
        if self.up:
            a, r = self.up
            length = r - a
            u = np.clip((s - a) / length, 0.0, 1.0)
            inside = (s >= a) & (s < r)
            sigma = np.where(s < r, 3 * u**2 - 2 * u**3, sigma)
            dsigma = np.where(inside, (6 * u - 6 * u**2) / length, dsigma)
            big = np.where(s < r, length * (u**3 - u**4 / 2), big)
            base = length / 2
        big = np.where(s >= origin if self.up else np.ones_like(s, dtype=bool),
                       base + (s - origin), big)
        if self.down:
            d, b = self.down
            length = b - d
            u = np.clip((s - d) / length, 0.0, 1.0)
            inside = (s >= d) & (s < b)
            sigma = np.where(s >= d, 1 - (3 * u**2 - 2 * u**3), sigma)
            dsigma = np.where(inside, -(6 * u - 6 * u**2) / length, dsigma)
            at_d = base + (d - origin)
            big = np.where(s >= d, at_d + length * (u - (u**3 - u**4 / 2)), big)
        return sigma, dsigma, big

    def sigma(self, s: npt.ArrayLike) -> Array:
        """Speed factor (n,) at phases ``s``."""
        return self.parts(np.asarray(s, dtype=float))[0]

    def dsigma(self, s: npt.ArrayLike) -> Array:
        """Derivative of the speed factor, d sigma / ds (n,)."""
        return self.parts(np.asarray(s, dtype=float))[1]

    def walked(self, s: npt.ArrayLike) -> Array:
        """Sigma(s) (n,): cycles walked since the start of the profile's frame."""
        return self.parts(np.asarray(s, dtype=float))[2]

    def walked_steady(self, s: npt.ArrayLike) -> Array:
        """Sigma extended linearly from the steady part (anchors of steady stances)."""
        origin = self.up[1] if self.up else 0.0
        base = (self.up[1] - self.up[0]) / 2 if self.up else 0.0
        return base + (np.asarray(s, dtype=float) - origin)


def exp_se2(d: npt.ArrayLike, twist: Array, points_xy: Array) -> Array:
    """Apply ``Exp(d * twist)`` to points.

    Args:
        d: (n,) multiples of the twist (cycles).
        twist: (3,) ``(dx_mm, dy_mm, dyaw_rad)`` per cycle.
        points_xy: (n, 2) or (2,) points [mm].

    Returns:
        (n, 2) moved points [mm].
    """
    d = np.atleast_1d(np.asarray(d, dtype=float))
    p = np.broadcast_to(np.asarray(points_xy, dtype=float), (d.shape[0], 2))
    theta = d * twist[2]
    c, s = np.cos(theta), np.sin(theta)
    small = np.abs(theta) < 1e-9
    safe = np.where(small, 1.0, theta)
    a = np.where(small, 1.0 - theta**2 / 6, s / safe)          # sin(t)/t
    b = np.where(small, theta / 2, (1 - c) / safe)             # (1 - cos t)/t
    vx, vy = d * twist[0], d * twist[1]
    tx = a * vx - b * vy
    ty = b * vx + a * vy
    return np.stack([c * p[:, 0] - s * p[:, 1] + tx, s * p[:, 0] + c * p[:, 1] + ty], axis=1)


def twist_field(twist: Array, points_xy: Array) -> Array:
    """``v + omega x p`` (n, 2): the rate of ``Exp(d * twist) p`` in ``d`` [mm/cycle]."""
    p = np.atleast_2d(points_xy)
    return np.stack([twist[0] - twist[2] * p[:, 1], twist[1] + twist[2] * p[:, 0]], axis=1)
