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
from firmware_export.export import MIN_ACCEL_SHARE, REPLAN_FACTOR
from firmware_export.rounding.quantise import Quantised, quantise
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
    on_grid = robot or plan.robot
    out: dict[str, Quantised] = {}
    keys: dict[str, tuple[str, bytes]] = {}

    def rounded(name: str) -> Quantised | tuple[str, ...]:
        seg = plan.segments[name]
        layout = context = None
        if seg.kind in ("loop", "hold"):
            layout = FrameLayout(0, seg.frames, 1, 0) if seg.frames >= 2 else None
        elif rounding == "limits":
            before, after = neighbours(seg)
            context = (_edge(out.get(before or ""), True), _edge(out.get(after or ""), False))
        try:
            return quantise(seg.angles_rad, on_grid, rounding, layout, context)
        except RoundingInfeasibleError as err:  # errors are raised here, not in a worker
            return ("infeasible", err.leg, f"{name}: {err.detail}")
        except HexaplanError as err:
            return ("error", f"{name}: {err}")

    def key(name: str) -> tuple[str, bytes]:
        seg = plan.segments[name]
        parts = [np.ascontiguousarray(seg.angles_rad).tobytes()]
        if seg.kind not in ("loop", "hold") and rounding == "limits":
            for n in neighbours(seg):
                parts.append(out[n].steps.tobytes() if n in out else b"-")
        return name, b"|".join(parts)

    space = content_digest("rounding", on_grid, rounding) if disk is not None else ""

    def disk_key(k: tuple[str, bytes]) -> str:
        return content_digest(space, k[0], k[1])

    first = [n for n, s in plan.segments.items() if s.kind in ("loop", "hold")]
    rest = [n for n in plan.segments if n not in first]
    failed: list[tuple[str, str, str]] = []
    for names in (first, rest):
        todo = []
        for name in names:
            if names is rest and any(n and n not in out for n in neighbours(plan.segments[name])):
                continue  # beside a loop with no rounding: tried after the re-timing
            keys[name] = key(name)
            if cache is not None and keys[name] in cache:
                out[name] = cache[keys[name]]
                continue
            kept = disk.get("rounding", disk_key(keys[name]), Quantised) \
                if disk is not None else None
            if kept is not None:
                out[name] = kept
                if cache is not None:
                    cache[keys[name]] = kept
            else:
                todo.append(name)
        frames = [plan.segments[n].frames for n in todo]
        tick = counter(report, f"rounding ({rounding}, {on_grid.joints[0].servo.step_us:g} "
                               "us grid)", len(todo))
        for name, result in zip(todo, parallel_map(rounded, todo, jobs, frames, tick),
                                strict=True):
            if isinstance(result, tuple):
                if result[0] != "infeasible":
                    raise HexaplanError(result[1])
                failed.append((name, result[1], result[2]))
                continue
            out[name] = result
            if cache is not None:
                cache[keys[name]] = result
            if disk is not None:
                disk.put("rounding", disk_key(keys[name]), result)
    if failed:
        raise RoundingInfeasibleError(failed[0][1], failed[0][2], tuple(f[0] for f in failed))
    return {name: out[name] for name in plan.segments}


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


