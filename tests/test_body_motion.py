import numpy as np
import pytest

from gaits.body_motion import SpeedProfile, exp_se2, twist_field


def integrate(twist, p0, d, steps=20000):
    """Independent: RK4 on dp/dd = v + w x p (the point seen from a body moving by -twist
    is the same flow run forward)."""
    p = np.array(p0, dtype=float)
    h = d / steps
    for _ in range(steps):
        def f(q):
            return np.array([twist[0] - twist[2] * q[1], twist[1] + twist[2] * q[0]])
        k1 = f(p)
        k2 = f(p + h / 2 * k1)
        k3 = f(p + h / 2 * k2)
        k4 = f(p + h * k3)
        p = p + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return p


@pytest.mark.slow
@pytest.mark.parametrize("twist", [(60.0, 0.0, 0.0), (30.0, -20.0, 0.3), (0.0, 0.0, 0.2)])
def test_exp_se2_solves_the_twist_flow(twist):
    xi = np.array(twist)
    for d in (-0.7, 0.25, 1.0):
        got = exp_se2(np.array([d]), xi, np.array([120.0, -40.0]))[0]
        np.testing.assert_allclose(got, integrate(xi, [120.0, -40.0], d), atol=1e-8)
    # twist_field is the derivative of exp_se2 in d.
    p = np.array([[80.0, 30.0]])
    h = 1e-6
    num = (exp_se2(np.array([h]), xi, p) - exp_se2(np.array([-h]), xi, p)) / (2 * h)
    np.testing.assert_allclose(num, twist_field(xi, p), atol=1e-5)


def test_speed_profile_is_c1_and_integrates():
    prof = SpeedProfile(up=(-1.5, -0.5), down=(3.5, 4.5))
    s = np.linspace(-1.5, 4.5, 60001)
    sigma, dsigma, walked = prof.parts(s)
    assert sigma[0] == 0 and sigma[-1] == pytest.approx(0, abs=1e-12)
    np.testing.assert_allclose(sigma[(s > -0.5) & (s < 3.5)], 1.0)
    # walked = integral of sigma (trapezoid), and d sigma/ds matches the numeric slope.
    trap = np.concatenate([[0.0], np.cumsum((sigma[1:] + sigma[:-1]) / 2 * np.diff(s))])
    np.testing.assert_allclose(walked - walked[0], trap, atol=1e-8)
    np.testing.assert_allclose(np.gradient(sigma, s)[1:-1], dsigma[1:-1], atol=1e-3)
    assert np.max(np.abs(np.diff(sigma))) < 1e-3   # continuous
