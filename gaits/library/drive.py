"""A library's ``drive`` section: the bank of moves a driven robot is steered with.

::

    envelope: ../envelopes/paper-hexapod-tripod.json
    drive:
      headings: 8                 # a divisor of 360: every 45 deg from forward
      speeds: [0.5, 1.0]          # fractions of the envelope's speed at each heading
      turns: [1.0]                # turning on the spot, fractions of the envelope's turn
      top: 0.9                    # continuous mode's fastest command (default: the top level)

The bank (made by :mod:`planner.library.drive_bank` from the envelope the library cites)
is one walking move a heading and speed level (``drive_<heading>_<level>``, heading in
whole degrees counter-clockwise from forward, level from 1), one turn on the spot a
direction and level (``spin_left_<level>``, ``spin_right_<level>``), and the transitions
between neighbours: the next heading at the same speed, the next speed at the same
heading, the next turn level, and from the slowest speed at every heading to the slowest
turn and back. Standing is every move's start and stop, so any command is reachable.

``top`` bounds the commands ``hexaplan drive`` plans ahead between the bank's moves for a
streamed controller (continuous mode): a walk up to ``top`` of the envelope's speed at its
heading, a turn up to ``top`` of its turn; without it, the bank's highest speed (and turn)
level.

Units: headings in degrees, speeds as fractions (the bank's speeds in mm/s and deg/s).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated

from pydantic import Field, field_validator

from gaits.infra.fields import StrictModel, whole

__all__ = ["DriveModel", "DriveSpec", "BankMove", "DriveBank", "drive_spec", "MAX_LEVELS"]

#: Most speed (or turn) levels a bank may have.
MAX_LEVELS = 4
_Fraction = Annotated[float, Field(gt=0.0, le=1.0)]


class DriveModel(StrictModel):
    """The ``drive`` section as written (see the module)."""

    headings: Annotated[int, whole(1, 72)]
    speeds: Annotated[list[_Fraction], Field(min_length=1, max_length=MAX_LEVELS)]
    turns: Annotated[list[_Fraction], Field(max_length=MAX_LEVELS)] = []
    top: _Fraction | None = None

    @field_validator("headings")
    @classmethod
    def _divides(cls, value: int) -> int:
        if 360 % value:
            raise ValueError(f"a divisor of 360 (every 360/{value} deg is not whole degrees)")
        return value

    @field_validator("speeds", "turns")
    @classmethod
    def _ascending(cls, value: list[float]) -> list[float]:
        if any(b <= a for a, b in zip(value, value[1:], strict=False)):
            raise ValueError("ascending fractions, each once")
        return value


@dataclass(frozen=True)
class DriveSpec:
    """A validated ``drive`` section.

    ``headings``: a divisor of 360; ``speeds``, ``turns``: the levels, as fractions of the
    envelope's speed at each heading and of its turn; ``top``: continuous mode's fastest
    walk and turn, as such fractions (None: the top levels).
    """

    headings: int
    speeds: tuple[float, ...]
    turns: tuple[float, ...]
    top: float | None = None

    @property
    def top_walk(self) -> float:
        """Continuous mode's fastest walk, a fraction of the envelope's speed."""
        return self.top if self.top is not None else self.speeds[-1]

    @property
    def top_turn(self) -> float:
        """Continuous mode's fastest turn, a fraction of the envelope's turn (0: none)."""
        return (self.top if self.top is not None else self.turns[-1]) if self.turns else 0.0

    @property
    def step_deg(self) -> int:
        """Degrees between headings."""
        return 360 // self.headings


def drive_spec(m: DriveModel) -> DriveSpec:
    """The resolved section."""
    return DriveSpec(m.headings, tuple(m.speeds), tuple(m.turns), m.top)


@dataclass(frozen=True)
class BankMove:
    """One move of a drive bank.

    Attributes:
        name: the move's name.
        heading_deg: its heading (None: a turn on the spot).
        level: its speed (or turn) level, from 1.
        fraction: of the envelope's speed (or turn) there.
        speed_mm_s: its body speed [mm/s] (0 for a turn).
        yaw_deg_s: its yaw rate [deg/s] (counter-clockwise positive; 0 for a walk).
    """

    name: str
    heading_deg: int | None
    level: int
    fraction: float
    speed_mm_s: float
    yaw_deg_s: float


@dataclass(frozen=True)
class DriveBank:
    """The bank a ``drive`` section made: its moves, and the section."""

    spec: DriveSpec
    moves: tuple[BankMove, ...]

    def manifest(self) -> dict[str, object]:
        """Plain data for the manifest's ``drive``."""
        return {"headings": self.spec.headings, "speeds": list(self.spec.speeds),
                "turns": list(self.spec.turns), "top": {
                    "walk": self.spec.top_walk, "turn": self.spec.top_turn},
                "moves": {m.name: {"heading_deg": m.heading_deg, "level": m.level,
                                   "fraction": m.fraction,
                                   "speed_mm_s": round(m.speed_mm_s, 3),
                                   "yaw_deg_s": round(m.yaw_deg_s, 3)} for m in self.moves}}
