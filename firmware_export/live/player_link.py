"""Commanding a PIC18 library player: command bytes out, reported segments in.

The player's manifest lists its commands (``player.commands``) and its segments; the
player sends each segment's index as one byte when it starts. A script sends each goal's
command and waits until the player reports that goal's segment and then the segment after
it (the goal played once), then the next goal; the end (or a stop) sends the stand command
and waits for ``hold:stand``.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

from firmware_export.live.serial_link import Link
from firmware_export.live.show import Show
from gaits.infra.errors import HexaplanError

__all__ = ["command_player"]

#: Longest wait for the player to report a segment [s].
REPORT_TIMEOUT_S = 30.0


def command_player(show: Show, link: Link, goals: Sequence[str], say: Callable[[str], None],
                   stopped: Callable[[], bool] = lambda: False) -> list[str]:
    """Send ``goals`` in turn, then stand; returns the segments the player reported.

    Raises:
        HexaplanError: a goal the player has not, or a player that reports nothing.
    """
    routes = show.routes
    if routes is None or routes.stand_goal is None:
        raise HexaplanError(f"{show.name}: the player has no commands; expected a library's "
                            "player")
    reported: list[str] = []

    def wait_for(segment: str, then_one_more: bool) -> None:
        deadline = time.monotonic() + REPORT_TIMEOUT_S
        seen = False
        while time.monotonic() < deadline:
            for b in link.read_available():
                name = show.rows[b].name if b < len(show.rows) else f"#{b}"
                reported.append(name)
                say(f"player: {name}")
                if seen and then_one_more:
                    return
                if name == segment:
                    seen = True
                    if not then_one_more:
                        return
            if stopped():
                return
            time.sleep(0.002)
        raise HexaplanError(f"{link.name}: the player reported no {segment} within "
                            f"{REPORT_TIMEOUT_S:g} s; expected a running library player")

    stand = routes.goals[routes.stand_goal]
    for goal in goals:
        if goal not in routes.commands:
            raise HexaplanError(f"moves: got {goal!r}; expected one of {', '.join(routes.goals)}")
        if stopped():
            break
        link.write(routes.commands[goal].encode("ascii"))
        target = show.rows[routes.goal_segments[routes.goals.index(goal)]].name
        wait_for(target, then_one_more=goal != stand)
    link.write(routes.commands[stand].encode("ascii"))
    wait_for(show.rows[routes.goal_segments[routes.stand_goal]].name, then_one_more=False)
    return reported
