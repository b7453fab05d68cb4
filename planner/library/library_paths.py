"""A motion library's geometry and IK: every move's walk, every blend, every held pose.

The first half of planning a library (:mod:`planner.library.library_plan` times it): each walking
move is sampled and IK'd as a walk of one cycle with its start and stop; each transition
pair is laid out (:mod:`gaits.library.transition`) and IK'd from the end of A's cycle; each pose
(stand, rest, pose moves) gets its IK, and the blends between poses (sit down, stand up,
stand to a move's own standing pose) are laid out (:mod:`gaits.library.pose_blend`). A pair whose
layout or IK fails is kept with its reason, not raised.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, Literal, TypeVar, cast

import numpy as np
import numpy.typing as npt

from gaits.infra.disk_cache import DiskCache, content_digest
from gaits.infra.errors import HexaplanError
from gaits.infra.parallel import parallel_map
from gaits.infra.progress import counter
from gaits.library.blend_search import transition_path
from gaits.library.library_file import LibrarySpec, PoseSpec
from gaits.library.pose_blend import Pose, PoseBlendPath, pose_blend, pose_of
from gaits.library.transition import TransitionPath
from planner.ik.joint_path import (
    JointSegment,
    solve_segment,
    standing_angles,
)
from planner.library.drive_bank import with_bank
from planner.library.move_paths import MovePaths, move_paths
from planner.model.kinematics import rotation_rpy
from planner.model.robot import Robot, build_robot, load_robot
from planner.speed_envelope import check_move_speeds, read_envelope
from planner.walk import default_stance_xy

__all__ = ["LibraryPaths", "MovePaths", "BlendPaths", "library_paths", "library_robot"]

Array = npt.NDArray[np.float64]
Progress = Callable[[str], None]


@dataclass(frozen=True)
class BlendPaths:
    """A transition or pose blend, laid out and IK'd.

    Attributes:
        name: segment name (``forward->turn_left``, ``sit_down``, ...).
        kind: ``transition`` (walking to walking) or ``pose`` (held pose to held pose).
        source, target: the moves (or poses) it joins.
        path: the foot path (``path.path`` holds the samples).
        joints: the IK of its samples.
        key: a transition's content_digest (its moves' keys and the blend bounds) when
            planned with a cache; empty otherwise.
    """

    name: str
    kind: Literal["transition", "pose"]
    source: str
    target: str
    path: TransitionPath | PoseBlendPath
    joints: JointSegment
    key: str = ""


@dataclass(frozen=True)
class LibraryPaths:
    """Everything of a library that does not depend on timing.

    Attributes:
        library: the spec.
        robot: its robot.
        moves: walking moves by name, file order.
        poses: held poses by name (``stand`` first).
        hold_angles: (18,) joint angles [rad] of each held pose.
        blends: transitions and pose blends by segment name.
        failed: (source, target) -> why the pair could not be laid out or IK'd.
        safety: the plan-level clearance and torque checks run (on the IK samples here,
            on the timed segments in :func:`~planner.library.library_plan.time_library`);
            False leaves them to the export's checks of the segments as played (a drive
            switch: :mod:`planner.library.drive_switch`).
    """

    library: LibrarySpec
    robot: Robot
    moves: Mapping[str, MovePaths]
    poses: Mapping[str, Pose]
    hold_angles: Mapping[str, Array]
    blends: Mapping[str, BlendPaths]
    failed: Mapping[tuple[str, str], str]
    safety: bool = True


def library_robot(lib: LibrarySpec) -> Robot:
    """The library's robot (its file, or the inline section).

    A library that cites a speed envelope has its fixed-cycle moves checked against it
    here (:func:`planner.speed_envelope.check_move_speeds`).
    """
    if lib.robot_path is not None:
        robot = load_robot(lib.robot_path)
    elif lib.robot_doc is not None:
        robot = build_robot(lib.robot_doc)
    else:  # pragma: no cover - validated
        raise HexaplanError(f"{lib.name}: no robot")
    if lib.envelope_path is not None:
        env = read_envelope(lib.envelope_path, robot)
        try:
            check_move_speeds(env, lib.moves, lib.envelope_path.name)
        except HexaplanError as err:
            raise err.at(lib.source, lib.key_positions) from None
    return robot


def _pose(spec: PoseSpec, robot: Robot) -> Pose:
    stance = (default_stance_xy(robot) if spec.stance_xy_mm is None else
              np.array([spec.stance_xy_mm[n] for n in robot.leg_names]))
    height = spec.height_mm if spec.height_mm is not None else robot.standing_height_mm
    arrays = [stance, rotation_rpy(spec.pose_rpy_rad), np.array(spec.pose_offset_mm),
              np.array(robot.center_of_mass_mm, dtype=float)]
    for a in arrays:
        a.setflags(write=False)
    return Pose(spec.name, robot.leg_names, arrays[0], float(height), arrays[1], arrays[2],
                arrays[3])


def _hold_angles(pose: Pose, robot: Robot) -> Array:
    feet = np.concatenate([pose.stance_xy_mm, np.full((6, 1), -pose.height_mm)], axis=1)
    body = (feet - np.asarray(pose.offset_mm)) @ np.asarray(pose.rotation)
    seg = solve_segment(robot, f"hold:{pose.name}", np.zeros(1), body[None],
                        standing_angles(robot))
    out = np.array(seg.angles_rad[0])
    out.setflags(write=False)
    return out


#: Planning cost of one transition on one core, measured on the example library's 72
#: pairs [s] (blend search, IK and timing: 4.36 s for 72 in ``hexaplan bench library``).
TRANSITION_COST_S = 0.06
#: Transitions above which a library's planning time is said before it starts.
MANY_TRANSITIONS = 100


def planning_estimate_s(lib: LibrarySpec, jobs: int) -> float:
    """About how long planning ``lib``'s transitions takes on ``jobs`` workers [s]."""
    return len(lib.pairs) * TRANSITION_COST_S / max(1, jobs)


