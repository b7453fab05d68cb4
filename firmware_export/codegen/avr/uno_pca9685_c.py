"""The Uno library player: ``player.c`` for an ATmega328P at 16 MHz and PCA9685 boards on I²C.

Built with avr-gcc and avr-libc (no Arduino core). It plays the segment graph on the
commands, routes and reports of the other library players
(:mod:`firmware_export.codegen.avr.avr_playback_c`), its table compressed where that is
smaller (:mod:`firmware_export.codegen.avr.delta_decoder_c`), and drives the servos through
PCA9685 boards:

- **Frames.** Timer1 counts the 16 MHz clock / 8 to 40,000 (CTC): every 20 ms, at the
  compare flag, the frame in ``cur`` goes out: for each servo, in column order, one I²C
  write to its board (START, SLA+W, ``LEDn_ON_L``, ON = 0 (2 bytes), OFF = the count
  (2 bytes), STOP), at 400 kHz (TWBR 12, no prescale): 7 bytes, about 160 µs a servo.
  Then the next frame is read or decoded, in the time left.
- **Boards.** At power-up each board is put to sleep, given ``PRE_SCALE`` (a write the chip
  takes only asleep), woken with auto-increment (``MODE1`` 0x20), its outputs totem-pole
  (``MODE2`` 0x04), all as the datasheet says. The PCA9685 turns each output on at count
  0 and off at the OFF count of its own period; a value written takes effect at the chip's
  next period.
- **The bus.** The TWI unit is driven by the datasheet: TWINT is cleared by writing one,
  the status is checked at each step (0x08/0x10 START, 0x18 SLA+W acknowledged, 0x28 data
  acknowledged); a status otherwise, or no answer within about 16 ms, ends that transfer
  with STOP and counts in ``bus_errors`` (the next frame tries again).
"""

from __future__ import annotations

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
from firmware_export.codegen.avr.delta_decoder_c import decoder_c
from firmware_export.compression import CompressedTable
from firmware_export.routes import Routes
from firmware_export.table import FrameTable

__all__ = ["uno_player_c", "BAUD", "UBRR", "STAND_FRAMES", "TWBR_400KHZ", "LED0_ON_L"]

BAUD = 57600
UBRR = 34
STAND_FRAMES = 25
FRAME_TIMER_TICKS = 40000
#: TWBR for 400 kHz SCL at 16 MHz, prescale 1: 16e6 / (16 + 2 x 12).
TWBR_400KHZ = 12
#: The PCA9685's registers.
MODE1, MODE2, LED0_ON_L, PRE_SCALE = 0x00, 0x01, 0x06, 0xFE


def _raw_lines(table: FrameTable) -> list[str]:
    """The frames raw (``uint16_t`` a servo), ``load`` and ``segrow``."""
    data = [f"static const uint16_t frames[{table.frames}][CHANNELS] PROGMEM = {{"]
    data += ["    {" + ", ".join(str(int(v)) for v in row) + "},"
             for row in table.steps]
    data += ["};",
             *c_array("segrows", "uint16_t", [v for r in table.segments
                                              for v in (r.first, r.frames)]),
             "static uint16_t cur[CHANNELS];",
             "",
             "static void load(uint16_t f)",
             "{",
             "    uint8_t c;",
             "    for (c = 0; c < CHANNELS; c++)",
             "        cur[c] = pgm_read_word(&frames[f][c]);",
             "}",
             "",
             "static uint16_t segrow(uint8_t seg, uint8_t k)",
             "{",
             "    return pgm_read_word(segrows + 2u * seg + k);",
             "}"]
    return data


def _twi_lines() -> list[str]:
    return [
        "static uint16_t bus_errors;",
        "",
        "/* wait for TWINT; the status (0xFF: no answer in about 16 ms) */",
        "static uint8_t twi_wait(void)",
        "{",
        "    uint16_t n = 0;",
        "    while (!(TWCR & _BV(TWINT)))",
        "        if (++n == 0) return 0xFFu;",
        "    return TWSR & 0xF8u;",
        "}",
        "",
        "static void twi_stop(void)",
        "{",
        "    uint16_t n = 0;",
        "    TWCR = _BV(TWINT) | _BV(TWEN) | _BV(TWSTO);",
        "    while ((TWCR & _BV(TWSTO)) && ++n) {}",
        "}",
        "",
        "/* one write to a board: its register reg, then len bytes; 0 when all acknowledged */",
        "static uint8_t pca_write(uint8_t sla, uint8_t reg, const uint8_t *b, uint8_t len)",
        "{",
        "    uint8_t k, s;",
        "    TWCR = _BV(TWINT) | _BV(TWSTA) | _BV(TWEN);",
        "    s = twi_wait();",
        "    if (s != 0x08u && s != 0x10u) goto fail;",
        "    TWDR = sla;",
        "    TWCR = _BV(TWINT) | _BV(TWEN);",
        "    if (twi_wait() != 0x18u) goto fail;         /* SLA+W acknowledged */",
        "    TWDR = reg;",
        "    TWCR = _BV(TWINT) | _BV(TWEN);",
        "    if (twi_wait() != 0x28u) goto fail;",
        "    for (k = 0; k < len; k++) {",
        "        TWDR = b[k];",
        "        TWCR = _BV(TWINT) | _BV(TWEN);",
        "        if (twi_wait() != 0x28u) goto fail;     /* data acknowledged */",
        "    }",
        "    twi_stop();",
        "    return 0;",
        "fail:",
        "    twi_stop();",
        "    bus_errors++;",
        "    return 1;",
        "}",
        "",
        "static void boards_init(void)",
        "{",
        "    uint8_t k, v;",
        "    for (k = 0; k < BOARDS; k++) {",
        "        uint8_t sla = (uint8_t)(pgm_read_byte(board_address + k) << 1);",
        f"        v = 0x10u; pca_write(sla, 0x{MODE1:02X}u, &v, 1);   /* SLEEP */",
        f"        v = PRESCALE; pca_write(sla, 0x{PRE_SCALE:02X}u, &v, 1);",
        f"        v = 0x04u; pca_write(sla, 0x{MODE2:02X}u, &v, 1);   /* OUTDRV */",
        f"        v = 0x20u; pca_write(sla, 0x{MODE1:02X}u, &v, 1);   /* AI, awake */",
        "    }",
        "}",
        "",
        "/* the frame in cur to the boards: ON 0, OFF the count, one write a servo */",
        "static void __attribute__((noinline)) send_frame(void)",
        "{",
        "    uint8_t c, b[4];",
        "    for (c = 0; c < CHANNELS; c++) {",
        "        uint16_t off = (uint16_t)(cur[c] + FIRST_COUNT);",
        "        b[0] = 0; b[1] = 0;",
        "        b[2] = (uint8_t)off; b[3] = (uint8_t)(off >> 8);",
        "        pca_write(pgm_read_byte(column_sla + c),",
        f"                  (uint8_t)(0x{LED0_ON_L:02X}u + 4u * pgm_read_byte(column_output + c)),"
        " b, 4);",
        "    }",
        "}",
    ]


