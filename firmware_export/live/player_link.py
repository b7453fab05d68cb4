"""Commanding a library player (PIC18 or AVR): command bytes out, reported segments in.

The player's manifest lists its commands (``player.commands``) and its segments; the
player sends each segment's index as one byte when it starts. A script sends each goal's
command and waits until the player reports that goal's segment and then the segment after
it (the goal played once), then the next goal; the end (or a stop) sends the stand command
and waits for ``hold:stand``. Keys (:func:`key_player`) send each key's command as it is
typed, and show the segments reported.

A player with a link watchdog (the manifest's ``player.watchdog``) stands when it receives
no byte for the watchdog's time: while it plays, a keep-alive byte (0x00, no command) goes
out whenever a quarter of that time has passed without a byte sent.

A player that reports nothing at all within :data:`SILENT_S` of a first command to move
is refused in one line naming the baud and the wiring; a player at rest (already in the
goal's segment) reports nothing more, so a goal it is already at is not waited on (and
silence after a first command to stand is a player standing already).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

from firmware_export.live.serial_link import Link
from firmware_export.live.show import Show
from firmware_export.routes import KEEPALIVE, Routes
from gaits.infra.errors import HexaplanError

__all__ = ["command_player", "key_player", "goal_player", "SILENT_S", "REPORT_TIMEOUT_S"]

#: Longest wait for the player to report a segment [s], once it has reported one.
REPORT_TIMEOUT_S = 30.0
#: Longest wait for a first report after the first command [s].
SILENT_S = 2.0


class _Player:
    """What the player has reported, and the waits on it."""

    def __init__(self, show: Show, link: Link, say: Callable[[str], None],
                 stopped: Callable[[], bool]) -> None:
        self.show, self.link, self.say, self.stopped = show, link, say, stopped
        self.reported: list[str] = []
        self.sent_at: float | None = None
        self.first_moves = False
        watchdog = (show.manifest.get("player") or {}).get("watchdog")
        self.keepalive_s = watchdog["s"] / 4 if isinstance(watchdog, dict) else None
        self.written = time.monotonic()

    def write(self, data: bytes) -> None:
        self.link.write(data)
        self.written = time.monotonic()

    def keep_alive(self) -> None:
        """A keep-alive byte when a quarter of the player's watchdog time has passed."""
        if self.keepalive_s is not None and time.monotonic() - self.written >= self.keepalive_s:
            self.write(KEEPALIVE)

    def send(self, goal: str) -> None:
        routes = _routes(self.show)
        self.write(routes.commands[goal].encode("ascii"))
        if self.sent_at is None:     # silence after a move is a silent player; after
            self.sent_at = time.monotonic()    # stand, a player at rest
            self.first_moves = routes.stand_goal is None or \
                goal != routes.goals[routes.stand_goal]

    def read(self) -> list[str]:
        self.keep_alive()
        names = []
        for b in self.link.read_available():
            name = self.show.rows[b].name if b < len(self.show.rows) else f"#{b}"
            self.reported.append(name)
            self.say(f"player: {name}")
            names.append(name)
        if not self.reported and self.sent_at is not None and self.first_moves and \
                time.monotonic() - self.sent_at > SILENT_S:
            baud = (self.show.manifest.get("player") or {}).get("baud", "its")
            raise HexaplanError(
                f"{self.link.name}: the player reported nothing within {SILENT_S:g} s of its "
                f"first command; expected a running library player at {baud} baud, 8N1 "
                "(check the baud, the TX and RX wires crossed, a common ground, and that "
                "the firmware is flashed)")
        return names

    def wait_for(self, segment: str, then_one_more: bool) -> None:
        """Until ``segment`` is reported (and, with ``then_one_more``, the one after)."""
        if not then_one_more and self.reported and self.reported[-1] == segment:
            return                               # already there: a player at rest is silent
        deadline = time.monotonic() + REPORT_TIMEOUT_S
        seen = False
        while time.monotonic() < deadline:
            for name in self.read():
                if seen and then_one_more:
                    return
                if name == segment:
                    seen = True
                    if not then_one_more:
                        return
            if self.stopped():
                return
            if not self.reported and segment.startswith("hold:") and not then_one_more \
                    and self.sent_at is not None \
                    and time.monotonic() - self.sent_at > SILENT_S:
                self.say(f"player: no report: at rest in {segment} already")
                return
            time.sleep(0.002)
        raise HexaplanError(f"{self.link.name}: the player reported no {segment} within "
                            f"{REPORT_TIMEOUT_S:g} s; expected a running library player")


