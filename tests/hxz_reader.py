"""An HXZ1 reader written from docs/compressed-tables.md alone, for the tests.

It shares nothing with hexaplan's reader: codes are bit strings handed out by the canonical
rule, the stream is read as a string of '0' and '1', and each symbol is the one code the
string starts with.
"""

from __future__ import annotations

import binascii
import struct


class Unreadable(Exception):
    """The file is not a well-formed HXZ1 table, or a segment fails its CRC."""


def canonical_codes(lengths: list[int]) -> dict[str, int]:
    """Bit string -> symbol index, by the canonical rule (RFC 1951, 3.2.2)."""
    count = [0] * 17
    for n in lengths:
        count[n] += 1
    count[0] = 0
    code, first = 0, [0] * 17
    for bits in range(1, 17):
        code = (code + count[bits - 1]) << 1
        first[bits] = code
    out = {}
    for s, n in enumerate(lengths):
        if n:
            out[format(first[n], f"0{n}b")] = s
            first[n] += 1
    return out


def read(data: bytes) -> tuple[list[list[list[int]]], dict]:
    """Each segment's frames (lists of values), and the header's figures."""
    if data[:4] != b"HXZ1" or len(data) < 14:
        raise Unreadable("magic")
    width, vbytes, k, _zero, nseg, nstream = struct.unpack("<BBBBHI", data[4:14])
    at = 14
    values, lengths = [], []
    for _ in range(k):
        v, n = struct.unpack("<hB", data[at:at + 3])
        values.append(v)
        lengths.append(n)
        at += 3
    rows = []
    for _ in range(nseg):
        rows.append(struct.unpack("<IHH", data[at:at + 8]))
        at += 8
    stream = data[at:]
    if len(stream) != nstream:
        raise Unreadable("stream length")
    codes = canonical_codes(lengths)
    alone = len(values) == 1 and lengths == [0]
    if not alone and sum(2 ** -n for n in lengths if n) != 1:
        raise Unreadable("not a complete prefix code")
    mod = 1 << (8 * vbytes)
    segments = []
    for i, (offset, frames, crc) in enumerate(rows):
        end = rows[i + 1][0] if i + 1 < nseg else nstream
        chunk = stream[offset:end]
        key = chunk[:width * vbytes]
        f = [int.from_bytes(key[j * vbytes:(j + 1) * vbytes], "little") for j in range(width)]
        v = [0] * width
        bits = "".join(format(b, "08b") for b in chunk[width * vbytes:])
        pos = 0
        out = [list(f)]
        for _ in range(frames - 1):
            for j in range(width):
                if alone:
                    s = 0
                else:
                    n = 1
                    while bits[pos:pos + n] not in codes:
                        n += 1
                        if pos + n > len(bits) or n > 16:
                            raise Unreadable(f"segment {i}: no code")
                    s = codes[bits[pos:pos + n]]
                    pos += n
                v[j] = (v[j] + values[s]) % mod
                f[j] = (f[j] + v[j]) % mod
            out.append(list(f))
        raw = b"".join(x.to_bytes(vbytes, "little") for row in out for x in row)
        if binascii.crc_hqx(raw, 0xFFFF) != crc:
            raise Unreadable(f"segment {i}: CRC")
        segments.append(out)
    return segments, {"width": width, "value_bytes": vbytes, "symbols": values,
                      "lengths": lengths, "stream_bytes": nstream}
