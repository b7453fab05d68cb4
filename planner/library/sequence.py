"""A sequence (choreography): a library's segments chained into one continuous walk.

``forward 3, turn_left 2`` plays ``start:forward``, ``loop:forward`` three times,
``forward->turn_left``, ``loop:turn_left`` twice, ``stop:turn_left`` and the final
``hold:stand`` frame: the same segments, frame for frame, that a firmware would chain
from the library's segment table. A pose step adds its blends from and to ``stand`` and
holds the pose for ``hold_s``. A pair without a transition is played through standing
(its stop, then the next start) only when the library allows it; otherwise it is an error
naming the pair and why it has no transition.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from gaits.infra.errors import HexaplanError, option
from gaits.library.library_file import LibrarySpec
from gaits.spec import SimulationModel
from planner.library.library_plan import LibraryPlan
from planner.library.library_safety import sequence_safety
from planner.library.segments import Segment, compose_se2
from planner.model.robot import Robot
from planner.timing.servo_frames import MAX_FRAMES

__all__ = ["SequencePlan", "sequence_plan", "segment_names", "require_sequence"]

Array = npt.NDArray[np.float64]


@dataclass(frozen=True)
class SequencePlan:
    """A sequence's frames, with the segment each frame comes from.

    Attributes:
        library: the timed library.
        name: the sequence's name.
        parts: (segment name, first frame, frames) of each played segment, in order.
        angles_rad: (n, 18) joint angles [rad], robot-file order.
        velocities_rad_s: (n, 18) joint velocities [rad/s].
        contact: (n, 6) planned foot contact.
        feet_mm: (n, 6, 3) planned feet in the body frame [mm].
        body_pose: (n, 3) planned body x_mm, y_mm, yaw_rad from the first frame.
        end_pose: (3,) planned body pose after the last frame.
    """

    library: LibraryPlan
    name: str
    parts: tuple[tuple[str, int, int], ...]
    angles_rad: Array
    velocities_rad_s: Array
    contact: npt.NDArray[np.bool_]
    feet_mm: Array
    body_pose: Array
    end_pose: Array

    @property
    def robot(self) -> Robot:
        """The robot."""
        return self.library.paths.robot

    @property
    def period_s(self) -> float:
        """Frame period [s]."""
        return self.robot.frame_period_s

    @property
    def height_mm(self) -> float:
        """Body height at the first frame (the stand pose) [mm]."""
        return float(self.library.paths.poses["stand"].height_mm)

    @property
    def thresholds(self) -> SimulationModel:
        """Pass/fail thresholds of ``hexaplan simulate``."""
        return self.library.paths.library.simulation

    @property
    def title(self) -> str:
        """``<library>/<sequence>``."""
        return f"{self.library.paths.library.name}/{self.name}"

    def planned_travel(self) -> tuple[float, float, float]:
        """(x_mm, y_mm, heading_deg) the body moves from the first frame to the last."""
        d = self.body_pose[-1] - self.body_pose[0]
        return float(d[0]), float(d[1]), math.degrees(float(d[2]))

    def stances_per_leg(self) -> npt.NDArray[np.int64]:
        """(6,) stance phases of each leg: its touch-downs, plus one if down at first."""
        c = self.contact
        out: npt.NDArray[np.int64] = c[0].astype(np.int64) + np.sum(c[1:] & ~c[:-1], axis=0)
        return out

    def summary(self) -> dict[str, Any]:
        """The sequence's figures as plain data."""
        x, y, h = self.planned_travel()
        return {"library": self.library.paths.library.name, "sequence": self.name,
                "frames": int(self.angles_rad.shape[0]),
                "duration_s": round(self.angles_rad.shape[0] * self.period_s, 6),
                "planned_travel": {"x_mm": round(x, 6) + 0.0, "y_mm": round(y, 6) + 0.0,
                                   "heading_deg": round(h, 6) + 0.0},
                "segments": [{"name": n, "first_frame": a, "frames": k}
                             for n, a, k in self.parts]}


