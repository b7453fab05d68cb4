r"""Text that may go into a comment of generated C or assembler, whatever it held.

A spec's path is the user's: a folder named ``we*`` followed by ``/`` ends a C comment, a
newline ends an assembler comment and starts a line of code, ``??/`` is a trigraph.
:func:`comment_text` keeps printable ASCII and writes ``_`` for anything else (control
characters, non-ASCII, ``?`` and ``\``), and breaks ``/*`` and ``*/``.
"""

from __future__ import annotations

__all__ = ["comment_text"]


def comment_text(text: str) -> str:
    """``text`` made safe inside ``/* ... */`` and after ``;`` (one line, no terminator)."""
    safe = "".join(c if " " <= c <= "~" and c not in "?\\" else "_" for c in text)
    return safe.replace("*/", "*_/").replace("/*", "/_*")
