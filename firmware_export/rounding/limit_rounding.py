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
frames (64 states). The table is ``start + cycle x N + stop``; the cycle's rounding is the
same in every repetition (its frames are the same), so the exact optimum over the whole
table is found by fixing the cycle's first two combinations (up to 64 runs batched),
running through the start (before) and the cycle, closing the cycle onto itself and
continuing into the stop. A plan for which no such rounding exists raises
:class:`RoundingInfeasibleError`.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from firmware_export.errors import RoundingInfeasibleError
from firmware_export.rounding.combination_search import (
    COMBOS,
    INF,
    LegFrames,
    combine,
    forward,
    forward_legs,
    ok2,
    ok3,
    trace,
)
from firmware_export.table import FrameLayout
from planner.model.kinematics import fk_leg
from planner.model.robot import Leg, Robot
from planner.model.servo import pulses_to_angles, steps_to_pulses

__all__ = ["limit_rounding", "step_limits"]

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


def _solve_linear(lfs: tuple[LegFrames, ...], v: Array, acc: Array, mode: str,
                  limits: Array) -> tuple[Array, list[list[int]]]:
    """Every leg's best (G,) cost and its combinations over one linear sequence (batched)."""
    if lfs[0].steps.shape[0] == 1:
        c = np.stack([np.where(lf.valid[0] & (lf.cost[0] <= lim), lf.cost[0], INF)
                      for lf, lim in zip(lfs, limits, strict=True)])              # (G, 8)
        k = np.argmin(c, axis=1)
        return c[np.arange(len(lfs)), k], [[int(x)] for x in k]
    n = lfs[0].steps.shape[0]
    cost, path = forward_legs(lfs, np.ones((len(lfs), n)), v, acc, mode, None, None, limits)
    best, combos = np.empty(len(lfs)), []
    for g in range(len(lfs)):
        flat = int(np.argmin(cost[g, 0]))
        best[g] = cost[g, 0].flat[flat]
        combos.append(trace(path, 0, divmod(flat, 8), g))
    return best, combos


