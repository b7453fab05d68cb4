"""The search behind ``limits`` rounding: floor/ceil step combinations over frames.

Per leg and frame each joint's step is its floor or its ceiling, one of the 8
:data:`COMBOS`. :func:`forward` is a dynamic programme over the frames whose state is
the combination at the last two frames (64 states), batched over R runs (e.g. one per
fixed opening of a loop); a state's cost is the worst (``max``) or the total (``sum``) of
the frames' foot errors, and a transition is allowed only when every first and second
difference of the steps keeps the speed and acceleration limits. :func:`trace` reads one
run's best choices back. The rounding itself (loops, seams, the two passes) is
:mod:`firmware_export.rounding.limit_rounding`.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

__all__ = ["COMBOS", "INF", "LegFrames", "SearchPath", "combine", "forward", "forward_legs",
           "ok2", "ok3", "trace", "transitions"]

Array = npt.NDArray[np.float64]
Steps = npt.NDArray[np.int64]
#: (8, 3) the floor (0) or ceiling (1) of each of a leg's three joints.
COMBOS = np.array(list(itertools.product((0, 1), repeat=3)), dtype=np.int64)
INF = np.inf


@dataclass(frozen=True)
class LegFrames:
    """One leg's candidates: steps (n, 8, 3), usable (n, 8), foot error cost (n, 8) [mm]."""

    steps: Steps
    valid: npt.NDArray[np.bool_]
    cost: Array


def ok3(a: Steps, b: Steps, c: Steps, v: Array, acc: Array) -> npt.NDArray[np.bool_]:
    """Triples (…, 3) of step vectors a, b, c (broadcast): pair b->c and accel at b."""
    return (np.all(np.abs(c - b) <= v, axis=-1)
            & np.all(np.abs(c - 2 * b + a) <= acc, axis=-1))


def transitions(s: Steps, v: Array, acc: Array) -> npt.NDArray[np.bool_]:
    """(n-2, 8, 8, 8) whether combinations (a, b, c) at frames (k, k+1, k+2) keep the limits.

    ``s`` (n, 8, 3) holds each frame's floor plus :data:`COMBOS`. The limits are per
    joint and a joint's steps depend only on its own bit of each combination, so each
    joint's 2 x 2 x 2 cases are checked and the 512 combinations gathered from them.
    """
    floor = s[:, 0, :].T[:, :, None, None, None]                          # (3, n, 1, 1, 1)
    bit = np.array([0, 1])
    a = floor[:, :-2] + bit[:, None, None]
    b = floor[:, 1:-1] + bit[None, :, None]
    c = floor[:, 2:] + bit[None, None, :]                                  # (3, n-2, 2, 2, 2)
    ok = ((np.abs(c - b) <= v[:, None, None, None, None])
          & (np.abs(c - 2 * b + a) <= acc[:, None, None, None, None]))
    j = COMBOS.T                                                          # (3, 8)
    out = ok[0][:, j[0][:, None, None], j[0][None, :, None], j[0][None, None, :]]
    for i in (1, 2):
        out &= ok[i][:, j[i][:, None, None], j[i][None, :, None], j[i][None, None, :]]
    return out


def ok2(a: Steps, b: Steps, v: Array) -> npt.NDArray[np.bool_]:
    return np.all(np.abs(b - a) <= v, axis=-1)


def combine(mode: str, acc: Array, node: Array) -> Array:
    return np.maximum(acc, node) if mode == "max" else acc + node


@dataclass(frozen=True)
class SearchPath:
    """What a forward pass leaves to trace its choices back (instead of pointers).

    ``cost`` (G, R, n, 8, 8): the cost of each state (combination at k-1, at k) after
    frame k (k >= 1) in each group (leg) and run; ``blocked`` (G, n-2, 8, 8, 8): 0 where
    (k, k+1, k+2) keep the limits, else inf. The best predecessor of a state is found
    again from these for the one traced path only: the same sums as the forward pass, so
    the same (first) minimum.
    """

    cost: Array
    blocked: Array


