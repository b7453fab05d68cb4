"""What a library player plays next: goals, command bytes and the route table.

Shared by the PIC18 library player (in flash) and ``hexaplan play`` (on the PC).


A *goal* is where a command sends the robot: a walking move's loop (``loop:<move>``) or a
pose's hold (``hold:<pose>``; ``stand`` is the stop command). At every segment's end the
player takes ``route[segment][goal]``, the first segment of the cheapest way from there to
the goal's segment through the segment graph, computed here on the PC:

- the cost of a way is the frames it plays, standing included: a change from one walk to
  another takes the transition or goes through stop, ``hold:stand`` and start, whichever
  reaches the goal sooner (:func:`route_time`);
- a loop or hold that is its own goal repeats (``route[loop:m][m] = loop:m``);
- a segment from which a goal cannot be reached keeps to its first successor (a sequence's
  chain), and one without successors holds itself.

Command bytes: each goal has one printable ASCII character, chosen in the library file
(``commands``) or by default: space for ``stand`` (stop), else the first letter of the
goal's name not yet taken, then any later letter, then a digit, then any other printable
character (:data:`DEFAULT_KEYS`). ``q`` is never one: it is ``play``'s quit key. The
same characters are every protocol's: a player's command bytes and ``play``'s keys.
"""

from __future__ import annotations

import heapq
import re
from collections.abc import Mapping
from dataclasses import dataclass

from firmware_export.table import FrameTable, SegmentRow
from gaits.infra.errors import HexaplanError

__all__ = ["Routes", "routes_of", "routes_for", "default_commands", "MAX_SEGMENTS",
           "route_time", "DEFAULT_KEYS", "RESERVED_KEYS", "KEEPALIVE", "watchdog_manifest"]

#: The byte a host sends to keep a player's watchdog from firing (no command).
KEEPALIVE = b"\x00"

#: Keys no goal takes: ``play``'s quit key (space is ``stand``'s).
RESERVED_KEYS = frozenset("q")
#: The characters default commands are taken from, after a goal's own letters.
DEFAULT_KEYS = "".join(c for c in "123456789abcdefghijklmnopqrstuvwxyz0"
                       "ABCDEFGHIJKLMNOPQRSTUVWXYZ!\"#$%&'()*+,-./:;<=>?@[\\]^_`{|}~"
                       if c not in RESERVED_KEYS)
#: Segments and goals a one-byte route entry can name.
MAX_SEGMENTS = 255


@dataclass(frozen=True)
class Routes:
    """The player's goals and its route table.

    Attributes:
        goals: goal names (a move or a pose), in the table's order.
        goal_segments: each goal's segment index.
        commands: goal -> its command character.
        table: (segments, goals) next segment index at each segment's end.
        stand_goal: the goal index of ``stand`` (the stop command and RC5), or None.
    """

    goals: tuple[str, ...]
    goal_segments: tuple[int, ...]
    commands: Mapping[str, str]
    table: tuple[tuple[int, ...], ...]
    stand_goal: int | None


def default_commands(goals: tuple[str, ...]) -> dict[str, str]:
    """A command character for each goal in order (space for ``stand``; never ``q``).

    While characters last: goals past the printable characters get none.
    """
    taken: set[str] = {" ", *RESERVED_KEYS}
    out: dict[str, str] = {}
    for goal in goals:
        if goal == "stand":
            out[goal] = " "
            continue
        letters = [c for c in goal.lower() if c.isalpha()]
        pick = next((c for c in letters if c not in taken), None)
        pick = pick or next((c for c in DEFAULT_KEYS if c not in taken), None)
        if pick is None:
            continue
        taken.add(pick)
        out[goal] = pick
    return out


def _goal_of(name: str) -> str | None:
    m = re.fullmatch(r"(loop|hold):(.+?)(@\d+)?", name)
    return m.group(2) if m else None


def routes_of(table: FrameTable, commands: Mapping[str, str] | None = None) -> Routes:
    """The goals, commands and route table of ``table``'s segments (see :func:`routes_for`)."""
    return routes_for(table.segments, table.name,
                      dict(table.commands) if commands is None else commands)


def routes_for(rows: tuple[SegmentRow, ...], name: str,
               commands: Mapping[str, str] | None = None,
               max_segments: int | None = MAX_SEGMENTS,
               every_goal_a_command: bool = True) -> Routes:
    """The goals, commands and route table of ``table``'s segments.

    A sequence's table (names ending ``@<index>``) has one goal, ``stand``: its last hold.

    ``max_segments``: the most a player's route table can name (:data:`MAX_SEGMENTS` for
    a firmware's one-byte entries; None for a host that streams, which has no such bound).
    ``every_goal_a_command``: a player needs one for every goal; a host that streams
    plays goals without a key by name (``--moves``).

    Raises:
        HexaplanError: more than ``max_segments`` segments, or a command that is not one
            printable character of its own.
    """
    if not rows or (max_segments is not None and len(rows) > max_segments):
        raise HexaplanError(f"{name}: {len(rows)} segments; expected 1 to "
                            f"{max_segments} for a library player's one-byte route table")
    goal_seg = _goal_segments(rows)
    goals = tuple(goal_seg)
    chosen = _commands_of(goals, dict(commands or {}))
    missing = [g for g in goals if g not in chosen]
    if missing and every_goal_a_command:
        raise HexaplanError(f"{name}: {len(goals)} moves and poses, {len(missing)} without a "
                            f"command (first {missing[0]!r}); expected at most "
                            f"{len(DEFAULT_KEYS) + 1}, the printable characters a player's "
                            "one-byte command can be")
    _refuse_bad_commands(chosen)
    table_rows = [_routes_to(rows, goal_seg[goal]) for goal in goals]
    by_segment = tuple(tuple(col[s] for col in table_rows) for s in range(len(rows)))
    stand = goals.index("stand") if "stand" in goals else None
    return Routes(goals, tuple(goal_seg[g] for g in goals), chosen, by_segment, stand)


