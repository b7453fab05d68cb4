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

from gaits.infra.disk_cache import DiskCache
from gaits.infra.errors import HexaplanError
from planner.library.library_paths import LibraryPaths
from planner.library.library_timing import LibraryTimer
from planner.library.segments import Segment
from planner.timing.parameterisation import ACCELERATION_SHARE, Timing

__all__ = ["LibraryPlan", "time_library", "without_transitions", "only_segments"]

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
    timer = LibraryTimer(paths, share0, report, jobs, start_from, reuse, cache).run()
    through = tuple(p for p in paths.library.pairs if p in timer.unplanned) \
        if paths.library.through_standing else ()
    links = _links(paths, list(timer.segments), through)
    linked = {n: s.with_next(links.get(n, ())) for n, s in timer.segments.items()}
    return LibraryPlan(paths, MappingProxyType(linked), MappingProxyType(timer.timings),
                       MappingProxyType(timer.unplanned), through, share0,
                       MappingProxyType(timer.starts), MappingProxyType(timer.shares))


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


def only_segments(plan: LibraryPlan, names: tuple[str, ...]) -> LibraryPlan:
    """``plan`` with just the segments ``names`` (table order kept), each as it was timed.

    Each keeps the successors it had among them (the junctions to the others are left
    out, not checked), e.g. a drive switch's loop, transition, new loop and stop.

    Raises:
        HexaplanError: a name the plan has no segment for.
    """
    missing = [n for n in names if n not in plan.segments]
    if missing:
        raise HexaplanError(f"{plan.paths.library.name}: no segment {missing[0]!r} planned")
    keep = set(names)
    segments = {n: s.with_next(tuple(x for x in s.next if x in keep))
                for n, s in plan.segments.items() if n in keep}
    return replace(plan, segments=MappingProxyType(segments))
