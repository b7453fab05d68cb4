"""Frames on absolute deadlines: frame k is due at ``start + k * period`` (monotonic clock).

A late frame is sent at once and the next keeps its own deadline, so lateness never
accumulates into drift. The figures (effective rate, worst lateness) are kept.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

__all__ = ["Pacer"]


@dataclass
class Pacer:
    """Sleeps until each frame's deadline; counts frames and lateness.

    Attributes:
        period_s: the frame period [s].
        frames: frames sent so far.
        worst_late_s: the largest lateness of a frame [s].
    """

    period_s: float
    frames: int = 0
    worst_late_s: float = 0.0
    _start: float = field(default=0.0, repr=False)
    _last: float = field(default=0.0, repr=False)

    def next(self) -> None:
        """Wait for the next frame's deadline (the first frame: now)."""
        now = time.monotonic()
        if self.frames == 0:
            self._start = now
        else:
            due = self._start + self.frames * self.period_s
            if due > now:
                time.sleep(due - now)
            self.worst_late_s = max(self.worst_late_s, time.monotonic() - due)
        self._last = time.monotonic()
        self.frames += 1

    def summary(self) -> str:
        """The effective frame rate and the worst lateness."""
        if self.frames < 2:
            return f"{self.frames} frame(s) sent"
        elapsed = self._last - self._start            # first frame to last
        rate = (self.frames - 1) / elapsed if elapsed > 0 else 0.0
        return (f"{self.frames} frames in {elapsed:.2f} s: {rate:.2f} frames/s (planned "
                f"{1 / self.period_s:.2f}), worst lateness {self.worst_late_s * 1000:.1f} ms")
