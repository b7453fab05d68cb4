"""The motion library: one robot's whole repertoire in one YAML file.

A library names one robot, shared ``defaults`` (any gait-spec keys), the ``stand`` pose
(and optionally ``rest``, the sitting pose), named ``moves`` and ``sequences``::

    name: hexapod-moves
    robot: ../robots/paper-hexapod.yaml
    defaults: {pattern: {type: tripod}, cycle: {time_s: fastest}, ...}
    stand: {}                        # the robot's standing pose unless given
    rest: {height_mm: 60.0}          # sit-down / stand-up
    moves:
      forward: {body: {stride: {x_mm: 60.0}}}       # a walking move: a gait
      lean: {hold: {pose: {roll_deg: 6.0}}}         # a pose move
    transitions: {pairs: all, blend_cycles: 1.0, through_standing: false}
    sequences:
      tour: [{move: forward, cycles: 3}, {move: lean, hold_s: 1.0}]

A walking move is a gait spec without ``robot``, ``name`` and the cycle's count and
start/stop flags (the library plans a start, a loop and a stop for every move); its keys
are merged over ``defaults``. Errors name the file, line and column of the key, in the move
or in the defaults it came from (``moves.forward.body.stride.x_mm``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
import numpy.typing as npt

from gaits.infra.errors import InputError, SourceLocation, SpecError
from gaits.infra.fields import Name, StrictModel, read_only
from gaits.infra.validation import validate
from gaits.infra.yaml_source import KeyPath, YamlDocument, read_yaml, referenced_file
from gaits.library.drive import DriveBank, DriveSpec, drive_spec
from gaits.library.library_checks import (
    require_commands,
    require_distinct_c_names,
    require_transitions,
)
from gaits.library.library_model import (
    MAX_PAIRS,
    MAX_SEQUENCE_HOLD_S,
    HoldModel,
    LibraryModel,
    PoseMoveModel,
    SequenceItem,
    TransitionsModel,
)
from gaits.library.moves import move_spec
from gaits.spec import (
    MAX_CYCLES,
    GaitSpec,
    SimulationModel,
    stance_xy,
)

__all__ = ["LibrarySpec", "PoseSpec", "SequenceEntry", "load_library", "build_library",
           "library_json_schema"]

@dataclass(frozen=True)
class PoseSpec:
    """A held pose, resolved (mm, rad).

    Attributes:
        name: ``stand``, ``rest`` or the move's name.
        height_mm: body height above the ground (None: the robot's standing height).
        pose_rpy_rad: (3,) body roll, pitch, yaw offsets [rad].
        pose_offset_mm: (3,) body translation offset [mm].
        stance_xy_mm: {leg: (x, y)} neutral feet in the body frame, or None (robot's).
    """

    name: str
    height_mm: float | None
    pose_rpy_rad: npt.NDArray[np.float64]
    pose_offset_mm: npt.NDArray[np.float64]
    stance_xy_mm: Mapping[str, tuple[float, float]] | None


@dataclass(frozen=True)
class SequenceEntry:
    """A sequence step: ``move`` for ``cycles`` loops (walking) or ``hold_s`` (pose)."""

    move: str
    cycles: int
    hold_s: float


@dataclass(frozen=True)
class LibrarySpec:
    """A validated motion library.

    Attributes:
        name: the library's name (file stem by default).
        source: the file it was read from.
        robot_path, robot_doc: the robot file, or the inline robot section.
        moves: walking moves in file order, each a :class:`GaitSpec` of one cycle with
            start and stop.
        poses: ``stand`` first, then ``rest`` (if given) and the pose moves.
        pairs: (from, to) walking-move pairs that get a transition, in file order.
        blend_cycles, max_blend_cycles: the transitions' blend window bounds [cycles].
        through_standing: unplannable pairs play stop + start instead (listed).
        sequences: name -> its steps.
        simulation: thresholds of ``hexaplan simulate`` for sequences.
        commands: move or pose -> the one-character command a player takes for it (the
            ones not given get defaults: space for ``stand``, else a letter of the name).
        envelope_path: the speed envelope the fixed-cycle moves are held to, or None.
        watchdog_s: a library player stands after this long without a byte received
            (``link.watchdog_s``; 0.5 s by default with a ``drive`` section) [s]; None:
            never.
        drive: the ``drive`` section (:mod:`gaits.library.drive`), until its bank is made.
        bank: the drive bank made from it (its moves are among ``moves``), once made.
        document: the library's document (the bank's moves are merged over its defaults).
        key_positions: dotted key -> (line, column), for later stages' errors.
    """

    name: str
    source: Path | None
    robot_path: Path | None
    robot_doc: YamlDocument | None
    moves: Mapping[str, GaitSpec]
    poses: Mapping[str, PoseSpec]
    pairs: tuple[tuple[str, str], ...]
    blend_cycles: float
    max_blend_cycles: float
    through_standing: bool
    sequences: Mapping[str, tuple[SequenceEntry, ...]]
    simulation: SimulationModel = SimulationModel()
    key_positions: Mapping[str, tuple[int, int]] = field(default_factory=dict)
    commands: Mapping[str, str] = field(default_factory=dict)
    envelope_path: Path | None = None
    watchdog_s: float | None = None
    drive: DriveSpec | None = None
    bank: DriveBank | None = None
    document: YamlDocument | None = None


#: The link watchdog of a library with a ``drive`` section that gives none [s].
DRIVE_WATCHDOG_S = 0.5


def _pose(doc: YamlDocument, name: str, m: HoldModel, key: KeyPath) -> PoseSpec:
    pose = m.pose
    stance = stance_xy(doc, m.stance, (*key, "stance"))
    return PoseSpec(
        name=name, height_mm=m.height_mm,
        pose_rpy_rad=read_only(np.radians([pose.roll_deg, pose.pitch_deg, pose.yaw_deg])),
        pose_offset_mm=read_only([pose.x_mm, pose.y_mm, pose.z_mm]),
        stance_xy_mm=None if stance is None else MappingProxyType(stance))


def build_library(doc: YamlDocument) -> LibrarySpec:
    """Validate a parsed library document into a :class:`LibrarySpec`."""
    m = validate(doc, LibraryModel)
    poses: dict[str, PoseSpec] = {"stand": _pose(doc, "stand", m.stand, ("stand",))}
    if m.rest is not None:
        poses["rest"] = _pose(doc, "rest", m.rest, ("rest",))
    moves: dict[str, GaitSpec] = {}
    for name, raw in m.moves.items():
        if name in ("stand", "rest"):
            raise SpecError(doc.locate(("moves", name)), f"moves.{name}", name,
                            "a move name other than stand and rest (they are the top-level "
                            "poses)", problem="reserved move name")
        if "hold" in raw:
            try:
                pm = validate(doc.sub(("moves", name)), PoseMoveModel)
            except InputError as err:
                raise err.rekeyed(f"moves.{name}") from None
            poses[name] = _pose(doc, name, pm.hold, ("moves", name, "hold"))
        else:
            moves[name] = move_spec(doc, name, raw)
    if not moves and m.drive is None:
        raise SpecError(doc.locate(("moves",) if "moves" in doc.data else ()), "moves",
                        sorted(m.moves), "at least one walking move (a gait), or a drive "
                        "section", problem="no walking move")
    pairs = _pairs(doc, m.transitions, tuple(moves))
    require_distinct_c_names(doc, moves, poses, pairs)
    sequences = {name: _sequence(doc, name, items, moves, poses)
                 for name, items in m.sequences.items()}
    for name, entries in sequences.items():
        require_transitions(doc, name, entries, moves, set(pairs),
                             m.transitions.through_standing)
    if m.drive is not None and m.envelope is None:
        raise SpecError(doc.locate(("drive",)), "drive", "a drive section",
                        "an envelope: FILE beside it (the bank's speeds are fractions of the "
                        "envelope's)", problem="no envelope to make the bank from")
    watchdog = (m.link.watchdog_s if m.link is not None else
                DRIVE_WATCHDOG_S if m.drive is not None else None)
    robot_path, robot_doc = _robot(doc, m, moves)
    stem = doc.path.stem if doc.path is not None else "library"
    return LibrarySpec(
        name=m.name if m.name else _stem_name(doc, stem), source=doc.path,
        robot_path=robot_path, robot_doc=robot_doc, moves=MappingProxyType(moves),
        poses=MappingProxyType(poses), pairs=pairs, blend_cycles=m.transitions.blend_cycles,
        max_blend_cycles=m.transitions.max_blend_cycles,
        through_standing=m.transitions.through_standing,
        sequences=MappingProxyType(sequences), simulation=m.simulation,
        commands=MappingProxyType(require_commands(doc, m.commands, moves, poses)),
        key_positions=MappingProxyType({".".join(map(str, k)): v for k, v in doc.marks.items()
                                        if k}),
        envelope_path=None if m.envelope is None else referenced_file(
            doc, ("envelope",), m.envelope, "an envelope.json of hexaplan envelope"),
        watchdog_s=watchdog, drive=None if m.drive is None else drive_spec(m.drive),
        document=doc)


def _robot(doc: YamlDocument, m: LibraryModel, moves: Mapping[str, GaitSpec]
           ) -> tuple[Path | None, YamlDocument | None]:
    """The library's robot file (or inline section), as its moves resolved it."""
    if moves:
        first = next(iter(moves.values()))
        return first.robot_path, first.robot_doc
    if isinstance(m.robot, str):
        return referenced_file(doc, ("robot",), m.robot, "a robot file",
                               problem=f"robot file not found: {m.robot!r}"), None
    return None, doc.sub(("robot",))


def _stem_name(doc: YamlDocument, stem: str) -> str:
    try:
        return _NameOnly.model_validate({"name": stem}).name
    except ValueError:
        raise SpecError(SourceLocation(doc.path), "name", stem,
                        "a name: key (the file name is not a valid name)",
                        problem="no usable name") from None


class _NameOnly(StrictModel):
    name: Name


def _pairs(doc: YamlDocument, t: TransitionsModel, walking: tuple[str, ...]
           ) -> tuple[tuple[str, str], ...]:
    if t.pairs == "all":
        count = len(walking) * (len(walking) - 1)
        if count > MAX_PAIRS:
            raise SpecError(doc.locate(("transitions", "pairs")), "transitions.pairs", "all",
                            f"at most {MAX_PAIRS} transitions: list the pairs",
                            problem=f"'all' is {count} ordered pairs of {len(walking)} "
                                    "walking moves")
        return tuple((a, b) for a in walking for b in walking if a != b)
    out: list[tuple[str, str]] = []
    for i, (a, b) in enumerate(t.pairs):
        for j, name in enumerate((a, b)):
            if name not in walking:
                raise SpecError(doc.locate(("transitions", "pairs", i, j)),
                                f"transitions.pairs.{i}.{j}", name,
                                f"a walking move ({', '.join(walking)})",
                                problem=f"unknown walking move {name!r}")
        if a == b:
            raise SpecError(doc.locate(("transitions", "pairs", i)), f"transitions.pairs.{i}",
                            [a, b], "two different moves (a move's loop follows itself)")
        if (a, b) in out:
            raise SpecError(doc.locate(("transitions", "pairs", i)), f"transitions.pairs.{i}",
                            [a, b], "each pair once", problem="duplicate pair")
        out.append((a, b))
    return tuple(out)


def _sequence(doc: YamlDocument, name: str, items: list[SequenceItem],
              moves: Mapping[str, GaitSpec], poses: Mapping[str, PoseSpec]
              ) -> tuple[SequenceEntry, ...]:
    out = []
    for i, item in enumerate(items):
        key = ("sequences", name, i)
        dotted = f"sequences.{name}.{i}"
        if item.move in moves:
            if item.hold_s is not None:
                raise SpecError(doc.locate((*key, "hold_s")), dotted + ".hold_s", item.hold_s,
                                f"cycles for the walking move {item.move}")
            out.append(SequenceEntry(item.move, item.cycles or 1, 0.0))
        elif item.move in poses:
            if item.cycles is not None:
                raise SpecError(doc.locate((*key, "cycles")), dotted + ".cycles", item.cycles,
                                f"hold_s for the pose {item.move}")
            out.append(SequenceEntry(item.move, 0, item.hold_s or 0.0))
        else:
            raise SpecError(doc.locate((*key, "move")), dotted + ".move", item.move,
                            f"a move of the library ({', '.join([*moves, *poses])})",
                            problem=f"unknown move {item.move!r}")
    cycles = sum(e.cycles for e in out)
    held = sum(e.hold_s for e in out)
    if cycles > MAX_CYCLES or held > MAX_SEQUENCE_HOLD_S:
        what, got, most = ((f"{cycles} cycles", cycles, f"{MAX_CYCLES} cycles")
                           if cycles > MAX_CYCLES else
                           (f"{held:g} s of holds", held, f"{MAX_SEQUENCE_HOLD_S:g} s of holds"))
        raise SpecError(doc.locate(("sequences", name)), f"sequences.{name}", got,
                        f"at most {most} in one sequence (its steps add up to {what})",
                        problem="the sequence is too long")
    return tuple(out)


def load_library(path: str | Path) -> LibrarySpec:
    """Read and validate a library file (errors: one-line :class:`SpecError`)."""
    return build_library(read_yaml(Path(path)))


def library_json_schema() -> dict[str, Any]:
    """JSON Schema of the library format; a walking move has the gait spec's keys."""
    schema = LibraryModel.model_json_schema()
    schema["title"] = "hexaplan motion library"
    schema["description"] = ("A walking move holds gait-spec keys (see hexaplan schema gait) "
                             "without robot, name, cycle.count and the start/stop flags; "
                             "a pose move is {hold: {...}}.")
    return schema