def require_sequence(lib: LibrarySpec, name: str) -> None:
    """Raise :class:`HexaplanError` unless ``lib`` has a sequence ``name`` (before planning)."""
    if name not in lib.sequences:
        where = f"{lib.source}: " if lib.source else ""
        raise HexaplanError(f"{where}{option('sequence')}: got {name!r}; expected one of "
                            f"{', '.join(lib.sequences) or '(the library has none)'}")


def segment_names(plan: LibraryPlan, name: str) -> list[str]:
    """The segments a sequence plays, in order (a loop once per cycle)."""
    lib = plan.paths.library
    require_sequence(lib, name)
    out: list[str] = []
    at = "stand"  # a pose, or a walking move (at its loop seam)
    for i, step in enumerate(lib.sequences[name]):
        if step.move in lib.moves:
            try:
                out += _walk_to(plan, at, step.move)
            except HexaplanError as err:
                key = f"sequences.{name}.{i}.move"
                raise err.at(lib.source, lib.key_positions, key,
                             lib.key_positions.get(key)) from None
            out += [f"loop:{step.move}"] * step.cycles
        else:
            out += _to_pose(plan, at, step.move)
            out += [f"hold:{step.move}"] * round(step.hold_s / plan.paths.robot.frame_period_s)
        at = step.move
    out += _to_pose(plan, at, "stand") + ["hold:stand"]
    return out


def _pose_path(src: str, dst: str) -> list[str]:
    """Pose blends from pose ``src`` to pose ``dst`` (through stand)."""
    out = []
    if src != "stand":
        out.append("stand_up" if src == "rest" else f"{src}->stand")
    if dst != "stand":
        out.append("sit_down" if dst == "rest" else f"stand->{dst}")
    return out


def _walk_to(plan: LibraryPlan, at: str, move: str) -> list[str]:
    moves = plan.paths.library.moves
    if at not in moves:
        return _pose_path(at, "stand") + [f"start:{move}"]
    if at == move:
        return []
    direct = f"{at}->{move}"
    if direct in plan.segments:
        return [direct]
    why = plan.unplanned.get((at, move), "the library lists no such transition pair")
    if (at, move) in plan.through_standing:
        return [f"stop:{at}", f"start:{move}"]
    raise HexaplanError(f"no transition {at} -> {move} ({why}); expected a planned pair, "
                        "or transitions.through_standing: true")


def _to_pose(plan: LibraryPlan, at: str, pose: str) -> list[str]:
    if at in plan.paths.library.moves:
        return [f"stop:{at}"] + _pose_path("stand", pose)
    return _pose_path(at, pose) if at != pose else []


def sequence_plan(plan: LibraryPlan, name: str) -> SequencePlan:
    """Chain the segments of sequence ``name`` into one continuous walk."""
    names = segment_names(plan, name)
    segs: list[Segment] = [plan.segments[n] for n in names]
    total = sum(s.frames for s in segs)
    if total > MAX_FRAMES:
        lib = plan.paths.library
        raise HexaplanError(f"{lib.source or lib.name}: sequences.{name}: {total} frames "
                            f"({total * plan.paths.robot.frame_period_s:.0f} s); expected at "
                            f"most {MAX_FRAMES} frames a walk: fewer cycles or shorter holds")
    parts: list[tuple[str, int, int]] = []
    first = 0
    pose = np.zeros(3)
    poses = []
    for n, seg in zip(names, segs, strict=True):
        if parts and n == parts[-1][0] and seg.kind == "hold":   # a hold held on: one part
            parts[-1] = (n, parts[-1][1], parts[-1][2] + seg.frames)
        else:
            parts.append((n, first, seg.frames))
        first += seg.frames
        poses.append(compose_se2(pose, seg.body_pose))
        pose = compose_se2(pose, seg.end_pose[None])[0]
    arrays = [np.concatenate([getattr(s, f) for s in segs])
              for f in ("angles_rad", "velocities_rad_s", "contact", "feet_mm")]
    body = np.concatenate(poses)
    for a in (*arrays, body, pose):
        a.setflags(write=False)
    seq = SequencePlan(plan, name, tuple(parts), arrays[0], arrays[1], arrays[2], arrays[3],
                       body, pose)
    sequence_safety(seq)      # the chain as played: each segment was checked, and so is this
    return seq
