"""The 18-joint path of a walk: CasADi IK of every foot sample, legs in robot-file order."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from gaits.infra.errors import option
from gaits.trajectory import FootPath, FootTrajectory
from planner.errors import UnreachableTargetError
from planner.ik import casadi_ik
from planner.model.kinematics import body_to_leg, fk_body
from planner.model.robot import Robot

Array = npt.NDArray[np.float64]
Progress = Callable[[str], None]


@dataclass(frozen=True)
class JointSegment:
    """IK of one segment of the walk.

    Attributes:
        segment: ``start``, ``cycle`` or ``stop``.
        phase: (n,) gait phase of the samples; the cycle's last sample is phase 1 (= 0).
        angles_rad: (n, 18) joint angles [rad], legs in robot-file order, joints coxa,
            femur, tibia.
        residual_mm: (n, 6) forward-kinematics residual of each foot [mm].
        deviations: (leg, sample, residual_mm) of unreachable targets given the nearest
            reachable pose (only when asked for).
    """

    segment: str
    phase: Array
    angles_rad: Array
    residual_mm: Array
    deviations: tuple[tuple[str, int, float], ...] = ()


@dataclass(frozen=True)
class JointPath:
    """The walk's joint path: the start transition, one periodic cycle, the stop transition."""

    cycle: JointSegment
    start: JointSegment | None
    stop: JointSegment | None

    @property
    def segments(self) -> tuple[JointSegment, ...]:
        """Segments in playing order (the cycle once)."""
        return tuple(s for s in (self.start, self.cycle, self.stop) if s is not None)

    @property
    def deviations(self) -> tuple[tuple[str, str, int, float], ...]:
        """(segment, leg, sample, residual_mm) of targets given the nearest pose."""
        return tuple((seg.segment, leg, k, r) for seg in self.segments
                     for leg, k, r in seg.deviations)

    @property
    def max_residual_mm(self) -> float:
        """Largest IK residual over every sample [mm]."""
        return float(max(np.max(s.residual_mm) for s in self.segments))


def solve_segment(robot: Robot, name: str, phase: Array, feet_body: Array,
                  previous: Array, nearest: bool = False) -> JointSegment:
    """IK of one segment's (n,) phases and (n, 6, 3) body-frame feet [mm], from ``previous``."""
    angles = np.empty((phase.shape[0], 18))
    residual = np.empty((phase.shape[0], 6))
    deviations: list[tuple[str, int, float]] = []
    for i, leg in enumerate(robot.legs):
        targets = body_to_leg(feet_body[:, i, :], leg)
        try:
            res = casadi_ik.solve_sequence(targets, leg, previous[3 * i:3 * i + 3],
                                           nearest=nearest)
        except UnreachableTargetError as err:
            where = f"{name} segment, phase {phase[err.sample]:.4f}"
            detail = f"{err.detail}; {where}" if err.detail else where
            raise UnreachableTargetError(
                err.leg, err.sample, err.target_mm, err.reason, err.reach_mm, err.distance_mm,
                err.off_by,
                detail + f"; {option('nearest_reachable')} plans the nearest pose instead"
            ) from err
        deviations += [(leg.name, k, r) for k, r in res.deviations]
        angles[:, 3 * i:3 * i + 3] = res.angles_rad
        residual[:, i] = np.linalg.norm(fk_body(res.angles_rad, leg) - feet_body[:, i], axis=1)
    for a in (phase, angles, residual):
        a.setflags(write=False)
    return JointSegment(name, phase, angles, residual, tuple(deviations))


def _with_end(path: FootPath) -> tuple[Array, Array]:
    phase = np.append(path.phase, 1.0)
    feet = np.concatenate([path.feet_mm, path.feet_mm[:1]], axis=0)
    return phase, feet


def standing_angles(robot: Robot) -> Array:
    """(18,) the robot's standing pose [rad] (geometric IK, nearest zero).

    These are the "previous" angles of a walk's first step; a leg whose standing foot is
    out of its limits gets zero angles moved into its limits.
    """
    from planner.ik import geometric_ik

    out = np.empty(18)
    for i, leg in enumerate(robot.legs):
        sol = geometric_ik.solve(robot.standing_foot_leg_mm()[None], leg, strict=False)
        q = sol.angles_rad[0] if sol.ok[0] else np.clip(np.zeros(3), leg.lower_rad,
                                                       leg.upper_rad)
        out[3 * i:3 * i + 3] = q
    return out


def joint_path(robot: Robot, feet: FootTrajectory, progress: Progress | None = None,
               nearest: bool = False) -> JointPath:
    """IK of every sample of ``feet``, each leg's step nearest its previous one.

    Args:
        robot: the robot.
        feet: the sampled foot trajectories.
        progress: called with a short message per stage.
        nearest: give unreachable targets the nearest reachable pose and list them in
            ``deviations`` instead of raising.

    Raises:
        UnreachableTargetError: a foot target no pose inside the limits reaches; its
            ``sample`` is the sample index within its segment (named in the message).
    """
    report = progress or (lambda _msg: None)
    previous = standing_angles(robot)
    start = None
    if feet.start is not None:
        report(f"IK: start transition, {len(feet.start.phase)} samples x 6 legs")
        start = solve_segment(robot, "start", feet.start.phase, feet.start.feet_mm, previous,
                              nearest)
        previous = np.array(start.angles_rad[-1])
    report(f"IK: cycle, {len(feet.cycle.phase)} samples x 6 legs")
    phase, feet_c = _with_end(feet.cycle)
    cycle = solve_segment(robot, "cycle", phase, feet_c, previous, nearest)
    stop = None
    if feet.stop is not None:
        report(f"IK: stop transition, {len(feet.stop.phase)} samples x 6 legs")
        stop = solve_segment(robot, "stop", feet.stop.phase, feet.stop.feet_mm,
                      np.array(cycle.angles_rad[-1]), nearest)
    return JointPath(cycle, start, stop)
