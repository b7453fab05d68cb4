"""``hexaplan bench``: IK and end-to-end planning speed, with ratios to in-run baselines.

Speed is measured here, never in tests. Figures: µs per leg-frame for the geometric IK
(vectorised numpy, the floor), the CasADi IK and, when installed, ikpy; end-to-end plan
time of the tripod example for 1, 10 and 100 cycles against the walk's real-time length;
rounding to steps (``limits`` against ``nearest``) and the export with its re-plans; a motion
library's plan and export per segment as the number of transitions grows.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from planner import casadi_ik, geometric_ik
from planner.kinematics import fk_leg
from planner.robot import Leg, load_robot

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _best(fn: Callable[[], Any], repeat: int) -> tuple[float, Any]:
    best = float("inf")
    out = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def leg_sequence(leg: Leg, n: int = 300) -> np.ndarray:
    """(n, 3) a smooth closed foot loop around the standing foot, leg frame [mm]."""
    s = np.linspace(0.0, 1.0, n, endpoint=False)
    return np.stack([145 + 25 * np.cos(2 * np.pi * s), 35 * np.sin(2 * np.pi * s),
                     -90 + 15 * np.maximum(np.sin(2 * np.pi * s), 0.0)], axis=1)


def random_targets(leg: Leg, n: int = 10_000, seed: int = 0) -> np.ndarray:
    """(n, 3) random reachable targets in the walking workspace of ``leg`` [mm]."""
    rng = np.random.default_rng(seed)
    out = np.empty((0, 3))
    while out.shape[0] < n:
        p = rng.uniform([85, -70, -130], [205, 70, -50], size=(2 * n, 3))
        ok = geometric_ik.candidates(p, leg).within_limits.any(axis=1)
        out = np.vstack([out, p[ok]])
    return out[:n]


def _ikpy_chain(leg: Leg) -> Any:
    import ikpy.chain
    import ikpy.link

    y = np.array([0.0, -1.0, 0.0])
    links = [
        ikpy.link.OriginLink(),
        ikpy.link.URDFLink("coxa", np.zeros(3), np.zeros(3), rotation=np.array([0, 0, 1.0]),
                           bounds=(leg.lower_rad[0], leg.upper_rad[0])),
        ikpy.link.URDFLink("femur", np.array([leg.coxa_mm, 0, 0]), np.zeros(3), rotation=y,
                           bounds=(leg.lower_rad[1], leg.upper_rad[1])),
        ikpy.link.URDFLink("tibia", np.array([leg.femur_mm, 0, 0]),
                           np.array([0, np.pi / 2, 0]), rotation=y,
                           bounds=(leg.lower_rad[2], leg.upper_rad[2])),
        ikpy.link.URDFLink("foot", np.array([leg.tibia_mm, 0, 0]), np.zeros(3),
                           joint_type="fixed"),
    ]
    return ikpy.chain.Chain(links, active_links_mask=[False, True, True, True, False])


def _ikpy_solve(chain: Any, targets: np.ndarray, start: np.ndarray,
                chained: bool) -> np.ndarray:
    out = np.empty((targets.shape[0], 3))
    q = start
    for k in range(targets.shape[0]):
        q = chain.inverse_kinematics(targets[k], initial_position=q)
        out[k] = q[1:4]
        if not chained:
            q = start
    return out


def analytic_one_branch(targets: np.ndarray, leg: Leg) -> np.ndarray:
    """(n, 3) the floor of any IK: one branch in closed form, nothing checked.

    Coxa towards the target, knee up; no limits, no branch choice, no residual. Written
    with numpy's fastest primitives (``sqrt`` of squares rather than ``hypot``).
    """
    l1, l2, l3 = leg.links_mm
    x, y, z = np.ascontiguousarray(targets.T)
    r = np.sqrt(x * x + y * y) - l1
    b2 = r * r + z * z
    b = np.sqrt(b2)
    q1 = np.arctan2(r, -z) + np.arccos((l2 * l2 + b2 - l3 * l3) / (2 * l2 * b)) - np.pi / 2
    q2 = np.arccos((l2 * l2 + l3 * l3 - b2) / (2 * l2 * l3)) - np.pi / 2
    return np.stack([np.arctan2(y, x), q1, q2], axis=1)


def bench_ik(lines: list[str]) -> None:
    """IK figures (µs per leg-frame) on one leg of the bundled robot.

    On the random targets the baseline is :func:`analytic_one_branch`, the closed-form
    solution of one branch with nothing checked; on the sequence, the geometric IK.
    """
    robot = load_robot(EXAMPLES / "robots" / "paper-hexapod.yaml")
    leg = robot.leg("LF")
    casadi_ik.warm_up()
    ref = geometric_ik.solve(robot.standing_foot_leg_mm()[None], leg).angles_rad[0]
    for label, targets, chained in (("300-frame sequence", leg_sequence(leg), True),
                                    ("10,000 random targets", random_targets(leg), False)):
        n = targets.shape[0]
        t_geo, geo = _best(partial(geometric_ik.solve, targets, leg, ref, chain=chained), 7)
        if chained:
            t_cas, cas = _best(partial(casadi_ik.solve_sequence, targets, leg, ref), 7)
        else:
            t_cas, cas = _best(partial(casadi_ik.solve_independent, targets, leg, ref), 5)
        res = np.max(np.linalg.norm(fk_leg(cas.angles_rad, leg.links_mm) - targets, axis=1))
        diff = np.max(np.abs(cas.angles_rad - geo.angles_rad))
        lines.append(f"IK, {label} (leg LF):")
        if not chained:
            t_an, an = _best(partial(analytic_one_branch, targets, leg), 15)
            res_an = np.nanmax(np.linalg.norm(fk_leg(an, leg.links_mm) - targets, axis=1))
            lines.append(f"  analytic one branch {t_an / n * 1e6:8.3f} us/leg-frame  "
                         f"(baseline; unchecked, residual {res_an:.1e} mm); geometric "
                         f"{t_geo / t_an:5.1f}x, casadi {t_cas / t_an:5.1f}x of it")
        lines.append(f"  geometric (numpy)   {t_geo / n * 1e6:8.2f} us/leg-frame   1.00x  "
                     f"residual {np.max(geo.residual_mm):.1e} mm")
        lines.append(f"  casadi              {t_cas / n * 1e6:8.2f} us/leg-frame "
                     f"{t_cas / t_geo:6.2f}x  residual {res:.1e} mm, |casadi - geometric| "
                     f"{diff:.1e} rad, {len(cas.fallback_samples)} IPOPT fallbacks")
        try:
            chain = _ikpy_chain(leg)
        except ImportError:
            lines.append("  ikpy                not installed (pip install hexaplan[bench])")
            continue
        m = min(n, 300)
        start = np.concatenate([[0.0], ref, [0.0]])
        t_ik, q_ik = _best(partial(_ikpy_solve, chain, targets[:m], start, chained), 1)
        res_ik = np.max(np.linalg.norm(fk_leg(q_ik, leg.links_mm) - targets[:m], axis=1))
        lines.append(f"  ikpy (first {m})     {t_ik / m * 1e6:8.2f} us/leg-frame "
                     f"{t_ik / m / (t_geo / n):6.2f}x  residual {res_ik:.1e} mm")


def bench_plan(lines: list[str], cycles: tuple[int, ...] = (1, 10, 100)) -> None:
    """End-to-end plan time of the tripod example (load -> IK -> toppra -> frames)."""
    from gaits.spec import load_gait_spec
    from gaits.trajectory import foot_trajectory
    from planner.plan import plan_walk
    from planner.walk import Walk, geometry

    spec_path = EXAMPLES / "gaits" / "tripod.yaml"
    lines.append("plan, tripod example (load -> IK -> toppra -> frames -> checks):")
    plan_walk(_load(spec_path))  # warm caches (CasADi functions are built once)
    base = None
    for n in cycles:
        def run(count: int = n) -> Any:
            spec = replace(load_gait_spec(spec_path), cycles=count)
            robot = load_robot(spec.robot_path) if spec.robot_path else None
            if robot is None:  # pragma: no cover - the example names a robot file
                raise RuntimeError("example without robot file")
            feet = foot_trajectory(geometry(spec, robot), spec.samples_per_cycle)
            return plan_walk(Walk(spec, robot, feet))

        t, plan = _best(run, 5)
        walk_s = float(plan.frames.times_s[-1])
        base = base or t
        lines.append(f"  {n:4d} cycles: {t * 1000:8.1f} ms for a {walk_s:7.2f} s walk "
                     f"({plan.frames.times_s.shape[0]} frames): {t / walk_s * 100:6.2f} % of "
                     f"real time, {t / base:5.2f}x the 1-cycle plan")


def bench_rounding(lines: list[str]) -> None:
    """Rounding the tripod's frames to steps, and the whole export with its re-plans.

    ``limits`` (the exact search) against ``nearest`` and ``foot`` on the same plan.
    """
    from firmware_export.export import export_walk
    from firmware_export.quantise import quantise
    from firmware_export.table import frame_layout
    from planner.plan import plan_walk

    plan = export_walk(plan_walk(_load(EXAMPLES / "gaits" / "tripod.yaml"))).plan
    robot = plan.walk.robot
    layout = frame_layout(plan)
    n = plan.frames.times_s.shape[0]
    lines.append(f"rounding, tripod example ({n} frames, planned at "
                 f"{plan.accel_share * 100:.1f} % of the acceleration limits):")
    t_near, _ = _best(lambda: quantise(plan.frames.angles_rad, robot, "nearest"), 5)
    for mode in ("nearest", "foot", "limits"):
        t, _ = _best(partial(quantise, plan.frames.angles_rad, robot, mode, layout), 3)
        lines.append(f"  {mode:8s} {t * 1000:8.2f} ms  {t / t_near:8.1f}x nearest")
    first = plan_walk(_load(EXAMPLES / "gaits" / "tripod.yaml"))
    t_plan, _ = _best(lambda: plan_walk(_load(EXAMPLES / "gaits" / "tripod.yaml")), 3)
    t_exp, exported = _best(lambda: export_walk(first), 3)
    lines.append(f"  export with re-plans to {exported.plan.accel_share * 100:.1f} %: "
                 f"{t_exp * 1000:.1f} ms, {t_exp / t_plan:.2f}x the plan itself "
                 f"({t_plan * 1000:.1f} ms)")


def bench_library(lines: list[str]) -> None:
    """Plan and export of the example library: the cost of its transitions adds up.

    The library is planned and exported in one process with no pairs (the moves alone),
    with each third of its 72 pairs (every third pair from the first, second and third),
    and with all of them: when the cost grows linearly with the number of segments, the
    three thirds' costs beyond the moves add up to the whole library's. All pairs again
    on every core give the speed-up. The tripod's single plan, measured in the same run,
    is the baseline.
    """
    from firmware_export.library_export import export_library
    from gaits.library import load_library
    from planner.library_paths import library_paths
    from planner.library_plan import time_library
    from planner.parallel import default_jobs
    from planner.plan import plan_walk

    path = EXAMPLES / "library" / "moves.yaml"
    lib = load_library(path)
    moves = tuple(lib.moves)
    every = tuple((a, b) for a in moves for b in moves if a != b)
    t_walk, _ = _best(lambda: plan_walk(_load(EXAMPLES / "gaits" / "tripod.yaml")), 3)
    lines.append(f"library, {path.name} ({len(moves)} walking moves; baseline: the tripod's "
                 f"plan {t_walk * 1000:.0f} ms):")

    def cost(pairs: tuple[tuple[str, str], ...], jobs: int | None = None
             ) -> tuple[float, float, int, int]:
        t0 = time.perf_counter()
        plan = time_library(library_paths(replace(lib, pairs=pairs), jobs=jobs), jobs=jobs)
        t1 = time.perf_counter()
        export = export_library(plan, ("ssc32",), jobs=jobs)
        t2 = time.perf_counter()
        return t1 - t0, t2 - t1, len(export.plan.segments), export.table.frames

    runs = [("moves only", (), 1)] + [(f"third {k + 1}", every[k::3], 1) for k in range(3)] + [
        ("all pairs", every, 1), ("all, cores", every, None)]
    got = {}
    for label, pairs, jobs in runs:
        plan_s, export_s, segs, frames = cost(pairs, jobs)
        got[label] = (plan_s, export_s, segs)
        lines.append(f"  {label:10s} {len(pairs):3d} pairs, {segs:3d} segments, {frames:5d} "
                     f"frames: plan {plan_s:6.2f} s, export {export_s:6.2f} s, "
                     f"{(plan_s + export_s) / segs * 1000:6.1f} ms a segment "
                     f"({(plan_s + export_s) / segs / t_walk:4.2f}x the tripod plan)")
    base = got["moves only"]
    for i, what in ((0, "plan"), (1, "export")):
        parts = sum(got[f"third {k + 1}"][i] - base[i] for k in range(3))
        whole = got["all pairs"][i] - base[i]
        lines.append(f"  {what} of the 72 transitions: {whole:6.2f} s for all at once, "
                     f"{parts:6.2f} s as three thirds: {whole / parts:4.2f}x (1.00: linear)")
    one, cores = got["all pairs"], got["all, cores"]
    lines.append(f"  all pairs on every core ({default_jobs()} processes): plan "
                 f"{one[0] / cores[0]:4.2f}x, export {one[1] / cores[1]:4.2f}x as fast as in "
                 "one process (the same bytes: tests/test_library.py)")


def bench_startup(lines: list[str], repeat: int = 5) -> None:
    """Whole-process wall time of CLI commands against ``python -c "import numpy, casadi"``.

    Each command runs ``repeat`` times in a fresh interpreter; the best run counts.
    """
    import subprocess
    import sys
    import tempfile

    tripod = str(EXAMPLES / "gaits" / "tripod.yaml")
    cli = [sys.executable, "-m", "firmware_export.cli"]
    with tempfile.TemporaryDirectory() as tmp:
        runs = [("python -c 'import numpy, casadi'", [sys.executable, "-c",
                                                       "import numpy, casadi"]),
                ("hexaplan --help", [*cli, "--help"]),
                ("hexaplan validate tripod", [*cli, "validate", tripod]),
                ("hexaplan plan tripod", [*cli, "plan", tripod, "-o", f"{tmp}/plan"]),
                ("hexaplan export tripod", [*cli, "export", tripod, "-o", f"{tmp}/export"])]
        lines.append(f"start-up, whole process, best of {repeat} (baseline: the first):")
        base = None
        for label, cmd in runs:
            best = float("inf")
            for _ in range(repeat):
                t0 = time.perf_counter()
                subprocess.run(cmd, check=True, capture_output=True)
                best = min(best, time.perf_counter() - t0)
            base = base or best
            lines.append(f"  {label:34s} {best * 1000:7.0f} ms  {best / base:5.2f}x")


def bench_watch(lines: list[str], rounds: int = 6) -> None:
    """``hexaplan view --watch``: from a saved change to the tripod spec to the new page.

    The latency is the page's modification time less the spec's (both from the file
    system), over ``rounds`` edits of the step height; the warm in-process plan of the
    same spec, measured in the same run, is the baseline.
    """
    import statistics
    import subprocess
    import sys
    import tempfile

    from planner.plan import plan_walk

    source = (EXAMPLES / "gaits" / "tripod.yaml").read_text().replace(
        "../robots/", str(EXAMPLES / "robots") + "/")
    plan_walk(_load(EXAMPLES / "gaits" / "tripod.yaml"))
    t_plan, _ = _best(lambda: plan_walk(_load(EXAMPLES / "gaits" / "tripod.yaml")), 3)
    with tempfile.TemporaryDirectory() as tmp:
        spec, page = Path(tmp) / "tripod.yaml", Path(tmp) / "out" / "view.html"
        spec.write_text(source)
        proc = subprocess.Popen([sys.executable, "-m", "firmware_export.cli", "view", str(spec),
                                 "-o", str(page.parent), "--watch"], stdout=subprocess.PIPE,
                                text=True)
        try:
            if proc.stdout is None:  # pragma: no cover - asked for a pipe
                raise RuntimeError("view --watch: no output pipe")
            for line in proc.stdout:
                if line.startswith("watching"):
                    break
            latency = []
            for k in range(rounds):
                before = page.stat().st_mtime_ns
                spec.write_text(source.replace("step_height_mm: 30.0",
                                               f"step_height_mm: {30.0 + (k % 2) + 1:.1f}"))
                changed = spec.stat().st_mtime_ns
                deadline = time.perf_counter() + 20.0
                while page.stat().st_mtime_ns == before and time.perf_counter() < deadline:
                    time.sleep(0.002)
                latency.append((page.stat().st_mtime_ns - changed) / 1e9)
                time.sleep(0.2)
        finally:
            proc.terminate()
            proc.wait(timeout=10)
    lines.append(f"view --watch, tripod (baseline: its warm plan, {t_plan * 1000:.0f} ms):")
    lines.append(f"  saved change -> new view.html over {rounds} edits: min "
                 f"{min(latency) * 1000:.0f} ms, median {statistics.median(latency) * 1000:.0f}"
                 f" ms, max {max(latency) * 1000:.0f} ms "
                 f"({statistics.median(latency) / t_plan:.2f}x the plan)")


def _load(path: Path) -> Any:
    from planner.walk import load_walk

    return load_walk(path)


def run(what: str = "all") -> str:
    """Run the benchmark and return its report."""
    lines: list[str] = []
    if what in ("all", "ik"):
        bench_ik(lines)
    if what in ("all", "plan"):
        bench_plan(lines)
    if what in ("all", "rounding"):
        bench_rounding(lines)
    if what in ("all", "library"):
        bench_library(lines)
    if what in ("all", "startup"):
        bench_startup(lines)
    if what in ("all", "watch"):
        bench_watch(lines)
    return "\n".join(lines)
