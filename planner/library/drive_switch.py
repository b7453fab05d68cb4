"""A switch between drive moves planned on demand: a command the bank has no move for.

``hexaplan drive``'s continuous mode asks for a walk at any heading and speed the
envelope allows (or a turn at any rate) while the robot plays another move. The switch is
a library of its own, made from the drive library: the move playing (a bank move or an
earlier commanded one), the new move and the transition from one to the other (none when
standing: the new move's start is the way in), with every other part of the drive library
(robot, defaults, standing pose, blend bounds) kept. It is planned with the bank's
acceleration share, so a move it shares with the bank (or with an earlier switch) is
timed as there; :mod:`firmware_export.live.plan_ahead` exports and checks the segments a
switch can play (:func:`switch_segments`).

A commanded move's name says what it is: ``go_<heading>_<speed>`` (heading in whole
degrees from forward, counter-clockwise, speed in whole mm/s), ``turn_left_<rate>`` and
``turn_right_<rate>`` (whole deg/s). Its walk is the envelope's tuned walk at the heading
(:func:`~planner.library.drive_bank.walk_entry`), its stride that speed's, as a bank
move's; it is held to the envelope like any move. Where the entry's cycle is too short
for that stride (the library's step height, the bank's acceleration share), the switch is
planned again with a longer cycle at the same speed (:func:`longer_cycle`).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, replace
from types import MappingProxyType
from typing import Any

from gaits.infra.errors import HexaplanError
from gaits.library.library_file import LibrarySpec
from gaits.library.moves import move_spec
from gaits.spec import GaitSpec
from planner.errors import CycleTooShortError
from planner.library.drive_bank import turn_data, turn_entry, walk_data, walk_entry
from planner.model.robot import Robot
from planner.speed_envelope import Envelope, check_move_speeds, read_envelope

__all__ = ["Wanted", "wanted_of_name", "switch_library", "switch_segments", "DriveMoves",
           "longer_cycle"]

_WALK = re.compile(r"go_(\d{3})_(\d{1,4})$")
_TURN = re.compile(r"turn_(left|right)_(\d{1,3})$")


@dataclass(frozen=True, order=True)
class Wanted:
    """A commanded move on the command grid.

    A walk (``heading_deg``, ``speed_mm_s``) or a turn on the spot (``heading_deg`` None,
    ``yaw_deg_s`` signed, counter-clockwise +), each in whole units.
    """

    heading_deg: int | None
    speed_mm_s: int = 0
    yaw_deg_s: int = 0

    @property
    def name(self) -> str:
        """The move's name (see the module)."""
        if self.heading_deg is None:
            side = "left" if self.yaw_deg_s > 0 else "right"
            return f"turn_{side}_{abs(self.yaw_deg_s)}"
        return f"go_{self.heading_deg:03d}_{self.speed_mm_s}"


def wanted_of_name(name: str) -> Wanted | None:
    """The commanded move a name says (None: no such name, e.g. a bank move's)."""
    walk = _WALK.match(name)
    if walk:
        return Wanted(int(walk.group(1)) % 360, int(walk.group(2)))
    turn = _TURN.match(name)
    if turn:
        rate = int(turn.group(2))
        return Wanted(None, 0, rate if turn.group(1) == "left" else -rate)
    return None


