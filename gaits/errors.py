"""The root error type of hexaplan and the input-validation error.

Every error hexaplan raises on purpose derives from :class:`HexaplanError`; the CLI turns
it into one line on stderr and exit code 2. The root lives in ``gaits`` because ``gaits``
is the first stage of the data flow and imports no other stage.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any


class HexaplanError(Exception):
    """Root of every error hexaplan raises on purpose."""


def _show(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


@dataclass(frozen=True)
class SourceLocation:
    """Where a value stands in an input file (1-based line and column, when known)."""

    path: Path | None
    line: int | None = None
    column: int | None = None

    def __str__(self) -> str:
        name = str(self.path) if self.path is not None else "<input>"
        if self.line is None:
            return name
        if self.column is None:
            return f"{name}:{self.line}"
        return f"{name}:{self.line}:{self.column}"


class SpecError(HexaplanError):
    """A robot file or gait spec is malformed.

    Attributes:
        location: file, line and column of the offending value (line unknown: ``None``).
        key: dotted key path, e.g. ``legs.LM.phase``; empty for the whole document.
        value: the offending value (``None`` when missing).
        expected: what would have been accepted.

    """

    def __init__(
        self,
        location: SourceLocation,
        key: str,
        value: Any,
        expected: str,
        *,
        problem: str | None = None,
    ) -> None:
        self.location = location
        self.key = key
        self.value = value
        self.expected = expected
        what = problem if problem is not None else f"got {_show(value)}"
        where = f"{location}: {key}: " if key else f"{location}: "
        super().__init__(f"{where}{what}; expected {expected}")
