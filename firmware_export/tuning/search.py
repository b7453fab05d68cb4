"""The search for a spec's fastest variant: differential evolution, then a pattern search.

Why :func:`scipy.optimize.differential_evolution`: a candidate's speed is a plateau
function of its keys (the cycle is a whole number of 20 ms frames) with hard, unmodelled
edges (reach, clearance, torque, rounding), so there is no gradient to follow; differential
evolution needs none, keeps a population spread over the bounds (so it does not stop in
the first feasible pocket), is seeded, and with ``updating="deferred"`` evaluates each
generation as one batch, so the result is the same for any number of worker processes.
It is in scipy, which hexaplan already needs (CMA-ES or Optuna would be a new dependency
for no gain on five keys). The best member is then refined by a pattern search (each key
up and down by a step that halves when no move helps), which also tells, for each key,
what stops it going further: the constraint a step beyond the optimum breaks.

A failed candidate scores 0 (every passing one scores minus its speed, so any passing
candidate beats any failed one). With ``skip_slower`` (the envelope's searches) a
candidate is planned with a floor and not exported when its planned speed cannot beat
it (:data:`~firmware_export.tuning.candidate.UNPROVEN`, scored 0): a trial of
differential evolution with the speed of the member it replaces or not (scipy keeps the
member unless the trial is at least as good; a failed member gives no floor), a probe of
the pattern search with the best so far (it only asks whether a probe beats the best).
Either way the search takes the steps it would have taken with every candidate exported.
The budget is the number of candidate plans: the start, the population times its
generations, and the pattern search's probes.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import differential_evolution
from scipy.stats import qmc

from firmware_export.tuning.candidate import Evaluation
from firmware_export.tuning.space import TuneSpace
from gaits.infra.errors import HexaplanError
from gaits.infra.parallel import parallel_map
from gaits.infra.progress import Tick
from gaits.tune_section import MAX_BUDGET, MIN_GENERATIONS

__all__ = ["SearchResult", "search", "refine", "population_size", "least_budget",
           "BudgetError", "at_bounds"]

#: Pattern-search rounds kept out of the budget's share for differential evolution.
PROBE_ROUNDS = 3
#: The first population also holds the start with its stride times each of these.
STRIDE_SEEDS = (2.0, 3.0)


#: Plans one candidate: its values (on the grids) and the floor (None: export it anyway).
Evaluate = Callable[[tuple[float, ...], float | None], Evaluation]


class BudgetError(HexaplanError):
    """The budget cannot hold the start, one population's generations and the probes."""

    def __init__(self, budget: int, least: int, keys: int, where: str) -> None:
        self.budget, self.least = budget, least
        super().__init__(f"{where}: got {budget}; expected at least {least} candidate plans "
                         f"for {keys} varied key{'s' if keys != 1 else ''} (the start, "
                         f"{MIN_GENERATIONS} generations of {population_size(keys)} and "
                         f"{PROBE_ROUNDS * 2 * keys} probes), at most {MAX_BUDGET}")


def population_size(keys: int) -> int:
    """Differential evolution's population for ``keys`` varied keys."""
    return max(8, 4 * keys)


def least_budget(keys: int) -> int:
    """The smallest budget a search of ``keys`` keys can run with."""
    return 1 + MIN_GENERATIONS * population_size(keys) + PROBE_ROUNDS * 2 * keys


@dataclass(frozen=True)
class SearchResult:
    """A finished search.

    Attributes:
        evaluations: every candidate planned, in the order planned (the start first).
        best: the fastest passing candidate (the start if none was faster).
        neighbours: for each key, what a step up and a step down from ``best`` met
            (``slower``, ``its bound`` or the constraint it broke), at the last step size.
        generations: differential evolution's generations run.
    """

    evaluations: tuple[Evaluation, ...]
    best: Evaluation
    neighbours: dict[str, dict[str, str]]
    generations: int


