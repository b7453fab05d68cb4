import math

import numpy as np

from planner.model.kinematics import body_to_leg, fk_body, fk_leg, knee_leg, leg_to_body

STEP = math.radians(0.46875)  # the paper's step


def test_fk_zero_pose_is_hand_derived(paper_robot):
    """At all-zero angles the femur is level and the tibia hangs straight down."""
    leg = paper_robot.leg("LF")
    foot = fk_leg([0.0, 0.0, 0.0], leg.links_mm)
    np.testing.assert_allclose(foot, [30.0 + 84.88, 0.0, -122.78], atol=1e-12)


def test_fk_positive_conventions(paper_robot):
    """Positive coxa turns to +y, positive femur lifts, positive tibia swings outward."""
    links = paper_robot.leg("LF").links_mm
    base = fk_leg([0, 0, 0], links)
    assert fk_leg([0.1, 0, 0], links)[1] > 0
    assert fk_leg([0, 0.1, 0], links)[2] > base[2]
    assert fk_leg([0, 0, 0.1], links)[0] > base[0]
    # femur +90 deg, tibia 0: femur straight up, tibia perpendicular to it, level outward.
    np.testing.assert_allclose(fk_leg([0, math.pi / 2, 0], links),
                               [30.0 + 122.78, 0.0, 84.88], atol=1e-12)


def test_paper_eq9_tibia_step_moves_foot_1mm(paper_robot):
    """Eq. (9): one 0.46875 deg tibia step moves the foot l5*tan(step) = 1.00 mm."""
    links = paper_robot.leg("LF").links_mm
    q = np.array([0.0, 0.3, -0.4])
    moved = np.linalg.norm(fk_leg(q + [0, 0, STEP], links) - fk_leg(q, links))
    assert round(122.78 * math.tan(STEP), 2) == 1.00
    assert abs(moved - 122.78 * math.tan(STEP)) < 1e-4  # chord vs tangent: 2 l sin(d/2)
    assert round(moved, 2) == 1.00


def test_paper_eq10_femur_step_moves_knee_069mm(paper_robot):
    """Eq. (10): one femur step moves the knee (femur end) l4*tan(step) = 0.69 mm."""
    links = paper_robot.leg("LF").links_mm
    q = np.array([0.0, 0.2, 0.0])
    moved = np.linalg.norm(knee_leg(q + [0, STEP, 0], links) - knee_leg(q, links))
    assert round(84.88 * math.tan(STEP), 2) == 0.69
    assert round(moved, 2) == 0.69


def test_leg_body_round_trip_and_mount(paper_robot):
    leg = paper_robot.leg("RR")
    rng = np.random.default_rng(0)
    p = rng.normal(size=(50, 3)) * 100
    np.testing.assert_allclose(body_to_leg(leg_to_body(p, leg), leg), p, atol=1e-9)
    # The leg-frame x axis points along the mount yaw (-135 deg for RR).
    d = leg_to_body([1.0, 0, 0], leg) - leg.mount_mm
    np.testing.assert_allclose(d, [-math.sqrt(0.5), -math.sqrt(0.5), 0], atol=1e-12)
    np.testing.assert_allclose(fk_body(np.zeros((1, 3)), leg)[0],
                               leg_to_body(fk_leg(np.zeros(3), leg.links_mm), leg))


def test_cos_sin_from_the_half_angle_tangent_matches_libm():
    from planner.model.kinematics import cos_sin

    q = np.concatenate([np.linspace(-20.0, 20.0, 100_001), [np.pi, -np.pi, 0.0, np.pi / 2]])
    c, s = cos_sin(q)
    np.testing.assert_allclose(c, np.cos(q), rtol=0, atol=1e-15)
    np.testing.assert_allclose(s, np.sin(q), rtol=0, atol=1e-15)
    c0, s0 = cos_sin(0.7)
    assert abs(c0 - np.cos(0.7)) < 1e-15 and abs(s0 - np.sin(0.7)) < 1e-15
