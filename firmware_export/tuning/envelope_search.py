"""``envelope``: the highest speed a robot sustains at each heading, and turning on the spot.

For each heading (every ``heading_step_deg`` from forward, counter-clockwise) the robot's
template walk of the pattern (its standing height and feet, a 30 mm step, a fastest
cycle, static stability required, 4 cycles) is tuned as ``tune`` tunes a spec, with the
same keys, default bounds and seed; likewise a turn on the spot. Each search starts from a
60 mm stride (12 deg for the turn), or 30 or 15 mm when that does not pass. A heading's
first population also holds every earlier heading's optimum (the keys mean the same at
every heading), and it has the budget (:data:`DEFAULT_HEADING_BUDGET` unless told); the
first heading and the turn, with no optimum to start from, have twice that (forward then
searches as ``tune`` does by default). Then a repair pass: each heading plans its two
neighbours' and its mirror heading's optima, and a faster one is refined there by the
pattern search (:data:`REPAIR_BUDGET` plans), at most :data:`REPAIR_ROUNDS` times over. A
heading where no start passes gets no speed, and why.

Two things make it faster, neither taking an entry without its full export:

- a candidate is exported only when its planned speed can beat the one it competes with
  (a trial its member, a probe the best so far), and an export stops when its re-plan
  can no longer (the export only lengthens a cycle; :mod:`firmware_export.tuning.search`):
  each search takes the steps it would take with every candidate exported;
- headings that a symmetry of the robot maps onto one another *with the pattern's leg
  phases* (:mod:`firmware_export.tuning.envelope_images`; a tripod's front-back mirror:
  15 and 165 deg) are searched once, at the first of them: every other heading of the
  class plans and checks that optimum itself; one where it fails is searched, one where
  it comes out more than :data:`MIRROR_SHORTFALL` slower is refined.

A symmetry that does not keep the phases (a tripod's left-right mirror) is not used: the
walk it gives is not the walk at the other heading (it starts with the other group), and
refining its optimum there instead of searching was measured to lose up to 5 % at some
headings.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

from firmware_export.tuning.candidate import Evaluation, Evaluator
from firmware_export.tuning.envelope_images import (
    heading_classes,
    image_candidate,
    pattern_mirrors,
    prove_images,
)
from firmware_export.tuning.envelope_template import (
    START_STRIDES_MM,
    START_TURN_DEG,
    template,
)
from firmware_export.tuning.search import BudgetError, least_budget, refine
from firmware_export.tuning.tuner import (
    DEFAULT_MIN_MARGIN_MM,
    InfeasibleStartError,
    TuneResult,
    TuneSettings,
    proven_best,
    tune_document,
)
from gaits.infra.disk_cache import DiskCache
from gaits.infra.errors import HexaplanError, option
from gaits.infra.parallel import parallel_map
from gaits.infra.yaml_source import YamlDocument
from gaits.patterns import BUILT_IN
from gaits.tune_section import TUNE_KEYS
from planner.model.robot import Robot, load_robot
from planner.speed_envelope import Envelope, EnvelopeEntry, robot_digest

__all__ = ["envelope", "EnvelopeSettings", "template", "MAX_ENVELOPE_PLANS", "Envelope"]

#: Candidate plans per heading unless told otherwise (each search's first population also
#: holds every earlier heading's optimum, so it needs fewer than a tune from scratch).
DEFAULT_HEADING_BUDGET = 100
#: Most candidate plans one envelope may take (its searches and repairs together).
MAX_ENVELOPE_PLANS = 40_000
#: Plans of one repair's pattern search, and the most repair passes over the headings.
REPAIR_BUDGET = 30
REPAIR_ROUNDS = 2
#: A mirrored optimum that comes out slower than its class's first heading by more than
#: this share is refined there by the pattern search.
MIRROR_SHORTFALL = 0.02


@dataclass(frozen=True)
class EnvelopeSettings:
    """``pattern`` and ``heading_step_deg`` (a divisor of 360), and the tune settings."""

    pattern: str = "tripod"
    heading_step_deg: float = 15.0
    tune: TuneSettings = TuneSettings(min_margin_mm=DEFAULT_MIN_MARGIN_MM)


def envelope(robot_file: str | Path, settings: EnvelopeSettings = EnvelopeSettings(),
             progress: Callable[[str], None] | None = None) -> Envelope:
    """The speed envelope of the robot in ``robot_file`` (see the module)."""
    path = Path(robot_file).resolve()
    robot = load_robot(path)
    if settings.pattern not in BUILT_IN:
        raise HexaplanError(f"{option('pattern')}: got {settings.pattern!r}; expected one "
                            f"of {', '.join(BUILT_IN)}")
    step = settings.heading_step_deg
    count = round(360.0 / step) if step > 0 else 0
    if not 5.0 <= step <= 180.0 or abs(count * step - 360.0) > 1e-9:
        raise HexaplanError(f"{option('heading_step')}: got {step:g} deg; expected a divisor "
                            "of 360 from 5 to 180 deg")
    budget = settings.tune.budget or DEFAULT_HEADING_BUDGET
    keys = len(TUNE_KEYS) - 1                       # every key but the other stride's
    if budget < least_budget(keys):
        raise BudgetError(budget, least_budget(keys), keys, option("budget"))
    plans = (count + 2) * budget + REPAIR_ROUNDS * count * 3 * (REPAIR_BUDGET + 1)
    if plans > MAX_ENVELOPE_PLANS:
        raise HexaplanError(f"{option('budget')}: {count} headings and the turn at {budget} "
                            f"candidate plans each (twice that for the first and the turn) "
                            f"and their repairs are up to {plans}; expected at most "
                            f"{MAX_ENVELOPE_PLANS} in all")
    tune_settings = replace(settings.tune, budget=budget, skip_slower=True,
                            min_margin_mm=(
        DEFAULT_MIN_MARGIN_MM if settings.tune.min_margin_mm is None
        else settings.tune.min_margin_mm))
    report = progress or (lambda _msg: None)
    found: dict[int, TuneResult] = {}
    why: dict[int, str] = {}
    mirrors = pattern_mirrors(robot, settings.pattern)
    of = heading_classes(count, step, mirrors)
    for k in range(count):
        if of[k] != k:
            continue
        report(f"envelope: heading {k * step:g} deg ({k + 1} of {count})")
        _search_heading(path, robot, settings.pattern, k, step, tune_settings, found, why,
                        progress)
    carry = _Carry(path, robot, settings.pattern, of, step, tune_settings, found, why,
                   report, progress)
    mirrored = carry([k for k in range(count) if of[k] != k])
    first = {k: found[k].best.values for k in found if of[k] == k}
    _repair(found, sorted(first), count, step, tune_settings, report)
    carry([k for k in range(count) if of[k] != k and of[k] in first
           and found[of[k]].best.values != first[of[k]]])
    report("envelope: turning on the spot")
    turn = _search(path, robot, settings.pattern, None, START_TURN_DEG,
                   replace(tune_settings, budget=2 * budget), (), progress)
    headings = sorted(found)
    proven = _proven([found[k] for k in headings] + ([] if isinstance(turn, str) else [turn]),
                     tune_settings)
    found = dict(zip(headings, proven[:len(headings)], strict=True))
    if not isinstance(turn, str):
        turn = proven[-1]
    rows = tuple(_row(found[k], k * step) if k in found else
                 EnvelopeEntry(k * step, None, None, None, f"no start passed: {why[k]}")
                 for k in range(count))
    turn_row = EnvelopeEntry(None, None, None, None, f"no start passed: {turn}") \
        if isinstance(turn, str) else _row(turn, None)
    return Envelope(robot.name, robot_digest(robot), settings.pattern, settings.tune.target,
                    float(tune_settings.min_margin_mm or 0.0), rows, turn_row,
                    {"budget": budget, "heading_step_deg": step,
                     "seed": settings.tune.seed or 0,
                     "mirrored_headings": len(mirrored)})


@dataclass
class _Carry:
    """Carries each class's optimum to the other headings of its class (see the module)."""

    path: Path
    robot: Robot
    pattern: str
    of: list[int]
    step: float
    settings: TuneSettings
    found: dict[int, TuneResult]
    why: dict[int, str]
    report: Callable[[str], None]
    progress: Callable[[str], None] | None

    def __call__(self, members: list[int]) -> set[int]:
        """Prove the class optimum at each of ``members``; the headings it was taken at.

        A member that has an entry keeps it when it is faster; one without, where the
        optimum fails, is searched; one where it is more than :data:`MIRROR_SHORTFALL`
        slower than its class's first heading is refined.
        """
        found, of, step = self.found, self.of, self.step
        members = [k for k in members if of[k] in found]
        tries = [image_candidate(self.path, self.robot, self.pattern, k * step,
                                 found[of[k]], self.settings) for k in members]
        proven = prove_images({k: found[of[k]] for k in members}, members, tries,
                              self.settings)
        taken: set[int] = set()
        for k in members:
            result, old = proven[k], found.get(k)
            if not isinstance(result, TuneResult):
                if old is None:
                    self.report(f"envelope: heading {k * step:g} deg: the mirrored optimum "
                                f"fails ({result}); searching it")
                    _search_heading(self.path, self.robot, self.pattern, k, step,
                                    self.settings, found, self.why, self.progress)
                continue
            speed, source = result.best.speed or 0.0, found[of[k]].best.speed or 0.0
            if old is not None and (old.best.speed or 0.0) >= speed:
                continue
            self.report(f"envelope: heading {k * step:g} deg: the {of[k] * step:g} deg "
                        f"optimum mirrored: {speed:.1f}")
            found[k] = result if speed >= (1.0 - MIRROR_SHORTFALL) * source else \
                _refined(result, self.settings, self.report)
            taken.add(k)
        return taken


