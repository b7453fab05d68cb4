"""A library's drive bank, made from the speed envelope it cites (:mod:`gaits.library.drive`).

For each heading ``h`` (every ``360 / headings`` degrees from forward) and speed level
``f`` the bank has a walking move with the envelope's tuned walk at that heading (the entry
that bounds it: :meth:`~planner.speed_envelope.Envelope.allowed`), its stride scaled by
``f`` and its cycle kept, so its speed is ``f`` times the envelope's there; for each turn
level, a turn on the spot each way with the envelope's turn scaled the same way. Each move
is merged over the library's ``defaults`` and validated as a move of the file, then held to
the envelope (:func:`~planner.speed_envelope.check_move_speeds`). The transitions: between
neighbouring headings at each speed, neighbouring speeds at each heading, neighbouring turn
levels, and from the slowest walk at every heading to the slowest turn each way and back.
"""

from __future__ import annotations

import math
from dataclasses import replace
from types import MappingProxyType
from typing import Any

from gaits.infra.errors import HexaplanError, SpecError
from gaits.library.drive import BankMove, DriveBank, DriveSpec
from gaits.library.library_file import LibrarySpec
from gaits.library.library_model import MAX_PAIRS
from gaits.library.moves import move_spec
from gaits.spec import GaitSpec
from planner.model.kinematics import body_to_leg, leg_to_body
from planner.model.robot import Robot
from planner.speed_envelope import Envelope, EnvelopeEntry, check_move_speeds, read_envelope
from planner.walk import default_stance_xy

__all__ = ["with_bank", "bank_moves", "bank_pairs", "walk_name", "spin_name", "walk_entry",
           "turn_entry", "walk_data", "turn_data"]


def walk_name(heading_deg: int, level: int) -> str:
    """The bank's walking move at ``heading_deg`` and speed ``level`` (from 1)."""
    return f"drive_{heading_deg:03d}_{level}"


def spin_name(left: bool, level: int) -> str:
    """The bank's turn on the spot, to the left (counter-clockwise) or right."""
    return f"spin_{'left' if left else 'right'}_{level}"


def _stance(robot: Robot, radius_mm: float) -> dict[str, dict[str, float]]:
    """Every neutral foot at ``radius_mm`` from its coxa axis, along the standing foot's.

    As ``hexaplan tune`` and ``envelope`` set a stance radius.
    """
    feet = {}
    for leg, (x, y) in zip(robot.legs, default_stance_xy(robot), strict=True):
        u = body_to_leg([x, y, 0.0], leg)[:2]
        u = u / max(math.hypot(*u), 1e-12)
        p = leg_to_body([radius_mm * u[0], radius_mm * u[1], 0.0], leg)
        feet[leg.name] = {"x_mm": round(float(p[0]), 3), "y_mm": round(float(p[1]), 3)}
    return feet


def _raw(entry: EnvelopeEntry, env: Envelope, robot: Robot, stride: dict[str, float],
         defaults: dict[str, Any], cycle_s: float) -> dict[str, Any]:
    """A move's YAML data: the entry's tuned walk with ``stride``.

    The library's ``defaults.swing.step_height_mm``, when given, is kept (the clearance the
    robot's owner asks for); else the envelope's tuned step height.
    """
    v = entry.values
    raw: dict[str, Any] = {"pattern": {"type": env.pattern},
                           "body": {"stride": stride},
                           "cycle": {"time_s": cycle_s}}
    if "duty_factor" in v:
        raw["pattern"]["duty_factor"] = v["duty_factor"]
    if "body_height_mm" in v:
        raw["body"]["height_mm"] = v["body_height_mm"]
    given = (defaults.get("swing") or {}).get("step_height_mm") if isinstance(
        defaults.get("swing"), dict) else None
    if "step_height_mm" in v and given is None:
        raw["swing"] = {"step_height_mm": v["step_height_mm"]}
    if "stance_radius_mm" in v:
        raw["stance"] = _stance(robot, v["stance_radius_mm"])
    return raw


def _down(x: float) -> float:
    """``x`` rounded towards zero to 1e-6 (a stride never above the envelope's)."""
    return math.trunc(x * 1e6) / 1e6 + 0.0


def walk_entry(env: Envelope, heading_deg: float) -> EnvelopeEntry:
    """The envelope's entry that bounds a walk at ``heading_deg``.

    Raises:
        HexaplanError: the envelope found no speed there.
    """
    entry = env.allowed(heading_deg)
    if entry.speed is None or entry.stride is None or entry.cycle_time_s is None:
        raise HexaplanError(f"drive: heading {heading_deg:g} deg: the envelope found no "
                            f"speed there ({entry.binding}); expected a heading it has")
    return entry


def turn_entry(env: Envelope) -> EnvelopeEntry:
    """The envelope's turn on the spot.

    Raises:
        HexaplanError: the envelope found no turn.
    """
    turn = env.turn
    if turn is None or turn.speed is None or turn.stride is None or turn.cycle_time_s is None:
        raise HexaplanError("drive.turns: the envelope found no turn on the spot; "
                            "expected an envelope with a turn")
    return turn


def _speed(entry: EnvelopeEntry) -> float:
    return float(entry.speed or 0.0)


