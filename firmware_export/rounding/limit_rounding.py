"""Rounding to servo steps that keeps every speed and acceleration limit (``limits``).

Rounding each frame to its nearest step adds up to one step per frame to a speed and two
steps per frame² to an acceleration, which at 98 % plans is past the servo's limit. Here,
per leg, each joint's step is the floor or the ceiling of its exact step (8 combinations
a frame), chosen for the whole sequence at once so that

- every first difference ``|s[k+1] - s[k]|`` stays within the speed limit and every
  second difference ``|s[k+1] - 2 s[k] + s[k-1]|`` within the acceleration limit (in
  steps per frame and per frame², from the servo's deg/s, deg/s² and step size),
  across the loop seam too (the firmware plays the first cycle's frames again and again);
- every step lies in the pulse range and maps to an angle inside the joint limits;
- the leg's worst foot error is the smallest possible, and among the roundings with that
  worst error the mean foot error is the smallest (both exact, not greedy).

The search is a dynamic programme whose state is the combination chosen at the last two
frames (64 states), over the whole table at once (start, the loop closed onto itself,
stop: :mod:`firmware_export.rounding.table_search`). It runs in two passes: the first
finds each leg's least worst foot error (:func:`least_worst`; it alone tells whether the
frames can be rounded at all, which is what an export asks of a re-timing it may not
keep), the second the least total within it (:func:`rounded_steps`). A plan for which no
such rounding exists raises :class:`RoundingInfeasibleError`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NoReturn

import numpy as np
import numpy.typing as npt

from firmware_export.errors import RoundingInfeasibleError
from firmware_export.rounding.combination_search import COMBOS, INF, LegFrames
from firmware_export.rounding.table_search import repeats, solve_linear, solve_looped
from firmware_export.table import FrameLayout
from planner.model.kinematics import fk_leg
from planner.model.robot import Leg, Robot
from planner.model.servo import pulses_to_angles, steps_to_pulses

__all__ = ["limit_rounding", "step_limits", "Prepared", "prepare", "least_worst", "rounded_steps"]

Array = npt.NDArray[np.float64]
Steps = npt.NDArray[np.int64]
_TOL = 1e-9


def step_limits(robot: Robot) -> tuple[Array, Array]:
    """(18,) largest |first| and (18,) |second difference| of steps the limits allow.

    Per frame and per frame², from each servo's speed and acceleration limits.
    """
    period = robot.frame_period_s
    step_deg = np.array([j.servo.deg_per_us * j.servo.step_us for j in robot.joints])
    v = np.degrees(np.asarray(robot.max_speed_rad_s)) * period / step_deg
    a = np.degrees(np.asarray(robot.max_accel_rad_s2)) * period**2 / step_deg
    return v * (1 + _TOL), a * (1 + _TOL)


def _candidates(exact: Array, q: Array, leg: Leg) -> LegFrames:
    """Floor/ceil combinations of (n, 3) exact steps with their foot errors."""
    joints = leg.joints
    floor = np.floor(exact + 1e-9).astype(np.int64)
    cand = floor[:, None, :] + COMBOS[None, :, :]                       # (n, 8, 3)
    integral = np.abs(exact - np.round(exact)) <= 1e-9                   # no ceil needed
    valid = ~np.any(integral[:, None, :] & (COMBOS[None, :, :] == 1), axis=-1)
    top = np.array([j.servo.steps - 1 for j in joints])
    lo = np.array([j.lower_rad for j in joints])
    hi = np.array([j.upper_rad for j in joints])
    ang = pulses_to_angles(steps_to_pulses(cand.reshape(-1, 3), joints), joints)
    inside = np.all((ang >= lo - _TOL) & (ang <= hi + _TOL), axis=-1).reshape(-1, 8)
    valid &= inside & np.all((cand >= 0) & (cand <= top), axis=-1)
    feet = fk_leg(ang, leg.links_mm).reshape(-1, 8, 3)
    cost = np.linalg.norm(feet - fk_leg(q, leg.links_mm)[:, None, :], axis=-1)
    return LegFrames(cand, valid, cost)


@dataclass(frozen=True)
class Prepared:
    """A sequence ready for ``limits`` rounding: each leg's candidates and limits.

    Attributes:
        exact: (n, 18) real-valued steps, robot-file order.
        layout: how the frames repeat (a linear sequence when they do not loop).
        legs: each leg's floor/ceil candidates (robot-file order).
        looped: the same with every cycle repetition made the first cycle's (looped only).
        v, acc: (legs, 3) speed and acceleration limits in steps per frame and frame².
        names: the legs' names.
    """

    exact: Array
    layout: FrameLayout
    legs: tuple[LegFrames, ...]
    looped: tuple[LegFrames, ...]
    v: Array
    acc: Array
    names: tuple[str, ...]

    @property
    def linear(self) -> bool:
        """The frames are one linear sequence (no loop of at least two frames)."""
        return self.layout.cycle < 2


def prepare(exact: Array, angles_rad: Array, robot: Robot,
            layout: FrameLayout | None = None) -> Prepared:
    """The candidates of (n, 18) ``exact`` steps from (n, 18) planned ``angles_rad``.

    ``layout``: how the frames repeat (None: one linear sequence, no loop).
    """
    n = exact.shape[0]
    if layout is None or layout.frames != n or layout.cycle < 2:
        layout = FrameLayout(n, 0, 0, 0)  # one linear sequence
    v_all, a_all = step_limits(robot)
    cols = [slice(3 * i, 3 * i + 3) for i in range(len(robot.legs))]
    lfs = tuple(_candidates(exact[:, c], angles_rad[:, c], leg)
                for c, leg in zip(cols, robot.legs, strict=True))
    looped = () if layout.cycle < 2 else tuple(repeats(lf, layout) for lf in lfs)
    return Prepared(exact, layout, lfs, looped, v_all.reshape(-1, 3), a_all.reshape(-1, 3),
                    tuple(leg.name for leg in robot.legs))


def least_worst(prep: Prepared, first: str | None = None) -> Array:
    """(legs,) each leg's least worst foot error [mm] within the limits: the first pass.

    The legs are searched in robot-file order, from ``first`` when given (the leg that
    failed last: a sequence that cannot be rounded is refused after one leg's search).

    Raises:
        RoundingInfeasibleError: a leg has no rounding within its limits (the first found).
    """
    count = len(prep.legs)
    order = list(range(count))
    if first in prep.names:
        at = prep.names.index(first)
        order = [at] + [i for i in order if i != at]
    if prep.linear:  # all legs in one pass
        worst, _ = solve_linear(prep.legs, prep.v, prep.acc, "max", np.full(count, INF))
        for i in order:
            if not np.isfinite(worst[i]):
                _refuse(prep, i)
        worst.setflags(write=False)
        return worst
    worst = np.empty(count)
    for i in order:
        worst[i], _ = solve_looped(prep.looped[i], prep.layout, prep.v[i], prep.acc[i],
                                   "max", INF, choices=False)
        if not np.isfinite(worst[i]):
            _refuse(prep, i)
    worst.setflags(write=False)
    return worst


def rounded_steps(prep: Prepared, worst: Array) -> Steps:
    """(n, 18) steps: the second pass, the least total foot error within ``worst``.

    ``worst``: :func:`least_worst` of the same ``prep``.
    """
    n = prep.exact.shape[0]
    out = np.empty((n, 18), dtype=np.int64)
    if prep.linear:
        _, chosen = solve_linear(prep.legs, prep.v, prep.acc, "sum", worst + 1e-12)
        for i, lf in enumerate(prep.legs):
            out[:, 3 * i:3 * i + 3] = lf.steps[np.arange(n), np.array(chosen[i])]
        return out
    for i, lf in enumerate(prep.legs):
        rep, v, acc = prep.looped[i], prep.v[i], prep.acc[i]
        _, combos = solve_looped(rep, prep.layout, v, acc, "sum", float(worst[i]) + 1e-12)
        if not combos:
            combos = solve_looped(rep, prep.layout, v, acc, "max", INF)[1]
        out[:, 3 * i:3 * i + 3] = lf.steps[np.arange(n), np.array(combos)]
    return out


def limit_rounding(exact: Array, angles_rad: Array, robot: Robot,
                   layout: FrameLayout | None = None) -> Steps:
    """(n, 18) steps within the servo limits, nearest in foot error (see the module).

    Args:
        exact: (n, 18) real-valued steps, robot-file order.
        angles_rad: (n, 18) the planned angles they come from [rad].
        robot: limits and legs.
        layout: how the frames repeat (None: one linear sequence, no loop).

    Raises:
        RoundingInfeasibleError: no floor/ceil rounding keeps a leg within its limits.
    """
    prep = prepare(exact, angles_rad, robot, layout)
    return rounded_steps(prep, least_worst(prep))


def _refuse(prep: Prepared, i: int) -> NoReturn:
    """Leg ``i`` has no rounding within its limits: say which joint and frame bind."""
    raise RoundingInfeasibleError(prep.names[i], _why(prep.exact[:, 3 * i:3 * i + 3],
                                                      prep.v[i], prep.acc[i]))


def _why(exact: Array, v: Array, acc: Array) -> str:
    """Which joint and frame bind, and what the plan asks there.

    A per-joint search (floor or ceiling alone, the three joints side by side) runs until
    no choice is left; the first joint in leg order that runs out is named.
    """
    names = ("coxa", "femur", "tibia")
    n = exact.shape[0]
    cand = np.floor(exact + 1e-9).astype(np.int64)[:, :, None] + np.array([0, 1])  # (n, 3, 2)
    alive = np.ones((3, 2, 2), dtype=bool)                              # (joint, prev, cur)
    if n >= 2:
        alive &= np.abs(cand[1][:, None, :] - cand[0][:, :, None]) <= v[:, None, None]
    dead = np.full(3, -1)
    if n >= 3:
        a, b, c = cand[:-2, :, :, None, None], cand[1:-1, :, None, :, None], \
            cand[2:, :, None, None, :]
        ok = ((np.abs(c - b) <= v[:, None, None, None])
              & (np.abs(c - 2 * b + a) <= acc[:, None, None, None]))    # (n-2, 3, 2, 2, 2)
        for k in range(2, n):
            alive = np.any(alive[:, :, :, None] & ok[k - 2], axis=1)
            gone = ~alive.reshape(3, 4).any(axis=1) & (dead < 0)
            dead[gone] = k
            if dead[0] >= 0 or (dead >= 0).all():
                break
    for j in range(3):
        if dead[j] >= 0:
            k = int(dead[j])
            need = exact[k, j] - 2 * exact[k - 1, j] + exact[k - 2, j]
            return (f"{names[j]} at frame {k - 1}: the plan's step acceleration is "
                    f"{abs(need):.2f} steps per frame^2 and the servo allows "
                    f"{acc[j]:.2f}; no floor/ceil choice stays within it")
    return "the loop seam or the joint limits leave no floor/ceil choice"
