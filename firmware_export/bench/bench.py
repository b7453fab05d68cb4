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
from typing import Any

import numpy as np

from firmware_export.bench.common import EXAMPLES, FULL, Size, best_time, load
from planner.ik import casadi_ik, geometric_ik
from planner.model.kinematics import fk_leg
from planner.model.robot import Leg, Robot, load_robot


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


def best_of(fns: dict[str, Callable[[], Any]], rounds: int = 15, inner: int = 3
             ) -> tuple[dict[str, float], dict[str, Any]]:
    """Best wall time [s] of each function, run in turn (``rounds`` x ``inner`` runs each).

    Interleaving puts every function under the same machine load, so their ratios hold
    even when the load changes during the run.
    """
    best = {k: float("inf") for k in fns}
    out: dict[str, Any] = {}
    for _ in range(rounds):
        for k, fn in fns.items():
            for _ in range(inner):
                t0 = time.perf_counter()
                out[k] = fn()
                best[k] = min(best[k], time.perf_counter() - t0)
    return best, out


def wide_limit_robot() -> Robot:
    """The bundled robot with every joint limit at +-179 deg (all four IK branches valid)."""
    import yaml

    from gaits.infra.yaml_source import parse_yaml
    from planner.model.robot import build_robot

    path = EXAMPLES / "robots" / "paper-hexapod.yaml"
    data = yaml.safe_load(path.read_text())
    data["servo"]["deg_per_us"] = 0.36
    for leg in data["legs"].values():
        for joint in leg["joints"].values():
            joint["min_deg"], joint["max_deg"] = -179.0, 179.0
    return build_robot(parse_yaml(yaml.safe_dump(data, sort_keys=False), path))


def _ik_case(lines: list[str], label: str, leg: Leg, targets: np.ndarray, ref: np.ndarray,
             chained: bool, with_casadi: bool, size: Size = FULL) -> None:
    """One IK figure block: the baseline, the geometric IK and (optionally) CasADi's."""
    n = targets.shape[0]
    fns: dict[str, Callable[[], Any]] = {
        "base": partial(analytic_one_branch, targets, leg),
        "geo": partial(geometric_ik.solve, targets, leg, ref, chain=chained)}
    if with_casadi:
        fns["cas"] = (partial(casadi_ik.solve_sequence, targets, leg, ref) if chained
                      else partial(casadi_ik.solve_independent, targets, leg, ref))
    with np.errstate(invalid="ignore"):  # the baseline's NaN where knee up has no answer
        t, out = best_of(fns, rounds=size.n(15 if n > 1000 else 30, 1), inner=size.n(3, 1))
    geo = out["geo"]
    inside = np.all((geo.angles_rad >= leg.lower_rad - 1e-12)
                    & (geo.angles_rad <= leg.upper_rad + 1e-12), axis=1)
    lines.append(f"IK, {label} (leg {leg.name}, {n:,} targets, each nearest "
                 f"{'the previous answer' if chained else 'the reference pose'}):")
    lines.append(f"  analytic one branch {t['base'] / n * 1e6:8.3f} us/leg-frame   1.00x  "
                 "(baseline: closed form, knee up, nothing checked)")
    lines.append(f"  geometric (numpy)   {t['geo'] / n * 1e6:8.3f} us/leg-frame "
                 f"{t['geo'] / t['base']:6.2f}x  {int(geo.ok.sum()):,} verified: residual <= "
                 f"{np.max(geo.residual_mm):.1e} mm, {int(inside.sum()):,} inside the limits, "
                 f"branches used {sorted(set(geo.branch.tolist()))}")
    if with_casadi:
        cas = out["cas"]
        diff = np.max(np.abs(cas.angles_rad - geo.angles_rad))
        lines.append(f"  casadi              {t['cas'] / n * 1e6:8.3f} us/leg-frame "
                     f"{t['cas'] / t['base']:6.1f}x  residual <= {np.max(cas.residual_mm):.1e}"
                     f" mm, |casadi - geometric| {diff:.1e} rad, "
                     f"{len(cas.fallback_samples)} IPOPT fallbacks")
        _ikpy_line(lines, leg, targets, ref, chained, t["geo"] / n, size.n(300, 10))


def _ikpy_line(lines: list[str], leg: Leg, targets: np.ndarray, ref: np.ndarray,
               chained: bool, t_geo: float, most: int = 300) -> None:
    try:
        chain = _ikpy_chain(leg)
    except ImportError:
        lines.append("  ikpy                not installed (pip install hexaplan[bench])")
        return
    m = min(targets.shape[0], most)
    start = np.concatenate([[0.0], ref, [0.0]])
    t_ik, q_ik = best_time(partial(_ikpy_solve, chain, targets[:m], start, chained), 1)
    res_ik = np.max(np.linalg.norm(fk_leg(q_ik, leg.links_mm) - targets[:m], axis=1))
    lines.append(f"  ikpy (first {m})     {t_ik / m * 1e6:8.2f} us/leg-frame "
                 f"{t_ik / m / t_geo:6.0f}x the geometric  residual {res_ik:.1e} mm")


