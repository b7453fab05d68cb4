"""A robot's speed envelope: the highest speed it sustains at each heading, and turning.

``hexaplan envelope`` computes one (``firmware_export.tuning.envelope_search``) and writes it as
``envelope.json``; a motion library cites it with ``envelope: FILE`` and every walking
move of the envelope's pattern with a fixed cycle is held to it
(:func:`check_move_speeds`): its translation speed against the entry at its heading (the
smaller of the two computed headings around it), its yaw rate against the turn. A move
with a fastest cycle asks for no speed (its speed is what its servos allow), so it is not
compared.

Headings are degrees counter-clockwise from forward (90: left); speeds are mm/s, the
turn deg/s.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import Field

from gaits.infra.disk_cache import content_digest
from gaits.infra.errors import HexaplanError, SpecError
from gaits.infra.fields import StrictModel, number
from gaits.infra.validation import validate
from gaits.infra.yaml_source import read_yaml
from gaits.spec import GaitSpec
from planner.model.robot import Robot

__all__ = ["EnvelopeEntry", "Envelope", "ENVELOPE_FORMAT", "robot_digest", "envelope_json",
           "read_envelope", "check_move_speeds"]

ENVELOPE_FORMAT = 1
_Speed = Annotated[float, number(0, 1e5)]


@dataclass(frozen=True)
class EnvelopeEntry:
    """One heading's (or the turn's) highest sustained speed.

    Attributes:
        heading_deg: the heading [deg], or None for the turn on the spot.
        speed: mm/s (deg/s for the turn); None if no variant passed at this heading.
        stride: its stride per cycle, mm (deg for the turn).
        cycle_time_s: its cycle [s].
        binding: what binds there (the timing's servo limit, or why none passed).
        values: every tuned key's value.
    """

    heading_deg: float | None
    speed: float | None
    stride: float | None
    cycle_time_s: float | None
    binding: str
    values: Mapping[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class Envelope:
    """A robot's envelope for one pattern (see the module).

    ``search``: how it was searched (``budget`` per heading, ``seed``, ``heading_step_deg``).
    """

    robot: str
    robot_digest: str
    pattern: str
    target: str
    min_margin_mm: float
    headings: tuple[EnvelopeEntry, ...]
    turn: EnvelopeEntry | None
    search: Mapping[str, float] = field(default_factory=dict)

    def allowed(self, heading_deg: float) -> EnvelopeEntry:
        """The entry that bounds a walk at ``heading_deg``: the slower of its neighbours."""
        rows = sorted(self.headings, key=lambda e: e.heading_deg or 0.0)
        h = heading_deg % 360.0
        for row in rows:
            if abs(h - (row.heading_deg or 0.0)) < 1e-9:
                return row
        for i, row in enumerate(rows):
            nxt = rows[(i + 1) % len(rows)]
            a, b = row.heading_deg or 0.0, nxt.heading_deg or 0.0
            if (h - a) % 360.0 < ((b - a) % 360.0 or 360.0):
                return min(row, nxt, key=lambda e: -1.0 if e.speed is None else e.speed)
        return rows[0]  # pragma: no cover - the headings cover the circle


def robot_digest(robot: Robot) -> str:
    """What an envelope is tied to: the robot's model (legs, servos, masses, safety).

    Not its controllers' sections (pins, addresses): editing a pin map keeps the envelope.
    """
    return content_digest(robot)


def _entry(e: EnvelopeEntry) -> dict[str, Any]:
    return {"heading_deg": e.heading_deg, "speed": None if e.speed is None else round(e.speed, 6),
            "stride": e.stride, "cycle_time_s": None if e.cycle_time_s is None else round(
                e.cycle_time_s, 6), "binding": e.binding, "values": dict(e.values)}


def envelope_json(env: Envelope) -> dict[str, Any]:
    """``envelope.json`` as plain data."""
    return {"format_version": ENVELOPE_FORMAT, "robot": env.robot,
            "robot_digest": env.robot_digest, "pattern": env.pattern, "target": env.target,
            "min_stability_margin_mm": env.min_margin_mm, "speed_units": {
                "headings": "mm/s", "turn": "deg/s"},
            "headings": [_entry(e) for e in env.headings],
            "turn": None if env.turn is None else _entry(env.turn),
            "search": dict(env.search)}


class _EntryModel(StrictModel):
    heading_deg: Annotated[float, number(0, 360)] | None
    speed: _Speed | None
    stride: Annotated[float, number(0, 1e5)] | None
    cycle_time_s: Annotated[float, number(0, 3600)] | None
    binding: Annotated[str, Field(max_length=500)]
    values: dict[Annotated[str, Field(max_length=64)], Annotated[float, number(-1e6, 1e6)]]


class _EnvelopeModel(StrictModel):
    format_version: int
    robot: Annotated[str, Field(max_length=200)]
    robot_digest: Annotated[str, Field(pattern=r"^[0-9a-f]{64}$")]
    pattern: Literal["tripod", "tetrapod", "ripple", "wave"]
    target: Annotated[str, Field(max_length=64)]
    min_stability_margin_mm: Annotated[float, number(0, 500)]
    speed_units: dict[str, str]
    headings: Annotated[list[_EntryModel], Field(min_length=2, max_length=360)]
    turn: _EntryModel | None
    search: dict[Annotated[str, Field(max_length=64)], Annotated[float, number(0, 2**32)]]


def read_envelope(path: Path, robot: Robot) -> Envelope:
    """Read ``envelope.json`` and check it is this robot's (errors: file, line, key)."""
    doc = read_yaml(path)
    m = validate(doc, _EnvelopeModel)
    if m.format_version != ENVELOPE_FORMAT:
        raise SpecError(doc.locate(("format_version",)), "format_version", m.format_version,
                        f"{ENVELOPE_FORMAT} (an envelope of this hexaplan)")
    if m.robot_digest != robot_digest(robot):
        raise SpecError(doc.locate(("robot_digest",)), "robot_digest", m.robot_digest[:12],
                        f"the envelope of robot {robot.name!r} as its file is now (it was "
                        f"computed for {m.robot!r} with other figures: run hexaplan envelope "
                        "again)", problem="envelope of another robot")
    headings = tuple(EnvelopeEntry(e.heading_deg, e.speed, e.stride, e.cycle_time_s,
                                   e.binding, dict(e.values)) for e in m.headings)
    if any(e.heading_deg is None for e in headings):
        raise SpecError(doc.locate(("headings",)), "headings", None,
                        "a heading_deg in every entry")
    turn = None if m.turn is None else EnvelopeEntry(None, m.turn.speed, m.turn.stride,
                                                     m.turn.cycle_time_s, m.turn.binding,
                                                     dict(m.turn.values))
    return Envelope(m.robot, m.robot_digest, m.pattern, m.target, m.min_stability_margin_mm,
                    headings, turn, dict(m.search))


def check_move_speeds(env: Envelope, moves: Mapping[str, GaitSpec], label: str) -> None:
    """Refuse a fixed-cycle move of the envelope's pattern that asks more than it allows.

    ``label`` names the envelope file in the message. The error's key is
    ``moves.<name>.cycle.time_s`` (its line and column are added by the caller).
    """
    for name, spec in moves.items():
        if spec.cycle_time_s is None or spec.pattern.name != env.pattern:
            continue
        dx, dy, dyaw = (float(v) for v in spec.twist_per_cycle)
        speed = math.hypot(dx, dy) / spec.cycle_time_s
        if speed > 1e-9:
            heading = math.degrees(math.atan2(dy, dx)) % 360.0
            entry = env.allowed(heading)
            if entry.speed is None or speed > entry.speed + 1e-9:
                _refuse(name, f"{speed:.2f} mm/s at heading {heading:.1f} deg",
                        entry, "mm/s", label)
        yaw = abs(math.degrees(dyaw)) / spec.cycle_time_s
        if yaw > 1e-9 and env.turn is not None and (
                env.turn.speed is None or yaw > env.turn.speed + 1e-9):
            _refuse(name, f"a yaw rate of {yaw:.2f} deg/s", env.turn, "deg/s", label)


def _refuse(name: str, asked: str, entry: EnvelopeEntry, unit: str, label: str) -> None:
    where = "turning on the spot" if entry.heading_deg is None else \
        f"heading {entry.heading_deg:g} deg"
    most = "nothing (no variant passed)" if entry.speed is None else \
        f"at most {entry.speed:.2f} {unit}"
    raise HexaplanError(f"moves.{name}.cycle.time_s: the move asks {asked}; expected {most} "
                        f"({label}, {where}: bound by {entry.binding})")