class _Memo:
    """Candidates planned so far, by their (snapped) values; plans new ones in batches."""

    def __init__(self, space: TuneSpace, evaluate: Evaluate, jobs: int | None,
                 tick: Tick | None, skip_slower: bool) -> None:
        self.space, self.evaluate, self.jobs, self.tick = space, evaluate, jobs, tick
        self.skip_slower = skip_slower
        self.done: dict[tuple[float, ...], Evaluation] = {}
        self.order: list[Evaluation] = []

    def floor(self) -> float | None:
        """The best speed proven so far, when slower candidates are not exported."""
        if not self.skip_slower:
            return None
        return max((ev.speed for ev in self.order if ev.feasible and ev.speed is not None),
                   default=None)

    def batch(self, xs: Sequence[Any], floors: Sequence[float | None] | None = None
              ) -> list[Evaluation]:
        """The points' evaluations, planning those not planned yet.

        ``floors``: each point's floor (None: planned in full); without them every point
        has :meth:`floor`. A point planned before but left unproven above its floor now
        is planned again.
        """
        points = [self.space.snap(x) for x in xs]
        given = floors if floors is not None else [self.floor()] * len(points)
        need: dict[tuple[float, ...], float | None] = {}
        for p, f in zip(points, given, strict=True):
            old = self.done.get(p)
            if old is not None and not (old.unproven and (f is None or (old.bound or 0.0)
                                                          > f + 1e-9)):
                continue
            if p not in need:
                need[p] = f
            else:                             # a point asked twice: the lower floor
                had = need[p]
                need[p] = None if had is None or f is None else min(f, had)
        evaluate = self.evaluate
        items = list(need.items())

        def planned(item: tuple[tuple[float, ...], float | None]) -> Evaluation:
            return evaluate(*item)

        for (p, _f), ev in zip(items, parallel_map(planned, items, self.jobs, tick=self.tick),
                               strict=True):
            self.done[p] = ev
            self.order.append(ev)
        return [self.done[p] for p in points]

    def score(self, x: Sequence[float]) -> float:
        ev = self.done[self.space.snap(x)]
        if ev.feasible and ev.speed is not None:
            return -ev.speed
        return 0.0


def _members(members: list[float | None], energies: Any) -> None:
    """Each member's speed (None: it failed) from differential evolution's energies."""
    members[:] = [None if e >= 0.0 else -float(e) for e in energies]


def _faster(a: Evaluation, b: Evaluation) -> bool:
    """``a`` passes and is faster than ``b`` (ties: the first found stays)."""
    return a.feasible and a.speed is not None and (
        not b.feasible or b.speed is None or a.speed > b.speed + 1e-9)


def search(space: TuneSpace, start: Evaluation, evaluate: Evaluate, budget: int, seed: int,
           jobs: int | None = None, tick: Tick | None = None,
           extra_starts: Sequence[Sequence[float]] = (),
           skip_slower: bool = False) -> SearchResult:
    """Search ``space`` from the passing ``start`` within ``budget`` candidate plans.

    The first population holds the start, the start with two and three times its stride,
    then ``extra_starts`` (e.g. other headings' optima), then random members.
    ``skip_slower``: a trial is exported only if its planned speed can beat its member's, a
    probe only if it can beat the best so far (the same result, fewer exports).
    """
    dims = len(space.keys)
    pop = population_size(dims)
    generations = (budget - 1 - PROBE_ROUNDS * 2 * dims) // pop - 1
    memo = _Memo(space, evaluate, jobs, tick, False)
    memo.done[start.values] = start
    memo.order.append(start)
    lo = np.array([k.low for k in space.keys])
    hi = np.array([k.high for k in space.keys])
    init = qmc.scale(qmc.LatinHypercube(d=dims, rng=np.random.default_rng(seed)).random(pop),
                     lo, hi)
    init[0] = start.values
    seeds = [*_longer_strides(space, start.values), *extra_starts]
    for i, x in enumerate(seeds[:pop - 1]):
        init[i + 1] = np.clip(np.asarray(x, dtype=float), lo, hi)

    # With skip_slower a trial is planned with its own member's speed as its floor: one
    # that cannot reach it loses the selection anyway (scipy keeps a member unless the
    # trial is at least as good), so differential evolution runs as it would in full.
    members: list[float | None] = []

    def mapper(func: Callable[[Any], float], xs: Any) -> list[float]:
        items = [np.asarray(x, dtype=float) for x in xs]
        floors: list[float | None] = [None] * len(items)
        if skip_slower and members:
            floors = [None if m is None else m - 2e-9 for m in members]
        memo.batch(items, floors)
        energies = [func(x) for x in items]
        if skip_slower and not members:      # the first population, its best put first
            e = np.array(energies)
            best = int(np.argmin(e))
            e[[0, best]] = e[[best, 0]]
            _members(members, e)
        return energies

    def after(intermediate_result: Any) -> None:
        _members(members, np.asarray(intermediate_result.population_energies))

    differential_evolution(
        memo.score, list(zip(lo, hi, strict=True)), maxiter=max(generations, 0), popsize=pop,
        init=init, rng=np.random.default_rng(seed), polish=False, updating="deferred",
        workers=mapper, tol=0.0, atol=0.0, callback=after if skip_slower else None)
    best = start
    for ev in memo.order:
        if _faster(ev, best):
            best = ev
    spent = len(memo.order)
    memo.skip_slower = skip_slower
    best, neighbours = _pattern(space, memo, best, budget - spent)
    return SearchResult(tuple(memo.order), best, neighbours, max(generations, 0))


