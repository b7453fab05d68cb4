"""``limits`` rounding: every exported step sequence keeps the servo limits, optimally.

The references here are the test's own: the README's servo and FK formulas, the servo
limits turned into steps by hand (250 deg/s * 20 ms / 0.46875 deg = 10.67 steps per
frame, 2500 deg/s^2 * (20 ms)^2 / 0.46875 deg = 2.13 steps per frame^2), and brute force.
"""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest
from conftest import EXAMPLES, PAPER_ROBOT

from firmware_export import FrameLayout, RoundingInfeasibleError
from firmware_export.cli.main import main
from firmware_export.rounding.limit_rounding import limit_rounding
from planner.model.robot import load_robot

V_STEPS = 250.0 * 0.02 / 0.46875          # 10.667 steps per frame
A_STEPS = 2500.0 * 0.02**2 / 0.46875      # 2.133 steps per frame^2
ROBOT = load_robot(PAPER_ROBOT)


def _angle_deg(step, joint):
    """README: pulse = 900 + 4.6875 step; angle = zero + dir (pulse - 1500 - trim) 0.1."""
    pulse = 900.0 + 4.6875 * np.asarray(step, dtype=float)
    return math.degrees(joint.zero_rad) + joint.direction * (pulse - 1500.0 - joint.trim_us) * 0.1


def _fk(q_deg, leg):
    """README FK in the leg frame, (..., 3) degrees -> (..., 3) mm."""
    q = np.radians(q_deg)
    l1, l2, l3 = leg.links_mm
    r = l1 + l2 * np.cos(q[..., 1]) + l3 * np.sin(q[..., 1] + q[..., 2])
    z = l2 * np.sin(q[..., 1]) - l3 * np.cos(q[..., 1] + q[..., 2])
    return np.stack([r * np.cos(q[..., 0]), r * np.sin(q[..., 0]), z], axis=-1)


def _sequence():
    """LF steps whose femur accelerates at 2.1 steps/frame^2 (nearest rounding: 3)."""
    k = np.arange(6)
    lf = np.stack([128.3 + 0.2 * k, 128 + 1.05 * k**2, 128.6 - 0.15 * k], axis=1)
    exact = np.full((6, 18), 128.0)
    exact[:, :3] = lf
    angles = np.radians(np.stack([_angle_deg(exact[:, j], ROBOT.joints[j])
                                  for j in range(18)], axis=1))
    return exact, angles


def _feasible(steps):
    """(..., n, 3) integer steps of a linear sequence within the servo limits."""
    d1 = np.diff(steps, axis=-2)
    d2 = np.diff(steps, n=2, axis=-2)
    return (np.all(np.abs(d1) <= V_STEPS + 1e-9, axis=(-2, -1))
            & np.all(np.abs(d2) <= A_STEPS + 1e-9, axis=(-2, -1)))


def _brute(exact_leg, q_deg, leg, table_of):
    """Best (worst foot error, total foot error) over every floor/ceil choice.

    ``table_of`` maps the free frames' choices to the played table (repeats, loop seam
    appended) so the constraints are checked on what the firmware plays.
    """
    n_free = exact_leg.shape[0]
    floor = np.floor(exact_leg)
    combos = np.array(list(itertools.product((0, 1), repeat=3)))
    choice = np.array(list(itertools.product(range(8), repeat=n_free)))      # (C, n)
    steps = floor[None] + combos[choice]                                      # (C, n, 3)
    played = table_of(steps)                                                  # (C, L, 3)
    ok = _feasible(played)
    angles = np.stack([_angle_deg(steps[..., j], leg.joints[j]) for j in range(3)], axis=-1)
    err = np.linalg.norm(_fk(angles, leg) - _fk(q_deg, leg)[None], axis=-1)  # (C, n)
    return steps, ok, err


def test_nearest_breaks_the_acceleration_limit_and_limits_rounding_does_not():
    exact, angles = _sequence()
    nearest = np.floor(exact + 0.5)
    assert not _feasible(nearest[:, :3])  # 145 - 2 * 137 + 132 = 3 steps/frame^2
    got = limit_rounding(exact, angles, ROBOT)
    assert _feasible(got[:, :3])
    assert np.all(np.abs(got - exact) < 1.0)  # floor or ceiling only


def test_linear_sequence_is_optimal_against_brute_force():
    exact, angles = _sequence()
    leg = ROBOT.legs[0]
    q_deg = np.degrees(angles[:, :3])
    steps, ok, err = _brute(exact[:, :3], q_deg, leg, lambda s: s)
    worst = np.where(ok, err.max(axis=1), np.inf)
    best_worst = worst.min()
    total = np.where(ok & (worst <= best_worst + 1e-12), err.sum(axis=1), np.inf)
    got = limit_rounding(exact, angles, ROBOT)[:, :3]
    idx = np.flatnonzero(np.all(steps == got[None], axis=(1, 2)))
    assert idx.size == 1 and ok[idx[0]]
    assert err[idx[0]].max() == pytest.approx(best_worst, abs=1e-9)
    assert err[idx[0]].sum() == pytest.approx(total.min(), abs=1e-9)


