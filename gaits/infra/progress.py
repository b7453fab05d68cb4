"""Progress of long work on stderr: a line per stage, and items done of a total with an ETA.

A :class:`Progress` is the ``report`` callable the planner and the exports take (a stage
line per call); its :meth:`Progress.count` gives a tick to call as each of a known number
of items (moves, transitions, segments) finishes. Code that takes a plain
``Callable[[str], None]`` counts through :func:`counter`, which is silent for a callable
without ``count``. On a terminal the count rewrites one line (at most every
:data:`REDRAW_S`); elsewhere (``--progress`` into a pipe or a file) a line at each tenth
of the total, and always the last.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from typing import TextIO

__all__ = ["Progress", "counter", "Tick"]

#: Called once as each item finishes.
Tick = Callable[[], None]
#: Shortest time between two redraws of a count on a terminal [s].
REDRAW_S = 0.1


class Progress:
    """Stage lines and counted items on ``stream`` (stderr), or nothing when not enabled.

    Attributes:
        enabled: whether anything is written.
        terminal: the stream is a terminal (counts rewrite one line).
    """

    def __init__(self, enabled: bool, stream: TextIO | None = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.enabled = enabled
        self._stream = stream if stream is not None else sys.stderr
        self.terminal = bool(getattr(self._stream, "isatty", lambda: False)())
        self._clock = clock
        self._open = False            # a count's line is on the terminal, unfinished

    def _write(self, text: str) -> None:
        self._stream.write(text)
        self._stream.flush()

    def __call__(self, message: str) -> None:
        """One stage line."""
        if not self.enabled:
            return
        if self._open:
            self._write("\n")
            self._open = False
        self._write(f"hexaplan: {message}\n")

    def count(self, what: str, total: int) -> Tick:
        """A tick for each of ``total`` items of ``what``: done/total and the time left."""
        start = self._clock()
        done = [0]
        shown = [-math.inf, 0]        # when the line was last drawn, and at which count

        def tick() -> None:
            done[0] += 1
            if not self.enabled:
                return
            n = done[0]
            now = self._clock()
            elapsed = now - start
            if n < total and (now - shown[0] < REDRAW_S if self.terminal
                              else 10 * n // total == 10 * shown[1] // total):
                return
            shown[0], shown[1] = now, n
            if n < total:
                line = (f"hexaplan: {what}: {n}/{total}, ETA "
                        f"{elapsed / n * (total - n):.1f} s")
            else:
                line = f"hexaplan: {what}: {n}/{total} in {elapsed:.1f} s"
            if self.terminal:
                self._write("\r" + line + "\x1b[K" + ("\n" if n >= total else ""))
                self._open = n < total
            else:
                self._write(line + "\n")

        return tick


def counter(report: Callable[[str], None] | None, what: str, total: int) -> Tick:
    """``report``'s tick for ``total`` items of ``what`` (silent without :class:`Progress`)."""
    count = getattr(report, "count", None)
    if count is None:
        return lambda: None
    tick: Tick = count(what, total)
    return tick
