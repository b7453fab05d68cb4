"""A leg's exact ``limits`` rounding over a whole frame table, for one rounding pass.

The table is one linear sequence, or ``start + cycle x N + stop`` with the cycle played
N times: the cycle's rounding is the same in every repetition (its frames are), so the
optimum over the whole table is found by fixing the cycle's first two combinations (up
to 64 runs, batched), running through the start (before) and the cycle, closing the
cycle onto itself and continuing into the stop. Each pass minimises the worst (``max``)
or the total (``sum``) foot error (:mod:`firmware_export.rounding.combination_search`);
the two passes are :mod:`firmware_export.rounding.limit_rounding`'s.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from firmware_export.rounding.combination_search import (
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

__all__ = ["solve_linear", "solve_looped", "repeats"]

Array = npt.NDArray[np.float64]


def solve_linear(lfs: tuple[LegFrames, ...], v: Array, acc: Array, mode: str,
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


def solve_looped(lf: LegFrames, layout: FrameLayout, v: Array, acc: Array, mode: str,
                  limit: float, choices: bool = True) -> tuple[float, list[int]]:
    """Exact optimum over ``start + cycle x N + stop`` (cycle of at least 2 frames).

    The optimum's cost, and its combination at every frame (none without ``choices``:
    the cost alone, not traced back).
    """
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
    if not np.isfinite(best) or not choices:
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


def repeats(lf: LegFrames, layout: FrameLayout) -> LegFrames:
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
