"""The toppra wrapper's tightened loops give toppra's own results, to the bit.

:class:`planner.timing.path_profile._Counted` replaces toppra's controllable-set loop and
forward step (for speed); here both are run against toppra's own methods, on the joint
paths of real walks (the tripod's cycle and transitions, a turn) at several acceleration
shares, including sets that run out (an end velocity no path can reach).
"""

from __future__ import annotations

import numpy as np
import pytest
import toppra.algorithm

from planner.ik.joint_path import JointSegment
from planner.plan import plan_walk
from planner.timing.path_profile import joint_spline, phase_grid, toppra_instance
from planner.walk import load_walk
from tests.conftest import EXAMPLES

GAITS = ("tripod", "turn-on-the-spot", "wave")


def _segments(stem: str) -> list[tuple[JointSegment, object, float, float]]:
    """(segment, boundary condition, start and end path velocities to ask for)."""
    plan = plan_walk(load_walk(EXAMPLES / "gaits" / f"{stem}.yaml"))
    jpath, cycle = plan.joints, plan.timing.cycle
    seam = float(cycle.sd[0])
    rest = np.zeros(18)
    v0 = joint_spline(jpath.cycle, "periodic")(np.array([0.0]), 1)[0]
    out: list[tuple[JointSegment, object, float, float]] = [
        (jpath.cycle, "periodic", seam, seam)]
    if jpath.start is not None:
        out.append((jpath.start, ((1, rest), (1, v0)), 0.0, seam))
    if jpath.stop is not None:
        out.append((jpath.stop, ((1, v0), (1, rest)), seam, 0.0))
    return out


@pytest.mark.parametrize("stem", GAITS)
@pytest.mark.parametrize("share", [1.0, 0.9, 0.6])
def test_controllable_sets_and_parameterisation_are_toppras(stem, share):
    robot = load_walk(EXAMPLES / "gaits" / f"{stem}.yaml").robot
    for seg, bc, sd_start, sd_end in _segments(stem):
        path = joint_spline(seg, bc)
        grid = phase_grid(seg.phase)
        ours = toppra_instance(path, grid, robot, share)
        theirs = toppra.algorithm.TOPPRA(ours.constraints, ours.path, gridpoints=grid,
                                         solver_wrapper="seidel",
                                         parametrizer="ParametrizeConstAccel")
        assert type(theirs) is not type(ours)
        for lo, hi in ((sd_end, sd_end), (0.0, 1e3), (0.0, 0.0), (40.0, 50.0)):
            np.testing.assert_array_equal(ours.compute_controllable_sets(lo, hi),
                                          theirs.compute_controllable_sets(lo, hi))
        for a, b in ((sd_start * 0.999, sd_end * 0.999), (0.0, 0.0), (45.0, 45.0)):
            got = ours.compute_parameterization(a, b)
            want = theirs.compute_parameterization(a, b)
            for mine, own in zip(got, want, strict=True):
                if own is None:
                    assert mine is None
                else:
                    np.testing.assert_array_equal(mine, own)


def test_a_path_velocity_beyond_the_limits_fails_as_in_toppra():
    """The loops' stops: 45 1/s on the tripod's cycle is far beyond its servos."""
    walk = load_walk(EXAMPLES / "gaits" / "tripod.yaml")
    seg, bc, _, _ = _segments("tripod")[0]
    grid = phase_grid(seg.phase)
    ours = toppra_instance(joint_spline(seg, bc), grid, walk.robot, 1.0)
    k_sets = ours.compute_controllable_sets(45.0, 45.0)
    assert np.isnan(k_sets).any()
    assert ours.compute_parameterization(45.0, 45.0)[0] is None
