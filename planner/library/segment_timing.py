"""Timing one segment of a library: a blend, a move's start, loop and stop, and the checks.

A blend is timed by toppra between its neighbours' path velocities; a walking move's
start, loop and stop are sampled from its timing; and a segment whose junctions with its
neighbours break a servo limit is timed again slower (:func:`checked`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from gaits.infra.errors import HexaplanError
from planner.library.library_paths import BlendPaths, LibraryPaths
from planner.library.segments import Segment, SegmentKind, junction_checks, sample_segment
from planner.timing.parameterisation import Timing
from planner.timing.path_profile import (
    SegmentTiming,
    Spline,
    rest_to_rest_profile,
    time_optimal_profile,
    toppra_instance,
)
from planner.timing.whole_frames import to_whole_frames

__all__ = ["blend_timing", "checked", "move_segments"]


def blend_timing(blend: BlendPaths, robot: Any, share: float, sd_from: float,
                 sd_to: float) -> SegmentTiming:
    """Toppra's profile of a blend between two path velocities.

    A transition's spline runs through the neighbouring loops' samples past its ends
    (:mod:`planner.library.library_paths`), so it meets them smoothly; a pose blend, at rest at
    both ends, takes a natural spline (its foot path already starts and ends still, and
    clamping every derivative to zero makes toppra's sets degenerate). Only the segment's
    own samples form toppra's grid.
    """
    seg = blend.joints
    spline = Spline(seg.phase, seg.angles_rad,
                    bc_type="natural" if blend.kind == "pose" else "not-a-knot")
    phase = np.asarray(seg.phase, dtype=float)
    grid = phase[(phase >= -1e-12) & (phase <= blend.path.length + 1e-12)]
    bound = 60.0 * (grid[-1] - grid[0]) + 30.0
    if blend.kind == "pose":
        return rest_to_rest_profile(blend.name, spline, grid, robot, share, bound)
    inst = toppra_instance(spline, grid, robot, share)
    return time_optimal_profile(blend.name, inst, spline, grid, sd_from, sd_to, bound)


def checked(name: str, segments: dict[str, Segment], robot: Any, share: float,
             make: Callable[[str, float], Segment]) -> Segment | str:
    """The segment timed at ``share``, or lower until its junctions pass (else why not)."""
    bad: list[str] = []
    for _ in range(4):
        seg = make(name, share)
        bad = junction_checks({name: seg}, segments, robot)
        if not bad:
            return seg
        share *= 0.85
    return bad[0]


def move_segments(paths: LibraryPaths, name: str, t: Timing, period: float,
                   blend_segment: Callable[[str, float], Segment], share: float
                   ) -> dict[str, Segment]:
    """A walking move's start, loop and stop segments."""
    walk = paths.moves[name].walk
    feet = walk.feet
    out: dict[str, Segment] = {}
    loop = t.cycle
    out[f"loop:{name}"] = sample_segment(f"loop:{name}", "loop", name, name, feet, loop,
                                         t.frames_per_cycle, period, part="cycle")
    parts: tuple[tuple[SegmentKind, SegmentTiming | None], ...] = (
        ("start", t.start), ("stop", t.stop))
    for kind, prof in parts:
        if prof is None:  # pragma: no cover - a library move always has both
            raise HexaplanError(f"{name}: no {kind} transition")
        whole, n = to_whole_frames(prof, period)
        seg = sample_segment(f"{kind}:{name}", kind, "stand" if kind == "start" else name,
                             name if kind == "start" else "stand", feet, whole, n, period,
                             part=kind)
        pose = f"stand->{name}.standing" if kind == "start" else f"{name}.standing->stand"
        if pose in paths.blends:
            extra = blend_segment(pose, share)
            seg = extra.then(seg) if kind == "start" else seg.then(extra)
        out[f"{kind}:{name}"] = seg
    if not math.isfinite(float(loop.sd[0])):  # pragma: no cover - toppra guards
        raise HexaplanError(f"{name}: no seam velocity")
    return out
