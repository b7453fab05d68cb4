"""The AVR library player: ``player.c`` for the ATmega2560 of an Arduino Mega at 16 MHz.

Built with avr-gcc and avr-libc (no Arduino core), with ``pulse.S``
(:mod:`firmware_export.codegen.avr.avr_pulse_asm`), which writes the pins. Around it:

- **Frames.** Timer1 counts the 16 MHz clock / 8 to 40,000 (CTC, OCR1A = 39,999): a frame
  is exactly 320,000 cycles, 20 ms. From 100 µs before the frame starts until its last
  pulse has fallen (about 2.3 ms) interrupts are off and ``hexaplan_pulse`` owns the CPU;
  every pulse lasts ``first_us + step`` µs to the cycle.
- **Commands** arrive on USART0 (RX pin 0/PE0, TX pin 1/PE1, the Mega's USB serial; 8N1,
  57,600 baud: U2X0 = 1, UBRR0 = 34, 57,143 baud, -0.79 %). The receive interrupt maps each
  byte through a 128-entry table (``cmdmap``) to a goal; a later command replaces an
  earlier one that has not taken effect, unknown bytes and bytes with a framing error
  are ignored. The USART holds two received bytes and a third in its shift register while
  interrupts are off, so :data:`BYTES_PER_FRAME` bytes a frame are never lost.
- **Routing** as the PIC18 library player: at a segment's end the next segment is
  ``routes[segment][goal]`` (:mod:`firmware_export.routes`), and its index goes out on
  TX as one byte when it starts (a one-frame hold held on is reported once). At power-up
  the first frame is held for :data:`STAND_FRAMES` frames, then segment 0 starts.
- **Tables** in flash (``PROGMEM``), read with ``pgm_read_*_far`` at
  ``pgm_get_far_address``, so they may lie anywhere in the 256 KB: the frames (one
  ``uint16_t`` grid step per servo, in parts under avr-gcc's 32,767-byte object limit),
  ``segrows`` (first frame, frame count), ``routes`` and ``cmdmap``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from firmware_export.codegen.avr.avr_pins import PortPin
from firmware_export.codegen.avr.avr_playback_c import (
    NO_GOAL,
    c_array,
    command_isr,
    command_map,
    playback_step,
    route_rows,
    usart_init,
    watchdog_lines,
)
from firmware_export.codegen.avr.avr_pulse_asm import LEAD_TICKS
from firmware_export.codegen.avr.delta_decoder_c import decoder_c
from firmware_export.compression import CompressedTable
from firmware_export.routes import Routes
from firmware_export.table import FrameTable

__all__ = ["player_c", "max_ticks", "stream_bytes", "frame_bytes", "table_extra_bytes",
           "BAUD", "UBRR", "BYTES_PER_FRAME", "STAND_FRAMES", "FRAME_TIMER_TICKS"]

#: USART0's baud rate, and its divisor at 16 MHz with U2X0 = 1.
BAUD = 57600
UBRR = 34
#: Command bytes a frame taken without loss (two in the receive buffer, one shifting in).
BYTES_PER_FRAME = 2
#: Frames the first frame is held at power-up.
STAND_FRAMES = 25
#: Timer1 ticks (clk / 8) a frame: 20 ms.
FRAME_TIMER_TICKS = 40000
#: Interrupts go off this many timer ticks before the frame starts (100 µs).
PREPARE_TICKS = 200
#: Frames a C array part holds (under 32,767 bytes).
_PART_BYTES = 32767


def frame_bytes(width: int) -> int:
    """Flash of one frame: a ``uint16_t`` a servo [bytes]."""
    return 2 * width


def table_extra_bytes(segments: int, goals: int) -> int:
    """Flash beside the frames: segment rows (4 bytes each), routes and the command map."""
    return 4 * segments + segments * max(goals, 1) + 128


def max_ticks(table: FrameTable) -> int:
    """The most 1 µs ticks any frame's pulse window needs (longest less shortest, plus 1)."""
    steps = np.asarray(table.steps, dtype=np.int64)
    return int((steps.max(axis=1) - steps.min(axis=1)).max()) + 1


def stream_bytes(table: FrameTable, ports: int) -> int:
    """RAM of the pulse stream: the rise and :func:`max_ticks` records of ``ports`` bytes."""
    return (max_ticks(table) + 1) * ports


