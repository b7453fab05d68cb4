"""The motion library as written: the pydantic models of its YAML keys, and their bounds.

:mod:`gaits.library.library_file` validates a file with them and resolves it into a
:class:`~gaits.library.library_file.LibrarySpec`.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import Field, model_validator

from gaits.infra.fields import LegName, Name, StrictModel, number, whole
from gaits.library.drive import DriveModel
from gaits.spec import MAX_CYCLES, PoseModel, SimulationModel, StanceFoot

__all__ = ["HoldModel", "PoseMoveModel", "TransitionsModel", "SequenceItem", "LinkModel",
           "LibraryModel", "MAX_MOVES", "MAX_PAIRS", "MAX_SEQUENCE_STEPS",
           "MAX_SEQUENCE_HOLD_S"]

#: Most moves a library may hold.
MAX_MOVES = 256
#: Most transitions (ordered pairs) a library may plan: ``pairs: all`` grows with the
#: square of the walking moves (1,024 is every pair of 32 moves).
MAX_PAIRS = 1024
#: Most steps a sequence may have, and most cycles and seconds of holds they add up to.
MAX_SEQUENCE_STEPS = 200
MAX_SEQUENCE_HOLD_S = 600.0


class HoldModel(StrictModel):
    """A pose: body height, pose offsets and neutral stance (each optional)."""

    height_mm: Annotated[float, number(1, 2000)] | None = None
    pose: PoseModel = PoseModel()
    stance: dict[LegName, StanceFoot] | None = None


class PoseMoveModel(StrictModel):
    """A pose move: ``hold`` the pose."""

    hold: HoldModel


class TransitionsModel(StrictModel):
    """Which walking-move pairs get a transition, and how it is laid out.

    Attributes:
        pairs: ``all`` (every ordered pair of walking moves) or a list of [from, to].
        blend_cycles: shortest blend window [cycles]; longer ones are tried up to
            ``max_blend_cycles`` to keep the stability margin.
        through_standing: a pair that cannot be planned directly is played as the
            first move's stop and the second's start (listed); without it, such a pair
            is reported with its reason.
    """

    pairs: Literal["all"] | Annotated[list[Annotated[list[Name], Field(
        min_length=2, max_length=2)]], Field(max_length=MAX_PAIRS)] = "all"
    blend_cycles: Annotated[float, number(0.5, 4.0)] = 1.0
    max_blend_cycles: Annotated[float, number(0.5, 6.0)] = 3.0
    through_standing: bool = False

    @model_validator(mode="after")
    def _order(self) -> TransitionsModel:
        if self.max_blend_cycles < self.blend_cycles:
            raise ValueError("max_blend_cycles at least blend_cycles")
        return self


class SequenceItem(StrictModel):
    """One step of a sequence: a walking move for ``cycles``, or a pose for ``hold_s``."""

    move: Name
    cycles: Annotated[int, whole(1, MAX_CYCLES)] | None = None
    hold_s: Annotated[float, number(0.0, 600.0)] | None = None

    @model_validator(mode="after")
    def _one(self) -> SequenceItem:
        if self.cycles is not None and self.hold_s is not None:
            raise ValueError("cycles (a walking move) or hold_s (a pose), not both")
        return self


class LinkModel(StrictModel):
    """The library players' serial link.

    ``watchdog_s``: how long without a byte received before a player stands (None: never).
    """

    watchdog_s: Annotated[float, number(0.1, 60.0)] | None = None


class LibraryModel(StrictModel):
    """A motion library as written in YAML (moves are validated one by one)."""

    name: Name | None = None
    robot: Annotated[str, Field(min_length=1, max_length=4096)] | dict[str, Any]
    defaults: dict[str, Any] = {}
    stand: HoldModel = HoldModel()
    rest: HoldModel | None = None
    moves: Annotated[dict[Name, dict[str, Any]], Field(max_length=MAX_MOVES)] = {}
    transitions: TransitionsModel = TransitionsModel()
    sequences: dict[Name, Annotated[list[SequenceItem],
                                    Field(min_length=1, max_length=MAX_SEQUENCE_STEPS)]] = {}
    simulation: SimulationModel = SimulationModel()
    commands: dict[Name, Annotated[str, Field(min_length=1, max_length=1)]] = {}
    link: LinkModel | None = None
    envelope: Annotated[str, Field(min_length=1, max_length=4096)] | None = None
    drive: DriveModel | None = None
