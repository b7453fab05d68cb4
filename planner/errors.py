"""Errors raised by the planner: unreachable targets, infeasible timing, servo limits."""

from __future__ import annotations

from gaits.infra.errors import HexaplanError, InputError, SpecError

__all__ = ["HexaplanError", "InputError", "SpecError", "UnreachableTargetError", "TimingError",
           "CycleTooShortError", "ServoLimitError", "SolverError", "FrameDataError"]


class UnreachableTargetError(HexaplanError):
    """A foot target no joint solution reaches inside the joint limits.

    Attributes:
        leg: leg name.
        sample: index of the target in its IK sample sequence.
        target_mm: (x, y, z) in the leg frame [mm].
        reason: ``too far``, ``too close`` or ``outside joint limits``.
        reach_mm: (min, max) distance from the femur joint the leg can reach [mm].
        distance_mm: femur-joint-to-foot distance of the target [mm].
        off_by: how far outside: mm for reach, degrees for joint limits.
        key: the spec key that put the target out of reach, where known (its line and
            column then lead the message).

    """

    def __init__(self, leg: str, sample: int, target_mm: tuple[float, float, float],
                 reason: str, reach_mm: tuple[float, float], distance_mm: float,
                 off_by: float, detail: str = "") -> None:
        self.leg = leg
        self.sample = sample
        self.target_mm = target_mm
        self.reason = reason
        self.reach_mm = reach_mm
        self.distance_mm = distance_mm
        self.off_by = off_by
        self.detail = detail
        self.key: str | None = None
        x, y, z = target_mm
        unit = "deg" if reason == "outside joint limits" else "mm"
        extra = f" ({detail})" if detail else ""
        super().__init__(
            f"leg {leg}, sample {sample}: target ({x:.3f}, {y:.3f}, {z:.3f}) mm (leg frame) "
            f"is {reason}: femur-to-foot distance {distance_mm:.3f} mm, reach "
            f"[{reach_mm[0]:.3f}, {reach_mm[1]:.3f}] mm, off by {off_by:.3f} {unit}{extra}")


class TimingError(HexaplanError):
    """The requested timing cannot be met, or the time parameterisation failed."""


class CycleTooShortError(TimingError):
    """A fixed cycle shorter than the shortest the servo limits allow at its stride.

    Attributes: ``cycle_s`` (the cycle asked), ``shortest_s`` (the shortest feasible at
    the acceleration share it was timed with) [s].
    """

    def __init__(self, message: str, cycle_s: float, shortest_s: float) -> None:
        self.cycle_s, self.shortest_s = cycle_s, shortest_s
        super().__init__(message)


class ServoLimitError(HexaplanError):
    """A planned trajectory asks a servo for more than its limits allow."""


class SolverError(HexaplanError):
    """A numerical backend failed or returned an answer that did not verify."""


class FrameDataError(InputError):
    """A frames file (CSV) or an export folder is malformed: file, line, column, key."""
