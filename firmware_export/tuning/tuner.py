"""``tune``: a gait spec's fastest variant within the bounds its user allows.

The spec is read and checked as ``plan`` reads it; its ``tune:`` section (or the
caller's ``vary``) says which keys vary and how far (:mod:`firmware_export.tuning.space`).
The spec itself, with a fastest cycle, is the search's start and must pass every check
(:mod:`firmware_export.tuning.candidate`); the search is
:mod:`firmware_export.tuning.search`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from firmware_export.tuning.candidate import Evaluation, Evaluator
from firmware_export.tuning.search import BudgetError, least_budget, search
from firmware_export.tuning.space import TuneSpace, tune_section, tune_space
from gaits.infra.disk_cache import DiskCache
from gaits.infra.errors import HexaplanError, SpecError, option
from gaits.infra.progress import counter
from gaits.infra.yaml_source import YamlDocument, read_yaml
from gaits.spec import GaitSpec, build_gait_spec, errors_name
from gaits.trajectory import foot_trajectory
from gaits.tune_section import MAX_BUDGET, TuneModel
from planner.model.robot import Robot
from planner.walk import geometry, spec_robot

__all__ = ["TuneSettings", "TuneResult", "tune", "tune_document", "DEFAULT_BUDGET",
           "DEFAULT_MIN_MARGIN_MM", "InfeasibleStartError"]

#: Candidate plans a tune evaluates unless told otherwise.
DEFAULT_BUDGET = 200
#: The stability margin a candidate keeps by default (or the spec's own, if smaller) [mm].
DEFAULT_MIN_MARGIN_MM = 20.0


class InfeasibleStartError(HexaplanError):
    """The spec itself (the search's start) does not pass every check."""


@dataclass(frozen=True)
class TuneSettings:
    """The caller's choices; None takes the spec's ``tune:`` section, then the default.

    Attributes:
        target: the controller whose rounding every candidate must keep the limits on.
        vary: {key: (low, high) or None for the default bounds}: replaces ``tune.vary``.
        min_margin_mm: least stability margin of a candidate [mm].
        budget: most candidate plans.
        seed: the optimiser's seed.
        jobs: worker processes (the result is the same for any number).
        cache: keep and reuse candidates' results in the planning cache.
        skip_slower: export only candidates whose planned speed beats the best so far
            (the envelope's searches; see :mod:`firmware_export.tuning.search`).
    """

    target: str = "pic18"
    vary: Mapping[str, tuple[float, float] | None] | None = None
    min_margin_mm: float | None = None
    budget: int | None = None
    seed: int | None = None
    jobs: int | None = None
    cache: bool = True
    skip_slower: bool = False


@dataclass(frozen=True)
class TuneResult:
    """A finished tune.

    Attributes:
        spec: the spec tuned; space: what varied; start: the spec's own candidate;
        best: the fastest passing candidate; evaluations: every candidate, in order;
        neighbours: per key, what a step up or down from ``best`` met;
        generations: the optimiser's generations; budget, seed, min_margin_mm, target:
        the settings used.
    """

    spec: GaitSpec
    space: TuneSpace
    start: Evaluation
    best: Evaluation
    evaluations: tuple[Evaluation, ...]
    neighbours: dict[str, dict[str, str]]
    generations: int
    budget: int
    seed: int
    min_margin_mm: float
    target: str
    notes: tuple[str, ...] = field(default=())

    @property
    def unit(self) -> str:
        """The speed's unit."""
        return "deg/s" if self.space.turn else "mm/s"

    @property
    def speedup(self) -> float:
        """The tuned speed over the start's."""
        return float((self.best.speed or 0.0) / (self.start.speed or 1.0))

    @property
    def binding(self) -> str:
        """What binds at the optimum: its servo limit, and any key held at its bound."""
        held = [k for k, sides in self.neighbours.items() if "its bound" in sides.values()]
        if not held:
            return self.best.constraint
        return f"{self.best.constraint}, with {', '.join(held)} at its bound"

    def best_values(self) -> dict[str, float]:
        """The tuned keys' values."""
        return dict(zip(self.space.names, self.best.values, strict=True))


def tune(spec_path: str | Path, settings: TuneSettings = TuneSettings(),
         progress: Callable[[str], None] | None = None) -> TuneResult:
    """Tune the gait spec at ``spec_path`` (errors name the file, line and key)."""
    doc = read_yaml(Path(spec_path))
    return tune_document(doc, settings, progress)


def tune_document(doc: YamlDocument, settings: TuneSettings = TuneSettings(),
                  progress: Callable[[str], None] | None = None,
                  extra_starts: Sequence[Sequence[float]] = ()) -> TuneResult:
    """Tune a parsed gait spec (see :func:`tune`); ``extra_starts`` seed the population."""
    spec = build_gait_spec(doc)
    robot = spec_robot(spec)
    with errors_name(spec):
        return _tune(doc, spec, robot, settings, progress, extra_starts)


def _tune(doc: YamlDocument, spec: GaitSpec, robot: Robot, settings: TuneSettings,
          progress: Callable[[str], None] | None,
          extra_starts: Sequence[Sequence[float]]) -> TuneResult:
    report = progress or (lambda _msg: None)
    section = tune_section(doc)
    space = tune_space(doc, spec, robot, settings.vary)
    budget = _budget(doc, section, settings, len(space.keys))
    seed = settings.seed if settings.seed is not None else section.seed
    start_x = space.snap(space.start)
    own_margin = _start_margin(space, spec, start_x)
    min_margin = settings.min_margin_mm if settings.min_margin_mm is not None else (
        section.min_margin_mm if section.min_margin_mm is not None else
        min(DEFAULT_MIN_MARGIN_MM, own_margin))
    cache = DiskCache() if settings.cache else None
    evaluator = Evaluator(space, spec.source, settings.target, min_margin, cache)
    report(f"tune: planning the start ({', '.join(space.names)} = "
           f"{', '.join(f'{v:g}' for v in start_x)})")
    start = evaluator(start_x)
    if not start.feasible:
        raise InfeasibleStartError(
            f"tune: the spec as given (with a fastest cycle) fails {start.constraint}: "
            f"{start.detail}; expected a spec that passes every check (the search starts "
            "from it)")
    tick = counter(progress, "tune: candidate plans (the start too)", budget)
    tick()                                       # the start, planned above
    found = search(space, start, evaluator.hinted(start.rung), budget, seed, settings.jobs,
                   tick, extra_starts, settings.skip_slower)
    report(f"tune: {len(found.evaluations)} candidate plans of a budget of {budget}")
    best = proven_best(evaluator, found.best, found.evaluations)
    return TuneResult(spec, space, start, best, found.evaluations, found.neighbours,
                      found.generations, budget, seed, min_margin, settings.target)


def proven_best(walk: Evaluator, best: Evaluation, evaluations: Sequence[Evaluation]
                ) -> Evaluation:
    """``best`` as ``walk`` (an evaluator that walks the ladder) exports it.

    The search's exports gallop down the acceleration-share ladder from a hint
    (:mod:`firmware_export.share_ladder`); the walk that ``export`` takes rounds at the
    same rung or a higher one, so the proof is as fast or faster. Should it fail, the
    next fastest passing candidates are proven in turn (the start, walked, passes). An
    evaluation that walked the ladder already is its own proof.
    """
    tried: set[tuple[float, ...]] = set()
    ranked = sorted((e for e in (best, *evaluations) if e.feasible),
                    key=lambda e: -(e.speed or 0.0))
    for ev in ranked:
        if ev.values in tried:
            continue
        tried.add(ev.values)
        proof = walk(ev.values) if ev.galloped else ev
        if proof.feasible:
            return proof
    return best


def _budget(doc: YamlDocument, section: TuneModel, settings: TuneSettings, keys: int) -> int:
    least = least_budget(keys)
    if settings.budget is not None:
        if not least <= settings.budget <= MAX_BUDGET:
            raise BudgetError(settings.budget, least, keys, option("budget"))
        return settings.budget
    if section.budget is not None:
        if section.budget < least:
            raise SpecError(doc.locate(("tune", "budget")), "tune.budget", section.budget,
                            f"at least {least} candidate plans for {keys} varied keys")
        return section.budget
    return max(DEFAULT_BUDGET, least)


def _start_margin(space: TuneSpace, spec: GaitSpec, start_x: tuple[float, ...]) -> float:
    """The start's least stability margin [mm] (its feet only: cheap, before any IK)."""
    start_spec = build_gait_spec(YamlDocument(space.variant(start_x), spec.source, {}))
    try:
        feet = foot_trajectory(geometry(start_spec, space.robot), start_spec.samples_per_cycle,
                               start_spec.require_static_stability, spec.name)
    except HexaplanError as err:
        raise InfeasibleStartError(f"tune: the spec as given fails static stability: "
                                   f"{Exception.__str__(err)}; "
                                   "expected a spec that passes every check (the search "
                                   "starts from it)") from None
    return float(feet.min_margin_mm)


def result_summary(result: TuneResult) -> dict[str, Any]:
    """``tune.json``: settings, start, best, what binds, and every candidate."""
    names = result.space.names
    return {
        "format_version": 1,
        "spec": result.spec.name,
        "robot": result.space.robot.name,
        "target": result.target,
        "speed_unit": result.unit,
        "min_stability_margin_mm": round(result.min_margin_mm, 6),
        "budget": result.budget, "seed": result.seed, "generations": result.generations,
        "evaluated": len(result.evaluations),
        "passed": sum(e.feasible for e in result.evaluations),
        "keys": [{"key": k.key, "low": k.low, "high": k.high, "start": k.start}
                 for k in result.space.keys],
        "start": result.start.record(names),
        "best": result.best.record(names),
        "speedup": round(result.speedup, 6),
        "binding": result.binding,
        "a_step_beyond": result.neighbours,
        "evaluations": [e.record(names) for e in result.evaluations],
    }