def library_paths(lib: LibrarySpec, progress: Progress | None = None,
                  pairs: tuple[tuple[str, str], ...] | None = None,
                  jobs: int | None = None, cache: DiskCache | None = None,
                  safety: bool = True, robot: Robot | None = None) -> LibraryPaths:
    """Lay out and IK every move, pose, pose blend and transition pair of ``lib``.

    Args:
        lib: the library.
        progress: called with a short message per stage.
        pairs: the transition pairs to lay out (default: the library's).
        jobs: worker processes for the transitions (default: one per core, at most one
            per pair); the result is the same, to the bit, for any number.
        cache: keeps each move's and each transition's paths by the content that
            determines them; the result is the same, to the bit, with or without it.
        safety: run the plan-level clearance and torque checks (see
            :class:`LibraryPaths`); False only for a plan whose every played segment the
            export checks.
        robot: the library's robot as :func:`library_robot` gives it, when the caller
            has it (not read again).

    Raises:
        HexaplanError: a move, pose or pose blend fails (each names the library file);
            failing transition pairs are listed in ``failed`` instead.
    """
    report = progress or (lambda _msg: None)
    robot = library_robot(lib) if robot is None else robot
    lib = with_bank(lib, robot)
    if pairs is None:
        pairs = lib.pairs
    robot_key = content_digest(robot) if cache is not None else ""
    moves = move_paths(lib, robot, report, cache, jobs, safety)
    poses = {name: _pose(p, robot) for name, p in lib.poses.items()}
    blends: dict[str, BlendPaths] = {}
    hold: dict[str, Array] = {}
    stand = poses["stand"]
    try:
        for name, pose in poses.items():
            hold[name] = _cached(cache, "hold", functools.partial(_hold_angles, pose, robot),
                                 np.ndarray, robot_key, pose)
        step = next(iter(lib.moves.values())).step_height_mm
        for name, pose in poses.items():
            if name == "stand":
                continue
            there = "sit_down" if name == "rest" else f"stand->{name}"
            back = "stand_up" if name == "rest" else f"{name}->stand"
            blends[there] = _pose_blend(there, stand, pose, "stand", name, robot, hold, step,
                                        cache, robot_key)
            blends[back] = _pose_blend(back, pose, stand, name, "stand", robot, hold, step,
                                       cache, robot_key)
        for name, mp in moves.items():
            own = pose_of(mp.walk.feet.geometry, f"{name}.standing")
            if not own.same_as(stand):
                blends[f"stand->{name}.standing"] = _pose_blend(
                    f"stand->{name}.standing", stand, own, "stand", name, robot, hold,
                    mp.walk.spec.step_height_mm, cache, robot_key)
                blends[f"{name}.standing->stand"] = _pose_blend(
                    f"{name}.standing->stand", own, stand, name, "stand", robot, hold,
                    mp.walk.spec.step_height_mm, cache, robot_key)
    except HexaplanError as err:
        raise err.at(lib.source, lib.key_positions) from None
    failed: dict[tuple[str, str], str] = {}
    todo = list(lib.pairs if pairs is None else pairs)
    for (a, b), result in zip(todo, _transitions(lib, robot, moves, todo, jobs, report, cache),
                              strict=True):
        if isinstance(result, str):
            failed[(a, b)] = result
        else:
            blends[result.name] = result
    return LibraryPaths(lib, robot, MappingProxyType(moves), MappingProxyType(poses),
                        MappingProxyType(hold), MappingProxyType(blends),
                        MappingProxyType(failed), safety)


