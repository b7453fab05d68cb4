"""One candidate of a tune: a full plan and export with every check, and what binds.

A candidate passes when its spec plans (reach, joint limits, servo speed and
acceleration, static stability), its frames round for the chosen target with every servo
limit kept (``limits`` rounding, re-planned as ``export`` does), its clearances and
torques pass the robot's ``safety`` section, and its least stability margin is at least
the tune's minimum. Its speed is then the exported plan's: stride / cycle time (mm/s),
or yaw per cycle / cycle time for a turn (deg/s).

The export only ever lengthens the planned cycle (it re-plans at lower acceleration
shares), so the planned speed bounds the exported one from above. Given a ``floor`` (the
best speed a search has proven so far), a candidate that plans but whose planned speed
is no more than the floor is not exported: it cannot be faster than the best, and it is
an *unproven* :class:`Evaluation` (``feasible`` False, ``constraint`` :data:`UNPROVEN`,
``bound`` its planned speed), never a passing one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from firmware_export.errors import (
    FlashBudgetError,
    NotWorthRoundingError,
    PulseRangeError,
    QuantisedLimitError,
    RoundingInfeasibleError,
)
from firmware_export.export import export_walk
from firmware_export.tuning.space import TuneSpace
from gaits.infra.disk_cache import DiskCache, content_digest
from gaits.infra.errors import HexaplanError
from gaits.infra.yaml_source import YamlDocument
from gaits.spec import GaitSpec, build_gait_spec
from gaits.trajectory import StabilityError, foot_trajectory
from planner.checks.check import CheckError
from planner.errors import ServoLimitError, TimingError, UnreachableTargetError
from planner.plan import Plan, plan_walk
from planner.speed_envelope import robot_digest
from planner.walk import Walk, geometry

__all__ = ["Evaluation", "Evaluator", "constraint_of", "UNPROVEN"]

#: The constraint of a candidate not exported: its planned speed cannot beat the floor.
UNPROVEN = "no faster than the best"


@dataclass(frozen=True)
class Evaluation:
    """What one candidate planned to.

    Attributes:
        values: the candidate's key values (on their grids), in the space's key order.
        feasible: every check passed.
        speed: mean body speed (mm/s, or deg/s for a turn); None if not feasible.
        cycle_time_s: the exported plan's cycle [s]; None if it did not plan.
        constraint: what binds: for a passing candidate the servo limit that sets its
            cycle (e.g. ``RF tibia acceleration``); otherwise the check that failed
            (e.g. ``swing-foot ground clearance``, ``LM femur torque``, ``reach of LF``).
        detail: the failing check's message (empty for a passing candidate).
        margin_mm: least static stability margin [mm]; None if the feet did not plan.
        bound: the planned speed before the export (an upper bound of ``speed``; mm/s or
            deg/s); None if the candidate did not plan or was not asked for it.
        rung: the exported plan's rung of the acceleration-share ladder
            (:mod:`firmware_export.share_ladder`); None if not exported.
        galloped: the export galloped down the ladder from a hint (not yet what
            ``export``, walking it, makes of the candidate).
    """

    values: tuple[float, ...]
    feasible: bool
    speed: float | None
    cycle_time_s: float | None
    constraint: str
    detail: str
    margin_mm: float | None
    bound: float | None = None
    rung: int | None = None
    galloped: bool = False

    @property
    def unproven(self) -> bool:
        """Planned, not exported: its planned speed was no more than the search's best."""
        return self.constraint == UNPROVEN

    def record(self, names: tuple[str, ...]) -> dict[str, Any]:
        """As plain data (``tune.json``)."""
        return {"values": dict(zip(names, self.values, strict=True)),
                "feasible": self.feasible,
                "speed": None if self.speed is None else round(self.speed, 6),
                "cycle_time_s": None if self.cycle_time_s is None else round(
                    self.cycle_time_s, 6),
                "binding": self.constraint, "detail": self.detail,
                "min_stability_margin_mm": None if self.margin_mm is None else round(
                    self.margin_mm, 6)}


def constraint_of(err: HexaplanError) -> str:
    """The constraint a failed candidate broke, in a few words."""
    if isinstance(err, CheckError):
        return err.constraint
    if isinstance(err, UnreachableTargetError):
        return f"reach of {err.leg} ({err.reason})"
    if isinstance(err, StabilityError):
        return "static stability"
    if isinstance(err, (ServoLimitError, QuantisedLimitError, RoundingInfeasibleError)):
        return "servo limits after rounding"
    if isinstance(err, PulseRangeError):
        return "servo pulse range"
    if isinstance(err, FlashBudgetError):
        return "target memory"
    if isinstance(err, TimingError):
        return "timing"
    return "planning"