@pytest.mark.slow
def test_every_leg_of_a_linear_sequence_is_optimal_against_brute_force():
    """The legs are searched together: each leg, with its own steps, still gets its own
    optimum (smallest worst foot error, then smallest total)."""
    k = np.arange(6)
    exact = np.empty((6, 18))
    for i in range(6):
        exact[:, 3 * i:3 * i + 3] = np.stack(
            [128.3 + (0.2 + 0.03 * i) * k, 128.1 + 0.07 * i + (1.05 - 0.08 * i) * k**2,
             128.6 + 0.1 * i - (0.15 + 0.02 * i) * k], axis=1)
    angles = np.radians(np.stack([_angle_deg(exact[:, j], ROBOT.joints[j])
                                  for j in range(18)], axis=1))
    got = limit_rounding(exact, angles, ROBOT)
    for i, leg in enumerate(ROBOT.legs):
        cols = slice(3 * i, 3 * i + 3)
        steps, ok, err = _brute(exact[:, cols], np.degrees(angles[:, cols]), leg, lambda s: s)
        worst = np.where(ok, err.max(axis=1), np.inf)
        total = np.where(ok & (worst <= worst.min() + 1e-12), err.sum(axis=1), np.inf)
        idx = np.flatnonzero(np.all(steps == got[None, :, cols], axis=(1, 2)))
        assert idx.size == 1 and ok[idx[0]], leg.name
        assert err[idx[0]].max() == pytest.approx(worst.min(), abs=1e-9), leg.name
        assert err[idx[0]].sum() == pytest.approx(total.min(), abs=1e-9), leg.name


def _looped_case(seed):
    if seed is None:
        k = np.arange(5)
        return np.stack([128.3 + 0.1 * k, 130.4 + np.array([0.0, 1.1, 3.3, 3.4, 1.2]),
                         128.6 - 0.15 * k], axis=1)
    rng = np.random.default_rng(seed)
    return np.stack([128 + rng.uniform(0, 1, 5) + np.arange(5) * 0.3,
                     130 + np.cumsum(rng.uniform(-2, 2, 5)), 128 + rng.uniform(0, 1, 5)],
                    axis=1)


# Seed 152: the optimum with the cycle counted twice differs from the one counting it once.
@pytest.mark.parametrize("seed", [None, 152, 7, 11])
def test_looped_table_is_optimal_against_brute_force(seed):
    """start 1 frame, a 3-frame cycle played twice, stop 1 frame: the loop seam (last
    cycle frame -> first) and both junctions constrain, and the cycle counts twice."""
    free = _looped_case(seed)                  # frames: s0, c0, c1, c2, e0
    table_rows = [0, 1, 2, 3, 1, 2, 3, 4]      # start, cycle x 2, stop
    exact = np.full((8, 18), 128.0)
    exact[:, :3] = free[table_rows]
    angles = np.radians(np.stack([_angle_deg(exact[:, j], ROBOT.joints[j])
                                  for j in range(18)], axis=1))
    leg = ROBOT.legs[0]
    q_free = np.degrees(angles[[0, 1, 2, 3, 7], :3])

    def played(steps):  # the table plus the seam: cycle end -> cycle start -> next
        rows = steps[:, table_rows]
        seam = steps[:, [2, 3, 1, 2]]         # c1, c2, c0, c1: wrap from frame 3 to 1
        return np.concatenate([rows, seam], axis=1)

    def feasible_table(steps):
        rows = played(steps)
        return _feasible(rows[:, :8]) & _feasible(rows[:, 8:])

    steps, _, err = _brute(free, q_free, leg, played)
    ok = feasible_table(steps)
    weights = np.array([1, 2, 2, 2, 1])
    worst = np.where(ok, err.max(axis=1), np.inf)
    best_worst = worst.min()
    if not np.isfinite(best_worst):
        with pytest.raises(RoundingInfeasibleError):
            limit_rounding(exact, angles, ROBOT, FrameLayout(1, 3, 2, 1))
        return
    total = np.where(ok & (worst <= best_worst + 1e-12), (err * weights).sum(axis=1), np.inf)
    got = limit_rounding(exact, angles, ROBOT, FrameLayout(1, 3, 2, 1))[:, :3]
    np.testing.assert_array_equal(got[[1, 2, 3]], got[[4, 5, 6]])  # one loop, repeated
    idx = np.flatnonzero(np.all(steps == got[[0, 1, 2, 3, 7]][None], axis=(1, 2)))
    assert idx.size == 1 and ok[idx[0]]
    assert err[idx[0]].max() == pytest.approx(best_worst, abs=1e-9)
    assert (err[idx[0]] * weights).sum() == pytest.approx(total.min(), abs=1e-9)


