"""Whether a player plays its table compressed: where it fits better, unless told not to."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy.typing as npt

from firmware_export.compression.delta_table import CompressedTable, NotCompressible, compress
from firmware_export.errors import FlashBudgetError
from firmware_export.table import FrameTable

__all__ = ["Packing", "choose_packing", "pack_segments"]


@dataclass(frozen=True)
class Packing:
    """A player's table as it goes into flash.

    Attributes:
        table: the compressed table (None: the frames raw).
        flash_bytes: the frames' flash either way (compressed: stream, rows and tree) [bytes].
        raw_bytes: the frames' flash raw [bytes].
        reason: why raw, when raw (empty when compressed).
    """

    table: CompressedTable | None
    flash_bytes: int
    raw_bytes: int
    reason: str

    def require_fit(self, beside_bytes: int, budget_bytes: int, frames: int,
                    part: str) -> None:
        """Refuse tables larger than ``budget_bytes`` with ``beside_bytes`` beside the frames.

        Checked before a player is built, so its assembler or linker never meets the end
        of flash.

        Raises:
            FlashBudgetError: the bytes, the budget and the frames that would fit at this
                table's bytes a frame.
        """
        tables = self.flash_bytes + beside_bytes
        if tables > budget_bytes:
            fit = int((budget_bytes - beside_bytes) // (self.flash_bytes / max(frames, 1)))
            raise FlashBudgetError(tables, budget_bytes, frames, max(fit, 0), part)

    def manifest(self, file: str | None) -> dict[str, object]:
        """The manifest's ``table`` entry: the format and its figures."""
        if self.table is None:
            return {"format": "raw", "bytes": self.raw_bytes, "reason": self.reason}
        return {"format": "hxz1", "file": file, **self.table.figures(self.flash_bytes)}


def choose_packing(steps: npt.ArrayLike, rows: Sequence[tuple[int, int]], allowed: bool,
                   value_bytes: int, max_symbols: int, raw_bytes: int,
                   flash_of: Callable[[CompressedTable], int]) -> Packing:
    """Compressed where ``allowed`` and it takes less flash than ``raw_bytes``, else raw.

    ``flash_of``: the player's flash for a compressed table (stream, rows, tree) [bytes].
    """
    if not allowed:
        return Packing(None, raw_bytes, raw_bytes, "compression turned off")
    try:
        packed = compress(steps, rows, value_bytes)
    except NotCompressible as err:
        return Packing(None, raw_bytes, raw_bytes, str(err))
    if len(packed.symbols) > max_symbols:
        return Packing(None, raw_bytes, raw_bytes, f"{len(packed.symbols)} distinct second "
                       f"differences; the player's decoder takes {max_symbols}")
    size = flash_of(packed)
    if size >= raw_bytes:
        return Packing(None, raw_bytes, raw_bytes, f"compressed {size} bytes, no smaller "
                       f"than raw {raw_bytes}")
    return Packing(packed, size, raw_bytes, "")


def pack_segments(table: FrameTable, allowed: bool, value_bytes: int, max_symbols: int,
                  raw_bytes: int, flash_of: Callable[[CompressedTable], int]) -> Packing:
    """:func:`choose_packing` of a frame table's segments (its steps, row by row)."""
    return choose_packing(table.steps, [(r.first, r.frames) for r in table.segments], allowed,
                          value_bytes, max_symbols, raw_bytes, flash_of)
