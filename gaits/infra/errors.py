"""The root error type of hexaplan and the input-validation error.

Every error hexaplan raises on purpose derives from :class:`HexaplanError`; the CLI turns
it into one line on stderr and exit code 2. The root lives in ``gaits`` because ``gaits``
is the first stage of the data flow and imports no other stage.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any


def option(name: str) -> str:
    """How an error message names one of the API's options (``nearest_reachable``).

    Library code never spells a command-line flag: it writes ``option("nearest_reachable")``
    (rendered `` `nearest_reachable` ``), and the CLI shows the option as its flag.
    """
    return f"`{name}`"


class HexaplanError(Exception):
    """Root of every error hexaplan raises on purpose.

    Attributes:
        source: the input file the error concerns, when a later stage (IK, timing,
            export) adds it; it then leads the message.
    """

    source: str | None = None

    def at(self, source: str | Path | None,
           positions: Mapping[str, tuple[int, int]] | None = None,
           where: str | None = None,
           where_at: tuple[int, int] | None = None) -> HexaplanError:
        """Return this error, naming ``source`` first unless its message already does.

        A message that starts with a key of the file (``cycle.time_s: ...``) gets that
        key's line and column from ``positions`` (dotted key -> (line, column)). ``where``
        names the part of the file the error is in (``moves.forward``), at ``where_at``
        when the message names no key.
        """
        text = super().__str__()
        if source is None or self.source is not None or text.startswith(f"{source}:"):
            return self
        key = getattr(self, "key", None) or text.split(":", 1)[0]
        if positions and key in positions:
            line, column = positions[key]
            self.source = str(SourceLocation(Path(source), line, column))
        elif where_at is not None:
            self.source = str(SourceLocation(Path(source), *where_at))
        else:
            self.source = str(source)
        if where:
            self.source += f": {where}"
        return self

    def __str__(self) -> str:
        text = super().__str__()
        return _one_line(f"{self.source}: {text}" if self.source else text)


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


class InputError(HexaplanError):
    """An input file is malformed: one line naming where, the key, the value, what fits.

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
        self.problem = problem
        what = problem if problem is not None else f"got {_show(value)}"
        where = f"{location}: {key}: " if key else f"{location}: "
        super().__init__(f"{where}{what}; expected {expected}")

    def rekeyed(self, prefix: str) -> InputError:
        """The same error with ``prefix`` before its key (a sub-document's place)."""
        key = ".".join(p for p in (prefix, self.key) if p)
        return type(self)(self.location, key, self.value, self.expected, problem=self.problem)


class SpecError(InputError):
    """A robot file or gait spec is malformed (see :class:`InputError` for the fields)."""


_CONTROL = {c: f"\\x{c:02x}" for c in (*range(0x20), 0x7F)} | {
    ord("\n"): "\\n", ord("\r"): "\\r", ord("\t"): "\\t"}


def _one_line(text: str) -> str:
    """A message on one line: control characters (a newline in a key) shown escaped."""
    return text.translate(_CONTROL)