def bench_ik(lines: list[str], size: Size = FULL) -> None:
    """IK figures (µs per leg-frame) on one leg, against the analytic one-branch baseline.

    The bundled robot (one branch inside its limits) on 10,000 random targets and on a
    300-frame foot loop; a wide-limit variant (all four branches valid) on 10,000 random
    targets and a 10,000-sample loop, where the nearest-previous choice does real work.
    """
    robot = load_robot(EXAMPLES / "robots" / "paper-hexapod.yaml")
    leg = robot.leg("LF")
    casadi_ik.warm_up()
    ref = geometric_ik.solve(robot.standing_foot_leg_mm()[None], leg).angles_rad[0]
    many = size.n(10_000, 100)
    _ik_case(lines, "bundled robot, random", leg, random_targets(leg, many), ref, False, True,
             size)
    _ik_case(lines, "bundled robot, foot loop", leg, leg_sequence(leg, size.n(300, 30)), ref,
             True, True, size)
    wide = wide_limit_robot().leg("LF")
    rng = np.random.default_rng(0)
    p = rng.uniform([-150.0, -150.0, -150.0], [150.0, 150.0, 100.0], size=(4 * many, 3))
    p = p[geometric_ik.candidates(p, wide).within_limits.any(axis=1)][:many]
    _ik_case(lines, "wide limits, random", wide, p, ref, False, False, size)
    s = np.linspace(0.0, 1.0, many, endpoint=False)
    loop = np.stack([150 + 60 * np.cos(2 * np.pi * s), 80 * np.sin(2 * np.pi * s),
                     -60 + 40 * np.sin(4 * np.pi * s)], axis=1)
    _ik_case(lines, "wide limits, loop", wide, loop,
             geometric_ik.candidates(loop[:1], wide).angles_rad[0, 1], True, False, size)


def bench_plan(lines: list[str], size: Size = FULL) -> None:
    """End-to-end plan time of the tripod example (load -> IK -> toppra -> frames)."""
    from gaits.spec import load_gait_spec
    from gaits.trajectory import foot_trajectory
    from planner.plan import plan_walk
    from planner.walk import Walk, geometry

    spec_path = EXAMPLES / "gaits" / "tripod.yaml"
    cycles = (1, 10, 100) if not size.smoke else (1, 2)
    lines.append("plan, tripod example (load -> IK -> toppra -> frames -> checks):")
    plan_walk(load(spec_path))  # warm caches (CasADi functions are built once)
    base = None
    for n in cycles:
        def run(count: int = n) -> Any:
            spec = replace(load_gait_spec(spec_path), cycles=count)
            robot = load_robot(spec.robot_path) if spec.robot_path else None
            if robot is None:  # pragma: no cover - the example names a robot file
                raise RuntimeError("example without robot file")
            feet = foot_trajectory(geometry(spec, robot), spec.samples_per_cycle)
            return plan_walk(Walk(spec, robot, feet))

        t, plan = best_time(run, size.n(5, 1))
        walk_s = float(plan.frames.times_s[-1])
        base = base or t
        lines.append(f"  {n:4d} cycles: {t * 1000:8.1f} ms for a {walk_s:7.2f} s walk "
                     f"({plan.frames.times_s.shape[0]} frames): {t / walk_s * 100:6.2f} % of "
                     f"real time, {t / base:5.2f}x the 1-cycle plan")


def bench_rounding(lines: list[str], size: Size = FULL) -> None:
    """Rounding the tripod's frames to steps, and the whole export with its re-plans.

    ``limits`` (the exact search) against ``nearest`` and ``foot`` on the same plan.
    """
    from firmware_export.export import export_walk
    from firmware_export.rounding.quantise import quantise
    from firmware_export.table import frame_layout
    from planner.plan import plan_walk

    plan = export_walk(plan_walk(load(EXAMPLES / "gaits" / "tripod.yaml"))).plan
    robot = plan.walk.robot
    layout = frame_layout(plan)
    n = plan.frames.times_s.shape[0]
    lines.append(f"rounding, tripod example ({n} frames, planned at "
                 f"{plan.accel_share * 100:.1f} % of the acceleration limits):")
    t_near, _ = best_time(lambda: quantise(plan.frames.angles_rad, robot, "nearest"),
                          size.n(5, 1))
    for mode in ("nearest", "foot", "limits"):
        t, _ = best_time(partial(quantise, plan.frames.angles_rad, robot, mode, layout),
                         size.n(3, 1))
        lines.append(f"  {mode:8s} {t * 1000:8.2f} ms  {t / t_near:8.1f}x nearest")
    first = plan_walk(load(EXAMPLES / "gaits" / "tripod.yaml"))
    t_plan, _ = best_time(lambda: plan_walk(load(EXAMPLES / "gaits" / "tripod.yaml")),
                          size.n(3, 1))
    t_exp, exported = best_time(lambda: export_walk(first), size.n(3, 1))
    lines.append(f"  export with re-plans to {exported.plan.accel_share * 100:.1f} %: "
                 f"{t_exp * 1000:.1f} ms, {t_exp / t_plan:.2f}x the plan itself "
                 f"({t_plan * 1000:.1f} ms)")