def walk_data(entry: EnvelopeEntry, env: Envelope, robot: Robot, heading_deg: float,
              speed_mm_s: float, defaults: dict[str, Any], cycle_s: float | None = None
              ) -> tuple[dict[str, Any], float]:
    """A walk's YAML data at ``heading_deg`` [deg] and ``speed_mm_s`` [mm/s], and its speed.

    The entry's tuned walk with its cycle kept (or ``cycle_s`` [s]: a longer one, for a
    stride the entry's cycle is too short for) and the stride of that speed, each component
    rounded towards zero to 1e-6 mm (never above the speed asked).
    """
    cycle = float(cycle_s if cycle_s is not None else entry.cycle_time_s or 0.0)
    s = speed_mm_s * cycle
    a = math.radians(heading_deg)
    stride = {k: c for k, c in (("x_mm", _down(s * math.cos(a))),
                                ("y_mm", _down(s * math.sin(a)))) if c != 0.0}
    return _raw(entry, env, robot, stride, defaults, cycle), s / cycle


def turn_data(turn: EnvelopeEntry, env: Envelope, robot: Robot, yaw_deg_s: float,
              defaults: dict[str, Any]) -> tuple[dict[str, Any], float]:
    """A turn on the spot's YAML data at ``yaw_deg_s`` (counter-clockwise +), and its rate.

    The envelope's turn with its cycle kept, the yaw per cycle rounded towards zero.
    """
    cycle = float(turn.cycle_time_s or 0.0)
    yaw = _down(yaw_deg_s * cycle)
    return _raw(turn, env, robot, {"yaw_deg": yaw}, defaults, cycle), yaw / cycle


def bank_moves(drive: DriveSpec, env: Envelope, robot: Robot,
               defaults: dict[str, Any] | None = None
               ) -> tuple[dict[str, dict[str, Any]], tuple[BankMove, ...]]:
    """Each bank move's YAML data, and what it is (heading, level, speed).

    Raises:
        HexaplanError: a heading or the turn where the envelope found no speed.
    """
    data: dict[str, dict[str, Any]] = {}
    moves: list[BankMove] = []
    defaults = defaults or {}
    for i in range(drive.headings):
        h = i * drive.step_deg
        entry = walk_entry(env, float(h))
        for level, f in enumerate(drive.speeds, 1):
            name = walk_name(h, level)
            data[name], speed = walk_data(entry, env, robot, float(h),
                                          f * _speed(entry), defaults)
            moves.append(BankMove(name, h, level, f, speed, 0.0))
    if drive.turns:
        turn = turn_entry(env)
        for left in (True, False):
            for level, f in enumerate(drive.turns, 1):
                name = spin_name(left, level)
                data[name], yaw = turn_data(turn, env, robot, f * _speed(turn) * (
                    1 if left else -1), defaults)
                moves.append(BankMove(name, None, level, f, 0.0, yaw))
    return data, tuple(moves)


def bank_pairs(drive: DriveSpec) -> list[tuple[str, str]]:
    """The bank's transitions (see the module), each way."""
    out: list[tuple[str, str]] = []
    n, step = drive.headings, drive.step_deg
    for level in range(1, len(drive.speeds) + 1):
        for i in range(n if n > 1 else 0):
            a, b = walk_name(i * step, level), walk_name(((i + 1) % n) * step, level)
            out += [(a, b), (b, a)]
    for i in range(n):
        for level in range(1, len(drive.speeds)):
            a, b = walk_name(i * step, level), walk_name(i * step, level + 1)
            out += [(a, b), (b, a)]
    for left in (True, False):
        for level in range(1, len(drive.turns)):
            a, b = spin_name(left, level), spin_name(left, level + 1)
            out += [(a, b), (b, a)]
        if drive.turns:
            for i in range(n):
                a, b = walk_name(i * step, 1), spin_name(left, 1)
                out += [(a, b), (b, a)]
    return list(dict.fromkeys(out))


def with_bank(lib: LibrarySpec, robot: Robot) -> LibrarySpec:
    """``lib`` with its drive bank's moves and transitions (``lib`` itself without one).

    Raises:
        SpecError: at ``drive``: a bank move named like one of the file's, or more
            transitions than a library plans.
        HexaplanError: the envelope has no speed at a heading (or no turn).
    """
    if lib.drive is None or lib.envelope_path is None or lib.document is None:
        return lib
    doc = lib.document
    env = read_envelope(lib.envelope_path, robot)
    defaults = doc.data.get("defaults") if isinstance(doc.data, dict) else None
    data, moves = bank_moves(lib.drive, env, robot,
                             defaults if isinstance(defaults, dict) else None)
    clash = sorted(set(data) & (set(lib.moves) | set(lib.poses)))
    if clash:
        raise SpecError(doc.locate(("drive",)), "drive", clash[0],
                        "bank moves of their own names (drive_<heading>_<level>, "
                        "spin_left_<level>, spin_right_<level>): rename the move",
                        problem=f"the library has a move {clash[0]!r} too")
    specs: dict[str, GaitSpec] = {name: move_spec(doc, name, raw) for name, raw in data.items()}
    check_move_speeds(env, specs, lib.envelope_path.name)
    pairs = tuple(dict.fromkeys([*lib.pairs, *bank_pairs(lib.drive)]))
    if len(pairs) > MAX_PAIRS:
        raise SpecError(doc.locate(("drive",)), "drive", f"{len(pairs)} transitions",
                        f"at most {MAX_PAIRS} with the file's pairs (fewer headings or "
                        "levels)")
    return replace(lib, moves=MappingProxyType({**lib.moves, **specs}), pairs=pairs,
                   drive=None, bank=DriveBank(lib.drive, moves))
