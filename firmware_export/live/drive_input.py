"""Where ``hexaplan drive``'s commands come from, and the failsafe on each input.

Inputs (each polled every frame; :class:`Reading` is what a poll gives):

- :class:`CsvCommands`: a CSV ``t_s,vx_mm_s,vy_mm_s,yaw_deg_s`` (:func:`read_drive_csv`),
  each row holding until the next; after the last, the end of the run.
- :class:`KeyCommands`: keys held as a command (arrows or WASD, Q/E, +/-, space, ``x``).
- a gamepad (:mod:`firmware_export.live.gamepad`).

Failsafe (:class:`InputWatch`): an input that is lost (a gamepad unplugged, the keys'
terminal closed) stands the robot at once; one that gives no reading for
:data:`SILENT_S` (a poll failing, a stalled device) stands it then, and until then its
last command holds. A zero command stands as any command does (the bank's mapping).
"""

from __future__ import annotations

import bisect
import csv
import io
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

from firmware_export.live.drive import Command
from gaits.infra.errors import SourceLocation
from gaits.infra.input_files import read_bytes_bounded
from planner.errors import FrameDataError

__all__ = ["Reading", "CommandInput", "InputLost", "InputSilent", "InputWatch", "SILENT_S",
           "read_drive_csv", "CsvCommands", "KeyCommands", "CSV_HEADER", "MAX_ROWS"]

#: An input without a reading for this long stands the robot [s].
SILENT_S = 0.5
CSV_HEADER = ("t_s", "vx_mm_s", "vy_mm_s", "yaw_deg_s")
#: Most rows, largest file and time a drive CSV may have.
MAX_ROWS = 100_000
MAX_CSV_BYTES = 8 << 20
MAX_T_S = 86_400.0
MAX_SPEED = 10_000.0


@dataclass(frozen=True)
class Reading:
    """What an input gives at a poll: its command (None: the run ends) and a note."""

    command: Command | None
    note: str = ""


class InputLost(Exception):
    """The input is gone (unplugged, closed): stand at once."""


class InputSilent(Exception):
    """The input gave no reading at this poll (it failed or has nothing new to read)."""


class CommandInput(Protocol):
    """An input of commands, polled every frame with the run's time ``now`` [s]."""

    def poll(self, now: float) -> Reading:
        """The command now; raises :class:`InputLost` or :class:`InputSilent`."""
        ...  # pragma: no cover - a protocol


class InputWatch:
    """The failsafe around an input (see the module).

    Lost stands at once; silent stands once :data:`SILENT_S` has passed since the last
    reading (until then the last command holds); the note says which.
    """

    def __init__(self, source: CommandInput, silent_s: float = SILENT_S) -> None:
        self.source, self.silent_s = source, silent_s
        self.last: Reading = Reading(Command())
        self.good_at: float | None = None
        self.failed = ""

    def poll(self, now: float) -> Reading:
        """The command to drive with now (the stand command while failed)."""
        try:
            reading = self.source.poll(now)
        except InputLost as lost:
            self.failed = f"input lost ({lost}): standing"
            self.last = Reading(Command(), self.failed)
            return self.last
        except InputSilent as silent:
            since = now - (self.good_at if self.good_at is not None else now)
            if self.good_at is None or since >= self.silent_s:
                self.failed = (f"input silent for {since:.2f} s ({silent}): standing"
                               if self.good_at is not None else f"no input yet ({silent})")
                return Reading(Command(), self.failed)
            return self.last
        self.good_at, self.failed = now, ""
        self.last = reading
        return reading


