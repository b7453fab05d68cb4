"""The torque check: no servo asked for more than its stall torque x the safety factor.

Quasi-static torques (:mod:`planner.checks.torques`) at every frame, from the planned
contacts and the body's "up" at each frame; the allowed torque is each joint's servo
``stall_torque_nm`` x the robot file's ``safety.torque_safety_factor``.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from planner.checks.check import Check, CheckError, CheckResult, Motion
from planner.checks.torques import joint_torques

__all__ = ["TorqueError", "TorqueLimit"]


class TorqueError(CheckError):
    """A quasi-static pose asks a servo for more than its stall torque x safety factor.

    Attributes: ``joint`` (``LF_femur``), ``frame``, ``torque_nm``, ``limit_nm``.
    """

    check = "torque"

    def __init__(self, joint: str, frame: int, torque_nm: float, limit_nm: float,
                 segment: str = "", index_name: str = "frame") -> None:
        self.joint, self.frame, self.torque_nm, self.limit_nm = joint, frame, torque_nm, limit_nm
        self.constraint = f"{joint.replace('_', ' ')} torque"
        where = f" ({segment} segment)" if segment else ""
        super().__init__(f"torque: {joint} needs {torque_nm:.3f} N m at {index_name} {frame}"
                         f"{where}; "
                         f"expected at most {limit_nm:.3f} N m (stall torque x "
                         f"safety.torque_safety_factor)")


class TorqueLimit(Check):
    """Each joint's quasi-static torque within its servo's allowed torque."""

    name: ClassVar[str] = "torque"
    needs: ClassVar[frozenset[str]] = frozenset({"contact"})

    def run(self, motion: Motion) -> CheckResult:
        """Peak per joint: (frame, torque [N m], fraction of the allowed torque).

        The worst joint past its limit is the finding; ``data["torque_nm"]`` holds the
        (n, 18) torques [N m].
        """
        robot = motion.robot
        torque = joint_torques(np.asarray(motion.angles_rad), np.asarray(motion.known("contact")),
                               robot, np.asarray(motion.up_body))
        limit = np.array([j.servo.stall_torque_nm for j in robot.joints]) * \
            robot.safety.torque_safety_factor
        peak = {}
        for j, joint in enumerate(robot.joints):
            k = int(np.argmax(np.abs(torque[:, j])))
            peak[joint.label] = (k, float(abs(torque[k, j])), float(abs(torque[k, j]) / limit[j]))
        worst = max(peak, key=lambda lab: peak[lab][2])
        findings: tuple[CheckError, ...] = ()
        if peak[worst][2] > 1.0:
            k, tau, _ = peak[worst]
            j = [jt.label for jt in robot.joints].index(worst)
            findings = (TorqueError(worst, k, tau, float(limit[j]), motion.segment_at(k),
                                    motion.index_name),)
        torque.setflags(write=False)
        return CheckResult(self.name, peak, findings, {"torque_nm": torque})