def _decode(folder):
    """Steps, angles [deg] (robot-file order) and loop of an export: frames.bin read here."""
    manifest = json.loads((folder / "manifest.json").read_text())
    raw = np.frombuffer((folder / "frames.bin").read_bytes(), dtype=np.uint8)
    steps = raw.reshape(-1, 18).astype(float)
    by_channel = np.argsort([j.channel for j in ROBOT.joints])
    robot_order = np.empty(18, dtype=int)
    robot_order[by_channel] = np.arange(18)
    steps = steps[:, robot_order]
    deg = np.stack([_angle_deg(steps[:, j], ROBOT.joints[j]) for j in range(18)], axis=1)
    return steps, deg, (manifest["loop_start_frame"], manifest["loop_end_frame"]), manifest


def _strict_ok(deg, loop):
    """Speed and acceleration of the played frames (loop seam included) within limits."""
    n = deg.shape[0]
    order = list(range(n))
    seq = [deg]
    if loop[1] < n:
        seq.append(deg[[loop[1] - 1, loop[1], loop[0], loop[0] + 1]])
    for d in seq:
        v = np.abs(np.diff(d, axis=0)) / 0.02
        a = np.abs(np.diff(d, n=2, axis=0)) / 0.02**2
        if v.max() > 250 * (1 + 1e-9) or a.max() > 2500 * (1 + 1e-9):
            return False
    return bool(order)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["tripod", "ripple", "wave", "crab", "turn-on-the-spot",
                                  "tetrapod-arc"])
def test_every_bundled_example_exports_within_the_limits(tmp_path, name):
    out = tmp_path / name
    assert main(["export", str(EXAMPLES / "gaits" / f"{name}.yaml"), "-o", str(out)]) == 0
    steps, deg, loop, manifest = _decode(out)
    assert _strict_ok(deg, loop), "the exported steps break a servo limit"
    lo = np.degrees([j.lower_rad for j in ROBOT.joints])
    hi = np.degrees([j.upper_rad for j in ROBOT.joints])
    assert np.all(deg >= lo - 1e-9) and np.all(deg <= hi + 1e-9)
    assert main(["check", str(out), "--robot", str(PAPER_ROBOT)]) == 0
    # Foot error, by the README FK from the decoded steps against the plan's angles: the
    # per-frame optimum ("foot", brute force here over the 8 floor/ceil choices) is a
    # lower bound it cannot beat; the limits cost some of it, and it still beats nearest.
    from firmware_export.export import export_walk
    from planner.plan import plan_walk
    from planner.walk import load_walk

    plan = export_walk(plan_walk(load_walk(EXAMPLES / "gaits" / f"{name}.yaml"))).plan
    planned = np.degrees(np.asarray(plan.frames.angles_rad))
    exact = np.stack([(1500.0 + j.trim_us + j.direction * (planned[:, k]
                                                            - math.degrees(j.zero_rad)) / 0.1
                       - 900.0) / 4.6875 for k, j in enumerate(ROBOT.joints)], axis=1)
    combos = np.array(list(itertools.product((0, 1), repeat=3)))
    for i, leg in enumerate(ROBOT.legs):
        cols = slice(3 * i, 3 * i + 3)
        target = _fk(planned[:, cols], leg)
        ours = np.linalg.norm(_fk(deg[:, cols], leg) - target, axis=1).max()
        cand = np.floor(exact[:, None, cols]) + combos[None]                   # (n, 8, 3)
        cand_deg = np.stack([_angle_deg(cand[..., j], leg.joints[j]) for j in range(3)], -1)
        best = np.linalg.norm(_fk(cand_deg, leg) - target[:, None], axis=-1).min(1).max()
        near = np.stack([_angle_deg(np.floor(exact[:, 3 * i + j] + 0.5), leg.joints[j])
                         for j in range(3)], axis=1)
        nearest = np.linalg.norm(_fk(near, leg) - target, axis=1).max()
        assert best - 1e-9 <= ours <= nearest, (leg.name, best, ours, nearest)
        assert ours == pytest.approx(manifest["quantisation"][i]["foot_worst_mm"], abs=1e-5)


def test_no_rounding_at_the_first_share_triggers_a_re_plan(tmp_path):
    out = tmp_path / "tripod"
    assert main(["export", str(EXAMPLES / "gaits" / "tripod.yaml"), "-o", str(out)]) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    summary_share = 0.98  # parameterisation.ACCELERATION_SHARE, the plan's first share
    assert manifest["replanned"]["from_acceleration_share"] == summary_share
    assert manifest["acceleration_share"] < summary_share
    assert manifest["replanned"]["to_acceleration_share"] == manifest["acceleration_share"]
    # At the first share no rounding exists: nearest breaks the limits there.
    assert isinstance(manifest["rounding_comparison"]["nearest"], list)