def read_drive_csv(path: Path) -> list[tuple[float, Command]]:
    """A drive CSV: ``t_s,vx_mm_s,vy_mm_s,yaw_deg_s``, each row holding until the next.

    Raises:
        FrameDataError: one line naming the file, line and column, the column, the value
            and what was expected: a header other than the four columns, a row of another
            width, a value that is no finite number or out of range, a time before the
            last, too many rows or too large a file.
    """
    data = read_bytes_bounded(path, "a drive CSV", MAX_CSV_BYTES, FrameDataError)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise FrameDataError(SourceLocation(path), "", None, "UTF-8 text") from None
    rows = list(csv.reader(io.StringIO(text)))
    if not rows or tuple(c.strip() for c in rows[0]) != CSV_HEADER:
        raise FrameDataError(SourceLocation(path, 1, 1), "header",
                             ",".join(rows[0]) if rows else "", ",".join(CSV_HEADER))
    if len(rows) - 1 > MAX_ROWS:
        raise FrameDataError(SourceLocation(path), "rows", len(rows) - 1,
                             f"at most {MAX_ROWS} rows")
    out: list[tuple[float, Command]] = []
    last = 0.0
    for n, row in enumerate(rows[1:], 2):
        if not row:
            continue
        if len(row) != 4:
            raise FrameDataError(SourceLocation(path, n, 1), "row", ",".join(row),
                                 f"4 values ({','.join(CSV_HEADER)})")
        values = []
        for k, (cell, key) in enumerate(zip(row, CSV_HEADER, strict=True)):
            col = sum(len(c) + 1 for c in row[:k]) + 1
            try:
                x = float(cell)
            except ValueError:
                x = math.nan
            top = MAX_T_S if key == "t_s" else MAX_SPEED
            low = 0.0 if key == "t_s" else -MAX_SPEED
            if not math.isfinite(x) or not low <= x <= top:
                raise FrameDataError(SourceLocation(path, n, col), key, cell.strip(),
                                     f"a finite number from {low:g} to {top:g}")
            values.append(x)
        if values[0] < last:
            raise FrameDataError(SourceLocation(path, n, 1), "t_s", row[0].strip(),
                                 f"a time at or after the row before's {last:g} s",
                                 problem=f"got {row[0].strip()}: a time going backwards")
        last = values[0]
        out.append((values[0], Command(*values[1:])))
    if not out:
        raise FrameDataError(SourceLocation(path, 2, 1), "rows", 0, "one row at least")
    return out


class CsvCommands:
    """A CSV's commands in time: each row holds until the next; after the last, the end.

    ``now`` [s] counts from the start of the run.
    """

    def __init__(self, rows: list[tuple[float, Command]]) -> None:
        self.rows = rows
        self.times = [t for t, _ in rows]

    def poll(self, now: float) -> Reading:
        """The row's command at ``now`` (None past the last row: the run ends)."""
        return Reading(self.at(now))

    def at(self, now: float) -> Command | None:
        """The command at ``now`` (None: past the last row: the run ends).

        Polled every frame: a bisection, not a scan of the rows.
        """
        if now > self.times[-1]:
            return None
        k = bisect.bisect_right(self.times, now)
        return self.rows[k - 1][1] if k else Command()


#: The keys' command steps: arrows or WASD walk and strafe, Q/E turn, +/- change speed.
KEY_STEP_MM_S = 40.0
KEY_STEP_DEG_S = 10.0


class KeyCommands:
    """Keys held as a command.

    Arrows or WASD walk and strafe, Q/E turn (left, right), +/- scale the steps, space
    stands, ``x`` stands and ends.
    """

    def __init__(self) -> None:
        self.cmd = Command()
        self.scale = 1.0
        self.quit = False
        self.read: Callable[[], str] | None = None

    def poll(self, now: float) -> Reading:
        """The keys' command (after the keys ``read`` gives; ``x``: the end).

        Raises:
            InputLost: the terminal is closed (its end of file).
        """
        del now
        if self.read is not None:
            try:
                self.feed(self.read())
            except EOFError:
                raise InputLost("the terminal closed") from None
        return Reading(None if self.quit else self.cmd)

    def feed(self, keys: str) -> None:
        """Apply the keys typed (escape sequences of the arrows included)."""
        keys = (keys.replace("\x1b[A", "w").replace("\x1b[B", "s").replace("\x1b[C", "d")
                .replace("\x1b[D", "a"))
        for ch in keys:
            c = self.cmd
            step, turn = KEY_STEP_MM_S * self.scale, KEY_STEP_DEG_S * self.scale
            if ch in "xX":
                self.quit = True
                self.cmd = Command()
            elif ch == " ":
                self.cmd = Command()
            elif ch in "wW":
                self.cmd = Command(c.vx_mm_s + step, c.vy_mm_s, c.yaw_deg_s)
            elif ch in "sS":
                self.cmd = Command(c.vx_mm_s - step, c.vy_mm_s, c.yaw_deg_s)
            elif ch in "aA":
                self.cmd = Command(c.vx_mm_s, c.vy_mm_s + step, c.yaw_deg_s)
            elif ch in "dD":
                self.cmd = Command(c.vx_mm_s, c.vy_mm_s - step, c.yaw_deg_s)
            elif ch in "qQ":
                self.cmd = Command(c.vx_mm_s, c.vy_mm_s, c.yaw_deg_s + turn)
            elif ch in "eE":
                self.cmd = Command(c.vx_mm_s, c.vy_mm_s, c.yaw_deg_s - turn)
            elif ch == "+":
                self.scale = min(self.scale * 1.25, 4.0)
            elif ch == "-":
                self.scale = max(self.scale / 1.25, 0.25)