def uno_player_c(table: FrameTable, routes: Routes, addresses: list[int], prescale: int,
                 first_count: int, source: str = "", version: str = "",
                 packed: CompressedTable | None = None) -> str:
    """The whole ``player.c``.

    ``addresses``: the boards' (channel c on ``c // 16``); ``first_count``: the OFF count of
    step 0; ``packed``: the table compressed (None: raw).
    """
    goals = max(len(routes.goals), 1)
    stand = routes.stand_goal if routes.stand_goal is not None else 0
    wd_decl, wd_frame = watchdog_lines(
        table.watchdog_frames if routes.stand_goal is not None else None, stand)
    commands = ", ".join(f"{g} {routes.commands[g]!r}" for g in routes.goals)
    slas = [addresses[c // 16] << 1 for c in table.channels]
    outputs = [c % 16 for c in table.channels]
    lines = [
        f"/* hexaplan {version}: ATmega328P (Arduino Uno) library player for {table.name} "
        f"({source}).",
        f" * {table.frames} frames x {table.width} servos in {len(table.segments)} segments "
        "on PCA9685 boards at " + ", ".join(f"0x{a:02X}" for a in addresses) + ",",
        f" * PRE_SCALE {prescale}; OFF count {first_count} + step, ON 0; a frame every 20 ms "
        "(Timer1).",
        " * USART0 57600 baud 8N1: commands in, the segment playing out; I2C on A4 (SDA) and "
        "A5 (SCL), 400 kHz.",
        f" * Commands: {commands}. */",
        "#include <avr/io.h>",
        "#include <avr/interrupt.h>",
        "#include <avr/pgmspace.h>",
        "#include <stdint.h>",
        "",
        f"#define CHANNELS {table.width}u",
        f"#define GOALS {goals}u",
        f"#define BOARDS {len(addresses)}u",
        f"#define PRESCALE {prescale}u",
        f"#define FIRST_COUNT {first_count}u",
        f"#define STAND_FRAMES {STAND_FRAMES}u",
        f"#define UBRR {UBRR}u",
        f"#define TWBR_VALUE {TWBR_400KHZ}u",
        f"#define FRAME_TIMER_TICKS {FRAME_TIMER_TICKS}u",
        f"#define NO_GOAL {NO_GOAL}u",
        "",
        *c_array("board_address", "uint8_t", addresses),
        *c_array("column_sla", "uint8_t", slas),
        *c_array("column_output", "uint8_t", outputs),
        *(decoder_c(packed, far=False) if packed is not None else _raw_lines(table)),
        "/* next segment at each segment's end, per goal: " + ", ".join(routes.goals) + " */",
        *c_array("routes", "uint8_t", route_rows(table, routes)),
        "/* ASCII -> goal (255: none) */",
        *c_array("cmdmap", "uint8_t", command_map(routes)),
        f"static volatile uint8_t goal = {stand}u;",
        "",
        *wd_decl,
        *command_isr(far=False, watchdog=bool(wd_decl)),
        "",
        *_twi_lines(),
        "",
        "int main(void)",
        "{",
        "    uint8_t stand = STAND_FRAMES, seg = 0, prev = 0xFFu;",
        "    uint16_t " + ("rem = 0;" if packed is not None else "frm = 0, rem = 0;"),
        *usart_init(),
        "    TWSR = 0;                                       /* prescale 1 */",
        "    TWBR = TWBR_VALUE;",
        "    TWCR = _BV(TWEN);",
        "    TCCR1A = 0;",
        "    OCR1A = FRAME_TIMER_TICKS - 1u;",
        "    TCCR1B = _BV(WGM12) | _BV(CS11);               /* CTC, clk / 8 */",
        "    " + ("keyload(0);" if packed is not None else "load(0);"),
        "    sei();",
        "    boards_init();",
        "    TIFR1 = _BV(OCF1A);",
        "    for (;;) {",
        "        while (!(TIFR1 & _BV(OCF1A))) {}",
        "        TIFR1 = _BV(OCF1A);",
        "        send_frame();",
        *wd_frame,
        *playback_step(packed is not None, False, "continue;"),
        "    }",
        "}",
    ]
    return "\n".join(lines) + "\n"
