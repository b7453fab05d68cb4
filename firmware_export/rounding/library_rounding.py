"""Rounding a motion library to servo steps, and timing again what has no rounding.

``limits`` rounding rounds each loop (and hold) around its own seam first, then every
other segment between the already rounded edge frames of its predecessor and successor,
so every junction a firmware can take keeps the servo limits in integer steps. Where a
segment has no such rounding, :func:`retime_failed` times again only the moves (or poses)
of the failed segments, lending the rest of the plan; a :data:`RoundCache` keeps the
roundings whose inputs did not change.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

import numpy as np

from firmware_export.errors import RoundingInfeasibleError
from firmware_export.rounding.quantise import Quantised, quantise
from firmware_export.share_ladder import MIN_ACCEL_SHARE, REPLAN_FACTOR
from firmware_export.table import FrameLayout
from gaits.infra.disk_cache import DiskCache, content_digest
from gaits.infra.errors import HexaplanError
from gaits.infra.parallel import parallel_map
from gaits.infra.progress import counter
from planner.library.library_plan import LibraryPlan, time_library
from planner.library.segments import edge_frames, neighbours
from planner.model.robot import Robot

__all__ = ["RoundCache", "round_library", "retime_failed", "retimed"]

RoundCache = dict[tuple[str, bytes], Quantised]


def round_library(plan: LibraryPlan, rounding: str, robot: Robot | None = None,
                  jobs: int | None = None, cache: RoundCache | None = None,
                  report: Callable[[str], None] | None = None,
                  disk: DiskCache | None = None) -> dict[str, Quantised]:
    """Every segment's quantised frames (see the module for ``limits``).

    ``robot``: the robot on a controller's grid (default: the plan's, the PIC18 grid).
    Loops and holds are rounded first, then every other segment between them; each pass
    runs in parallel (:mod:`gaits.infra.parallel`), with the same result for any number of
    processes. ``cache`` (for one grid and rounding) keeps each segment's result by its
    frames and its neighbours' rounded edges, so a re-timed library rounds again only
    what changed; ``disk`` keeps the same results across runs by the grid's robot, the
    rounding and that key (:mod:`gaits.infra.disk_cache`). ``report`` counts the segments
    rounded (:mod:`gaits.infra.progress`).

    Raises:
        RoundingInfeasibleError: with every segment of the pass that has no rounding
            (``segments``); a segment next to one of them is not tried.
    """
    rounder = _Rounder(plan, rounding, robot or plan.robot, cache, disk)
    first = [n for n, s in plan.segments.items() if s.kind in ("loop", "hold")]
    rest = [n for n in plan.segments if n not in first]
    failed: list[tuple[str, str, str]] = []
    for names in (first, rest):
        failed += rounder.round_pass(names, names is rest, jobs, report)
    if failed:
        raise RoundingInfeasibleError(failed[0][1], failed[0][2], tuple(f[0] for f in failed))
    return {name: rounder.out[name] for name in plan.segments}


class _Rounder:
    """One library's rounding on one grid: its results so far, and the caches it keeps."""

    def __init__(self, plan: LibraryPlan, rounding: str, on_grid: Robot,
                 cache: RoundCache | None, disk: DiskCache | None) -> None:
        self.plan, self.rounding, self.on_grid = plan, rounding, on_grid
        self.cache, self.disk = cache, disk
        self.out: dict[str, Quantised] = {}
        self.keys: dict[str, tuple[str, bytes]] = {}
        self.space = content_digest("rounding", on_grid, rounding) if disk is not None else ""

    def rounded(self, name: str) -> Quantised | tuple[str, ...]:
        """A segment's rounding, or why it has none (errors are raised in the parent)."""
        seg = self.plan.segments[name]
        layout = context = None
        if seg.kind in ("loop", "hold"):
            layout = FrameLayout(0, seg.frames, 1, 0) if seg.frames >= 2 else None
        elif self.rounding == "limits":
            before, after = neighbours(seg)
            context = (_edge(self.out.get(before or ""), True),
                       _edge(self.out.get(after or ""), False))
        try:
            return quantise(seg.angles_rad, self.on_grid, self.rounding, layout, context)
        except RoundingInfeasibleError as err:  # errors are raised here, not in a worker
            return ("infeasible", err.leg, f"{name}: {err.detail}")
        except HexaplanError as err:
            return ("error", f"{name}: {err}")

    def key(self, name: str) -> tuple[str, bytes]:
        """A segment's frames and, with ``limits``, its neighbours' rounded edges."""
        seg = self.plan.segments[name]
        parts = [np.ascontiguousarray(seg.angles_rad).tobytes()]
        if seg.kind not in ("loop", "hold") and self.rounding == "limits":
            for n in neighbours(seg):
                parts.append(self.out[n].steps.tobytes() if n in self.out else b"-")
        return name, b"|".join(parts)

    def _disk_key(self, k: tuple[str, bytes]) -> str:
        return content_digest(self.space, k[0], k[1])

    def _kept(self, name: str) -> Quantised | None:
        """The segment's rounding from the run's cache or the disk cache."""
        k = self.keys[name]
        if self.cache is not None and k in self.cache:
            return self.cache[k]
        kept = self.disk.get("rounding", self._disk_key(k), Quantised) \
            if self.disk is not None else None
        if kept is not None and self.cache is not None:
            self.cache[k] = kept
        return kept

    def _keep(self, name: str, result: Quantised) -> None:
        self.out[name] = result
        if self.cache is not None:
            self.cache[self.keys[name]] = result
        if self.disk is not None:
            self.disk.put("rounding", self._disk_key(self.keys[name]), result)

    def round_pass(self, names: list[str], between: bool, jobs: int | None,
                   report: Callable[[str], None] | None) -> list[tuple[str, str, str]]:
        """Round ``names`` in parallel; (segment, leg, why) of each that has no rounding.

        ``between``: the segments between loops and holds, tried only when both of their
        neighbours have a rounding.
        """
        todo = []
        for name in names:
            if between and any(n and n not in self.out
                               for n in neighbours(self.plan.segments[name])):
                continue  # beside a loop with no rounding: tried after the re-timing
            self.keys[name] = self.key(name)
            kept = self._kept(name)
            if kept is not None:
                self.out[name] = kept
            else:
                todo.append(name)
        frames = [self.plan.segments[n].frames for n in todo]
        tick = counter(report, f"rounding ({self.rounding}, "
                               f"{self.on_grid.joints[0].servo.step_us:g} us grid)", len(todo))
        failed = []
        for name, result in zip(todo, parallel_map(self.rounded, todo, jobs, frames, tick),
                                strict=True):
            if isinstance(result, tuple):
                if result[0] != "infeasible":
                    raise HexaplanError(result[1])
                failed.append((name, result[1], result[2]))
                continue
            self._keep(name, result)
        return failed


