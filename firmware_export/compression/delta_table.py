"""Compressed frame tables: per segment a keyframe, then one coded second difference a joint.

For a segment of frames ``f_0 .. f_{n-1}`` (steps, one column a joint) the players keep each
joint's step ``f`` and velocity ``v`` (steps a frame, 0 at the keyframe) and for every later
frame read one symbol ``d`` a joint: ``v += d; f += v``. So ``d_1 = f_1 - f_0`` and, after,
``d_k = f_k - 2 f_{k-1} + f_{k-2}``, the second difference that limit-keeping rounding holds
within ±floor(acceleration) steps. The symbols are coded with one canonical Huffman code
for the whole table (:mod:`firmware_export.compression.prefix_code`), joint after joint,
frame after frame, most significant bit first. The arithmetic wraps at the value's width
(8 or 16 bits), which gives the exact steps back since every step fits that width.

The stream, as it lies in a player's flash, is every segment's keyframe (``width`` values,
little-endian, ``value_bytes`` each) and its code bits padded with zeros to a whole byte,
segment after segment. The ``.hxz`` file beside the firmware holds the same stream with what
an independent reader needs (all little-endian; docs/compressed-tables.md)::

    "HXZ1", width u8, value_bytes u8, symbols u8, 0 u8, segments u16, stream bytes u32,
    per symbol: value i16, code length u8,
    per segment: offset u32, frames u16, CRC-16 of its frames' raw bytes u16,
    the stream.
"""

from __future__ import annotations

import math
import struct
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from firmware_export.compression.prefix_code import (
    LEAF,
    PrefixCode,
    huffman_lengths,
    prefix_code,
)
from firmware_export.table import crc16_ccitt
from gaits.infra.errors import HexaplanError

__all__ = ["CompressedTable", "CompressedSegment", "compress", "read_hxz", "MAGIC",
           "MAX_SYMBOLS", "NotCompressible"]

MAGIC = b"HXZ1"
#: The most distinct symbols a table may use (the players' trees use one-byte references).
MAX_SYMBOLS = 64
_HEAD = struct.Struct("<4sBBBBHI")
_SYMBOL = struct.Struct("<hB")
_SEGMENT = struct.Struct("<IHH")


class NotCompressible(HexaplanError):
    """A table the format cannot hold (too many distinct symbols): played raw, said why."""


@dataclass(frozen=True)
class CompressedSegment:
    """One segment of a compressed table.

    Attributes:
        offset: where its keyframe starts in the stream [bytes].
        frames: its frame count.
        crc: CRC-16/CCITT-FALSE of its frames as raw little-endian values.
    """

    offset: int
    frames: int
    crc: int


@dataclass(frozen=True)
class CompressedTable:
    """A frame table as keyframes and coded second differences.

    Attributes:
        width: values a frame (servos).
        value_bytes: bytes of one raw value (1: steps below 256, else 2).
        symbols: the second-difference value of each symbol index, ascending.
        code: the prefix code of the symbols.
        counts: how often each symbol occurs in the stream.
        segments: where each segment lies in the stream.
        stream: keyframes and code bits, as in a player's flash.
        frame_bits: (frames,) code bits of each coded frame, keyframes excluded, in
            stream order (what the decoder reads for it).
    """

    width: int
    value_bytes: int
    symbols: tuple[int, ...]
    code: PrefixCode
    counts: tuple[int, ...]
    segments: tuple[CompressedSegment, ...]
    stream: bytes
    frame_bits: tuple[int, ...]

    @property
    def frames(self) -> int:
        """Frames held (keyframes included)."""
        return sum(s.frames for s in self.segments)

    @property
    def raw_bytes(self) -> int:
        """The same frames stored raw [bytes]."""
        return self.frames * self.width * self.value_bytes

    @property
    def worst_frame_bits(self) -> int:
        """The most code bits any frame takes."""
        return max(self.frame_bits, default=0)

    def entropy_bits(self) -> float:
        """The symbols' order-0 entropy times their number [bits].

        The bits no code of one symbol at a time beats on this table.
        """
        n = sum(self.counts)
        return -sum(c * math.log2(c / n) for c in self.counts if c) if n else 0.0

    def keyframe_bytes(self) -> int:
        """The keyframes in the stream [bytes]."""
        return len(self.segments) * self.width * self.value_bytes

    def figures(self, flash_bytes: int) -> dict[str, object]:
        """Bytes a frame, ratio to raw and to the Δ² entropy, for ``flash_bytes`` all in.

        ``flash_bytes``: what the player keeps for the frames (stream, segment rows, tree).
        """
        frames = max(self.frames, 1)
        entropy = self.entropy_bits() / 8
        return {"bytes": flash_bytes, "raw_bytes": self.raw_bytes,
                "bytes_per_frame": round(flash_bytes / frames, 4),
                "ratio_to_raw": round(flash_bytes / max(self.raw_bytes, 1), 4),
                "entropy_bytes_per_frame": round(entropy / frames, 4),
                "ratio_to_entropy": round(flash_bytes / entropy, 4) if entropy else None,
                "keyframe_bytes": self.keyframe_bytes(), "stream_bytes": len(self.stream),
                "symbols": list(self.symbols), "code_lengths": list(self.code.lengths),
                "worst_frame_bits": self.worst_frame_bits}

    def hxz(self) -> bytes:
        """The ``.hxz`` file: header, symbols and code lengths, segment rows, stream."""
        head = _HEAD.pack(MAGIC, self.width, self.value_bytes, len(self.symbols), 0,
                          len(self.segments), len(self.stream))
        syms = b"".join(_SYMBOL.pack(v, n) for v, n in zip(self.symbols, self.code.lengths,
                                                            strict=True))
        rows = b"".join(_SEGMENT.pack(s.offset, s.frames, s.crc) for s in self.segments)
        return head + syms + rows + self.stream


