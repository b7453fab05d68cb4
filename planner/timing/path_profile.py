"""toppra, wrapped: joint-path splines, the limits as constraints, and a path profile.

The only module that imports toppra. A :class:`SegmentTiming` is a profile of the path
velocity ``ds/dt`` over a phase grid, constant path acceleration between grid points.

toppra imports ``matplotlib.pyplot`` at import time for its optional plotting helpers, and
scipy (through toppra) touches numpy's lazily loaded ``f2py`` and ``ma``; those imports
are deferred (:mod:`gaits.infra.lazy_import`) until something uses them, so planning does
not pay for them (about 0.15 s) and toppra's files stay as installed.

toppra's own ``ParametrizeConstAccel`` is the parametrizer of every instance, but its
result is read here from ``compute_parameterization`` (the grid velocities) rather than
through its trajectory object: hexaplan needs the phase and path velocity at exact
frame times and the guards below (a failed or NaN solve, a stalled path, a duration past
a bound), which the trajectory object does not expose.
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TypeAlias

import numpy as np
import numpy.typing as npt

from gaits.infra.lazy_import import deferred

with deferred("matplotlib", "matplotlib.pyplot", "numpy.f2py", "numpy.ma"):
    import toppra
    import toppra.algorithm
    import toppra.constraint
    import toppra.interpolator

from planner.errors import TimingError
from planner.ik.joint_path import JointSegment
from planner.model.robot import Robot

__all__ = ["SegmentTiming", "Spline", "Instance", "joint_spline", "phase_grid",
           "toppra_instance", "time_optimal_profile", "toppra_seconds", "VELOCITY_SHARE",
           "PATH_VELOCITY_CAP", "PATH_ACCEL_CAP", "rest_to_rest_profile",
           "FALLBACK_ACCEL_CAPS"]

Array = npt.NDArray[np.float64]
Spline: TypeAlias = toppra.SplineInterpolator
Instance: TypeAlias = toppra.algorithm.TOPPRA

#: Share of the servo speed limits given to toppra (the rest absorbs between-grid overshoot).
VELOCITY_SHARE = 0.995


@dataclass(frozen=True)
class SegmentTiming:
    """A segment's path-velocity profile (constant path acceleration between grid points).

    Attributes:
        segment: ``start``, ``cycle`` or ``stop``.
        grid: (m,) gait phases.
        sd: (m,) path velocity ds/dt [1/s] at the grid points.
        sdd: (m - 1,) path acceleration on each interval [1/s²].
        t_grid: (m,) time at each grid point from the segment's start [s].
        path: the joint path ``q(s)``; ``path(s, k)`` gives the k-th derivative (n, 18).
    """

    segment: str
    grid: Array
    sd: Array
    sdd: Array
    t_grid: Array
    path: Spline

    @property
    def duration_s(self) -> float:
        """Duration of the segment [s]."""
        return float(self.t_grid[-1])

    def phase_at(self, t: Array) -> tuple[Array, Array]:
        """Phase (n,) and path velocity (n,) at times ``t`` (n,) from the segment start."""
        t = np.clip(np.asarray(t, dtype=float), 0.0, self.duration_s)
        i = np.clip(np.searchsorted(self.t_grid, t, side="right") - 1, 0, len(self.sdd) - 1)
        tau = t - self.t_grid[i]
        s = self.grid[i] + self.sd[i] * tau + 0.5 * self.sdd[i] * tau**2
        sd = self.sd[i] + self.sdd[i] * tau
        return np.clip(s, self.grid[0], self.grid[-1]), sd

    def scaled(self, k: float) -> SegmentTiming:
        """The same profile run ``k`` times as fast (k < 1: slower)."""
        return SegmentTiming(self.segment, self.grid, self.sd * k, self.sdd * k * k,
                             self.t_grid / k, self.path)


def joint_spline(seg: JointSegment, bc: object) -> Spline:
    """The cubic spline of a segment's (n, 18) joint angles over its (n,) phases.

    A periodic segment must close: its last sample within :data:`CLOSURE_RAD` of its first
    (float noise, e.g. of nearest poses for unreachable targets, is closed exactly).

    Raises:
        TimingError: a periodic segment whose joint path does not close.
    """
    angles = seg.angles_rad
    if bc == "periodic":
        gap = np.abs(angles[-1] - angles[0])
        if np.any(gap > CLOSURE_RAD):
            j = int(np.argmax(gap))
            raise TimingError(f"{seg.segment}: the joint path does not close over the cycle "
                              f"(joint {j} ends {np.degrees(gap[j]):.3g} deg from where it "
                              "starts, after the nearest poses of unreachable targets); "
                              "expected reachable foot targets: a lower body.height_mm, a "
                              "shorter body.stride or a smaller swing.step_height_mm")
        if np.any(gap > 0):
            angles = np.concatenate([angles[:-1], angles[:1]])
    return Spline(seg.phase, angles, bc_type=bc)


#: How far a cycle's last joint sample may be from its first and still close [rad].
CLOSURE_RAD = 1e-9


#: Largest path velocity [1/s] (a cycle of 20 ms), far above any servo-feasible one. It
#: keeps toppra's velocity sets bounded where every joint is at rest (all q' = 0).
PATH_VELOCITY_CAP = 50.0
#: Largest path acceleration [1/s^2], the virtual joint's limit: it binds only where every
#: joint is (nearly) at rest, the ends of a pose blend, and keeps toppra's linear programs
#: well scaled there. (With 1e9, the sets came out NaN at such a point for some limit
#: shares: the joints' q' of 1e-7 against a limit nine orders of magnitude larger.)
PATH_ACCEL_CAP = 1e4


class _CappedPath(toppra.interpolator.AbstractGeometricPath):
    """The 18-joint path plus a virtual 19th joint ``s`` whose velocity limit caps ds/dt.

    Its interval is the grid's (a spline may run past it, e.g. into neighbouring loops).
    """

    def __init__(self, path: Spline, interval: Array) -> None:
        self._path = path
        self._interval = interval

    def __call__(self, path_positions: Array | float, order: int = 0) -> Array:
        s = np.atleast_1d(np.asarray(path_positions, dtype=float))
        q = np.atleast_2d(self._path(s, order))
        extra = s if order == 0 else (np.ones_like(s) if order == 1 else np.zeros_like(s))
        return np.column_stack([q, extra])

    @property
    def dof(self) -> int:
        return 19

    @property
    def path_interval(self) -> Array:
        return self._interval


def phase_grid(phase: Array) -> Array:
    """Toppra's grid: the IK samples (the spline's knots)."""
    return np.array(phase, dtype=float)


@functools.cache
def _constraints(v_max: tuple[float, ...], a_max: tuple[float, ...]) -> list[object]:
    """The toppra velocity and acceleration constraints of a set of limits, built once.

    (Their constructors are slow enough to matter when a plan makes five instances.)
    """
    v = np.array(v_max)
    a = np.array(a_max)
    return [
        toppra.constraint.JointVelocityConstraint(np.column_stack([-v, v])),
        toppra.constraint.JointAccelerationConstraint(
            np.column_stack([-a, a]),
            discretization_scheme=toppra.constraint.DiscretizationType.Interpolation),
    ]


#: Wall time this process has spent in toppra [s]: everything (building instances, the
#: parameterisations and the controllable and reachable sets), and the parameterisations.
_IN_TOPPRA_S = [0.0, 0.0]


def toppra_seconds(parameterisations_only: bool = False) -> float:
    """Wall time this process has spent in toppra so far [s] (for ``hexaplan bench``).

    All of it, or only in ``compute_parameterization`` (one solve a segment timed).
    """
    return _IN_TOPPRA_S[1 if parameterisations_only else 0]


def _counted(method: Callable[..., object], parameterisation: bool = False
             ) -> Callable[..., object]:
    """``method`` with its wall time added to :func:`toppra_seconds`."""

    @functools.wraps(method)
    def timed(*args: object, **kwargs: object) -> object:
        began = time.perf_counter()
        try:
            return method(*args, **kwargs)
        finally:
            took = time.perf_counter() - began
            _IN_TOPPRA_S[0] += took
            if parameterisation:
                _IN_TOPPRA_S[1] += took

    return timed


class _Counted(toppra.algorithm.TOPPRA):
    """toppra's TOPPRA whose solves count into :func:`toppra_seconds`, its loops tightened.

    The controllable sets and the forward pass take toppra's own steps (the seidel
    wrapper's stage-wise programs, in order, with the same arguments) without the checks
    and allocations per grid point that cannot fire here: toppra's results to the bit
    (tests/test_path_profile.py), in about half the time.
    """

    compute_parameterization = _counted(toppra.algorithm.TOPPRA.compute_parameterization, True)
    compute_reachable_sets = _counted(toppra.algorithm.TOPPRA.compute_reachable_sets)

    def compute_controllable_sets(self, sdmin: float, sdmax: float) -> Array:
        """(N + 1, 2) controllable squared path velocities, toppra's, kept as first computed.

        (Asked again, by a stop's timing after its seam probe, they are not computed again.)
        """
        key = (float(sdmin), float(sdmax))
        if key not in self._controllable:
            began = time.perf_counter()
            try:
                self._controllable[key] = self._controllable_sets(sdmin, sdmax)
            finally:
                _IN_TOPPRA_S[0] += time.perf_counter() - began
        return self._controllable[key].copy()

    def _controllable_sets(self, sdmin: float, sdmax: float) -> Array:
        if not 0 <= sdmin <= sdmax:
            raise TimingError(f"controllable sets: end velocities {sdmin:g}, {sdmax:g} 1/s; "
                              "expected 0 <= lower <= upper")
        n = self._N
        k_sets = np.zeros((n + 1, 2))
        k_sets[n] = [sdmin ** 2, sdmax ** 2]
        wrapper = self.solver_wrapper
        up = np.concatenate([[1e-9, -1.0], np.zeros(wrapper.get_no_vars() - 2)])
        down = -up
        solve, nan = wrapper.solve_stagewise_optim, math.nan
        wrapper.setup_solver()
        low, high = float(k_sets[n, 0]), float(k_sets[n, 1])
        for i in range(n - 1, -1, -1):
            x_upper = float(solve(i, None, up, nan, nan, low, high)[1])
            x_lower = float(solve(i, None, down, nan, nan, low, high)[1])
            k_sets[i] = (0.0 if x_lower < 0 else x_lower, x_upper)
            if math.isnan(x_lower) or math.isnan(x_upper):
                return k_sets                 # as toppra: the sets up to the failure
            low, high = float(k_sets[i, 0]), x_upper
        wrapper.close_solver()
        return k_sets

    def __init__(self, *args: object, **kwargs: object) -> None:
        super().__init__(*args, **kwargs)
        self._forward_g = np.zeros(self.solver_wrapper.get_no_vars())
        self._forward_g[1] = -1.0
        self._deltas = np.asarray(self.solver_wrapper.get_deltas(), dtype=float)
        self._controllable: dict[tuple[float, float], Array] = {}

    def _forward_step(self, i: int, x: float, K_next: Array) -> Array:  # noqa: N803
        """The highest controllable path velocity from ``x``: toppra's forward step."""
        if math.isnan(x):
            return np.array([np.nan, np.nan])
        g = self._forward_g
        g[0] = -2 * self._deltas[i]
        out: Array = self.solver_wrapper.solve_stagewise_optim(i, None, g, x, x, K_next[0],
                                                               K_next[1])
        return out


def toppra_instance(path: Spline, grid: Array, robot: Robot,
              accel_share: float, speed_share: float = 1.0,
              path_accel_cap: float = PATH_ACCEL_CAP) -> Instance:
    """A toppra instance of ``path`` on ``grid`` within the servo limits.

    ``accel_share`` of every acceleration limit and ``speed_share`` x
    :data:`VELOCITY_SHARE` of every speed limit; ``path_accel_cap``: the virtual joint's
    path acceleration limit [1/s^2].
    """
    v = np.append(np.asarray(robot.max_speed_rad_s) * (VELOCITY_SHARE * speed_share),
                  PATH_VELOCITY_CAP)
    a = np.append(np.asarray(robot.max_accel_rad_s2) * accel_share, path_accel_cap)
    constraints = _constraints(tuple(float(x) for x in v), tuple(float(x) for x in a))
    interval = np.array([grid[0], grid[-1]], dtype=float)
    began = time.perf_counter()
    inst = _Counted(constraints, _CappedPath(path, interval), gridpoints=grid,
                    solver_wrapper="seidel", parametrizer="ParametrizeConstAccel")
    _IN_TOPPRA_S[0] += time.perf_counter() - began
    return inst


#: The virtual joint's path acceleration caps a rest-to-rest profile tries, in turn, after
#: :data:`PATH_ACCEL_CAP` when toppra's sets come out empty there [1/s^2]. A pose blend
#: that moves the joints little (the body 1 to 6 mm lower: at most 0.05 rad) came out
#: "not controllable" at 1e4, 1e3 and 1e2 for some acceleration shares (a NaN bound of
#: toppra's seidel solver a few grid points in), and timed at 10 at every share tried. A
#: cap slows only a blend it binds: at 1 1/s^2 a blend takes at least 2 s.
FALLBACK_ACCEL_CAPS = (1e3, 1e2, 10.0, 1.0)


def rest_to_rest_profile(name: str, path: Spline, grid: Array, robot: Robot,
                         accel_share: float, bound_s: float) -> SegmentTiming:
    """The time-optimal profile from rest to rest.

    At :data:`PATH_ACCEL_CAP`, or at the first fallback cap that gives one where toppra
    finds none there (:data:`FALLBACK_ACCEL_CAPS`).

    Raises:
        TimingError: no cap gives a timing.
    """
    for k, cap in enumerate((PATH_ACCEL_CAP, *FALLBACK_ACCEL_CAPS)):
        inst = toppra_instance(path, grid, robot, accel_share, path_accel_cap=cap)
        try:
            return time_optimal_profile(name, inst, path, grid, 0.0, 0.0, bound_s)
        except TimingError:
            if k == len(FALLBACK_ACCEL_CAPS):
                raise
    raise AssertionError("unreachable")  # pragma: no cover


def time_optimal_profile(name: str, instance: Instance, path: Spline,
             grid: Array, sd_start: float, sd_end: float, bound_s: float) -> SegmentTiming:
    out = instance.compute_parameterization(sd_start, sd_end)
    sdd, sd = out[0], out[1]
    if sd is None or sdd is None or not np.all(np.isfinite(sd)) or not np.all(np.isfinite(sdd)):
        code = instance.problem_data.return_code
        raise TimingError(f"{name}: toppra found no feasible timing from path velocity "
                          f"{sd_start:.4g} to {sd_end:.4g} 1/s ({code})")
    sd = np.maximum(np.asarray(sd, dtype=float), 0.0)
    ds = np.diff(grid)
    denom = sd[1:] + sd[:-1]
    if np.any(denom <= 0):
        raise TimingError(f"{name}: toppra stopped on the path (zero path velocity at "
                          f"phase {grid[int(np.argmax(denom <= 0))]:.4f})")
    dt = 2.0 * ds / denom
    t_grid = np.concatenate([[0.0], np.cumsum(dt)])
    # Constant acceleration per interval, consistent with the chosen velocities.
    sdd = (sd[1:] - sd[:-1]) / dt
    if t_grid[-1] > bound_s:
        raise TimingError(f"{name}: toppra returned a {t_grid[-1]:.3f} s timing, longer "
                          f"than the {bound_s:.3f} s bound a feasible timing stays under")
    for arr in (grid, sd, sdd, t_grid):
        arr.setflags(write=False)
    return SegmentTiming(name, grid, sd, sdd, t_grid, path)
