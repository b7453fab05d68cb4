"""Export a plan as firmware data: quantise, re-check, lay out, write every target."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from firmware_export.errors import (
    NotWorthRoundingError,
    QuantisedLimitError,
    RoundingInfeasibleError,
)
from firmware_export.manifest import FORMAT_VERSION, quantisation_rows, sha256_hex, table_manifest
from firmware_export.memory import TargetMemory
from firmware_export.rounding.modes import SEQUENCE_ROUNDING
from firmware_export.rounding.quantise import Feasible, Quantised, limits_feasible, quantise
from firmware_export.share_ladder import (
    MIN_ACCEL_SHARE,
    REPLAN_FACTOR,
    Rung,
    gallop,
    last_rung,
    rung_share,
)
from firmware_export.table import FrameTable, frame_layout, frame_table, walk_segments
from firmware_export.target_run import resolve_targets
from firmware_export.target_tables import Rounded, TargetTable
from firmware_export.targets.base import PlannedFrames
from gaits.infra.errors import HexaplanError, option
from gaits.infra.output_folder import json_file
from gaits.infra.version import hexaplan_version
from gaits.spec import errors_name
from planner.checks.servo_limits import CheckReport, check_frames, quantisation_allowance
from planner.model.robot import Robot
from planner.plan import Plan, loop_frames, plan_safety, retime
from planner.walk import Walk

__all__ = ["FORMAT_VERSION", "Export", "check_targets", "export_walk", "build_export",
           "rounding_comparison", "hexaplan_version", "DEFAULT_FLASH_RESERVE",
           "REPLAN_FACTOR", "MIN_ACCEL_SHARE"]
#: Flash kept free for the player firmware by default [bytes].
DEFAULT_FLASH_RESERVE = 8192


@dataclass(frozen=True)
class Export:
    """An export ready to write.

    Attributes:
        files: file name -> bytes.
        quantised: the quantised frames.
        table: the channel-ordered frame table.
        check: servo-limit check of the quantised frames.
        manifest: the manifest as plain data.
        plan: the plan exported (re-timed when ``limits`` rounding needed room).
        rung: its rung of the acceleration-share ladder (0: the plan as given;
            :mod:`firmware_export.share_ladder`).
    """

    files: dict[str, bytes]
    quantised: Quantised
    table: FrameTable
    check: CheckReport
    manifest: dict[str, Any]
    plan: Plan
    rung: int = 0


def _uniform_pulse_model(plan: Plan) -> None:
    models = {(j.servo.pulse_min_us, j.servo.step_us, j.servo.steps)
              for j in plan.walk.robot.joints}
    if len(models) != 1:
        raise HexaplanError(f"{plan.walk.robot.name}: the 18 servos use {len(models)} pulse "
                            "models; expected one shared pulse_min_us, step_us and steps "
                            "for a firmware frame table")




def check_targets(walk: Walk, targets: tuple[str, ...]) -> None:
    """Refuse, before any planning, what an export of ``walk`` for ``targets`` would.

    Unknown targets, a target that plays a library, two targets of one manifest section,
    and a controller that cannot drive the robot; each error names the spec file first.
    """
    with errors_name(walk.spec):
        resolve_targets(targets, walk.robot).check_controllers(walk.robot)


def export_walk(plan: Plan, targets: tuple[str, ...] = ("pic18",), rounding: str = "limits",
                flash_reserve_bytes: int = DEFAULT_FLASH_RESERVE,
                spec_label: str | None = None, allow_quantisation: bool = False,
                progress: Callable[[str], None] | None = None,
                worth: Callable[[Plan], bool] | None = None,
                first_rung: int | None = None) -> Export:
    """:func:`build_export`, re-planning down the acceleration-share ladder as needed.

    When ``limits`` rounding finds no solution (:mod:`firmware_export.share_ladder`):
    without ``first_rung`` the ladder is walked from the plan itself, each re-plan timed
    with :data:`REPLAN_FACTOR` of the previous one's share, down to
    :data:`MIN_ACCEL_SHARE`: the first that rounds is exported (the highest share). With
    it (a tune's hint), :func:`~firmware_export.share_ladder.gallop` searches from that
    rung. The share used and the re-plan are in the manifest (``acceleration_share``,
    ``replanned``), the export's ``plan`` and ``rung``. Never silent: without a solution
    the last error is raised. ``worth`` says of each re-plan, before it is rounded,
    whether it is worth rounding (a tune's candidate whose re-planned cycle can no longer
    win is not): one that is not, where no rung above it rounds, raises
    :class:`~firmware_export.errors.NotWorthRoundingError`.
    """
    report = progress or (lambda _msg: None)
    first = plan.accel_share
    plans: dict[int, Plan] = {0: plan}
    errors: list[RoundingInfeasibleError] = []
    built: dict[int, Export] = {}
    probed: dict[int, Feasible] = {}

    def rung_plan(k: int) -> Plan:
        if k not in plans:
            if first_rung is None:               # the walk: from the last re-plan's share
                share = plans[k - 1].accel_share * REPLAN_FACTOR
            else:
                share = rung_share(first, k)
            if errors:
                err = errors[-1]
                report(f"rounding: {err.leg}: no rounding within the limits at "
                       f"{plans[max(j for j in plans if j < k)].accel_share:.3f} of the "
                       f"acceleration limits; re-planning at {share:.3f}")
            plans[k] = retime(plan, share, progress, safety=False)
        return plans[k]

    def probe(k: int) -> Rung:
        # ``limits`` rounding's first pass on the robot's grid, from the leg that failed
        # last (the gallop's probe; another mode always rounds)
        current = rung_plan(k)
        if k and worth is not None and not worth(current):
            return Rung.NOT_WORTH
        if k in probed or rounding != "limits":
            return Rung.ROUNDS
        try:
            with errors_name(current.walk.spec):
                probed[k] = limits_feasible(current.frames.angles_rad, current.walk.robot,
                                            frame_layout(current),
                                            errors[-1].leg if errors else None)
        except RoundingInfeasibleError as err:
            errors.append(err)
            return Rung.FAILS
        return Rung.ROUNDS

    def attempt(k: int) -> Rung:
        # the probe, then the whole build: a target's own grid may still find no rounding
        state = probe(k)
        if state is not Rung.ROUNDS:
            return state
        found = probed.get(k)
        try:
            with errors_name(plans[k].walk.spec):
                built[k] = _build_export(plans[k], targets, rounding, flash_reserve_bytes,
                                         spec_label, allow_quantisation,
                                         first if k else None,
                                         None if found is None else found.quantised())
        except RoundingInfeasibleError as err:
            errors.append(err)
            return Rung.FAILS
        return Rung.ROUNDS

    last = last_rung(first)

    def more(k: int) -> bool:
        if first_rung is None:
            return rung_plan(k).accel_share * REPLAN_FACTOR >= MIN_ACCEL_SHARE
        return k < last

    found: int | None = 0
    state = Rung.FAILS
    if first_rung is not None:
        found, state = gallop(probe, first_rung, last)
    if first_rung is None or (found is not None and state is Rung.ROUNDS):
        # the walk from there: a target's own grid may still find no rounding
        k = found or 0
        state = attempt(k)
        while state is Rung.FAILS and more(k):
            k += 1
            state = attempt(k)
        found = k
    if found is not None and state is Rung.ROUNDS:
        return replace(built[found], rung=found)
    if found is not None and state is Rung.NOT_WORTH:
        raise NotWorthRoundingError(float(plans[found].timing.cycle_time_s))
    raise errors[-1]


def build_export(plan: Plan, targets: tuple[str, ...] = ("pic18",), rounding: str = "limits",
                 flash_reserve_bytes: int = DEFAULT_FLASH_RESERVE,
                 spec_label: str | None = None, allow_quantisation: bool = False,
                 replanned_from: float | None = None) -> Export:
    """Quantise a plan and render every requested target (nothing is written).

    The quantised frames are checked strictly against every servo limit; with
    ``allow_quantisation`` rounding noise of one step per frame (speed) and two steps per
    frame² (acceleration) is accepted and listed in the manifest. Every error names the
    spec file first.

    Raises:
        PulseRangeError: a pulse outside a servo's range.
        RoundingInfeasibleError: ``limits`` rounding found no solution (see
            :func:`export_walk`, which re-plans).
        QuantisedLimitError: quantised frames break a servo limit.
        FlashBudgetError: the table does not fit a requested target's memory budget.
    """
    with errors_name(plan.walk.spec):
        return _build_export(plan, targets, rounding, flash_reserve_bytes, spec_label,
                             allow_quantisation, replanned_from)


def rounding_comparison(plan: Plan, chosen: Quantised | None = None
                        ) -> dict[str, list[dict[str, Any]] | str]:
    """Every rounding mode on the plan's frames, per leg.

    Worst and mean joint and foot error and the peak quantised speed and acceleration as
    fractions of the limits. A mode that cannot round this plan gives the reason instead of rows.
    """
    robot = plan.walk.robot
    layout = frame_layout(plan)
    out: dict[str, list[dict[str, Any]] | str] = {}
    for mode in SEQUENCE_ROUNDING:
        try:
            q = chosen if chosen is not None and chosen.rounding == mode else quantise(
                plan.frames.angles_rad, robot, mode, layout)
        except HexaplanError as err:
            out[mode] = str(err)
            continue
        check = check_frames(q.angles_rad, robot, loop=loop_frames(plan.frames),
                             pulses_us=q.pulses_us)
        rows = []
        for i, e in enumerate(q.errors):
            cols = slice(3 * i, 3 * i + 3)
            rows.append({"leg": e.leg, "joint_worst_deg": round(e.joint_worst_deg, 6),
                         "joint_mean_deg": round(e.joint_mean_deg, 6),
                         "foot_worst_mm": round(e.foot_worst_mm, 6),
                         "foot_mean_mm": round(e.foot_mean_mm, 6),
                         "peak_speed_fraction": round(float(np.max(
                             check.peak_speed_ratio[cols])), 6),
                         "peak_accel_fraction": round(float(np.max(
                             check.peak_accel_ratio[cols])), 6)})
        out[mode] = rows
    return out


def _build_export(plan: Plan, targets: tuple[str, ...], rounding: str,
                  flash_reserve_bytes: int, spec_label: str | None,
                  allow_quantisation: bool, replanned_from: float | None,
                  quantised: Quantised | None = None) -> Export:
    """:func:`build_export`; ``quantised``: the frames' rounding, when already done."""
    _uniform_pulse_model(plan)
    robot = plan.walk.robot
    run = resolve_targets(targets, robot)
    spec = plan.walk.spec
    frames = plan.frames
    if rounding not in SEQUENCE_ROUNDING:
        raise HexaplanError(f"{option('rounding')}: got {rounding!r}; expected one of "
                            f"{', '.join(SEQUENCE_ROUNDING)}")
    q = quantised or quantise(frames.angles_rad, robot, rounding, frame_layout(plan))
    allowance = quantisation_allowance(robot) if allow_quantisation else {}
    check = check_frames(q.angles_rad, robot, loop=loop_frames(frames), pulses_us=q.pulses_us,
                         **allowance)
    if not check.ok:
        beyond = " beyond the quantisation allowance" if allow_quantisation else ""
        hint = "" if allow_quantisation else (
            f"; {option('rounding')} limits (the default) keeps them, or "
            f"{option('allow_quantisation')} accepts "
            "rounding noise of 1 step per frame and 2 steps per frame^2")
        raise QuantisedLimitError(
            f"{spec.name}: quantised ({rounding}) frames break {len(check.violations)} servo "
            f"limits{beyond}, first: {check.first()}{hint}")
    # the frames as played, not only as planned: clearance and torque of the steps
    plan_safety(plan.walk, replace(frames, angles_rad=q.angles_rad), plan.lenient)
    segments = walk_segments(plan)
    table = frame_table(spec.name, q.steps, robot, frames.loop_start, frames.loop_end,
                        *segments)
    layout, loop = frame_layout(plan), loop_frames(frames)

    def round_on(on_grid: Robot) -> Rounded:
        qt = quantise(frames.angles_rad, on_grid, rounding, layout)
        tol = quantisation_allowance(on_grid) if allow_quantisation else {}
        ct = check_frames(qt.angles_rad, on_grid, loop=loop, pulses_us=qt.pulses_us, **tol)
        if ct.ok:
            plan_safety(plan.walk, replace(frames, angles_rad=qt.angles_rad), plan.lenient)
        return Rounded.of(qt, ct, frame_table(spec.name, qt.steps, on_grid, frames.loop_start,
                                              frames.loop_end, *segments))

    tables = run.tables(robot, round_on, spec.name, allow_quantisation)
    plan = plan.with_safety()  # checked once, on the plan that is exported
    comparison = rounding_comparison(plan, q)
    version = hexaplan_version()
    source = spec_label or (spec.source.name if spec.source else spec.name)
    jobs = run.jobs(table, tables, robot, source, version, plan,
                    PlannedFrames(frames.angles_rad, frames.velocities_rad_s))
    memory = run.budgets(jobs, flash_reserve_bytes, table.frames)
    files = run.render(table, jobs, tables)
    extra = run.finish(jobs, files, flash_reserve_bytes, memory, table.frames)
    manifest = _manifest(plan, q, table, check, run.names, rounding, memory, source, version,
                         files, tables)
    manifest["acceleration_share"] = round(plan.accel_share, 6)
    manifest["replanned"] = None if replanned_from is None else {
        "from_acceleration_share": round(replanned_from, 6),
        "to_acceleration_share": round(plan.accel_share, 6),
        "cycle_time_s": round(plan.timing.cycle_time_s, 6),
        "reason": "no rounding to integer steps kept every servo limit at the first share"}
    manifest["quantised_check"]["allowance"] = allow_quantisation
    if not allow_quantisation:
        manifest["quantised_check"].pop("speed_allowance")
        manifest["quantised_check"].pop("acceleration_allowance")
    manifest["rounding_comparison"] = comparison
    manifest.update(extra)
    files["manifest.json"] = json_file(manifest)
    return Export(files, q, table, check, manifest, plan)


def _manifest(plan: Plan, q: Quantised, table: FrameTable, check: CheckReport,
              targets: tuple[str, ...], rounding: str, memory: dict[str, TargetMemory],
              source: str, version: str, files: dict[str, bytes],
              tables: dict[str, TargetTable]) -> dict[str, Any]:
    spec = plan.walk.spec
    spec_bytes = spec.source.read_bytes() if spec.source and spec.source.is_file() else b""
    out = table_manifest(plan.walk.robot, table, targets, rounding, memory, version, files,
                         tables)
    out["spec"] = {"name": spec.name, "file": source, "sha256": sha256_hex(spec_bytes)}
    out["quantisation"] = quantisation_rows(q)
    out["plan_deviations"] = {key: plan.summary()[key]
                              for key in ("ik_deviations", "limit_clamps", "warnings",
                                          "safety_deviations")}
    out["quantised_check"] = {
        "speed_allowance": "1 step per frame", "acceleration_allowance":
            "2 steps per frame^2",
        "peak_speed_fraction": round(float(np.max(check.peak_speed_ratio)), 6),
        "peak_accel_fraction": round(float(np.max(check.peak_accel_ratio)), 6)}
    return out
