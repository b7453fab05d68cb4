"""``hexaplan bench library`` and ``bench scale``: motion libraries as they grow.

``library``: the example library planned and exported with no pairs, each third of its 72
pairs and all of them (one process, then every core). ``scale``: generated libraries of
``k`` times the example's nine walking moves, each move with a transition to the next
(rings), planned and exported for ``k = 1`` and ``10``: the time per segment stays flat
when the cost is linear in segments.
"""

from __future__ import annotations

import math
import tempfile
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

from firmware_export.bench.common import EXAMPLES, FULL, Size, best_time, example_text, load
from gaits.infra.errors import HexaplanError

__all__ = ["bench_library", "bench_scale", "generated_library"]

#: Walking moves of the example library (the unit the scale benchmark multiplies).
EXAMPLE_WALKING_MOVES = 9


def _cost(plan_of: Callable[[int | None], Any], jobs: int | None
          ) -> tuple[float, float, int, int, tuple[float, float]]:
    """(plan s, export s, segments, frames, the plan's toppra s) of one plan and export.

    toppra's time is counted in this process (all of it when ``jobs`` is 1): everything
    it did, and its parameterisations alone.
    """
    from firmware_export.library_export import export_library
    from planner.timing.path_profile import toppra_seconds

    t0, in0, par0 = time.perf_counter(), toppra_seconds(), toppra_seconds(True)
    plan = plan_of(jobs)
    t1, in1, par1 = time.perf_counter(), toppra_seconds(), toppra_seconds(True)
    export = export_library(plan, ("ssc32",), jobs=jobs)
    t2 = time.perf_counter()
    return (t1 - t0, t2 - t1, len(export.plan.segments), export.table.frames,
            (in1 - in0, par1 - par0))


def bench_library(lines: list[str], size: Size = FULL) -> None:
    """Plan and export of the example library: the cost of its transitions adds up.

    The library is planned and exported in one process with no pairs (the moves alone),
    with each third of its 72 pairs (every third pair from the first, second and third),
    and with all of them: when the cost grows linearly with the number of segments, the
    three thirds' costs beyond the moves add up to the whole library's. All pairs again
    on every core give the speed-up. The tripod's single plan, measured in the same run,
    is the baseline.
    """
    from gaits.infra.parallel import default_jobs
    from gaits.library.library_file import load_library
    from planner.library.library_paths import library_paths
    from planner.library.library_plan import time_library
    from planner.plan import plan_walk

    path = EXAMPLES / "library" / "moves.yaml"
    lib = load_library(path)
    if size.smoke:                  # the same runs on three moves and their pairs
        keep = tuple(lib.moves)[:3]
        lib = replace(lib, moves={m: lib.moves[m] for m in keep}, sequences={},
                      pairs=tuple(p for p in lib.pairs if set(p) <= set(keep)),
                      commands={m: c for m, c in lib.commands.items() if m in keep})
    moves = tuple(lib.moves)
    every = tuple((a, b) for a in moves for b in moves if a != b)
    t_walk, _ = best_time(lambda: plan_walk(load(EXAMPLES / "gaits" / "tripod.yaml")),
                          size.n(3, 1))
    lines.append(f"library, {path.name} ({len(moves)} walking moves; baseline: the tripod's "
                 f"plan {t_walk * 1000:.0f} ms):")

    def plan_of(pairs: tuple[tuple[str, str], ...]) -> Callable[[int | None], Any]:
        return lambda jobs: time_library(library_paths(replace(lib, pairs=pairs), jobs=jobs),
                                         jobs=jobs)

    runs = [("example", lib.pairs, 1), ("example, cores", lib.pairs, None),
            ("moves only", (), 1)] + [(f"third {k + 1}", every[k::3], 1) for k in range(3)] + [
        ("all pairs", every, 1), ("all, cores", every, None)]
    got: dict[str, tuple[float, float, int]] = {}
    toppra: dict[str, tuple[float, float]] = {}
    for label, pairs, jobs in runs:
        plan_s, export_s, segs, frames, toppra[label] = _cost(plan_of(pairs), jobs)
        got[label] = (plan_s, export_s, segs)
        lines.append(f"  {label:10s} {len(pairs):3d} pairs, {segs:3d} segments, {frames:5d} "
                     f"frames: plan {plan_s:6.2f} s, export {export_s:6.2f} s, "
                     f"{(plan_s + export_s) / segs * 1000:6.1f} ms a segment "
                     f"({(plan_s + export_s) / segs / t_walk:4.2f}x the tripod plan)")
    base = got["moves only"]
    for i, what in ((0, "plan"), (1, "export")):
        parts = sum(got[f"third {k + 1}"][i] - base[i] for k in range(3))
        whole = got["all pairs"][i] - base[i]
        lines.append(f"  {what} of the {len(every)} transitions: {whole:6.2f} s for all at once, "
                     f"{parts:6.2f} s as three thirds: {whole / max(parts, 1e-9):4.2f}x (1.00: "
                 "linear)")
    for label in ("example", "all pairs"):
        plan_s, _, segs = got[label]
        toppra_s, solves_s = toppra[label]
        cores_s = got["example, cores" if label == "example" else "all, cores"][0]
        lines.append(f"  {label}: plan {plan_s:5.2f} s in one process against toppra's own "
                     f"{toppra_s:5.2f} s on its {segs} segments ({plan_s / toppra_s:4.2f}x; "
                     f"target 3x), {solves_s:5.2f} s of it the parameterisations "
                     f"({plan_s / solves_s:4.2f}x them); on {default_jobs()} processes "
                     f"{cores_s:5.2f} s ({cores_s / toppra_s:4.2f}x, {cores_s / solves_s:4.2f}x)")
    bench_replan(lines, size)
    one, cores = got["all pairs"], got["all, cores"]
    lines.append(f"  all pairs on every core ({default_jobs()} processes): plan "
                 f"{one[0] / cores[0]:4.2f}x, export {one[1] / cores[1]:4.2f}x as fast as in "
                 "one process (the same bytes: tests/test_library.py)")


