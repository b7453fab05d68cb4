"""Driving: velocity commands mapped onto a drive bank's moves, with failsafes.

A command is (vx, vy) [mm/s] in the body frame (x forward, y left) and a yaw rate [deg/s]
(counter-clockwise positive), from a CSV file or the keys. :class:`Bank` maps it to the
bank move nearest it (the export manifest's ``drive``):

- a command under :data:`STAND_BELOW` of the bank's slowest walk and turn is a stop: stand;
- otherwise the larger of the command's two parts, each against the bank's fastest (walk
  speed at that heading, turn rate), decides a walk or a turn on the spot (the bank has no
  arcs: the smaller part is left out, and said);
- a walk takes the nearest heading and the speed level nearest the command, a turn the
  direction and the nearest level; a command beyond the bank's fastest gets the fastest,
  and the display says it is clipped;
- hysteresis: the move playing is kept while the command stays within
  :data:`HYSTERESIS` of the way to the next heading (or level) past the midpoint, so a
  command on a boundary does not chatter between neighbours.

Failsafes: a zero command stands; a CSV's last row ends the run (the robot stands); the
keys hold their command until changed (space stands, ``x`` stands and ends). A player's
link watchdog (the library's ``link.watchdog_s``) stands the robot when the host falls
silent; the player link sends keep-alives (:mod:`firmware_export.live.player_link`).
"""

from __future__ import annotations

import bisect
import csv
import io
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gaits.infra.errors import HexaplanError, SourceLocation
from gaits.infra.input_files import read_bytes_bounded
from planner.errors import FrameDataError

__all__ = ["Command", "Choice", "Bank", "read_drive_csv", "CsvCommands", "KeyCommands",
           "STAND_BELOW", "HYSTERESIS", "CSV_HEADER", "MAX_ROWS"]

#: A command below this share of the bank's slowest walk (and turn) is a stop.
STAND_BELOW = 0.5
#: How far past the midpoint to the next heading or level a command must go to change.
HYSTERESIS = 0.1
CSV_HEADER = ("t_s", "vx_mm_s", "vy_mm_s", "yaw_deg_s")
#: Most rows, largest file and time a drive CSV may have.
MAX_ROWS = 100_000
MAX_CSV_BYTES = 8 << 20
MAX_T_S = 86_400.0
MAX_SPEED = 10_000.0


@dataclass(frozen=True)
class Command:
    """A velocity command: ``vx_mm_s``, ``vy_mm_s`` (body frame), ``yaw_deg_s``."""

    vx_mm_s: float = 0.0
    vy_mm_s: float = 0.0
    yaw_deg_s: float = 0.0

    @property
    def speed_mm_s(self) -> float:
        """The command's speed [mm/s]."""
        return math.hypot(self.vx_mm_s, self.vy_mm_s)

    def text(self) -> str:
        """The command as the display shows it."""
        return (f"vx {self.vx_mm_s:+.0f} vy {self.vy_mm_s:+.0f} mm/s, yaw "
                f"{self.yaw_deg_s:+.0f} deg/s")


@dataclass(frozen=True)
class Choice:
    """The bank move for a command: its ``goal`` and what the display adds (``note``)."""

    goal: str
    note: str = ""


