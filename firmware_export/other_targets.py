"""Writers for other servo controllers, each over a table rounded to its own grid.

Every table here holds steps of the controller's own grid (:mod:`firmware_export.controllers`),
so each value written is exact: ``grid.unit_offset + step``.

- ``pca9685``: 12-bit OFF counts (ON at 0) for PRE_SCALE from the board's oscillator, as a
  C header of ``uint16_t`` in flash on an AVR (``PROGMEM``, read with ``pgm_read_word``);
  with the I²C address and output of every column (16 channels a board).
- ``arduino``: the same kind of header of pulse widths in whole µs (``writeMicroseconds``).
- ``ssc32``: a Lynxmotion SSC-32 ASCII command stream, one line per frame:
  ``#<ch>P<us>`` for every servo, then ``T<ms>`` and a carriage return (no line feed).
- ``maestro``: Pololu Mini Maestro "Set Multiple Targets" commands (compact protocol,
  0x9F), targets in quarter-µs, one command per run of consecutive channels per frame.

AVR arrays stay under 32,767 bytes each (the largest object avr-gcc allows); a header
larger than the 64 KB that ``pgm_read_word`` reaches is refused.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from firmware_export.controllers import Grid, pca9685_prescale
from firmware_export.errors import FlashBudgetError
from firmware_export.segment_table import c_segment_lines
from firmware_export.table import FrameTable
from planner.robot import Robot

__all__ = ["pca9685_header", "arduino_header", "ssc32_stream", "maestro_stream", "values",
           "AVR_ARRAY_BYTES", "AVR_NEAR_BYTES"]

#: Largest AVR array [bytes] and the flash ``pgm_read_word`` reaches [bytes].
AVR_ARRAY_BYTES = 32767
AVR_NEAR_BYTES = 65536


def values(table: FrameTable, grid: Grid) -> npt.NDArray[np.int64]:
    """(n, channels) what the target writes: counts, µs or quarter µs."""
    out: npt.NDArray[np.int64] = np.asarray(table.steps, dtype=np.int64) + grid.unit_offset
    return out


def _parts(frames: int, row_bytes: int) -> list[tuple[int, int]]:
    per = max(1, AVR_ARRAY_BYTES // row_bytes)
    return [(a, min(a + per, frames)) for a in range(0, frames, per)]


def _c_table(table: FrameTable, vals: npt.NDArray[np.int64], name: str,
             header: list[str]) -> str:
    up = f"HEXAPLAN_{table.name.upper()}"
    row = table.width * 2
    if table.frames * row > AVR_NEAR_BYTES:
        raise FlashBudgetError(table.frames * row, AVR_NEAR_BYTES, table.frames,
                               AVR_NEAR_BYTES // row, f"{name} (AVR pgm_read_word range)")
    parts = _parts(table.frames, row)
    lines = header + [
        f"#define {up}_FRAMES {table.frames}UL",
        f"#define {up}_CHANNELS {table.width}u",
        f"#define {up}_LOOP_START {table.loop_start}UL",
        f"#define {up}_LOOP_END {table.loop_end}UL",
        f"#define {up}_FRAME_PERIOD_US {table.period_us}UL",
        f"#define {up}_CHANNEL_MAP {{{', '.join(str(c) for c in table.channels)}}}",
        f"/* columns: {', '.join(table.labels)} */",
        f"#define {up}_{name.upper()}_PARTS {len(parts)}u",
    ]
    for p, (a, b) in enumerate(parts):
        lines.append(f"#define {up}_{name.upper()}_PART{p}_FIRST {a}UL")
        lines.append(f"static const uint16_t {table.name}_{name}_{p}[{b - a}][{table.width}] "
                     "PROGMEM = {")
        for k in range(a, b):
            lines.append("    {" + ", ".join(str(int(v)) for v in vals[k]) + f"}},  /* {k} */")
        lines.append("};")
    last = len(parts) - 1
    expr = (f"pgm_read_word(&{table.name}_{name}_{last}[(f) - "
            f"{up}_{name.upper()}_PART{last}_FIRST][(c)])")
    for p in range(last - 1, -1, -1):
        expr = (f"((f) < {up}_{name.upper()}_PART{p + 1}_FIRST ? pgm_read_word(&{table.name}_"
                f"{name}_{p}[(f) - {up}_{name.upper()}_PART{p}_FIRST][(c)]) : {expr})")
    lines += ["/* Value of column c (0..CHANNELS-1) in frame f (0..FRAMES-1), read from flash. */",
              f"#define {up}_{name.upper()}_VALUE(f, c) {expr}", ""]
    lines += c_segment_lines(table, up, "static const", " PROGMEM")
    lines += [f"#endif /* {up}_{name.upper()}_H */"]
    return "\n".join(lines) + "\n"


#: On an AVR, tables go to flash with PROGMEM (read with pgm_read_word); elsewhere the
#: attribute is empty and pgm_read_word an ordinary read.
_PROGMEM = ("#if defined(__AVR__)", "#include <avr/pgmspace.h>", "#else",
            "#ifndef PROGMEM", "#define PROGMEM", "#endif", "#ifndef pgm_read_word",
            "#define pgm_read_word(p) (*(const uint16_t *)(p))", "#endif", "#endif")


def pca9685_header(table: FrameTable, grid: Grid, robot: Robot, source: str,
                   version: str) -> str:
    """C header of PCA9685 OFF counts, with each column's board address and output."""
    up = f"HEXAPLAN_{table.name.upper()}"
    spec = robot.controllers.pca9685
    prescale = pca9685_prescale(spec.oscillator_hz, spec.frequency_hz)
    boards = [spec.addresses[c // 16] for c in table.channels]
    outputs = [c % 16 for c in table.channels]
    head = [
        f"/* {table.name}: PCA9685 frames generated by hexaplan {version} from {source}.",
        f" * Oscillator {spec.oscillator_hz:g} Hz (as measured), PRE_SCALE = {prescale} for "
        f"{spec.frequency_hz:g} Hz: one count = {grid.step_us:.6f} us.",
        " * Each entry is the OFF count with ON at 0. Column k goes to the board at I2C",
        " * address _BOARD_ADDRESS[_COLUMN_BOARD[k]], output _COLUMN_OUTPUT[k].",
        " * On an AVR the tables are in flash (PROGMEM): read them with pgm_read_word(),",
        " * or with the _PCA9685_VALUE(f, c) macro. */",
        f"#ifndef {up}_PCA9685_H",
        f"#define {up}_PCA9685_H",
        "#include <stdint.h>",
        *_PROGMEM,
        f"#define {up}_PCA9685_PRESCALE {prescale}u",
        f"#define {up}_PCA9685_OSCILLATOR_HZ {round(spec.oscillator_hz)}UL",
        f"#define {up}_PCA9685_BOARDS {len(spec.addresses)}u",
        f"#define {up}_PCA9685_BOARD_ADDRESS {{{', '.join(hex(a) for a in spec.addresses)}}}",
        f"#define {up}_PCA9685_COLUMN_BOARD "
        f"{{{', '.join(str(spec.addresses.index(b)) for b in boards)}}}",
        f"#define {up}_PCA9685_COLUMN_OUTPUT {{{', '.join(str(o) for o in outputs)}}}",
    ]
    return _c_table(table, values(table, grid), "pca9685", head)


def arduino_header(table: FrameTable, grid: Grid, source: str, version: str) -> str:
    """Arduino/AVR header: ``PROGMEM`` pulse widths in µs (read with pgm_read_word)."""
    up = f"HEXAPLAN_{table.name.upper()}"
    head = [
        f"/* {table.name}: Arduino/AVR frames generated by hexaplan {version} from {source}.",
        " * Pulse widths in whole microseconds for Servo.writeMicroseconds(); on an AVR the",
        " * tables are in flash (PROGMEM): read them with pgm_read_word(), or with the",
        " * _ARDUINO_VALUE(f, c) macro. */",
        f"#ifndef {up}_ARDUINO_H",
        f"#define {up}_ARDUINO_H",
        "#include <stdint.h>",
        *_PROGMEM,
    ]
    return _c_table(table, values(table, grid), "arduino", head)


def ssc32_stream(table: FrameTable, grid: Grid) -> str:
    """SSC-32 commands: one line per frame, ``#<ch>P<us>`` each servo, ``T<ms>``."""
    us = values(table, grid)
    period_ms = table.period_us // 1000
    lines = []
    for k in range(table.frames):
        cmds = "".join(f"#{ch}P{int(p)}" for ch, p in zip(table.channels, us[k], strict=True))
        lines.append(f"{cmds}T{period_ms}\r")
    return "".join(lines)


def _runs(channels: tuple[int, ...]) -> list[tuple[int, int]]:
    """(first column, count) of each run of consecutive channels."""
    runs: list[tuple[int, int]] = []
    start = 0
    for i in range(1, len(channels) + 1):
        if i == len(channels) or channels[i] != channels[i - 1] + 1:
            runs.append((start, i - start))
            start = i
    return runs


def maestro_stream(table: FrameTable, grid: Grid) -> bytes:
    """Maestro compact-protocol bytes: per frame, 0x9F count first-channel lo hi ..."""
    q = values(table, grid)
    out = bytearray()
    for k in range(table.frames):
        for first, count in _runs(table.channels):
            out += bytes([0x9F, count, table.channels[first]])
            for v in q[k, first:first + count]:
                out += bytes([int(v) & 0x7F, (int(v) >> 7) & 0x7F])
    return bytes(out)