def bench_replan(lines: list[str], size: Size = FULL) -> None:
    """Re-planning the example library after one edit, with the cache, against a cold plan.

    In one process: a cold plan into an empty cache folder, then slow_forward's cycle
    time edited (1.6 s to 1.7 s) and planned again with that cache, and the edited file
    planned without one; the re-plan's wall time over the cold plan's (target: 0.3x) and
    whether its segments are the cold plan's to the bit.
    """
    import tempfile

    from gaits.infra.disk_cache import DiskCache, content_digest
    from gaits.library.library_file import load_library
    from planner.library.library_paths import library_paths
    from planner.library.library_plan import time_library

    def plan(path: Path, cache: DiskCache | None) -> tuple[float, str]:
        t0 = time.perf_counter()
        lib = load_library(path)
        p = time_library(library_paths(lib, cache=cache), cache=cache)
        took = time.perf_counter() - t0
        return took, content_digest([(n, s.angles_rad, s.next) for n, s in p.segments.items()])

    source = EXAMPLES / "library" / "moves.yaml"
    with tempfile.TemporaryDirectory() as tmp:
        edited = Path(tmp) / "moves.yaml"
        text = example_text(source)
        if size.smoke:                 # slow_forward and its two transitions alone
            text = _smoke_library(text)
        if "cycle: {time_s: 1.6}" not in text:
            raise HexaplanError(f"{source}: no slow_forward cycle of 1.6 s to edit")
        edited.write_text(text.replace("cycle: {time_s: 1.6}", "cycle: {time_s: 1.7}"))
        cache = DiskCache(Path(tmp) / "cache")
        original = Path(tmp) / "original.yaml"
        original.write_text(text)
        cold_s, _ = plan(original, cache)
        again = DiskCache(Path(tmp) / "cache")
        warm_s, warm = plan(edited, again)
        fresh_s, fresh = plan(edited, None)
    lines.append(f"  re-plan after one move's edit (slow_forward cycle 1.6 -> 1.7 s), cached: "
                 f"{warm_s:5.2f} s against the cold plan's {cold_s:5.2f} s "
                 f"({warm_s / cold_s:4.2f}x; target 0.3x), {again.hits} of "
                 f"{again.hits + again.misses} results from the cache; the edited file cold "
                 f"{fresh_s:5.2f} s; {'the same' if warm == fresh else 'NOT the same'} "
                 "segments, to the bit")


def _smoke_library(text: str) -> str:
    """The example library's text with forward and slow_forward alone (and their pairs)."""
    import yaml

    data = yaml.safe_load(text)
    data["moves"] = {m: data["moves"][m] for m in ("forward", "slow_forward")}
    data["transitions"]["pairs"] = [["forward", "slow_forward"], ["slow_forward", "forward"]]
    data.pop("sequences", None)
    data["moves"]["slow_forward"]["cycle"] = "CYCLE"
    return yaml.safe_dump(data, sort_keys=False).replace("cycle: CYCLE",
                                                         "cycle: {time_s: 1.6}")


