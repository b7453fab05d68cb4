"""Time-parameterisation of the 18-joint path onto exact servo frames (toppra).

All 18 joints share one path parameter, the gait phase ``s``, so the legs stay in step;
re-timing ``s`` keeps stance feet fixed in the world (the body just moves at a varying
speed along its path). Two modes:

- ``fastest``: toppra's time-optimal profile under per-joint velocity and acceleration
  limits. The cycle is periodic: the path velocity at the seam ``s = 0 = 1`` is the
  largest value from which the cycle can be traversed and end at that same value (found
  with toppra's controllable sets). The cycle is then slowed uniformly to a whole number
  of frames.
- fixed cycle time ``T``: the cycle is traversed uniformly, ``s = t / T`` (the spec's
  constant body velocity). ``T`` must be a whole number of frames and no shorter than the
  shortest feasible uniform cycle, ``max_j,s max(|q_j'(s)| / v_j, sqrt(|q_j''(s)| / a_j))``.

Start and stop transitions are time-optimal from rest into the cycle's seam velocity and
from it back to rest. Frames are sampled at exact multiples of the frame period on one
timeline; the cycle lasts a whole number of frames, so its frames repeat exactly.

toppra is used through :mod:`planner.timing.path_profile`. Its known pitfalls are guarded: a
failed parameterisation (``None`` or NaN) becomes :class:`~planner.errors.TimingError`,
the duration is checked against a bound, the end of a profile is clamped, and
acceleration limits (enforced by toppra only at grid points) get a margin; every frame
is then verified independently (:mod:`planner.checks.servo_limits`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal, NamedTuple

import numpy as np
import numpy.typing as npt

from gaits.spec import MAX_CYCLE_S
from planner.errors import CycleTooShortError, TimingError
from planner.ik.joint_path import JointPath, JointSegment
from planner.model.robot import Robot
from planner.timing.path_profile import (
    VELOCITY_SHARE,
    Instance,
    SegmentTiming,
    Spline,
    joint_spline,
    phase_grid,
    time_optimal_profile,
    toppra_instance,
)
from planner.timing.servo_frames import frames_of

Array = npt.NDArray[np.float64]
Progress = Callable[[str], None]

#: Share of the acceleration limits given to toppra (the rest absorbs between-grid
#: overshoot; export re-plans lower when the rounded steps need more room).
ACCELERATION_SHARE = 0.98
_PERIODIC_ITERATIONS = 40


@dataclass(frozen=True)
class Timing:
    """Timing of a walk: segment profiles, the cycle's frame count and how it was found.

    Attributes:
        mode: ``fastest`` or ``fixed``.
        cycle: the cycle's profile (exactly ``frames_per_cycle`` frames long).
        start, stop: the transitions' profiles (None when not asked for).
        frames_per_cycle: frames in one cycle.
        period_s: frame period [s].
        optimal_cycle_s: the unrounded time-optimal cycle [s], computed for fixed cycles
            too, for comparison (NaN when toppra found none).
        uniform_min_cycle_s: the shortest feasible uniformly-timed cycle [s].
        binding: what limits the uniform cycle (joint, quantity, phase).
    """

    mode: Literal["fastest", "fixed"]
    cycle: SegmentTiming
    start: SegmentTiming | None
    stop: SegmentTiming | None
    frames_per_cycle: int
    period_s: float
    optimal_cycle_s: float
    uniform_min_cycle_s: float
    binding: Binding

    @property
    def cycle_time_s(self) -> float:
        """Cycle duration [s] (a whole number of frames)."""
        return self.frames_per_cycle * self.period_s


class Binding(NamedTuple):
    """What limits a uniformly timed cycle: a joint's speed or acceleration at a phase."""

    joint: str
    quantity: Literal["speed", "acceleration"]
    phase: float


