"""Headings of an envelope that are mirror images of one another (see ``envelope_search``).

The robot's symmetries (:mod:`planner.model.symmetry`) that also keep the pattern's leg
phases make the walk at one heading the mirror image of the walk at another, start and
stop included: such headings form a class, searched once at its first heading. An
optimum is carried to another heading as a candidate there, planned and checked there
with a full export like any other.
"""

from __future__ import annotations

from pathlib import Path

from firmware_export.tuning.candidate import Evaluation, Evaluator
from firmware_export.tuning.envelope_template import START_STRIDES_MM, template
from firmware_export.tuning.search import at_bounds
from firmware_export.tuning.space import TuneSpace, tune_space
from firmware_export.tuning.tuner import TuneResult, TuneSettings
from gaits.infra.disk_cache import DiskCache
from gaits.infra.parallel import parallel_map
from gaits.infra.yaml_source import YamlDocument
from gaits.patterns import built_in
from gaits.spec import GaitSpec, build_gait_spec
from planner.model.robot import Robot
from planner.model.symmetry import heading_orbit, mirror_symmetries

__all__ = ["pattern_mirrors", "heading_classes", "image_candidate", "prove_images"]


def pattern_mirrors(robot: Robot, pattern: str) -> tuple[str, ...]:
    """The robot's mirrors that keep the pattern's phases at its standard and a wider duty."""
    kept = [set(mirror_symmetries(robot, built_in(pattern, duty).phases))
            for duty in (None, built_in(pattern).duty_factor + 0.1)]
    return tuple(m for m in mirror_symmetries(robot) if all(m in k for k in kept))


def heading_classes(count: int, step: float, mirrors: tuple[str, ...]) -> list[int]:
    """Per heading index, the first heading of its mirror class (itself if first)."""
    of = list(range(count))
    for k in range(count):
        orbit = [round(h / step) % count for h in heading_orbit(k * step, mirrors)
                 if abs(h / step - round(h / step)) < 1e-9]
        of[k] = min(orbit)
    return of


def image_candidate(path: Path, robot: Robot, pattern: str, heading: float, source: TuneResult,
              settings: TuneSettings) -> tuple[GaitSpec, TuneSpace, tuple[float, ...]] | str:
    """``source``'s optimum as a candidate at ``heading`` (a mirror image of its own).

    Its template spec and space there and its values on their grids, or why it is none.
    """
    why = ""
    for stride in START_STRIDES_MM:
        doc = YamlDocument(template(path, robot, pattern, heading, stride), None, {})
        spec = build_gait_spec(doc)
        space = tune_space(doc, spec, robot, settings.vary)
        x = space.snap(source.best.values)
        if all(k.low <= v <= k.high for k, v in zip(space.keys, x, strict=True)):
            return spec, space, x
        why = "the mirrored optimum is outside this heading's bounds"
    return why


def prove_images(found: dict[int, TuneResult], members: list[int],
                    tries: list[tuple[GaitSpec, TuneSpace, tuple[float, ...]] | str],
                    settings: TuneSettings) -> dict[int, TuneResult | str]:
    """Each member's mirrored optimum planned and checked (on every core).

    A proven one is a :class:`TuneResult` whose ``generations`` is -1 (not searched) and
    which says of each key only what its bounds say (nothing was probed beside it).
    """
    cache = DiskCache() if settings.cache else None
    todo = [(k, t) for k, t in zip(members, tries, strict=True) if not isinstance(t, str)]

    def plan(i: int) -> Evaluation:           # by index: the workers inherit ``todo``
        k, (_, space, x) = todo[i]
        return Evaluator(space, None, settings.target, found[k].min_margin_mm, cache,
                         found[k].start.rung)(x)

    out: dict[int, TuneResult | str] = {k: t for k, t in zip(members, tries, strict=True)
                                        if isinstance(t, str)}
    evs = parallel_map(plan, list(range(len(todo))), settings.jobs)
    for (k, (spec, space, x)), ev in zip(todo, evs, strict=True):
        source = found[k]
        out[k] = f"{ev.constraint}: {ev.detail}" if not ev.feasible else TuneResult(
            spec, space, ev, ev, (ev,), at_bounds(space, x), -1, 1, source.seed,
            source.min_margin_mm, source.target)
    return out
