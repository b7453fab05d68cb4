"""Checking and seeding per-step IK answers, whatever solved them (numpy only).

An answer is good when its forward kinematics is within :data:`RESIDUAL_TOL_MM` of the
target and every joint is inside its limits; a sample the warm-started path did not solve
is tried again from :func:`restart_seeds`; one nothing solves gets
:func:`no_solution_error`.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from planner.errors import SolverError
from planner.ik.geometric_ik import candidates, unreachable_error
from planner.model.kinematics import fk_leg
from planner.model.robot import Leg

__all__ = ["RESIDUAL_TOL_MM", "verify", "restart_seeds", "no_solution_error"]

Array = npt.NDArray[np.float64]
#: Largest foot error accepted as "on the target" [mm].
RESIDUAL_TOL_MM = 1e-6
#: Slack on the joint limits [rad].
_LIMIT_TOL = 1e-9


def verify(angles: Array, targets: Array, leg: Leg) -> tuple[Array, npt.NDArray[np.bool_]]:
    """(n,) FK residual [mm] of (n, 3) ``angles`` against (n, 3) ``targets``, and which are good."""
    residual = np.linalg.norm(fk_leg(angles, leg.links_mm) - targets, axis=1)
    inside = np.all((angles >= leg.lower_rad - _LIMIT_TOL)
                    & (angles <= leg.upper_rad + _LIMIT_TOL), axis=1)
    good = np.isfinite(residual) & (residual <= RESIDUAL_TOL_MM) & inside
    return residual, good


def restart_seeds(q_before: Array, target: Array) -> list[Array]:
    """Starting points for a sample the warm-started Newton path did not solve."""
    heading = float(np.arctan2(target[1], target[0]))
    seeds = [q_before]
    for coxa in (heading, heading - np.sign(heading) * np.pi):
        for tibia in (0.0, -0.8, 0.8, 2.4, -2.4):       # knee up near 0, knee down near +-2.4
            for femur in (0.0, 0.8, -0.8):
                seeds.append(np.array([coxa, femur, tibia]))
    return seeds


def no_solution_error(target: Array, leg: Leg, sample: int) -> Exception:
    """The error for a target the CasADi IK did not solve: unreachable, or a solver miss."""
    if candidates(target[None, :], leg).within_limits.any():
        return SolverError(
            f"leg {leg.name}, sample {sample}: the CasADi IK found no pose for target "
            f"({target[0]:.3f}, {target[1]:.3f}, {target[2]:.3f}) mm although the geometric "
            "IK has one inside the limits")
    return unreachable_error(target, leg, sample)
