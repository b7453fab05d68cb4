"""Playing a show on a link: frames on deadlines, moves changed at segment boundaries.

The host does what the firmware does: a segment plays to its end, then the next is taken
along the segment graph toward the commanded goal (the routes of
:mod:`firmware_export.routes`). A walk plays start, ``cycles`` loops and stop; a sequence
its chain; a library follows its goals: a script of moves, or keys.

Stopping: :meth:`Session.stop` (the first Ctrl-C, ``q``, a script's end) sets the goal to
standing and ends the session there (a walk: its stop segment from the current segment's
end); :meth:`Session.abort` (the second Ctrl-C) stops at once and releases the servos.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field

from firmware_export.live.pacing import Pacer
from firmware_export.live.serial_link import Link
from firmware_export.live.show import Show
from firmware_export.routes import Routes, route_time
from gaits.infra.errors import HexaplanError

__all__ = ["Session", "Script"]

Say = Callable[[str], None]


@dataclass
class Script:
    """A list of goals to play in turn, each until its segment has played once."""

    goals: Sequence[str]
    index: int = 0

    def goal(self) -> str | None:
        """The goal now (None: the script is done)."""
        return self.goals[self.index] if self.index < len(self.goals) else None

    def played(self, goal: str) -> None:
        """The segment of ``goal`` has played to its end once: on to the next goal."""
        if self.goal() == goal:
            self.index += 1


@dataclass
class Session:
    """One show on one link.

    Attributes:
        show: what to play.
        link: where.
        say: gets a line for each segment started (and the summary).
        cycles: a walk's loops.
        repeat: gets the segment's name and how often it has played in a row, each time
            one plays again (a loop, a held pose; a terminal redraws it in place), instead
            of another line.
    """

    show: Show
    link: Link
    say: Say
    cycles: int = 1
    goal: str | None = None
    stopping: bool = False
    aborted: bool = False
    played: list[str] = field(default_factory=list)
    repeat: Callable[[str, int], None] = lambda _name, _count: None
    _announced: str | None = None

    def stop(self) -> None:
        """Go to standing at the next segment boundary, then end."""
        self.stopping = True
        if self.show.routes is not None and self.show.routes.stand_goal is not None:
            self.goal = self.show.routes.goals[self.show.routes.stand_goal]

    def abort(self) -> None:
        """Stop at once (the servos are released)."""
        self.aborted = True

    def command(self, goal: str) -> None:
        """Command ``goal`` (a move or pose of a library); refused while stopping."""
        routes = self.show.routes
        if routes is None or goal not in routes.goals:
            raise HexaplanError(f"moves: got {goal!r}; expected one of "
                                f"{', '.join(routes.goals) if routes else '(a walk has none)'}")
        if not self.stopping:
            self.goal = goal

    def _segments(self, script: Script | None) -> Iterator[int]:
        """The segments in playing order (decided at each boundary)."""
        show = self.show
        if show.kind == "sequence":
            yield from range(len(show.rows))
        elif show.kind == "walk":
            yield from self._walk_segments()
        else:
            yield from self._library_segments(script)

    def _walk_segments(self) -> Iterator[int]:
        """A walk's start, its loop ``cycles`` times (until stopped), then its stop."""
        names = {r.kind: i for i, r in enumerate(self.show.rows)}
        if "start" in names:
            yield names["start"]
        for _ in range(self.cycles):
            if self.stopping:
                break
            yield names["loop"]
        if "stop" in names:
            yield names["stop"]

    def _library_segments(self, script: Script | None) -> Iterator[int]:
        """From the stand, each next segment on the route to the goal, until stopped at it."""
        show = self.show
        routes = show.routes
        if routes is None:  # pragma: no cover - show_of gives every library its routes
            raise HexaplanError(f"{show.name}: a library without routes")
        stand = routes.goals[routes.stand_goal] if routes.stand_goal is not None else None
        seg = routes.goal_segments[routes.stand_goal] if routes.stand_goal is not None else 0
        if script is not None:
            self.goal = script.goal() or stand
        while True:
            yield seg
            name = show.rows[seg].name
            if script is not None:
                self._follow(script, routes, seg)
            if self.stopping and self.goal == stand and name == f"hold:{stand}":
                return
            goal = self.goal or stand
            if goal is not None and goal != self._announced and seg != routes.goal_segments[
                    routes.goals.index(goal)]:
                self._announce(routes, seg, goal)
            seg = routes.table[seg][routes.goals.index(goal)] if goal else seg

    def _follow(self, script: Script, routes: Routes, seg: int) -> None:
        """Tell ``script`` which goal was reached and take its next goal (none: stop)."""
        for g, s in zip(routes.goals, routes.goal_segments, strict=True):
            if s == seg:
                script.played(g)
        if script.goal() is None and not self.stopping:
            self.stop()
        elif not self.stopping:
            self.goal = script.goal()

    def _announce(self, routes: Routes, seg: int, goal: str) -> None:
        """Say when ``goal`` will be reached from the end of ``seg``, and by which way."""
        show = self.show
        self._announced = goal
        name = show.rows[seg].name
        frames, way = route_time(routes, show.rows, seg, goal)
        self.say(f"to {goal}: {(frames + show.rows[seg].frames) * show.period_s:.2f}"
                 f" s from now ({' -> '.join([name, *way]) or name})")

    def run(self, script: Script | None = None, between: Callable[[], None] | None = None
            ) -> Pacer:
        """Play until the show ends (or :meth:`abort`); ``between`` runs before each frame.

        Raises:
            PortLostError: the port failed.
        """
        pacer = Pacer(self.show.period_s)
        in_a_row = 0
        for seg in self._segments(script):
            row = self.show.rows[seg]
            again = bool(self.played) and self.played[-1] == row.name
            self.played.append(row.name)
            in_a_row = in_a_row + 1 if again else 1
            if again:
                self.repeat(row.name, in_a_row)
            else:
                self.say(f"playing {row.name}")
            for k in range(row.first, row.first + row.frames):
                if between is not None:
                    between()
                if self.aborted:
                    self.link.write(self.show.release)
                    self.say("stopped at once: servos released")
                    return pacer
                pacer.next()
                self.link.write(self.show.frames[k])
        return pacer
