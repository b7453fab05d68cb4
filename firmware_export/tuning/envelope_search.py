"""``envelope``: the highest speed a robot sustains at each heading, and turning on the spot.

For each heading (every ``heading_step_deg`` from forward, counter-clockwise) the robot's
template walk of the pattern (its standing height and feet, a 30 mm step, a fastest
cycle, static stability required, 4 cycles) is tuned as ``tune`` tunes a spec, with the
same keys, default bounds and seed (and :data:`DEFAULT_HEADING_BUDGET` plans unless told);
likewise a turn on the spot. Each search starts
from a 60 mm stride (12 deg for the turn), or 30 or 15 mm when that does not pass, and
its first population also holds the previous heading's optimum. A heading where no start
passes gets no speed, and why.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from firmware_export.tuning.tuner import (
    DEFAULT_MIN_MARGIN_MM,
    InfeasibleStartError,
    TuneResult,
    TuneSettings,
    tune_document,
)
from gaits.infra.errors import HexaplanError, option
from gaits.infra.yaml_source import YamlDocument
from gaits.patterns import BUILT_IN
from planner.model.robot import Robot, load_robot
from planner.speed_envelope import Envelope, EnvelopeEntry, robot_digest

__all__ = ["envelope", "EnvelopeSettings", "template", "MAX_ENVELOPE_PLANS", "Envelope"]

#: Candidate plans per heading unless told otherwise (each search also starts from the
#: previous heading's optimum, so it needs fewer than a tune from scratch).
DEFAULT_HEADING_BUDGET = 100
#: Most candidate plans one envelope may take (headings + the turn, times the budget).
MAX_ENVELOPE_PLANS = 40_000
#: Start strides per heading [mm], tried in turn until one passes; the turn's [deg].
START_STRIDES_MM = (60.0, 30.0, 15.0)
START_TURN_DEG = (12.0, 6.0, 3.0)
STEP_HEIGHT_MM = 30.0
CYCLES = 4


@dataclass(frozen=True)
class EnvelopeSettings:
    """``pattern`` and ``heading_step_deg`` (a divisor of 360), and the tune settings."""

    pattern: str = "tripod"
    heading_step_deg: float = 15.0
    tune: TuneSettings = TuneSettings(min_margin_mm=DEFAULT_MIN_MARGIN_MM)


def template(robot_path: Path, robot: Robot, pattern: str, heading_deg: float | None,
             stride: float) -> dict[str, Any]:
    """The template walk's spec data at ``heading_deg`` (None: the turn), ``stride`` mm/deg."""
    if heading_deg is None:
        motion = {"yaw_deg": stride}
        tag = "turn"
    else:
        a = math.radians(heading_deg)
        motion = {k: v for k, v in (("x_mm", round(stride * math.cos(a), 9) + 0.0),
                                    ("y_mm", round(stride * math.sin(a), 9) + 0.0)) if v}
        tag = f"{heading_deg:g}deg"
    return {"name": f"{robot.name}-{pattern}-{tag}"[:64], "robot": str(robot_path),
            "pattern": {"type": pattern},
            "body": {"stride": motion, "height_mm": robot.standing_height_mm},
            "cycle": {"time_s": "fastest", "count": CYCLES},
            "swing": {"step_height_mm": STEP_HEIGHT_MM},
            "require_static_stability": True}


def envelope(robot_file: str | Path, settings: EnvelopeSettings = EnvelopeSettings(),
             progress: Callable[[str], None] | None = None) -> Envelope:
    """The speed envelope of the robot in ``robot_file`` (see the module)."""
    path = Path(robot_file).resolve()
    robot = load_robot(path)
    if settings.pattern not in BUILT_IN:
        raise HexaplanError(f"{option('pattern')}: got {settings.pattern!r}; expected one "
                            f"of {', '.join(BUILT_IN)}")
    step = settings.heading_step_deg
    count = round(360.0 / step) if step > 0 else 0
    if not 5.0 <= step <= 180.0 or abs(count * step - 360.0) > 1e-9:
        raise HexaplanError(f"{option('heading_step')}: got {step:g} deg; expected a divisor "
                            "of 360 from 5 to 180 deg")
    budget = settings.tune.budget or DEFAULT_HEADING_BUDGET
    plans = (count + 1) * budget
    if plans > MAX_ENVELOPE_PLANS:
        raise HexaplanError(f"{option('budget')}: {count} headings and the turn at {budget} "
                            f"candidate plans each are {plans}; expected at most "
                            f"{MAX_ENVELOPE_PLANS} in all")
    settings = replace(settings, tune=replace(settings.tune, budget=budget))
    report = progress or (lambda _msg: None)
    rows: list[EnvelopeEntry] = []
    previous: tuple[float, ...] | None = None
    for k in range(count):
        heading = k * step
        report(f"envelope: heading {heading:g} deg ({k + 1} of {count})")
        entry, previous = _entry(path, robot, settings, heading, START_STRIDES_MM,
                                 previous, progress)
        rows.append(entry)
    report("envelope: turning on the spot")
    turn, _ = _entry(path, robot, settings, None, START_TURN_DEG, None, progress)
    min_margin = settings.tune.min_margin_mm
    return Envelope(robot.name, robot_digest(robot), settings.pattern, settings.tune.target,
                    DEFAULT_MIN_MARGIN_MM if min_margin is None else min_margin,
                    tuple(rows), turn, {"budget": budget, "heading_step_deg": step,
                                        "seed": settings.tune.seed or 0})


def _entry(path: Path, robot: Robot, settings: EnvelopeSettings, heading: float | None,
           strides: tuple[float, ...], previous: tuple[float, ...] | None,
           progress: Callable[[str], None] | None
           ) -> tuple[EnvelopeEntry, tuple[float, ...] | None]:
    """One heading's entry and its optimum's values (None when no start passed)."""
    why = ""
    tune_settings = settings.tune
    if tune_settings.min_margin_mm is None:
        tune_settings = replace(tune_settings, min_margin_mm=DEFAULT_MIN_MARGIN_MM)
    for stride in strides:
        doc = YamlDocument(template(path, robot, settings.pattern, heading, stride), None, {})
        try:
            result = tune_document(doc, tune_settings, progress,
                                   extra_starts=() if previous is None else (previous,))
        except InfeasibleStartError as err:
            why = str(err)
            continue
        return _row(result, heading), result.best.values
    return EnvelopeEntry(heading, None, None, None, f"no start passed: {why}"), None


def _row(result: TuneResult, heading: float | None) -> EnvelopeEntry:
    values = result.best_values()
    stride = values.get("stride_deg" if heading is None else "stride_mm")
    return EnvelopeEntry(heading, result.best.speed, stride, result.best.cycle_time_s,
                         result.binding, values)
