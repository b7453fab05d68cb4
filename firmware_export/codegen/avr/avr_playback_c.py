"""What the AVR library players share, as C lines: commands on USART0, segments and routes.

Both players (the Mega's software PWM, :mod:`firmware_export.codegen.avr.avr_player_c`, and the
Uno's PCA9685 boards, :mod:`firmware_export.codegen.avr.uno_pca9685_c`) take one-byte commands
on USART0 (8N1, 57,600 baud: U2X0 = 1, UBRR0 = 34), map each through ``cmdmap`` to a goal in
the receive interrupt, and at each segment's end go to ``routes[segment][goal]``, reporting
the new segment's index on TX (a one-frame hold held on once). The frame in ``cur`` is
loaded raw (``load``) or decoded (``keyload``, ``decode``:
:mod:`firmware_export.codegen.avr.delta_decoder_c`).
"""

from __future__ import annotations

from collections.abc import Sequence

from firmware_export.routes import Routes
from firmware_export.table import FrameTable

__all__ = ["c_array", "command_map", "route_rows", "command_isr", "usart_init",
           "playback_step", "watchdog_lines", "NO_GOAL"]

#: A command byte that is no goal's.
NO_GOAL = 0xFF


def c_array(name: str, ctype: str, values: Sequence[int], per_line: int = 16) -> list[str]:
    """A ``static const`` array in flash (``PROGMEM``)."""
    lines = [f"static const {ctype} {name}[{len(values)}] PROGMEM = {{"]
    for k in range(0, len(values), per_line):
        lines.append("    " + ", ".join(str(int(v)) for v in values[k:k + per_line]) + ",")
    return [*lines, "};"]


def command_map(routes: Routes) -> list[int]:
    """ASCII -> goal (:data:`NO_GOAL`: none), 128 entries."""
    cmd = [NO_GOAL] * 128
    for g, goal in enumerate(routes.goals):
        cmd[ord(routes.commands[goal])] = g
    return cmd


def route_rows(table: FrameTable, routes: Routes) -> list[int]:
    """Routes row by segment; without goals, each segment's first successor (or itself)."""
    if routes.goals:
        return [v for row in routes.table for v in row]
    return [r.next[0] if r.next else s for s, r in enumerate(table.segments)]


def watchdog_lines(frames: int | None, stand: int) -> tuple[list[str], list[str]]:
    """The link watchdog: its declaration, and what each frame does (none: no watchdog).

    ``quiet`` counts the frames left without a received byte (the receive interrupt sets
    it to ``frames``); each frame takes one, and with none left the goal is ``stand``.
    """
    if frames is None:
        return [], []
    return ([f"#define WATCHDOG_FRAMES {frames}u",
             "static volatile uint16_t quiet = WATCHDOG_FRAMES;"],
            ["        cli();                    /* the link watchdog */",
             "        if (quiet) quiet--;",
             f"        if (!quiet) goal = {stand}u;  /* quiet too long: stand */",
             "        sei();"])


def command_isr(far: bool, watchdog: bool = False) -> list[str]:
    """The receive interrupt: a byte's goal, unless it has a bad stop bit or none.

    ``watchdog``: every byte received (a command or not) starts the watchdog again.
    """
    read = ("pgm_read_byte_far(pgm_get_far_address(cmdmap) + b)" if far
            else "pgm_read_byte(cmdmap + b)")
    return [
        "ISR(USART0_RX_vect)" if far else "ISR(USART_RX_vect)",
        "{",
        "    uint8_t status = UCSR0A, b = UDR0, g;",
        "    if (status & _BV(FE0)) return;      /* a bad stop bit: dropped */",
        *(["    quiet = WATCHDOG_FRAMES;            /* a byte: the watchdog again */"]
          if watchdog else []),
        "    if (b & 0x80u) return;              /* not ASCII */",
        f"    g = {read};",
        "    if (g != NO_GOAL) goal = g;",
        "}",
    ]


def usart_init() -> list[str]:
    """USART0: 57,600 baud 8N1 (U2X0), receive interrupt on, transmitter on."""
    return [
        "    UBRR0 = UBRR;",
        "    UCSR0A = _BV(U2X0);",
        "    UCSR0C = _BV(UCSZ01) | _BV(UCSZ00);            /* 8N1 */",
        "    UCSR0B = _BV(RXCIE0) | _BV(RXEN0) | _BV(TXEN0);",
    ]


def playback_step(packed: bool, far: bool, then: str) -> list[str]:
    """After a frame is out: the next frame into ``cur``, by segment and route; ``then``.

    Locals of ``main``: ``stand``, ``seg``, ``prev``, ``rem`` (and ``frm`` raw).
    """
    route = ("pgm_read_byte_far(pgm_get_far_address(routes) + (uint16_t)seg * GOALS + goal)"
             if far else "pgm_read_byte(routes + (uint16_t)seg * GOALS + goal)")
    return [
        "        if (stand) {              /* power-up: the first frame held */",
        "            stand -= 1u;",
        "            if (stand) goto fetch;",
        "            seg = 0;",
        "            goto start;",
        "        }",
        "        rem -= 1u;",
        "        if (rem) {",
        *(["            decode();             /* the next frame from this one */"]
          if packed else ["            frm++;", "            load(frm);"]),
        "            goto fetch;",
        "        }",
        "        prev = seg;",
        f"        seg = {route};",
        "    start:",
        *(["        rem = seg_frames(seg);", "        keyload(seg);"] if packed
          else ["        frm = segrow(seg, 0);", "        rem = segrow(seg, 1);",
                "        load(frm);"]),
        "        if (seg != prev || rem > 1u) {   /* a one-frame hold held on: once */",
        "            while (!(UCSR0A & _BV(UDRE0))) {}",
        "            UDR0 = seg;",
        "        }",
        "    fetch:",
        f"        {then}",
    ]
