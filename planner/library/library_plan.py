"""A motion library planned into segments of whole 20 ms frames, linked for the firmware.

Segments (names as in the manifest and the firmware's segment table):

- ``hold:<pose>``: one frame of a held pose (``stand``, ``rest``, pose moves); loops on
  itself;
- ``start:<move>``: from ``stand`` to the move's loop seam (a pose blend to the move's
  own standing pose first, when it differs); ``stop:<move>``: from the seam to ``stand``;
- ``loop:<move>``: one cycle; its frame 0 is the seam, so it follows itself;
- ``<a>-><b>``: a transition from a's seam to b's, without stopping;
- ``sit_down``, ``stand_up``, ``stand-><pose>``, ``<pose>->stand``: pose blends.

Every segment but a loop lasts a whole number of frames (:mod:`planner.timing.whole_frames`), so
the firmware plays a segment's frames, then the first frame of any of its ``next``
segments. Each segment's frames are checked against the servo limits with two frames of
its predecessor before and two of its successor after (loops around their seam too); a
segment that fails is timed again with 85 % of its acceleration share, at most three times.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from types import MappingProxyType
from typing import Any

import numpy as np
import numpy.typing as npt

from gaits.infra.disk_cache import DiskCache, content_digest
from gaits.infra.errors import HexaplanError
from gaits.infra.parallel import parallel_map
from gaits.infra.progress import counter
from planner.checks.check import CheckError
from planner.errors import ServoLimitError
from planner.library.library_paths import LibraryPaths
from planner.library.library_safety import at_key, checked_safety
from planner.library.library_safety import pose_key as key_of_pose
from planner.library.segment_timing import blend_timing, checked, move_segments
from planner.library.segments import Segment, junction_checks, sample_segment
from planner.timing.parameterisation import ACCELERATION_SHARE, Timing, time_parameterise
from planner.timing.whole_frames import to_whole_frames

__all__ = ["LibraryPlan", "time_library", "without_transitions"]

Array = npt.NDArray[np.float64]
Progress = Callable[[str], None]


@dataclass(frozen=True)
class LibraryPlan:
    """A timed library: its segments and what could not be planned.

    Attributes:
        paths: the geometry and IK it was timed from.
        segments: by name, in table order (holds, then per move start, loop, stop, then
            transitions and pose blends).
        timings: each walking move's timing (cycle, start, stop).
        unplanned: (source, target) -> reason, for pairs with no transition.
        through_standing: pairs played through ``stand`` instead (when allowed).
        accel_share: the share of every acceleration limit the poses and their blends were
            timed for, and each walking move unless ``start_shares`` says otherwise.
        start_shares: walking move -> the share its timing started from.
        move_shares: walking move -> the share it was timed at (lower than its start when
            a junction needed it); a transition starts from the higher of its two moves'.
    """

    paths: LibraryPaths
    segments: Mapping[str, Segment]
    timings: Mapping[str, Timing]
    unplanned: Mapping[tuple[str, str], str]
    through_standing: tuple[tuple[str, str], ...]
    accel_share: float
    start_shares: Mapping[str, float]
    move_shares: Mapping[str, float]

    @property
    def robot(self) -> Any:
        """The robot."""
        return self.paths.robot

    def summary(self) -> dict[str, Any]:
        """The plan's figures as plain data (``summary.json``)."""
        segs = []
        for s in self.segments.values():
            segs.append(s.as_dict())
        return {
            "library": self.paths.library.name,
            "robot": self.paths.robot.name,
            "frame_period_s": self.paths.robot.frame_period_s,
            "acceleration_share": round(min(self.accel_share, *self.start_shares.values()), 6),
            "acceleration_shares": {m: round(v, 6) for m, v in self.move_shares.items()},
            "segments": segs,
            "frame_count": sum(s.frames for s in self.segments.values()),
            "unplanned_pairs": [{"from": a, "to": b, "reason": why}
                                for (a, b), why in self.unplanned.items()],
            "through_standing": [{"from": a, "to": b} for a, b in self.through_standing],
        }


