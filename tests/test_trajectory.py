import math

import numpy as np
import pytest

from gaits.patterns import built_in
from gaits.trajectory import GaitGeometry, StabilityError, foot_trajectory
from planner.walk import default_stance_xy


def geometry(paper_robot, pattern="tripod", twist=(60.0, 0.0, 0.0), profile="smooth",
             step=30.0, cycles=2, transitions=True):
    return GaitGeometry(
        legs=paper_robot.leg_names, pattern=built_in(pattern),
        twist_per_cycle=np.array(twist, dtype=float), stance_xy_mm=default_stance_xy(paper_robot),
        height_mm=90.0, step_height_mm=step, profile=profile, pose_rotation=np.eye(3),
        pose_offset_mm=np.zeros(3), com_body_mm=np.zeros(3), cycles=cycles,
        start_from_standing=transitions, end_standing=transitions)


def world(path):
    """Feet in the world from the body pose (x, y, yaw) of each sample."""
    x, y, yaw = path.body_pose.T
    c, s = np.cos(yaw), np.sin(yaw)
    fx, fy = path.feet_mm[..., 0], path.feet_mm[..., 1]
    return np.stack([x[:, None] + c[:, None] * fx - s[:, None] * fy,
                     y[:, None] + s[:, None] * fx + c[:, None] * fy], axis=-1)


def test_stance_feet_have_zero_world_velocity(paper_robot):
    """Seeded property test: d(foot)/ds = -(v + w x p) for stance feet, any motion."""
    rng = np.random.default_rng(0)
    h = 1e-5
    for _ in range(12):
        pattern = rng.choice(["tripod", "tetrapod", "ripple", "wave"])
        twist = (rng.uniform(-60, 60), rng.uniform(-40, 40), math.radians(rng.uniform(-15, 15)))
        traj = foot_trajectory(geometry(paper_robot, str(pattern), twist), 120)
        s = np.sort(rng.uniform(0, 1, 200))
        p, c = traj.evaluate("cycle", s)
        p_plus, c_plus = traj.evaluate("cycle", s + h)
        p_minus, c_minus = traj.evaluate("cycle", s - h)
        both = c & c_plus & c_minus
        rate = (p_plus - p_minus) / (2 * h)
        v = np.array(twist[:2])
        expected = -(v + twist[2] * np.stack([-p[..., 1], p[..., 0]], axis=-1))
        np.testing.assert_allclose(rate[both][:, :2], expected[both], atol=1e-4)
        np.testing.assert_allclose(rate[both][:, 2], 0.0, atol=1e-6)


@pytest.mark.parametrize("pattern", ["tripod", "ripple", "wave"])
def test_transition_stance_feet_fixed_in_world(paper_robot, pattern):
    traj = foot_trajectory(geometry(paper_robot, pattern, (50.0, 10.0, 0.2)), 400)
    for path in (traj.start, traj.stop):
        w = world(path)
        both = path.contact[1:] & path.contact[:-1]
        assert both.sum() > 100
        assert np.max(np.linalg.norm(w[1:] - w[:-1], axis=-1)[both]) < 1e-9


def test_transitions_start_and_end_at_rest_in_standing_pose(paper_robot):
    g = geometry(paper_robot, "tripod", (60.0, 0.0, 0.1))
    traj = foot_trajectory(g, 240)
    standing = np.column_stack([g.stance_xy_mm, np.full(6, -90.0)])
    np.testing.assert_allclose(traj.start.feet_mm[0], standing, atol=1e-9)
    np.testing.assert_allclose(traj.stop.feet_mm[-1], standing, atol=1e-9)
    a, b = traj.segment_range("start")
    h = 1e-6
    p0, _ = traj.evaluate("start", [a, a + h])
    assert np.max(np.abs(p0[1] - p0[0])) / h < 1e-3          # at rest at the start
    p1, _ = traj.evaluate("stop", [traj.segment_range("stop")[1] - h,
                                   traj.segment_range("stop")[1]])
    assert np.max(np.abs(p1[1] - p1[0])) / h < 1e-3          # at rest at the end
    # The start transition ends exactly in the periodic cycle's state (position, rate).
    e, _ = traj.evaluate("start", [b - h, b])
    c, _ = traj.evaluate("cycle", [1 - h, 0.0])
    np.testing.assert_allclose(e, c, atol=1e-9)


