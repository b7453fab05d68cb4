import numpy as np
import pytest

from planner.errors import UnreachableTargetError
from planner.ik import geometric_ik
from planner.model.kinematics import fk_leg
from tests.conftest import far_loop_path, wide_robot

# The paper's test points (x = 0, y, z = 75 mm below the hip), its y measured from the
# femur joint: in our leg frame (coxa + y, 0, -75).
PAPER_Y = (50.0, 70.0, 89.0, 113.0)


def paper_targets(coxa_mm: float) -> np.ndarray:
    return np.array([[coxa_mm + y, 0.0, -75.0] for y in PAPER_Y])


def random_reachable(leg, n, seed=0):
    rng = np.random.default_rng(seed)
    q = rng.uniform(leg.lower_rad, leg.upper_rad, size=(n, 3))
    return q, fk_leg(q, leg.links_mm)


def test_paper_points_ik_then_fk(paper_robot):
    leg = paper_robot.leg("LF")
    t = paper_targets(leg.coxa_mm)
    sol = geometric_ik.solve(t, leg)
    assert sol.ok.all()
    np.testing.assert_allclose(fk_leg(sol.angles_rad, leg.links_mm), t, atol=1e-6)


def test_paper_point_hand_values(paper_robot):
    """y = 113: B = 135.6 mm; femur = atan2(113, 75) + phi2 - 90 deg (law of cosines)."""
    leg = paper_robot.leg("LF")
    b = np.hypot(113.0, 75.0)
    phi2 = np.arccos((84.88**2 + b**2 - 122.78**2) / (2 * 84.88 * b))
    gamma = np.arccos((84.88**2 + 122.78**2 - b**2) / (2 * 84.88 * 122.78))
    expected = [0.0, np.arctan2(113.0, 75.0) + phi2 - np.pi / 2, gamma - np.pi / 2]
    sol = geometric_ik.solve([[30.0 + 113.0, 0.0, -75.0]], leg)
    np.testing.assert_allclose(sol.angles_rad[0], expected, atol=1e-12)


def test_random_reachable_targets_round_trip(paper_robot):
    leg = paper_robot.leg("RM")
    _, t = random_reachable(leg, 2000, seed=1)
    sol = geometric_ik.solve(t, leg, chain=False)
    assert sol.ok.all()
    np.testing.assert_allclose(fk_leg(sol.angles_rad, leg.links_mm), t, atol=1e-6)


def test_both_knee_branches_round_trip():
    leg = wide_robot().leg("LF")
    c = geometric_ik.candidates([[150.0, 20.0, -60.0]], leg)
    assert c.within_limits[0, 0] and c.within_limits[0, 1]
    for k in (0, 1):
        np.testing.assert_allclose(fk_leg(c.angles_rad[0, k], leg.links_mm),
                                   [150.0, 20.0, -60.0], atol=1e-9)
    # knee up: the knee is above the hip-foot line; knee down: below it.
    assert c.angles_rad[0, 0, 1] > c.angles_rad[0, 1, 1]


@pytest.mark.parametrize("start_branch", [0, 1])
def test_sequence_keeps_its_knee_branch(start_branch):
    leg = wide_robot().leg("LF")
    path = far_loop_path()
    first = geometric_ik.candidates(path[:1], leg).angles_rad[0, start_branch]
    sol = geometric_ik.solve(path, leg, previous_rad=first)
    assert (sol.branch == start_branch).all()