def uniform_min_cycle(path: Spline, phase: Array,
                      robot: Robot) -> tuple[float, Binding]:
    """Shortest uniform cycle [s] and what binds it."""
    s = np.linspace(0.0, 1.0, 8 * (len(phase) - 1) + 1)
    d1 = np.abs(path(s, 1))
    d2 = np.abs(path(s, 2))
    v = np.asarray(robot.max_speed_rad_s)
    a = np.asarray(robot.max_accel_rad_s2)
    t_speed = d1 / v                      # (n, 18) T needed for speed
    t_accel = np.sqrt(d2 / a)             # (n, 18) T needed for acceleration
    labels = [j.label for j in robot.joints]
    ks, js = np.unravel_index(np.argmax(t_speed), t_speed.shape)
    ka, ja = np.unravel_index(np.argmax(t_accel), t_accel.shape)
    if t_speed[ks, js] >= t_accel[ka, ja]:
        return float(t_speed[ks, js]), Binding(labels[js], "speed", float(s[ks]))
    return float(t_accel[ka, ja]), Binding(labels[ja], "acceleration", float(s[ka]))



def time_parameterise(jpath: JointPath, robot: Robot, cycle_time_s: float | None,
                      progress: Progress | None = None,
                      accel_share: float = ACCELERATION_SHARE,
                      transition_pace: float = 1.0) -> Timing:
    """Time the walk's joint path.

    Args:
        jpath: the IK'd joint path.
        robot: servo limits and the frame period.
        cycle_time_s: fixed cycle time [s], or None for ``fastest``.
        progress: called with a short message per stage.
        accel_share: share of each acceleration limit given to toppra.
        transition_pace: the further share of every speed and acceleration limit the start
            and stop transitions use (``cycle.transition_pace``).

    Raises:
        TimingError: the cycle time is too short or not a whole number of frames, or
            toppra failed.
    """
    report = progress or (lambda _msg: None)
    period = robot.frame_period_s
    cyc_path = joint_spline(jpath.cycle, "periodic")
    t_uniform, binding = uniform_min_cycle(cyc_path, jpath.cycle.phase, robot)
    _refuse_slow_servos(t_uniform, binding)
    start_setup, stop_setup = _transition_setups(jpath, cyc_path, robot, accel_share,
                                                 transition_pace)
    cap = _seam_cap(start_setup, stop_setup, robot, accel_share, transition_pace)
    if cycle_time_s is None:
        report("timing: time-optimal periodic cycle (toppra)")
        cycle, frames, optimal = _fastest(cyc_path, jpath.cycle, robot, accel_share, cap,
                                          t_uniform)
        mode: Literal["fastest", "fixed"] = "fastest"
    else:
        cycle, frames = _fixed(cycle_time_s, cyc_path, jpath, robot, t_uniform, binding)
        report("timing: time-optimal periodic cycle, for comparison (toppra)")
        try:
            optimal = _fastest_cycle(cyc_path, jpath.cycle, robot, accel_share, cap,
                                     t_uniform)[1]
        except TimingError:
            optimal = math.nan  # reported as not found; the fixed cycle itself is feasible
        mode = "fixed"
    seam = float(cycle.sd[0])
    if seam > cap * (1 + 1e-9):
        pace = (f" at cycle.transition_pace {transition_pace:g}" if transition_pace < 1
                else "")
        raise TimingError(
            f"cycle.time_s: got {cycle_time_s:g} s; the start/stop transitions{pace} cannot "
            f"reach or leave its path velocity {seam:.4g} 1/s (at most {cap:.4g} 1/s): "
            f"expected a cycle of at least {1.0 / cap:.4f} s")
    bound = max(t_uniform, period)
    start = None if start_setup is None else _transition(start_setup, 0.0, seam, bound, report)
    stop = None if stop_setup is None else _transition(stop_setup, seam, 0.0, bound, report)
    return Timing(mode, cycle, start, stop, frames, period, optimal, t_uniform, binding)


class _Setup(NamedTuple):
    """A transition ready for toppra: its segment, path spline, grid and instance."""

    segment: JointSegment
    path: Spline
    grid: Array
    instance: Instance


