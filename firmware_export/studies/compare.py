"""Compare the CasADi plan with the paper's geometric IK on the same foot targets."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from firmware_export.rounding.modes import ROUNDING
from firmware_export.rounding.quantise import LegQuantisation, quantise
from planner.ik import geometric_ik
from planner.ik.joint_path import JointPath, joint_path, standing_angles
from planner.model.kinematics import body_to_leg
from planner.walk import Walk

if TYPE_CHECKING:
    from firmware_export.export import Export

Array = npt.NDArray[np.float64]


@dataclass(frozen=True)
class JointDifference:
    """Largest |CasADi - geometric| of one joint and where it occurs."""

    leg: str
    joint: str
    max_diff_rad: float
    segment: str
    sample: int


@dataclass(frozen=True)
class Comparison:
    """Result of :func:`compare_walk`.

    Attributes:
        differences: per joint, robot-file order (samples where both methods solved).
        geometric_failed: leg -> [(segment, sample)] with no geometric solution.
        other_branch: leg -> [(segment, sample)] where the geometric method chose another
            branch than the plan's.
        branch_changes: leg -> [(segment, sample)] where the plan's branch differs from
            the sample before.
        quantisation: rounding mode -> per-leg foot and joint errors on the plan's samples.
        angles_casadi, angles_geometric: segment -> (n, 18) angles [rad] (NaN: failed).
        phase: segment -> (n,) gait phases.
    """

    differences: tuple[JointDifference, ...]
    geometric_failed: dict[str, list[tuple[str, int]]]
    other_branch: dict[str, list[tuple[str, int]]]
    branch_changes: dict[str, list[tuple[str, int]]]
    quantisation: dict[str, tuple[LegQuantisation, ...]]
    angles_casadi: dict[str, Array]
    angles_geometric: dict[str, Array]
    phase: dict[str, Array]

    def as_dict(self) -> dict[str, Any]:
        """Plain data for ``compare.json``."""
        return {
            "joints": [{"leg": d.leg, "joint": d.joint,
                        "max_diff_rad": float(f"{d.max_diff_rad:.3e}"),
                        "segment": d.segment, "sample": d.sample} for d in self.differences],
            "max_diff_rad": float(f"{max(d.max_diff_rad for d in self.differences):.3e}"),
            "geometric_failed": _lists(self.geometric_failed),
            "other_branch": _lists(self.other_branch),
            "branch_changes": _lists(self.branch_changes),
            "quantisation": {mode: [{"leg": e.leg, "foot_worst_mm": round(e.foot_worst_mm, 6),
                                     "foot_mean_mm": round(e.foot_mean_mm, 6),
                                     "joint_worst_deg": round(e.joint_worst_deg, 6),
                                     "joint_mean_deg": round(e.joint_mean_deg, 6)}
                                    for e in errs]
                             for mode, errs in self.quantisation.items()},
        }


def _lists(frames: dict[str, list[tuple[str, int]]]) -> dict[str, list[list[Any]]]:
    return {leg: [list(f) for f in fs] for leg, fs in frames.items()}


def _branch_of(angles: Array, cands: geometric_ik.Candidates) -> npt.NDArray[np.int64]:
    """Index of the candidate branch nearest each row of (n, 3) angles (-1 if none)."""
    d = np.sum(geometric_ik.wrap_angle(cands.angles_rad - angles[:, None, :]) ** 2, axis=-1)
    d = np.where(cands.reachable, d, np.inf)
    best = np.argmin(d, axis=1)
    return np.where(np.isfinite(d.min(axis=1)), best, -1)


def compare_walk(walk: Walk, jpath: JointPath | None = None) -> Comparison:
    """Run the geometric IK on the plan's foot targets and compare (see :class:`Comparison`)."""
    robot = walk.robot
    jp = jpath or joint_path(robot, walk.feet)
    feet = {p.segment: p for p in walk.feet.segments}
    previous = standing_angles(robot)
    cas: dict[str, Array] = {}
    geo: dict[str, Array] = {}
    phases: dict[str, Array] = {}
    failed: dict[str, list[tuple[str, int]]] = {leg.name: [] for leg in robot.legs}
    other: dict[str, list[tuple[str, int]]] = {leg.name: [] for leg in robot.legs}
    changes: dict[str, list[tuple[str, int]]] = {leg.name: [] for leg in robot.legs}
    last_branch = {leg.name: -2 for leg in robot.legs}
    for seg in jp.segments:
        path = feet[seg.segment]
        n = seg.phase.shape[0]
        targets_body = path.feet_mm if n == path.feet_mm.shape[0] else \
            np.concatenate([path.feet_mm, path.feet_mm[:1]], axis=0)
        g = np.full((n, 18), np.nan)
        for i, leg in enumerate(robot.legs):
            cols = slice(3 * i, 3 * i + 3)
            targets = body_to_leg(targets_body[:, i], leg)
            sol = geometric_ik.solve(targets, leg, previous[cols], strict=False)
            g[:, cols] = sol.angles_rad
            cands = geometric_ik.candidates(targets, leg)
            plan_branch = _branch_of(seg.angles_rad[:, cols], cands)
            failed[leg.name] += [(seg.segment, int(k)) for k in np.flatnonzero(~sol.ok)]
            other[leg.name] += [(seg.segment, int(k))
                                for k in np.flatnonzero(sol.ok & (sol.branch != plan_branch))]
            for sample in range(n):
                if last_branch[leg.name] not in (-2, int(plan_branch[sample])):
                    changes[leg.name].append((seg.segment, sample))
                last_branch[leg.name] = int(plan_branch[sample])
        previous = np.array(seg.angles_rad[-1])  # the plan chains each segment from the last
        cas[seg.segment] = np.asarray(seg.angles_rad)
        geo[seg.segment] = g
        phases[seg.segment] = np.asarray(seg.phase)
    diffs = []
    for j, joint in enumerate(robot.joints):
        best: tuple[float, str, int] = (-1.0, "cycle", 0)
        for name in cas:
            d = np.abs(geometric_ik.wrap_angle(cas[name][:, j] - geo[name][:, j]))
            d = np.where(np.isnan(d), -1.0, d)
            at = int(np.argmax(d))
            if d[at] > best[0]:
                best = (float(d[at]), name, at)
        diffs.append(JointDifference(joint.leg, joint.name, max(best[0], 0.0), best[1], best[2]))
    all_angles = np.concatenate([cas[s.segment] for s in jp.segments], axis=0)
    quant = {mode: quantise(all_angles, robot, mode).errors for mode in ROUNDING}
    return Comparison(tuple(diffs), failed, other, changes, quant, cas, geo, phases)


