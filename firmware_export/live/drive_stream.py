"""Driving a streamed controller (SSC-32, Maestro), in continuous mode where it can be.

The bank's frames, and switches planned ahead for the commands between its moves.

Each frame the input is polled and the command steered (:func:`steer`) to a goal: the
stand, a bank move, or a commanded move on the fine grid (``go_037_93``: 37 deg at 93
mm/s; ``turn_left_20``) when no bank move serves it (within :data:`SERVES_SHARE` of its
speed and :data:`SERVES_DEG` of its heading) and the source is a library (continuous
mode: :class:`~firmware_export.live.plan_ahead.PlanAhead`). The switch to it is asked of
the worker at once, from the move the robot will be in at the next segment boundary.

At each segment boundary the next segment is taken:

- toward the stand or a move the show playing has a route to, along its routes (the
  bank's transitions; a switch's stop), as ``play`` does;
- toward a commanded move (or, from one, back to a bank move): in a loop (or standing),
  the planned switch's transition (or start) once it is ready, checked and its copy of the
  segment playing is the segment playing, frame for frame, so every junction sent is one
  its export checked; until then the loop plays again (the move playing holds), and a
  switch refused falls back to the bank's nearest move (said);
- a segment of a switch that the bank has too, frame for frame (its stand, a bank move's
  loop), is played from the bank, so the bank's routes take over again.

Nothing else is ever sent: every frame is a frame of a checked export. The display shows
each command and the goal, each segment with its move's speed, and each switch with its
latency: frames from the command's change to the first frame of its motion.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

from firmware_export.live.drive import Bank, Command
from firmware_export.live.drive_input import Reading
from firmware_export.live.pacing import Pacer
from firmware_export.live.plan_ahead import PlanAhead
from firmware_export.live.serial_link import Link
from firmware_export.live.show import Show
from firmware_export.table import SegmentRow
from planner.library.drive_switch import Wanted, wanted_of_name

__all__ = ["Grid", "steer", "DriveStream", "SERVES_SHARE", "SERVES_DEG"]

#: A move serves a command within this share of its speed (or yaw rate) ...
SERVES_SHARE = 0.05
#: ... and this many degrees of its heading.
SERVES_DEG = 2.5

Say = Callable[[str], None]


@dataclass(frozen=True)
class Grid:
    """Continuous mode's limits.

    ``top_walk``: the fastest walk at a whole heading [mm/s] (the bank's top fraction of
    the envelope there); ``top_turn``: the fastest turn [deg/s].
    """

    top_walk: Callable[[int], float]
    top_turn: float


def _motion(bank: Bank, goal: str) -> tuple[float | None, float, float]:
    """A goal's (heading [deg] or None for a turn, speed [mm/s], yaw rate [deg/s])."""
    m = bank.moves.get(goal)
    if m is not None:
        h = m["heading_deg"]
        return (None if h is None else float(h), float(m["speed_mm_s"]),
                float(m["yaw_deg_s"]))
    w = wanted_of_name(goal)
    if w is None:
        return None, 0.0, 0.0
    return (None if w.heading_deg is None else float(w.heading_deg), float(w.speed_mm_s),
            float(w.yaw_deg_s))


def _serves(motion: tuple[float | None, float, float], want: tuple[float | None, float,
                                                                       float]) -> bool:
    (h, v, yaw), (wh, wv, wyaw) = motion, want
    if (h is None) != (wh is None):
        return False
    if h is None or wh is None:
        return yaw * wyaw > 0 and abs(yaw - wyaw) <= SERVES_SHARE * abs(wyaw)
    off = abs((h - wh + 180.0) % 360.0 - 180.0)
    return off <= SERVES_DEG and abs(v - wv) <= SERVES_SHARE * wv