def test_swing_apex_and_touch_down_velocity(paper_robot):
    traj = foot_trajectory(geometry(paper_robot, "tripod", (60.0, 0.0, 0.0), step=30.0), 2000)
    z = traj.cycle.feet_mm[:, :, 2]
    np.testing.assert_allclose(z.max(axis=0), -90.0 + 30.0, atol=1e-6)
    # Lift-off / touch-down: the swing foot has the stance foot's velocity, no vertical.
    leg = 0
    lift = traj.geometry.pattern.swing_start(traj.geometry.legs[leg])
    land = traj.geometry.pattern.phases[traj.geometry.legs[leg]]
    h = 1e-6
    for s0, inside in ((lift, lift + h), (land, land - h)):
        p, _ = traj.evaluate("cycle", [s0, inside])
        rate = (p[1, leg] - p[0, leg]) / (inside - s0)
        np.testing.assert_allclose(rate, [-60.0, 0.0, 0.0], atol=1e-3)


def test_cycloid_lands_with_body_velocity(paper_robot):
    """The cycloid lands with zero body-frame speed, i.e. 60 mm/cycle in the world."""
    traj = foot_trajectory(geometry(paper_robot, "tripod", (60.0, 0.0, 0.0), "cycloid"), 200)
    land = traj.geometry.pattern.phases["LF"]
    h = 1e-6
    p, _ = traj.evaluate("cycle", [land - h, land - 2 * h])
    assert np.max(np.abs(p[0, 0, :2] - p[1, 0, :2])) / h < 1e-3


def test_required_stability_raises_with_phase_and_legs(paper_robot):
    g = geometry(paper_robot, "tripod")
    g = GaitGeometry(**{**g.__dict__, "pattern": built_in("tripod", 0.4)})
    with pytest.raises(StabilityError) as err:
        foot_trajectory(g, 120, require_static_stability=True, spec_name="x.yaml")
    assert err.value.margin_mm < 0
    assert "x.yaml: require_static_stability" in str(err.value)
    traj = foot_trajectory(g, 120)
    assert any("only" in w for w in traj.warnings)


@pytest.mark.parametrize("pattern", ["tripod", "wave"])
def test_swing_lands_where_the_stance_begins(paper_robot, pattern):
    traj = foot_trajectory(geometry(paper_robot, pattern, (40.0, 15.0, 0.1)), 240)
    h = 1e-6
    for leg in traj.geometry.legs:
        land = traj.geometry.pattern.phases[leg] % 1.0
        i = traj.geometry.legs.index(leg)
        p, c = traj.evaluate("cycle", [land - h, land + h])
        assert not c[0, i] and c[1, i]
        np.testing.assert_allclose(p[0, i], p[1, i], atol=1e-3)  # ~ speed * 2h
        assert p[1, i, 2] == pytest.approx(-90.0)


#: Hand-derived from each pattern's phases (leg phase phi, duty beta; a leg's own phase at
#: the seam is -phi mod 1, swinging strictly inside it when in (beta, 1)): the tripod's,
#: the tetrapod's and the wave's swings all lift off or land at the seam; the ripple's RM
#: (phi 1/6, own phase 5/6) is 1/6 into its 1/3-cycle swing there.
SEAM_SWINGS = {"tripod": (0.0, 0.0), "tetrapod": (0.0, 0.0), "wave": (0.0, 0.0),
               "ripple": (1 / 6, 1 / 6)}


@pytest.mark.parametrize("pattern", sorted(SEAM_SWINGS))
def test_the_speed_ramps_meet_the_loop_unless_a_swing_is_in_progress_there(paper_robot,
                                                                            pattern):
    """The start's ramp ends, and the stop's begins, at the seam, or past the swings
    strictly inside it; each lasts a cycle of phase."""
    before, after = SEAM_SWINGS[pattern]
    traj = foot_trajectory(geometry(paper_robot, pattern, (50.0, 10.0, 0.2), cycles=2), 240)
    np.testing.assert_allclose(traj.segment_range("start"), (-1.0 - before, 0.0), atol=1e-9)
    np.testing.assert_allclose(traj.segment_range("stop"), (2.0, 3.0 + after), atol=1e-9)


