"""``hexaplan bench tune``: what a tune's candidate plans cost against a plain export."""

from __future__ import annotations

import tempfile
from pathlib import Path

from firmware_export.bench.common import FULL, Size, best_time, examples_dir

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