@dataclass(frozen=True)
class CompareStudy:
    """What ``hexaplan compare`` reports and writes.

    Attributes:
        comparison: the CasADi plan against the geometric IK on its foot targets.
        exported: the plan exported with ``limits`` rounding (maybe re-timed).
        data: ``compare.json``'s content (the comparison and every rounding of the frames).
        files: ``compare.json`` and ``compare.png``.
    """

    comparison: Comparison
    exported: Export
    data: dict[str, Any]
    files: dict[str, bytes]


def compare_study(walk: Walk) -> CompareStudy:
    """Plan ``walk``, compare its IK with the geometric IK, and round its frames every way."""
    from firmware_export.export import export_walk, rounding_comparison
    from firmware_export.studies.study_plots import compare_png
    from gaits.infra.output_folder import json_file
    from planner.plan import plan_walk

    plan = plan_walk(walk)
    cmp = compare_walk(walk, plan.joints)  # the plan's IK, solved once
    data = cmp.as_dict()
    exported = export_walk(plan)
    data["frame_rounding"] = {
        "acceleration_share": round(exported.plan.accel_share, 6),
        "modes": rounding_comparison(exported.plan, exported.quantised)}
    files = {"compare.json": json_file(data),
             "compare.png": compare_png(cmp, walk.robot, walk.spec.name)}
    return CompareStudy(cmp, exported, data, files)