def _links(paths: LibraryPaths, names: list[str],
           through: tuple[tuple[str, str], ...]) -> dict[str, tuple[str, ...]]:
    """Each segment's possible successors."""
    have = set(names)
    nxt: dict[str, list[str]] = {n: [] for n in names}
    for pose in paths.poses:
        h = f"hold:{pose}"
        nxt[h].append(h)
    for move in paths.moves:
        nxt["hold:stand"].append(f"start:{move}")
        nxt[f"start:{move}"].append(f"loop:{move}")
        nxt[f"loop:{move}"] += [f"loop:{move}", f"stop:{move}"]
        nxt[f"stop:{move}"].append("hold:stand")
    for name, blend in paths.blends.items():
        if name not in have:
            continue
        if blend.kind == "transition":
            nxt[f"loop:{blend.source}"].append(name)
            nxt[name].append(f"loop:{blend.target}")
        elif "." not in name:  # a move's own standing pose is part of its start and stop
            nxt[f"hold:{blend.source}"].append(name)
            nxt[name].append(f"hold:{blend.target}")
    del through  # stop + hold:stand + start already link every pair through standing
    return {k: tuple(v) for k, v in nxt.items()}


def time_library(paths: LibraryPaths, accel_share: float = ACCELERATION_SHARE,
                 progress: Progress | None = None, jobs: int | None = None, *,
                 shares: Mapping[str, float] | None = None,
                 reuse: LibraryPlan | None = None,
                 cache: DiskCache | None = None) -> LibraryPlan:
    """Time every segment of ``paths`` on whole frames and check it with its junctions.

    The transitions are timed in ``jobs`` processes (default: one per core), with the
    same result for any number. ``shares`` starts some walking moves from their own share
    of the acceleration limits (the rest from ``accel_share``). ``reuse``, an earlier plan
    of the same paths, lends every segment whose inputs are unchanged (a move started from
    the same share; a transition between two such moves; a pose blend at the same
    ``accel_share``): the same result as timing it again, without the cost. ``cache``
    (paths planned with it) keeps each move's timing by its paths' key, its starting
    share, the frame period and the standing pose, and each transition's by its paths'
    key and its two moves' timing keys: the same result, to the bit, as without it.

    Raises:
        TimingError, ServoLimitError: a move, pose or pose blend cannot be timed within
            the servo limits (naming the library file); a transition that cannot is listed
            in ``unplanned`` (or played through standing, when the library allows).
    """
    lib = paths.library
    try:
        return _time_library(paths, accel_share, progress or (lambda _m: None), jobs,
                             dict(shares or {}), reuse, cache)
    except HexaplanError as err:
        raise err.at(lib.source, lib.key_positions) from None


