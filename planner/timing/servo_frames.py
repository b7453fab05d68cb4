"""Servo frames: the timed walk sampled at exact multiples of the frame period.

A servo frame is one 20 ms (the robot's period) slot of 18 joint angles, played by the
firmware; it is not an IK sample (those are the foot targets along the gait phase).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from planner.errors import TimingError

if TYPE_CHECKING:
    from planner.timing.parameterisation import Timing

__all__ = ["Frames", "SEGMENTS", "MAX_FRAMES", "sample_frames", "frames_of"]

Array = npt.NDArray[np.float64]


def frames_of(duration_s: float, period_s: float) -> int:
    """Whole frames needed to cover ``duration_s`` (at least one)."""
    return max(1, math.ceil(duration_s / period_s - 1e-9))


@dataclass(frozen=True)
class Frames:
    """The walk sampled at exact multiples of the frame period.

    Attributes:
        times_s: (n,) ``k * period_s``.
        phase: (n,) gait phase of each frame.
        segment: (n,) index into ``("start", "cycle", "stop")`` of each frame.
        angles_rad: (n, 18) joint angles [rad], robot-file joint order.
        velocities_rad_s: (n, 18) joint velocities [rad/s].
        loop_start, loop_end: first and last frame of the first cycle (inclusive); the
            firmware may loop these frames.
        period_s: the frame period [s].
    """

    times_s: Array
    phase: Array
    segment: npt.NDArray[np.int64]
    angles_rad: Array
    velocities_rad_s: Array
    loop_start: int
    loop_end: int
    period_s: float


SEGMENTS = ("start", "cycle", "stop")
#: Most frames one walk may have (an hour of 20 ms frames; about 26 MB per joint array).
MAX_FRAMES = 180_000


def sample_frames(timing: Timing, cycles: int) -> Frames:
    """Sample the timed walk (start, ``cycles`` cycles, stop) every frame period."""
    period = timing.period_s
    t_start = timing.start.duration_s if timing.start else 0.0
    t_cycle = timing.cycle_time_s
    t_stop = timing.stop.duration_s if timing.stop else 0.0
    walk_end = t_start + cycles * t_cycle
    if timing.stop is None:
        # A walk that ends walking: frames up to (not including) the next cycle's first.
        n = frames_of(walk_end, period)
    else:
        # Through the end of the stop transition; the last frame holds the final rest pose.
        n = frames_of(walk_end + t_stop, period) + 1
    if n > MAX_FRAMES:
        raise TimingError(
            f"cycle.count: the walk would take {n} frames ({n * period:.0f} s); expected at "
            f"most {MAX_FRAMES} frames ({MAX_FRAMES * period:.0f} s): fewer or shorter cycles")
    t: Array = np.arange(n, dtype=float) * period
    seg = np.where(t < t_start - 1e-12, 0, np.where(t < walk_end - 1e-12, 1, 2))
    if timing.start is None:
        seg = np.where(seg == 0, 1, seg)
    if timing.stop is None:
        seg = np.where(seg == 2, 1, seg)
    angles = np.empty((n, 18))
    vel = np.empty((n, 18))
    phase = np.empty(n)
    for idx, prof in enumerate((timing.start, timing.cycle, timing.stop)):
        m = seg == idx
        if prof is None or not m.any():
            continue
        if idx == 0:
            local = t[m]
        elif idx == 1:
            local = np.mod(t[m] - t_start, t_cycle)
        else:
            local = t[m] - walk_end
        s, sd = prof.phase_at(local)
        angles[m] = prof.path(s, 0)
        vel[m] = prof.path(s, 1) * sd[:, None]
        phase[m] = s + (np.floor((t[m] - t_start) / t_cycle + 1e-12) if idx == 1 else 0.0)
    loop_start = int(np.argmax(seg == 1))
    loop_end = loop_start + timing.frames_per_cycle - 1
    for a in (t, phase, seg, angles, vel):
        a.setflags(write=False)
    return Frames(t, phase, seg, angles, vel, loop_start, loop_end, period)
