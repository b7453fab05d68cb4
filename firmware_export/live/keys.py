"""Single key presses from a terminal, without waiting (cbreak mode, restored on exit)."""

from __future__ import annotations

import os
import select
import termios
import tty
from types import TracebackType
from typing import Any

__all__ = ["KeyReader"]


class KeyReader:
    """Keys typed on ``fd`` (stdin by default), read without blocking.

    On a terminal it switches to cbreak mode (keys arrive one by one, unechoed) and
    restores the previous mode on leaving the ``with`` block; on anything else it reads
    what arrives as it is.
    """

    def __init__(self, fd: int = 0) -> None:
        self.fd = fd
        self._saved: list[Any] | None = None

    def __enter__(self) -> KeyReader:
        if os.isatty(self.fd):
            self._saved = termios.tcgetattr(self.fd)
            tty.setcbreak(self.fd)
        return self

    def __exit__(self, kind: type[BaseException] | None, err: BaseException | None,
                 tb: TracebackType | None) -> None:
        if self._saved is not None:
            termios.tcsetattr(self.fd, termios.TCSADRAIN, self._saved)

    def poll(self, timeout_s: float = 0.0) -> str:
        """The keys typed so far ("" when none), waiting at most ``timeout_s``."""
        ready, _, _ = select.select([self.fd], [], [], timeout_s)
        if not ready:
            return ""
        data = os.read(self.fd, 64)
        if not data:
            raise EOFError
        return data.decode("latin-1")