@pytest.mark.parametrize("pattern", sorted(SEAM_SWINGS))
def test_start_and_stop_meet_the_cycle_with_its_position_velocity_and_acceleration(
        paper_robot, pattern):
    """At each seam: every foot meets the loop with its position and velocity, a foot on
    the ground on both sides with its acceleration too (one-sided differences agree: the
    ramp meets the loop at its speed and no acceleration), and a
    swing strictly inside the seam (the ripple's RM) is the loop's own, sample for sample,
    from its lift-off (start) or to its touch-down (stop)."""
    traj = foot_trajectory(geometry(paper_robot, pattern, (50.0, 10.0, 0.2), cycles=2), 240)
    before, after = SEAM_SWINGS[pattern]
    h = 1e-4

    def derivatives(name: str, s0: float, sign: float) -> tuple[list[np.ndarray], np.ndarray]:
        p, contact = traj.evaluate(name, [s0, s0 + sign * h, s0 + 2 * sign * h])
        p = p[..., :2]
        return [p[0], sign * (p[1] - p[0]) / h, (p[2] - 2 * p[1] + p[0]) / h**2], contact

    stances = 0
    for (a, sa, da), (b, sb, db) in ((("start", 0.0, -1), ("cycle", 0.0, 1)),
                                     (("cycle", 1.0, -1), ("stop", 2.0, 1))):
        (x, ca), (y, cb) = derivatives(a, sa, da), derivatives(b, sb, db)
        down = ca.all(axis=0) & cb.all(axis=0)
        stances += int(down.sum())
        for k in range(3):                           # every foot's position and velocity
            legs = down if k == 2 else slice(None)
            np.testing.assert_allclose(x[k][legs], y[k][legs], atol=(1e-9, 0.05, 2.0)[k],
                                       err_msg=f"{pattern} {a}->{b} derivative {k}")
    assert stances >= (0 if pattern == "tripod" else 4)     # the tripod's all lift or land
    if before:                                       # the swing inside the seam
        s = np.linspace(-before, 0.0, 9)
        start, c = traj.evaluate("start", s)
        loop, _ = traj.evaluate("cycle", s + 1.0)
        inside = traj.geometry.legs.index("RM")
        assert not c[:, inside].any()
        np.testing.assert_allclose(start[:, inside], loop[:, inside], atol=1e-9)
        s = np.linspace(0.0, after, 9)
        stop, c = traj.evaluate("stop", 2.0 + s)
        loop, _ = traj.evaluate("cycle", s)
        assert not c[:-1, inside].any()
        np.testing.assert_allclose(stop[:, inside], loop[:, inside], atol=1e-9)


@pytest.mark.parametrize(("pattern", "other", "blend", "u0", "lead"), [
    ("tripod", "tripod", 1.0, 0.0, 0.0), ("ripple", "ripple", 1.5, 1 / 6, 1 / 6),
    # a change of pattern keeps a swing lifting off at A's seam and one landing at B's as
    # the loops': the tripod's group at phase 0.5 lifts off there (1 - 0.5 to land), the
    # wave's leg at phase 0 lands at B's seam (its swing 1 - 5/6 long)
    ("tripod", "wave", 1.5, 0.5, 1 / 6)])
def test_a_transition_is_its_blend_plus_the_swings_inside_its_seams(paper_robot, pattern,
                                                                    other, blend, u0, lead):
    """A's swings strictly inside its seam land first (u0), B's lift off before its seam
    (lead): the tripod has none, so between two tripod moves the transition is the blend
    alone."""
    from gaits.library.transition import TransitionPath

    a = geometry(paper_robot, pattern, (50.0, 0.0, 0.0), transitions=False)
    b = geometry(paper_robot, other, (0.0, 40.0, 0.0), transitions=False)
    tr = TransitionPath(a, b, "a->b", blend, 240)
    assert tr.length == pytest.approx(u0 + blend + lead)
    assert tr.window == pytest.approx((u0, u0 + blend))
