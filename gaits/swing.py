"""Swing-foot profiles: the foot's path from lift-off to touch-down.

``smooth``: horizontal quintic Hermite matching the stance foot's position, velocity and
acceleration at both ends (so the foot leaves and lands with the stance foot's horizontal
velocity: zero in the world), vertical ``h * 64 tau^3 (1 - tau)^3`` (zero vertical
velocity and acceleration at both ends, apex ``h`` at mid-swing).

``cycloid``: the classic cycloid, horizontal ``P0 + (P1 - P0)(tau - sin(2 pi tau)/(2 pi))``
and vertical ``h (1 - cos(2 pi tau)) / 2``: zero velocity relative to the *body* at both
ends, so when the body moves the foot lands moving at the body's speed (it slips).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt

Array = npt.NDArray[np.float64]

#: Swing curves: ``smooth`` (quintic Hermite) or ``cycloid``.
Profile = Literal["smooth", "cycloid"]
PROFILES: tuple[Profile, ...] = ("smooth", "cycloid")


@dataclass(frozen=True)
class SwingEnds:
    """Foot state at lift-off (0) and touch-down (1): positions (2,) [mm], rates per phase."""

    p0: Array
    v0: Array
    a0: Array
    p1: Array
    v1: Array
    a1: Array


def _quintic(tau: Array, duration: float, e: SwingEnds) -> Array:
    t = tau[:, None]
    d = duration
    h00 = 1 - 10 * t**3 + 15 * t**4 - 6 * t**5
    h10 = t - 6 * t**3 + 8 * t**4 - 3 * t**5
    h20 = 0.5 * t**2 - 1.5 * t**3 + 1.5 * t**4 - 0.5 * t**5
    h01 = 10 * t**3 - 15 * t**4 + 6 * t**5
    h11 = -4 * t**3 + 7 * t**4 - 3 * t**5
    h21 = 0.5 * t**3 - t**4 + 0.5 * t**5
    return (h00 * e.p0 + h10 * d * e.v0 + h20 * d**2 * e.a0
            + h01 * e.p1 + h11 * d * e.v1 + h21 * d**2 * e.a1)


def swing_xy(profile: Profile, tau: npt.ArrayLike, duration: float, ends: SwingEnds) -> Array:
    """Horizontal swing positions (n, 2) [mm] at normalised swing times ``tau`` in [0, 1].

    ``duration`` is the swing's length in phase units (rates in ``ends`` are per phase).
    """
    t = np.asarray(tau, dtype=float)
    if profile == "smooth":
        return _quintic(t, duration, ends)
    blend = t - np.sin(2 * np.pi * t) / (2 * np.pi)
    return ends.p0 + blend[:, None] * (ends.p1 - ends.p0)


def swing_lift(profile: Profile, tau: npt.ArrayLike, height_mm: float) -> Array:
    """Foot height above the ground (n,) [mm] at normalised swing times ``tau``."""
    t = np.asarray(tau, dtype=float)
    if profile == "smooth":
        return height_mm * 64.0 * t**3 * (1 - t) ** 3
    return height_mm * 0.5 * (1 - np.cos(2 * np.pi * t))
