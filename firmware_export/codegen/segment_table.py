"""The segment table in every target's output: C arrays, gpasm words, CSV, manifest rows.

A firmware plays a segment's ``count`` frames from ``first``, then the first frame of one
of its ``next`` segments (chosen by command). Every index is a uint16:

- ``<name>_seg_first[k]``, ``<name>_seg_count[k]``: frames of segment k;
- ``<name>_seg_kind[k]``: 0 hold, 1 start, 2 loop, 3 transition, 4 stop, 5 pose;
- ``<name>_seg_from[k]``, ``<name>_seg_to[k]``: move indices (``<NAME>_MOVE_<MOVE>``);
- ``<name>_seg_next_at[k]``, ``<name>_seg_next_count[k]``: its successors are
  ``<name>_seg_next[next_at .. next_at + next_count - 1]``.

In the gpasm include the same data is ``dw`` words: a row of 7 words per segment at
``<name>_segments`` (first, count, kind, from, to, next_at, next_count), then the
successor list at ``<name>_seg_next``.
"""

from __future__ import annotations

from typing import Any

from firmware_export.table import SEGMENT_KINDS, FrameTable, SegmentRow
from gaits.infra.errors import HexaplanError
from gaits.infra.fields import c_name

__all__ = ["segment_arrays", "c_segment_lines", "gpasm_segment_lines", "segments_csv",
           "segment_manifest", "segment_table_bytes", "ROW_WORDS"]

#: Words per segment in the gpasm table.
ROW_WORDS = 7


def macro(name: str) -> str:
    """An upper-case C identifier part for a segment or move name (:func:`c_name`)."""
    return c_name(name)


def require_distinct_macros(table: FrameTable) -> None:
    """Refuse two moves or two segments that would become the same C macro.

    Raises:
        HexaplanError: naming both and the macro.
    """
    for what, names in (("moves", list(table.moves)), ("segments",
                                                        [r.name for r in table.segments])):
        seen: dict[str, str] = {}
        for name in names:
            other = seen.setdefault(macro(name), name)
            if other != name:
                raise HexaplanError(f"{what}: {other!r} and {name!r} would both be the C "
                                    f"name {macro(name)}; expected names that differ in more "
                                    "than '-', '_', '.', '->' and case")


def segment_arrays(table: FrameTable) -> dict[str, list[int]]:
    """The table's arrays (each a list of ints), as the C and gpasm outputs hold them."""
    move = {m: i for i, m in enumerate(table.moves)}
    rows = table.segments
    nxt: list[int] = []
    at: list[int] = []
    for r in rows:
        at.append(len(nxt))
        nxt += list(r.next)
    return {
        "first": [r.first for r in rows], "count": [r.frames for r in rows],
        "kind": [SEGMENT_KINDS.index(r.kind) for r in rows],
        "from": [move[r.source] for r in rows], "to": [move[r.target] for r in rows],
        "next_at": at, "next_count": [len(r.next) for r in rows], "next": nxt,
    }


def segment_table_bytes(table: FrameTable) -> int:
    """Program memory of the segment table [bytes]: uint16 per entry."""
    arrays = segment_arrays(table)
    return 2 * sum(len(v) for v in arrays.values())


def c_segment_lines(table: FrameTable, up: str, rom: str, attribute: str = "") -> list[str]:
    """C lines declaring the segment table.

    ``rom`` leads each declaration (``static const``, or the header's storage macro) and
    ``attribute`` follows the declarator (`` PROGMEM`` on an AVR).
    """
    if not table.segments:
        return []
    require_distinct_macros(table)
    arrays = segment_arrays(table)
    lines = ["/* Segment table: play seg_count[k] frames from seg_first[k], then one of",
             " * seg_next[seg_next_at[k] ...] (seg_next_count[k] of them). Kinds: "
             + ", ".join(f"{i} {k}" for i, k in enumerate(SEGMENT_KINDS)) + ". */",
             f"#define {up}_SEGMENTS {len(table.segments)}u",
             f"#define {up}_MOVES {len(table.moves)}u"]
    lines += [f"#define {up}_MOVE_{macro(m)} {i}u" for i, m in enumerate(table.moves)]
    lines += [f"#define {up}_SEG_{macro(r.name)} {i}u  /* {r.name} */"
              for i, r in enumerate(table.segments)]
    for key in ("first", "count", "kind", "from", "to", "next_at", "next_count", "next"):
        values = arrays[key] or [0]
        lines.append(f"{rom} uint16_t {table.name}_seg_{key}[{len(values)}]{attribute} = {{")
        for i in range(0, len(values), 16):
            lines.append("    " + ", ".join(str(v) for v in values[i:i + 16]) + ",")
        lines.append("};")
    lines.append("")
    return lines


def gpasm_segment_lines(table: FrameTable) -> list[str]:
    """Gpasm lines: segment rows of :data:`ROW_WORDS` words, then the successor list."""
    if not table.segments:
        return []
    up = table.name.upper()
    arrays = segment_arrays(table)
    lines = [f"{up}_SEGMENTS    equ D'{len(table.segments)}'",
             f"{up}_SEG_NEXTS   equ D'{len(arrays['next'])}'",
             f"; segment rows, {ROW_WORDS} words each: first, count, kind, from, to, "
             "next_at, next_count", f"{table.name}_segments:"]
    for i, r in enumerate(table.segments):
        words = [arrays[k][i] for k in ("first", "count", "kind", "from", "to", "next_at",
                                        "next_count")]
        lines.append("    dw " + ", ".join(f"D'{w}'" for w in words) + f"  ; {i} {r.name}")
    lines.append(f"{table.name}_seg_next:")
    nxt = arrays["next"]
    for i in range(0, len(nxt), 16):
        lines.append("    dw " + ", ".join(f"D'{w}'" for w in nxt[i:i + 16]))
    if not nxt:
        lines.append("    dw D'0'  ; no successors")
    return lines


def segments_csv(table: FrameTable) -> str:
    """The segment table as CSV, for targets whose output has no room for it."""
    lines = ["index,name,kind,from,to,first_frame,frames,next"]
    for i, r in enumerate(table.segments):
        lines.append(f"{i},{r.name},{r.kind},{r.source},{r.target},{r.first},{r.frames},"
                     + " ".join(str(k) for k in r.next))
    return "\n".join(lines) + "\n"


def segment_manifest(table: FrameTable, row_bytes: int) -> list[dict[str, Any]]:
    """The manifest's ``segments``: one mapping per row, with its flash bytes."""
    return [{"index": i, "name": r.name, "kind": r.kind, "from": r.source, "to": r.target,
             "first_frame": r.first, "frames": r.frames,
             "next": [table.segments[k].name for k in r.next], "next_index": list(r.next),
             "bytes": r.frames * row_bytes} for i, r in enumerate(table.segments)]


def rows_from(names: list[str], frames: list[int], kinds: list[str], sources: list[str],
              targets: list[str], nexts: list[tuple[str, ...]]) -> tuple[SegmentRow, ...]:
    """Rows for segments stored back to back in ``names`` order."""
    index = {n: i for i, n in enumerate(names)}
    out, first = [], 0
    for n, k, kind, a, b, nx in zip(names, frames, kinds, sources, targets, nexts,
                                    strict=True):
        out.append(SegmentRow(n, kind, a, b, first, k,
                              tuple(index[x] for x in nx if x in index)))
        first += k
    return tuple(out)
