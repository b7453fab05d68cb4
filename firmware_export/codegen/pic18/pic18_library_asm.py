"""The PIC18 library player: every segment of a motion library, moves chosen on serial commands.

The pulses are the walk player's, cycle for cycle (:func:`pulse_lines`): every width 900 µs +
step x 4.6875 µs, frames 320,000 cycles apart from Timer2, all channels rising within one
step. Around them:

- **Commands** arrive on the EUSART (RX on RC7, TX on RC6, 8N1, :data:`BAUD` baud: BRGH = 1,
  SPBRG = :data:`SPBRG` at 64 MHz, 57,971 baud, +0.64 %). One byte is one command; it is
  mapped through a 128-entry table (``cmdmap``) to a goal, and a later command replaces an
  earlier one that has not taken effect. Unknown bytes are ignored; a framing error drops
  its byte, an overrun is cleared (CREN off and on): neither stalls the player.
- The EUSART is read while the player waits for Timer2, except in the frame's last 4 ms
  (a tight wait keeps the frame start exact) and in the 2.1 ms pulse window: about 6.2 ms
  a frame unread, which the EUSART's 2-byte FIFO covers. So :data:`BYTES_PER_FRAME` command
  bytes a frame are never lost; more within those 6.2 ms may overrun (and are dropped).
- **Routing**: at each segment's end the next segment is ``routes[segment][goal]``, computed
  on the PC (:mod:`firmware_export.routes`); its index is sent on TX as one byte
  when it starts (a one-frame hold held on is reported once). RC5 low sets the goal to
  ``stand`` (an emergency stop at the next segment boundary, whatever was commanded).
- At power-up the first frame is held for ``STAND`` frames, then segment 0 starts (a
  library's ``hold:stand``, which holds until a command; a sequence's first segment).

Tables in program flash, read with ``TBLRD`` in the idle part of the frame: the frames,
``segrows`` (first frame and count, 2 bytes each, per segment), ``routes`` (one byte per
segment and goal) and ``cmdmap``.
"""

from __future__ import annotations

from firmware_export.codegen.pic18 import pic18_decoder_asm as dec
from firmware_export.codegen.pic18.pic18_player_asm import (
    cblock_lines,
    check_table,
    config_lines,
    init_lines,
    parse_pin,
    pins_comment,
    pulse_lines,
)
from firmware_export.codegen.pic18.player_playback import fetch_lines, table_lines
from firmware_export.compression import CompressedTable
from firmware_export.routes import Routes
from firmware_export.table import FrameTable

__all__ = ["library_player_asm", "BAUD", "SPBRG", "BYTES_PER_FRAME", "STAND_FRAMES"]

#: The EUSART's baud rate, and its divisor at 64 MHz with BRGH = 1, BRG16 = 0.
BAUD = 57600
SPBRG = 68
#: Command bytes a frame takes without loss (the EUSART's receive FIFO).
BYTES_PER_FRAME = 2
#: Frames the first frame is held at power-up.
STAND_FRAMES = 25
_NO_GOAL = 0xFF
#: Where the tables start in program flash (the code fits below) [bytes].
TABLE_AT = 0x0800


def _tblptr(label: str, index_reg: str, scale: int) -> list[str]:
    """TBLPTR = label + scale * index_reg (an 8-bit register)."""
    return [f"    movf {index_reg}, W, A", f"    mullw D'{scale}'",
            f"    movlw low {label}", "    addwf PRODL, W, A", "    movwf TBLPTRL, A",
            f"    movlw high {label}", "    addwfc PRODH, W, A", "    movwf TBLPTRH, A",
            f"    movlw upper {label}", "    clrf TBLPTRU, A", "    addwfc TBLPTRU, F, A"]


def _watchdog(frames: int | None, stand: int) -> list[str]:
    """Each frame: one frame less of the link's quiet time; none left: the goal is stand."""
    if frames is None or stand == _NO_GOAL:
        return []
    return [
        "    movf wd_l, W, A            ; link watchdog: frames left without a byte",
        "    iorwf wd_h, W, A",
        "    bz wd_fired",
        "    decf wd_l, F, A",
        "    movlw D'0'",
        "    subwfb wd_h, F, A",
        "    movf wd_l, W, A",
        "    iorwf wd_h, W, A",
        "    bnz wd_ok",
        "wd_fired:                      ; quiet too long: stand, as RC5",
        f"    movlw D'{stand}'",
        "    movwf goal, A",
        "wd_ok:",
    ]


def _watchdog_reset(frames: int | None) -> list[str]:
    """A byte received: the watchdog's frames again."""
    if frames is None:
        return []
    return [f"    movlw low D'{frames}'         ; a byte: the watchdog starts again",
            "    movwf wd_l, A",
            f"    movlw high D'{frames}'",
            "    movwf wd_h, A"]


