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

The commands' inputs (a CSV, the keys, a gamepad) and their failsafes are in
:mod:`firmware_export.live.drive_input`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from gaits.infra.errors import HexaplanError

__all__ = ["Command", "Choice", "Bank", "STAND_BELOW", "HYSTERESIS"]

#: A command below this share of the bank's slowest walk (and turn) is a stop.
STAND_BELOW = 0.5
#: How far past the midpoint to the next heading or level a command must go to change.
HYSTERESIS = 0.1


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
