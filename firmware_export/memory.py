"""Where an export target keeps its table, and whether the table fits there.

Each target reports its own figures (:meth:`firmware_export.targets.base.Target.memory`):
the PIC18F46K22's program flash (the table beside the player), an AVR's flash for the
PCA9685 and Arduino headers (``PROGMEM``), and none for the SSC-32 and Maestro outputs,
which a host streams over a serial line frame by frame.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass

from firmware_export.errors import FlashBudgetError

__all__ = ["TargetMemory", "streamed_memory", "require_fit"]

@dataclass(frozen=True)
class TargetMemory:
    """One target's storage for the frame table.

    Attributes:
        target: export target name.
        part: the device that stores the table (``host`` for streamed targets).
        storage: what kind of memory holds it.
        capacity_bytes: that memory's size for programs and data (None: streamed).
        reserve_bytes: kept free for the firmware that plays the table.
        table_bytes: the table's size there.
        budget_bytes: capacity less reserve (None: streamed).
        frames_that_fit: frames of this width the budget holds (None: streamed).
    """

    target: str
    part: str
    storage: str
    capacity_bytes: int | None
    reserve_bytes: int
    table_bytes: int
    budget_bytes: int | None
    frames_that_fit: int | None

    @property
    def fits(self) -> bool:
        """The table fits the budget (always for streamed targets)."""
        return self.budget_bytes is None or self.table_bytes <= self.budget_bytes

    def as_dict(self) -> dict[str, object]:
        """Plain data for the manifest."""
        return {"part": self.part, "storage": self.storage,
                "capacity_bytes": self.capacity_bytes, "reserve_bytes": self.reserve_bytes,
                "table_bytes": self.table_bytes, "budget_bytes": self.budget_bytes,
                "frames_that_fit": self.frames_that_fit}


def streamed_memory(target: str, files: Mapping[str, bytes] | None, name: str) -> TargetMemory:
    """A streamed target's figures: its output file's size (0 before it is rendered)."""
    size = len(files[name]) if files is not None else 0
    return TargetMemory(target, "host", "streamed over a serial line", None, 0, size, None,
                        None)


def require_fit(memories: Iterable[TargetMemory], frames: int) -> None:
    """Raise for the first table that does not fit its target's budget.

    Raises:
        FlashBudgetError: naming the part, the table's size, the budget and how many
            frames of ``frames`` would fit.
    """
    for mem in memories:
        if not mem.fits and mem.budget_bytes is not None and mem.frames_that_fit is not None:
            raise FlashBudgetError(mem.table_bytes, mem.budget_bytes, frames,
                                   mem.frames_that_fit, f"{mem.target} ({mem.part})")
