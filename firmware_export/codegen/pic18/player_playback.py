"""The PIC18 player's playback, as gpasm lines: the segment state machine and the fetch.

After each frame's pulses the player picks the next frame by its state (0 stand, 1 start,
2 loop, 3 stop requested, 4 stop, 5 hold) and reads it from the table with ``TBLRD*+``
into ``nxt0..nxt17``; this runs in the idle part of the frame, in no counted path.
"""

from __future__ import annotations

from firmware_export.table import FrameTable

__all__ = ["next_frame_logic", "fetch_and_table", "fetch_lines", "table_lines"]


def next_frame_logic(has_stop: bool, has_start: bool) -> list[str]:
    """After the pulses: choose the next frame index by the playback state, fetch it."""
    return [
        "; ---- idle part of the frame: next frame by state ----",
        "    movf state, W, A",
        "    bz st_stand",
        "    movlw D'1'",
        "    cpfseq state, A",
        "    bra not_start",
        "    call advance               ; start: next frame; at LOOP_FIRST the loop begins",
        "    movlw low LOOP_FIRST",
        "    cpfseq frm_l, A",
        "    bra go",
        "    movlw high LOOP_FIRST",
        "    cpfseq frm_h, A",
        "    bra go",
        "    movlw D'2'",
        "    movwf state, A",
        "    bra go",
        "not_start:",
        "    movlw D'4'",
        "    cpfseq state, A",
        "    bra not_stop",
        "    movlw low STOP_LAST        ; stop: advance until its last frame, then hold",
        "    cpfseq frm_l, A",
        "    bra stop_next",
        "    movlw high STOP_LAST",
        "    cpfseq frm_h, A",
        "    bra stop_next",
        "    movlw D'5'",
        "    movwf state, A",
        "    bra go",
        "stop_next:",
        "    call advance",
        "    bra go",
        "not_stop:",
        "    movlw D'5'",
        "    cpfslt state, A",
        "    bra go                     ; hold: the same frame again",
        "    btfss PORTC, 5, A          ; loop (2) or stop requested (3)",
        "    bsf state, 0, A            ; 2 -> 3 when RC5 is low",
        "    movlw low LOOP_LAST",
        "    cpfseq frm_l, A",
        "    bra loop_next",
        "    movlw high LOOP_LAST",
        "    cpfseq frm_h, A",
        "    bra loop_next",
        "    btfss state, 0, A          ; at the loop's last frame",
        "    bra wrap",
        *([] if has_stop else ["    bra wrap                   ; no stop segment: loop on"]),
        "    movlw D'4'",
        "    movwf state, A",
        "    movlw low STOP_FIRST",
        "    movwf frm_l, A",
        "    movlw high STOP_FIRST",
        "    movwf frm_h, A",
        "    bra go",
        "wrap:",
        "    movlw low LOOP_FIRST",
        "    movwf frm_l, A",
        "    movlw high LOOP_FIRST",
        "    movwf frm_h, A",
        "    bra go",
        "loop_next:",
        "    call advance",
        "    bra go",
        "st_stand:",
        "    decfsz stand, F, A         ; hold frame 0, then start",
        "    bra go",
        f"    movlw D'{1 if has_start else 2}'             ; start (or straight into the loop)",
        "    movwf state, A",
        "go:",
        "    call fetch",
        "    goto wait",
        "",
        "advance:",
        "    infsnz frm_l, F, A",
        "    incf frm_h, F, A",
        "    return",
    ]


def fetch_and_table(table: FrameTable) -> list[str]:
    """``fetch``: TBLPTR = table + 18 * frame; 18 TBLRD*+ into nxt; then the table."""
    return fetch_lines(table) + ["", "    org 0x0800"] + table_lines(table) + ["    end"]


def fetch_lines(table: FrameTable) -> list[str]:
    """``fetch``: TBLPTR = table + width * frame; width TBLRD*+ into ``nxt0..``."""
    w = table.width
    lines = [
        "",
        "fetch:                         ; PRODH:PRODL = 18 * frame, added to the table start",
        "    movf frm_l, W, A",
        f"    mullw D'{w}'",
        "    movff PRODL, TBLPTRL",
        "    movff PRODH, TBLPTRH",
        "    movf frm_h, W, A",
        f"    mullw D'{w}'",
        "    movf PRODL, W, A",
        "    addwf TBLPTRH, F, A",
        "    clrf TBLPTRU, A",
        "    movlw low table",
        "    addwf TBLPTRL, F, A",
        "    movlw high table",
        "    addwfc TBLPTRH, F, A",
        "    movlw upper table",
        "    addwfc TBLPTRU, F, A",
    ]
    for k in range(w):
        lines += ["    tblrd*+", f"    movff TABLAT, nxt{k}"]
    return lines + ["    return"]


def table_lines(table: FrameTable) -> list[str]:
    """The frames as ``db`` lines at label ``table`` (two bytes a program word)."""
    w = table.width
    lines = ["table:"]
    data = table.data
    row = w * table.bytes_per_step
    for k in range(table.frames):
        chunk = data[k * row:(k + 1) * row]
        lines.append("    db " + ", ".join(f"0x{b:02X}" for b in chunk) + f"  ; frame {k}")
    return lines