def _naive_forward(lf, fixed, v, acc, mode):
    """The forward pass by hand: every (a, b, c) of every frame checked on its own steps."""
    n = lf.steps.shape[0]
    node = np.where(lf.valid, lf.cost, np.inf)
    out = []
    for first, second in fixed:
        cost = np.full((8, 8), np.inf)
        if np.all(np.abs(lf.steps[1, second] - lf.steps[0, first]) <= v):
            cost[first, second] = (max if mode == "max" else float.__add__)(
                float(node[0, first]), float(node[1, second]))
        for k in range(2, n):
            new = np.full((8, 8), np.inf)
            for a, b, c in itertools.product(range(8), repeat=3):
                sa, sb, sc = lf.steps[k - 2, a], lf.steps[k - 1, b], lf.steps[k, c]
                if np.all(np.abs(sc - sb) <= v) and np.all(np.abs(sc - 2 * sb + sa) <= acc):
                    here = max(cost[a, b], node[k, c]) if mode == "max" else \
                        cost[a, b] + node[k, c]
                    new[b, c] = min(new[b, c], here)
            cost = new
        out.append(cost)
    return np.stack(out)


@pytest.mark.parametrize("mode", ["max", "sum"])
def test_a_many_run_forward_pass_is_the_least_over_every_predecessor(mode):
    """Many runs take the least over sub-cubes of predecessors (not all 512 (a, b, c)):
    the same costs as checking every combination by hand, exactly."""
    from firmware_export.rounding.combination_search import COMBOS, LegFrames, forward

    rng = np.random.default_rng(3)
    n = 7
    floor = 100 + np.cumsum(rng.integers(-1, 2, size=(n, 3)), axis=0)
    lf = LegFrames(floor[:, None, :] + COMBOS[None], rng.random((n, 8)) > 0.15,
                   np.round(rng.random((n, 8)) * 3.0, 1))           # ties on purpose
    fixed = np.array([(a, b) for a in range(8) for b in range(8)])[::3]   # 22 runs
    v, acc = np.array([3.0, 2.0, 3.0]), np.array([2.0, 2.0, 3.0])
    got, _ = forward(lf, np.ones(n), v, acc, mode, None, fixed, np.inf)
    want = _naive_forward(lf, fixed, v, acc, mode)
    assert np.isfinite(want).sum() > 50                             # not all cut off
    np.testing.assert_array_equal(got, want)


def _two_legs_stuck():
    """LM's femur jumps 6.5 steps/frame^2 into frame 4 (its tibia 6.5 into frame 3), RR's
    coxa into frame 3: no floor/ceil choice absorbs more than 2 of it (A_STEPS 2.13)."""
    exact = np.full((6, 18), 128.0)
    exact[:, 4] = [128, 128, 128, 128, 134.5, 141.0]            # LM femur
    exact[:, 5] = [128, 128, 128, 134.5, 141.0, 147.5]          # LM tibia
    exact[:, 15] = [128, 128, 128, 134.5, 141.0, 147.5]         # RR coxa
    angles = np.radians(np.stack([_angle_deg(exact[:, j], ROBOT.joints[j])
                                  for j in range(18)], axis=1))
    return exact, angles


def test_an_unroundable_leg_is_named_with_its_first_joint_and_frame():
    """Legs in robot-file order, joints in leg order (LM's femur, though its tibia fails a
    frame earlier); the acceleration asked: 134.5 - 2 x 128 + 128 = 6.5 steps/frame^2."""
    exact, angles = _two_legs_stuck()
    with pytest.raises(RoundingInfeasibleError) as err:
        limit_rounding(exact, angles, ROBOT)
    assert err.value.leg == "LM"
    assert "femur at frame 3: the plan's step acceleration is 6.50 steps per frame^2 " \
        f"and the servo allows {A_STEPS:.2f}" in str(err.value)


def test_the_first_pass_starts_from_the_leg_that_failed_last():
    """An export's probe asks from the leg that failed last: it is the one named (its
    coxa, at frame 2), and a leg that rounds is searched in robot-file order after it."""
    from firmware_export.rounding.quantise import limits_feasible

    exact, angles = _two_legs_stuck()
    with pytest.raises(RoundingInfeasibleError) as err:
        limits_feasible(angles, ROBOT, None, first="RR")
    assert err.value.leg == "RR" and "coxa at frame 2" in str(err.value)
    with pytest.raises(RoundingInfeasibleError) as err:
        limits_feasible(angles, ROBOT, None, first="RF")
    assert err.value.leg == "LM"