def _raw(frames: npt.NDArray[np.int64], value_bytes: int) -> bytes:
    dtype = "<u1" if value_bytes == 1 else "<u2"
    return np.ascontiguousarray(frames, dtype=dtype).tobytes()


def _symbols(frames: npt.NDArray[np.int64]) -> npt.NDArray[np.int64]:
    """(n - 1, width) the symbols of a segment: first differences from rest, then Δ²."""
    vel = np.diff(frames, axis=0)
    return np.diff(np.vstack([np.zeros((1, frames.shape[1]), dtype=np.int64), vel]), axis=0)


def compress(steps: npt.ArrayLike, rows: Sequence[tuple[int, int]],
             value_bytes: int | None = None) -> CompressedTable:
    """Compress (n, width) ``steps`` segment by segment; ``rows``: (first, frames) each.

    ``value_bytes``: the width of a player's values (1 or 2; None: the least that holds
    every step).

    Raises:
        NotCompressible: more than :data:`MAX_SYMBOLS` distinct symbols, or a value
            beyond 16 bits.
    """
    table = np.asarray(steps, dtype=np.int64)
    if table.ndim != 2 or table.size == 0:
        raise NotCompressible("no frames to compress")
    if table.min() < 0 or table.max() > 0xFFFF:
        raise NotCompressible("steps beyond 16 bits")
    least = 1 if table.max() <= 0xFF else 2
    if value_bytes is None:
        value_bytes = least
    if value_bytes not in (1, 2) or value_bytes < least:
        raise NotCompressible(f"steps up to {int(table.max())} in {value_bytes}-byte values")
    parts = [table[first:first + n] for first, n in rows]
    syms = [_symbols(p) for p in parts]
    counter: Counter[int] = Counter()
    for s in syms:
        counter.update(s.ravel().tolist())
    values = tuple(sorted(counter)) or (0,)
    if len(values) > MAX_SYMBOLS:
        raise NotCompressible(f"{len(values)} distinct second differences; the players' "
                              f"trees hold {MAX_SYMBOLS}")
    limit = 0x7F if value_bytes == 1 else 0x7FFF
    if max(abs(v) for v in values) > limit:
        raise NotCompressible(f"a second difference of {max(values, key=abs)} steps; "
                              f"expected at most {limit} a frame")
    counts = tuple(counter.get(v, 0) for v in values)
    code = prefix_code(huffman_lengths(counts))
    index = {v: i for i, v in enumerate(values)}
    stream = bytearray()
    segments: list[CompressedSegment] = []
    frame_bits: list[int] = []
    for part, sym in zip(parts, syms, strict=True):
        offset = len(stream)
        stream += _raw(part[:1], value_bytes)
        acc, nbits = 0, 0
        for row in sym:
            bits = 0
            for v in row:
                i = index[int(v)]
                n = code.lengths[i]
                acc = (acc << n) | code.codes[i]
                nbits += n
                bits += n
            frame_bits.append(bits)
        pad = -nbits % 8
        stream += (acc << pad).to_bytes((nbits + pad) // 8, "big") if nbits else b""
        segments.append(CompressedSegment(offset, int(part.shape[0]),
                                          crc16_ccitt(_raw(part, value_bytes))))
    return CompressedTable(int(table.shape[1]), value_bytes, values, code, counts,
                           tuple(segments), bytes(stream), tuple(frame_bits))


def read_hxz(data: bytes) -> tuple[list[npt.NDArray[np.int64]], CompressedTable]:
    """Decode an ``.hxz`` file: each segment's (frames, width) steps, and the table.

    Raises:
        ValueError: a malformed file, a code that is not a prefix code, a segment that
            runs past the stream or past its own bytes, or whose frames do not match its CRC.
    """
    if len(data) < _HEAD.size:
        raise ValueError("a file shorter than the header")
    magic, width, value_bytes, k, _, nseg, nstream = _HEAD.unpack_from(data)
    if magic != MAGIC or not 1 <= width <= 64 or value_bytes not in (1, 2) \
            or not 1 <= k <= MAX_SYMBOLS:
        raise ValueError("the HXZ1 header (width 1-64, 1 or 2 bytes a value, 1-64 symbols)")
    at = _HEAD.size
    need = at + k * _SYMBOL.size + nseg * _SEGMENT.size + nstream
    if len(data) != need:
        raise ValueError(f"{need} bytes as the header says; the file has {len(data)}")
    pairs = [_SYMBOL.unpack_from(data, at + i * _SYMBOL.size) for i in range(k)]
    at += k * _SYMBOL.size
    values = tuple(v for v, _ in pairs)
    code = prefix_code([n for _, n in pairs])
    rows = [CompressedSegment(*_SEGMENT.unpack_from(data, at + i * _SEGMENT.size))
            for i in range(nseg)]
    stream = data[at + nseg * _SEGMENT.size:]
    mask = (1 << (8 * value_bytes)) - 1
    out: list[npt.NDArray[np.int64]] = []
    bits_per_frame: list[int] = []
    for s, row in enumerate(rows):
        end = rows[s + 1].offset if s + 1 < nseg else nstream
        if not row.offset < end <= nstream or row.frames < 1:
            raise ValueError(f"segment {s}: offset {row.offset} and {row.frames} frames "
                             "inside the stream, in order")
        frames = _decode_segment(stream[row.offset:end], row.frames, width, value_bytes,
                                 values, code, mask, bits_per_frame, s)
        if crc16_ccitt(_raw(frames, value_bytes)) != row.crc:
            raise ValueError(f"segment {s}: its frames do not match its CRC")
        out.append(frames)
    counts: Counter[int] = Counter()
    table = CompressedTable(width, value_bytes, values, code,
                            tuple(counts.get(i, 0) for i in range(k)), tuple(rows),
                            bytes(stream), tuple(bits_per_frame))
    return out, table


def _decode_segment(data: bytes, frames: int, width: int, value_bytes: int,
                    values: tuple[int, ...], code: PrefixCode, mask: int,
                    bits_per_frame: list[int], s: int) -> npt.NDArray[np.int64]:
    """One segment's frames from its bytes (keyframe, then bits), as the players read it."""
    key = width * value_bytes
    if len(data) < key:
        raise ValueError(f"segment {s}: shorter than its keyframe")
    f = list(np.frombuffer(data[:key], dtype="<u1" if value_bytes == 1 else "<u2"))
    v = [0] * width
    out = [list(f)]
    bits = data[key:]
    pos = 0
    for _ in range(frames - 1):
        start = pos
        for j in range(width):
            ref = code.root
            while ref < LEAF:
                if pos >= 8 * len(bits):
                    raise ValueError(f"segment {s}: its code runs past its bytes")
                bit = (bits[pos >> 3] >> (7 - (pos & 7))) & 1
                pos += 1
                ref = code.nodes[ref][bit]
            v[j] = (v[j] + values[ref - LEAF]) & mask
            f[j] = (int(f[j]) + v[j]) & mask
        bits_per_frame.append(pos - start)
        out.append(list(f))
    if (pos + 7) // 8 != len(bits):
        raise ValueError(f"segment {s}: {len(bits) - (pos + 7) // 8} bytes after its code")
    return np.array(out, dtype=np.int64)
