"""Where each export target keeps its table, and whether the table fits there.

Each target has its own memory: the PIC18F46K22's program flash (the table beside the
player), an AVR's flash for the PCA9685 and Arduino headers (``PROGMEM``, the ATmega328P of
an Arduino Uno by default, less its 512-byte boot loader), and none for the SSC-32 and
Maestro outputs, which a host streams over a serial line frame by frame.
"""

from __future__ import annotations

from dataclasses import dataclass

from firmware_export.codegen.segment_table import segment_table_bytes
from firmware_export.errors import FlashBudgetError
from firmware_export.table import FrameTable
from firmware_export.targets import pic18
from planner.model.robot import Robot

__all__ = ["TargetMemory", "target_memory", "check_budgets", "avr_mcus"]

#: The AVRs that may hold the PCA9685 and Arduino tables: part name, flash and boot
#: loader [bytes] (optiboot on the Uno's ATmega328P, stk500v2 on the Mega's ATmega2560),
#: and the flash ``pgm_read_word`` reaches (the lower 64 KB).
AVR_PARTS = {"atmega328p": ("ATmega328P", 32768, 512), "atmega2560": ("ATmega2560", 262144, 8192)}
AVR_NEAR_BYTES = 65536
AVR_PART, AVR_FLASH_BYTES, AVR_BOOTLOADER_BYTES = AVR_PARTS["atmega328p"]
#: The AVR headers store one uint16 per servo and frame.
AVR_BYTES_PER_VALUE = 2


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


def target_memory(target: str, table: FrameTable, reserve_bytes: int,
                  stream_bytes: int = 0, mcu: str = "atmega328p") -> TargetMemory:
    """The memory figures of ``target`` for ``table`` with ``reserve_bytes`` kept free.

    ``stream_bytes`` is the size of a streamed target's output file; ``mcu`` the AVR of
    the PCA9685 and Arduino headers (its flash less its boot loader, and at most the
    64 KB ``pgm_read_word`` reaches).
    """
    if target == "pic18":
        budget = pic18.FLASH_BYTES - reserve_bytes
        return TargetMemory(target, "PIC18F46K22", "program flash", pic18.FLASH_BYTES,
                            reserve_bytes, pic18.flash_bytes(table), budget,
                            pic18.frames_that_fit(table, max(budget, 0)))
    if target in ("pca9685", "arduino"):
        part, flash, boot = AVR_PARTS[mcu]
        capacity = flash - boot
        budget = min(capacity - reserve_bytes, AVR_NEAR_BYTES)
        row = table.width * AVR_BYTES_PER_VALUE
        seg = segment_table_bytes(table)
        return TargetMemory(target, part, "flash (PROGMEM)", capacity, reserve_bytes,
                            table.frames * row + seg, budget, max(budget - seg, 0) // row)
    return TargetMemory(target, "host", "streamed over a serial line", None, 0,
                        stream_bytes, None, None)


def avr_mcus(robot: Robot) -> dict[str, str]:
    """The AVR of the ``pca9685`` and ``arduino`` targets, from the robot's controllers."""
    c = robot.controllers
    return {"pca9685": c.pca9685.mcu, "arduino": c.arduino.mcu}


def check_budgets(table: FrameTable, targets: tuple[str, ...], reserve_bytes: int,
                  mcus: dict[str, str] | None = None,
                  tables: dict[str, FrameTable] | None = None) -> dict[str, TargetMemory]:
    """Each target's memory figures; the first target whose table does not fit raises.

    ``mcus``: the AVR of the ``pca9685`` and ``arduino`` targets (default ATmega328P);
    ``tables``: a target's own table where it has one (else ``table``).

    Raises:
        FlashBudgetError: naming the part, the table's size, the budget and how many
            frames would fit.
    """
    mcus = mcus or {}
    own = tables or {}
    out = {t: target_memory(t, own.get(t, table), reserve_bytes,
                            mcu=mcus.get(t, "atmega328p")) for t in targets}
    for mem in out.values():
        if not mem.fits and mem.budget_bytes is not None and mem.frames_that_fit is not None:
            raise FlashBudgetError(mem.table_bytes, mem.budget_bytes, table.frames,
                                   mem.frames_that_fit, f"{mem.target} ({mem.part})")
    return out