def _logic(routes: Routes, packed: bool, watchdog: int | None) -> list[str]:
    """After the pulses: commands, RC5, the next frame or segment, then the fetch.

    ``packed``: the table is compressed: a segment starts from its keyframe (``keyload``),
    each later frame is decoded from the previous one (``decode``), a held frame is kept.
    ``watchdog``: frames without a received byte before the goal becomes stand (None:
    never).
    """
    ng = len(routes.goals)
    row = dec.SEGROW_BYTES if packed else 4
    first = (["    tblrd*+", "    movff TABLAT, bpl", "    tblrd*+", "    movff TABLAT, bph",
              "    tblrd*+", "    movff TABLAT, bpu"] if packed else
             ["    tblrd*+", "    movff TABLAT, frm_l", "    tblrd*+", "    movff TABLAT, frm_h"])
    stand = routes.stand_goal if routes.stand_goal is not None else _NO_GOAL
    return [
        "; ---- idle part of the frame: commands, stop input, next frame ----",
        "    call rx_drain",
        *_watchdog(watchdog, stand),
        *([] if stand == _NO_GOAL else [
            "    btfsc PORTC, 5, A          ; RC5 low: stand, whatever was commanded",
            "    bra no_estop",
            f"    movlw D'{stand}'",
            "    movwf goal, A",
            "no_estop:"]),
        "    movf stand, W, A",
        "    bz playing",
        "    decfsz stand, F, A         ; power-up: hold the first frame",
        "    bra " + ("wait_go" if packed else "go"),
        "    clrf seg, A                ; then segment 0 starts",
        "    bra seg_start",
        "playing:",
        "    decf rem_l, F, A           ; frames left in the segment",
        "    movlw D'0'",
        "    subwfb rem_h, F, A",
        "    movf rem_l, W, A",
        "    iorwf rem_h, W, A",
        "    bz seg_end",
        *(["    call decode                ; the next frame from this one",
           "    goto wait"] if packed else
          ["    infsnz frm_l, F, A", "    incf frm_h, F, A", "    bra go"]),
        "seg_end:                       ; next = routes[seg][goal]",
        "    movff seg, prev",
        *_tblptr("routes", "seg", ng),
        "    movf goal, W, A",
        "    addwf TBLPTRL, F, A",
        "    movlw D'0'",
        "    addwfc TBLPTRH, F, A",
        "    addwfc TBLPTRU, F, A",
        "    tblrd*",
        "    movff TABLAT, seg",
        "seg_start:                     ; first frame, rem = count; report seg on TX",
        *_tblptr("segrows", "seg", row),
        *first,
        "    tblrd*+",
        "    movff TABLAT, rem_l",
        "    tblrd*+",
        "    movff TABLAT, rem_h",
        "    movf seg, W, A             ; a one-frame hold held on: not reported again",
        "    cpfseq prev, A",
        "    bra report",
        "    decf rem_l, W, A",
        "    iorwf rem_h, W, A",
        "    bz go",
        "report:",
        "    movff seg, TXREG1",
        "go:",
        "    call " + ("keyload" if packed else "fetch"),
        *(["wait_go:"] if packed else []),
        "    goto wait",
        "",
        "rx_drain:                      ; every byte in the FIFO; errors cleared",
        "    btfss PIR1, RC1IF, A",
        "    return",
        "    btfsc RCSTA1, OERR, A",
        "    bra rx_overrun",
        "    btfsc RCSTA1, FERR, A",
        "    bra rx_framing",
        "    movf RCREG1, W, A",
        "    movwf rxb, A",
        *_watchdog_reset(watchdog),
        "    btfsc rxb, 7, A            ; not ASCII: ignored",
        "    bra rx_drain",
        "    movlw low cmdmap",
        "    addwf rxb, W, A",
        "    movwf TBLPTRL, A",
        "    movlw high cmdmap",
        "    clrf TBLPTRH, A",
        "    addwfc TBLPTRH, F, A",
        "    movlw upper cmdmap",
        "    clrf TBLPTRU, A",
        "    addwfc TBLPTRU, F, A",
        "    tblrd*",
        "    movf TABLAT, W, A",
        f"    xorlw D'{_NO_GOAL}'",
        "    bz rx_drain                ; no such command: ignored",
        "    movff TABLAT, goal",
        "    bra rx_drain",
        "rx_framing:",
        "    movf RCREG1, W, A          ; the byte of a bad stop bit: read and dropped",
        "    bra rx_drain",
        "rx_overrun:",
        "    bcf RCSTA1, CREN, A        ; clears the overrun",
        "    bsf RCSTA1, CREN, A",
        "    bra rx_drain",
    ]


