"""The PIC18 library player's decoder of a compressed table (gpasm lines).

The stream (:mod:`firmware_export.compression.delta_table`) lies in program flash at
``cstream``; its tree and symbol values are copied at power-up into RAM bank 1 (``TREE``,
read with ``PLUSW0``). ``keyload`` reads a segment's keyframe into ``nxt0..`` and clears the
velocities ``vel0..``; ``decode`` reads the next frame's symbols, one bit at a time through
the tree, and for each joint does ``vel += d; nxt += vel`` (8-bit, wrapping: exact, since
every step is 0-255). Both run in the frame's idle time, after the pulses and before the
first Timer2 flag of the frame (:data:`BUDGET_CYCLES`), so the EUSART is read as before.

The FSRs are stepped with ``incf FSRnL`` (``nxt0..`` and ``vel0..`` each lie in one page),
not with ``POSTINCn``: gpsim 0.31 reads ``INDFn`` and ``POSTINCn`` at the address before an
earlier ``POSTINCn`` step when the register is read, modified and written (measured: ``addwf
POSTINC1, F`` after ``movf POSTINC1`` added the previous joint's value), and silicon runs
both forms alike.

Cycles, silicon (``TBLRD`` 2 cycles; gpsim 0.31 counts 1): :func:`decode_cycles` of a
frame's code bits, counted from this code's instructions, and checked at export against
:data:`BUDGET_CYCLES`.
"""

from __future__ import annotations

import math

from firmware_export.compression import CompressedTable
from firmware_export.compression.prefix_code import LEAF

__all__ = ["decoder_variables", "decoder_init_lines", "decoder_lines", "stream_lines",
           "segment_row_bytes", "decode_cycles", "BUDGET_CYCLES", "TREE_RAM",
           "SEGROW_BYTES", "tree_bytes", "tree_lines", "db_lines", "MAX_PIC18_SYMBOLS"]

#: The most symbols the decoder takes: the tree and values within ``PLUSW0``'s reach
#: (2 (symbols - 1) + symbols <= 128 bytes).
MAX_PIC18_SYMBOLS = 43
#: Bank 1: the tree, then the symbol values.
TREE_RAM = 0x100
#: Bytes of one compressed segment row: keyframe address (3), frame count (2).
SEGROW_BYTES = 5
#: From the frame's start to its first Timer2 flag (4 ms at 16 MIPS) [cycles]; the pulses
#: (about 2.1 ms) and the logic come first, :data:`LOGIC_CYCLES` at most.
FLAG_CYCLES = 64_000
PULSE_CYCLES = 14_400 + 256 * 75 + 600
LOGIC_CYCLES = 400
BUDGET_CYCLES = FLAG_CYCLES - PULSE_CYCLES - LOGIC_CYCLES
# decode: call, set-up and save (28), per joint (17), per bit (12), per byte loaded (5)
_FIXED, _JOINT, _BIT, _BYTE = 28, 17, 12, 5


def decode_cycles(bits: int, width: int = 18) -> int:
    """Silicon cycles of ``decode`` for a frame of ``bits`` code bits (an upper bound)."""
    return _FIXED + _JOINT * width + _BIT * bits + _BYTE * math.ceil(bits / 8)


def decoder_variables(width: int) -> str:
    """The decoder's RAM (access bank), for the player's cblock."""
    return ", ".join([*(f"vel{k}" for k in range(width)),
                      "bpl, bph, bpu, bbuf, bcnt, jcnt, ref"])


def tree_bytes(table: CompressedTable) -> int:
    """Flash (and RAM) of the tree and the values [bytes]."""
    return 2 * len(table.code.nodes) + len(table.symbols)


def decoder_init_lines(table: CompressedTable) -> list[str]:
    """At power-up: the tree and values from flash into bank 1."""
    n = tree_bytes(table)
    return [
        "    movlw low ctree            ; the tree and the symbol values into bank 1",
        "    movwf TBLPTRL, A",
        "    movlw high ctree",
        "    movwf TBLPTRH, A",
        "    movlw upper ctree",
        "    movwf TBLPTRU, A",
        f"    lfsr 0, 0x{TREE_RAM:03X}",
        f"    movlw D'{n}'",
        "    movwf jcnt, A",
        "tree_copy:",
        "    tblrd*+",
        "    movff TABLAT, POSTINC0",
        "    decfsz jcnt, F, A",
        "    bra tree_copy",
    ]