def test_errors_name_leg_sample_and_reason(paper_robot):
    leg = paper_robot.leg("LM")
    ok = [145.0, 0.0, -90.0]
    with pytest.raises(UnreachableTargetError) as far:
        geometric_ik.solve([ok, ok, [400.0, 0.0, -90.0]], leg)
    assert (far.value.leg, far.value.sample, far.value.reason) == ("LM", 2, "too far")
    assert far.value.off_by == pytest.approx(np.hypot(370.0, 90.0) - 207.66)
    with pytest.raises(UnreachableTargetError) as close:
        # Near the femur joint: closer than tibia - femur for the coxa facing either way.
        geometric_ik.solve([ok, [3.0, 0.0, 5.0]], leg)
    assert (close.value.sample, close.value.reason) == (1, "too close")
    assert close.value.off_by == pytest.approx(122.78 - 84.88 - np.hypot(27.0, 5.0))
    with pytest.raises(UnreachableTargetError) as limits2:
        geometric_ik.solve([[60.0, 110.0, -90.0]], leg)  # coxa 61 deg
    assert limits2.value.reason == "outside joint limits"
    assert limits2.value.off_by == pytest.approx(np.degrees(np.arctan2(110, 60)) - 45, abs=1e-6)
    assert "leg LM, sample 0" in str(limits2.value)


def _fk_libm(q, links):
    """Forward kinematics written out with np.cos/np.sin (independent of the package's)."""
    l1, l2, l3 = links
    r = l1 + l2 * np.cos(q[..., 1]) + l3 * np.sin(q[..., 1] + q[..., 2])
    return np.stack([r * np.cos(q[..., 0]), r * np.sin(q[..., 0]),
                     l2 * np.sin(q[..., 1]) - l3 * np.cos(q[..., 1] + q[..., 2])], axis=-1)


def _all_roots(target, leg):
    """Every joint solution inside the limits, found numerically from 18 seeds."""
    from scipy.optimize import least_squares

    roots = []
    heading = np.arctan2(target[1], target[0])
    for seed in np.stack(np.meshgrid([heading, heading - np.sign(heading) * np.pi],
                                     [-1.5, 0.0, 1.5], [-2.0, 0.0, 2.0]), -1).reshape(-1, 3):
        sol = least_squares(lambda q: _fk_libm(q, leg.links_mm) - target, seed,
                            bounds=(leg.lower_rad - 1e-9, leg.upper_rad + 1e-9),
                            xtol=1e-15, ftol=1e-15, gtol=1e-15)
        if np.linalg.norm(sol.fun) < 1e-7 and not any(np.allclose(sol.x, r, atol=1e-5)
                                                      for r in roots):
            roots.append(sol.x)
    return roots


def _wrapped_sq(a, b):
    return float(np.sum(((a - b + np.pi) % (2 * np.pi) - np.pi) ** 2))


@pytest.mark.slow
@pytest.mark.parametrize("chain", [False, True])
def test_choice_is_the_nearest_root_found_numerically(chain):
    """Every branch valid somewhere: the answer is on the target, inside the limits, and
    no root found by a numerical solver from 18 seeds is nearer the previous answer."""
    leg = wide_robot().leg("LF")
    rng = np.random.default_rng(3)
    q = np.cumsum(rng.normal(0.0, 0.7, size=(40, 3)), axis=0)
    q = np.clip((q + np.pi) % (2 * np.pi) - np.pi, leg.lower_rad, leg.upper_rad)
    targets = _fk_libm(q, leg.links_mm)
    targets[[7, 8, 23]] = [400.0, 0.0, 0.0]          # unreachable: skipped, chain goes on
    prev0 = np.array([0.3, -0.2, 0.4])
    sol = geometric_ik.solve(targets, leg, prev0, chain=chain, strict=False)
    assert list(np.flatnonzero(~sol.ok)) == [7, 8, 23]
    prev = prev0
    for i in np.flatnonzero(sol.ok):
        got = sol.angles_rad[i]
        np.testing.assert_allclose(_fk_libm(got, leg.links_mm), targets[i], atol=1e-9)
        assert np.all(got >= leg.lower_rad - 1e-12) and np.all(got <= leg.upper_rad + 1e-12)
        roots = _all_roots(targets[i], leg)
        assert roots, i
        assert _wrapped_sq(got, prev) <= min(_wrapped_sq(r, prev) for r in roots) + 1e-8, i
        if chain:
            prev = got
    assert np.isnan(sol.angles_rad[~sol.ok]).all() and (sol.branch[~sol.ok] == -1).all()
    assert len(set(sol.branch[sol.ok])) >= 3           # the choice really varies
