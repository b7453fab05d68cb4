"""``pic18``: the paper's PIC18F46K22 frame table, as a C header and a gpasm include.

The export's primary table: the servo section's software-PWM grid (900 µs + step x
4.6875 µs, 256 steps), one byte a step, in program flash beside the firmware that plays it
(:mod:`firmware_export.codegen.pic18.pic18_tables`).
"""

from __future__ import annotations

from collections.abc import Mapping

from firmware_export.codegen.pic18.pic18_tables import (
    FLASH_BYTES,
    c_header,
    flash_bytes,
    frames_that_fit,
    gpasm_include,
)
from firmware_export.memory import TargetMemory
from firmware_export.targets.base import Target, TargetJob

__all__ = ["Pic18Target", "TARGET"]


class Pic18Target(Target):
    """The PIC18F46K22's table: the header and the include with the segment table."""

    name = "pic18"
    summary = "C header and gpasm include of the PIC18 step table (the paper's grid)"
    order = 10
    own_grid = False

    def memory(self, job: TargetJob, files: Mapping[str, bytes] | None,
               reserve_bytes: int) -> TargetMemory:
        """Program flash beside ``reserve_bytes`` kept for the player."""
        budget = FLASH_BYTES - reserve_bytes
        return TargetMemory(self.name, "PIC18F46K22", "program flash", FLASH_BYTES,
                            reserve_bytes, flash_bytes(job.table), budget,
                            frames_that_fit(job.table, max(budget, 0)))

    def render(self, job: TargetJob) -> dict[str, bytes]:
        """``<name>.h`` and ``<name>.inc``."""
        name = job.table.name
        return {f"{name}.h": c_header(job.table, job.source, job.version).encode(),
                f"{name}.inc": gpasm_include(job.table, job.source, job.version).encode()}


TARGET = Pic18Target()