def _goal_segments(rows: tuple[SegmentRow, ...]) -> dict[str, int]:
    """Goal -> its first segment, in table order.

    A sequence's table (names ending ``@<index>``) has one goal, ``stand``: its last hold.
    """
    sequence = all(re.search(r"@\d+$", r.name) for r in rows)
    goal_seg: dict[str, int] = {}
    for i, r in enumerate(rows):
        goal = _goal_of(r.name)
        if goal is not None and (not sequence or (goal == "stand" and i == len(rows) - 1)):
            goal_seg.setdefault(goal, i)
    return goal_seg


def _commands_of(goals: tuple[str, ...], wanted: dict[str, str]) -> dict[str, str]:
    """Each goal's command: the one ``wanted`` gives, else a default that steps aside."""
    chosen = dict(default_commands(goals))
    taken = {c for g, c in wanted.items() if g in goals}
    for goal in list(chosen):                # defaults step aside for chosen characters
        if goal not in wanted and chosen[goal] in taken:
            spare = [c for c in DEFAULT_KEYS if c not in taken and c not in chosen.values()]
            if spare:
                chosen[goal] = spare[0]
            else:
                del chosen[goal]
    for goal, char in wanted.items():
        if goal in goals:
            chosen[goal] = char
    return {g: chosen[g] for g in goals if g in chosen}


def _refuse_bad_commands(chosen: dict[str, str]) -> None:
    """Every command is one printable character, and no two goals share one."""
    seen: dict[str, str] = {}
    for goal, char in chosen.items():
        if len(char) != 1 or not " " <= char <= "~" or char in seen:
            raise HexaplanError(f"commands.{goal}: got {char!r}; expected one printable "
                                "character of its own" + (f" (also {seen[char]}'s)"
                                                          if char in seen else ""))
        seen[char] = goal


def _routes_to(rows: tuple[SegmentRow, ...], target: int) -> list[int]:
    """For every segment, the successor to take toward segment ``target``."""
    n = len(rows)
    into: list[list[int]] = [[] for _ in range(n)]
    for u, r in enumerate(rows):
        for v in r.next:
            into[v].append(u)

    def cost(v: int) -> int:
        return rows[v].frames

    # dist[v]: cost from entering v to entering the target (Dijkstra over reversed edges)
    inf = float("inf")
    dist = [inf] * n
    dist[target] = 0.0
    heap = [(0.0, target)]
    while heap:
        d, v = heapq.heappop(heap)
        if d > dist[v]:
            continue
        for u in into[v]:
            du = cost(u) + d if u != target else 0.0
            if du < dist[u]:
                dist[u] = du
                heapq.heappush(heap, (du, u))
    out = []
    for s, r in enumerate(rows):
        nxt = list(r.next)
        if not nxt:
            out.append(s)
            continue
        best = min(nxt, key=lambda v: (dist[v], nxt.index(v)))
        out.append(best if dist[best] < inf else nxt[0])
    return out


def route_time(routes: Routes, rows: tuple[SegmentRow, ...], at: int, goal: str
               ) -> tuple[int, list[str]]:
    """Frames from the end of segment ``at`` to the start of ``goal``'s segment.

    And the segments played on the way (the route table's choices).
    """
    target = routes.goal_segments[routes.goals.index(goal)]
    column = routes.goals.index(goal)
    frames, seg = 0, at
    names: list[str] = []
    for _ in range(len(rows) + 1):
        seg = routes.table[seg][column]
        if seg == target:
            return frames, names
        frames += rows[seg].frames
        names.append(rows[seg].name)
    return frames, names                     # not reachable: the chain as it goes


def watchdog_manifest(table: FrameTable) -> dict[str, object] | None:
    """The manifest's ``player.watchdog``: its time and what keeps it quiet (None: none)."""
    frames = table.watchdog_frames
    if frames is None or table.watchdog_s is None:
        return None
    return {"s": table.watchdog_s, "frames": frames,
            "keepalive": "any byte received without a framing error (hexaplan play sends "
                         "0x00, which is no command)",
            "fires": f"{frames} frames after the last byte (within a frame): the goal "
                     "becomes stand, as a stand command"}