def forward(lf: LegFrames, weights: Array, v: Array, acc: Array, mode: str,
            first_two: tuple[Steps, Steps] | None, fixed: npt.NDArray[np.int64] | None,
            limit: float) -> tuple[Array, SearchPath]:
    """Forward DP over one leg's frames, batched over R runs.

    ``weights`` (n,) scale each frame's cost; ``v``, ``acc`` (3,) are the limits in steps
    per frame and frame². ``fixed`` (R, 2): the combinations the first two frames must
    take in each run (None: free). ``first_two``: the step vectors (R, 3) of two frames
    *before* the sequence (None: nothing before). Node costs above ``limit`` are
    forbidden. Returns the cost of each end state (R, 8, 8) = (combination at n-2, at
    n-1) and the :class:`SearchPath` (one group) to trace a run back.
    """
    cost, path = forward_legs((lf,), weights[None], v[None], acc[None], mode, first_two,
                              fixed, np.array([limit]))
    return cost[0], path


def forward_legs(lfs: tuple[LegFrames, ...], weights: Array, v: Array, acc: Array, mode: str,
                 first_two: tuple[Steps, Steps] | None, fixed: npt.NDArray[np.int64] | None,
                 limits: Array) -> tuple[Array, SearchPath]:
    """:func:`forward` for G legs of the same frames at once (one numpy pass per frame).

    ``weights`` (G, n); ``v``, ``acc`` (G, 3); ``limits`` (G,). Returns the end-state
    costs (G, R, 8, 8) and the :class:`SearchPath` (memory: 512 G R n bytes).
    """
    steps = np.stack([lf.steps for lf in lfs])                              # (G, n, 8, 3)
    valid = np.stack([lf.valid for lf in lfs])
    frame_cost = np.stack([lf.cost for lf in lfs])                          # (G, n, 8)
    groups, n = steps.shape[:2]
    runs = fixed.shape[0] if fixed is not None else (
        first_two[0].shape[0] if first_two is not None else 1)
    usable = valid & (frame_cost <= limits[:, None, None])
    node = np.where(usable, frame_cost * weights[:, :, None], INF)         # (G, n, 8)
    node = np.broadcast_to(node[:, None], (groups, runs, n, 8)).copy()
    if fixed is not None:
        for k in (0, 1):
            keep = np.zeros((runs, 8), dtype=bool)
            keep[np.arange(runs), fixed[:, k]] = True
            node[:, :, k][:, ~keep] = INF
    s = steps
    vv, aa = v[:, None, None, :], acc[:, None, None, :]
    # state after frames 0 and 1: cost (G, R, 8, 8)
    pair = ok2(s[:, 0][:, :, None, :], s[:, 1][:, None, :, :], vv)          # (G, 8, 8)
    cost = node[:, :, 0][:, :, :, None] + 0.0
    cost = combine(mode, cost, node[:, :, 1][:, :, None, :])
    cost = np.where(pair[:, None], cost, INF)
    if first_two is not None:
        pa, pb = first_two                                                   # (R, 3) each
        ok0 = ok3(pa[None, :, None, :], pb[None, :, None, :], s[:, 0][:, None], vv,
                  aa)                                                        # (G, R, 8)
        ok1 = ok3(pb[None, :, None, None, :], s[:, 0][:, None, :, None, :],
                  s[:, 1][:, None, None, :, :], vv[:, None], aa[:, None])    # (G, R, 8, 8)
        cost = np.where(ok0[..., None] & ok1, cost, INF)
    history = np.full((groups, runs, n, 8, 8), INF)
    history[:, :, 1] = cost
    blocked = np.zeros((groups, 0, 8, 8, 8))
    if n > 2:
        blocked = np.stack([np.where(transitions(s[g], v[g], acc[g]), 0.0, INF)
                            for g in range(groups)])                        # (G, n-2, 8, 8, 8)
    for k in range(2, n):
        if k % 8 == 0 and not (cost < INF).any():  # nothing keeps the limits from here on
            break
        best = (cost[..., None] + blocked[:, None, k - 2]).min(axis=2)     # (G, R, b, c)
        cost = combine(mode, best, node[:, :, k][:, :, None, :])
        history[:, :, k] = cost
    return cost, SearchPath(history, blocked)


def trace(path: SearchPath, run: int, end: tuple[int, int], group: int = 0) -> list[int]:
    """The combinations of one run, from its end state back to its first frame."""
    cost, blocked = path.cost[group, run], path.blocked[group]
    n = cost.shape[0]
    out = [end[1], end[0]]
    for k in range(n - 1, 1, -1):
        b, c = out[-1], out[-2]
        out.append(int(np.argmin(cost[k - 1, :, b] + blocked[k - 2, :, b, c])))
    return out[::-1][:n] if n >= 2 else [end[1]]
