"""Every target's files from one frame table, and the manifest part they share.

Used by the export of a walk and of a motion library: the frame bytes, ``frames.csv``, each
target's output (with the segment table), and the manifest keys that describe the table
(pulse model, servo order, checksum, memory, segments).
"""

from __future__ import annotations

import hashlib
import io
from typing import TYPE_CHECKING, Any

import numpy as np

from firmware_export.codegen import other_targets
from firmware_export.codegen.segment_table import segment_manifest, segments_csv
from firmware_export.memory import TargetMemory, target_memory
from firmware_export.rounding.quantise import LegError, Quantised
from firmware_export.table import CHECKSUM_ALGORITHM, FrameTable
from firmware_export.targets import pic18
from planner.model.robot import Robot

if TYPE_CHECKING:
    from firmware_export.target_tables import TargetTable
    from firmware_export.targets.controllers import Grid

__all__ = ["FORMAT_VERSION", "render_targets", "table_manifest", "quantisation_rows", "error_rows",
           "sha256_hex", "stream_memory"]

#: Version of the export folder's format (2: the segment table).
FORMAT_VERSION = 2
#: Targets whose output has no room for the segment table (it goes beside, as CSV).
STREAMED = ("ssc32", "maestro")


def sha256_hex(data: bytes) -> str:
    """SHA-256 of ``data`` as hex."""
    return hashlib.sha256(data).hexdigest()


def frames_csv(table: FrameTable, period_s: float) -> str:
    """The table as CSV: frame, t_s (its index times the period) and one step per servo."""
    buf = io.StringIO()
    buf.write(",".join(["frame", "t_s"] + [f"{lab}_step" for lab in table.labels]) + "\n")
    for k in range(table.frames):
        buf.write(f"{k},{k * period_s:.3f}," + ",".join(str(int(v)) for v in table.steps[k])
                  + "\n")
    return buf.getvalue()


def target_csv(table: FrameTable, grid: Grid, period_s: float) -> str:
    """A target's own values as CSV: frame, t_s and ``<leg>_<joint>_<unit>`` per servo."""
    buf = io.StringIO()
    buf.write(",".join(["frame", "t_s"] + [f"{lab}_{grid.unit}" for lab in table.labels])
              + "\n")
    vals = np.asarray(table.steps, dtype=np.int64) + grid.unit_offset
    for k in range(table.frames):
        buf.write(f"{k},{k * period_s:.3f}," + ",".join(str(int(v)) for v in vals[k]) + "\n")
    return buf.getvalue()


def render_targets(table: FrameTable, targets: tuple[str, ...], source: str, version: str,
                   period_s: float, tables: dict[str, TargetTable],
                   robot: Robot) -> dict[str, bytes]:
    """``frames.bin``, ``frames.csv`` and every requested target's files (not the player).

    ``table`` is the primary (PIC18-grid) table; ``tables`` each other target's own.
    """
    name = table.name
    files: dict[str, bytes] = {"frames.bin": table.data,
                               "frames.csv": frames_csv(table, period_s).encode()}
    if "pic18" in targets:
        files[f"{name}.h"] = pic18.c_header(table, source, version).encode()
        files[f"{name}.inc"] = pic18.gpasm_include(table, source, version).encode()
    if "pca9685" in targets:
        t = tables["pca9685"]
        files[f"{name}_pca9685.h"] = other_targets.pca9685_header(
            t.table, t.grid, robot, source, version).encode()
    if "arduino" in targets:
        t = tables["arduino"]
        files[f"{name}_arduino.h"] = other_targets.arduino_header(
            t.table, t.grid, source, version).encode()
    if "ssc32" in targets:
        t = tables["ssc32"]
        files[f"{name}.ssc32.txt"] = other_targets.ssc32_stream(t.table, t.grid).encode()
    if "maestro" in targets:
        t = tables["maestro"]
        files[f"{name}.maestro.bin"] = other_targets.maestro_stream(t.table, t.grid)
    for target, t in tables.items():
        files[f"{name}_{target}.csv"] = target_csv(t.table, t.grid, period_s).encode()
    if table.segments and any(t in STREAMED for t in targets):
        files[f"{name}.segments.csv"] = segments_csv(table).encode()
    return files