def _time_library(paths: LibraryPaths, share0: float, report: Progress,
                  jobs: int | None, start_from: dict[str, float],
                  reuse: LibraryPlan | None, cache: DiskCache | None) -> LibraryPlan:
    robot = paths.robot
    period = robot.frame_period_s
    starts = {name: start_from.get(name, share0) for name in paths.moves}
    shares: dict[str, float] = {}
    timings: dict[str, Timing] = {}
    segments: dict[str, Segment] = {}
    unplanned: dict[tuple[str, str], str] = dict(paths.failed)
    same_poses = reuse is not None and reuse.accel_share == share0
    lib = paths.library

    def safe(seg: Segment, key: str) -> Segment:
        """``seg`` with its safety checked; a finding is an error at the library's ``key``."""
        try:
            return checked_safety(seg, robot)
        except CheckError as err:
            raise at_key(err, lib, key) from None

    for pose, q in paths.poses.items():
        segments[f"hold:{pose}"] = safe(Segment.hold(
            f"hold:{pose}", pose, q, paths.hold_angles[pose], period), key_of_pose(pose))

    def blend_segment(name: str, share: float) -> Segment:
        blend = paths.blends[name]
        if blend.kind == "pose":
            prof = blend_timing(blend, robot, share, 0.0, 0.0)
        else:
            ta, tb = timings[blend.source].cycle, timings[blend.target].cycle
            prof = blend_timing(blend, robot, share, float(ta.sd[-1]), float(tb.sd[0]))
        whole, n = to_whole_frames(prof, period)
        return sample_segment(name, blend.kind, blend.source, blend.target, blend.path,
                              whole, n, period)

    holds = dict(segments)

    def move(name: str) -> tuple[float, Timing, dict[str, Segment]]:
        """A walking move timed, slowed while its junctions with the stand need it."""
        mp, share = paths.moves[name], starts[name]
        for attempt in range(4):
            spec = mp.walk.spec
            try:
                t = time_parameterise(mp.joints, robot, spec.cycle_time_s, None, share,
                                      spec.transition_pace)
            except HexaplanError as err:
                lib = paths.library
                raise err.at(lib.source, spec.key_positions, f"moves.{name}",
                             lib.key_positions.get(f"moves.{name}")) from None
            move_segs = move_segments(paths, name, t, period, blend_segment, share)
            bad = junction_checks(move_segs, holds, robot)
            if not bad or attempt == 3:
                break
            share *= 0.85
        if bad:
            raise ServoLimitError(f"{name}: {bad[0]}")
        return share, t, {k: safe(seg, f"moves.{name}") for k, seg in move_segs.items()}

    def timed_move(name: str) -> tuple[float, Timing, dict[str, Segment]] | None:
        try:
            return move(name)
        except HexaplanError:  # timed again here, where the error is raised
            return None

    kept = {name for name in paths.moves
            if reuse is not None and reuse.start_shares.get(name) == starts[name]}
    use_cache = cache is not None and all(m.key for m in paths.moves.values())
    stand_key = content_digest(paths.library.poses["stand"], paths.hold_angles["stand"]) \
        if use_cache else ""
    timing_keys = {name: content_digest("move-timing", mp.key, starts[name], period, stand_key)
                   for name, mp in paths.moves.items()} if use_cache else {}
    from_cache: dict[str, tuple[float, Timing, dict[str, Segment]]] = {}
    for name in paths.moves:
        if name not in kept and cache is not None and use_cache:
            got = cache.get("move-timing", timing_keys[name], tuple)
            if got is not None:
                from_cache[name] = got
    todo_moves = [name for name in paths.moves if name not in kept and name not in from_cache]
    weights = [float(paths.moves[n].joints.cycle.angles_rad.shape[0]) for n in todo_moves]
    tick = counter(report, "moves: timing (toppra)", len(paths.moves))
    for _ in range(len(paths.moves) - len(todo_moves)):
        tick()                                   # lent or cached
    moved: dict[str, tuple[float, Timing, dict[str, Segment]] | None] = dict(zip(
        todo_moves, parallel_map(timed_move, todo_moves, jobs, weights, tick), strict=True))
    moved.update(from_cache)
    for name in paths.moves:  # in the library's order, as the segments are listed
        if reuse is not None and name in kept:
            shares[name], timings[name] = reuse.move_shares[name], reuse.timings[name]
            segments.update({k: reuse.segments[k]
                             for k in (f"loop:{name}", f"start:{name}", f"stop:{name}")})
            continue
        timed_move_result = moved[name] or move(name)
        if cache is not None and use_cache and name not in from_cache:
            cache.put("move-timing", timing_keys[name], timed_move_result)
        share, timing, move_segs = timed_move_result
        shares[name], timings[name] = share, timing
        segments.update(move_segs)
    for name, blend in paths.blends.items():
        if blend.kind != "pose" or "." in name:
            continue
        if same_poses and reuse is not None and name in reuse.segments:
            segments[name] = reuse.segments[name]
            continue
        pose_key = content_digest("pose-timing", blend.key, share0, period,
                               paths.hold_angles[blend.source],
                               paths.hold_angles[blend.target]) \
            if cache is not None and blend.key else ""
        seg = cache.get("pose-timing", pose_key, Segment) \
            if cache is not None and pose_key else None
        if seg is None:
            seg = checked(name, segments, robot, share0, blend_segment)
            if isinstance(seg, str):
                raise ServoLimitError(f"{name}: {seg}")
            seg = safe(seg, key_of_pose(blend.target if blend.target != "stand" else blend.source))
            if cache is not None and pose_key:
                cache.put("pose-timing", pose_key, seg)
        segments[name] = seg

    def timed(name: str) -> Segment | str:
        # Each end must reach its loop's seam velocity, feasible at that loop's share: the
        # transition starts from the higher of the two (and goes lower if its junctions
        # need it).
        blend = paths.blends[name]
        share = max(shares[blend.source], shares[blend.target])
        try:
            seg = checked(name, segments, robot, share, blend_segment)
            return seg if isinstance(seg, str) else checked_safety(seg, robot)
        except HexaplanError as err:
            return str(err)

    names = [n for n, b in paths.blends.items() if b.kind == "transition"]
    lent: dict[str, Segment | str] = {}
    for name in names:
        blend = paths.blends[name]
        pair = (blend.source, blend.target)
        if reuse is not None and {blend.source, blend.target} <= kept and (
                name in reuse.segments or pair in reuse.unplanned):
            lent[name] = reuse.segments[name] if name in reuse.segments \
                else reuse.unplanned[pair]
    blend_keys = {n: content_digest("transition-timing", paths.blends[n].key,
                                 timing_keys[paths.blends[n].source],
                                 timing_keys[paths.blends[n].target])
                  for n in names if paths.blends[n].key} if use_cache else {}
    for name in names:
        if name not in lent and cache is not None and name in blend_keys:
            got = cache.get("transition-timing", blend_keys[name], (Segment, str))
            if got is not None:
                lent[name] = got
    todo = [n for n in names if n not in lent]
    tick = counter(report, "transitions: timing (toppra)", len(names))
    for _ in range(len(names) - len(todo)):
        tick()                                   # lent or cached
    results = dict(zip(todo, parallel_map(timed, todo, jobs, tick=tick), strict=True))
    for name, timed_result in results.items():
        if cache is not None and name in blend_keys:
            cache.put("transition-timing", blend_keys[name], timed_result)
    for name in names:
        result = lent[name] if name in lent else results[name]
        if isinstance(result, str):
            blend = paths.blends[name]
            unplanned[(blend.source, blend.target)] = result
        else:
            segments[name] = result
    through = tuple(p for p in paths.library.pairs if p in unplanned) \
        if paths.library.through_standing else ()
    links = _links(paths, list(segments), through)
    linked = {n: s.with_next(links.get(n, ())) for n, s in segments.items()}
    return LibraryPlan(paths, MappingProxyType(linked), MappingProxyType(timings),
                       MappingProxyType(unplanned), through, share0,
                       MappingProxyType(starts), MappingProxyType(shares))


def without_transitions(plan: LibraryPlan, reasons: Mapping[str, str]) -> LibraryPlan:
    """``plan`` with the transitions ``reasons`` names left unplanned, for those reasons.

    Every other segment is kept as it was, and the segment graph is linked again without
    them (each pair then plays through standing only where the library allows).
    """
    segments = {n: s for n, s in plan.segments.items() if n not in reasons}
    unplanned = dict(plan.unplanned)
    for name, why in reasons.items():
        blend = plan.paths.blends[name]
        unplanned[(blend.source, blend.target)] = why
    lib = plan.paths.library
    through = tuple(p for p in lib.pairs if p in unplanned) if lib.through_standing else ()
    links = _links(plan.paths, list(segments), through)
    linked = {n: s.with_next(links.get(n, ())) for n, s in segments.items()}
    return replace(plan, segments=MappingProxyType(linked),
                   unplanned=MappingProxyType(unplanned), through_standing=through)
