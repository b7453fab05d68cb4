"""``hexaplan bench tune``: what a tune's candidates and an envelope cost against an export.

The envelope is the paper robot's tripod at every 15 deg (180 deg and budget 91 in a smoke
run), computed cold (a fresh planning cache, every core), with each heading's speed
against the bundled envelope's (``examples/envelopes/paper-hexapod-tripod.json``).
"""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Any

from firmware_export.bench.common import FULL, Size, best_time, cold_cache, examples_dir

__all__ = ["bench_tune"]

#: Distinct candidates timed (stride mm, step height mm) around the tripod's own values.
CANDIDATES = tuple((60.0 + 10.0 * i, 30.0 - (i % 3) * 2.0) for i in range(8))


def bench_tune(lines: list[str], size: Size = FULL) -> None:
    """Candidates one at a time, in two processes and from the cache, against ``export``."""
    from firmware_export.export import export_walk
    from firmware_export.tuning.candidate import Evaluator
    from firmware_export.tuning.space import tune_space
    from gaits.infra.disk_cache import DiskCache
    from gaits.infra.parallel import parallel_map
    from gaits.infra.yaml_source import read_yaml
    from gaits.spec import build_gait_spec
    from planner.plan import plan_walk
    from planner.walk import load_walk, spec_robot

    path = examples_dir() / "gaits" / "tripod.yaml"
    doc = read_yaml(path)
    spec = build_gait_spec(doc)
    robot = spec_robot(spec)
    space = tune_space(doc, spec, robot, {"stride_mm": None, "step_height_mm": None})
    base, _ = best_time(lambda: export_walk(plan_walk(load_walk(path)), ("pic18",)),
                        size.n(3, 1))
    plain = Evaluator(space, spec.source, "pic18", 20.0, None)
    points = [space.snap(p) for p in CANDIDATES[:size.n(len(CANDIDATES), 2)]]
    one, evs = best_time(lambda: [plain(p) for p in points], 1)
    two, _ = best_time(lambda: parallel_map(plain, points, 2), 1)
    with tempfile.TemporaryDirectory() as tmp:
        cached = Evaluator(space, spec.source, "pic18", 20.0, DiskCache(Path(tmp)))
        for p in points:
            cached(p)
        hit, _ = best_time(lambda: [cached(p) for p in points], size.n(3, 1))
    n = len(points)
    passed = sum(e.feasible for e in evs)
    lines.append(f"tune: plan + export of the tripod (baseline): {base * 1e3:.0f} ms")
    lines.append(f"tune: a candidate (plan, export rounding, every check; {passed} of {n} "
                 f"passed): {one / n * 1e3:.0f} ms, {one / n / base:.2f}x the baseline")
    lines.append(f"tune: {n} candidates in 2 processes: {two:.2f} s, {two / one:.2f}x one "
                 "process")
    lines.append(f"tune: a candidate from the planning cache: {hit / n * 1e3:.2f} ms, "
                 f"{hit / one:.4f}x planning it")
    _envelope(lines, size, base)


def _envelope(lines: list[str], size: Size, base: float) -> None:
    """The 15-deg envelope cold, its time against one export, its speeds against the bundled."""
    import json
    import time

    from firmware_export.tuning.envelope_search import EnvelopeSettings, envelope
    from firmware_export.tuning.tuner import DEFAULT_MIN_MARGIN_MM, TuneSettings

    robot = examples_dir() / "robots" / "paper-hexapod.yaml"
    step = 180.0 if size.smoke else 15.0
    settings = EnvelopeSettings("tripod", step, TuneSettings(
        min_margin_mm=DEFAULT_MIN_MARGIN_MM, budget=91 if size.smoke else None))
    with tempfile.TemporaryDirectory() as tmp, cold_cache(Path(tmp)):
        t0 = time.perf_counter()
        env = envelope(robot, settings)
        took = time.perf_counter() - t0
    bundled = json.loads((examples_dir() / "envelopes" / "paper-hexapod-tripod.json")
                         .read_text())
    theirs = {h["heading_deg"]: h["speed"] for h in bundled["headings"]}
    today = _bundled_today(robot, bundled, env.headings)
    ratios = [(e.speed or 0.0) / theirs[e.heading_deg] for e in env.headings
              if e.heading_deg in theirs]
    worst = min(range(len(ratios)), key=lambda i: ratios[i])
    turn = (env.turn.speed or 0.0) / bundled["turn"]["speed"] if env.turn else 0.0
    lines.append(f"tune: the paper robot's {step:g}-deg envelope, cold: {took:.1f} s "
                 f"({took / 60:.2f} min; goal 4 min for 15 deg), {took / base:.0f}x the "
                 f"baseline; {env.search.get('mirrored_headings', 0):g} of "
                 f"{len(env.headings)} headings from a mirror image")
    lines.append(f"tune: its speeds over the bundled envelope's: worst "
                 f"{ratios[worst]:.3f} at {env.headings[worst].heading_deg:g} deg, "
                 f"{sum(r >= 0.98 for r in ratios)} of {len(ratios)} headings within 2 % or "
                 f"faster; turning {turn:.3f}")
    fails = [h for h, v in today.items() if v is None]
    again = [(e.speed or 0.0) / v for e in env.headings
             if e.heading_deg is not None and (v := today.get(e.heading_deg)) is not None]
    lines.append(f"tune: the bundled optima exported today: {len(fails)} of {len(today)} "
                 f"fail ({', '.join(f'{h:g}' for h in fails) or 'none'} deg); over the "
                 f"others' speeds today: worst {min(again, default=0.0):.3f}")


def _bundled_today(robot: Path, bundled: dict[str, Any], headings: tuple[Any, ...]
                   ) -> dict[float, float | None]:
    """Each heading's bundled optimum planned and exported by today's code, on every core.

    None where it fails a check: what the bundled figures are worth now.
    """
    from firmware_export.tuning.candidate import Evaluator
    from firmware_export.tuning.envelope_template import template
    from firmware_export.tuning.space import tune_space
    from gaits.infra.parallel import parallel_map
    from gaits.infra.yaml_source import YamlDocument
    from gaits.spec import build_gait_spec
    from planner.model.robot import load_robot

    model = load_robot(robot)
    rows = [h for h in bundled["headings"] if h["heading_deg"] in
            {e.heading_deg for e in headings}]

    def one(h: dict[str, Any]) -> float | None:
        doc = YamlDocument(template(robot.resolve(), model, bundled["pattern"],
                                    h["heading_deg"], 60.0), None, {})
        space = tune_space(doc, build_gait_spec(doc), model, None)
        x = space.snap(tuple(h["values"][k.key] for k in space.keys))
        return Evaluator(space, None, bundled["target"], bundled["min_stability_margin_mm"],
                         None)(x).speed

    return dict(zip((h["heading_deg"] for h in rows), parallel_map(one, rows), strict=True))