def _frames(table: FrameTable) -> tuple[list[str], list[str]]:
    """The frame parts, and the body of ``frame_address``."""
    steps = np.asarray(table.steps, dtype=np.int64)
    per = _PART_BYTES // frame_bytes(table.width)
    data: list[str] = []
    address: list[str] = []
    for p, a in enumerate(range(0, table.frames, per)):
        b = min(a + per, table.frames)
        data.append(f"static const uint16_t frames_{p}[{b - a}][CHANNELS] PROGMEM = {{")
        data += ["    {" + ", ".join(str(int(v)) for v in steps[k]) + f"}},  /* {k} */"
                 for k in range(a, b)]
        data.append("};")
        address.append(f"    if (f < {b}u) return pgm_get_far_address(frames_{p}) + "
                       f"(uint32_t)(f - {a}u) * (2u * CHANNELS);")
    return data, address


def player_c(table: FrameTable, routes: Routes, pins: Sequence[PortPin], first_us: int,
             source: str = "", version: str = "", packed: CompressedTable | None = None
             ) -> str:
    """The whole ``player.c``; ``pins`` per table column, ``first_us`` the pulse of step 0.

    ``packed``: the table compressed (:mod:`firmware_export.codegen.avr.delta_decoder_c`): each
    segment starts from its keyframe and each later frame is decoded from the one before;
    None: the frames raw.
    """
    ports = sorted({p.port for p in pins})
    slot = {port: k for k, port in enumerate(ports)}
    high = [sum(1 << p.bit for p in pins if p.port == port) for port in ports]
    goals = max(len(routes.goals), 1)
    stand = routes.stand_goal if routes.stand_goal is not None else 0
    wd_decl, wd_frame = watchdog_lines(
        table.watchdog_frames if routes.stand_goal is not None else None, stand)
    cmd = command_map(routes)
    data, address = _frames(table) if packed is None else ([], [])
    commands = ", ".join(f"{g} {routes.commands[g]!r}" for g in routes.goals)
    lines = [
        f"/* hexaplan {version}: ATmega2560 library player for {table.name} ({source}).",
        f" * {table.frames} frames x {table.width} servos in {len(table.segments)} segments; "
        f"pulses {first_us} us + step, 1 us a step,",
        " * 20 ms frames (Timer1). USART0 57600 baud 8N1: commands in, the segment playing "
        "out.",
        f" * Commands: {commands}.",
        " * Pins: " + ", ".join(f"{lab} {p.arduino} ({p.name})"
                                for lab, p in zip(table.labels, pins, strict=True)) + ".",
        " * Other pins of these ports are kept low. */",
        "#include <avr/io.h>",
        "#include <avr/interrupt.h>",
        "#include <avr/pgmspace.h>",
        "#include <stdint.h>",
        "#include <string.h>",
        "",
        f"#define CHANNELS {table.width}u",
        f"#define PORTS {len(ports)}u",
        f"#define GOALS {goals}u",
        f"#define STAND_FRAMES {STAND_FRAMES}u",
        f"#define FIRST_US {first_us}u",
        f"#define LEAD_TICKS {LEAD_TICKS}u",
        f"#define MAX_TICKS {max_ticks(table)}u",
        f"#define UBRR {UBRR}u",
        f"#define FRAME_TIMER_TICKS {FRAME_TIMER_TICKS}u",
        f"#define PREPARE_AT {FRAME_TIMER_TICKS - PREPARE_TICKS}u",
        f"#define NO_GOAL {NO_GOAL}u",
        "",
        "#ifdef __cplusplus",
        'extern "C"',
        "#endif",
        "void hexaplan_pulse(const uint8_t *stream, uint16_t delay, uint16_t ticks);",
        "",
        "/* each column's slot in the stream, and its bit there */",
        "static const uint8_t chan_slot[CHANNELS] = {"
        + ", ".join(str(slot[p.port]) for p in pins) + "};",
        "static const uint8_t chan_mask[CHANNELS] = {"
        + ", ".join(f"0x{1 << p.bit:02X}" for p in pins) + "};",
        "/* every servo pin of each port (" + ", ".join(f"PORT{p}" for p in ports) + ") */",
        "static const uint8_t port_high[PORTS] = {"
        + ", ".join(f"0x{h:02X}" for h in high) + "};",
        "",
        *(data + ["/* first frame and frame count of each segment */",
                  *c_array("segrows", "uint16_t",
                          [v for r in table.segments for v in (r.first, r.frames)])]
          if packed is None else decoder_c(packed, far=True)),
        "/* next segment at each segment's end, per goal: " + ", ".join(routes.goals) + " */",
        *c_array("routes", "uint8_t", route_rows(table, routes)),
        "/* ASCII -> goal (255: none) */",
        *c_array("cmdmap", "uint8_t", cmd),
        "",
        "static uint8_t stream[(MAX_TICKS + 1u) * PORTS];",
        "static uint16_t delay_iterations, ticks;",
        f"static volatile uint8_t goal = {stand}u;",
        "",
        *([] if packed is not None else [
            "static uint16_t cur[CHANNELS];",
            "",
            "static uint32_t frame_address(uint16_t f)",
            "{",
            *address,
            "    return 0;",
            "}",
            "",
            "/* frame f into cur */",
            "static void load(uint16_t f)",
            "{",
            "    uint32_t a = frame_address(f);",
            "    uint8_t c;",
            "    for (c = 0; c < CHANNELS; c++)",
            "        cur[c] = pgm_read_word_far(a + 2u * c);",
            "}",
            "",
            "static uint16_t segrow(uint8_t seg, uint8_t k)",
            "{",
            "    return pgm_read_word_far(pgm_get_far_address(segrows) + 4u * seg + 2u * k);",
            "}"]),
        "",
        "/* the stream of the frame in cur: the rise, then one record a tick from its "
        "shortest pulse */",
        "static void __attribute__((noinline)) build(void)",
        "{",
        "    uint16_t *s = cur, lo = 0xFFFFu, hi = 0u, n, j;",
        "    uint8_t c, p, state[PORTS];",
        "    uint8_t *t = stream + PORTS;",
        "    for (c = 0; c < CHANNELS; c++) {",
        "        if (s[c] < lo) lo = s[c];",
        "        if (s[c] > hi) hi = s[c];",
        "    }",
        "    n = (uint16_t)(hi - lo + 1u);",
        "    memset(t, 0, (size_t)n * PORTS);",
        "    for (c = 0; c < CHANNELS; c++)      /* each pin falls in its tick */",
        "        t[(uint16_t)(s[c] - lo) * PORTS + chan_slot[c]] |= chan_mask[c];",
        "    for (p = 0; p < PORTS; p++)",
        "        stream[p] = state[p] = port_high[p];",
        "    for (j = 0; j < n; j++, t += PORTS)",
        "        for (p = 0; p < PORTS; p++) {",
        "            state[p] &= (uint8_t)~t[p];",
        "            t[p] = state[p];",
        "        }",
        "    delay_iterations = (uint16_t)(FIRST_US + lo - LEAD_TICKS);",
        "    ticks = n;",
        "}",
        "",
        *wd_decl,
        *command_isr(far=True, watchdog=bool(wd_decl)),
        "",
        "int main(void)",
        "{",
        "    uint8_t stand = STAND_FRAMES, seg = 0, prev = 0xFFu;",
        "    uint16_t " + ("rem = 0;" if packed is not None else "frm = 0, rem = 0;"),
        *[f"    PORT{port} = 0;\n    DDR{port} = 0x{h:02X};" for port, h in zip(ports, high,
                                                                            strict=True)],
        *usart_init(),
        "    TCCR1A = 0;",
        "    OCR1A = FRAME_TIMER_TICKS - 1u;",
        "    TCCR1B = _BV(WGM12) | _BV(CS11);               /* CTC, clk / 8 */",
        "    " + ("keyload(0);" if packed is not None else "load(0);"),
        "    build();",
        "    sei();",
        "    for (;;) {",
        "        while (TCNT1 < PREPARE_AT) {}",
        "        cli();",
        "        TIFR1 = _BV(OCF1A);       /* only this frame's compare starts it */",
        "        hexaplan_pulse(stream, delay_iterations, ticks);",
        "        sei();",
        *wd_frame,
        *playback_step(packed is not None, True, "build();"),
        "    }",
        "}",
    ]
    return "\n".join(lines) + "\n"