class Bank:
    """A drive bank (the manifest's ``drive``) and the mapping of commands onto it."""

    def __init__(self, drive: Mapping[str, Any], stand: str = "stand") -> None:
        self.stand = stand
        moves = drive["moves"]
        self.walks: dict[int, list[tuple[float, str]]] = {}
        self.spins: dict[int, list[tuple[float, str]]] = {1: [], -1: []}
        for name, m in moves.items():
            if m["heading_deg"] is None:
                sign = 1 if m["yaw_deg_s"] > 0 else -1
                self.spins[sign].append((abs(float(m["yaw_deg_s"])), name))
            else:
                self.walks.setdefault(int(m["heading_deg"]), []).append(
                    (float(m["speed_mm_s"]), name))
        for rows in (*self.walks.values(), *self.spins.values()):
            rows.sort()
        self.headings = sorted(self.walks)
        self.step = 360.0 / len(self.headings) if self.headings else 360.0
        self.moves = dict(moves)

    def speed_of(self, goal: str) -> tuple[float, float]:
        """A goal's (speed [mm/s], yaw rate [deg/s]); stand is (0, 0)."""
        m = self.moves.get(goal)
        return (0.0, 0.0) if m is None else (float(m["speed_mm_s"]), float(m["yaw_deg_s"]))

    def choose(self, cmd: Command, current: str | None = None) -> Choice:
        """The bank move for ``cmd``.

        ``current``: the move playing, kept within the hysteresis (see the module).
        """
        v, yaw = cmd.speed_mm_s, cmd.yaw_deg_s
        slow_walk = min((r[0][0] for r in self.walks.values()), default=math.inf)
        slow_spin = min((r[0][0] for r in self.spins.values() if r), default=math.inf)
        walking = v >= STAND_BELOW * slow_walk
        turning = abs(yaw) >= STAND_BELOW * slow_spin
        if not walking and not turning:
            return Choice(self.stand)
        walk_share = v / max((r[-1][0] for r in self.walks.values()), default=math.inf)
        spin_share = abs(yaw) / max((r[-1][0] for r in self.spins.values() if r),
                                    default=math.inf)
        if walking and (not turning or walk_share >= spin_share):
            return self._walk(cmd, current, "" if abs(yaw) < 1e-9 else
                              f"the turn ({yaw:+.0f} deg/s) left out: the bank has no arcs")
        return self._spin(cmd, current, "" if v < 1e-9 else
                          f"the walk ({v:.0f} mm/s) left out: the bank has no arcs")

    def _walk(self, cmd: Command, current: str | None, note: str) -> Choice:
        heading = math.degrees(math.atan2(cmd.vy_mm_s, cmd.vx_mm_s)) % 360.0
        here = self.moves.get(current or "")
        index = round(heading / self.step) % len(self.headings)
        if here is not None and here["heading_deg"] is not None:
            off = (heading - float(here["heading_deg"]) + 180.0) % 360.0 - 180.0
            if abs(off) <= self.step * (0.5 + HYSTERESIS):
                index = self.headings.index(int(here["heading_deg"]))
        levels = self.walks[self.headings[index]]
        name = _level(levels, cmd.speed_mm_s, current)
        clipped = cmd.speed_mm_s > levels[-1][0] * (1 + 1e-9)
        notes = [n for n in (note, f"clipped to the bank's {levels[-1][0]:.0f} mm/s at "
                             f"{self.headings[index]} deg" if clipped else "") if n]
        return Choice(name, "; ".join(notes))

    def _spin(self, cmd: Command, current: str | None, note: str) -> Choice:
        sign = 1 if cmd.yaw_deg_s > 0 else -1
        levels = self.spins[sign]
        if not levels:
            raise HexaplanError("drive: the bank has no turn on the spot")
        name = _level(levels, abs(cmd.yaw_deg_s), current)
        clipped = abs(cmd.yaw_deg_s) > levels[-1][0] * (1 + 1e-9)
        notes = [n for n in (note, f"clipped to the bank's {levels[-1][0]:.0f} deg/s"
                             if clipped else "") if n]
        return Choice(name, "; ".join(notes))


def _level(levels: list[tuple[float, str]], value: float, current: str | None) -> str:
    """The level nearest ``value``; the current one kept within the hysteresis."""
    best = min(range(len(levels)), key=lambda k: abs(levels[k][0] - value))
    names = [n for _, n in levels]
    if current in names:
        k = names.index(current)
        if k != best:
            near = levels[best][0]
            mid = (levels[k][0] + near) / 2
            if abs(value - mid) < HYSTERESIS * abs(near - levels[k][0]):
                return names[k]
    return names[best]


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
