"""Frame files: hexaplan's ``trajectory.csv`` and plain CSVs of angles, pulses or steps."""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from gaits.errors import SourceLocation, SpecError
from planner.robot import Robot
from planner.servo import pulses_to_angles, steps_to_pulses

Array = npt.NDArray[np.float64]
UNITS = ("deg", "us", "step")


def column_names(robot: Robot, unit: str = "deg") -> list[str]:
    """``<leg>_<joint>_<unit>`` for the 18 joints in robot-file order."""
    return [f"{j.label}_{unit}" for j in robot.joints]


def trajectory_csv(times_s: Array, angles_rad: Array, robot: Robot) -> str:
    """``t_s`` then the 18 joint angles in degrees, one row per frame (fixed precision)."""
    buf = io.StringIO()
    buf.write(",".join(["t_s"] + column_names(robot)) + "\n")
    deg = np.round(np.degrees(angles_rad), 6) + 0.0  # no '-0.000000'
    for t, row in zip(times_s, deg, strict=True):
        buf.write(f"{t:.3f}," + ",".join(f"{v:.6f}" for v in row) + "\n")
    return buf.getvalue()


@dataclass(frozen=True)
class FrameFile:
    """Frames read from a file.

    Attributes:
        angles_rad: (n, 18) joint angles [rad], robot-file order.
        pulses_us: (n, 18) pulses [µs] when the file gave pulses or steps, else None.
        unit: the file's unit (``deg``, ``us`` or ``step``).
    """

    angles_rad: Array
    pulses_us: Array | None
    unit: str


def read_frames_csv(path: str | Path, robot: Robot, unit: str | None = None) -> FrameFile:
    """Read a CSV of frames, one row per frame period.

    With a header, columns are found by name, ``<leg>_<joint>_<unit>`` (``LF_coxa_deg``,
    ``LF_coxa_us``, ``LF_coxa_step``); ``t_s`` and other columns are ignored. Without a
    header, the file holds 18 numbers a row in robot-file joint order, in ``unit``.
    """
    p = Path(path)
    loc = SourceLocation(p)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError as err:
        raise SpecError(loc, "", str(p), "an existing file", problem="file not found") from err
    except (OSError, UnicodeDecodeError) as err:
        raise SpecError(loc, "", str(p), "a readable text file",
                        problem=f"cannot read file ({err.__class__.__name__})") from err
    rows = [r for r in csv.reader(io.StringIO(text)) if r and not r[0].startswith("#")]
    if not rows:
        raise SpecError(loc, "", None, "at least one frame", problem="no rows")
    header = rows[0]
    has_header = any(cell.strip() and not _is_number(cell) for cell in header)
    if has_header:
        names = [c.strip() for c in header]
        found_unit = None
        for u in ([unit] if unit else list(UNITS)):
            if all(n in names for n in column_names(robot, u)):
                found_unit = u
                break
        if found_unit is None:
            want = ", ".join(f"{robot.joints[0].label}_{u}" for u in UNITS)
            raise SpecError(SourceLocation(p, 1), "header", header[:3],
                            f"columns <leg>_<joint>_<unit> for all 18 joints (like {want})",
                            problem="the header does not name the 18 joints")
        idx = [names.index(n) for n in column_names(robot, found_unit)]
        body = rows[1:]
        first_line = 2
    else:
        if unit is None:
            unit = "deg"
        found_unit = unit
        idx = list(range(18))
        body = rows
        first_line = 1
    values = np.empty((len(body), 18))
    for r, row in enumerate(body):
        if len(row) <= max(idx):
            raise SpecError(SourceLocation(p, first_line + r), f"row {r}", len(row),
                            f"at least {max(idx) + 1} columns", problem=f"{len(row)} columns")
        for c, i in enumerate(idx):
            cell = row[i].strip()
            if not _is_number(cell):
                raise SpecError(SourceLocation(p, first_line + r, i + 1),
                                f"{robot.joints[c].label}_{found_unit}", cell, "a number")
            values[r, c] = float(cell)
    if not np.isfinite(values).all():
        raise SpecError(loc, "", "nan/inf", "finite numbers")
    if found_unit == "deg":
        return FrameFile(np.radians(values), None, "deg")
    pulses = values if found_unit == "us" else steps_to_pulses(values, robot.joints)
    return FrameFile(pulses_to_angles(pulses, robot.joints), pulses, found_unit)


def _is_number(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True