def _solve_looped(lf: LegFrames, layout: FrameLayout, v: Array, acc: Array, mode: str,
                  limit: float) -> tuple[float, list[int]]:
    """Exact optimum over ``start + cycle x N + stop`` (cycle of at least 2 frames)."""
    s0, m, n_cyc, e0 = layout.start, layout.cycle, layout.cycles, layout.stop
    cycle_weight = float(n_cyc) if mode == "sum" else 1.0  # the cycle is played N times
    # The cycle with its first two combinations fixed, one run per pair (batched) that
    # its first two frames allow (R of the 64); the start's own search gives its best
    # cost ending into each pair.
    usable = lf.valid[s0:s0 + 2] & (lf.cost[s0:s0 + 2] <= limit)            # (2, 8)
    pair = ok2(lf.steps[s0][:, None, :], lf.steps[s0 + 1][None, :, :], v)
    runs = np.argwhere(usable[0][:, None] & usable[1][None, :] & pair)      # (R, 2)
    if runs.shape[0] == 0:
        return INF, []
    if s0 >= 2:
        start = LegFrames(lf.steps[:s0], lf.valid[:s0], lf.cost[:s0])
        s_cost, s_back = forward(start, np.ones(s0), v, acc, mode, None, None, limit)
        s_cost = s_cost[0]                                                     # (8, 8)
    cyc = LegFrames(lf.steps[s0:s0 + m], lf.valid[s0:s0 + m], lf.cost[s0:s0 + m])
    c_cost, c_back = forward(cyc, np.full(m, cycle_weight), v, acc, mode, None, runs, limit)
    # c_cost[r, y, z]: cycle cost for first two = runs[r], last two = (y, z)
    st = cyc.steps
    r_n = runs.shape[0]
    a_s, b_s = st[0][runs[:, 0]], st[1][runs[:, 1]]                             # (R, 3)
    close = (ok3(st[m - 2][None, :, None, :], st[m - 1][None, None, :, :],
                 a_s[:, None, None, :], v, acc)
             & ok3(st[m - 1][None, None, :, :], a_s[:, None, None, :],
                   b_s[:, None, None, :], v, acc)
             & ok2(st[m - 1][None, None, :, :], a_s[:, None, None, :], v))    # (R, 8, 8)
    if m == 2:  # the last two frames are the first two
        close &= (runs[:, 0][:, None, None] == np.arange(8)[None, :, None]) & \
            (runs[:, 1][:, None, None] == np.arange(8)[None, None, :])
    total = np.where(close, c_cost, INF)
    # The start: its best cost ending into each cycle start (a, b).
    if s0 == 0:
        s_into = np.zeros(r_n)
        s_end = None
    elif s0 == 1:
        ok = (ok2(lf.steps[0][:, None, :], a_s[None], v)
              & ok3(lf.steps[0][:, None, :], a_s[None], b_s[None], v, acc))    # (8, R)
        c0 = np.where(lf.valid[0] & (lf.cost[0] <= limit), lf.cost[0], INF)
        pick = np.where(ok, c0[:, None], INF)
        s_end = np.argmin(pick, axis=0)                                         # (R,)
        s_into = pick[s_end, np.arange(r_n)]
    else:
        p, q = lf.steps[s0 - 2], lf.steps[s0 - 1]
        ok = (ok3(p[:, None, None, :], q[None, :, None, :], a_s[None, None], v, acc)
              & ok3(q[None, :, None, :], a_s[None, None], b_s[None, None], v, acc)
              & ok2(q[None, :, None, :], a_s[None, None], v))                  # (8, 8, R)
        pick = np.where(ok, s_cost[:, :, None], INF).reshape(64, r_n)
        s_end = np.argmin(pick, axis=0)
        s_into = pick[s_end, np.arange(r_n)]
    total = combine(mode, s_into[:, None, None], total)
    # The stop, after the cycle's last two frames (y, z).
    e_end = None
    if e0 > 0:
        stop = LegFrames(lf.steps[s0 + m * n_cyc:], lf.valid[s0 + m * n_cyc:],
                         lf.cost[s0 + m * n_cyc:])
        ends = np.array([(y, z) for y in range(8) for z in range(8)], dtype=np.int64)
        before = (st[m - 2][ends[:, 0]], st[m - 1][ends[:, 1]])
        if e0 == 1:
            ok = (ok3(before[0][:, None, :], before[1][:, None, :], stop.steps[0][None], v,
                      acc) & stop.valid[0][None] & (stop.cost[0] <= limit)[None])  # (64, 8)
            pick = np.where(ok, stop.cost[0][None], INF)
            e_choice = np.argmin(pick, axis=1)
            e_cost = pick[np.arange(64), e_choice].reshape(8, 8)
            e_end = ("one", e_choice)
        else:
            ec, eb = forward(stop, np.ones(e0), v, acc, mode, before, None, limit)
            ec = ec.reshape(64, 64)
            pick = np.argmin(ec, axis=1)
            e_cost = ec[np.arange(64), pick].reshape(8, 8)
            e_end = ("run", (eb, pick))
        total = combine(mode, total, e_cost[None])
    flat = int(np.argmin(total))
    best = float(total.flat[flat])
    if not np.isfinite(best):
        return best, []
    r, rest = divmod(flat, 64)
    y, z = divmod(rest, 8)
    combos = trace(c_back, r, (y, z))
    # the start
    head: list[int] = []
    if s0 == 1 and s_end is not None:
        head = [int(s_end[r])]
    elif s0 >= 2 and s_end is not None:
        p_q = divmod(int(s_end[r]), 8)
        head = trace(s_back, 0, (int(p_q[0]), int(p_q[1])))
    tail: list[int] = []
    if e_end is not None:
        idx = y * 8 + z
        if e_end[0] == "one":
            tail = [int(e_end[1][idx])]
        else:
            eb, pick = e_end[1]
            y2, z2 = divmod(int(pick[idx]), 8)
            tail = trace(eb, idx, (y2, z2))
    return best, head + combos * n_cyc + tail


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
    n = exact.shape[0]
    if layout is None or layout.frames != n or layout.cycle < 2:
        layout = FrameLayout(n, 0, 0, 0)  # one linear sequence
    v_all, a_all = step_limits(robot)
    out = np.empty((n, 18), dtype=np.int64)
    cols = [slice(3 * i, 3 * i + 3) for i in range(len(robot.legs))]
    lfs = tuple(_candidates(exact[:, c], angles_rad[:, c], leg)
                for c, leg in zip(cols, robot.legs, strict=True))
    v_legs, a_legs = v_all.reshape(-1, 3), a_all.reshape(-1, 3)               # (legs, 3)
    if layout.cycle < 2:  # all legs in one pass: the smallest worst, then the smallest sum
        worst, _ = _solve_linear(lfs, v_legs, a_legs, "max", np.full(len(lfs), INF))
        for i, leg in enumerate(robot.legs):
            if not np.isfinite(worst[i]):
                raise RoundingInfeasibleError(leg.name, _why(lfs[i], exact[:, cols[i]],
                                                             v_legs[i], a_legs[i]))
        _, chosen = _solve_linear(lfs, v_legs, a_legs, "sum", worst + 1e-12)
        for i, lf in enumerate(lfs):
            out[:, cols[i]] = lf.steps[np.arange(n), np.array(chosen[i])]
        return out
    for i, leg in enumerate(robot.legs):
        lf, v, acc = lfs[i], v_legs[i], a_legs[i]
        rep = _repeats(lf, layout)
        best, _ = _solve_looped(rep, layout, v, acc, "max", INF)
        if not np.isfinite(best):
            raise RoundingInfeasibleError(leg.name, _why(lf, exact[:, cols[i]], v, acc))
        _, combos = _solve_looped(rep, layout, v, acc, "sum", best + 1e-12)
        if not combos:
            combos = _solve_looped(rep, layout, v, acc, "max", INF)[1]
        out[:, cols[i]] = lf.steps[np.arange(n), np.array(combos)]
    return out