def stream_memory(memory: dict[str, TargetMemory], table: FrameTable,
                  files: dict[str, bytes]) -> None:
    """Set the streamed targets' memory figures to their output files' sizes."""
    for target, file_name in (("ssc32", f"{table.name}.ssc32.txt"),
                              ("maestro", f"{table.name}.maestro.bin")):
        if target in memory:
            memory[target] = target_memory(target, table, 0, len(files[file_name]))


def quantisation_rows(q: Quantised) -> list[dict[str, Any]]:
    """Per-leg quantisation errors for the manifest."""
    return error_rows(q.errors)


def error_rows(errors: tuple[LegError, ...]) -> list[dict[str, Any]]:
    """Per-leg quantisation errors as manifest rows."""
    return [{"leg": e.leg, "joint_worst_deg": round(e.joint_worst_deg, 6),
             "joint_mean_deg": round(e.joint_mean_deg, 6),
             "foot_worst_mm": round(e.foot_worst_mm, 6),
             "foot_mean_mm": round(e.foot_mean_mm, 6)} for e in errors]


def table_manifest(robot: Robot, table: FrameTable, targets: tuple[str, ...], rounding: str,
                   memory: dict[str, TargetMemory], version: str,
                   files: dict[str, bytes],
                   tables: dict[str, TargetTable] | None = None) -> dict[str, Any]:
    """The manifest keys every export has: the table, how to decode it, where it is."""
    joints = {j.label: j for j in robot.joints}
    servo = robot.joints[0].servo
    order = []
    for col, (ch, label) in enumerate(zip(table.channels, table.labels, strict=True)):
        j = joints[label]
        order.append({
            "column": col, "channel": ch, "leg": j.leg, "joint": j.name,
            "direction": j.direction, "zero_deg": round(float(np.degrees(j.zero_rad)), 9),
            "trim_us": j.trim_us, "deg_per_us": j.servo.deg_per_us,
            "center_us": j.servo.center_us,
            "min_deg": round(float(np.degrees(j.lower_rad)), 9),
            "max_deg": round(float(np.degrees(j.upper_rad)), 9),
        })
    return {
        "format": "hexaplan-frames",
        "format_version": FORMAT_VERSION,
        "hexaplan_version": version,
        "robot": robot.name,
        "targets": list(targets),
        "files": {name: sha256_hex(data) for name, data in sorted(files.items())},
        "frames": table.frames,
        "channels": table.width,
        "frame_period_us": table.period_us,
        "loop_start_frame": table.loop_start,
        "loop_end_frame": table.loop_end,
        "rounding": rounding,
        "layout": "frames.bin: row-major, one row per frame, columns in servo_order",
        "pulse_model": {
            "pulse_min_us": servo.pulse_min_us, "step_us": servo.step_us,
            "step_us_fraction": f"{table.step_us.numerator}/{table.step_us.denominator}",
            "steps": servo.steps, "bytes_per_step": table.bytes_per_step,
            "byte_order": "little",
            "pulse": "pulse_us = pulse_min_us + step * step_us",
            "angle": "angle_deg = zero_deg + direction * (pulse_us - center_us - trim_us) "
                     "* deg_per_us",
        },
        "servo_order": order,
        "units": {"time": "s", "angles": "deg", "pulses": "us", "lengths": "mm"},
        "checksum": {"algorithm": CHECKSUM_ALGORITHM, "value": f"0x{table.checksum:04X}",
                     "over": "frames.bin"},
        "memory": {t: m.as_dict() for t, m in memory.items()},
        "segments": segment_manifest(table, table.width * table.bytes_per_step),
        "moves": list(table.moves),
        "target_tables": {t: tt.manifest() for t, tt in (tables or {}).items()},
    }
