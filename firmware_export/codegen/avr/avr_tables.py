"""AVR flash tables: C arrays of ``uint16_t`` in ``PROGMEM``, and the AVR's memory budget.

Shared by the targets whose table an AVR keeps in flash (``pca9685``, ``arduino``). Arrays
stay under 32,767 bytes each (the largest object avr-gcc allows); a table larger than the
64 KB that ``pgm_read_word`` reaches is refused by the budget before any header is written.
The AVRs: the ATmega328P of an Arduino Uno (less its 512-byte optiboot boot loader) and the
ATmega2560 of an Arduino Mega (less its 8 KB stk500v2 boot loader).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Literal

import numpy as np
import numpy.typing as npt

from firmware_export.codegen.segment_table import c_segment_lines, segment_table_bytes
from firmware_export.memory import TargetMemory
from firmware_export.table import FrameTable
from firmware_export.targets.base import OneFileTarget, TargetJob

__all__ = ["AvrMcu", "AVR_PARTS", "AVR_ARRAY_BYTES", "PROGMEM", "values", "c_table",
           "avr_memory", "AvrTableTarget"]

#: The AVRs that may hold a table.
AvrMcu = Literal["atmega328p", "atmega2560"]
#: Part name, flash and boot loader [bytes] of each AVR.
AVR_PARTS = {"atmega328p": ("ATmega328P", 32768, 512), "atmega2560": ("ATmega2560", 262144, 8192)}
#: The flash ``pgm_read_word`` reaches (the lower 64 KB) [bytes].
AVR_NEAR_BYTES = 65536
#: The AVR headers store one uint16 per servo and frame.
AVR_BYTES_PER_VALUE = 2
#: Largest AVR array [bytes].
AVR_ARRAY_BYTES = 32767


def values(table: FrameTable, offset: int) -> npt.NDArray[np.int64]:
    """(n, channels) what a target writes: its grid's steps plus ``offset`` (its unit's)."""
    out: npt.NDArray[np.int64] = np.asarray(table.steps, dtype=np.int64) + offset
    return out


def _parts(frames: int, row_bytes: int) -> list[tuple[int, int]]:
    per = max(1, AVR_ARRAY_BYTES // row_bytes)
    return [(a, min(a + per, frames)) for a in range(0, frames, per)]


def c_table(table: FrameTable, vals: npt.NDArray[np.int64], name: str,
            header: list[str]) -> str:
    """A C header: ``header``, the table of ``vals`` in PROGMEM parts, the segment table.

    ``<NAME>_<KIND>_VALUE(f, c)`` reads the entry of column ``c`` in frame ``f``.
    """
    up = f"HEXAPLAN_{table.name.upper()}"
    parts = _parts(table.frames, table.width * 2)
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
PROGMEM = ("#if defined(__AVR__)", "#include <avr/pgmspace.h>", "#else",
            "#ifndef PROGMEM", "#define PROGMEM", "#endif", "#ifndef pgm_read_word",
            "#define pgm_read_word(p) (*(const uint16_t *)(p))", "#endif", "#endif")




def avr_memory(target: str, table: FrameTable, reserve_bytes: int, mcu: str) -> TargetMemory:
    """The flash figures of ``table`` on ``mcu`` with ``reserve_bytes`` kept for the firmware.

    The budget is the flash less the boot loader and the reserve, and at most the 64 KB
    ``pgm_read_word`` reaches.
    """
    part, flash, boot = AVR_PARTS[mcu]
    capacity = flash - boot
    budget = min(capacity - reserve_bytes, AVR_NEAR_BYTES)
    row = table.width * AVR_BYTES_PER_VALUE
    seg = segment_table_bytes(table)
    return TargetMemory(target, part, "flash (PROGMEM)", capacity, reserve_bytes,
                        table.frames * row + seg, budget, max(budget - seg, 0) // row)


class AvrTableTarget(OneFileTarget):
    """A C header whose table an AVR keeps in flash; its config names the AVR (``mcu``)."""

    def memory(self, job: TargetJob, files: Mapping[str, bytes] | None,
               reserve_bytes: int) -> TargetMemory:
        """The table in the AVR's flash."""
        return avr_memory(self.name, job.table, reserve_bytes, job.config.mcu)
