"""Frame files: hexaplan's ``trajectory.csv`` and plain CSVs of angles, pulses or steps."""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from gaits.infra.errors import SourceLocation, option
from gaits.infra.vocabulary import FRAME_UNITS
from gaits.infra.yaml_source import read_text_bounded
from planner.errors import FrameDataError
from planner.model.robot import Robot
from planner.model.servo import pulses_to_angles, steps_to_pulses

Array = npt.NDArray[np.float64]
UNITS = FRAME_UNITS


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


#: Largest frames file read [bytes] (an hour of frames in degrees is about 40 MB).
MAX_FRAMES_FILE_BYTES = 64 << 20
#: Tolerance on the spacing of ``t_s`` values [s]: hexaplan writes them to the ms.
T_S_TOLERANCE_S = 1.0e-3 + 1e-9


def read_frames_csv(path: str | Path, robot: Robot, unit: str | None = None) -> FrameFile:
    """Read a CSV of frames, one row per frame period.

    With a header, columns are found by name, ``<leg>_<joint>_<unit>`` (``LF_coxa_deg``,
    ``LF_coxa_us``, ``LF_coxa_step``); other columns are ignored except ``t_s``, which
    must rise by the robot's frame period from row to row (to the ms). Without a header,
    the file holds 18 numbers a row in robot-file joint order, in ``unit``. Rows starting
    with ``#`` and blank rows are skipped; errors name the file's own line numbers.

    Raises:
        FrameDataError: unreadable, empty, malformed, non-finite or mistimed data.
    """
    p = Path(path)
    text = read_text_bounded(p, "a readable text file", MAX_FRAMES_FILE_BYTES, FrameDataError)
    rows = _csv_rows(p, text)
    header_line, header = rows[0]
    has_header = any(cell.strip() and not _is_number(cell) for cell in header)
    if has_header:
        found_unit, idx, t_col = _header_columns(p, header_line, header, robot, unit)
        body = rows[1:]
    else:
        found_unit, idx, t_col = unit or "deg", list(range(18)), None
        body = rows
    if not body:
        raise FrameDataError(SourceLocation(p, header_line), "", None,
                             "at least one frame row after the header", problem="no frames")
    cols = idx + ([t_col] if t_col is not None else [])
    values, times = _body_values(p, body, cols, has_header, found_unit, robot)
    if t_col is not None:
        _check_times(p, [line for line, _ in body], times, robot.frame_period_s)
    if found_unit == "deg":
        return FrameFile(np.radians(values), None, "deg")
    pulses = values if found_unit == "us" else steps_to_pulses(values, robot.joints)
    return FrameFile(pulses_to_angles(pulses, robot.joints), pulses, found_unit)


def _csv_rows(path: Path, text: str) -> list[tuple[int, list[str]]]:
    """(line, cells) of every row that is neither blank nor a ``#`` comment; at least one."""
    reader = csv.reader(io.StringIO(text))
    rows: list[tuple[int, list[str]]] = []
    try:
        for row in reader:
            if row and any(c.strip() for c in row) and not row[0].lstrip().startswith("#"):
                rows.append((reader.line_num, row))
    except csv.Error as err:
        raise FrameDataError(SourceLocation(path, reader.line_num), "", None, "CSV rows",
                             problem=f"CSV error: {err}") from None
    if not rows:
        raise FrameDataError(SourceLocation(path), "", None, "at least one frame",
                             problem="no rows")
    return rows


def _header_columns(path: Path, line: int, header: list[str], robot: Robot,
                    unit: str | None) -> tuple[str, list[int], int | None]:
    """(the unit, the 18 joints' column indices, the ``t_s`` column) a header names."""
    names = [c.strip() for c in header]
    _refuse_repeated(path, line, names)

    def names_all(u: str) -> bool:
        return all(n in names for n in column_names(robot, u))

    found_unit = next((u for u in ([unit] if unit else list(UNITS)) if names_all(u)), None)
    other = next((u for u in UNITS if u != unit and names_all(u)), None) if unit else None
    if found_unit is None and other is not None:
        raise FrameDataError(SourceLocation(path, line), option("units"), unit,
                             f"the unit the header names: {other} "
                             f"({robot.joints[0].label}_{other}, ...; "
                             f"{option('units')} {other}, or leave it out)",
                             problem=f"the header's joints are in {other}, not {unit}")
    if found_unit is None:
        want = ", ".join(f"{robot.joints[0].label}_{u}" for u in UNITS)
        raise FrameDataError(SourceLocation(path, line), "header", header[:3],
                             f"columns <leg>_<joint>_<unit> for all 18 joints (like {want})",
                             problem="the header does not name the 18 joints")
    idx = [names.index(n) for n in column_names(robot, found_unit)]
    return found_unit, idx, names.index("t_s") if "t_s" in names else None


def _body_values(path: Path, body: list[tuple[int, list[str]]], cols: list[int],
                 has_header: bool, unit: str, robot: Robot) -> tuple[Array, Array]:
    """(n, 18) values in ``unit`` and (n,) ``t_s`` (unset without a ``t_s`` column)."""
    values = np.empty((len(body), 18))
    times = np.empty(len(body))
    for r, (line, row) in enumerate(body):
        if len(row) <= max(cols) or (not has_header and len(row) != 18):
            want = "18 columns (one per joint)" if not has_header else \
                f"at least {max(cols) + 1} columns"
            raise FrameDataError(SourceLocation(path, line), f"row {r}", len(row), want,
                                 problem=f"{len(row)} columns")
        for c, i in enumerate(cols):
            name = "t_s" if c == 18 else f"{robot.joints[c].label}_{unit}"
            value = _cell_value(SourceLocation(path, line, i + 1), name, row[i].strip(),
                                whole=c < 18 and unit == "step")
            if c == 18:
                times[r] = value
            else:
                values[r, c] = value
    return values, times


def _cell_value(at: SourceLocation, name: str, cell: str, whole: bool) -> float:
    """A cell's finite number (a whole one for steps)."""
    if not _is_number(cell) or not math.isfinite(float(cell)):
        raise FrameDataError(at, name, cell, "a finite number")
    if whole and not float(cell).is_integer():
        raise FrameDataError(at, name, cell, "a whole number of steps")
    return float(cell)


def _refuse_repeated(path: Path, line: int, names: list[str]) -> None:
    """A header names each column once (which of two ``LF_coxa_deg`` would be the joint?)."""
    seen: dict[str, int] = {}
    for i, name in enumerate(names):
        if name and name in seen:
            raise FrameDataError(SourceLocation(path, line, i + 1), "header", name,
                                 f"each column once (also column {seen[name] + 1})",
                                 problem="a repeated column")
        seen[name] = i


def _check_times(path: Path, lines: list[int], times: Array, period_s: float) -> None:
    """``t_s`` must rise by one frame period per row (frames are checked at that period)."""
    steps = np.diff(times)
    bad = np.nonzero(np.abs(steps - period_s) > T_S_TOLERANCE_S)[0]
    if bad.size:
        k = int(bad[0])
        raise FrameDataError(
            SourceLocation(path, lines[k + 1], 1), "t_s", float(times[k + 1]),
            f"{times[k] + period_s:.3f} s, one frame period ({period_s * 1000:g} ms) after "
            f"the previous row's {times[k]:.3f} s",
            problem=f"rows {steps[k] * 1000:g} ms apart (got {times[k + 1]:g})")


def _is_number(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True
