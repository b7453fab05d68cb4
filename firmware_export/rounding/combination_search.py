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


def _joint_ok(s: Steps, v: Array, acc: Array) -> npt.NDArray[np.bool_]:
    """(3, n-2, 2, 2, 2) whether each joint's bits (a, b, c) at k, k+1, k+2 keep its limits.

    ``s`` (n, 8, 3): each frame's floor plus :data:`COMBOS`.
    """
    floor = s[:, 0, :].T[:, :, None, None, None]                          # (3, n, 1, 1, 1)
    bit = np.array([0, 1])
    a = floor[:, :-2] + bit[:, None, None]
    b = floor[:, 1:-1] + bit[None, :, None]
    c = floor[:, 2:] + bit[None, None, :]                                  # (3, n-2, 2, 2, 2)
    return ((np.abs(c - b) <= v[:, None, None, None, None])
            & (np.abs(c - 2 * b + a) <= acc[:, None, None, None, None]))


def transitions(s: Steps, v: Array, acc: Array) -> npt.NDArray[np.bool_]:
    """(n-2, 8, 8, 8) whether combinations (a, b, c) at frames (k, k+1, k+2) keep the limits.

    ``s`` (n, 8, 3) holds each frame's floor plus :data:`COMBOS`. The limits are per
    joint and a joint's steps depend only on its own bit of each combination, so each
    joint's 2 x 2 x 2 cases are checked and the 512 combinations gathered from them.
    """
    ok = _joint_ok(s, v, acc)
    j = COMBOS.T                                                          # (3, 8)
    out = ok[0][:, j[0][:, None, None], j[0][None, :, None], j[0][None, None, :]]
    for i in (1, 2):
        out &= ok[i][:, j[i][:, None, None], j[i][None, :, None], j[i][None, None, :]]
    return out


#: Groups x runs from which a step takes the least over sub-cubes (:class:`_Predecessors`)
#: rather than over all 512 (a, b, c): below it, its few more numpy calls cost more than
#: the work they save (measured: 1.8x slower at 1 run, 2.8x faster at 64).
SUBCUBE_RUNS = 8
#: Where the sub-cube minima of a state's costs keep "no predecessor" (inf).
_NONE = 27


def predecessor_sets(s: Steps, v: Array, acc: Array) -> npt.NDArray[np.int64]:
    """(n-2, 8, 8) which combinations a at frame k may precede (b, c) at k+1, k+2.

    Each joint's allowed bits of ``a`` form {0}, {1} or {0, 1} (index 0, 1, 2; or none),
    so the allowed ``a`` are a sub-cube of the 8: its index ``9 i0 + 3 i1 + i2``, or
    :data:`_NONE` when a joint allows no bit. (``s`` as in :func:`transitions`.)
    """
    ok = _joint_ok(s, v, acc)                                             # (3, n-2, a, b, c)
    code = np.where(ok[:, :, 0] & ok[:, :, 1], 2,
                    np.where(ok[:, :, 1], 1, np.where(ok[:, :, 0], 0, -1)))  # (3, n-2, b, c)
    j = COMBOS.T                                                          # (3, 8)
    per = [code[i][:, j[i][:, None], j[i][None, :]] for i in range(3)]    # (n-2, 8, 8) each
    out = 9 * per[0] + 3 * per[1] + per[2]
    return np.where((per[0] < 0) | (per[1] < 0) | (per[2] < 0), _NONE, out)


class _Predecessors:
    """The least cost over each (b, c)'s allowed predecessors ``a``, for G groups, R runs.

    The minima over every sub-cube of the a's (27 per b) are formed axis by axis in a
    scratch array, then each (b, c) takes its own (:func:`predecessor_sets`): the same
    value as the least over the allowed a's themselves, with about a quarter of the work.
    The runs are the last axis here, so each step moves whole rows of R.
    """

    def __init__(self, groups: int, runs: int) -> None:
        self.cube = np.full((groups, _NONE + 1, 8, runs), INF)       # row _NONE stays inf
        # splitting one axis never copies: ``m`` is a view, written in place
        self.m = self.cube[:, :_NONE].reshape(groups, 3, 3, 3, 8, runs)
        self.index = (np.arange(groups)[:, None, None], np.arange(8)[None, :, None])

    def __call__(self, cost: Array, sets: npt.NDArray[np.int64]) -> Array:
        """(G, 8, 8, R) from ``cost`` (G, a, b, R) and ``sets`` (G, 8, 8)."""
        m = self.m
        m[:, :2, :2, :2] = cost.reshape(m.shape[0], 2, 2, 2, 8, m.shape[-1])
        np.minimum(m[:, 0, :2, :2], m[:, 1, :2, :2], out=m[:, 2, :2, :2])
        np.minimum(m[:, :, 0, :2], m[:, :, 1, :2], out=m[:, :, 2, :2])
        np.minimum(m[:, :, :, 0], m[:, :, :, 1], out=m[:, :, :, 2])
        gi, bi = self.index
        out: Array = self.cube[gi, sets, bi]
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
    # the loop keeps the runs last (G, a, b, R): each step then moves whole rows of R
    history = np.full((groups, n, 8, 8, runs), INF)
    cost = np.ascontiguousarray(np.moveaxis(cost, 1, -1))
    history[:, 1] = cost
    blocked = np.zeros((groups, 0, 8, 8, 8))
    least: _Predecessors | None = None
    if n > 2:
        blocked = np.stack([np.where(transitions(s[g], v[g], acc[g]), 0.0, INF)
                            for g in range(groups)])                        # (G, n-2, 8, 8, 8)
        if groups * runs >= SUBCUBE_RUNS:
            sets = np.stack([predecessor_sets(s[g], v[g], acc[g]) for g in range(groups)],
                            axis=1)                                         # (n-2, G, 8, 8)
            least = _Predecessors(groups, runs)
        node_r = np.ascontiguousarray(np.moveaxis(node, 1, -1))            # (G, n, 8, R)
    for k in range(2, n):
        if k % 8 == 0 and not (cost < INF).any():  # nothing keeps the limits from here on
            break
        if least is None:                                                  # (G, b, c, R)
            best = (cost[:, :, :, None] + blocked[:, k - 2, ..., None]).min(axis=1)
        else:
            best = least(cost, sets[k - 2])
        cost = combine(mode, best, node_r[:, None, k])
        history[:, k] = cost
    cost = np.moveaxis(cost, -1, 1)
    history = np.moveaxis(history, -1, 1)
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
