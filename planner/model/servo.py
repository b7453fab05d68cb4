"""Servo calibration: joint angle <-> pulse width <-> step index.

For a joint with centre pulse ``c`` [µs], trim ``t`` [µs], direction ``d`` (+1/-1), zero
offset ``z`` [deg] and ``k`` [deg/µs]::

    pulse_us = c + t + d * (angle_deg - z) / k
    step     = (pulse_us - pulse_min_us) / step_us      (a real number; firmware rounds it)
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from planner.model.robot import Joint

Array = npt.NDArray[np.float64]


def _columns(joints: Sequence[Joint], attr: str) -> Array:
    if attr == "zero_deg":
        return np.array([math.degrees(j.zero_rad) for j in joints])
    if attr in ("direction", "trim_us"):
        return np.array([float(getattr(j, attr)) for j in joints])
    return np.array([float(getattr(j.servo, attr)) for j in joints])


def angles_to_pulses(angles_rad: npt.ArrayLike, joints: Sequence[Joint]) -> Array:
    """(n, m) joint angles [rad] -> (n, m) pulse widths [µs] for the m ``joints``."""
    deg = np.degrees(np.asarray(angles_rad, dtype=float))
    return (_columns(joints, "center_us") + _columns(joints, "trim_us")
            + _columns(joints, "direction") * (deg - _columns(joints, "zero_deg"))
            / _columns(joints, "deg_per_us"))


def pulses_to_angles(pulses_us: npt.ArrayLike, joints: Sequence[Joint]) -> Array:
    """(n, m) pulse widths [µs] -> (n, m) joint angles [rad]."""
    p = np.asarray(pulses_us, dtype=float)
    deg = (_columns(joints, "zero_deg") + _columns(joints, "direction")
           * (p - _columns(joints, "center_us") - _columns(joints, "trim_us"))
           * _columns(joints, "deg_per_us"))
    return np.radians(deg)


def pulses_to_steps(pulses_us: npt.ArrayLike, joints: Sequence[Joint]) -> Array:
    """(n, m) pulse widths [µs] -> (n, m) real-valued step indices."""
    p = np.asarray(pulses_us, dtype=float)
    return (p - _columns(joints, "pulse_min_us")) / _columns(joints, "step_us")


def steps_to_pulses(steps: npt.ArrayLike, joints: Sequence[Joint]) -> Array:
    """(n, m) step indices -> (n, m) pulse widths [µs]."""
    k = np.asarray(steps, dtype=float)
    return _columns(joints, "pulse_min_us") + k * _columns(joints, "step_us")


def pulse_range_us(joints: Sequence[Joint]) -> tuple[Array, Array]:
    """(m,) shortest and (m,) longest pulse each servo accepts [µs]."""
    lo = _columns(joints, "pulse_min_us")
    hi = lo + (_columns(joints, "steps") - 1) * _columns(joints, "step_us")
    return lo, hi
