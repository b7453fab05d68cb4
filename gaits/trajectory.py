"""Foot trajectories over the gait cycle, with contact flags and the stability margin.

The walk is laid out on the gait phase ``s`` (cycles): an optional start transition on
``[s_a, 0]``, ``count`` identical cycles on ``[0, count]`` and an optional stop transition
on ``[count, s_b]``. Transitions ramp the body speed smoothly between standing and full
speed, and begin/end at rest with every foot at its neutral stance; the steady cycle is
exactly periodic, so the start transition ends in exactly its state at phase 0.

Stance feet are fixed in the world: a stance foot's body-frame position is
``Exp((Sigma_w - Sigma(s)) xi) p_n`` for its anchor ``Sigma_w`` (see
:mod:`gaits.body_motion`). Swings run from lift-off to the next touch-down with the
chosen profile (:mod:`gaits.swing`).

Frames: the walking frame moves with the body's planar motion (x forward, y left, z up,
origin above the ground at body height); the body frame adds the body pose offsets.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from gaits.body_motion import SpeedProfile, exp_se2
from gaits.infra.errors import HexaplanError
from gaits.patterns import Pattern
from gaits.schedule import Schedule
from gaits.stability import support_margins
from gaits.swing import Profile

Array = npt.NDArray[np.float64]


class StabilityError(HexaplanError):
    """The centre of mass leaves the support polygon and the spec forbids it.

    Attributes:
        segment: ``start``, ``cycle`` or ``stop``.
        phase: gait phase of the worst sample (cycles).
        margin_mm: the (negative) margin there.
        legs_down: legs on the ground there.
    """

    def __init__(self, spec: str, segment: str, phase: float, margin_mm: float,
                 legs_down: tuple[str, ...]) -> None:
        self.segment, self.phase, self.margin_mm, self.legs_down = (
            segment, phase, margin_mm, legs_down)
        super().__init__(
            f"{spec}: require_static_stability: the centre of mass is {-margin_mm:.2f} mm "
            f"outside the support polygon in the {segment} at phase {phase:.4f} "
            f"(legs on the ground: {', '.join(legs_down) or 'none'}); expected a margin >= 0")


@dataclass(frozen=True)
class GaitGeometry:
    """Everything the foot trajectory depends on, resolved (mm, rad).

    Attributes:
        legs: leg names in robot-file order (the order of every per-leg axis).
        pattern: duty factor and phase offsets.
        twist_per_cycle: (3,) (dx_mm, dy_mm, dyaw_rad) body motion per cycle.
        stance_xy_mm: (6, 2) neutral feet in the walking frame [mm].
        height_mm: body height above the ground [mm].
        step_height_mm: swing apex [mm].
        profile: swing profile name.
        pose_rotation: (3, 3) body orientation in the walking frame.
        pose_offset_mm: (3,) body origin in the walking frame [mm].
        com_body_mm: (3,) centre of mass in the body frame [mm].
        cycles: number of steady cycles.
        start_from_standing, end_standing: transitions wanted.
    """

    legs: tuple[str, ...]
    pattern: Pattern
    twist_per_cycle: Array
    stance_xy_mm: Array
    height_mm: float
    step_height_mm: float
    profile: Profile
    pose_rotation: Array
    pose_offset_mm: Array
    com_body_mm: Array
    cycles: int
    start_from_standing: bool
    end_standing: bool


@dataclass(frozen=True)
class FootPath:
    """Samples of one segment of the walk.

    Attributes:
        segment: ``start``, ``cycle`` or ``stop``.
        phase: (n,) gait phase of each sample (cycles); the cycle covers [0, 1).
        feet_mm: (n, 6, 3) foot positions in the body frame [mm].
        contact: (n, 6) foot on the ground.
        margin_mm: (n,) static stability margin [mm].
        body_pose: (n, 3) body (x_mm, y_mm, yaw_rad) in the world, from the walk's start.
    """

    segment: str
    phase: Array
    feet_mm: Array
    contact: npt.NDArray[np.bool_]
    margin_mm: Array
    body_pose: Array


@dataclass(frozen=True)
class FootTrajectory:
    """Foot trajectories of a whole walk: start transition, one cycle, stop transition.

    The walk plays ``start`` (if any), then ``cycle`` ``geometry.cycles`` times, then
    ``stop`` (if any).
    """

    geometry: GaitGeometry
    cycle: FootPath
    start: FootPath | None
    stop: FootPath | None
    min_margin_mm: float
    min_margin_segment: str
    min_margin_phase: float
    min_margin_legs: tuple[str, ...]
    warnings: tuple[str, ...]
    _walk: _Walk = field(repr=False)

    @property
    def segments(self) -> tuple[FootPath, ...]:
        """The segments in playing order (the cycle once)."""
        return tuple(p for p in (self.start, self.cycle, self.stop) if p is not None)

    def segment_range(self, name: str) -> tuple[float, float]:
        """Phase interval of a segment (``start``, ``cycle``, ``stop``)."""
        return self._walk.ranges[name]

    def body_pose(self, phase: npt.ArrayLike) -> Array:
        """(n, 3) body (x_mm, y_mm, yaw_rad) in the world at walk phases (cycles).

        Walk phases run from the start transition's first phase (negative), through
        ``[0, cycles]``, to the stop transition's last phase.
        """
        s = np.atleast_1d(np.asarray(phase, dtype=float))
        speed = self._walk.schedule.speed
        walked = speed.walked(s) - speed.walked(np.array([self._walk.schedule.lo]))
        xi = self.geometry.twist_per_cycle
        origin = exp_se2(walked, xi, np.zeros(2))
        return np.column_stack([origin, walked * xi[2]])

    def evaluate(self, name: str, phase: npt.ArrayLike) -> tuple[Array, npt.NDArray[np.bool_]]:
        """Body-frame feet (n, 6, 3) [mm] and contact (n, 6) at phases of a segment."""
        s = np.atleast_1d(np.asarray(phase, dtype=float))
        walk = self._walk.periodic if name == "cycle" else self._walk
        if name == "cycle":
            s = np.mod(s, 1.0)
        return walk.body_feet(s)


#: Phases this close count as the same (a lift-off or touch-down at the seam).
_SEAM_EPS = 1e-9


def seam_swings(pattern: Pattern) -> tuple[float, float]:
    """How long the swings in progress at the cycle's seam have run and have to run [cycles].

    A swing strictly inside the seam (not lifting off or landing there) is the loop's own
    on both sides: the start's speed ramp ends before the first of them lifted off, the
    stop's begins after the last has landed (the tripod's swings lift off and land at the
    seam: both 0, so the ramps meet the loop there).
    """
    beta = pattern.duty_factor
    before = after = 0.0
    for phi in pattern.phases.values():
        local = (-phi) % 1.0                 # the leg's own phase at the seam
        if beta + _SEAM_EPS < local < 1.0 - _SEAM_EPS:
            before, after = max(before, local - beta), max(after, 1.0 - local)
    return before, after


class _Walk:
    """The whole walk's schedule and the periodic cycle's schedule."""

    def __init__(self, geom: GaitGeometry) -> None:
        self.geom = geom
        before, after = seam_swings(geom.pattern)
        n = geom.cycles
        up = (-before - 1.0, -before) if geom.start_from_standing else None
        down = (n + after, n + after + 1.0) if geom.end_standing else None
        lo = up[0] if up else -3.0
        hi = down[1] if down else n + 3.0
        self.schedule = Schedule(geom, SpeedProfile(up, down), lo, hi)
        self.periodic = _Periodic(Schedule(geom, SpeedProfile(None, None), -3.0, 4.0))
        self.ranges: dict[str, tuple[float, float]] = {"cycle": (0.0, 1.0)}
        if up:
            self.ranges["start"] = (up[0], 0.0)
        if down:
            self.ranges["stop"] = (float(n), down[1])

    def body_feet(self, s: Array) -> tuple[Array, npt.NDArray[np.bool_]]:
        feet, contact = self.schedule.walking_feet(s)
        return _to_body(self.geom, feet), contact


class _Periodic:
    def __init__(self, schedule: Schedule) -> None:
        self.schedule = schedule

    def body_feet(self, s: Array) -> tuple[Array, npt.NDArray[np.bool_]]:
        feet, contact = self.schedule.walking_feet(s)
        return _to_body(self.schedule.geom, feet), contact


def _to_body(geom: GaitGeometry, feet_walk: Array) -> Array:
    return (feet_walk - geom.pose_offset_mm) @ geom.pose_rotation


def _path(walk: _Walk, schedule: Schedule, name: str, s: Array) -> FootPath:
    g = walk.geom
    feet_w, contact = schedule.walking_feet(s)
    com_w = g.pose_rotation @ g.com_body_mm + g.pose_offset_mm
    margin = support_margins(feet_w[:, :, :2], contact, com_w[:2])
    origin = exp_se2(schedule.speed.walked(s), g.twist_per_cycle, np.zeros(2))
    yaw = schedule.speed.walked(s) * g.twist_per_cycle[2]
    pose = np.column_stack([origin, yaw])
    feet_b = _to_body(g, feet_w)
    for a in (s, feet_b, contact, margin, pose):
        a.setflags(write=False)
    return FootPath(name, s, feet_b, contact, margin, pose)


def foot_trajectory(geom: GaitGeometry, samples_per_cycle: int,
                    require_static_stability: bool = False,
                    spec_name: str = "gait") -> FootTrajectory:
    """Sample the walk described by ``geom``.

    Args:
        geom: resolved gait geometry.
        samples_per_cycle: samples per gait cycle (transitions get the same density).
        require_static_stability: raise :class:`StabilityError` on a negative margin.
        spec_name: named in messages.

    Returns:
        The :class:`FootTrajectory`; its ``warnings`` list instants with fewer than three
        feet on the ground.
    """
    walk = _Walk(geom)
    cycle_s = np.arange(samples_per_cycle) / samples_per_cycle
    cycle = _path(walk, walk.periodic.schedule, "cycle", cycle_s)
    start = stop = None
    if "start" in walk.ranges:
        a, b = walk.ranges["start"]
        n = int(np.ceil((b - a) * samples_per_cycle))
        start = _path(walk, walk.schedule, "start", np.linspace(a, b, n + 1))
    if "stop" in walk.ranges:
        a, b = walk.ranges["stop"]
        n = int(np.ceil((b - a) * samples_per_cycle))
        stop = _path(walk, walk.schedule, "stop", np.linspace(a, b, n + 1))
    paths = [p for p in (start, cycle, stop) if p is not None]
    worst = min(paths, key=lambda p: float(np.min(p.margin_mm)))
    k = int(np.argmin(worst.margin_mm))
    legs_down = tuple(leg for leg, c in zip(geom.legs, worst.contact[k], strict=True) if c)
    warnings: list[str] = []
    for p in paths:
        down = p.contact.sum(axis=1)
        if (down < 3).any():
            j = int(np.argmax(down < 3))
            warnings.append(f"{p.segment}: only {int(down[j])} feet on the ground at phase "
                            f"{p.phase[j]:.4f} ({int((down < 3).sum())} samples)")
    result = FootTrajectory(geom, cycle, start, stop, float(worst.margin_mm[k]), worst.segment,
                            float(worst.phase[k]), legs_down, tuple(warnings), walk)
    if require_static_stability and result.min_margin_mm < 0:
        raise StabilityError(spec_name, worst.segment, float(worst.phase[k]),
                             result.min_margin_mm, legs_down)
    return result
