import math

import numpy as np
import pytest

from gaits.stability import convex_hull, support_margin


def test_triangle_margin_hand_computed():
    # Right triangle (0,0), (4,0), (0,3); the point (1,1) is 1 from both legs and
    # |3*1 + 4*1 - 12| / 5 = 1 from the hypotenuse.
    tri = [[0, 0], [4, 0], [0, 3]]
    assert support_margin(tri, [1, 1]) == pytest.approx(1.0)
    assert support_margin(tri, [1, 0.5]) == pytest.approx(0.5)
    # Outside, beyond the hypotenuse: (4, 3) is |12 + 12 - 12| / 5 = 2.4 away.
    assert support_margin(tri, [4, 3]) == pytest.approx(-2.4)


def test_regular_hexagon_margin_is_apothem():
    r = 100.0
    hexagon = [[r * math.cos(k * math.pi / 3), r * math.sin(k * math.pi / 3)] for k in range(6)]
    assert support_margin(hexagon, [0, 0]) == pytest.approx(r * math.sqrt(3) / 2)
    # (10, 0) moves towards the two edges whose normals are at +-30 deg: by 10 cos 30 deg.
    assert support_margin(hexagon, [10, 0]) == pytest.approx((r - 10) * math.sqrt(3) / 2)


def test_degenerate_supports():
    assert support_margin([[0, 0], [10, 0]], [5, 2]) == pytest.approx(-2.0)
    assert support_margin([[0, 0]], [3, 4]) == pytest.approx(-5.0)
    assert support_margin(np.zeros((0, 2)), [0, 0]) == -math.inf


def test_hull_drops_inner_points():
    hull = convex_hull([[0, 0], [2, 0], [2, 2], [0, 2], [1, 1]])
    assert len(hull) == 4


def test_vectorised_margins_match_scalar():
    from gaits.stability import support_margins

    rng = np.random.default_rng(4)
    feet = rng.uniform(-150, 150, size=(400, 6, 2))
    contact = rng.uniform(size=(400, 6)) < 0.6
    com = np.array([5.0, -3.0])
    fast = support_margins(feet, contact, com)
    slow = [support_margin(feet[k, contact[k]], com) for k in range(400)]
    np.testing.assert_allclose(fast, slow, atol=1e-9)