def at_bounds(space: TuneSpace, values: tuple[float, ...]) -> dict[str, dict[str, str]]:
    """What a key at one of its bounds meets a step beyond it: ``its bound``."""
    return {k.key: {"up" if v >= k.high else "down": "its bound"}
            for k, v in zip(space.keys, values, strict=True) if v <= k.low or v >= k.high}


def _longer_strides(space: TuneSpace, start: tuple[float, ...]) -> list[list[float]]:
    """The start with :data:`STRIDE_SEEDS` times its stride (speed grows with the stride)."""
    out = []
    for i, k in enumerate(space.keys):
        if k.key in ("stride_mm", "stride_deg"):
            for factor in STRIDE_SEEDS:
                x = list(start)
                x[i] = min(start[i] * factor, k.high)
                out.append(x)
    return out


def refine(space: TuneSpace, start: Evaluation, evaluate: Evaluate, budget: int,
           jobs: int | None = None, skip_slower: bool = False) -> SearchResult:
    """The pattern search alone from the passing ``start``, within ``budget`` new plans."""
    memo = _Memo(space, evaluate, jobs, None, skip_slower)
    memo.done[start.values] = start
    memo.order.append(start)
    best, neighbours = _pattern(space, memo, start, budget)
    return SearchResult(tuple(memo.order), best, neighbours, 0)


def _pattern(space: TuneSpace, memo: _Memo, best: Evaluation, left: int
             ) -> tuple[Evaluation, dict[str, dict[str, str]]]:
    """Refine ``best`` key by key within ``left`` new plans; what bounds each key there."""
    steps = [max((k.high - k.low) / 16.0, k.step) for k in space.keys]
    neighbours: dict[str, dict[str, str]] = {}
    while left > 0:
        probes: list[tuple[int, str, tuple[float, ...]]] = []
        for i, k in enumerate(space.keys):
            for side, sign in (("up", 1.0), ("down", -1.0)):
                x = list(best.values)
                x[i] = x[i] + sign * steps[i]
                p = space.snap(x)
                if p == best.values:
                    neighbours.setdefault(k.key, {})[side] = "its bound"
                    continue
                probes.append((i, side, p))
        fresh = [p for _, _, p in probes if p not in memo.done]
        if len(fresh) > left:
            break
        evs = memo.batch([p for _, _, p in probes])
        left -= len(fresh)
        moved = best
        for (i, side, _p), ev in zip(probes, evs, strict=True):
            neighbours.setdefault(space.keys[i].key, {})[side] = (
                "slower" if ev.feasible or ev.unproven else ev.constraint)
            if _faster(ev, moved):
                moved = ev
        if moved is not best:
            best, neighbours = moved, {}
            continue
        if all(s <= k.step + 1e-12 for s, k in zip(steps, space.keys, strict=True)):
            break
        steps = [max(s / 2.0, k.step) for s, k in zip(steps, space.keys, strict=True)]
    return best, {k: neighbours[k] for k in space.names if k in neighbours}