def _repeats(lf: LegFrames, layout: FrameLayout) -> LegFrames:
    """The leg's candidates with every cycle repetition made the first cycle's.

    Their planned values agree to rounding noise; the firmware plays one loop.
    """
    s0, m = layout.start, layout.cycle
    steps, valid, cost = lf.steps.copy(), lf.valid.copy(), lf.cost.copy()
    for c in range(1, layout.cycles):
        at = slice(s0 + c * m, s0 + (c + 1) * m)
        steps[at], valid[at], cost[at] = lf.steps[s0:s0 + m], lf.valid[s0:s0 + m], \
            lf.cost[s0:s0 + m]
    return LegFrames(steps, valid, cost)


def _why(lf: LegFrames, exact: Array, v: Array, acc: Array) -> str:
    """Which joint and frame bind, and what the plan asks there.

    A per-joint search (floor or ceiling alone) runs until no choice is left.
    """
    names = ("coxa", "femur", "tibia")
    n = lf.steps.shape[0]
    floor = np.floor(exact + 1e-9).astype(np.int64)
    for j in range(3):
        cand = floor[:, j][:, None] + np.array([0, 1])[None, :]               # (n, 2)
        alive = np.ones((2, 2), dtype=bool)                                    # (prev, cur)
        if n >= 2:
            alive &= np.abs(cand[1][None, :] - cand[0][:, None]) <= v[j]
        for k in range(2, n):
            a, b, c = (cand[k - 2][:, None, None], cand[k - 1][None, :, None],
                       cand[k][None, None, :])
            ok = (np.abs(c - b) <= v[j]) & (np.abs(c - 2 * b + a) <= acc[j])
            alive = np.any(alive[:, :, None] & ok, axis=0)
            if not alive.any():
                need = exact[k, j] - 2 * exact[k - 1, j] + exact[k - 2, j]
                return (f"{names[j]} at frame {k - 1}: the plan's step acceleration is "
                        f"{abs(need):.2f} steps per frame^2 and the servo allows "
                        f"{acc[j]:.2f}; no floor/ceil choice stays within it")
    return "the loop seam or the joint limits leave no floor/ceil choice"
