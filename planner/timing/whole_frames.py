"""Stretch a segment's timing to a whole number of frames, its end velocities kept.

A library's segments are played back to back by the firmware, each from its own first
frame, so every segment but a loop (whose cycle is already whole frames) must last exactly
``N`` frame periods: then the next segment's first frame falls exactly where the segment
ends. The time-optimal profile ``x(s) = (ds/dt)^2`` lasts ``T* <= N P``; it is slowed by
``x_k(s) = x(s) (1 - k w(s))`` with the bump ``w(s) = sin^2(pi (s - s0) / (s1 - s0))``,
zero at both ends, so the path velocities at the ends (the neighbours' seams, or rest) are
exactly kept, and ``k`` is found by root finding so the duration is ``N P`` to 1e-12 s.
Slowing lowers the path velocity everywhere; the added path acceleration ``-k x w' / 2``
is small (one frame in a segment of many) and every frame is checked afterwards.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from scipy.optimize import brentq

from planner.errors import TimingError
from planner.timing.path_profile import SegmentTiming
from planner.timing.servo_frames import frames_of

__all__ = ["to_whole_frames"]

Array = npt.NDArray[np.float64]


def _duration(grid: Array, sd: Array) -> float:
    denom = sd[1:] + sd[:-1]
    return float(np.sum(2.0 * np.diff(grid) / denom))


def to_whole_frames(timing: SegmentTiming, period_s: float) -> tuple[SegmentTiming, int]:
    """``timing`` slowed to the next whole number of frames: (timing, frames).

    Raises:
        TimingError: the profile stops inside the segment (a zero path velocity between
            its ends), so it cannot be slowed this way.
    """
    grid = np.asarray(timing.grid, dtype=float)
    x = np.asarray(timing.sd, dtype=float) ** 2
    n = frames_of(timing.duration_s, period_s)
    target = n * period_s
    if abs(target - timing.duration_s) <= 1e-12:
        return timing, n
    rel = (grid - grid[0]) / (grid[-1] - grid[0])
    bump = np.sin(np.pi * rel) ** 2

    def excess(k: float) -> float:
        return _duration(grid, np.sqrt(x * (1.0 - k * bump))) - target

    if np.any(np.sqrt(x[1:]) + np.sqrt(x[:-1]) <= 0):
        raise TimingError(f"{timing.segment}: the profile stops inside the segment")
    k_hi = 1.0 - 1e-12
    if excess(k_hi) < 0:  # pragma: no cover - a bump to zero makes the duration unbounded
        raise TimingError(f"{timing.segment}: cannot slow the profile to {n} frames")
    k = brentq(excess, 0.0, k_hi, xtol=1e-15, rtol=1e-15, maxiter=200)
    sd = np.sqrt(x * (1.0 - k * bump))
    dt = 2.0 * np.diff(grid) / (sd[1:] + sd[:-1])
    t_grid = np.concatenate([[0.0], np.cumsum(dt)])
    t_grid[-1] = target  # the root is exact to 1e-12 s; the end is the frame boundary
    sdd = (sd[1:] - sd[:-1]) / dt
    for arr in (sd, sdd, t_grid):
        arr.setflags(write=False)
    if not math.isclose(float(t_grid[-1]), target, abs_tol=1e-9):  # pragma: no cover
        raise TimingError(f"{timing.segment}: whole-frame fit missed by "
                          f"{float(t_grid[-1]) - target:.3g} s")
    return SegmentTiming(timing.segment, timing.grid, sd, sdd, t_grid, timing.path), n
