"""How a Ctrl-C ends a run: one line, exit 130, whatever it interrupted.

A Ctrl-C that lands while an extension module initialises (scipy's HiGHS, seen when a
loaded machine slows the imports) reaches the program as that module's ImportError, not
as a KeyboardInterrupt. So the run notes each Ctrl-C it receives, and whatever is raised
after one is the interruption. A SIGINT the program inherited ignored stays ignored.
"""

from __future__ import annotations

import signal
import sys

__all__ = ["watch_interrupts", "interrupts_seen", "interrupted"]

_SEEN = {"sigint": False}


def _on_sigint(_signum: int, _frame: object) -> None:
    _SEEN["sigint"] = True
    raise KeyboardInterrupt


def watch_interrupts() -> None:
    """Note every Ctrl-C from now on (where SIGINT has Python's default handler)."""
    _SEEN["sigint"] = False
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        signal.signal(signal.SIGINT, _on_sigint)


def interrupts_seen() -> bool:
    """Whether a Ctrl-C came since :func:`watch_interrupts`."""
    return _SEEN["sigint"]


def interrupted() -> int:
    """Say the run was interrupted (once: later Ctrl-Cs are ignored); the exit code, 130."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    print("hexaplan: interrupted (nothing half-written)", file=sys.stderr)
    return 130