def _refuse_slow_servos(t_uniform: float, binding: Binding) -> None:
    """Servo limits so low that no cycle near the longest allowed one exists: refuse early."""
    if t_uniform > 10 * MAX_CYCLE_S:
        raise TimingError(
            f"cycle: the servo limits allow no cycle near {MAX_CYCLE_S:g} s (a uniformly "
            f"timed cycle needs {t_uniform:.4g} s, bound by {binding.joint} "
            f"{binding.quantity}); expected servo limits or a stride that allow a cycle of "
            f"at most {MAX_CYCLE_S:g} s")


def _transition_setups(jpath: JointPath, cyc_path: Spline, robot: Robot, accel_share: float,
                       pace: float = 1.0) -> tuple[_Setup | None, _Setup | None]:
    """Start (rest -> seam velocity) and stop (seam -> rest) transitions for toppra."""
    v0 = cyc_path(np.array([0.0]), 1)[0]
    rest = np.zeros(18)

    def setup(seg: JointSegment | None, v_from: Array, v_to: Array) -> _Setup | None:
        if seg is None:
            return None
        path = joint_spline(seg, ((1, v_from), (1, v_to)))
        grid = phase_grid(seg.phase)
        return _Setup(seg, path, grid, toppra_instance(path, grid, robot, accel_share * pace,
                                                       pace))

    return setup(jpath.start, rest, v0), setup(jpath.stop, v0, rest)


def _seam_cap(start: _Setup | None, stop: _Setup | None, robot: Robot,
              accel_share: float, pace: float = 1.0) -> float:
    """The largest seam path velocity the start can reach from rest and the stop leave.

    The start's reachable sets on an instance of their own (seidel's warm starts make a
    used instance's later solves differ in the last bits); the stop's controllable sets
    to rest on its own instance, fresh: they are the ones its timing then starts from
    (the instance keeps them, :class:`~planner.timing.path_profile.Instance`).
    """
    cap = math.inf
    if start is not None:
        reach = toppra_instance(start.path, start.grid, robot, accel_share * pace, pace
                                ).compute_reachable_sets(0.0, 0.0)
        if not np.isnan(reach).any():
            cap = min(cap, math.sqrt(max(reach[-1, 1], 0.0)))
    if stop is not None:
        ctrl = stop.instance.compute_controllable_sets(0.0, 0.0)
        if not np.isnan(ctrl).any():
            cap = min(cap, math.sqrt(max(ctrl[0, 1], 0.0)))
    return cap


def _fastest(cyc_path: Spline, cyc: JointSegment, robot: Robot,
             accel_share: float, cap: float, t_uniform: float
             ) -> tuple[SegmentTiming, int, float]:
    """The time-optimal cycle slowed uniformly to whole frames: (timing, frames, optimum)."""
    period = robot.frame_period_s
    cycle, optimal = _fastest_cycle(cyc_path, cyc, robot, accel_share, cap, t_uniform)
    if optimal > MAX_CYCLE_S:
        raise TimingError(
            f"cycle: the fastest cycle the servo limits allow takes {optimal:.4g} s; "
            f"expected at most {MAX_CYCLE_S:g} s (raise the servo limits or shorten the "
            f"stride)")
    frames = frames_of(optimal, period)
    return cycle.scaled(optimal / (frames * period)), frames, optimal