def command_player(show: Show, link: Link, goals: Sequence[str], say: Callable[[str], None],
                   stopped: Callable[[], bool] = lambda: False) -> list[str]:
    """Send ``goals`` in turn, then stand; returns the segments the player reported.

    Raises:
        HexaplanError: a goal the player has not, or a player that reports nothing.
    """
    routes = _routes(show)
    player = _Player(show, link, say, stopped)
    stand = routes.goals[routes.stand_goal or 0]
    for goal in goals:
        if goal not in routes.commands:
            raise HexaplanError(f"moves: got {goal!r}; expected one of {', '.join(routes.goals)}")
        if stopped():
            break
        player.send(goal)
        target = show.rows[routes.goal_segments[routes.goals.index(goal)]].name
        player.wait_for(target, then_one_more=goal != stand)
    player.send(stand)
    player.wait_for(show.rows[routes.goal_segments[routes.goals.index(stand)]].name,
                    then_one_more=False)
    return player.reported


def key_player(show: Show, link: Link, keys: Callable[[], str], say: Callable[[str], None],
               stopped: Callable[[], bool] = lambda: False) -> list[str]:
    """Each key typed sends its goal's command (``q``: stand, then end); reports shown.

    ``keys`` returns the keys typed since it was last called ("" when none).
    """
    routes = _routes(show)
    player = _Player(show, link, say, stopped)
    by_key = {c: g for g, c in routes.commands.items()}
    stand = routes.goals[routes.stand_goal or 0]
    say("keys: " + ", ".join(f"{c!r} {g}" for g, c in routes.commands.items())
        + ", 'q' stand and quit")
    while not stopped():
        for ch in keys():
            if ch == "q":
                player.send(stand)
                player.wait_for(show.rows[routes.goal_segments[routes.goals.index(stand)]]
                                .name, then_one_more=False)
                return player.reported
            if ch in by_key:
                player.send(by_key[ch])
        player.read()
        time.sleep(0.005)
    player.send(stand)
    player.wait_for(show.rows[routes.goal_segments[routes.goals.index(stand)]].name,
                    then_one_more=False)
    return player.reported


def goal_player(show: Show, link: Link, next_goal: Callable[[], str | None],
                say: Callable[[str], None], stopped: Callable[[], bool] = lambda: False
                ) -> list[str]:
    """Send each new goal ``next_goal`` gives (None: the end: stand).

    The reports are shown with the time since the goal was sent; keep-alives go out as
    for every player.
    """
    routes = _routes(show)
    player = _Player(show, link, say, stopped)
    stand = routes.goals[routes.stand_goal or 0]
    sent: str | None = None
    sent_at = time.monotonic()
    say_report = player.say

    def timed(line: str) -> None:
        say_report(f"{line} (+{time.monotonic() - sent_at:.2f} s after the command)")

    player.say = timed
    while not stopped():
        goal = next_goal()
        if goal is None:
            break
        if goal != sent:
            if goal not in routes.commands:
                raise HexaplanError(f"drive: the bank move {goal!r} is no command of the "
                                    f"player; expected one of {', '.join(routes.goals)}")
            player.send(goal)
            sent, sent_at = goal, time.monotonic()
        player.read()
        time.sleep(0.005)
    if sent != stand:
        player.send(stand)
        sent_at = time.monotonic()
    player.wait_for(show.rows[routes.goal_segments[routes.goals.index(stand)]].name,
                    then_one_more=False)
    return player.reported


def _routes(show: Show) -> Routes:
    routes = show.routes
    if routes is None or routes.stand_goal is None:
        raise HexaplanError(f"{show.name}: the player has no commands; expected a library's "
                            "player")
    return routes