def generated_library(moves: int, robot_path: Path, ring: int | None = None) -> str:
    """YAML text of a library of ``moves`` tripod walks in rings of transitions.

    ``ring=None``: one ring; move ``i`` walks in the direction ``360 i / moves`` degrees with
    a stride of 30-50 mm (cycling through three lengths), turning by up to 6 degrees a
    cycle: the example's range of walks (forward, backward, crab, turn and their mixtures),
    spread evenly, so a larger library holds the same kinds of move more densely and its
    transitions join closer walks. ``ring=r``: ``moves / r`` copies of the ``r``-move ring
    (copy ``c`` strides ``0.5 c`` mm longer, so no two moves are the same), each move with a
    transition to the next in its copy: the same segments, ``moves / r`` times over.

    Raises:
        ValueError: ``moves`` is not a whole number of rings.
    """
    size = ring or moves
    if moves % size:
        raise ValueError(f"{moves} moves are not a whole number of {size}-move rings")
    rows, pairs = [], []
    for i in range(moves):
        copy, j = divmod(i, size)
        heading = 2.0 * math.pi * j / size
        stride = 30.0 + 10.0 * (j % 3) + 0.5 * copy
        rows.append(f"  walk{i:03d}: {{body: {{stride: {{x_mm: {stride * math.cos(heading):.2f}, "
                    f"y_mm: {0.6 * stride * math.sin(heading):.2f}, "
                    f"yaw_deg: {6.0 * math.sin(3.0 * heading):.2f}}}}}}}")
        pairs.append(f"    - [walk{i:03d}, walk{copy * size + (j + 1) % size:03d}]")
    return (f"name: generated-{moves}\nrobot: {robot_path}\n"
            "defaults:\n  pattern: {type: tripod}\n  body: {height_mm: 90.0}\n"
            "  cycle: {time_s: fastest}\n  swing: {step_height_mm: 30.0, profile: smooth}\n"
            "  require_static_stability: true\n"
            "stand: {}\nrest: {height_mm: 55.0}\nmoves:\n" + "\n".join(rows) +
            "\ntransitions:\n  pairs:\n" + "\n".join(pairs) + "\n  blend_cycles: 1.0\n"
            "  max_blend_cycles: 3.0\n")


def bench_scale(lines: list[str], size: Size = FULL) -> None:
    """Generated libraries of ``k`` times the example's walking moves, in one process.

    For ``k = 1`` and ``k = factor``: plan and export time, segments, the time per segment
    and the whole time against the ``k = 1`` library's (``k``: linear in the moves; the
    four pose segments are shared, so segments grow a little slower than moves). The
    larger library is generated twice: as copies of the ``k = 1`` ring (the same kinds of
    segment ``k`` times over: the pure growth figure) and as one ring of walks spread more
    densely (closer walks, shorter transitions: the figure with the mix changed). The
    copies are also run on every core. The baseline is the ``k = 1`` library.
    """
    from gaits.infra.parallel import default_jobs
    from gaits.library.library_file import load_library
    from planner.library.library_paths import library_paths
    from planner.library.library_plan import time_library

    robot = (EXAMPLES / "robots" / "paper-hexapod.yaml").resolve()
    factor = size.n(10, 2)
    n = size.n(EXAMPLE_WALKING_MOVES, 3)
    lines.append(f"library scale, generated: k x {n} tripod walks, each with a transition to "
                 "the next (baseline: k = 1):")
    base = None
    with tempfile.TemporaryDirectory() as tmp:
        runs = [(1, n, 1, "one ring"), (factor, n, 1, f"{factor} copies of the ring"),
                (factor, None, 1, "one ring, spread densely"),
                (factor, n, None, f"{factor} copies of the ring")]
        for i, (k, ring, jobs, what) in enumerate(runs):
            path = Path(tmp) / f"generated-{i}.yaml"
            path.write_text(generated_library(k * n, robot, ring))
            lib = load_library(path)

            def plan_of(j: int | None, lib: Any = lib) -> Any:
                return time_library(library_paths(lib, jobs=j), jobs=j)

            plan_s, export_s, segs, frames, _ = _cost(plan_of, jobs)
            total = plan_s + export_s
            base = base or (total, total / segs)
            where = "one process" if jobs == 1 else f"{default_jobs()} processes"
            lines.append(f"  k = {k:2d}, {what}, {where}: {len(lib.moves)} moves, "
                         f"{len(lib.pairs)} transitions, {segs} segments, {frames} frames")
            lines.append(f"      plan {plan_s:6.1f} s, export {export_s:6.1f} s: "
                         f"{total / segs * 1000:5.1f} ms a segment "
                         f"({total / segs / base[1]:4.2f}x), in all {total / base[0]:5.2f}x "
                         f"the k = 1 library for {k}x its moves ({k:.2f}x: linear)")
