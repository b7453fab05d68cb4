"""A motion library's walking moves: each one's foot paths and IK, in parallel, cached.

The first step of planning a library (:mod:`planner.library.library_paths`) and all that
``validate`` plans: each walking move is sampled and IK'd as a walk of one cycle with its
start and stop.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from gaits.infra.disk_cache import DiskCache, content_digest
from gaits.infra.errors import HexaplanError
from gaits.infra.parallel import parallel_map
from gaits.infra.progress import counter
from gaits.library.library_file import LibrarySpec
from gaits.trajectory import FootTrajectory, foot_trajectory
from planner.ik.joint_path import JointPath
from planner.library.library_safety import ik_safety
from planner.model.robot import Robot
from planner.reach_hint import walk_ik
from planner.walk import Walk, geometry

__all__ = ["MovePaths", "move_paths"]

Progress = Callable[[str], None]


@dataclass(frozen=True)
class MovePaths:
    """A walking move's walk (one cycle, start and stop) and its joint path.

    ``key``: the content_digest of what it is computed from (its spec and the robot), when
    planned with a cache (:mod:`gaits.infra.disk_cache`); empty otherwise.
    """

    name: str
    walk: Walk
    joints: JointPath
    key: str = ""



def move_paths(lib: LibrarySpec, robot: Robot, report: Progress,
               cache: DiskCache | None = None, jobs: int | None = None,
               safety: bool = True) -> dict[str, MovePaths]:
    """Every walking move's foot paths and IK (``validate`` stops here).

    The moves are planned in ``jobs`` processes (:mod:`gaits.infra.parallel`; the same
    result for any number). ``cache``: each move's foot paths and IK are kept by its
    spec's and the robot's content (:mod:`gaits.infra.disk_cache`), as checked
    (``move-paths``) or not (``move-paths-unchecked``). ``safety``: the IK samples'
    clearance and torque are checked (:func:`~planner.library.library_safety.ik_safety`);
    without it a checked entry is taken too, never the other way round.

    Raises:
        HexaplanError: a move that is unstable or unreachable, naming the library file and
            the move's key.
    """
    tick = counter(report, "moves: foot paths and IK", len(lib.moves))
    robot_key = content_digest(robot) if cache is not None else ""
    keys = {name: content_digest("move", robot_key, spec) if cache is not None else ""
            for name, spec in lib.moves.items()}
    found: dict[str, tuple[FootTrajectory, JointPath] | None] = {}
    for name in lib.moves:
        if cache is None:
            break
        kept = cache.get("move-paths", keys[name], tuple)
        if kept is None and not safety:
            kept = cache.get("move-paths-unchecked", keys[name], tuple)
        if kept is not None:
            found[name] = kept
            tick()

    def planned(name: str) -> tuple[FootTrajectory, JointPath] | None:
        try:
            return _move_paths(lib, robot, name, safety)
        except HexaplanError:
            return None                  # planned again here, where the error is raised

    todo = [name for name in lib.moves if name not in found]
    weights = [float(lib.moves[n].samples_per_cycle) for n in todo]
    found.update(zip(todo, parallel_map(planned, todo, jobs, weights, tick), strict=True))
    moves: dict[str, MovePaths] = {}
    for name, spec in lib.moves.items():
        got = found[name] or _move_paths(lib, robot, name, safety)
        if cache is not None and name in todo:
            cache.put("move-paths" if safety else "move-paths-unchecked", keys[name], got)
        moves[name] = MovePaths(name, Walk(spec, robot, got[0]), got[1], keys[name])
    return moves


def _move_paths(lib: LibrarySpec, robot: Robot, name: str, safety: bool = True
                ) -> tuple[FootTrajectory, JointPath]:
    """One walking move's foot paths and IK (errors name the library file and the move)."""
    spec = lib.moves[name]
    try:
        feet = foot_trajectory(geometry(spec, robot), spec.samples_per_cycle,
                               spec.require_static_stability, f"moves.{name}")
        joints = walk_ik(Walk(spec, robot, feet))
        if safety:
            ik_safety(robot, feet, joints)      # clearance and torque before any timing
        return feet, joints
    except HexaplanError as err:
        raise err.at(lib.source, spec.key_positions, f"moves.{name}",
                     lib.key_positions.get(f"moves.{name}")) from None
