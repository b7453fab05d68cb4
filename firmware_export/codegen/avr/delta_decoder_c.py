"""The AVR players' decoder of a compressed table (C for avr-gcc and avr-libc).

The stream (:mod:`firmware_export.compression.delta_table`) lies in flash in parts of at
most 32,767 bytes (avr-gcc's object limit), whole segments in each; every segment row gives
its part, its offset there and its frame count. ``keyload(seg)`` reads the segment's
keyframe into ``cur`` and clears the velocities ``vel``; ``decode()`` reads the next frame,
one bit at a time through the tree (``ctree``: two references a node, a reference of 0x80
or more a leaf), and for each servo does ``vel += d; cur += vel`` in 16 bits (wrapping:
exact, since every value fits). On the ATmega2560 the tables are read with
``pgm_read_*_far`` (they may lie above 64 KB); on the ATmega328P with ``pgm_read_*``.
"""

from __future__ import annotations

from firmware_export.compression import CompressedTable

__all__ = ["decoder_c", "stream_parts", "row_bytes", "flash_bytes", "PART_BYTES"]

#: Bytes a C array may hold (avr-gcc's object limit).
PART_BYTES = 32767
#: Flash of one segment row: part (1), offset (2), frames (2) [bytes].
row_bytes = 5


def flash_bytes(table: CompressedTable) -> int:
    """The decoder's tables in flash: stream, segment rows, tree and values [bytes]."""
    return (len(table.stream) + row_bytes * len(table.segments) + 2 * len(table.code.nodes)
            + 2 * len(table.symbols))


def stream_parts(table: CompressedTable) -> list[tuple[int, int]]:
    """(start, end) in the stream of each part: whole segments, at most :data:`PART_BYTES`.

    Raises:
        ValueError: a segment longer than a part.
    """
    ends = [s.offset for s in table.segments[1:]] + [len(table.stream)]
    parts: list[tuple[int, int]] = []
    start = 0
    for seg, end in zip(table.segments, ends, strict=True):
        if end - seg.offset > PART_BYTES:
            raise ValueError(f"a segment of {end - seg.offset} compressed bytes; expected at "
                             f"most {PART_BYTES}")
        if end - start > PART_BYTES:
            parts.append((start, seg.offset))
            start = seg.offset
    parts.append((start, len(table.stream)))
    return parts


def _bytes_array(name: str, data: bytes) -> list[str]:
    lines = [f"static const uint8_t {name}[{max(len(data), 1)}] PROGMEM = {{"]
    for k in range(0, len(data), 24):
        lines.append("    " + ", ".join(str(b) for b in data[k:k + 24]) + ",")
    if not data:
        lines.append("    0,")
    return [*lines, "};"]


def decoder_c(table: CompressedTable, far: bool) -> list[str]:
    """The decoder's tables and ``keyload``/``decode``; ``far``: ATmega2560 far reads."""
    if table.value_bytes != 2:
        raise ValueError("the AVR decoders read 16-bit keyframes")
    parts = stream_parts(table)
    part_of: list[int] = []
    for s in table.segments:
        part_of.append(next(k for k, (a, b) in enumerate(parts) if a <= s.offset < b))
    addr = "uint32_t" if far else "uint16_t"
    byte = "pgm_read_byte_far" if far else "pgm_read_byte"
    word = "pgm_read_word_far" if far else "pgm_read_word"
    where = "pgm_get_far_address" if far else "(uint16_t)"
    tree = bytes(r for node in table.code.nodes for r in node)
    lines = [
        "/* compressed frames: per segment a keyframe, then a Huffman-coded second "
        "difference",
        " * per servo and frame (docs/compressed-tables.md) */",
    ]
    for k, (a, b) in enumerate(parts):
        lines += _bytes_array(f"cstream_{k}", table.stream[a:b])
    lines += _bytes_array("ctree", tree)
    lines += [f"static const int16_t cvalues[{len(table.symbols)}] PROGMEM = {{"
              + ", ".join(str(v) for v in table.symbols) + "};"]
    lines += [f"static const uint8_t cseg_part[{len(table.segments)}] PROGMEM = {{"
              + ", ".join(str(p) for p in part_of) + "};"]
    offsets = [s.offset - parts[p][0] for s, p in zip(table.segments, part_of, strict=True)]
    lines += [f"static const uint16_t cseg_offset[{len(table.segments)}] PROGMEM = {{"]
    lines += ["    " + ", ".join(str(v) for v in offsets[k:k + 16]) + ","
              for k in range(0, len(offsets), 16)]
    lines += ["};", f"static const uint16_t cseg_frames[{len(table.segments)}] PROGMEM = {{"]
    frames = [s.frames for s in table.segments]
    lines += ["    " + ", ".join(str(v) for v in frames[k:k + 16]) + ","
              for k in range(0, len(frames), 16)]
    lines += [
        "};",
        "",
        f"#define ROOT {table.code.root}u",
        "static uint16_t cur[CHANNELS], vel[CHANNELS];",
        f"static {addr} bp;",
        "static uint8_t bbuf, bcnt;",
        "",
        f"static {addr} part_address(uint8_t p)",
        "{",
        "    (void)p;",
        *[f"    if (p == {k}u) return {where}(cstream_{k});" for k in range(len(parts) - 1)],
        f"    return {where}(cstream_{len(parts) - 1});",
        "}",
        "",
        "static uint16_t seg_frames(uint8_t seg)",
        "{",
        f"    return {word}({where}(cseg_frames) + 2u * seg);",
        "}",
        "",
        "/* segment seg's keyframe into cur, the velocities 0 */",
        "static void keyload(uint8_t seg)",
        "{",
        "    uint8_t c;",
        f"    bp = part_address({byte}({where}(cseg_part) + seg))",
        f"        + {word}({where}(cseg_offset) + 2u * seg);",
        "    for (c = 0; c < CHANNELS; c++, bp += 2u) {",
        f"        cur[c] = {word}(bp);",
        "        vel[c] = 0;",
        "    }",
        "    bcnt = 0;",
        "}",
        "",
        "/* the next frame: a symbol per servo, most significant bit first; vel += d, "
        "cur += vel */",
        "static void __attribute__((noinline)) decode(void)",
        "{",
        "    uint8_t c, ref;",
        "    for (c = 0; c < CHANNELS; c++) {",
        "        ref = ROOT;",
        "        while (ref < 0x80u) {",
        "            if (!bcnt) {",
        f"                bbuf = {byte}(bp++);",
        "                bcnt = 8u;",
        "            }",
        "            bcnt--;",
        f"            ref = {byte}({where}(ctree) + 2u * ref + (bbuf >> 7));",
        "            bbuf <<= 1;",
        "        }",
        f"        vel[c] += (uint16_t){word}({where}(cvalues) + 2u * (ref & 0x7Fu));",
        "        cur[c] += vel[c];",
        "    }",
        "}",
    ]
    return lines