def steer(bank: Bank, grid: Grid | None, cmd: Command, current: str | None
          ) -> tuple[str, str]:
    """The goal for ``cmd`` (the stand, a bank move or a commanded move) and a note.

    ``current``: the goal now; it is kept while it serves the command (see the module).
    """
    choice = bank.choose(cmd, current if current in bank.moves else None)
    if grid is None or choice.goal == bank.stand:
        return choice.goal, choice.note
    turning = bank.moves[choice.goal]["heading_deg"] is None
    notes = [n for n in choice.note.split("; ") if n and not n.startswith("clipped")]
    if turning:
        rate = min(round(abs(cmd.yaw_deg_s)), math.floor(grid.top_turn))
        if abs(cmd.yaw_deg_s) > grid.top_turn:
            notes.append(f"clipped to {grid.top_turn:.0f} deg/s")
        want = Wanted(None, 0, int(math.copysign(rate, cmd.yaw_deg_s)))
    else:
        heading = round(math.degrees(math.atan2(cmd.vy_mm_s, cmd.vx_mm_s))) % 360
        top = grid.top_walk(heading)
        if cmd.speed_mm_s > top:
            notes.append(f"clipped to {top:.0f} mm/s at {heading} deg")
        want = Wanted(heading, min(round(cmd.speed_mm_s), math.floor(top)))
    asked = _motion(bank, want.name)
    note = "; ".join(notes)
    for goal in (current, choice.goal):
        if goal is not None and goal != bank.stand and _serves(_motion(bank, goal), asked):
            return goal, note
    if want.speed_mm_s == 0 and want.yaw_deg_s == 0:
        return choice.goal, note
    return want.name, note


@dataclass
class _Place:
    """Where the stream is: a show (the bank's or a switch's) and its segment."""

    show: Show
    seg: int

    @property
    def row(self) -> SegmentRow:
        """The segment's row."""
        return self.show.rows[self.seg]