def _search_heading(path: Path, robot: Robot, pattern: str, k: int, step: float,
                    settings: TuneSettings, found: dict[int, TuneResult], why: dict[int, str],
                    progress: Callable[[str], None] | None) -> None:
    """Heading ``k``'s own search, seeded by every optimum found so far."""
    seeds = tuple(r.best.values for r in found.values())
    own = settings if seeds else replace(settings, budget=2 * (settings.budget or 0))
    result = _search(path, robot, pattern, k * step, START_STRIDES_MM, own, seeds, progress)
    if isinstance(result, str):
        why[k] = result
    else:
        found[k] = result


def _refined(result: TuneResult, settings: TuneSettings, report: Callable[[str], None]
             ) -> TuneResult:
    """``result`` refined by the pattern search (:data:`REPAIR_BUDGET` plans)."""
    cache = DiskCache() if settings.cache else None
    evaluate = Evaluator(result.space, None, settings.target, result.min_margin_mm, cache,
                         result.start.rung)
    better = refine(result.space, result.best, evaluate, REPAIR_BUDGET, settings.jobs,
                    skip_slower=True)
    report(f"envelope: {result.spec.name}: {result.best.speed:.1f} -> "
           f"{better.best.speed:.1f} refined")
    return replace(result, best=better.best, neighbours=better.neighbours,
                   evaluations=result.evaluations + better.evaluations,
                   generations=max(result.generations, 0))


