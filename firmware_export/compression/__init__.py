"""Compressed frame tables for the firmware players: keyframes and Huffman-coded Δ².

:func:`compress` makes a :class:`CompressedTable` of a table's segments; :func:`read_hxz`
decodes its ``.hxz`` file. The format: :mod:`firmware_export.compression.delta_table`.
"""

from firmware_export.compression.delta_table import (
    MAX_SYMBOLS,
    CompressedSegment,
    CompressedTable,
    NotCompressible,
    compress,
    read_hxz,
)
from firmware_export.compression.prefix_code import LEAF, MAX_LENGTH, PrefixCode

__all__ = ["CompressedTable", "CompressedSegment", "NotCompressible", "compress", "read_hxz",
           "PrefixCode", "LEAF", "MAX_LENGTH", "MAX_SYMBOLS"]