def _transition(lib: LibrarySpec, robot: Robot, moves: Mapping[str, MovePaths],
                pair: tuple[str, str], key: str = "") -> BlendPaths | str:
    """One pair's transition laid out and IK'd, or why it could not be."""
    a, b = pair
    name = f"{a}->{b}"
    ga, gb = moves[a].walk.feet.geometry, moves[b].walk.feet.geometry
    try:
        tr = transition_path(ga, gb, name, lib.blend_cycles,
                             moves[a].walk.spec.samples_per_cycle, lib.max_blend_cycles)
        previous = np.array(moves[a].joints.cycle.angles_rad[-1])
        seg = _with_loops(solve_segment(robot, name, tr.path.phase, tr.path.feet_mm,
                                        previous), moves[a].joints.cycle,
                          moves[b].joints.cycle, tr.length)
    except HexaplanError as err:
        return str(err)
    return BlendPaths(name, "transition", a, b, tr, seg, key)


def _transitions(lib: LibrarySpec, robot: Robot, moves: Mapping[str, MovePaths],
                 pairs: list[tuple[str, str]], jobs: int | None,
                 report: Progress, cache: DiskCache | None) -> list[BlendPaths | str]:
    """Every pair's transition, in order (in parallel: :mod:`gaits.infra.parallel`).

    With a cache, a pair whose moves and blend bounds are unchanged is taken from it (a
    failure too: the same inputs fail the same way).
    """
    tick = counter(report, "transitions: layout and IK", len(pairs))
    keys = {pair: content_digest("transition", moves[pair[0]].key, moves[pair[1]].key,
                              lib.blend_cycles, lib.max_blend_cycles)
            for pair in pairs} if cache is not None else {}
    out: dict[tuple[str, str], BlendPaths | str] = {}
    for pair in pairs:
        kept = cache.get("transition-paths", keys[pair], (BlendPaths, str)) \
            if cache is not None else None
        if kept is not None:
            out[pair] = kept
            tick()
    todo = [pair for pair in pairs if pair not in out]
    # a change of pattern searches longer blends: those go to the workers first
    weights = [1.0 + 10.0 * abs(lib.moves[a].pattern.duty_factor - lib.moves[b].pattern.duty_factor)
               for a, b in todo]
    done = parallel_map(lambda pair: _transition(lib, robot, moves, pair, keys.get(pair, "")),
                        todo, jobs, weights, tick)
    for pair, result in zip(todo, done, strict=True):
        out[pair] = result
        if cache is not None:
            cache.put("transition-paths", keys[pair], result)
    return [out[pair] for pair in pairs]


#: Samples of each neighbouring loop a transition's joint path carries past its ends.
OVERLAP_SAMPLES = 12


def _with_loops(seg: JointSegment, a: JointSegment, b: JointSegment,
                length: float) -> JointSegment:
    """A transition's IK with A's last and B's first loop samples beyond its ends.

    Its spline then interpolates the same samples as the loops' splines next to the
    junctions, so position, path velocity and path acceleration match them there to
    spline round-off, which toppra needs to start and end at the loops' seam velocities.
    The transition itself is still ``[0, length]``.
    """
    m = OVERLAP_SAMPLES
    arrays = []
    for field in ("angles_rad", "residual_mm"):
        arrays.append(np.concatenate([getattr(a, field)[-m - 1:-1], getattr(seg, field),
                                      getattr(b, field)[1:m + 1]]))
    phase = np.concatenate([a.phase[-m - 1:-1] - 1.0, seg.phase, length + b.phase[1:m + 1]])
    for arr in (phase, *arrays):
        arr.setflags(write=False)
    return JointSegment(seg.segment, phase, arrays[0], arrays[1], seg.deviations)


def _pose_blend(name: str, a: Pose, b: Pose, source: str, target: str, robot: Robot,
                hold: Mapping[str, Array], step_height_mm: float,
                cache: DiskCache | None = None, robot_key: str = "") -> BlendPaths:
    start = hold.get(a.name)
    key = content_digest("pose-blend", robot_key, name, a, b, source, target, step_height_mm,
                      start) if cache is not None else ""

    def compute() -> BlendPaths:
        path = pose_blend(a, b, name, step_height_mm)
        previous = np.array(start) if start is not None else standing_angles(robot)
        seg = solve_segment(robot, name, path.path.phase, path.path.feet_mm, previous)
        return BlendPaths(name, "pose", source, target, path, seg, key)

    return _cached(cache, "pose-blend", compute, BlendPaths, key)


T = TypeVar("T")


def _cached(cache: DiskCache | None, kind: str, compute: Callable[[], T], expect: type,
            *key: Any) -> T:
    """``compute()``, or the cache's entry of ``kind`` for ``key`` (written when missing).

    ``expect``: the type of the value; an entry of another type is not trusted.
    """
    if cache is None:
        return compute()
    k = key[0] if len(key) == 1 and isinstance(key[0], str) else content_digest(kind, *key)
    kept = cache.get(kind, k, expect)
    if kept is not None:
        return cast(T, kept)
    value = compute()
    cache.put(kind, k, value)
    return value