class DriveMoves:
    """A drive library's moves by name: its own and bank moves, and commanded ones.

    ``lib``: the library with its bank made (:func:`~planner.library.drive_bank.with_bank`).
    """

    def __init__(self, lib: LibrarySpec, robot: Robot) -> None:
        if lib.bank is None or lib.envelope_path is None or lib.document is None:
            raise HexaplanError(f"{lib.name}: no drive bank; expected a library with a "
                                "drive section")
        self.lib, self.robot = lib, robot
        self.env: Envelope = read_envelope(lib.envelope_path, robot)
        defaults = lib.document.data.get("defaults") if isinstance(lib.document.data,
                                                                   dict) else None
        self.defaults: dict[str, Any] = defaults if isinstance(defaults, dict) else {}

    def spec(self, name: str, cycle_s: float | None = None) -> GaitSpec:
        """The move ``name``'s spec (a commanded walk: with ``cycle_s`` [s], when given).

        Raises:
            HexaplanError: no such move, or a commanded one beyond the envelope.
        """
        if name in self.lib.moves:
            return self.lib.moves[name]
        wanted = wanted_of_name(name)
        doc = self.lib.document
        if wanted is None or doc is None:
            raise HexaplanError(f"drive: no move {name!r}; expected a move of the library, "
                                "go_<heading>_<speed> or turn_left|right_<rate>")
        if wanted.heading_deg is None:
            raw, _ = turn_data(turn_entry(self.env), self.env, self.robot,
                               float(wanted.yaw_deg_s), self.defaults)
        else:
            raw, _ = walk_data(walk_entry(self.env, float(wanted.heading_deg)), self.env,
                               self.robot, float(wanted.heading_deg),
                               float(wanted.speed_mm_s), self.defaults, cycle_s)
        spec = move_spec(doc, name, raw)
        check_move_speeds(self.env, {name: spec}, self.lib.envelope_path.name
                          if self.lib.envelope_path else "the envelope")
        return spec


def switch_library(moves: DriveMoves, playing: str | None, new: str,
                   cycle_s: float | None = None) -> LibrarySpec:
    """The library of one switch (see the module): ``playing`` (None: standing) to ``new``.

    ``cycle_s``: the cycle of ``new``, a commanded walk, when not its envelope entry's
    (:func:`longer_cycle`).

    Raises:
        HexaplanError: as :meth:`DriveMoves.spec`; ``new`` is ``playing``.
    """
    if new == playing:
        raise HexaplanError(f"drive: a switch from {new} to itself")
    specs = {new: moves.spec(new, cycle_s)}
    pairs: tuple[tuple[str, str], ...] = ()
    if playing is not None:
        specs = {playing: moves.spec(playing), **specs}
        pairs = ((playing, new),)
    lib = moves.lib
    stand = next(iter(lib.poses))              # the standing pose only: no other blends
    return replace(lib, name=f"{lib.name}-switch", moves=MappingProxyType(specs), pairs=pairs,
                   poses=MappingProxyType({stand: lib.poses[stand]}),
                   sequences=MappingProxyType({}), commands=MappingProxyType({}), bank=None,
                   through_standing=False)


def longer_cycle(err: CycleTooShortError, period_s: float) -> float:
    """The whole-frame cycle [s] to try after ``err``, at the same speed (a longer stride).

    An envelope entry's cycle may be a little short for a commanded walk: the entry's walk
    was proven at its own heading, with its own step height (a library may keep another)
    and the whole acceleration limits (a bank plays at its share). Where acceleration
    binds, the shortest cycle grows as the square root of the stride, so at speed ``v``
    (stride ``v T``) a cycle ``T`` fits once ``T >= shortest^2 / cycle``; at least a frame
    longer, whole frames.
    """
    want = max(err.shortest_s ** 2 / err.cycle_s, err.cycle_s + period_s)
    return math.ceil(want / period_s - 1e-9) * period_s


def switch_segments(lib: LibrarySpec, playing: str | None, new: str) -> tuple[str, ...]:
    """The segments a switch plays.

    The stand, the loop playing, the transition, the new loop and its stop; from
    standing, the new move's start instead of the loop playing and the transition. The
    loop playing is in it to be compared, frame for frame, with the one played. The
    playing move's start and stop, and the new move's start after a transition, are
    never played from a switch (the robot is already in that loop and leaves it by the
    transition), so they are not exported with it.
    """
    stand = f"hold:{next(iter(lib.poses))}"
    if playing is None:
        return (stand, f"start:{new}", f"loop:{new}", f"stop:{new}")
    return (stand, f"loop:{playing}", f"loop:{new}", f"stop:{new}", f"{playing}->{new}")