def decoder_lines(table: CompressedTable) -> list[str]:
    """``keyload`` (TBLPTR from ``bp``: the keyframe) and ``decode`` (the next frame)."""
    w = table.width
    values_at = 2 * len(table.code.nodes)
    lines = [
        "",
        "keyload:                       ; the keyframe at bp into nxt, velocities 0",
        "    movff bpl, TBLPTRL",
        "    movff bph, TBLPTRH",
        "    movff bpu, TBLPTRU",
    ]
    for k in range(w):
        lines += ["    tblrd*+", f"    movff TABLAT, nxt{k}", f"    clrf vel{k}, A"]
    lines += [
        "    clrf bcnt, A",
        "    bra bp_save",
        "",
        "decode:                        ; the next frame: per joint a symbol, vel += d,",
        "    movff bpl, TBLPTRL         ; nxt += vel",
        "    movff bph, TBLPTRH",
        "    movff bpu, TBLPTRU",
        f"    lfsr 0, 0x{TREE_RAM:03X}",
        "    lfsr 1, nxt0",
        "    lfsr 2, vel0",
        f"    movlw D'{w}'",
        "    movwf jcnt, A",
        "dec_joint:",
        f"    movlw D'{table.code.root}'",
        "    movwf ref, A",
        "dec_walk:",
        "    btfsc ref, 7, A            ; a leaf: the symbol",
        "    bra dec_leaf",
        "    movf bcnt, F, A",
        "    bnz dec_bit",
        "    tblrd*+                    ; the next 8 bits",
        "    movff TABLAT, bbuf",
        "    movlw D'8'",
        "    movwf bcnt, A",
        "dec_bit:",
        "    decf bcnt, F, A",
        "    rlcf bbuf, F, A            ; most significant bit first, into C",
        "    rlcf ref, W, A             ; 2 node + bit",
        "    movf PLUSW0, W, A",
        "    movwf ref, A",
        "    bra dec_walk",
        "dec_leaf:",
        "    movf ref, W, A",
        f"    andlw D'{LEAF - 1}'",
        f"    addlw D'{values_at}'",
        "    movf PLUSW0, W, A          ; d",
        "    addwf INDF2, F, A          ; vel += d",
        "    movf INDF2, W, A",
        "    incf FSR2L, F, A           ; FSRs stepped by hand, not POSTINC (see above)",
        "    addwf INDF1, F, A          ; nxt += vel",
        "    incf FSR1L, F, A",
        "    decfsz jcnt, F, A",
        "    bra dec_joint",
        "bp_save:",
        "    movff TBLPTRL, bpl",
        "    movff TBLPTRH, bph",
        "    movff TBLPTRU, bpu",
        "    return",
    ]
    return lines


def segment_row_bytes(table: CompressedTable, at: int) -> list[int]:
    """Each segment's keyframe address (``at`` + offset, 3 bytes) and frame count (2)."""
    out: list[int] = []
    for s in table.segments:
        a = at + s.offset
        out += [a & 0xFF, (a >> 8) & 0xFF, (a >> 16) & 0xFF, s.frames & 0xFF, s.frames >> 8]
    return out


def db_lines(label: str, data: bytes | list[int], note: str) -> list[str]:
    """``data`` as one stream of ``db`` lines (16 bytes, even, a line: no padding inside)."""
    lines = [f"{label}:                        ; {note}"]
    for k in range(0, len(data), 16):
        lines.append("    db " + ", ".join(f"0x{b:02X}" for b in data[k:k + 16]))
    return lines


def stream_lines(table: CompressedTable) -> list[str]:
    """The stream at ``cstream`` (its address is the caller's ``org``)."""
    return db_lines("cstream", table.stream, f"{len(table.segments)} segments: keyframe, code bits")


def tree_lines(table: CompressedTable) -> list[str]:
    """The tree (two references a node) and the symbols' values (signed bytes)."""
    data = [r for node in table.code.nodes for r in node] + [v & 0xFF for v in table.symbols]
    return db_lines("ctree", data, "tree (bit 0, bit 1 a node; >= 0x80 a leaf), then values "
               + ", ".join(str(v) for v in table.symbols))
