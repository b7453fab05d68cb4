"""The envelope's template walk: what is tuned at each heading, and its start strides.

The robot's standing height and feet, a 30 mm step, a fastest cycle, static stability
required, 4 cycles; a turn on the spot likewise. Each search starts from a 60 mm stride
(12 deg for the turn), or 30 or 15 mm when that does not pass.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from planner.model.robot import Robot

__all__ = ["template", "START_STRIDES_MM", "START_TURN_DEG", "STEP_HEIGHT_MM", "CYCLES"]

#: Start strides per heading [mm], tried in turn until one passes; the turn's [deg].
START_STRIDES_MM = (60.0, 30.0, 15.0)
START_TURN_DEG = (12.0, 6.0, 3.0)
STEP_HEIGHT_MM = 30.0
CYCLES = 4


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