def _search(path: Path, robot: Robot, pattern: str, heading: float | None,
            strides: tuple[float, ...], settings: TuneSettings,
            seeds: tuple[tuple[float, ...], ...], progress: Callable[[str], None] | None
            ) -> TuneResult | str:
    """One heading's tune from the first start stride that passes (or why none did)."""
    why = ""
    for stride in strides:
        doc = YamlDocument(template(path, robot, pattern, heading, stride), None, {})
        try:
            return tune_document(doc, settings, progress, extra_starts=seeds)
        except InfeasibleStartError as err:
            why = str(err)
    return why


def _repair(found: dict[int, TuneResult], headings: list[int], count: int, step: float,
            settings: TuneSettings, report: Callable[[str], None]) -> None:
    """Each of ``headings`` from its neighbours' and mirror's optima, refined where faster.

    Heading by heading (each sees its neighbours' latest optima), their optima planned
    there at once (on every core), refined from the fastest that beats its own. Only the
    first heading of each mirror class is repaired; the class carries it to the others.
    """
    cache = DiskCache() if settings.cache else None
    for _ in range(REPAIR_ROUNDS):
        changed = False
        for k in headings:
            mine = found[k]
            near = [j for j in dict.fromkeys(((k - 1) % count, (k + 1) % count,
                                              (count - k) % count)) if j != k and j in found]
            evaluate = Evaluator(mine.space, None, settings.target, mine.min_margin_mm, cache,
                                 mine.start.rung)

            def plan(j: int, m: TuneResult = mine, e: Evaluator = evaluate) -> Evaluation:
                return e(m.space.snap(found[j].best.values), m.best.speed)

            evs = parallel_map(plan, near, settings.jobs)
            best: tuple[int, Evaluation] | None = None
            for j, ev in zip(near, evs, strict=True):
                top = best[1].speed if best else mine.best.speed
                if ev.feasible and ev.speed is not None and ev.speed > (top or 0.0) + 1e-9:
                    best = (j, ev)
            if best is None:
                continue
            j, ev = best
            report(f"envelope: {mine.spec.name}: {mine.best.speed:.1f} -> {ev.speed:.1f} "
                   f"from the {j * step:g} deg optimum")
            found[k] = _refined(replace(mine, best=ev), settings, report)
            changed = True
        if not changed:
            return


def _proven(results: list[TuneResult], settings: TuneSettings) -> list[TuneResult]:
    """Each result's optimum as ``export`` exports it (on every core).

    The searches' exports gallop down the acceleration-share ladder from a hint, ``export``
    walks it (:func:`~firmware_export.tuning.tuner.proven_best`).
    """
    cache = DiskCache() if settings.cache else None

    def prove(i: int) -> Evaluation:         # by index: the workers inherit ``results``
        r = results[i]
        walk = Evaluator(r.space, None, settings.target, r.min_margin_mm, cache)
        return proven_best(walk, r.best, r.evaluations)

    bests = parallel_map(prove, list(range(len(results))), settings.jobs)
    return [replace(r, best=b) for r, b in zip(results, bests, strict=True)]


def _row(result: TuneResult, heading: float | None) -> EnvelopeEntry:
    values = result.best_values()
    stride = values.get("stride_deg" if heading is None else "stride_mm")
    return EnvelopeEntry(heading, result.best.speed, stride, result.best.cycle_time_s,
                         result.binding, values)