def _data(table: FrameTable, routes: Routes, packed: CompressedTable | None) -> list[str]:
    if packed is not None:
        lines = dec.db_lines("segrows", dec.segment_row_bytes(packed, TABLE_AT),
                             "keyframe address (3 bytes), frame count (2) a segment")
    else:
        lines = ["segrows:                       ; first frame, count (little-endian words)"]
        for i, r in enumerate(table.segments):
            lines.append(f"    dw D'{r.first}', D'{r.frames}'  ; {i}")
    lines.append("routes:                        ; next segment per goal, row by segment: "
                 + ", ".join(routes.goals))
    flat = [v for row in routes.table for v in row]
    flat += [0] * (len(flat) % 2)                # db packs two bytes a word: one stream
    for k in range(0, len(flat), 16):
        lines.append("    db " + ", ".join(f"D'{v}'" for v in flat[k:k + 16]))
    cmd = [_NO_GOAL] * 128
    for g, goal in enumerate(routes.goals):
        cmd[ord(routes.commands[goal])] = g
    lines.append("cmdmap:                        ; ASCII -> goal (255: none)")
    for k in range(0, 128, 16):
        lines.append("    db " + ", ".join(f"D'{v}'" for v in cmd[k:k + 16]))
    return lines


def library_player_asm(table: FrameTable, routes: Routes, pins: tuple[str, ...],
                       part: str = "18f46k22", source: str = "", version: str = "",
                       packed: CompressedTable | None = None) -> str:
    """The whole gpasm program of the library player (absolute mode).

    ``packed``: the table compressed (:mod:`firmware_export.codegen.pic18.pic18_decoder_asm`),
    played from its keyframes and decoded frame by frame; None: the raw frames.
    """
    check_table(table, pins, part)
    ports = [parse_pin(p) for p in pins]
    w = table.width
    initial = routes.goal_segments[routes.stand_goal] if routes.stand_goal is not None else 0
    lines = [
        f"; hexaplan {version}: PIC{part.upper()} library player for {table.name} ({source})",
        f"; {table.frames} frames x {w} channels in {len(table.segments)} segments; software "
        "PWM, 20 ms frames, 900 us + step x 4.6875 us (75 cycles at 64 MHz).",
        pins_comment(table, pins),
        f"; EUSART {BAUD} baud 8N1, RX RC7, TX RC6 (the segment playing). Commands: "
        + ", ".join(f"{g} {routes.commands[g]!r}" for g in routes.goals),
        "; RC5 low: stand at the next segment boundary.",
        *config_lines(part),
        "",
        *cblock_lines(w, "iter, dly, tick, stand, seg, prev, goal, rxb, frm_l, frm_h, rem_l, "
                         "rem_h" + (", " + dec.decoder_variables(w) if packed else "")
                         + (", wd_l, wd_h" if table.watchdog_frames is not None else "")),
        "",
        *init_lines(),
        f"    movlw D'{STAND_FRAMES}'",
        "    movwf stand, A",
        f"    movlw D'{routes.stand_goal if routes.stand_goal is not None else 0}'",
        "    movwf goal, A",
        "    clrf seg, A",
        "    setf prev, A",
        "    clrf frm_l, A",
        "    clrf frm_h, A",
        *_watchdog_reset(table.watchdog_frames),
        f"    movlw D'{SPBRG}'             ; {BAUD} baud: BRGH = 1, BRG16 = 0",
        "    movwf SPBRG1, A",
        "    clrf BAUDCON1, A",
        "    movlw b'00100100'          ; TXEN, BRGH",
        "    movwf TXSTA1, A",
        "    movlw b'10010000'          ; SPEN, CREN",
        "    movwf RCSTA1, A",
        *(dec.decoder_init_lines(packed) + [
            *_tblptr("segrows", "seg", dec.SEGROW_BYTES),
            "    tblrd*+", "    movff TABLAT, bpl", "    tblrd*+", "    movff TABLAT, bph",
            "    tblrd*+", "    movff TABLAT, bpu",
            "    call keyload               ; segment 0's keyframe into nxt"]
          if packed is not None else ["    call fetch                 ; frame 0 into nxt"]),
        f"; segment {initial} is the stand goal's",
        "wait:                          ; ticks 1-4: read commands while waiting",
        "    btfsc PIR1, TMR2IF, A",
        "    bra flag",
        "    call rx_drain",
        "    bra wait",
        "flag:",
        "    bcf PIR1, TMR2IF, A",
        "    decf tick, F, A",
        "    movlw D'1'",
        "    cpfseq tick, A",
        "    bra wait",
        "last:                          ; the last 4 ms: a tight wait, the frame starts on time",
        "    btfss PIR1, TMR2IF, A",
        "    bra last",
        "    bcf PIR1, TMR2IF, A",
        "    movlw D'5'",
        "    movwf tick, A",
        *pulse_lines(ports, w),
        *_logic(routes, packed is not None, table.watchdog_frames),
        "",
        *(dec.decoder_lines(packed) if packed is not None else fetch_lines(table)),
        "",
        f"    org 0x{TABLE_AT:04X}",
        *(dec.stream_lines(packed) if packed is not None else table_lines(table)),
        *_data(table, routes, packed),
        *(dec.tree_lines(packed) if packed is not None else []),
        "    end",
    ]
    return "\n".join(lines) + "\n"