class Evaluator:
    """Plans candidates of one :class:`TuneSpace` for one target (picklable: fork-safe).

    Results are kept in the planning cache (``$XDG_CACHE_HOME/hexaplan``) by the
    candidate's spec data, robot, target, minimum margin and rung hint, unless ``cache``
    is None. ``rung_hint``: the ladder's rung where the search's candidates tend to round
    (its start's): each export gallops from there instead of walking the ladder from the
    top (:mod:`firmware_export.share_ladder`; the search proves the plan it keeps by the
    walk, :func:`~firmware_export.tuning.tuner.proven_best`).
    """

    def __init__(self, space: TuneSpace, source: Path | None, target: str,
                 min_margin_mm: float, cache: DiskCache | None,
                 rung_hint: int | None = None) -> None:
        self.space, self.source, self.target = space, source, target
        self.min_margin_mm = min_margin_mm
        self.cache = cache
        self.rung_hint = rung_hint
        controllers = space.robot.controllers      # the targets' grids depend on them
        self._robot_key = content_digest(robot_digest(space.robot),
                                         controllers.data if controllers else None)

    def hinted(self, rung: int | None) -> Evaluator:
        """The same evaluator, galloping from ``rung`` (None: walking the ladder)."""
        return Evaluator(self.space, self.source, self.target, self.min_margin_mm,
                         self.cache, rung)

    def __call__(self, x: tuple[float, ...], floor: float | None = None) -> Evaluation:
        """Plan the candidate ``x`` (already on the grids) and check it.

        ``floor``: the best speed proven so far; a candidate whose planned speed is at
        most this is not exported (an unproven evaluation, see the module).
        """
        data = self.space.variant(x)
        key = content_digest("tune-candidate", data, self._robot_key, self.target,
                             self.min_margin_mm, str(self.source), self.rung_hint)
        planned = content_digest("tune-planned", key)
        if self.cache is not None:
            hit = self.cache.get("tune", key, Evaluation)
            if isinstance(hit, Evaluation) and hit.values == tuple(x):
                return hit
            bound = self.cache.get("tune", planned, Evaluation)
            if isinstance(bound, Evaluation) and bound.values == tuple(x) and \
                    floor is not None and (bound.bound or 0.0) <= floor + 1e-9:
                return bound
        result = self._plan(tuple(x), data, floor)
        if self.cache is not None:
            self.cache.put("tune", planned if result.unproven else key, result)
        return result

    def _plan(self, x: tuple[float, ...], data: dict[str, Any], floor: float | None
              ) -> Evaluation:
        margin: float | None = None
        cycle: float | None = None
        bound: float | None = None
        robot = self.space.robot
        try:
            spec = build_gait_spec(YamlDocument(data, self.source, {}))
            feet = foot_trajectory(geometry(spec, robot), spec.samples_per_cycle,
                                   spec.require_static_stability, spec.name)
            margin = float(feet.min_margin_mm)
            plan = plan_walk(Walk(spec, robot, feet), safety=floor is None, hint=False)
            size = self._size(spec)
            bound = size / float(plan.timing.cycle_time_s)
            if floor is not None and bound <= floor + 1e-9:
                return _unproven(x, float(plan.timing.cycle_time_s), bound, floor, margin)

            def worth(replanned: Plan) -> bool:
                # a re-plan only lengthens the cycle: once it cannot beat the floor, stop
                return floor is None or size / float(replanned.timing.cycle_time_s) \
                    > floor + 1e-9

            exported = export_walk(plan.with_safety(), (self.target,), worth=worth,
                                   first_rung=self.rung_hint)
        except NotWorthRoundingError as stop:
            return _unproven(x, stop.cycle_time_s, size / stop.cycle_time_s, floor or 0.0,
                             margin)
        except HexaplanError as err:
            return Evaluation(x, False, None, cycle, constraint_of(err), Exception.__str__(err),
                              margin, bound)
        cycle = float(exported.plan.timing.cycle_time_s)
        if margin < self.min_margin_mm:
            return _thin(x, cycle, margin, bound, self.min_margin_mm)
        joint, quantity, _ = exported.plan.timing.binding
        return Evaluation(x, True, size / cycle, cycle,
                          f"{joint.replace('_', ' ')} {quantity}", "", margin, bound,
                          exported.rung, self.rung_hint is not None)

    def _size(self, spec: GaitSpec) -> float:
        """The stride a cycle: mm, or deg for a turn on the spot."""
        twist = spec.twist_per_cycle
        return math.degrees(abs(float(twist[2]))) if self.space.turn else \
            math.hypot(float(twist[0]), float(twist[1]))


def _unproven(x: tuple[float, ...], cycle: float, bound: float, floor: float,
              margin: float | None) -> Evaluation:
    """A candidate not exported: its speed at ``cycle`` is ``bound``, at most ``floor``."""
    return Evaluation(x, False, None, cycle, UNPROVEN,
                      f"planned (or re-planned for rounding) at {bound:.3f} with a {cycle:g} s "
                      f"cycle; the best so far passes at {floor:.3f}", margin, bound)


def _thin(x: tuple[float, ...], cycle: float, margin: float, bound: float, least: float
          ) -> Evaluation:
    """A candidate whose least stability margin [mm] is below ``least``."""
    return Evaluation(x, False, None, cycle, "stability margin",
                      f"least stability margin {margin:.2f} mm; expected at least "
                      f"{least:g} mm", margin, bound)
