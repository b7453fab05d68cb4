"""Safety of frames that reach a robot: the checks every path runs, and their report.

:data:`SAFETY_CHECKS` is the one list (:mod:`planner.checks.check`): leg and body
clearance, swing-foot ground clearance (:mod:`planner.checks.clearance`) and quasi-static
torque (:mod:`planner.checks.torque_limit`). Walks (:func:`planner.plan.plan_safety`),
library segments and sequences (:mod:`planner.library.library_safety`), tuning candidates
(through their plans) and ``play``/``check`` of an export folder (the checks its frames
have what they need for) all run it through :func:`check_safety`.

Torque model: the robot's weight (body and legs, ``g`` = 9.81 m/s²) is shared among the
feet on the ground by the least-norm force split that balances force and moment about
the centre of mass; where that asks a foot to pull or to slip beyond ``friction``, the
split is solved again with non-negative normal forces inside the friction pyramid
(SLSQP). Each joint's torque is ``J^T f`` of its foot force plus its links' own weight
(coxa 20 %, femur and tibia 40 % of the leg mass, at the link midpoints), in N m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from planner.checks.check import Check, Motion, run_checks
from planner.checks.clearance import (
    NEIGHBOURS,
    ClearanceError,
    GroundClearance,
    LegClearance,
    box_distance,
    segment_distance,
)
from planner.checks.torque_limit import TorqueError, TorqueLimit

__all__ = ["NEIGHBOURS", "ClearanceError", "TorqueError", "SafetyReport", "SAFETY_CHECKS",
           "segment_distance", "box_distance", "check_safety", "safety_summary"]

Array = npt.NDArray[np.float64]

#: The checks every path to a robot runs, in order (a new check: one module, one entry).
SAFETY_CHECKS: tuple[Check, ...] = (LegClearance(), GroundClearance(), TorqueLimit())


@dataclass(frozen=True)
class SafetyReport:
    """Clearances [mm] (name -> smallest over the frames) and torques of a plan.

    Attributes:
        clearance_mm: ``LF-LM``, ``LF-body``, ``LF-ground`` ... -> least distance.
        torque_nm: (n, 18) quasi-static joint torques [N m], robot-file order; (0, 18)
            where the contacts were not known.
        peak: joint label -> (frame, torque [N m], fraction of the allowed torque).
        deviations: findings beyond the limits, listed (lenient plans).
        skipped: checks the frames did not have what they need for (e.g. ``torque``
            without contacts).
    """

    clearance_mm: dict[str, float]
    torque_nm: Array
    peak: dict[str, tuple[int, float, float]]
    deviations: tuple[str, ...]
    skipped: tuple[str, ...] = ()


def check_safety(motion: Motion, lenient: bool = False,
                 checks: tuple[Check, ...] | None = None) -> SafetyReport:
    """Every check of ``checks`` on ``motion``; a finding is raised, or listed if lenient.

    ``checks``: by default :data:`SAFETY_CHECKS` as it is when called.

    Raises:
        CheckError: the first finding (a :class:`ClearanceError`, a :class:`TorqueError`
            or another check's), unless ``lenient``.
    """
    results, skipped = run_checks(motion, SAFETY_CHECKS if checks is None else checks,
                                  lenient)
    clearance: dict[str, float] = {}
    for name in ("clearance", "ground clearance"):
        if name in results:
            clearance.update(results[name].figures)
    torque = results["torque"].data["torque_nm"] if "torque" in results else np.zeros((0, 18))
    peak = dict(results["torque"].figures) if "torque" in results else {}
    deviations = tuple(str(f) for r in results.values() for f in r.findings)
    return SafetyReport(clearance, np.asarray(torque), peak, deviations, skipped)


def safety_summary(report: SafetyReport) -> dict[str, Any]:
    """A report's figures as plain data (``summary.json``).

    Least clearances [mm] (None: never met, e.g. a foot that never swings), peak torques
    and the listed deviations.
    """
    return {
        "min_clearance_mm": {k: round(v, 3) if math.isfinite(v) else None
                             for k, v in report.clearance_mm.items()},
        "peak_torque": {lab: {"frame": k, "torque_nm": round(t, 6),
                              "fraction_of_allowed": round(f, 6)}
                        for lab, (k, t, f) in report.peak.items()},
        "safety_deviations": list(report.deviations)}