@dataclass
class DriveStream:
    """One drive on a streamed controller (see the module).

    Attributes:
        bank: the bank export's show (it starts standing there).
        mapping: the bank's moves, for the display and :func:`steer`.
        link: the port.
        say: the display.
        poll: the input (through its failsafe) at the run's time [s].
        steer_to: a command and the goal now -> the goal and a note.
        plans: the worker planning switches (None: the bank only).
        stops: how many stop signals have come (1: stand and end; 2: at once).
        latencies: frames from each goal's change to the first frame of its motion.
    """

    bank: Show
    mapping: Bank
    link: Link
    say: Say
    poll: Callable[[float], Reading]
    steer_to: Callable[[Command, str | None], tuple[str, str]]
    plans: PlanAhead | None = None
    stops: Callable[[], int] = lambda: 0
    latencies: list[int] = field(default_factory=list)
    goal: str = ""
    ending: bool = False
    _changed_at: int | None = None
    _changed_from: str = ""
    _cmd: Command | None = None
    _refused: set[tuple[str | None, str]] = field(default_factory=set)

    def _stand(self) -> str:
        return self.mapping.stand

    def _input(self, now: float, pacer: Pacer, after: str | None) -> None:
        """Poll the input; a new goal is said and its switch asked at once."""
        reading = self.poll(now)
        if reading.command is None or self.stops():
            self.ending = True
        cmd = Command() if self.ending else reading.command or Command()
        goal, note = self.steer_to(cmd, self.goal or None)
        if (after, goal) in self._refused and wanted_of_name(goal) is not None:
            goal = self.mapping.choose(cmd, None).goal
            note = "; ".join(n for n in (note, "its switch was refused: the bank's nearest")
                             if n)
        if cmd != self._cmd or goal != self.goal:
            _, v, yaw = _motion(self.mapping, goal)
            extra = "; ".join(n for n in (note, reading.note) if n)
            self.say(f"command {cmd.text()} -> {goal} ({v:.0f} mm/s, {yaw:+.0f} deg/s)"
                     + (f"; {extra}" if extra else ""))
        if goal != self.goal:
            self._changed_at, self._changed_from = pacer.frames, after or self._stand()
            if self.plans is not None and self._needs_switch(goal, after):
                self.plans.get(after, goal)
        self._cmd, self.goal = cmd, goal

    def _needs_switch(self, goal: str, after: str | None) -> bool:
        """Whether reaching ``goal`` from ``after`` takes a planned switch."""
        if goal == self._stand() or goal == after:
            return False
        return wanted_of_name(goal) is not None or (
            after is not None and wanted_of_name(after) is not None)

    def _after(self, place: _Place) -> str | None:
        """The move the robot is in at the end of the segment (None: standing)."""
        target = place.row.target
        return None if target == self._stand() or target not in (
            *self.mapping.moves, *(place.show.routes.goals if place.show.routes else ())) \
            or place.row.kind == "stop" else target

    def _bank_copy(self, place: _Place) -> _Place:
        """The bank's segment when it is this one, frame for frame; else this one."""
        if place.show is self.bank:
            return place
        row = place.row
        for i, r in enumerate(self.bank.rows):
            if r.name == row.name and r.frames == row.frames and \
                    self.bank.frames[r.first:r.first + r.frames] == \
                    place.show.frames[row.first:row.first + row.frames]:
                return _Place(self.bank, i)
        return place

    def _route(self, place: _Place, goal: str) -> _Place | None:
        """The next segment toward ``goal`` by the show's own routes (None: it has none)."""
        routes = place.show.routes
        if routes is None or goal not in routes.goals:
            return None
        return _Place(place.show, routes.table[place.seg][routes.goals.index(goal)])

    def _switch(self, place: _Place, goal: str) -> _Place | None:
        """The planned switch's first segment toward ``goal``, when it may start here."""
        here = self._after(place)
        if self.plans is None or (here, goal) in self._refused:
            return None
        sw = self.plans.get(here, goal)
        if sw is None:
            return None
        if sw.show is None:
            self._refused.add((here, goal))
            self.say(f"switch {here or 'stand'} -> {goal} refused: {sw.reason}")
            return None
        row = place.row
        mine = sw.show.segment(row.name)
        other = sw.show.rows[mine]
        if sw.show.frames[other.first:other.first + other.frames] != \
                place.show.frames[row.first:row.first + row.frames]:
            self._refused.add((here, goal))
            self.say(f"switch {here or 'stand'} -> {goal} refused: its {row.name} is timed "
                     "otherwise than the one playing")
            return None
        first = f"{here}->{goal}" if here is not None else f"start:{goal}"
        self.say(f"switch {here or 'stand'} -> {goal} ready (planned in {sw.seconds:.2f} s)")
        return _Place(sw.show, sw.show.segment(first))

    def _next(self, place: _Place) -> _Place:
        """The segment after ``place`` (see the module)."""
        goal = self._stand() if self.ending else self.goal
        row = place.row
        at_rest = row.kind in ("loop", "hold")
        if not at_rest or goal == self._stand() or not self._needs_switch(
                goal, self._after(place)):
            nxt = self._route(place, goal)
            if nxt is not None:
                return self._bank_copy(nxt)
        if at_rest:
            nxt = self._switch(place, goal)
            if nxt is not None:
                return nxt
            if (self._after(place), goal) in self._refused:     # through standing
                nxt = self._route(place, self._stand())
                if nxt is not None:
                    return self._bank_copy(nxt)
        # the move playing holds: its loop (or the stand) again, by the show's own routes
        here_goal = self._after(place) or self._stand()
        nxt = self._route(place, here_goal)
        return self._bank_copy(nxt) if nxt is not None else place

    def run(self, now: Callable[[], float]) -> Pacer:
        """Play until the input ends (or two stops); returns the pacing figures."""
        pacer = Pacer(self.bank.period_s)
        routes = self.bank.routes
        start = routes.goal_segments[routes.stand_goal] if routes and \
            routes.stand_goal is not None else 0
        place = _Place(self.bank, start)
        self.goal = self._stand()
        last = ""
        while True:
            row = place.row
            if row.name != last:
                _, v, yaw = _motion(self.mapping, row.target)
                self.say(f"playing {row.name} ({v:.0f} mm/s, {yaw:+.0f} deg/s)")
                last = row.name
            if self._changed_at is not None and row.target != self._changed_from:
                self.latencies.append(pacer.frames - self._changed_at)
                self.say(f"latency {self.latencies[-1]} frames to {self.goal}")
                self._changed_at = None
            for k in range(row.first, row.first + row.frames):
                self._input(now(), pacer, self._after(place))
                if self.stops() > 1:
                    self.link.write(self.bank.release)
                    self.say("stopped at once: servos released")
                    return pacer
                pacer.next()
                self.link.write(place.show.frames[k])
            if self.ending and row.name == f"hold:{self._stand()}":
                return pacer
            place = self._next(place)