def _fixed(cycle_time_s: float, cyc_path: Spline, jpath: JointPath,
           robot: Robot, t_uniform: float, binding: Binding) -> tuple[SegmentTiming, int]:
    """A fixed cycle, timed uniformly: it must be whole frames and at least ``t_uniform``."""
    period = robot.frame_period_s
    frames_f = cycle_time_s / period
    frames = round(frames_f)
    if abs(frames_f - frames) > 1e-6 or frames < 1:
        lo = max(1, math.floor(frames_f)) * period
        raise TimingError(
            f"cycle.time_s: got {cycle_time_s:g} s; expected a whole number of "
            f"{period * 1000:g} ms frames (nearest {lo:g} s or {lo + period:g} s)")
    if cycle_time_s < t_uniform * (1 - 1e-9):
        try:
            hint = (f"; time_s: fastest gives "
                    f"{time_parameterise(jpath, robot, None).cycle_time_s:g} s")
        except TimingError:
            hint = ""
        raise CycleTooShortError(
            f"cycle.time_s: got {cycle_time_s:g} s; expected at least {t_uniform:.4f} s, "
            f"the shortest feasible cycle at this stride ({binding.joint} {binding.quantity} "
            f"binds at phase {binding.phase:.3f}){hint}", cycle_time_s, t_uniform)
    grid = phase_grid(jpath.cycle.phase)
    n = len(grid)
    sd = np.full(n, 1.0 / cycle_time_s)
    t_grid = grid * cycle_time_s
    for arr in (grid, sd, t_grid):
        arr.setflags(write=False)
    return SegmentTiming("cycle", grid, sd, np.zeros(n - 1), t_grid, cyc_path), frames


#: A transition takes at most this many uniform cycle times per cycle of phase (+ 5 s).
_TRANSITION_BOUND_CYCLES = 20.0


def _transition(setup: _Setup, sd_from: float, sd_to: float, t_cycle: float,
                report: Progress) -> SegmentTiming:
    """Toppra's time-optimal profile of a transition between two path velocities."""
    seg = setup.segment
    report(f"timing: {seg.segment} transition (toppra)")
    bound = _TRANSITION_BOUND_CYCLES * (seg.phase[-1] - seg.phase[0]) * t_cycle + 5.0
    return time_optimal_profile(seg.segment, setup.instance, setup.path, setup.grid, sd_from, sd_to,
                    bound)


#: Squared path velocity [1/s²] taken as "no bound" on the cycle's end (any real seam is
#: far below: a 20 ms cycle has ds/dt = 50 1/s).
_FREE_SEAM_SD2 = 1e6
#: Steps of 0.1 % then 1 % into the controllable set before giving up.
_INWARD_STEPS = 12


def _fastest_cycle(cyc_path: Spline, cyc: JointSegment, robot: Robot,
                   accel_share: float, cap: float, t_uniform: float
                   ) -> tuple[SegmentTiming, float]:
    """Toppra's time-optimal periodic cycle: (its timing, its duration [s]).

    The seam velocity is the largest ``x`` whose square lies in the controllable set that
    ends at ``x`` (found by a few fixed-point steps), at most 98 % of ``cap`` (what the
    transitions can reach), then moved 0.1-1 % inside the set, where toppra's forward
    pass is numerically safe.
    """
    period = robot.frame_period_s
    grid = phase_grid(cyc.phase)
    inst = toppra_instance(cyc_path, grid, robot, accel_share)
    k_free = inst.compute_controllable_sets(0.0, _FREE_SEAM_SD2)
    if np.isnan(k_free).any():
        raise TimingError("cycle: toppra could not compute the controllable sets")
    x = min(math.sqrt(max(k_free[0, 1], 0.0)), 0.98 * cap)
    for _ in range(_PERIODIC_ITERATIONS):
        k_set = inst.compute_controllable_sets(x, x)
        if np.isnan(k_set).any():
            x *= 0.99
            continue
        if x * x <= k_set[0, 1] * (1 + 1e-9):
            break
        x = min(math.sqrt(max(k_set[0, 1], 0.0)), 0.999 * x)
    else:
        raise TimingError("cycle: no periodic seam velocity found")
    bound = t_uniform / min(VELOCITY_SHARE, math.sqrt(accel_share)) * 1.01 + period
    for attempt in range(_INWARD_STEPS):
        x *= 0.999 if attempt == 0 else 0.99
        try:
            cycle = time_optimal_profile("cycle", inst, cyc_path, grid, x, x, bound)
            break
        except TimingError:
            if attempt == _INWARD_STEPS - 1:
                raise
    return cycle, cycle.duration_s