def _edge(q: Quantised | None, at_end: bool) -> np.ndarray:
    """A rounded neighbour's two frames next to the segment (none without a neighbour)."""
    if q is None:
        return np.zeros((0, 18), dtype=np.int64)
    return edge_frames(q.steps, at_end)


def retime_failed(plan: LibraryPlan, err: RoundingInfeasibleError,
                     report: Callable[[str], None], progress: Callable[[str], None] | None,
                     jobs: int | None, disk: DiskCache | None = None) -> LibraryPlan:
    """The library timed again, what has no rounding at :data:`REPLAN_FACTOR` of its share.

    That is the moves of the failed loops, starts, stops and transitions (a transition:
    both of its moves), and the poses and their blends for a hold or pose blend.
    Everything else is lent from ``plan`` unchanged, so the cost grows with what failed,
    not with the library; ``disk`` keeps the re-timings across runs.
    """
    lib = plan.paths.library
    moves, poses = set(), False
    for name in err.segments:
        seg = plan.segments[name]
        if seg.kind in ("hold", "pose"):
            poses = True
        moves |= {m for m in (seg.source, seg.target) if m in plan.paths.moves}
    starts = dict(plan.start_shares)
    for m in moves:
        starts[m] = plan.move_shares[m] * REPLAN_FACTOR
    share0 = plan.accel_share * REPLAN_FACTOR if poses else plan.accel_share
    if min(share0, *starts.values()) < MIN_ACCEL_SHARE:
        raise err.at(lib.source) from None
    what = ", ".join(sorted(moves)) + (" and the poses" if poses else "")
    report(f"rounding: {len(err.segments)} segments with no rounding within the limits "
           f"(first {err.segments[0]}, leg {err.leg}); re-timing {what} at "
           f"{REPLAN_FACTOR:.2f} of their share")
    return time_library(plan.paths, share0, progress, jobs, shares=starts, reuse=plan,
                        cache=disk)


R = TypeVar("R")


def retimed(plan: LibraryPlan, attempt: Callable[[LibraryPlan], R],
             report: Callable[[str], None], progress: Callable[[str], None] | None,
             jobs: int | None = None) -> R:
    """``attempt(plan)``, re-timing the library while ``limits`` rounding finds none.

    Each re-timing keeps :data:`REPLAN_FACTOR` of the share, down to
    :data:`MIN_ACCEL_SHARE`; every error names the library file.
    """
    lib = plan.paths.library
    current = plan
    while True:
        try:
            return attempt(current)
        except RoundingInfeasibleError as err:
            share = current.accel_share * REPLAN_FACTOR
            if share < MIN_ACCEL_SHARE:
                raise err.at(lib.source) from None
            report(f"rounding: {err.leg}: no rounding within the limits at "
                   f"{current.accel_share:.3f}; re-timing the library at {share:.3f}")
            current = time_library(plan.paths, share, progress, jobs)
        except HexaplanError as err:
            raise err.at(lib.source, lib.key_positions) from None


